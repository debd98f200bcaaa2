//! The raw velocity-frame g-g-g-v tables (the layout of the reference's shipped AV21 tables; see
//! ARCHITECTURE.md, References): loading, validation, outlier repair and saving.

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::path::Path;

use super::npy;
use crate::error::{Error, Result};

/// The four diamond parameters of one (V, g̃) cell (the reference's diamond, Rowold et al. 2023).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Largest braking deceleration, a_x,min < 0 [m/s²].
    pub ax_min: f64,
    /// Largest driving acceleration, a_x,max ≥ 0 [m/s²].
    pub ax_max: f64,
    /// Largest lateral acceleration, a_y,max > 0 [m/s²].
    pub ay_max: f64,
    /// Diamond exponent p ∈ [1, 2] (1 = diamond, 2 = ellipse).
    pub p: f64,
}

/// One change made by [`GgTables::repair`].
#[derive(Clone, Debug, PartialEq)]
pub struct Repair {
    /// V index.
    pub iv: usize,
    /// g̃ index.
    pub ig: usize,
    /// The table that was changed (`"ax_max"`).
    pub field: &'static str,
    /// Value before.
    pub old: f64,
    /// Value after.
    pub new: f64,
    /// Why.
    pub reason: String,
}

/// File names of the eight tables, in the order of [`GgTables::from_raw`].
pub const FILES: [&str; 8] = [
    "v_list.npy",
    "g_list.npy",
    "alpha_list.npy",
    "rho.npy",
    "ax_max.npy",
    "ax_min.npy",
    "ay_max.npy",
    "gg_exponent.npy",
];

/// The raw (unpadded, unscaled) velocity-frame tables: speeds `v` (nv), apparent normal
/// accelerations `g` (ng), polar angles `alpha` (na, measured from the +a_y axis,
/// α = atan2(a_x, a_y)), the polar radius `rho[iv][ig][ia]` and the diamond parameters
/// `ax_max, ax_min, ay_max, p` as `[iv][ig]`, all row-major.
#[derive(Clone, Debug, PartialEq)]
pub struct GgTables {
    pub(crate) v: Vec<f64>,
    pub(crate) g: Vec<f64>,
    pub(crate) alpha: Vec<f64>,
    pub(crate) rho: Vec<f64>,
    pub(crate) ax_max: Vec<f64>,
    pub(crate) ax_min: Vec<f64>,
    pub(crate) ay_max: Vec<f64>,
    pub(crate) p: Vec<f64>,
}

/// The first bytes of [`GgTables::to_le_bytes`]'s format.
const PACKED_MAGIC: &[u8] = b"GGT1";

/// Relative drop below the running envelope that marks an a_x,max value as a failed fit.
pub const REPAIR_DROP: f64 = 0.5;
/// Smallest change [m/s²] that [`GgTables::repair`] applies and reports.
pub const REPAIR_TOL: f64 = 1e-3;

fn check_axis(name: &str, x: &[f64]) -> Result<()> {
    if x.len() < 2 {
        return Err(Error::invalid(format!(
            "{name}: needs at least 2 values, got {}",
            x.len()
        )));
    }
    if let Some(k) = x.iter().position(|v| !v.is_finite()) {
        return Err(Error::invalid(format!(
            "{name}[{k}] = {} is not finite",
            x[k]
        )));
    }
    if let Some(k) = (1..x.len()).find(|&k| x[k] <= x[k - 1]) {
        return Err(Error::invalid(format!(
            "{name} must be strictly increasing: {name}[{}] = {} ≥ {name}[{k}] = {}",
            k - 1,
            x[k - 1],
            x[k]
        )));
    }
    Ok(())
}

impl GgTables {
    /// Loads the eight `.npy` files of [`FILES`] from `dir` and validates them
    /// (see [`GgTables::from_raw`]); errors name the file.
    pub fn load_dir(dir: &Path) -> Result<GgTables> {
        let mut arrays = Vec::with_capacity(8);
        for f in FILES {
            arrays.push(npy::read(&dir.join(f))?);
        }
        let (nv, ng, na) = (
            arrays[0].data.len(),
            arrays[1].data.len(),
            arrays[2].data.len(),
        );
        let expect: [Vec<usize>; 8] = [
            vec![nv],
            vec![ng],
            vec![na],
            vec![nv, ng, na],
            vec![nv, ng],
            vec![nv, ng],
            vec![nv, ng],
            vec![nv, ng],
        ];
        for (k, a) in arrays.iter().enumerate() {
            if a.shape != expect[k] {
                return Err(Error::parse(
                    dir.join(FILES[k]).display(),
                    0,
                    format!("shape {:?}, expected {:?}", a.shape, expect[k]),
                ));
            }
        }
        let mut it = arrays.into_iter().map(|a| a.data);
        let mut next = || it.next().unwrap_or_default();
        GgTables::from_raw(
            next(),
            next(),
            next(),
            next(),
            next(),
            next(),
            next(),
            next(),
        )
        .map_err(|e| Error::parse(dir.display(), 0, e))
    }

