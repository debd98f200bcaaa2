//! Physical plausibility of a track, checked before anything is sized by it: the limits below
//! bound every coordinate, width, rate and the lap length, so that a file with absurd numbers
//! is a clear error naming the line and the column instead of a huge allocation later (a
//! resampling per metre, a grid per cell); the reference line may not cross itself, except
//! over or under a bridge; and it may not turn tighter than the road is wide on the inside of
//! the turn, where the Frenet frame would fold.

/// Largest lap length of a track that is resampled from a centre line or built from segments
/// [m] (racetrack-database files, procedural TOML: a node per metre or so): the longest
/// circuits raced are about 25 km (the Nürburgring's combined layout); 100 km leaves room.
pub const MAX_LENGTH_M: f64 = 100_000.0;
/// Largest lap length of a track given node by node [m] (TUM files, `Track::circle`: their
/// size is the file's; 10⁸ m admits the test "planes", circles of 10⁶ m radius).
pub const MAX_NODE_LENGTH_M: f64 = 1.0e8;
/// Smallest lap length [m].
pub const MIN_LENGTH_M: f64 = 10.0;
/// Largest absolute coordinate [m] (a local metric frame; 10 000 km from its origin).
pub const MAX_COORD_M: f64 = 1.0e7;
/// Largest distance from the reference line to an edge [m].
pub const MAX_HALF_WIDTH_M: f64 = 200.0;
/// Largest rotation rate of the ribbon frame about any axis [rad/m] (a 1 m radius).
pub const MAX_RATE_RAD_M: f64 = 1.0;
/// Two pieces of the reference line that cross in plan view are a self-crossing unless their
/// heights there differ by more than this [m] (a bridge).
pub const BRIDGE_CLEARANCE_M: f64 = 2.0;

/// How far inside the edges the Frenet frame must stay regular [m]: a car's centre stays about
/// half its width (the AV21: 0.96 m) inside the road, so a reference line may turn as tightly as
/// the road's inner half-width less this.
pub const EDGE_CLEARANCE_M: f64 = 1.0;

/// The first node where the ribbon folds on the inside of a turn: the frame's scale factor
/// `1 − n·Ω_z` reaches zero at a lateral offset `n` that a car's centre can take (up to
/// [`EDGE_CLEARANCE_M`] inside the inner edge), i.e. `|Ω_z|·(w_inner − EDGE_CLEARANCE_M) ≥ 1`
/// with `w_inner` the distance to the edge on the side the line turns to. Returns the node and
/// the two lengths (turn radius `1/|Ω_z|`, inner half-width).
pub fn folded_node(omega_z: &[f64], w_left: &[f64], w_right: &[f64]) -> Option<(usize, f64, f64)> {
    omega_z
        .iter()
        .zip(w_left.iter().zip(w_right))
        .enumerate()
        .find_map(|(i, (&oz, (&wl, &wr)))| {
            let inner = if oz > 0.0 { wl } else { -wr };
            (oz.abs() * (inner - EDGE_CLEARANCE_M) >= 1.0).then_some((i, 1.0 / oz.abs(), inner))
        })
}

/// Whether `v` is a plausible coordinate.
pub fn coordinate_ok(v: f64) -> bool {
    v.is_finite() && v.abs() <= MAX_COORD_M
}

/// The first pair of non-neighbouring segments `(i, j)`, `i < j`, of the closed polyline
/// `(x, y, z)` (rows `0..=N`, the last repeating the first) that cross in plan view at heights
/// closer than [`BRIDGE_CLEARANCE_M`]; none for a simple loop. Segments are bucketed on a
/// uniform grid, so the cost is linear in the rows for a track-like shape.
pub fn self_crossing(x: &[f64], y: &[f64], z: &[f64]) -> Option<(usize, usize)> {
    let n_seg = x.len().saturating_sub(1);
    if n_seg < 4 {
        return None;
    }
    let (mut x0, mut y0, mut x1, mut y1) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    let mut total = 0.0;
    for i in 0..n_seg {
        x0 = x0.min(x[i]);
        y0 = y0.min(y[i]);
        x1 = x1.max(x[i]);
        y1 = y1.max(y[i]);
        total += (x[i + 1] - x[i]).hypot(y[i + 1] - y[i]);
    }
    // About four segments a cell along the line, at most ~4·10⁶ cells.
    let extent = (x1 - x0).max(y1 - y0).max(1e-9);
    let cell = (4.0 * total / n_seg as f64).max(extent / 2000.0).max(1e-9);
    let nx = ((x1 - x0) / cell).floor() as usize + 1;
    let ny = ((y1 - y0) / cell).floor() as usize + 1;
    let cx = |v: f64| (((v - x0) / cell).floor().max(0.0) as usize).min(nx - 1);
    let cy = |v: f64| (((v - y0) / cell).floor().max(0.0) as usize).min(ny - 1);
    let span = |i: usize| {
        let (a, b) = (cx(x[i].min(x[i + 1])), cx(x[i].max(x[i + 1])));
        let (c, d) = (cy(y[i].min(y[i + 1])), cy(y[i].max(y[i + 1])));
        (a, b, c, d)
    };
    let mut cells: std::collections::HashMap<usize, Vec<u32>> = std::collections::HashMap::new();
    for i in 0..n_seg {
        let (a, b, c, d) = span(i);
        for iy in c..=d {
            for ix in a..=b {
                cells.entry(iy * nx + ix).or_default().push(i as u32);
            }
        }
    }
    let neighbours = |i: usize, j: usize| j - i <= 1 || (i == 0 && j == n_seg - 1);
    let mut best: Option<(usize, usize)> = None;
    for segs in cells.values() {
        for (k, &i) in segs.iter().enumerate() {
            for &j in &segs[k + 1..] {
                let (i, j) = (i.min(j) as usize, i.max(j) as usize);
                if neighbours(i, j) || best.is_some_and(|b| b <= (i, j)) {
                    continue;
                }
                if let Some((ti, tj)) = crossing(x, y, i, j) {
                    let zi = z[i] + ti * (z[i + 1] - z[i]);
                    let zj = z[j] + tj * (z[j + 1] - z[j]);
                    if (zi - zj).abs() <= BRIDGE_CLEARANCE_M {
                        best = Some((i, j));
                    }
                }
            }
        }
    }
    best
}

