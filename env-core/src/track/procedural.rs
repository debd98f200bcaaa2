//! Procedural tracks from a small declarative TOML file of straights and arcs.
//!
//! A file lists the segments of one lap in driving order. Each segment has a constant
//! curvature (0 on a straight, ±1/R on an arc), banking, grade and width; between two
//! segments every one of these quantities is blended with a quintic smoothstep ramp centred on
//! the boundary. The ramp is antisymmetric about the boundary, so the integral of curvature
//! (the heading change of every arc) and of grade is preserved exactly.
//!
//! # Schema
//!
//! ```toml
//! name = "lvms_oval"            # required, non-empty
//! description = "..."           # optional free text
//! node_spacing = 1.0            # m between output nodes (default 1.0, range 0.05–10)
//! transition = 60.0             # default blend length [m] centred on each boundary (default 40)
//! width = 18.0                  # default total width [m] for segments that give none
//! heading_deg = 0.0             # heading of the start line (default 0 = +x, counter-clockwise)
//! elevation = 0.0               # z of the start line [m] (default 0)
//! closure = ["front_a", "front_b"]  # optional: two straights whose lengths close the loop
//!
//! [[segment]]
//! id = "front_a"                # optional; needed to name a segment in `closure`
//! kind = "straight"             # "straight" or "arc"
//! length = 300.0                # straights: 3D arc length [m], > 0
//! bank_deg = 9.0                # default 0; positive lowers the LEFT edge (φ = −bank)
//! grade_pct = 0.0               # default 0; positive is uphill (μ = −atan(grade/100))
//! width = 18.0                  # total width [m], > 0 (or the top-level default)
//! # width_left = 9.0, width_right = 9.0   # optional, default width/2 each
//! transition = 80.0             # optional: blend length into this segment [m]
//!
//! [[segment]]
//! kind = "arc"
//! radius = 250.0                # arcs: radius [m] (along the road), > inner half-width
//! angle_deg = 165.0             # heading change [deg], 0 < angle ≤ 360
//! turn = "left"                 # "left" or "right"
//! bank_deg = 20.0               # a left turn banked into the turn has positive bank
//! ```
//!
//! Integers are accepted wherever a number is expected. Unknown keys are errors.
//!
//! # Geometry
//!
//! * Arc angles must sum to ±360° (within 0.01°; the tiny remainder is removed by scaling the
//!   arcs so the heading closes exactly).
//! * Transitions: a segment's `transition` (or the file default) is the length of the blend
//!   into it, clipped to half of the shorter of the two adjacent segments.
//! * Positions are integrated from the analytic heading θ(s) and pitch μ(s) with 5-point
//!   Gauss–Legendre quadrature on pieces of at most 1 m that never straddle a kink of the
//!   profiles, so `s` is the true 3D arc length.
//! * Closure: the xy gap is removed by changing the lengths of two straights (the `closure`
//!   ids, or automatically the two most non-parallel straights) and the net climb by a
//!   constant pitch offset (at most 2 % grade); a Newton iteration runs until the gap is below
//!   1e-10 m (error if it does not reach 1e-9 m). [`build`] reports what was changed.
//! * Radii are measured along the road: on a graded arc the horizontal radius is `R·cos μ`.
//! * Output: `ceil(L / node_spacing) + 1` evenly spaced rows; the closing row repeats row 0
//!   (with θ + 2πk and s = L).

use serde::Deserialize;
use toml::Spanned;

use super::{Origin, Track, TrackNodes, plausible};
use crate::error::{Error, Result};

