//! World → Frenet projection: robust global search and a warm-started local search.

use super::Track;

/// Frenet coordinates of a world point: arc length `s`, lateral offset `n` (left positive) and
/// height `h` above the road surface along its normal b.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Frenet {
    /// Arc length in `[0, length)` [m].
    pub s: f64,
    /// Lateral offset, positive to the left [m].
    pub n: f64,
    /// Height above the ribbon along its normal [m].
    pub h: f64,
}

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// How far (in segments) the warm-started search walks before falling back to the global one.
const LOCAL_WALK: usize = 64;
/// A warm-started answer is accepted when it lies at most this far outside the track edges [m].
const LOCAL_ACCEPT_OUTSIDE: f64 = 2.0;

impl Track {
    /// f(s) = (X − p(s))·t(s): zero where X lies in the normal plane of the reference line.
    #[inline]
    fn tangential(&self, x: [f64; 3], i: usize, w: f64) -> f64 {
        let (p, [t, _, _]) = self.point_frame_at(i, w);
        dot(sub(x, p), t)
    }

    #[inline]
    fn node_tangential(&self, x: [f64; 3], i: usize) -> f64 {
        let n = self.nodes();
        let p = [n.x[i], n.y[i], n.z[i]];
        dot(sub(x, p), self.node_t[i])
    }

    /// Root of f on segment `i`, given f(0) = fa ≥ 0 > f(1) = fb (Illinois false position).
    fn solve_segment(&self, x: [f64; 3], i: usize, fa: f64, fb: f64) -> (Frenet, f64) {
        let (mut a, mut b, mut fa, mut fb) = (0.0f64, 1.0f64, fa, fb);
        let seg = self.nodes().s[i + 1] - self.nodes().s[i];
        let mut w = 0.0;
        let mut side = 0i8;
        if fa == 0.0 {
            w = 0.0;
        } else {
            for _ in 0..100 {
                w = (a * fb - b * fa) / (fb - fa);
                if !(w > a && w < b) {
                    w = 0.5 * (a + b);
                }
                let fw = self.tangential(x, i, w);
                if fw == 0.0 || (b - a) * seg < 1e-10 {
                    break;
                }
                if (fw > 0.0) == (fa > 0.0) {
                    a = w;
                    fa = fw;
                    if side == 1 {
                        fb *= 0.5;
                    }
                    side = 1;
                } else {
                    b = w;
                    fb = fw;
                    if side == -1 {
                        fa *= 0.5;
                    }
                    side = -1;
                }
                if fw.abs() < 1e-12 {
                    break;
                }
            }
        }
        let (p, [_, nh, bn]) = self.point_frame_at(i, w);
        let d = sub(x, p);
        let s = self.nodes().s[i] + w * seg;
        let fr = Frenet {
            s: if s >= self.length() {
                s - self.length()
            } else {
                s
            },
            n: dot(d, nh),
            h: dot(d, bn),
        };
        // Distance from X to the ribbon (its lateral extent), the score of this candidate.
        let wl = self.nodes().w_left[i] + w * (self.nodes().w_left[i + 1] - self.nodes().w_left[i]);
        let wr =
            self.nodes().w_right[i] + w * (self.nodes().w_right[i + 1] - self.nodes().w_right[i]);
        let outside = (fr.n - wl).max(wr - fr.n).max(0.0);
        (fr, (outside * outside + fr.h * fr.h).sqrt())
    }

    /// World → Frenet by global projection: every segment whose normal plane sweeps over X is
    /// solved, and the candidate nearest to the ribbon wins (robust on hairpins and crossings).
    pub fn to_frenet(&self, x: [f64; 3]) -> Frenet {
        let last = self.n_segments();
        let mut best: Option<(Frenet, f64)> = None;
        let mut f_prev = self.node_tangential(x, 0);
        for i in 0..last {
            let f_next = self.node_tangential(x, i + 1);
            if f_prev >= 0.0 && f_next < 0.0 {
                let cand = self.solve_segment(x, i, f_prev, f_next);
                if best.is_none_or(|b| cand.1 < b.1) {
                    best = Some(cand);
                }
            }
            f_prev = f_next;
        }
        match best {
            Some((f, _)) => f,
            None => self.nearest_node(x),
        }
    }

    /// World → Frenet warm-started from `s_guess` (e.g. the car's last s): walks along the
    /// reference line from the guess and falls back to [`Track::to_frenet`] when the local
    /// answer is not on (or within 2 m of) the track.
    pub fn to_frenet_near(&self, x: [f64; 3], s_guess: f64) -> Frenet {
        let last = self.n_segments();
        let (mut i, _) = self.locate(self.wrap_s(s_guess));
        let mut fa = self.node_tangential(x, i);
        let mut fb = self.node_tangential(x, i + 1);
        for _ in 0..LOCAL_WALK {
            if fa >= 0.0 && fb < 0.0 {
                let (f, score) = self.solve_segment(x, i, fa, fb);
                if score <= LOCAL_ACCEPT_OUTSIDE {
                    return f;
                }
                break;
            }
            if fb >= 0.0 {
                // Root lies ahead.
                i = if i + 1 == last { 0 } else { i + 1 };
                fa = self.node_tangential(x, i);
                fb = self.node_tangential(x, i + 1);
            } else {
                i = if i == 0 { last - 1 } else { i - 1 };
                fa = self.node_tangential(x, i);
                fb = self.node_tangential(x, i + 1);
            }
        }
        self.to_frenet(x)
    }

    fn nearest_node(&self, x: [f64; 3]) -> Frenet {
        let n = self.nodes();
        let mut best = (0usize, f64::INFINITY);
        for i in 0..self.n_segments() {
            let d = sub(x, [n.x[i], n.y[i], n.z[i]]);
            let d2 = dot(d, d);
            if d2 < best.1 {
                best = (i, d2);
            }
        }
        let (p, [_, nh, b]) = self.point_frame_at(best.0, 0.0);
        let d = sub(x, p);
        Frenet {
            s: n.s[best.0],
            n: dot(d, nh),
            h: dot(d, b),
        }
    }
}
