//! Reference-line smoothing with the edges kept in place.
//!
//! [`Track::smoothed`] replaces the reference line `p(s)` by the solution of the periodic
//! penalised least-squares problem
//!
//! ```text
//! minimise  ∮ |p̃(u) − p(u)|² du + λ ∮ |p̃''(u)|² du,      λ = (ℓ / 2π)⁴,
//! ```
//!
//! over closed curves `p̃`, where `u` is the arc length of the original line and `ℓ` the
//! smoothing length (the continuous periodic cubic smoothing spline). In Fourier space the
//! solution is the filter `H(ω) = 1 / (1 + λ ω⁴)`: a fourth-order low-pass whose half-gain
//! wavelength is exactly `ℓ`; features much longer than `ℓ` pass unchanged (a circle of radius
//! R shrinks by the factor `H(1/R)`), wiggles shorter than `ℓ` are removed. The problem is
//! solved exactly on an equidistant power-of-two grid in `u` (at most 1 m, never coarser than the
//! original nodes) by a radix-2 FFT, which also gives exact first and second derivatives of the
//! smoothed line, hence its heading θ, pitch μ, their derivatives and its curvature. Banking φ is
//! smoothed by the same filter. The grid becomes the new node table, `s` the new arc length.
//!
//! The edges stay where they were: the original left and right edge polylines
//! `p_i + n̂_i·w_i` are intersected (in the horizontal plane) with the new lateral ray
//! `p̃ + t·ñ` (as the reference builds its `rl_as_ref` tracks); the nearest crossing on each
//! side gives the new `w_left`, `w_right`. Where a ray misses its polyline, the old width minus the
//! lateral shift of the line is used instead.

use super::{Origin, Track, TrackNodes, frame, unwrap_angles};
use crate::error::{Error, Result};
use std::f64::consts::TAU;

/// Target spacing of the smoothing grid [m] (the grid may be finer, never coarser than this
/// unless the original nodes are coarser).
const GRID_SPACING_M: f64 = 1.0;

/// Smallest grid size (a power of two).
const MIN_GRID: usize = 64;

/// Horizontal speed `|dp̃/du|` below which the smoothed line is considered degenerate.
const MIN_SPEED: f64 = 1e-3;

#[derive(Clone, Copy, Debug, Default)]
struct C {
    re: f64,
    im: f64,
}

impl C {
    fn mul(self, o: C) -> C {
        C {
            re: self.re * o.re - self.im * o.im,
            im: self.re * o.im + self.im * o.re,
        }
    }
    fn scale(self, k: f64) -> C {
        C {
            re: self.re * k,
            im: self.im * k,
        }
    }
}

/// In-place iterative radix-2 FFT (`inverse`: conjugate twiddles, scaled by 1/n). `n` must be a
/// power of two and `tw[k] = exp(−2πik/n)` for `k < n/2`.
fn fft(a: &mut [C], tw: &[C], inverse: bool) {
    let n = a.len();
    let mut j = 0usize;
    for i in 1..n {
        let mut bit = n >> 1;
        while j & bit != 0 {
            j ^= bit;
            bit >>= 1;
        }
        j |= bit;
        if i < j {
            a.swap(i, j);
        }
    }
    let mut len = 2;
    while len <= n {
        let step = n / len;
        for start in (0..n).step_by(len) {
            for k in 0..len / 2 {
                let mut w = tw[k * step];
                if inverse {
                    w.im = -w.im;
                }
                let u = a[start + k];
                let v = a[start + k + len / 2].mul(w);
                a[start + k] = C {
                    re: u.re + v.re,
                    im: u.im + v.im,
                };
                a[start + k + len / 2] = C {
                    re: u.re - v.re,
                    im: u.im - v.im,
                };
            }
        }
        len <<= 1;
    }
    if inverse {
        let k = 1.0 / n as f64;
        for v in a.iter_mut() {
            *v = v.scale(k);
        }
    }
}

/// Two real periodic signals packed as `a + i·b`, smoothed; returns (value, first, second
/// derivative) of each, i.e. `[[a, a', a''], [b, b', b'']]`, with derivatives per unit of `u`.
fn smooth_pair(a: &[f64], b: &[f64], period: f64, lambda: f64, tw: &[C]) -> [[Vec<f64>; 3]; 2] {
    let n = a.len();
    let mut spec: Vec<C> = a.iter().zip(b).map(|(&re, &im)| C { re, im }).collect();
    fft(&mut spec, tw, false);
    // Signed angular frequency of bin k; the Nyquist bin gets no odd derivative (keeps real
    // signals real).
    let omega = |k: usize| {
        let kk = if k <= n / 2 {
            k as f64
        } else {
            k as f64 - n as f64
        };
        TAU * kk / period
    };
    let mut out: [[Vec<f64>; 3]; 2] = Default::default();
    let [out_a, out_b] = &mut out;
    for (order, (oa, ob)) in out_a.iter_mut().zip(out_b.iter_mut()).enumerate() {
        let mut s: Vec<C> = spec
            .iter()
            .enumerate()
            .map(|(k, &c)| {
                let w = omega(k);
                let h = 1.0 / (1.0 + lambda * w.powi(4));
                let c = c.scale(h);
                match order {
                    0 => c,
                    1 if k == n / 2 => C::default(),
                    // multiply by iω
                    1 => C {
                        re: -c.im * w,
                        im: c.re * w,
                    },
                    _ => c.scale(-w * w),
                }
            })
            .collect();
        fft(&mut s, tw, true);
        *oa = s.iter().map(|c| c.re).collect();
        *ob = s.iter().map(|c| c.im).collect();
    }
    out
}

