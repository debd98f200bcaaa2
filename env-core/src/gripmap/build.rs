//! Builders for synthetic GripMaps: the paper's plateau ground truth, seeded random fields and
//! rectangular zones with soft edges.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::StandardNormal;

use super::{Grid, GripMap, THETA_MAX, THETA_MIN, check_theta_value};
use crate::error::{Error, Result};

/// A periodic piecewise-linear lateral reference `n_ref(s)`, e.g. the racing line of the
/// plateau ground truth.
#[derive(Debug, Clone, PartialEq)]
pub struct RefLine {
    s: Vec<f64>,
    n: Vec<f64>,
    length: f64,
}

impl RefLine {
    /// The same line moved by `dn` metres across (`n_ref(s) + dn`).
    pub fn shifted(&self, dn: f64) -> Self {
        RefLine {
            s: self.s.clone(),
            n: self.n.iter().map(|n| n + dn).collect(),
            length: self.length,
        }
    }

    /// `n_ref(s) = n` everywhere.
    pub fn constant(n: f64) -> Self {
        RefLine {
            s: vec![0.0],
            n: vec![n],
            length: 1.0,
        }
    }

    /// Knots `(s[k], n[k])` over a lap of `length` metres: at least one knot, `s` strictly
    /// increasing within `[0, length)`, all values finite. Between the last knot and
    /// `s[0] + length` the line interpolates back to the first knot.
    pub fn new(s: Vec<f64>, n: Vec<f64>, length: f64) -> Result<Self> {
        if !(length.is_finite() && length > 0.0) {
            return Err(Error::invalid(format!(
                "RefLine length must be finite and > 0 m, got {length}"
            )));
        }
        if s.is_empty() || s.len() != n.len() {
            return Err(Error::invalid(format!(
                "RefLine needs at least 1 knot and as many n as s values, got {} s and {} n",
                s.len(),
                n.len()
            )));
        }
        for (k, (&sk, &nk)) in s.iter().zip(&n).enumerate() {
            if !(sk.is_finite() && (0.0..length).contains(&sk)) {
                return Err(Error::invalid(format!(
                    "RefLine s[{k}] must be finite and in [0, {length}), got {sk}"
                )));
            }
            if !nk.is_finite() {
                return Err(Error::invalid(format!(
                    "RefLine n[{k}] must be finite, got {nk}"
                )));
            }
            if k > 0 && sk <= s[k - 1] {
                return Err(Error::invalid(format!(
                    "RefLine s must be strictly increasing: s[{k}] = {sk} after s[{}] = {}",
                    k - 1,
                    s[k - 1]
                )));
            }
        }
        Ok(RefLine { s, n, length })
    }

    /// `n_ref(s)` for any real `s` (wrapped into the lap).
    pub fn eval(&self, s: f64) -> f64 {
        let m = self.s.len();
        if m == 1 {
            return self.n[0];
        }
        let mut w = s.rem_euclid(self.length);
        if w >= self.length {
            w = 0.0;
        }
        // Segment k runs from knot k to knot k+1 (the last one to knot 0 one lap later).
        let k = self.s.partition_point(|&x| x <= w);
        let (s0, n0, s1, n1) = if k == 0 {
            (
                self.s[m - 1] - self.length,
                self.n[m - 1],
                self.s[0],
                self.n[0],
            )
        } else if k == m {
            (
                self.s[m - 1],
                self.n[m - 1],
                self.s[0] + self.length,
                self.n[0],
            )
        } else {
            (self.s[k - 1], self.n[k - 1], self.s[k], self.n[k])
        };
        n0 + (w - s0) / (s1 - s0) * (n1 - n0)
    }
}

/// The plateau ground truth of the paper's Las Vegas experiment: `peak` within `half_width` of
/// the reference line, falling off linearly over `falloff` metres to `floor`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plateau {
    /// θ on the plateau (within `half_width` of `n_ref(s)`).
    pub peak: f64,
    /// θ farther than `half_width + falloff` from `n_ref(s)`.
    pub floor: f64,
    /// Half-width of the plateau \[m\] (≥ 0).
    pub half_width: f64,
    /// Width of the linear transition \[m\] (≥ 0; 0 is a step).
    pub falloff: f64,
}

