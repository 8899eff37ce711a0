//! Branch-free `exp`, `ln` and `sin`/`cos` for the batch engine's hot loops.
//!
//! libm's `exp` and `log` are calls the compiler cannot vectorise; these are straight-line
//! code (range reduction, a polynomial, an exponent built from bits, selects for the
//! special values) that LLVM turns into SIMD when a loop applies them to a slice.
//!
//! Each comes in two forms: [`exp`], [`ln`], [`sin_cos_turns`] with separate multiplies
//! and adds (fast on any CPU), and [`exp_fma`], [`ln_fma`], [`sin_cos_turns_fma`] with
//! fused multiply-adds (`f64::mul_add`: half the instructions where the code is compiled
//! for FMA, as the batch engine's AVX2 path is; a slow library call elsewhere). The two
//! forms round differently in the last bit.
//!
//! **Stability.** This module is public API under semver: the six functions, their domains
//! and the accuracy bounds below are kept; their last bits may change in a minor version
//! (before 1.0), which `tests/value_stability.rs` would show.
//!
//! Accuracy (tested in `tests/fastmath.rs` against `f64::exp` and `f64::ln`):
//! - [`exp`]: relative error below 1e-15 for every `x` in [-708, 709.7] (normal results);
//!   `exp(x)` is 0 for `x < -745.2` and for `-inf`, `+inf` above 709.79, NaN for NaN.
//!   Between -745 and -708 the result is subnormal and only absolutely accurate.
//! - [`ln`]: relative error below 1e-15 for every positive finite `x`, subnormals
//!   included; `ln(0) = -inf`, `ln(+inf) = +inf`, NaN for negative `x` and NaN.
//! - [`sin_cos_turns`]: absolute error below 1e-15 (used by Box-Muller, where the angle is a
//!   uniform fraction of a turn).

#![forbid(unsafe_code)]

const LN2_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000); // ln 2 with 21 low bits zero
const LN2_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76); // ln 2 - LN2_HI
const LOG2_E: f64 = std::f64::consts::LOG2_E;
/// 2^52.
const TWO52: f64 = 4_503_599_627_370_496.0;
/// 1.5 * 2^52: adding it rounds to the nearest integer (ties to even) and leaves that
/// integer in the low mantissa bits.
const SHIFTER: f64 = 6_755_399_441_055_744.0;

/// `2^k` for an integer `k` in [-1022, 1023], built from bits.
#[inline(always)]
fn pow2i(k: i64) -> f64 {
    f64::from_bits((k.wrapping_add(1023) as u64) << 52)
}

/// `c[0] x^(K-1) + c[1] x^(K-2) + ... + c[K-1]` by Horner's rule, highest coefficient
/// first (unrolled: `K` is a constant).
#[inline(always)]
fn horner<A: Arith, const K: usize>(x: f64, c: &[f64; K]) -> f64 {
    let mut p = c[0];
    for &ci in &c[1..] {
        p = A::madd(p, x, ci);
    }
    p
}

/// `c[0] x^11 + c[1] x^10 + ... + c[11]` by Estrin's scheme: pairs in `x`, then in `x^2`,
/// then Horner in `x^4`: a dependency chain of 5 operations instead of Horner's 11, for
/// two more multiplies (the weights' `exp` runs once per particle and step).
#[inline(always)]
fn estrin12<A: Arith>(x: f64, c: &[f64; 12]) -> f64 {
    let x2 = x * x;
    let x4 = x2 * x2;
    let p: [f64; 6] = std::array::from_fn(|k| A::madd(c[2 * k], x, c[2 * k + 1]));
    let q: [f64; 3] = std::array::from_fn(|j| A::madd(p[2 * j], x2, p[2 * j + 1]));
    A::madd(A::madd(q[0], x4, q[1]), x4, q[2])
}