/// Where segments `i` and `j` cross properly in plan view (their parameters in [0, 1]).
fn crossing(x: &[f64], y: &[f64], i: usize, j: usize) -> Option<(f64, f64)> {
    let (px, py) = (x[i], y[i]);
    let (rx, ry) = (x[i + 1] - px, y[i + 1] - py);
    let (qx, qy) = (x[j], y[j]);
    let (sx, sy) = (x[j + 1] - qx, y[j + 1] - qy);
    let den = rx * sy - ry * sx;
    if den.abs() <= 1e-12 * (rx.hypot(ry) * sx.hypot(sy)).max(1e-300) {
        return None; // parallel
    }
    let (dx, dy) = (qx - px, qy - py);
    let t = (dx * sy - dy * sx) / den;
    let u = (dx * ry - dy * rx) / den;
    ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&u)).then_some((t, u))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let a = |k: usize| std::f64::consts::TAU * k as f64 / n as f64;
        let x = (0..=n).map(|k| 100.0 * a(k).cos()).collect();
        let y = (0..=n).map(|k| 100.0 * a(k).sin()).collect();
        (x, y, vec![0.0; n + 1])
    }

    /// The fold test takes the inner side of each turn: a left turn of radius 8 m folds with
    /// 9.5 m of road to its left, not with 9.5 m to its right; 1 m short of the fold is fine.
    #[test]
    fn the_ribbon_folds_only_on_the_inside_of_a_tight_turn() {
        let k = 1.0 / 8.0;
        assert_eq!(
            folded_node(&[0.0, k], &[9.5, 9.5], &[-3.0, -3.0]),
            Some((1, 8.0, 9.5))
        );
        assert_eq!(folded_node(&[0.0, -k], &[9.5, 9.5], &[-3.0, -3.0]), None);
        assert_eq!(folded_node(&[-k], &[3.0], &[-9.0]), Some((0, 8.0, 9.0)));
        assert_eq!(folded_node(&[k, -k], &[8.9, 2.0], &[-2.0, -8.9]), None);
        assert_eq!(folded_node(&[0.0; 3], &[200.0; 3], &[-200.0; 3]), None);
    }

    #[test]
    fn a_circle_is_simple_and_a_figure_eight_crosses_unless_bridged() {
        let (x, y, z) = circle(200);
        assert_eq!(self_crossing(&x, &y, &z), None);
        // A figure eight: x = sin 2a, y = sin a, crossing at the origin (between nodes).
        let n = 400;
        let a = |k: usize| std::f64::consts::TAU * (k as f64 + 0.5) / n as f64;
        let x: Vec<f64> = (0..=n).map(|k| 100.0 * (2.0 * a(k)).sin()).collect();
        let y: Vec<f64> = (0..=n).map(|k| 100.0 * a(k).sin()).collect();
        assert!(self_crossing(&x, &y, &vec![0.0; n + 1]).is_some());
        // The same with the pass through the middle 8 m higher: a bridge.
        let hump: Vec<f64> = (0..=n)
            .map(|k| {
                if (n / 4..3 * n / 4).contains(&k) {
                    8.0
                } else {
                    0.0
                }
            })
            .collect();
        assert_eq!(self_crossing(&x, &y, &hump), None);
    }

    #[test]
    fn a_shuffled_loop_crosses_itself() {
        let (mut x, mut y, z) = circle(60);
        x.swap(10, 40);
        y.swap(10, 40);
        assert!(self_crossing(&x, &y, &z).is_some());
    }
}