/// Old edge polylines (world points) of a track, rows `0..N` (closing row excluded).
fn edge_polylines(t: &Track) -> (Vec<[f64; 3]>, Vec<[f64; 3]>) {
    let n = t.nodes();
    let rows = n.len() - 1;
    let mut left = Vec::with_capacity(rows);
    let mut right = Vec::with_capacity(rows);
    for i in 0..rows {
        let nh = frame(n.theta[i], n.mu[i], n.phi[i])[1];
        let at = |w: f64| [n.x[i] + w * nh[0], n.y[i] + w * nh[1], n.z[i] + w * nh[2]];
        left.push(at(n.w_left[i]));
        right.push(at(n.w_right[i]));
    }
    (left, right)
}

/// Signed ray parameters `t` at which `q + t·d` (xy plane) crosses the closed polyline `poly`
/// on the segments `first, first+1, …` (`count` of them, indices modulo its length).
fn ray_crossings(
    q: [f64; 2],
    d: [f64; 2],
    poly: &[[f64; 3]],
    first: usize,
    count: usize,
    mut visit: impl FnMut(f64),
) {
    let m = poly.len();
    for j in 0..count {
        let i0 = (first + j) % m;
        let i1 = (i0 + 1) % m;
        let a = [poly[i0][0], poly[i0][1]];
        let e = [poly[i1][0] - a[0], poly[i1][1] - a[1]];
        let den = d[0] * e[1] - d[1] * e[0];
        if den.abs() < 1e-12 {
            continue;
        }
        let r = [a[0] - q[0], a[1] - q[1]];
        let t = (r[0] * e[1] - r[1] * e[0]) / den;
        let v = (r[0] * d[1] - r[1] * d[0]) / den;
        if (-1e-9..=1.0 + 1e-9).contains(&v) {
            visit(t);
        }
    }
}