impl Plateau {
    /// θ at lateral distance `d = |n − n_ref(s)|` from the reference line.
    pub fn value(&self, d: f64) -> f64 {
        let e = d.abs() - self.half_width;
        if e <= 0.0 {
            self.peak
        } else if e >= self.falloff {
            self.floor
        } else {
            self.peak + (self.floor - self.peak) * (e / self.falloff)
        }
    }

    fn validate(&self) -> Result<()> {
        check_theta_value(self.peak, || "Plateau peak".into())?;
        check_theta_value(self.floor, || "Plateau floor".into())?;
        for (name, v) in [("half_width", self.half_width), ("falloff", self.falloff)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::invalid(format!(
                    "Plateau {name} must be finite and ≥ 0 m, got {v}"
                )));
            }
        }
        Ok(())
    }
}

/// A rectangle in Frenet coordinates with its own θ, blended over the map with soft edges.
///
/// The s-interval is `[s_start, s_end)`; when `s_start > s_end` it wraps over the seam
/// (`[s_start, s_max) ∪ [0, s_end)`); `s_start = 0, s_end = s_max` is the whole lap. The
/// n-interval is `[n_min, n_max)`. With `soft = 0` the zone replaces θ at the cell centres inside
/// it. With `soft > 0` each edge is a smoothstep blend of width `soft` centred on the edge (the
/// blend weight is ½ on the edge, 1 at `soft/2` inside, 0 at `soft/2` outside); the weights along
/// s and n multiply, and `θ ← (1 − w)·θ + w·value`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zone {
    /// Start of the zone along s \[m\], in `[0, s_max]`.
    pub s_start: f64,
    /// End of the zone along s \[m\], in `[0, s_max]`; smaller than `s_start` to wrap over the seam.
    pub s_end: f64,
    /// Lower lateral bound \[m\].
    pub n_min: f64,
    /// Upper lateral bound \[m\] (> `n_min`).
    pub n_max: f64,
    /// θ inside the zone.
    pub value: f64,
    /// Width of the soft edges \[m\] (≥ 0).
    pub soft: f64,
}

/// 0 → 0, 1 → 1, zero slope at both ends.
fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Blend weight for signed distance `d` inside an edge (negative outside).
fn edge_weight(d: f64, inside: bool, soft: f64) -> f64 {
    if soft > 0.0 {
        smoothstep(d / soft + 0.5)
    } else if inside {
        1.0
    } else {
        0.0
    }
}

impl Zone {
    fn validate(&self, k: usize, s_max: f64) -> Result<()> {
        for (name, v) in [("s_start", self.s_start), ("s_end", self.s_end)] {
            if !(v.is_finite() && (0.0..=s_max).contains(&v)) {
                return Err(Error::invalid(format!(
                    "zones[{k}].{name} must be finite and in [0, {s_max}] m, got {v}"
                )));
            }
        }
        if self.s_start == self.s_end {
            return Err(Error::invalid(format!(
                "zones[{k}]: s_start and s_end must differ (both are {}); use 0 and s_max for the whole lap",
                self.s_start
            )));
        }
        if !(self.n_min.is_finite() && self.n_max.is_finite() && self.n_min < self.n_max) {
            return Err(Error::invalid(format!(
                "zones[{k}]: n_min and n_max must be finite with n_min < n_max, got {} and {}",
                self.n_min, self.n_max
            )));
        }
        if !(self.soft.is_finite() && self.soft >= 0.0) {
            return Err(Error::invalid(format!(
                "zones[{k}].soft must be finite and ≥ 0 m, got {}",
                self.soft
            )));
        }
        check_theta_value(self.value, || format!("zones[{k}].value"))
    }

    /// Blend weight in `[0, 1]` of the zone at `(s, n)`, `s` already in `[0, s_max)`.
    pub fn weight(&self, s: f64, n: f64, s_max: f64) -> f64 {
        let len = if self.s_end > self.s_start {
            self.s_end - self.s_start
        } else {
            self.s_end - self.s_start + s_max
        };
        let ws = if len >= s_max {
            1.0
        } else {
            let u = (s - self.s_start).rem_euclid(s_max);
            let inside = u < len;
            let d = if inside {
                u.min(len - u)
            } else {
                -(u - len).min(s_max - u)
            };
            edge_weight(d, inside, self.soft)
        };
        let inside_n = n >= self.n_min && n < self.n_max;
        let dn = (n - self.n_min).min(self.n_max - n);
        ws * edge_weight(dn, inside_n, self.soft)
    }
}

