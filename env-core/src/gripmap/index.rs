//! The index arithmetic of the look-up, shared by the scalar and the batch paths.
//!
//! Everything is done in `f64` with select-style clamps (no float→int conversions with
//! saturation fix-ups, no libm calls), so the batch loop vectorises: rounding uses the
//! `(x + 1.5·2⁵²) − 1.5·2⁵²` trick and the final integer is read from the mantissa bits of
//! `idx + 2⁵²`. The estimate `r = round(x/Δ)` is exact up to one cell and is corrected with one
//! exact comparison against the cell edge `r·Δ`, so a point exactly on an edge always belongs to
//! the cell above it, whatever the rounding of the reciprocal.

use super::Grid;

/// 1.5·2⁵²: adding and subtracting it rounds to the nearest integer for |x| < 2⁵¹.
const ROUND: f64 = 6_755_399_441_055_744.0;
/// 2⁵²: `(x + 2⁵²).to_bits() − (2⁵²).to_bits() = x` for integers `0 ≤ x < 2⁵²`.
const TWO52: f64 = 4_503_599_627_370_496.0;

/// Precomputed constants of the index formula (reciprocals for the hot loops).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Indexer {
    pub s_max: f64,
    pub inv_s_max: f64,
    pub ds: f64,
    pub inv_ds: f64,
    pub w_max: f64,
    pub dn: f64,
    pub inv_dn: f64,
    /// `s_dim − 1` as f64.
    pub i_max: f64,
    /// `N − 1` as f64.
    pub j_max: f64,
    /// `N` as f64.
    pub n_lat: f64,
}

/// `x` if `x > lo`, else `lo` (NaN → `lo`).
#[inline(always)]
fn at_least(x: f64, lo: f64) -> f64 {
    if x > lo { x } else { lo }
}

/// `x` if `x < hi`, else `hi`.
#[inline(always)]
fn at_most(x: f64, hi: f64) -> f64 {
    if x < hi { x } else { hi }
}

/// Nearest integer (ties to even) for |x| < 2⁵¹; larger values pass through.
#[inline(always)]
pub(super) fn round(x: f64) -> f64 {
    (x + ROUND) - ROUND
}

/// `⌊x⌋` for |x| < 2⁵¹ (NaN stays NaN).
#[inline(always)]
pub(super) fn floor(x: f64) -> f64 {
    let r = round(x);
    if r > x { r - 1.0 } else { r }
}

/// An integer-valued `x ∈ [0, 2⁵²)` as usize.
#[inline(always)]
pub(super) fn to_usize(x: f64) -> usize {
    ((x + TWO52).to_bits() - TWO52.to_bits()) as usize
}

impl Indexer {
    pub fn new(g: &Grid) -> Self {
        let s_dim = g.s_dim.max(1);
        let n_lat = (2 * g.n_dim).max(2);
        let ds = g.s_max / s_dim as f64;
        let dn = g.w_max / g.n_dim.max(1) as f64;
        Indexer {
            s_max: g.s_max,
            inv_s_max: 1.0 / g.s_max,
            ds,
            inv_ds: 1.0 / ds,
            w_max: g.w_max,
            dn,
            inv_dn: 1.0 / dn,
            i_max: (s_dim - 1) as f64,
            j_max: (n_lat - 1) as f64,
            n_lat: n_lat as f64,
        }
    }

    /// `s` reduced into `[0, s_max)`; exactly `s` when `s` is already in range, and the same as
    /// `s.rem_euclid(s_max)` (with `s_max` mapped to 0) for `s ∈ [−2.5·s_max, 2.5·s_max)`.
    #[inline(always)]
    pub fn wrap(&self, s: f64) -> f64 {
        let k = round(s * self.inv_s_max);
        let w = s - k * self.s_max;
        let w = if w < 0.0 { w + self.s_max } else { w };
        if w >= self.s_max { w - self.s_max } else { w }
    }

    /// Row index (as f64) of an already wrapped `w`.
    #[inline(always)]
    pub fn i_of_wrapped(&self, w: f64) -> f64 {
        let r = round(w * self.inv_ds);
        let r = if r * self.ds > w { r - 1.0 } else { r };
        at_most(at_least(r, 0.0), self.i_max)
    }