    /// Tables from raw row-major data. Checks: `v`, `g`, `alpha` strictly increasing with at
    /// least 2 values, `v[0] > 0` and `g[0] > 0` (the look-up pads V = 0 and g̃ = 0), `alpha`
    /// spanning at most 2π within [−π − 1e-9, π + 1e-9]; `rho` has nv·ng·na values and the others
    /// nv·ng; every value finite; ρ > 0, a_x,min < 0, a_x,max ≥ 0, a_y,max > 0, p ∈ [1, 2] (±1e-6, the
    /// NLP's bound tolerance).
    #[allow(clippy::too_many_arguments)]
    pub fn from_raw(
        v: Vec<f64>,
        g: Vec<f64>,
        alpha: Vec<f64>,
        rho: Vec<f64>,
        ax_max: Vec<f64>,
        ax_min: Vec<f64>,
        ay_max: Vec<f64>,
        p: Vec<f64>,
    ) -> Result<GgTables> {
        check_axis("v", &v)?;
        check_axis("g", &g)?;
        check_axis("alpha", &alpha)?;
        if v[0] <= 0.0 || g[0] <= 0.0 {
            return Err(Error::invalid(format!(
                "v[0] = {} and g[0] = {} must be > 0 (V = 0 and g̃ = 0 are padded by the look-up)",
                v[0], g[0]
            )));
        }
        let (a0, a1) = (alpha[0], alpha[alpha.len() - 1]);
        if a0 < -PI - 1e-9 || a1 > PI + 1e-9 || a1 - a0 > TAU + 1e-9 {
            return Err(Error::invalid(format!(
                "alpha must lie in [−π, π] and span at most 2π, got [{a0}, {a1}]"
            )));
        }
        let (nv, ng, na) = (v.len(), g.len(), alpha.len());
        let cells = nv * ng;
        let sized: [(&str, &Vec<f64>, usize); 5] = [
            ("rho", &rho, cells * na),
            ("ax_max", &ax_max, cells),
            ("ax_min", &ax_min, cells),
            ("ay_max", &ay_max, cells),
            ("gg_exponent", &p, cells),
        ];
        for (name, data, n) in sized {
            if data.len() != n {
                return Err(Error::invalid(format!(
                    "{name}: {} values, expected {n}",
                    data.len()
                )));
            }
        }
        type Check = fn(f64) -> bool;
        let ranges: [(&str, &Vec<f64>, Check, &str); 5] = [
            ("rho", &rho, |x| x > 0.0, "> 0"),
            ("ax_max", &ax_max, |x| x >= 0.0, "≥ 0"),
            ("ax_min", &ax_min, |x| x < 0.0, "< 0"),
            ("ay_max", &ay_max, |x| x > 0.0, "> 0"),
            (
                "gg_exponent",
                &p,
                |x| (1.0 - 1e-6..=2.0 + 1e-6).contains(&x),
                "in [1, 2] (±1e-6)",
            ),
        ];
        for (name, data, ok, what) in ranges {
            if let Some(k) = data.iter().position(|&x| !(x.is_finite() && ok(x))) {
                let idx = if name == "rho" {
                    format!("[{}][{}][{}]", k / (ng * na), (k / na) % ng, k % na)
                } else {
                    format!("[{}][{}]", k / ng, k % ng)
                };
                return Err(Error::invalid(format!(
                    "{name}{idx} = {} must be finite and {what}",
                    data[k]
                )));
            }
        }
        Ok(GgTables {
            v,
            g,
            alpha,
            rho,
            ax_max,
            ax_min,
            ay_max,
            p,
        })
    }

    /// Speeds [m/s].
    pub fn v(&self) -> &[f64] {
        &self.v
    }

    /// Apparent normal accelerations g̃ [m/s²].
    pub fn g(&self) -> &[f64] {
        &self.g
    }

    /// Polar angles α \[rad\], from the +a_y axis towards +a_x.
    pub fn alpha(&self) -> &[f64] {
        &self.alpha
    }

