//! A planned trajectory: time samples of the Frenet motion and its velocity-frame kinematics,
//! the planner's output and the tracking controllers' input.

/// One sample of a [`Trajectory`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TrajPoint {
    /// Time from the start of the plan \[s\].
    pub t: f64,
    /// Arc length \[m\], unwrapped (continuous, may exceed the lap length; wrap with
    /// `Track::wrap_s`).
    pub s: f64,
    /// ṡ \[m/s\].
    pub s_dot: f64,
    /// s̈ \[m/s²\].
    pub s_ddot: f64,
    /// Lateral offset n \[m\], positive left.
    pub n: f64,
    /// ṅ \[m/s\].
    pub n_dot: f64,
    /// n̈ \[m/s²\].
    pub n_ddot: f64,
    /// Speed in the road plane \[m/s\].
    pub v: f64,
    /// Velocity heading relative to the track tangent \[rad\].
    pub chi: f64,
    /// Acceleration along the velocity \[m/s²\].
    pub ax: f64,
    /// Acceleration normal to the velocity, positive left \[m/s²\].
    pub ay: f64,
    /// Path curvature \[1/m\] (= a_y / V²).
    pub kappa: f64,
}

impl TrajPoint {
    /// `a + w·(b − a)` field by field.
    pub fn lerp(a: &TrajPoint, b: &TrajPoint, w: f64) -> TrajPoint {
        let f = |x: f64, y: f64| x + w * (y - x);
        TrajPoint {
            t: f(a.t, b.t),
            s: f(a.s, b.s),
            s_dot: f(a.s_dot, b.s_dot),
            s_ddot: f(a.s_ddot, b.s_ddot),
            n: f(a.n, b.n),
            n_dot: f(a.n_dot, b.n_dot),
            n_ddot: f(a.n_ddot, b.n_ddot),
            v: f(a.v, b.v),
            chi: f(a.chi, b.chi),
            ax: f(a.ax, b.ax),
            ay: f(a.ay, b.ay),
            kappa: f(a.kappa, b.kappa),
        }
    }
}

/// A trajectory: samples at increasing times (the first at `t = 0`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectory {
    /// The samples, by increasing `t`.
    pub points: Vec<TrajPoint>,
}

impl Trajectory {
    /// Duration \[s\] (0 when empty).
    pub fn duration(&self) -> f64 {
        self.points.last().map_or(0.0, |p| p.t)
    }

    /// The sample at time `t`, linearly interpolated, clamped to the first and last sample;
    /// `None` when empty.
    pub fn sample(&self, t: f64) -> Option<TrajPoint> {
        let p = &self.points;
        let (first, last) = (p.first()?, p.last()?);
        if t <= first.t || t.is_nan() {
            return Some(*first);
        }
        if t >= last.t {
            return Some(*last);
        }
        let i = p.partition_point(|q| q.t <= t).clamp(1, p.len() - 1);
        let (a, b) = (&p[i - 1], &p[i]);
        let w = if b.t > a.t {
            (t - a.t) / (b.t - a.t)
        } else {
            0.0
        };
        Some(TrajPoint::lerp(a, b, w))
    }
}