/// Default blend length between segments [m].
pub const DEFAULT_TRANSITION_M: f64 = 40.0;
/// Default spacing of the output nodes [m].
pub const DEFAULT_NODE_SPACING_M: f64 = 1.0;
/// Largest pitch offset the z closure may apply [rad] (≈ 2 % grade).
pub const MAX_GRADE_OFFSET_RAD: f64 = 0.02;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FileSpec {
    name: Option<Spanned<String>>,
    #[allow(dead_code)]
    description: Option<String>,
    node_spacing: Option<Spanned<f64>>,
    transition: Option<Spanned<f64>>,
    width: Option<Spanned<f64>>,
    heading_deg: Option<Spanned<f64>>,
    elevation: Option<Spanned<f64>>,
    closure: Option<Spanned<Vec<Spanned<String>>>>,
    segment: Option<Vec<Spanned<SegmentSpec>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SegmentSpec {
    id: Option<Spanned<String>>,
    kind: Option<Spanned<String>>,
    length: Option<Spanned<f64>>,
    radius: Option<Spanned<f64>>,
    angle_deg: Option<Spanned<f64>>,
    turn: Option<Spanned<String>>,
    bank_deg: Option<Spanned<f64>>,
    grade_pct: Option<Spanned<f64>>,
    width: Option<Spanned<f64>>,
    width_left: Option<Spanned<f64>>,
    width_right: Option<Spanned<f64>>,
    transition: Option<Spanned<f64>>,
}

/// What [`build`] did to close the loop, for tests and diagnostics.
#[derive(Debug, Clone, PartialEq)]
pub struct BuildReport {
    /// Lap length [m].
    pub length_m: f64,
    /// Number of output rows (including the closing row).
    pub rows: usize,
    /// |p(L) − p(0)| of the final integration, before the closing row is forced [m].
    pub closure_gap_m: f64,
    /// The closure gap (dx, dy, dz) of the segments as written, before any correction [m].
    pub initial_gap_m: [f64; 3],
    /// Newton iterations used.
    pub iterations: usize,
    /// Ids (or `#k` indices) of the two straights whose lengths were adjusted, if any.
    pub closure_straights: Option<[String; 2]>,
    /// Length added to each of those straights [m] (negative = shortened).
    pub length_changes_m: [f64; 2],
    /// Constant pitch offset added to remove the net climb [rad].
    pub grade_offset_rad: f64,
    /// Sum of the signed arc angles as written [deg] (left positive).
    pub arc_angle_sum_deg: f64,
    /// The segments as built, in lap order.
    pub segments: Vec<SegmentInfo>,
}

/// Where one segment of a procedural track lies on the built lap.
#[derive(Debug, Clone, PartialEq)]
pub struct SegmentInfo {
    /// The segment's id, or `#k` (1-based index) when it has none.
    pub id: String,
    /// True for arcs, false for straights.
    pub is_arc: bool,
    /// s at the segment's start (its boundary with the previous segment) [m].
    pub start_s: f64,
    /// Built length (after any closure adjustment) [m].
    pub length: f64,
    /// Curvature dθ/ds of the segment's body [1/m] (left positive, 0 on straights).
    pub curvature: f64,
    /// Banking φ of the body [rad].
    pub phi: f64,
    /// Pitch μ of the body, including the closure grade offset [rad].
    pub mu: f64,
    /// Width (w_left + |w_right|) of the body [m].
    pub width: f64,
}

/// Builds a track from the TOML text of a procedural track file; `path` names it in errors.
pub fn from_toml(text: &str, path: &str) -> Result<Track> {
    build(text, path).map(|(t, _)| t)
}

/// Like [`from_toml`], also returning what was done to close the loop.
pub fn build(text: &str, path: &str) -> Result<(Track, BuildReport)> {
    let spec = parse(text, path)?;
    let mut lengths: Vec<f64> = spec.segs.iter().map(|s| s.len).collect();
    let n = spec.segs.len();
    let straights: Vec<usize> = (0..n).filter(|&i| spec.segs[i].kappa == 0.0).collect();
    let err0 = |msg: String| Error::parse(path, 0, msg);

    // Closure pair: explicit ids or the two most non-parallel straights.
    let plan0 = Plan::new(&spec, &lengths, 0.0);
    let pair: Option<[usize; 2]> = match spec.closure {
        Some(p) => Some(p),
        None => {
            let mut best: Option<([usize; 2], f64)> = None;
            for (ai, &a) in straights.iter().enumerate() {
                for &b in &straights[ai + 1..] {
                    let sv = (plan0.theta_start[b] - plan0.theta_start[a]).sin().abs();
                    if best.is_none_or(|(_, v)| sv > v + 1e-12) {
                        best = Some(([a, b], sv));
                    }
                }
            }
            best.map(|(p, _)| p)
        }
    };
    // Nearly parallel straights cannot close an xy gap; only an error if a gap needs closing.
    let pair_problem = pair.and_then(|[a, b]| {
        let sv = (plan0.theta_start[b] - plan0.theta_start[a]).sin().abs();
        (sv < 5f64.to_radians().sin()).then(|| {
            format!(
                "closure straights {} and {} are nearly parallel (headings {:.2}° and {:.2}°); choose two straights at least 5° apart",
                spec.segs[a].label,
                spec.segs[b].label,
                plan0.theta_start[a].to_degrees(),
                plan0.theta_start[b].to_degrees()
            )
        })
    });
    let mut used_pair = false;

    let mut mu_off = 0.0;
    let mut initial_gap = [0.0; 3];
    let mut iterations = 0;
    let mut result: Option<Converged> = None;
    for it in 0..40 {
        let plan = Plan::new(&spec, &lengths, mu_off);
        // Checked before the nodes are allocated by it.
        if plan.length.is_nan() || plan.length > plausible::MAX_LENGTH_M {
            return Err(err0(format!(
                "the lap would be {:.0} m long, more than the {} m a track may have",
                plan.length,
                plausible::MAX_LENGTH_M
            )));
        }
        let rows_n = ((plan.length / spec.node_spacing).ceil() as usize).max(3);
        let s_nodes: Vec<f64> = (0..=rows_n)
            .map(|k| plan.length * k as f64 / rows_n as f64)
            .collect();
        let (pos, dpos_dmu) = plan.integrate(&s_nodes);
        let gap = pos[rows_n];
        let gnorm = norm(gap);
        if it == 0 {
            initial_gap = gap;
        }
        iterations = it;
        if gnorm < 1e-10 || (it >= 30 && gnorm < 1e-9) {
            result = Some(Converged {
                plan,
                s_nodes,
                pos,
                gap: gnorm,
            });
            break;
        }
        let xy_gap = gap[0].hypot(gap[1]);
        // Newton step on (ΔL_a, ΔL_b, δμ) or on δμ alone.
        match pair {
            Some([a, b]) if xy_gap > 1e-10 => {
                if let Some(m) = &pair_problem {
                    return Err(Error::parse(path, spec.closure_line, m));
                }
                used_pair = true;
                let col = |i: usize| {
                    let (st, ct) = plan.theta_start[i].sin_cos();
                    let (sm, cm) = (spec.segs[i].vals[1] + mu_off).sin_cos();
                    [ct * cm, st * cm, -sm]
                };
                let (ca, cb) = (col(a), col(b));
                let m = [
                    [ca[0], cb[0], dpos_dmu[0]],
                    [ca[1], cb[1], dpos_dmu[1]],
                    [ca[2], cb[2], dpos_dmu[2]],
                ];
                let rhs = [-gap[0], -gap[1], -gap[2]];
                let d = solve3(m, rhs).ok_or_else(|| {
                    err0("cannot close the loop: the closure system is singular".into())
                })?;
                lengths[a] += d[0];
                lengths[b] += d[1];
                mu_off += d[2];
                for i in [a, b] {
                    if lengths[i] <= 1.0 {
                        return Err(Error::parse(
                            path,
                            spec.segs[i].line,
                            format!(
                                "cannot close the loop: straight {} would need a length of {:.3} m (written {:.3} m); the segments as written leave a gap of ({:.3}, {:.3}) m — adjust lengths or radii",
                                spec.segs[i].label,
                                lengths[i],
                                spec.segs[i].len,
                                initial_gap[0],
                                initial_gap[1]
                            ),
                        ));
                    }
                }
            }
            _ => {
                if xy_gap > 1e-9 {
                    return Err(err0(format!(
                        "the segments leave a closure gap of ({:.4}, {:.4}) m in xy and the file has {} straight(s); at least 2 straights are needed to close the loop",
                        gap[0],
                        gap[1],
                        straights.len()
                    )));
                }
                if dpos_dmu[2].abs() < 1e-12 {
                    return Err(err0("cannot close the net climb: zero-length lap".into()));
                }
                mu_off -= gap[2] / dpos_dmu[2];
            }
        }
        if mu_off.abs() > MAX_GRADE_OFFSET_RAD {
            return Err(err0(format!(
                "the grades leave a net climb of {:.3} m over the lap; closing it would need a constant grade offset of {:.2} % (limit {:.1} %) — balance grade_pct",
                initial_gap[2],
                -mu_off.tan() * 100.0,
                MAX_GRADE_OFFSET_RAD.tan() * 100.0
            )));
        }
    }
    let Some(Converged {
        plan,
        s_nodes,
        pos,
        gap,
    }) = result
    else {
        return Err(err0(
            "cannot close the loop: the closure iteration did not converge to 1e-9 m".into(),
        ));
    };

    let rows = s_nodes.len();
    let last = rows - 1;
    let mut nodes = TrackNodes::with_rows(rows);
    for (k, &s_k) in s_nodes.iter().enumerate() {
        let (r, sk) = if k == last { (0, 0.0) } else { (k, s_k) };
        let e = plan.eval(sk);
        nodes.s[k] = s_k;
        nodes.x[k] = pos[r][0];
        nodes.y[k] = pos[r][1];
        nodes.z[k] = pos[r][2] + spec.elevation;
        nodes.theta[k] = e.theta;
        nodes.mu[k] = e.mu;
        nodes.phi[k] = e.phi;
        nodes.dtheta[k] = e.kappa;
        nodes.dmu[k] = e.dmu;
        nodes.dphi[k] = e.dphi;
        nodes.w_left[k] = e.wl;
        nodes.w_right[k] = -e.wr;
    }
    nodes.theta[last] = nodes.theta[0] + plan.turns * std::f64::consts::TAU;
    nodes.omega_from_euler();
    let track = Track::from_nodes(&spec.name, nodes, Origin::named(path))?;
    let report = BuildReport {
        length_m: plan.length,
        rows,
        closure_gap_m: gap,
        initial_gap_m: initial_gap,
        iterations,
        closure_straights: pair
            .filter(|_| used_pair)
            .map(|[a, b]| [spec.segs[a].id.clone(), spec.segs[b].id.clone()]),
        length_changes_m: pair.filter(|_| used_pair).map_or([0.0; 2], |[a, b]| {
            [lengths[a] - spec.segs[a].len, lengths[b] - spec.segs[b].len]
        }),
        grade_offset_rad: mu_off,
        arc_angle_sum_deg: spec.angle_sum_deg,
        segments: spec
            .segs
            .iter()
            .enumerate()
            .map(|(i, sg)| SegmentInfo {
                id: sg.id.clone(),
                is_arc: sg.kappa != 0.0,
                start_s: plan.start[i],
                length: plan.start[i + 1] - plan.start[i],
                curvature: sg.kappa,
                phi: sg.vals[2],
                mu: sg.vals[1] + mu_off,
                width: sg.vals[3] + sg.vals[4],
            })
            .collect(),
    };
    Ok((track, report))
}

/// The outcome of a converged closure iteration.
struct Converged {
    plan: Plan,
    s_nodes: Vec<f64>,
    pos: Vec<[f64; 3]>,
    gap: f64,
}

// ---------------------------------------------------------------------------------------------
// Parsing and validation

/// One validated segment.
struct Seg {
    /// Id, or `#k`.
    id: String,
    /// For messages: `#k ("id")`.
    label: String,
    line: usize,
    /// Nominal length [m] (arcs: R·angle, scaled so the angles sum to exactly ±360°).
    len: f64,
    /// Curvature dθ/ds [1/m].
    kappa: f64,
    /// Blended quantities: [κ, μ, φ, w_left, w_right].
    vals: [f64; NQ],
    /// Requested blend length into this segment [m].
    transition: f64,
}

struct Spec {
    name: String,
    node_spacing: f64,
    heading: f64,
    elevation: f64,
    segs: Vec<Seg>,
    closure: Option<[usize; 2]>,
    closure_line: usize,
    angle_sum_deg: f64,
}

fn line_of(text: &str, offset: usize) -> usize {
    let end = offset.min(text.len());
    text.as_bytes()[..end]
        .iter()
        .filter(|&&c| c == b'\n')
        .count()
        + 1
}

fn parse(text: &str, path: &str) -> Result<Spec> {
    let file: FileSpec = toml::from_str(text).map_err(|e| {
        let line = e.span().map_or(0, |r| line_of(text, r.start));
        Error::parse(path, line, e.message().trim())
    })?;
    let at = |sp: &std::ops::Range<usize>| line_of(text, sp.start);
    let perr = |line: usize, msg: String| Error::parse(path, line, msg);

    let name = match &file.name {
        Some(n) if !n.get_ref().trim().is_empty() => n.get_ref().trim().to_string(),
        Some(n) => return Err(perr(at(&n.span()), "field `name` must not be empty".into())),
        None => return Err(perr(0, "missing field `name`".into())),
    };
    let top_num = |f: &Option<Spanned<f64>>, field: &str, default: f64, lo: f64, hi: f64| match f {
        None => Ok(default),
        Some(v) => {
            let x = *v.get_ref();
            if x.is_finite() && x >= lo && x <= hi {
                Ok(x)
            } else {
                Err(perr(
                    at(&v.span()),
                    format!("field `{field}` = {x} is out of range (expected {lo} to {hi})"),
                ))
            }
        }
    };
    let node_spacing = top_num(
        &file.node_spacing,
        "node_spacing",
        DEFAULT_NODE_SPACING_M,
        0.05,
        10.0,
    )?;
    let transition = top_num(
        &file.transition,
        "transition",
        DEFAULT_TRANSITION_M,
        0.0,
        1e4,
    )?;
    let heading = top_num(&file.heading_deg, "heading_deg", 0.0, -360.0, 360.0)?.to_radians();
    let elevation = top_num(&file.elevation, "elevation", 0.0, -1e4, 1e4)?;
    let default_width = match &file.width {
        None => None,
        Some(w) if *w.get_ref() > 0.0 && w.get_ref().is_finite() => Some(*w.get_ref()),
        Some(w) => {
            return Err(perr(
                at(&w.span()),
                format!("field `width` = {} must be > 0 m", w.get_ref()),
            ));
        }
    };
    let segments = match file.segment {
        Some(s) if !s.is_empty() => s,
        _ => {
            return Err(perr(
                0,
                "no [[segment]] tables: a track needs at least one segment".into(),
            ));
        }
    };

    let mut segs = Vec::with_capacity(segments.len());
    let mut angle_sum = 0.0;
    for (idx, sp) in segments.iter().enumerate() {
        let seg_line = at(&sp.span());
        let sg = sp.get_ref();
        let label = match &sg.id {
            Some(id) => format!("#{} ({:?})", idx + 1, id.get_ref()),
            None => format!("#{}", idx + 1),
        };
        let fe = |line: usize, msg: String| perr(line, format!("[[segment]] {label}: {msg}"));
        let missing =
            |field: &str, what: &str| fe(seg_line, format!("missing field `{field}` ({what})"));
        let num = |f: &Option<Spanned<f64>>| f.as_ref().map(|v| (*v.get_ref(), at(&v.span())));
        let positive = |f: &Option<Spanned<f64>>, field: &str, what: &str| -> Result<f64> {
            match num(f) {
                None => Err(missing(field, what)),
                Some((x, _)) if x.is_finite() && x > 0.0 && x <= plausible::MAX_LENGTH_M => Ok(x),
                Some((x, l)) => Err(fe(
                    l,
                    format!(
                        "`{field}` = {x} must be > 0 and ≤ {} m",
                        plausible::MAX_LENGTH_M
                    ),
                )),
            }
        };
        let unused = |f: bool, field: &str, kind: &str| -> Result<()> {
            if f {
                Err(fe(
                    seg_line,
                    format!("field `{field}` does not apply to kind \"{kind}\""),
                ))
            } else {
                Ok(())
            }
        };
        let kind = match &sg.kind {
            None => return Err(missing("kind", "\"straight\" or \"arc\"")),
            Some(k) => (k.get_ref().as_str(), at(&k.span())),
        };
        let (len, kappa) = match kind.0 {
            "straight" => {
                unused(sg.radius.is_some(), "radius", "straight")?;
                unused(sg.angle_deg.is_some(), "angle_deg", "straight")?;
                unused(sg.turn.is_some(), "turn", "straight")?;
                (
                    positive(&sg.length, "length", "length of the straight [m]")?,
                    0.0,
                )
            }
            "arc" => {
                unused(
                    sg.length.is_some(),
                    "length",
                    "arc (give radius and angle_deg)",
                )?;
                let r = positive(&sg.radius, "radius", "radius of the arc [m]")?;
                let ang = match num(&sg.angle_deg) {
                    None => return Err(missing("angle_deg", "heading change of the arc [deg]")),
                    Some((a, _)) if a.is_finite() && a > 0.0 && a <= 360.0 => a,
                    Some((a, l)) => {
                        return Err(fe(
                            l,
                            format!(
                                "`angle_deg` = {a} is out of range (expected 0 < angle_deg ≤ 360; use `turn` for the direction)"
                            ),
                        ));
                    }
                };
                let sign = match &sg.turn {
                    None => return Err(missing("turn", "\"left\" or \"right\"")),
                    Some(t) => match t.get_ref().as_str() {
                        "left" => 1.0,
                        "right" => -1.0,
                        other => {
                            return Err(fe(
                                at(&t.span()),
                                format!("unknown turn {other:?} (expected \"left\" or \"right\")"),
                            ));
                        }
                    },
                };
                angle_sum += sign * ang;
                (r * ang.to_radians(), sign / r)
            }
            other => {
                return Err(fe(
                    kind.1,
                    format!("unknown kind {other:?} (expected \"straight\" or \"arc\")"),
                ));
            }
        };
        // An optional field that must pass `ok`; `expect` states the range in the error.
        let checked = |f: &Option<Spanned<f64>>,
                       field: &str,
                       ok: fn(f64) -> bool,
                       expect: &str|
         -> Result<Option<f64>> {
            match num(f) {
                None => Ok(None),
                Some((v, _)) if v.is_finite() && ok(v) => Ok(Some(v)),
                Some((v, l)) => Err(fe(
                    l,
                    format!("`{field}` = {v} is out of range (expected {expect})"),
                )),
            }
        };
        let bank = checked(
            &sg.bank_deg,
            "bank_deg",
            |b| b.abs() < 45.0,
            "|bank_deg| < 45",
        )?
        .unwrap_or(0.0);
        let grade = checked(
            &sg.grade_pct,
            "grade_pct",
            |g| g.abs() < 30.0,
            "|grade_pct| < 30",
        )?
        .unwrap_or(0.0);
        let width = match num(&sg.width) {
            None => default_width,
            Some((w, _)) if w.is_finite() && w > 0.0 => Some(w),
            Some((w, l)) => return Err(fe(l, format!("`width` = {w} must be > 0 m"))),
        };
        let half = |f: &Option<Spanned<f64>>, field: &str| -> Result<f64> {
            match num(f) {
                Some((w, _)) if w.is_finite() && w > 0.0 => Ok(w),
                Some((w, l)) => Err(fe(l, format!("`{field}` = {w} must be > 0 m"))),
                None => match width {
                    Some(w) => Ok(0.5 * w),
                    None => Err(missing(
                        "width",
                        "total width [m]; or set a top-level default `width`",
                    )),
                },
            }
        };
        let wl = half(&sg.width_left, "width_left")?;
        let wr = half(&sg.width_right, "width_right")?;
        if kappa != 0.0 {
            let inner = if kappa > 0.0 { wl } else { wr };
            if 1.0 / kappa.abs() <= inner {
                return Err(fe(
                    seg_line,
                    format!(
                        "radius {} m is not larger than the inner half-width {inner} m",
                        1.0 / kappa.abs()
                    ),
                ));
            }
        }
        let trans =
            checked(&sg.transition, "transition", |t| t >= 0.0, "≥ 0 m")?.unwrap_or(transition);
        let mu = -(grade / 100.0).atan();
        let phi = -bank.to_radians();
        segs.push(Seg {
            id: sg
                .id
                .as_ref()
                .map_or(format!("#{}", idx + 1), |i| i.get_ref().clone()),
            label,
            line: seg_line,
            len,
            kappa,
            vals: [kappa, mu, phi, wl, wr],
            transition: trans,
        });
    }

    // Angles must sum to ±360°; scale the arcs so the heading closes exactly.
    let turns = (angle_sum / 360.0).round();
    if turns.abs() != 1.0 || (angle_sum - 360.0 * turns).abs() > 0.01 {
        return Err(perr(
            0,
            format!("arc angles must sum to ±360° (left turns positive), found {angle_sum:.4}°"),
        ));
    }
    let scale = 360.0 * turns / angle_sum;
    for s in segs.iter_mut().filter(|s| s.kappa != 0.0) {
        s.len *= scale;
    }

    // Explicit closure straights.
    let (closure, closure_line) = match &file.closure {
        None => (None, 0),
        Some(c) => {
            let line = at(&c.span());
            let ids = c.get_ref();
            if ids.len() != 2 {
                return Err(perr(
                    line,
                    format!(
                        "`closure` must name exactly 2 straights, found {}",
                        ids.len()
                    ),
                ));
            }
            let mut idx = [0usize; 2];
            for (k, id) in ids.iter().enumerate() {
                let want = id.get_ref();
                let Some(i) = segments
                    .iter()
                    .position(|s| s.get_ref().id.as_ref().is_some_and(|x| x.get_ref() == want))
                else {
                    return Err(perr(
                        at(&id.span()),
                        format!("`closure` names {want:?}, which is not the id of any segment"),
                    ));
                };
                if segs[i].kappa != 0.0 {
                    return Err(perr(
                        at(&id.span()),
                        format!(
                            "`closure` names {want:?}, which is an arc; closure segments must be straights"
                        ),
                    ));
                }
                idx[k] = i;
            }
            if idx[0] == idx[1] {
                return Err(perr(
                    line,
                    "`closure` must name two different straights".into(),
                ));
            }
            (Some(idx), line)
        }
    };
    // Duplicate ids are ambiguous.
    for (i, a) in segments.iter().enumerate() {
        if let Some(ida) = &a.get_ref().id
            && segments[..i].iter().any(|b| {
                b.get_ref()
                    .id
                    .as_ref()
                    .is_some_and(|x| x.get_ref() == ida.get_ref())
            })
        {
            return Err(perr(
                at(&ida.span()),
                format!("duplicate segment id {:?}", ida.get_ref()),
            ));
        }
    }

    Ok(Spec {
        name,
        node_spacing,
        heading,
        elevation,
        segs,
        closure,
        closure_line,
        angle_sum_deg: angle_sum,
    })
}

// ---------------------------------------------------------------------------------------------
// Profiles and integration

const NQ: usize = 5;

/// Quintic smoothstep on t ∈ [0, 1].
#[inline]
fn ramp(t: f64) -> f64 {
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// d ramp / dt.
#[inline]
fn ramp_d(t: f64) -> f64 {
    30.0 * t * t * (1.0 - t) * (1.0 - t)
}

/// ∫₀ᵗ ramp.
#[inline]
fn ramp_i(t: f64) -> f64 {
    t * t * t * t * (2.5 + t * (-3.0 + t))
}

/// The analytic profiles of one candidate layout.
struct Plan {
    n: usize,
    /// Segment starts, `n + 1` entries, the last = lap length.
    start: Vec<f64>,
    vals: Vec<[f64; NQ]>,
    /// Blend length of boundary j (at `start[j]`, between segment j−1 and j, cyclic).
    trans: Vec<f64>,
    /// Heading of the unblended profile at each segment start (`n + 1` entries).
    theta_start: Vec<f64>,
    mu_off: f64,
    length: f64,
    /// Net turns (±1).
    turns: f64,
}

/// The profiles at one s.
#[derive(Debug, Clone, Copy)]
struct Eval {
    theta: f64,
    kappa: f64,
    mu: f64,
    dmu: f64,
    phi: f64,
    dphi: f64,
    wl: f64,
    wr: f64,
}

impl Plan {
    fn new(spec: &Spec, lengths: &[f64], mu_off: f64) -> Plan {
        let n = spec.segs.len();
        let mut start = Vec::with_capacity(n + 1);
        let mut theta_start = Vec::with_capacity(n + 1);
        let (mut s, mut th) = (0.0, spec.heading);
        for (seg, &l) in spec.segs.iter().zip(lengths) {
            start.push(s);
            theta_start.push(th);
            s += l;
            th += seg.kappa * l;
        }
        start.push(s);
        theta_start.push(th);
        let trans = (0..n)
            .map(|j| {
                let p = (j + n - 1) % n;
                spec.segs[j]
                    .transition
                    .min(0.5 * lengths[j].min(lengths[p]))
            })
            .collect();
        Plan {
            n,
            start,
            vals: spec.segs.iter().map(|s| s.vals).collect(),
            trans,
            turns: ((th - spec.heading) / std::f64::consts::TAU).round(),
            theta_start,
            mu_off,
            length: s,
        }
    }

    fn eval(&self, s: f64) -> Eval {
        let n = self.n;
        let i = (self.start.partition_point(|&x| x <= s).max(1) - 1).min(n - 1);
        let mut q = self.vals[i];
        let mut dq = [0.0; NQ];
        let mut theta = self.theta_start[i] + q[0] * (s - self.start[i]);
        // Blend into segment i (boundary i, left end).
        let ti = self.trans[i];
        let u = s - self.start[i];
        if ti > 0.0 && u < 0.5 * ti {
            let p = (i + n - 1) % n;
            let t = u / ti + 0.5;
            let (h, hd) = (ramp(t) - 1.0, ramp_d(t) / ti);
            for k in 0..NQ {
                let d = self.vals[i][k] - self.vals[p][k];
                q[k] += d * h;
                dq[k] += d * hd;
            }
            theta += (self.vals[i][0] - self.vals[p][0]) * ti * (ramp_i(t) - (t - 0.5));
        }
        // Blend out of segment i (boundary i+1, right end).
        let j = (i + 1) % n;
        let tj = self.trans[j];
        let u = s - self.start[i + 1];
        if tj > 0.0 && u > -0.5 * tj {
            let t = u / tj + 0.5;
            let (h, hd) = (ramp(t), ramp_d(t) / tj);
            for k in 0..NQ {
                let d = self.vals[j][k] - self.vals[i][k];
                q[k] += d * h;
                dq[k] += d * hd;
            }
            theta += (self.vals[j][0] - self.vals[i][0]) * tj * ramp_i(t);
        }
        Eval {
            theta,
            kappa: q[0],
            mu: q[1] + self.mu_off,
            dmu: dq[1],
            phi: q[2],
            dphi: dq[2],
            wl: q[3],
            wr: q[4],
        }
    }

    /// Sorted points in [0, L] where a profile changes formula.
    fn breakpoints(&self) -> Vec<f64> {
        let l = self.length;
        let mut b = Vec::with_capacity(3 * self.n + 2);
        for j in 0..self.n {
            let (s, h) = (self.start[j], 0.5 * self.trans[j]);
            for v in [s - h, s, s + h] {
                b.push(v.rem_euclid(l));
            }
        }
        b.push(0.0);
        b.push(l);
        b.sort_by(f64::total_cmp);
        b.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
        b
    }

    /// Positions at the sorted `s_nodes` (starting at 0, ending at L), relative to p(0), and
    /// ∂p(L)/∂μ_off.
    fn integrate(&self, s_nodes: &[f64]) -> (Vec<[f64; 3]>, [f64; 3]) {
        const H_MAX: f64 = 1.0;
        // 5-point Gauss–Legendre on [−1, 1].
        const GX: [f64; 5] = [
            0.0,
            -0.538_469_310_105_683_1,
            0.538_469_310_105_683_1,
            -0.906_179_845_938_664,
            0.906_179_845_938_664,
        ];
        const GW: [f64; 5] = [
            0.568_888_888_888_888_9,
            0.478_628_670_499_366_5,
            0.478_628_670_499_366_5,
            0.236_926_885_056_189_1,
            0.236_926_885_056_189_1,
        ];
        let bps = self.breakpoints();
        let mut bi = 0;
        let mut p = [0.0; 3];
        let mut dp = [0.0; 3];
        let mut out = Vec::with_capacity(s_nodes.len());
        out.push(p);
        let piece = |a: f64, b: f64, p: &mut [f64; 3], dp: &mut [f64; 3]| {
            let m = ((b - a) / H_MAX).ceil().max(1.0) as usize;
            let h = (b - a) / m as f64;
            for k in 0..m {
                let c = a + (k as f64 + 0.5) * h;
                for g in 0..5 {
                    let e = self.eval(c + 0.5 * h * GX[g]);
                    let w = 0.5 * h * GW[g];
                    let (st, ct) = e.theta.sin_cos();
                    let (sm, cm) = e.mu.sin_cos();
                    p[0] += w * ct * cm;
                    p[1] += w * st * cm;
                    p[2] -= w * sm;
                    dp[0] -= w * ct * sm;
                    dp[1] -= w * st * sm;
                    dp[2] -= w * cm;
                }
            }
        };
        for win in s_nodes.windows(2) {
            let (a, b) = (win[0], win[1]);
            let mut lo = a;
            while bi < bps.len() && bps[bi] <= a {
                bi += 1;
            }
            while bi < bps.len() && bps[bi] < b {
                if bps[bi] - lo > 1e-12 {
                    piece(lo, bps[bi], &mut p, &mut dp);
                    lo = bps[bi];
                }
                bi += 1;
            }
            if b > lo {
                piece(lo, b, &mut p, &mut dp);
            }
            out.push(p);
        }
        (out, dp)
    }
}

fn norm(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Solves the 3×3 system `m x = r` by Cramer's rule.
fn solve3(m: [[f64; 3]; 3], r: [f64; 3]) -> Option<[f64; 3]> {
    let det = |a: [[f64; 3]; 3]| {
        a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1])
            - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0])
            + a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0])
    };
    let d = det(m);
    if !d.is_finite() || d.abs() < 1e-12 {
        return None;
    }
    let mut x = [0.0; 3];
    for (c, xc) in x.iter_mut().enumerate() {
        let mut a = m;
        for row in 0..3 {
            a[row][c] = r[row];
        }
        *xc = det(a) / d;
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ramp_is_antisymmetric_and_integrates() {
        for k in 0..=100 {
            let t = k as f64 / 100.0;
            assert!((ramp(t) + ramp(1.0 - t) - 1.0).abs() < 1e-14);
            // numeric derivative and integral
            let h = 1e-6;
            if t > h && t < 1.0 - h {
                let d = (ramp(t + h) - ramp(t - h)) / (2.0 * h);
                assert!((d - ramp_d(t)).abs() < 1e-6);
                let di = (ramp_i(t + h) - ramp_i(t - h)) / (2.0 * h);
                assert!((di - ramp(t)).abs() < 1e-8);
            }
        }
        // The excess over the step integrates to zero over the window.
        assert!((ramp_i(1.0) - 0.5).abs() < 1e-15);
    }

    const RING: &str = r#"
name = "t"
transition = 20.0
width = 10.0
[[segment]]
kind = "straight"
length = 100.0
[[segment]]
kind = "arc"
radius = 50.0
angle_deg = 180
turn = "left"
[[segment]]
kind = "straight"
length = 100.0
[[segment]]
kind = "arc"
radius = 50.0
angle_deg = 180
turn = "left"
"#;

    #[test]
    fn profiles_are_continuous_and_theta_integrates_kappa() {
        let spec = parse(RING, "ring").unwrap();
        let lengths: Vec<f64> = spec.segs.iter().map(|s| s.len).collect();
        let plan = Plan::new(&spec, &lengths, 0.0);
        let l = plan.length;
        assert!((l - (200.0 + 100.0 * std::f64::consts::PI)).abs() < 1e-9);
        // Continuity across every breakpoint and the seam.
        for &b in &plan.breakpoints() {
            let (a, c) = (plan.eval((b - 1e-9).max(0.0)), plan.eval((b + 1e-9).min(l)));
            assert!((a.theta - c.theta).abs() < 1e-9, "theta jump at {b}");
            assert!((a.kappa - c.kappa).abs() < 1e-9, "kappa jump at {b}");
        }
        let (a, c) = (plan.eval(0.0), plan.eval(l));
        assert!((c.theta - a.theta - std::f64::consts::TAU).abs() < 1e-12);
        assert!((a.kappa - c.kappa).abs() < 1e-15);
        // θ(s) = θ(0) + ∫κ by fine trapezoids.
        let m = 200_000;
        let mut th = plan.eval(0.0).theta;
        let mut prev = plan.eval(0.0).kappa;
        for k in 1..=m {
            let s = l * k as f64 / m as f64;
            let e = plan.eval(s);
            th += 0.5 * (prev + e.kappa) * l / m as f64;
            prev = e.kappa;
            if k % 1000 == 0 {
                assert!((th - e.theta).abs() < 1e-8, "theta mismatch at {s}");
            }
        }
    }

    #[test]
    fn symmetric_ring_closes_without_changes() {
        let (t, r) = build(RING, "ring").unwrap();
        assert!(r.closure_gap_m < 1e-9);
        assert!(
            r.initial_gap_m.iter().all(|g| g.abs() < 1e-9),
            "{:?}",
            r.initial_gap_m
        );
        assert!(t.length() > 514.0);
    }

    #[test]
    fn solve3_works() {
        let x = solve3(
            [[2.0, 0.0, 1.0], [0.0, 3.0, 0.0], [1.0, 0.0, 1.0]],
            [3.0, 3.0, 2.0],
        )
        .unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12 && (x[2] - 1.0).abs() < 1e-12
        );
    }
}