impl Track {
    /// The same track with its reference line smoothed over a length scale of `length_m` metres
    /// and its edges kept where they are (see the [module documentation](self)).
    ///
    /// The reference line is the periodic cubic smoothing spline of the original one (half gain
    /// at wavelength `length_m`, exact on an equidistant grid of at most 1 m); θ, μ and their
    /// derivatives follow from its exact derivatives, φ is smoothed alike, Ω is recomputed
    /// ([`TrackNodes::omega_from_euler`]) and `s` is the new arc length. The new widths are the
    /// distances along the new lateral direction to the original edge polylines. The name is
    /// kept. Deterministic; O(N log N) plus the edge intersections.
    ///
    /// Errors ([`Error::Invalid`]) when `length_m` is not finite and positive, or when the result
    /// is not a valid track (e.g. the smoothed line leaves the road: use a shorter length).
    pub fn smoothed(&self, length_m: f64) -> Result<Track> {
        if !(length_m.is_finite() && length_m > 0.0) {
            return Err(Error::invalid(format!(
                "track smoothing length must be finite and > 0 m, got {length_m}"
            )));
        }
        let period = self.length();
        let segs = self.n_segments();
        let n = ((period / GRID_SPACING_M).ceil() as usize)
            .max(segs)
            .max(MIN_GRID)
            .next_power_of_two();
        let du = period / n as f64;
        let tw: Vec<C> = (0..n / 2)
            .map(|k| {
                let (s, c) = (-TAU * k as f64 / n as f64).sin_cos();
                C { re: c, im: s }
            })
            .collect();
        let mut xs = vec![0.0; n];
        let mut ys = vec![0.0; n];
        let mut zs = vec![0.0; n];
        let mut phis = vec![0.0; n];
        for k in 0..n {
            let t = self.sample(k as f64 * du);
            (xs[k], ys[k], zs[k], phis[k]) = (t.x, t.y, t.z, t.phi);
        }
        let lambda = (length_m / TAU).powi(4);
        let [[x, x1, x2], [y, y1, y2]] = smooth_pair(&xs, &ys, period, lambda, &tw);
        let [[z, z1, z2], [phi, phi1, _]] = smooth_pair(&zs, &phis, period, lambda, &tw);

        let mut nodes = TrackNodes::with_rows(n + 1);
        let mut speed = vec![0.0; n];
        for k in 0..n {
            let h = x1[k].hypot(y1[k]);
            if h.is_nan() || h <= MIN_SPEED {
                return Err(Error::invalid(format!(
                    "smoothing {} over {length_m} m degenerates the reference line near s = {:.1} m; use a shorter length",
                    self.name(),
                    k as f64 * du
                )));
            }
            let h1 = (x1[k] * x2[k] + y1[k] * y2[k]) / h;
            let sp2 = h * h + z1[k] * z1[k];
            let sp = sp2.sqrt();
            speed[k] = sp;
            nodes.x[k] = x[k];
            nodes.y[k] = y[k];
            nodes.z[k] = z[k];
            nodes.theta[k] = y1[k].atan2(x1[k]);
            nodes.mu[k] = (-z1[k]).atan2(h);
            nodes.phi[k] = phi[k];
            nodes.dtheta[k] = (x1[k] * y2[k] - y1[k] * x2[k]) / (h * h) / sp;
            nodes.dmu[k] = (-z2[k] * h + z1[k] * h1) / sp2 / sp;
            nodes.dphi[k] = phi1[k] / sp;
        }
        // New arc length: trapezoid rule on the periodic grid (exact total for a band-limited
        // speed).
        for k in 1..=n {
            nodes.s[k] = nodes.s[k - 1] + 0.5 * du * (speed[k - 1] + speed[k % n]);
        }

        // Widths: the new lateral rays against the old edge polylines.
        let (left, right) = edge_polylines(self);
        let reach = 3.0 * self.max_half_width() + 2.0 * length_m + 10.0;
        let t_max = 3.0 * self.max_half_width() + 10.0;
        let mean_ds = period / segs as f64;
        let count = ((2.0 * reach / mean_ds).ceil() as usize + 2).min(segs);
        for k in 0..n {
            if k % 64 == 0 {
                crate::cancel::check("the track smoothing")?;
            }
            let u = k as f64 * du;
            let f = frame(nodes.theta[k], nodes.mu[k], nodes.phi[k]);
            let nh = f[1];
            let q = [nodes.x[k], nodes.y[k]];
            let d = [nh[0], nh[1]];
            let (first, _) = self.locate(self.wrap_s(u - reach));
            let (mut best_l, mut best_r) = (f64::INFINITY, f64::NEG_INFINITY);
            ray_crossings(q, d, &left, first, count, |t| {
                if t > 0.0 && t < best_l && t <= t_max {
                    best_l = t;
                }
            });
            ray_crossings(q, d, &right, first, count, |t| {
                if t < 0.0 && t > best_r && t >= -t_max {
                    best_r = t;
                }
            });
            // Fallback: old width minus the lateral shift of the reference line.
            let fallback = |w_old: f64| {
                let (p, [_, n_old, _]) = self.point_frame(u);
                let shift = (nodes.x[k] - p[0]) * n_old[0]
                    + (nodes.y[k] - p[1]) * n_old[1]
                    + (nodes.z[k] - p[2]) * n_old[2];
                w_old - shift
            };
            nodes.w_left[k] = if best_l.is_finite() {
                best_l
            } else {
                fallback(self.w_left(u))
            };
            nodes.w_right[k] = if best_r.is_finite() {
                best_r
            } else {
                fallback(self.w_right(u))
            };
            if !(nodes.w_left[k] > 0.0 && nodes.w_right[k] < 0.0) {
                return Err(Error::invalid(format!(
                    "smoothing {} over {length_m} m moves the reference line off the road near s = {:.1} m (w_left = {:.3}, w_right = {:.3}); use a shorter length",
                    self.name(),
                    u,
                    nodes.w_left[k],
                    nodes.w_right[k]
                )));
            }
        }

        // Closing row = row 0 (θ one full turn on, fixed by the unwrap).
        for col in [
            &mut nodes.x,
            &mut nodes.y,
            &mut nodes.z,
            &mut nodes.theta,
            &mut nodes.mu,
            &mut nodes.phi,
            &mut nodes.dtheta,
            &mut nodes.dmu,
            &mut nodes.dphi,
            &mut nodes.w_right,
            &mut nodes.w_left,
        ] {
            col[n] = col[0];
        }
        unwrap_angles(&mut nodes.theta);
        nodes.omega_from_euler();
        let origin = Origin::named(format!("{} (smoothed over {length_m} m)", self.name()));
        Track::from_nodes(self.name(), nodes, origin).map_err(|e| {
            Error::invalid(format!(
                "smoothing {} over {length_m} m gives an invalid track: {e}",
                self.name()
            ))
        })
    }
}