/// A smooth, seeded Gaussian random field (periodic in s) with Gaussian correlation
/// `ρ(r) = exp(−(r / corr_length)²)` (so ρ = 1/e at one correlation length), mean `mean` and
/// standard deviation `std`, then clipped to `[min, max]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RandomField {
    /// Seed of the ChaCha8 generator: the same seed gives a bit-identical map.
    pub seed: u64,
    /// Correlation length \[m\] (> 0), the same along s and n.
    pub corr_length: f64,
    /// Mean θ before clipping.
    pub mean: f64,
    /// Standard deviation of θ before clipping (≥ 0).
    pub std: f64,
    /// Lower clip, in `[THETA_MIN, THETA_MAX]`.
    pub min: f64,
    /// Upper clip, in `[min, THETA_MAX]`.
    pub max: f64,
}

/// Work limit of the random-field convolution (multiply-adds).
const MAX_FIELD_WORK: f64 = 2e10;

/// Taps of a sampled Gaussian kernel with standard deviation `sigma` cells (unnormalised).
/// The number of taps of [`gaussian_taps`] (as a float: it may be astronomically large).
fn n_taps(sigma: f64) -> f64 {
    if sigma < 1e-3 {
        1.0
    } else {
        2.0 * (3.0 * sigma).ceil() + 1.0
    }
}

fn gaussian_taps(sigma: f64) -> Vec<f64> {
    if sigma < 1e-3 {
        return vec![1.0];
    }
    let r = (3.0 * sigma).ceil() as i64;
    (-r..=r)
        .map(|k| (-(k as f64).powi(2) / (2.0 * sigma * sigma)).exp())
        .collect()
}

fn normalise_l2(v: &mut [f64]) {
    let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    for x in v {
        *x /= norm;
    }
}

impl RandomField {
    fn validate(&self) -> Result<()> {
        if !(self.corr_length.is_finite() && self.corr_length > 0.0) {
            return Err(Error::invalid(format!(
                "RandomField corr_length must be finite and > 0 m, got {}",
                self.corr_length
            )));
        }
        if !self.mean.is_finite() {
            return Err(Error::invalid(format!(
                "RandomField mean must be finite, got {}",
                self.mean
            )));
        }
        if !(self.std.is_finite() && self.std >= 0.0) {
            return Err(Error::invalid(format!(
                "RandomField std must be finite and ≥ 0, got {}",
                self.std
            )));
        }
        check_theta_value(self.min, || "RandomField min".into())?;
        check_theta_value(self.max, || "RandomField max".into())?;
        if self.min > self.max {
            return Err(Error::invalid(format!(
                "RandomField min must be ≤ max, got min = {} and max = {}",
                self.min, self.max
            )));
        }
        Ok(())
    }
}

impl GripMap {
    /// The paper's Las Vegas ground truth (single channel `"theta"`): at each cell centre
    /// `(s, n)`, with `d = |n − n_ref(s)|`, θ = `peak` for `d ≤ half_width`, `floor` for
    /// `d ≥ half_width + falloff`, and linear in between.
    pub fn plateau(grid: Grid, n_ref: &RefLine, p: &Plateau) -> Result<Self> {
        p.validate()?;
        GripMap::from_fn(grid, |s, n| p.value(n - n_ref.eval(s)))
    }