    /// Tables with the same polar radius `rho` in every direction and the same diamond
    /// `limits` everywhere (a 2 × 2 grid, V ∈ {1, 100} m/s, g̃ ∈ {1, 50} m/s², 33 polar angles):
    /// a constant-friction car for analytic experiments and tests.
    pub fn uniform(rho: f64, limits: Limits) -> Result<GgTables> {
        let na = 33;
        let alpha = (0..na)
            .map(|k| -std::f64::consts::PI + std::f64::consts::TAU * k as f64 / (na - 1) as f64)
            .collect();
        GgTables::from_raw(
            vec![1.0, 100.0],
            vec![1.0, 50.0],
            alpha,
            vec![rho; 4 * na],
            vec![limits.ax_max; 4],
            vec![limits.ax_min; 4],
            vec![limits.ay_max; 4],
            vec![limits.p; 4],
        )
    }

    /// ρ at grid indices; NaN when an index is out of range.
    pub fn rho_at(&self, iv: usize, ig: usize, ia: usize) -> f64 {
        let (ng, na) = (self.g.len(), self.alpha.len());
        if iv >= self.v.len() || ig >= ng || ia >= na {
            return f64::NAN;
        }
        self.rho[(iv * ng + ig) * na + ia]
    }

    /// Diamond parameters at grid indices; all NaN when an index is out of range.
    pub fn limits_at(&self, iv: usize, ig: usize) -> Limits {
        let ng = self.g.len();
        if iv >= self.v.len() || ig >= ng {
            return Limits {
                ax_min: f64::NAN,
                ax_max: f64::NAN,
                ay_max: f64::NAN,
                p: f64::NAN,
            };
        }
        let k = iv * ng + ig;
        Limits {
            ax_min: self.ax_min[k],
            ax_max: self.ax_max[k],
            ay_max: self.ay_max[k],
            p: self.p[k],
        }
    }

    /// The polar pure-acceleration radius ρ(V, g̃, α = π/2) of cell (iv, ig), linear between the
    /// two neighbouring grid angles: the upper bound of the diamond a_x,max (the reference's
    /// diamond, a_x,max ∈ [0, ρ(π/2)]). NaN when an index is out of range or π/2 is off the grid.
    pub fn ax_max_polar_cap(&self, iv: usize, ig: usize) -> f64 {
        let mut cap = f64::NAN;
        // Pure acceleration (α = π/2) from the two neighbouring grid angles.
        let k = self.alpha.partition_point(|&a| a < FRAC_PI_2);
        if k > 0 && k < self.alpha.len() {
            let (a0, a1) = (self.alpha[k - 1], self.alpha[k]);
            let w = (FRAC_PI_2 - a0) / (a1 - a0);
            let r = self.rho_at(iv, ig, k - 1) * (1.0 - w) + self.rho_at(iv, ig, k) * w;
            cap = r;
        }
        cap
    }

    /// Repairs the known outliers of the diamond a_x,max (failed NLP solves in the reference's
    /// shipped AV21 tables) and reports every change.
    ///
    /// Rule, per speed row `iv`, walking g̃ upwards: traction cannot fall when the normal load
    /// rises, so a value below [`REPAIR_DROP`] × the running maximum of the (repaired) lower-g̃
    /// values is a failed fit and is raised to that running maximum. Every value (raised or not)
    /// is then capped by [`GgTables::ax_max_polar_cap`], the polar value ρ(V, g̃, π/2). Only changes larger than
    /// [`REPAIR_TOL`] are applied. The other tables are left as they are.
    pub fn repair(&mut self) -> Vec<Repair> {
        let (nv, ng) = (self.v.len(), self.g.len());
        let mut out = Vec::new();
        for iv in 0..nv {
            let mut env = 0.0_f64;
            for ig in 0..ng {
                let k = iv * ng + ig;
                let old = self.ax_max[k];
                let cap = self.ax_max_polar_cap(iv, ig);
                let (mut new, mut reason) = (old, String::new());
                if old < REPAIR_DROP * env {
                    new = env;
                    reason = format!(
                        "failed fit: {old:.4} below {REPAIR_DROP} × the running maximum {env:.4} over lower g̃"
                    );
                }
                if new > cap + REPAIR_TOL {
                    if reason.is_empty() {
                        reason = format!("above the polar ρ(π/2) = {cap:.4}");
                    } else {
                        reason.push_str(&format!("; capped by the polar ρ(π/2) = {cap:.4}"));
                    }
                    new = cap;
                }
                if (new - old).abs() > REPAIR_TOL {
                    self.ax_max[k] = new;
                    out.push(Repair {
                        iv,
                        ig,
                        field: "ax_max",
                        old,
                        new,
                        reason: format!("V = {:.2}, g̃ = {:.3}: {reason}", self.v[iv], self.g[ig]),
                    });
                }
                env = env.max(self.ax_max[k]);
            }
        }
        out
    }