    /// Column index (as f64) of `n`.
    #[inline(always)]
    pub fn j_of(&self, n: f64) -> f64 {
        let u = n + self.w_max;
        let r = round(u * self.inv_dn);
        let r = if r * self.dn > u { r - 1.0 } else { r };
        at_most(at_least(r, 0.0), self.j_max)
    }

    /// `(i, j)` of `(s, n)`.
    #[inline(always)]
    pub fn ij(&self, s: f64, n: f64) -> (usize, usize) {
        (
            to_usize(self.i_of_wrapped(self.wrap(s))),
            to_usize(self.j_of(n)),
        )
    }

    /// Flat cell index `i·N + j` of `(s, n)` within one channel.
    #[inline(always)]
    pub fn flat(&self, s: f64, n: f64) -> usize {
        let fi = self.i_of_wrapped(self.wrap(s));
        let fj = self.j_of(n);
        to_usize(fi * self.n_lat + fj)
    }
}

/// Points per block of the batch kernel (indices first, then the gathers).
const BLOCK: usize = 64;

#[inline(always)]
fn batch_kernel(ix: &Indexer, ch: &[f64], s: &[f64], n: &[f64], out: &mut [f64]) {
    let last = ch.len().saturating_sub(1);
    let mut idx = [0usize; BLOCK];
    for ((sb, nb), ob) in s
        .chunks(BLOCK)
        .zip(n.chunks(BLOCK))
        .zip(out.chunks_mut(BLOCK))
    {
        let m = sb.len().min(nb.len()).min(ob.len());
        for ((d, &a), &b) in idx[..m].iter_mut().zip(sb).zip(nb) {
            *d = ix.flat(a, b);
        }
        for (o, &k) in ob.iter_mut().zip(&idx[..m]) {
            *o = ch[k.min(last)];
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,avx512dq,avx2")]
fn batch_avx512(ix: &Indexer, ch: &[f64], s: &[f64], n: &[f64], out: &mut [f64]) {
    batch_kernel(ix, ch, s, n, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn batch_avx2(ix: &Indexer, ch: &[f64], s: &[f64], n: &[f64], out: &mut [f64]) {
    batch_kernel(ix, ch, s, n, out)
}

/// `out[k] = ch[flat(s[k], n[k])]` (slices of equal length, `ch` non-empty), using the widest
/// vector unit the CPU has. Every path performs the same IEEE operations, so the results are
/// bit-identical to the scalar look-up.
pub(super) fn batch(ix: &Indexer, ch: &[f64], s: &[f64], n: &[f64], out: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
            && std::arch::is_x86_feature_detected!("avx512dq")
            && std::arch::is_x86_feature_detected!("avx2")
        {
            // SAFETY: the CPU supports every feature the function is compiled for (checked above).
            return unsafe { batch_avx512(ix, ch, s, n, out) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked above).
            return unsafe { batch_avx2(ix, ch, s, n, out) };
        }
    }
    batch_kernel(ix, ch, s, n, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_batch_path_matches_the_scalar_lookup() {
        let g = Grid::new(1234.5, 617, 7, 6.5).unwrap();
        let ix = Indexer::new(&g);
        let ch: Vec<f64> = (0..g.n_cells()).map(|k| k as f64).collect();
        let mut x = 0x9e37_79b9_7f4a_7c15u64;
        let mut r = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut s: Vec<f64> = (0..1000).map(|_| (r() * 4.0 - 1.5) * g.s_max).collect();
        let mut n: Vec<f64> = (0..1000).map(|_| (r() * 3.0 - 1.5) * g.w_max).collect();
        s.extend([
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            0.0,
            g.s_max,
            -0.0,
            1e300,
        ]);
        n.extend([
            0.0,
            f64::NAN,
            1e300,
            -1e300,
            g.w_max,
            -g.w_max,
            f64::INFINITY,
        ]);
        let want: Vec<f64> = s.iter().zip(&n).map(|(&a, &b)| ch[ix.flat(a, b)]).collect();
        let mut out = vec![f64::NAN; s.len()];
        batch_kernel(&ix, &ch, &s, &n, &mut out);
        assert_eq!(out, want);
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx2") {
                out.fill(f64::NAN);
                // SAFETY: AVX2 is available (checked).
                unsafe { batch_avx2(&ix, &ch, &s, &n, &mut out) };
                assert_eq!(out, want);
            }
            out.fill(f64::NAN);
            batch(&ix, &ch, &s, &n, &mut out);
            assert_eq!(out, want);
        }
    }
}