/// exp: Taylor to degree 13 (`p` of `1 + r + r^2 p(r)`), remainder below 4e-18 relative
/// on |r| <= ln(2)/2.
const EXP_SERIES: [f64; 12] = [
    1.0 / 6_227_020_800.0,
    1.0 / 479_001_600.0,
    1.0 / 39_916_800.0,
    1.0 / 3_628_800.0,
    1.0 / 362_880.0,
    1.0 / 40_320.0,
    1.0 / 5_040.0,
    1.0 / 720.0,
    1.0 / 120.0,
    1.0 / 24.0,
    1.0 / 6.0,
    0.5,
];
/// ln m = 2 atanh(f) = 2 f (1 + f^2 p(f^2)), f = (m - 1) / (m + 1), |f| <= 0.1716: the
/// odd series to f^23 leaves a remainder below 1e-18 relative.
const LN_SERIES: [f64; 11] = [
    1.0 / 23.0,
    1.0 / 21.0,
    1.0 / 19.0,
    1.0 / 17.0,
    1.0 / 15.0,
    1.0 / 13.0,
    1.0 / 11.0,
    1.0 / 9.0,
    1.0 / 7.0,
    1.0 / 5.0,
    1.0 / 3.0,
];
/// sin r = r - r^3 p(r^2): Taylor to degree 17, remainder below 5e-17 on |r| <= pi/4.
const SIN_SERIES: [f64; 8] = [
    -1.0 / 355_687_428_096_000.0,
    1.0 / 1_307_674_368_000.0,
    -1.0 / 6_227_020_800.0,
    1.0 / 39_916_800.0,
    -1.0 / 362_880.0,
    1.0 / 5_040.0,
    -1.0 / 120.0,
    1.0 / 6.0,
];
/// cos r = 1 - r^2 p(r^2): Taylor to degree 18, remainder below 5e-17 on |r| <= pi/4.
const COS_SERIES: [f64; 9] = [
    1.0 / 6_402_373_705_728_000.0,
    -1.0 / 20_922_789_888_000.0,
    1.0 / 87_178_291_200.0,
    -1.0 / 479_001_600.0,
    1.0 / 3_628_800.0,
    -1.0 / 40_320.0,
    1.0 / 720.0,
    -1.0 / 24.0,
    0.5,
];
/// How a polynomial step `a b + c` is computed: fused or separately rounded.
pub(crate) trait Arith {
    /// Whether this is a vector level (AVX2, AVX-512), where branch-free polynomials
    /// vectorise; the portable level takes the scalar-friendly algorithms.
    const VECTOR: bool;
    fn madd(a: f64, b: f64, c: f64) -> f64;
    /// `a b + c` in single precision (Box-Muller's polynomials).
    fn madd32(a: f32, b: f32, c: f32) -> f32;
}

/// `a.mul_add(b, c)`: one instruction with FMA.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Fused;

impl Arith for Fused {
    const VECTOR: bool = true;
    #[inline(always)]
    fn madd(a: f64, b: f64, c: f64) -> f64 {
        a.mul_add(b, c)
    }
    #[inline(always)]
    fn madd32(a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }
}

/// `a * b + c`, two roundings (LLVM does not contract them).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Separate;