    /// A smooth random field (single channel `"theta"`), see [`RandomField`].
    ///
    /// White Gaussian noise from `ChaCha8Rng::seed_from_u64(seed)` is convolved with a sampled
    /// Gaussian kernel of standard deviation `corr_length/2` (periodically along s; along n the
    /// noise extends beyond the band so the edges are as random as the middle), scaled so the
    /// field has unit variance, then mapped to `mean + std·f` and clipped to `[min, max]`.
    /// Cost: `s_dim·N·(taps_s + taps_n)` multiply-adds with `taps ≈ 3·corr_length/Δ`.
    pub fn random_field(grid: Grid, p: &RandomField) -> Result<Self> {
        grid.validate()?;
        p.validate()?;
        let (s_dim, n_lat) = (grid.s_dim, grid.n_lat());
        let sigma_s = p.corr_length / (2.0 * grid.ds());
        let sigma_n = p.corr_length / (2.0 * grid.dn());
        // The work bound before any kernel is allocated (a huge corr_length means huge kernels).
        let work = (s_dim * n_lat) as f64 * (n_taps(sigma_s).min(s_dim as f64) + n_taps(sigma_n));
        if work > MAX_FIELD_WORK {
            return Err(Error::invalid(format!(
                "RandomField corr_length = {} m is too large for this grid ({work:.2e} operations; reduce corr_length or the grid resolution)",
                p.corr_length
            )));
        }
        let mut kn = gaussian_taps(sigma_n);
        normalise_l2(&mut kn);
        // Fold the s-kernel onto the lap (periodic convolution), then normalise; beyond ten
        // laps of taps the folded kernel is flat to rounding, so it is cut there.
        let ks_full = gaussian_taps(sigma_s.min(10.0 * s_dim as f64));
        let rs = (ks_full.len() / 2) as i64;
        let mut ks = vec![0.0; s_dim.min(ks_full.len())];
        let mut offsets = Vec::with_capacity(ks.len());
        if ks_full.len() <= s_dim {
            ks.copy_from_slice(&ks_full);
            offsets.extend((-rs..=rs).map(|t| t.rem_euclid(s_dim as i64) as usize));
        } else {
            for (k, &w) in ks_full.iter().enumerate() {
                ks[(k as i64 - rs).rem_euclid(s_dim as i64) as usize] += w;
            }
            offsets.extend(0..s_dim);
        }
        normalise_l2(&mut ks);
        let rn = kn.len() / 2;
        let row = n_lat + 2 * rn;
        let mut rng = ChaCha8Rng::seed_from_u64(p.seed);
        let mut noise = vec![0.0; row];
        let mut tmp = vec![0.0; s_dim * n_lat];
        for i in 0..s_dim {
            crate::cancel::check("the random field")?;
            for v in noise.iter_mut() {
                *v = rng.sample(StandardNormal);
            }
            let out = &mut tmp[i * n_lat..(i + 1) * n_lat];
            for (j, o) in out.iter_mut().enumerate() {
                *o = noise[j..j + kn.len()]
                    .iter()
                    .zip(&kn)
                    .map(|(a, b)| a * b)
                    .sum();
            }
        }
        let mut field = vec![0.0; s_dim * n_lat];
        for i in 0..s_dim {
            crate::cancel::check("the random field")?;
            let out = &mut field[i * n_lat..(i + 1) * n_lat];
            for (&w, &off) in ks.iter().zip(&offsets) {
                let src = (i + off) % s_dim;
                let src = &tmp[src * n_lat..(src + 1) * n_lat];
                for (o, &x) in out.iter_mut().zip(src) {
                    *o += w * x;
                }
            }
        }
        for v in field.iter_mut() {
            *v = (p.mean + p.std * *v).clamp(p.min, p.max);
        }
        GripMap::from_array(grid, vec!["theta".into()], field)
    }

    /// Blends `zones` (in order) over every channel, evaluated at the cell centres; see [`Zone`].
    pub fn with_zones(mut self, zones: &[Zone]) -> Result<Self> {
        let g = self.grid;
        for (k, z) in zones.iter().enumerate() {
            z.validate(k, g.s_max)?;
        }
        let (cells, n_lat) = (g.n_cells(), g.n_lat());
        for z in zones {
            for i in 0..g.s_dim {
                for j in 0..n_lat {
                    let (s, n) = g.cell_center(i, j);
                    let w = z.weight(s, n, g.s_max);
                    if w > 0.0 {
                        for c in 0..self.channels.len() {
                            let v = &mut self.theta[c * cells + i * n_lat + j];
                            *v = ((1.0 - w) * *v + w * z.value).clamp(THETA_MIN, THETA_MAX);
                        }
                    }
                }
            }
        }
        self.update_bounds();
        Ok(self)
    }
}