    /// The tables as one little-endian byte string: the magic `GGT1`, the axis lengths
    /// `nv, ng, na` as `u64`, then `v, g, alpha, rho, ax_max, ax_min, ay_max, p` as `f64`
    /// (row-major, as in [`GgTables::from_raw`]). Exact: [`GgTables::from_le_bytes`] gives the
    /// same tables bit for bit. The format of the embedded AV21 tables ([`super::av21_tables`]).
    pub fn to_le_bytes(&self) -> Vec<u8> {
        let parts = [
            &self.v,
            &self.g,
            &self.alpha,
            &self.rho,
            &self.ax_max,
            &self.ax_min,
            &self.ay_max,
            &self.p,
        ];
        let values: usize = parts.iter().map(|x| x.len()).sum();
        let mut out = Vec::with_capacity(PACKED_MAGIC.len() + 24 + 8 * values);
        out.extend_from_slice(PACKED_MAGIC);
        for n in [self.v.len(), self.g.len(), self.alpha.len()] {
            out.extend_from_slice(&(n as u64).to_le_bytes());
        }
        for x in parts.into_iter().flatten() {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out
    }

    /// Reads [`GgTables::to_le_bytes`]'s format and validates the tables as
    /// [`GgTables::from_raw`] does; `name` (a file, say) heads the errors.
    pub fn from_le_bytes(bytes: &[u8], name: &str) -> Result<GgTables> {
        let bad = |what: String| Error::parse(name, 0, what);
        let rest = bytes
            .strip_prefix(PACKED_MAGIC)
            .ok_or_else(|| bad("not a GripRace g-g-g-v table (no GGT1 header)".into()))?;
        if rest.len() < 24 {
            return Err(bad(format!("{} header bytes, expected 24", rest.len())));
        }
        let (head, body) = rest.split_at(24);
        let mut dims = head
            .chunks_exact(8)
            .map(|c| u64::from_le_bytes(c.try_into().unwrap_or_default()));
        let mut dim = || usize::try_from(dims.next().unwrap_or(0)).unwrap_or(usize::MAX);
        let (nv, ng, na) = (dim(), dim(), dim());
        let overflow = || bad(format!("axis lengths {nv} × {ng} × {na} overflow"));
        let cells = nv.checked_mul(ng).ok_or_else(overflow)?;
        let points = cells.checked_mul(na).ok_or_else(overflow)?;
        let lens = [nv, ng, na, points, cells, cells, cells, cells];
        let total = lens
            .iter()
            .try_fold(0usize, |acc, &n| acc.checked_add(n))
            .and_then(|n| n.checked_mul(8))
            .ok_or_else(overflow)?;
        if body.len() != total {
            return Err(bad(format!(
                "{} data bytes, expected {total} for {nv} × {ng} × {na} tables",
                body.len()
            )));
        }
        let mut values = body
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap_or_default()));
        let mut take = |n: usize| values.by_ref().take(n).collect::<Vec<f64>>();
        let [v, g, alpha, rho, ax_max, ax_min, ay_max, p] = lens.map(&mut take);
        GgTables::from_raw(v, g, alpha, rho, ax_max, ax_min, ay_max, p)
            .map_err(|e| Error::parse(name, 0, e))
    }

    /// Writes the eight files of [`FILES`] into `dir` (created if missing) as NPY v1.0,
    /// readable by numpy and by [`GgTables::load_dir`].
    pub fn save_npy_dir(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| Error::io(dir.display(), e))?;
        let (nv, ng, na) = (self.v.len(), self.g.len(), self.alpha.len());
        let items: [(&[usize], &[f64]); 8] = [
            (&[nv], &self.v),
            (&[ng], &self.g),
            (&[na], &self.alpha),
            (&[nv, ng, na], &self.rho),
            (&[nv, ng], &self.ax_max),
            (&[nv, ng], &self.ax_min),
            (&[nv, ng], &self.ay_max),
            (&[nv, ng], &self.p),
        ];
        for (f, (shape, data)) in FILES.iter().zip(items) {
            npy::write(&dir.join(f), shape, data)?;
        }
        Ok(())
    }
}
