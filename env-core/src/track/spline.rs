//! Periodic cubic spline through a closed sequence of values (C2, interpolating), used to give
//! 2D centre lines a smooth heading and curvature.

/// A periodic cubic spline y(u) with knots `u_0 < … < u_n` where `y(u_n) = y(u_0)`.
#[derive(Debug, Clone)]
pub struct PeriodicSpline {
    u: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
}

/// Solves the cyclic tridiagonal system `a_i x_{i-1} + b_i x_i + c_i x_{i+1} = d_i` (indices mod n)
/// by the Sherman–Morrison correction of the Thomas algorithm. Needs n ≥ 3.
fn solve_cyclic(a: &[f64], b: &[f64], c: &[f64], d: &[f64]) -> Vec<f64> {
    let n = d.len();
    let gamma = -b[0];
    let mut bb = b.to_vec();
    bb[0] -= gamma;
    bb[n - 1] -= c[n - 1] * a[0] / gamma;
    let thomas = |rhs: &[f64]| -> Vec<f64> {
        let mut cp = vec![0.0; n];
        let mut dp = vec![0.0; n];
        cp[0] = c[0] / bb[0];
        dp[0] = rhs[0] / bb[0];
        for i in 1..n {
            let den = bb[i] - a[i] * cp[i - 1];
            cp[i] = if i + 1 < n { c[i] / den } else { 0.0 };
            dp[i] = (rhs[i] - a[i] * dp[i - 1]) / den;
        }
        let mut x = vec![0.0; n];
        x[n - 1] = dp[n - 1];
        for i in (0..n - 1).rev() {
            x[i] = dp[i] - cp[i] * x[i + 1];
        }
        x
    };
    let x = thomas(d);
    let mut uvec = vec![0.0; n];
    uvec[0] = gamma;
    uvec[n - 1] = c[n - 1];
    let z = thomas(&uvec);
    let fact = (x[0] + a[0] * x[n - 1] / gamma) / (1.0 + z[0] + a[0] * z[n - 1] / gamma);
    x.iter().zip(&z).map(|(xi, zi)| xi - fact * zi).collect()
}

impl PeriodicSpline {
    /// Fits the spline through `(u_i, y_i)`, `i < n`, closing with `y(u_n) = y_0` at `u_n = u_end`.
    /// `u` must be strictly increasing with `u_end > u[n-1]`, and n ≥ 3.
    pub fn new(u: &[f64], y: &[f64], u_end: f64) -> Self {
        let n = y.len();
        let mut uu = u.to_vec();
        uu.push(u_end);
        let mut yy = y.to_vec();
        yy.push(y[0]);
        let h: Vec<f64> = (0..n).map(|i| uu[i + 1] - uu[i]).collect();
        let mut a = vec![0.0; n];
        let mut b = vec![0.0; n];
        let mut c = vec![0.0; n];
        let mut d = vec![0.0; n];
        for i in 0..n {
            let hp = h[(i + n - 1) % n];
            let hi = h[i];
            a[i] = hp;
            b[i] = 2.0 * (hp + hi);
            c[i] = hi;
            let yp = yy[(i + n - 1) % n];
            d[i] = 6.0 * ((yy[i + 1] - yy[i]) / hi - (yy[i] - yp) / hp);
        }
        let mut m = solve_cyclic(&a, &b, &c, &d);
        m.push(m[0]);
        PeriodicSpline { u: uu, y: yy, m }
    }

    /// Value and first two derivatives on piece `i` at local parameter `t ∈ [0, h_i]`.
    pub fn eval_piece(&self, i: usize, t: f64) -> (f64, f64, f64) {
        let h = self.u[i + 1] - self.u[i];
        let (m0, m1, y0, y1) = (self.m[i], self.m[i + 1], self.y[i], self.y[i + 1]);
        let r = h - t;
        let v = m0 * r * r * r / (6.0 * h)
            + m1 * t * t * t / (6.0 * h)
            + (y0 / h - m0 * h / 6.0) * r
            + (y1 / h - m1 * h / 6.0) * t;
        let d1 = -m0 * r * r / (2.0 * h) + m1 * t * t / (2.0 * h) - (y0 / h - m0 * h / 6.0)
            + (y1 / h - m1 * h / 6.0);
        let d2 = m0 * r / h + m1 * t / h;
        (v, d1, d2)
    }

    /// Number of pieces.
    pub fn pieces(&self) -> usize {
        self.u.len() - 1
    }

    /// Length of piece `i` in the parameter.
    pub fn piece_len(&self, i: usize) -> f64 {
        self.u[i + 1] - self.u[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_a_periodic_function() {
        let n = 64;
        let tau = std::f64::consts::TAU;
        let u: Vec<f64> = (0..n).map(|i| i as f64 * tau / n as f64).collect();
        let y: Vec<f64> = u.iter().map(|v| v.sin()).collect();
        let sp = PeriodicSpline::new(&u, &y, tau);
        for i in 0..n {
            let h = sp.piece_len(i);
            for k in 0..5 {
                let t = h * k as f64 / 4.0;
                let (v, d1, d2) = sp.eval_piece(i, t);
                let x = u[i] + t;
                assert!((v - x.sin()).abs() < 1e-5, "value");
                assert!((d1 - x.cos()).abs() < 1e-3, "slope");
                assert!((d2 + x.sin()).abs() < 2e-2, "curvature");
            }
            // Interpolating at the knots.
            assert!((sp.eval_piece(i, 0.0).0 - y[i]).abs() < 1e-12);
        }
    }
}