impl Arith for Separate {
    const VECTOR: bool = false;
    #[inline(always)]
    fn madd(a: f64, b: f64, c: f64) -> f64 {
        a * b + c
    }
    #[inline(always)]
    fn madd32(a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
}

/// `e^x`, branch-free (see the module docs for the accuracy).
///
/// # Example
/// ```
/// let x = -3.25_f64;
/// assert!((regularized_pf::fastmath::exp(x) / x.exp() - 1.0).abs() < 1e-15);
/// ```
#[inline(always)]
pub fn exp(x: f64) -> f64 {
    exp_a::<Separate>(x)
}

/// [`exp`] with fused multiply-adds.
///
/// # Example
/// ```
/// let x = 12.5_f64;
/// assert!((regularized_pf::fastmath::exp_fma(x) / x.exp() - 1.0).abs() < 1e-15);
/// ```
#[inline(always)]
pub fn exp_fma(x: f64) -> f64 {
    exp_a::<Fused>(x)
}

/// [`ln`] with fused multiply-adds.
///
/// # Example
/// ```
/// let x = 7.0e-300_f64;
/// assert!((regularized_pf::fastmath::ln_fma(x) / x.ln() - 1.0).abs() < 1e-15);
/// ```
#[inline(always)]
pub fn ln_fma(x: f64) -> f64 {
    ln_a::<Fused>(x)
}

/// [`sin_cos_turns`] with fused multiply-adds.
///
/// # Example
/// ```
/// let (s, c) = regularized_pf::fastmath::sin_cos_turns_fma(0.25);
/// assert!((s - 1.0).abs() < 1e-15 && c.abs() < 1e-15);
/// ```
#[inline(always)]
pub fn sin_cos_turns_fma(t: f64) -> (f64, f64) {
    sin_cos_turns_a::<Fused>(t)
}

#[inline(always)]
pub(crate) fn exp_a<A: Arith>(x: f64) -> f64 {
    exp_reduced::<A>(x, |r| estrin12::<A>(r, &EXP_SERIES))
}

/// `(e^r - 1 - r) / r^2` to degree 6 in `r` (`e^r` to degree 8): the last seven terms of
/// [`EXP_SERIES`]. On `|r| <= 0.347` the Taylor remainder is below
/// `0.347^9 / 9! = 2.0e-10` relative.
const EXP_WEIGHT_SERIES: [f64; 7] = {
    let mut c = [0.0; 7];
    let mut i = 0;
    while i < 7 {
        c[i] = EXP_SERIES[EXP_SERIES.len() - 7 + i];
        i += 1;
    }
    c
};

/// `e^x` for the particle weights at the vector levels: [`exp`]'s range reduction and
/// special values with a shorter polynomial, relative error below 3e-10 (normal results;
/// tested below). A weight needs no more: the Monte Carlo error of any weighted sum over
/// N particles is of order `N^-1/2` (the time saved: docs/results.md, "The batch
/// engine's choices").
#[inline(always)]
pub(crate) fn exp_weight<A: Arith>(x: f64) -> f64 {
    exp_reduced::<A>(x, |r| horner::<A, 7>(r, &EXP_WEIGHT_SERIES))
}

/// `e^x` from `e^r = 1 + r + r^2 q(r)`, `r = x - k ln 2`, times `2^k`; `q` the
/// polynomial.
#[inline(always)]
fn exp_reduced<A: Arith>(x: f64, q: impl Fn(f64) -> f64) -> f64 {
    // Clamp (keeping NaN: a comparison with NaN is false) so that k stays in [-1443, 1443].
    let x = if x < -1000.0 { -1000.0 } else { x };
    let x = if x > 1000.0 { 1000.0 } else { x };
    let t = x * LOG2_E + SHIFTER;
    let kf = t - SHIFTER;
    let k = (t.to_bits() as i64).wrapping_sub(SHIFTER.to_bits() as i64);
    // r = x - k ln 2 in [-0.347, 0.347]; k * LN2_HI is exact for |k| < 2^21.
    let r = (x - kf * LN2_HI) - kf * LN2_LO;
    let p = q(r);
    let p = p * r * r + r + 1.0;
    // 2^k in two factors so that every k of the clamped range is representable; the
    // product rounds to 0 below the subnormals and to inf above f64::MAX. (The halving
    // is a logical shift of k + 2048 > 0: AVX2 has no 64-bit arithmetic shift.)
    // Wrapping: for a NaN input k is garbage (and the result NaN anyway).
    let k1 = ((k.wrapping_add(2048) as u64) >> 1) as i64 - 1024;
    let k2 = k.wrapping_sub(k1);
    p * pow2i(k1) * pow2i(k2)
}

/// Natural logarithm, branch-free (see the module docs for the accuracy).
///
/// # Example
/// ```
/// let x = 0.013_f64;
/// assert!((regularized_pf::fastmath::ln(x) / x.ln() - 1.0).abs() < 1e-15);
/// ```
#[inline(always)]
pub fn ln(x: f64) -> f64 {
    ln_a::<Separate>(x)
}

#[inline(always)]
pub(crate) fn ln_a<A: Arith>(x: f64) -> f64 {
    // Subnormals: scale by 2^54 first.
    let tiny = x < f64::MIN_POSITIVE;
    let xs = if tiny {
        x * 18_014_398_509_481_984.0
    } else {
        x
    };
    let y = ln_normal::<A, 11>(xs, if tiny { 54.0 } else { 0.0 }, &LN_SERIES);
    // Special values last, as selects.
    let y = if x == 0.0 { f64::NEG_INFINITY } else { y };
    let y = if x == f64::INFINITY { f64::INFINITY } else { y };
    if x < 0.0 || x.is_nan() { f64::NAN } else { y }
}

/// `ln x - shift ln 2` for a positive normal float `x` (no special values): exponent and
/// mantissa from the bits, the mantissa into [sqrt(1/2), sqrt(2)), then the atanh series
/// `c`.
#[inline(always)]
fn ln_normal<A: Arith, const K: usize>(x: f64, shift: f64, c: &[f64; K]) -> f64 {
    let bits = x.to_bits();
    // The biased exponent as a float without an integer conversion (AVX2 has none for
    // 64-bit integers): 2^52 + e read from bits, minus 2^52.
    let biased = f64::from_bits(0x4330_0000_0000_0000 | ((bits >> 52) & 0x7ff)) - TWO52;
    let e = biased - 1023.0 - shift;
    let m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    let big = m > std::f64::consts::SQRT_2;
    let m = if big { m * 0.5 } else { m };
    let e = if big { e + 1.0 } else { e };
    let f = (m - 1.0) / (m + 1.0);
    let s = f * f;
    let p = horner::<A, K>(s, c);
    let two_f = f + f;
    e * LN2_HI + (two_f + (two_f * s * p + e * LN2_LO))
}

/// `(sin 2 pi t, cos 2 pi t)` for `t` in [0, 1] turns, branch-free.
///
/// # Example
/// ```
/// let (s, c) = regularized_pf::fastmath::sin_cos_turns(0.125);
/// assert!((s - 0.5f64.sqrt()).abs() < 1e-15 && (c - 0.5f64.sqrt()).abs() < 1e-15);
/// ```
#[inline(always)]
pub fn sin_cos_turns(t: f64) -> (f64, f64) {
    sin_cos_turns_a::<Separate>(t)
}

#[inline(always)]
pub(crate) fn sin_cos_turns_a<A: Arith>(t: f64) -> (f64, f64) {
    sin_cos_series::<A, 8, 9>(t, &SIN_SERIES, &COS_SERIES)
}

/// `(sin 2 pi t, cos 2 pi t)` with the series `sc` (sin) and `cc` (cos).
#[inline(always)]
fn sin_cos_series<A: Arith, const KS: usize, const KC: usize>(
    t: f64,
    sc: &[f64; KS],
    cc: &[f64; KC],
) -> (f64, f64) {
    // Quarter turns: q = round(4 t), remainder r in [-1/8, 1/8] turn = [-pi/4, pi/4] rad.
    let u = 4.0 * t + SHIFTER;
    let q = u.to_bits().wrapping_sub(SHIFTER.to_bits());
    let r = (4.0 * t - (u - SHIFTER)) * std::f64::consts::FRAC_PI_2;
    let r2 = r * r;
    let sin = r - r * r2 * horner::<A, KS>(r2, sc);
    let cos = 1.0 - r2 * horner::<A, KC>(r2, cc);
    rotate_quarters(q as u32, sin, cos)
}

/// `(sin, cos)` of `r` turned by `q` quarter turns (only `q`'s two low bits count; 32
/// bits, so that the single-precision loop keeps no 64-bit type, which would halve its
/// vector width):
/// `(s, c) -> (c, -s) -> (-s, -c) -> (-c, s)`, as selects.
#[inline(always)]
fn rotate_quarters<T: Copy + std::ops::Neg<Output = T>>(q: u32, sin: T, cos: T) -> (T, T) {
    let (s, c) = if q & 1 == 1 { (cos, sin) } else { (sin, cos) };
    let s = if q & 2 == 2 { -s } else { s };
    let c = if q.wrapping_add(1) & 2 == 2 { -c } else { c };
    (s, c)
}

/// `c[0] x^(K-1) + ... + c[K-1]` by Horner's rule in single precision.
#[inline(always)]
fn horner32<A: Arith, const K: usize>(x: f32, c: &[f32; K]) -> f32 {
    let mut p = c[0];
    for &ci in &c[1..] {
        p = A::madd32(p, x, ci);
    }
    p
}

/// ln m = 2 f (1 + f^2 p(f^2)) in single precision: the series to f^9 (remainder below
/// 2e-9 relative, far below f32's 6e-8).
const LN_SERIES_32: [f32; 4] = [1.0 / 9.0, 1.0 / 7.0, 1.0 / 5.0, 1.0 / 3.0];
/// sin r = r - r^3 p(r^2) to degree 9 (remainder below 2e-9 on |r| <= pi/4).
const SIN_SERIES_32: [f32; 4] = [-1.0 / 362_880.0, 1.0 / 5_040.0, -1.0 / 120.0, 1.0 / 6.0];
/// cos r = 1 - r^2 p(r^2) to degree 8 (remainder below 2.5e-8 on |r| <= pi/4, under
/// half an f32 ulp of 1).
const COS_SERIES_32: [f32; 4] = [-1.0 / 40_320.0, 1.0 / 720.0, -1.0 / 24.0, 0.5];

/// `ln u` in single precision for `u` in (0, 1], a normal f32 (Box-Muller's radius at the
/// vector levels): relative error below 2e-7 (1.46e-7 measured over the radius' input
/// grid, tested in this module); the same division-and-series form as [`ln`].
#[inline(always)]
pub(crate) fn ln_unit_f32<A: Arith>(u: f32) -> f32 {
    let bits = u.to_bits();
    let e = ((bits >> 23) & 0xff) as i32 - 127;
    let m = f32::from_bits((bits & 0x007f_ffff) | 0x3f80_0000);
    let big = m > std::f32::consts::SQRT_2;
    let m = if big { m * 0.5 } else { m };
    let e = (if big { e + 1 } else { e }) as f32;
    let f = (m - 1.0) / (m + 1.0);
    let s = f * f;
    let p = horner32::<A, 4>(s, &LN_SERIES_32);
    let two_f = f + f;
    e * std::f32::consts::LN_2 + (two_f + two_f * s * p)
}

/// `(sin 2 pi t, cos 2 pi t)` in single precision for `t` in [0, 1) (Box-Muller's angle
/// at the vector levels): absolute errors below 1.2e-7 (9.1e-8 measured over the angle's
/// 2^-24 grid, tested in this module). Quarter turns as in [`sin_cos_turns`].
#[inline(always)]
pub(crate) fn sin_cos_turns_f32<A: Arith>(t: f32) -> (f32, f32) {
    const SHIFT32: f32 = 12_582_912.0; // 1.5 * 2^23
    let u = 4.0 * t + SHIFT32;
    let q = u.to_bits().wrapping_sub(SHIFT32.to_bits());
    let r = (4.0 * t - (u - SHIFT32)) * std::f32::consts::FRAC_PI_2;
    let r2 = r * r;
    let sin = r - r * r2 * horner32::<A, 4>(r2, &SIN_SERIES_32);
    let cos = 1.0 - r2 * horner32::<A, 4>(r2, &COS_SERIES_32);
    rotate_quarters(q, sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The weights' exp against f64 std: relative error below 3e-10 wherever the result
    /// is normal (both arithmetic forms), the special values as [`exp`]'s.
    #[test]
    fn the_weights_exp_is_accurate_to_its_stated_bound() {
        fn check<A: Arith>() -> f64 {
            let mut worst = 0.0f64;
            for i in 0..2_000_001 {
                let x = -708.0 + 717.0 * i as f64 / 2_000_000.0;
                let (got, want) = (exp_weight::<A>(x), x.exp());
                worst = worst.max((got / want - 1.0).abs());
            }
            // Around the reduction's seams, k ln 2 +- ln2 / 2.
            for k in -1021..1023 {
                for d in [-0.3466, -0.1, 0.0, 0.1, 0.3466] {
                    let x = (k as f64 + d) * std::f64::consts::LN_2;
                    worst = worst.max((exp_weight::<A>(x) / x.exp() - 1.0).abs());
                }
            }
            assert_eq!(exp_weight::<A>(f64::NEG_INFINITY), 0.0);
            assert_eq!(exp_weight::<A>(-800.0), 0.0);
            assert_eq!(exp_weight::<A>(f64::INFINITY), f64::INFINITY);
            assert!(exp_weight::<A>(f64::NAN).is_nan());
            assert_eq!(exp_weight::<A>(0.0), 1.0);
            worst
        }
        for worst in [check::<Separate>(), check::<Fused>()] {
            assert!(worst < 3e-10, "relative error {worst:e}");
        }
    }

    /// Box-Muller's single-precision forms against f64 std on their input grids (the
    /// radius' `u` = (k + 1/2) 2^-31, the angle's t = k 2^-24), both arithmetic forms.
    #[test]
    fn single_precision_forms_are_accurate_to_their_stated_bounds() {
        fn check<A: Arith>() -> (f64, f64) {
            let (mut worst_ln, mut worst_sc) = (0.0f64, 0.0f64);
            // Every power of two of k, and a dense walk near u = 1 and in between.
            let mut ks: Vec<u32> = (0..31).map(|b| 1u32 << b).collect();
            ks.extend((0..2_000_000u32).map(|i| i.wrapping_mul(1_073_741_789) >> 1));
            ks.extend((0..100_000u32).map(|i| (1u32 << 31) - 1 - i));
            ks.push(0);
            for k in ks {
                let u = (k as f32 + 0.5) * (1.0 / 2_147_483_648.0);
                let (l, want) = (ln_unit_f32::<A>(u), f64::from(u).ln());
                let err = (f64::from(l) - want).abs() / want.abs().max(1e-30);
                worst_ln = worst_ln.max(if want == 0.0 { f64::from(l).abs() } else { err });
            }
            for k in (0..1u32 << 24).step_by(7) {
                let t = k as f32 * (1.0 / 16_777_216.0);
                let (s, c) = sin_cos_turns_f32::<A>(t);
                let a = std::f64::consts::TAU * f64::from(t);
                worst_sc = worst_sc
                    .max((f64::from(s) - a.sin()).abs())
                    .max((f64::from(c) - a.cos()).abs());
            }
            (worst_ln, worst_sc)
        }
        for (ln, sc) in [check::<Separate>(), check::<Fused>()] {
            assert!(ln < 2e-7, "ln: relative error {ln:e}");
            assert!(sc < 1.2e-7, "sin/cos: absolute error {sc:e}");
        }
    }
}
