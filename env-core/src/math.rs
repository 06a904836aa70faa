//! The scalar type and the small planar vector used everywhere.
//!
//! All physics runs in `f64` ([`Real`]): the integrator's accuracy targets (sub-millimetre over
//! tens of seconds) and bit-identical determinism across thread counts are easiest to keep in
//! double precision. Observations handed to learners are converted to `f32` at the very end.

use crate::simd::Lane;
use std::ops::{Add, AddAssign, Mul, Neg, Sub, SubAssign};

/// The scalar type of every physical quantity.
pub type Real = f64;

/// A point or vector in the ground plane `Oxy` (metres unless stated otherwise).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Vec2 {
    /// Component along `Ox`.
    pub x: Real,
    /// Component along `Oy`.
    pub y: Real,
}

impl Vec2 {
    /// The zero vector.
    pub const ZERO: Vec2 = Vec2 { x: 0.0, y: 0.0 };

    /// A vector from its components.
    #[inline]
    pub const fn new(x: Real, y: Real) -> Self {
        Vec2 { x, y }
    }

    /// The unit vector at angle `angle` (rad) from `Ox`, counter-clockwise.
    #[inline]
    pub fn from_angle(angle: Real) -> Self {
        let (s, c) = angle.sin_cos();
        Vec2 { x: c, y: s }
    }

    /// Dot product.
    #[inline]
    pub fn dot(self, o: Vec2) -> Real {
        self.x * o.x + self.y * o.y
    }

    /// The z-component of the cross product `self × o` (positive when `o` is to the left).
    #[inline]
    pub fn cross(self, o: Vec2) -> Real {
        self.x * o.y - self.y * o.x
    }

    /// Euclidean length.
    #[inline]
    pub fn norm(self) -> Real {
        self.x.hypot(self.y)
    }

    /// Euclidean length as `√(x² + y²)`: cheaper than [`norm`](Vec2::norm)'s `hypot`, and as
    /// accurate for the coordinates of a field (far from overflow and underflow).
    #[inline]
    pub fn length(self) -> Real {
        self.norm_squared().sqrt()
    }

    /// Squared length.
    #[inline]
    pub fn norm_squared(self) -> Real {
        self.dot(self)
    }

    /// Rotation by +π/2 (the paper's `ℑ` operator of (4.5)).
    #[inline]
    pub fn perp(self) -> Vec2 {
        Vec2 { x: -self.y, y: self.x }
    }

    /// The angle of the vector from `Ox` in (−π, π].
    #[inline]
    pub fn angle(self) -> Real {
        self.y.atan2(self.x)
    }

    /// This vector scaled to unit length (unchanged if it is zero).
    #[inline]
    pub fn normalized(self) -> Vec2 {
        let n = self.norm();
        if n > 0.0 { self * (1.0 / n) } else { self }
    }
}

impl Add for Vec2 {
    type Output = Vec2;
    #[inline]
    fn add(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x + o.x, self.y + o.y)
    }
}
impl Sub for Vec2 {
    type Output = Vec2;
    #[inline]
    fn sub(self, o: Vec2) -> Vec2 {
        Vec2::new(self.x - o.x, self.y - o.y)
    }
}
impl Mul<Real> for Vec2 {
    type Output = Vec2;
    #[inline]
    fn mul(self, k: Real) -> Vec2 {
        Vec2::new(self.x * k, self.y * k)
    }
}
impl Neg for Vec2 {
    type Output = Vec2;
    #[inline]
    fn neg(self) -> Vec2 {
        Vec2::new(-self.x, -self.y)
    }
}
impl AddAssign for Vec2 {
    #[inline]
    fn add_assign(&mut self, o: Vec2) {
        self.x += o.x;
        self.y += o.y;
    }
}
impl SubAssign for Vec2 {
    #[inline]
    fn sub_assign(&mut self, o: Vec2) {
        self.x -= o.x;
        self.y -= o.y;
    }
}

/// `y.atan2(x)` to within 2e-15 rad (in [−π, π], the origin giving 0), at a fraction of the
/// library call's cost: for bearings computed every step (the beacon locator's association),
/// where that accuracy is far below any sensor's.
#[inline]
pub fn fast_atan2(y: Real, x: Real) -> Real {
    let a = crate::courses::numeric::polar_angle(y, x);
    if a > std::f64::consts::PI { a - std::f64::consts::TAU } else { a }
}

/// Wraps an angle (rad) into (−π, π].
#[inline]
pub fn wrap_angle(a: Real) -> Real {
    // Already in range: the remainder below would return it unchanged (without its library
    // call).
    if a > -std::f64::consts::PI && a <= std::f64::consts::PI {
        return a;
    }
    let two_pi = std::f64::consts::TAU;
    let mut w = a % two_pi;
    if w > std::f64::consts::PI {
        w -= two_pi;
    } else if w <= -std::f64::consts::PI {
        w += two_pi;
    }
    w
}

/// `⌊x⌋`, inline and without integer conversions: on baseline x86-64 (no SSE4.1)
/// `f64::floor` is a library call and `as i64` a saturating conversion, both of which show
/// in the per-step profile (encoder counts, ruler cells). Adding and subtracting 1.5·2⁵²
/// rounds to the nearest integer for |x| < 2⁵¹; beyond, and for NaN, the library call.
#[inline(always)]
pub fn fast_floor(x: Real) -> Real {
    const MAGIC: Real = 6_755_399_441_055_744.0; // 1.5 * 2^52
    if !(x.abs() < 2_251_799_813_685_248.0) {
        return x.floor();
    }
    let r = (x + MAGIC) - MAGIC;
    // Branch-free: the comparison becomes 0.0 or 1.0 (r − 0.0 is r, signed zeros included).
    // As a branch it was a coin toss per call wherever the fraction is noise-like (encoder
    // pulses and ruler cells under random actions): half the mispredictions of such a step.
    r - f64::from(u8::from(r > x))
}

/// `x.round() as i64` (half away from zero; NaN gives 0, and values beyond i64 saturate),
/// without the library call `f64::round` is on x86-64's baseline (the locator's reading index,
/// every blip): the truncation's fraction `x − trunc(x)`, exact for |x| < 2⁵², decides.
#[inline(always)]
pub fn round_to_i64(x: Real) -> i64 {
    if !(x.abs() < 4_503_599_627_370_496.0) {
        return x.round() as i64;
    }
    let t = x as i64;
    let frac = x - t as Real;
    t + i64::from(frac >= 0.5) - i64::from(frac <= -0.5)
}

/// `x` limited to `[lo, hi]` (`lo ≤ hi`), without `f64::clamp`'s assertion in the hot path;
/// NaN gives `lo`.
#[inline(always)]
pub fn clip(x: Real, lo: Real, hi: Real) -> Real {
    // Plain comparisons rather than `max`/`min`, whose NaN handling costs a few instructions
    // more on x86-64; the same results, an `x` equal to a bound included.
    let x = if x >= lo { x } else { lo };
    if x <= hi { x } else { hi }
}

/// `(sin δ, cos δ)` for a small angle, by Taylor series; exact to rounding for |δ| ≤ 0.1 and
/// falling back to the library call beyond. The integrator rotates the heading by such small
/// increments (the angle turned within a 10 ms substep) several times per substep, where this
/// is several times cheaper than `sin_cos`.
#[inline]
pub fn small_sin_cos(d: Real) -> (Real, Real) {
    let a = d.abs();
    if a > 0.1 {
        return d.sin_cos();
    }
    if a <= 0.01 { sin_cos_series_short(d) } else { sin_cos_series_long(d) }
}

/// The series of [`small_sin_cos`] for `|d| <= 0.01` (most calls: the angle a robot turns in
/// half a 10 ms substep): terms up to d^5 / d^6 suffice, the first neglected ones being below
/// 2^-53 relative. Generic over the lane type, so that the integrator's SIMD kernel runs the
/// very same operations (and rounds alike) on several robots at once.
#[inline(always)]
pub(crate) fn sin_cos_series_short<S: Lane>(d: S) -> (S, S) {
    let one = S::splat(1.0);
    let d2 = d.mul(d);
    let d4 = d2.mul(d2);
    let s = d.mul(one.sub(d2.scale(1.0 / 6.0)).add(d4.scale(1.0 / 120.0)));
    let c = one.sub(d2.scale(0.5)).add(d4.mul(S::splat(1.0 / 24.0).sub(d2.scale(1.0 / 720.0))));
    (s, c)
}

/// The series of [`small_sin_cos`] for `0.01 < |d| <= 0.1`: Taylor terms up to d^9 / d^10 (the
/// first neglected ones, d^11/11! and d^12/12!, are below 2^-53 relative for |d| ≤ 0.1), summed
/// in Estrin's scheme: a dependency chain of five operations instead of Horner's ten, which
/// matters four times per substep. Coefficients are products, never divisions (a division by
/// a constant is not strength-reduced).
#[inline(always)]
pub(crate) fn sin_cos_series_long<S: Lane>(d: S) -> (S, S) {
    const S1: Real = -1.0 / 6.0;
    const S2: Real = 1.0 / 120.0;
    const S3: Real = -1.0 / 5040.0;
    const S4: Real = 1.0 / 362_880.0;
    const C1: Real = -0.5;
    const C2: Real = 1.0 / 24.0;
    const C3: Real = -1.0 / 720.0;
    const C4: Real = 1.0 / 40_320.0;
    const C5: Real = -1.0 / 3_628_800.0;
    let one = S::splat(1.0);
    let d2 = d.mul(d);
    let d4 = d2.mul(d2);
    let d8 = d4.mul(d4);
    // s = d ((1 + S1 d2) + d4 (S2 + S3 d2) + d8 S4), c = (1 + C1 d2) + d4 (C2 + C3 d2) + d8 (C4 + C5 d2)
    let s = d.mul(one.add(d2.scale(S1)).add(d4.mul(S::splat(S2).add(d2.scale(S3)))).add(d8.scale(S4)));
    let c =
        one.add(d2.scale(C1)).add(d4.mul(S::splat(C2).add(d2.scale(C3)))).add(d8.mul(S::splat(C4).add(d2.scale(C5))));
    (s, c)
}

/// `1.5 · 2⁵²`: adding and subtracting it rounds a double of magnitude below 2⁵¹ to the
/// nearest integer (ties to even).
const ROUND: f64 = 6755399441055744.0;

/// `(sin x, cos x)` per lane, to within about one unit of the last place for |x| < 2²⁰:
/// `x = n π/2 + r` (Cody–Waite reduction in three parts), `|r| ≤ π/4`, then fdlibm's kernel
/// polynomials, then the quadrant `n mod 4`.
#[inline(always)]
pub(crate) fn sin_cos_lanes<L: Lane>(x: L) -> (L, L) {
    const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
    const PIO2_1: f64 = 1.570_796_326_734_125_6;
    const PIO2_2: f64 = 6.077_100_506_303_966e-11;
    const PIO2_3: f64 = 2.022_266_248_795_950_6e-21;
    let c = L::splat;
    let n = x.mul(c(FRAC_2_PI)).add(c(ROUND)).sub(c(ROUND));
    let r = x.sub(n.mul(c(PIO2_1))).sub(n.mul(c(PIO2_2))).sub(n.mul(c(PIO2_3)));
    let z = r.mul(r);
    let s = c(-2.505_076_025_340_686_3e-8).add(z.mul(c(1.589_690_995_211_55e-10)));
    let s = c(2.755_731_370_707_006_8e-6).add(z.mul(s));
    let s = c(-1.984_126_982_985_795e-4).add(z.mul(s));
    let s = c(8.333_333_333_322_49e-3).add(z.mul(s));
    let s = c(-1.666_666_666_666_663_2e-1).add(z.mul(s));
    let sin = r.add(r.mul(z).mul(s));
    let k = c(2.087_572_321_298_175e-9).add(z.mul(c(-1.135_964_755_778_819_5e-11)));
    let k = c(-2.755_731_435_139_066_3e-7).add(z.mul(k));
    let k = c(2.480_158_728_947_673e-5).add(z.mul(k));
    let k = c(-1.388_888_888_887_411e-3).add(z.mul(k));
    let k = c(4.166_666_666_666_66e-2).add(z.mul(k));
    let cos = c(1.0).sub(c(0.5).mul(z)).add(z.mul(z).mul(k));
    // q = n mod 4, from floor(n/4) = round(n/4 − 3/8) (n/4 is a quarter-integer: no ties).
    let f = n.mul(c(0.25)).sub(c(0.375)).add(c(ROUND)).sub(c(ROUND));
    let q = n.sub(f.mul(c(4.0)));
    let odd = L::or(L::and(q.ge(c(0.5)), q.le(c(1.5))), q.ge(c(2.5)));
    let (s1, c1) = (L::select(odd, cos, sin), L::select(odd, sin, cos));
    let neg_sin = q.ge(c(1.5));
    let neg_cos = L::and(q.ge(c(0.5)), q.le(c(2.5)));
    (L::select(neg_sin, s1.neg(), s1), L::select(neg_cos, c1.neg(), c1))
}

/// Veltkamp's splitting constant `2²⁷ + 1`.
const SPLIT: f64 = 134_217_729.0;

/// `a · b` as `(p, e)` with `p + e` exactly the product (Dekker's product without fused
/// multiply-add, valid while `|a|, |b| < 2⁹⁹⁵`).
#[inline(always)]
fn two_prod<L: Lane>(a: L, b: L) -> (L, L) {
    let split = |v: L| {
        let c = v.scale(SPLIT);
        let hi = c.sub(c.sub(v));
        (hi, v.sub(hi))
    };
    let p = a.mul(b);
    let ((ah, al), (bh, bl)) = (split(a), split(b));
    (p, ah.mul(bh).sub(p).add(ah.mul(bl)).add(al.mul(bh)).add(al.mul(bl)))
}

/// The largest `|x|` that [`sin_cos_small`] computes by its own series (the lanes kernel
/// `sin_cos_small_lanes`); beyond it the platform's `sin_cos`.
pub const SIN_COS_SMALL_MAX: Real = 0.3;

/// `(sin x, cos x)` per lane for `|x| ≤ 0.3`, correctly rounded in all but about 6 in 10⁵
/// cases and never off by more than one unit in the last place (tested against a
/// double-double series). A libm is usually not that close: glibc's `sin` rounds about 3 in
/// 10³ of such arguments the wrong way.
///
/// Taylor series to x¹³ and x¹⁴ (the first omitted terms are below 2⁻⁶⁴ relative at 0.3), with
/// the leading terms in double-double: `x²` and `x³` by [`two_prod`], `−x³/6` with `1/6` in
/// two parts, and `1 − x²/2` with its rounding error carried (fdlibm's `__kernel_cos`). Plain
/// IEEE operations only ([`crate::simd`]): the same bits on every lane type.
#[inline(always)]
pub(crate) fn sin_cos_small_lanes<L: Lane>(x: L) -> (L, L) {
    const S1_HI: f64 = -1.0 / 6.0;
    const S1_LO: f64 = -9.251_858_538_542_97e-18;
    let c = L::splat;
    let (zh, zl) = two_prod(x, x);
    let (vh, v1) = two_prod(x, zh);
    let vl = v1.add(x.mul(zl));
    let (th, tl) = two_prod(vh, c(S1_HI));
    let p = c(1.0 / 6_227_020_800.0);
    let p = c(-1.0 / 39_916_800.0).add(zh.mul(p));
    let p = c(1.0 / 362_880.0).add(zh.mul(p));
    let p = c(-1.0 / 5_040.0).add(zh.mul(p));
    let p = c(1.0 / 120.0).add(zh.mul(p));
    let rest = tl.add(vh.scale(S1_LO)).add(vl.scale(S1_HI)).add(vh.mul(zh.mul(p)));
    let s = x.add(th);
    let e = th.sub(s.sub(x));
    let sin = s.add(e.add(rest));
    let k = c(-1.0 / 87_178_291_200.0);
    let k = c(1.0 / 479_001_600.0).add(zh.mul(k));
    let k = c(-1.0 / 3_628_800.0).add(zh.mul(k));
    let k = c(1.0 / 40_320.0).add(zh.mul(k));
    let k = c(-1.0 / 720.0).add(zh.mul(k));
    let k = c(1.0 / 24.0).add(zh.mul(k));
    let hz = zh.scale(0.5);
    let w = c(1.0).sub(hz);
    let cos = w.add(c(1.0).sub(w).sub(hz).sub(zl.scale(0.5)).add(zh.mul(zh).mul(k)));
    (sin, cos)
}

/// `(sin x, cos x)`: the lanes kernel `sin_cos_small_lanes` for `|x| ≤ 0.3` (and NaN),
/// correctly rounded in all but about 6 in 10⁵ cases; the platform's `sin_cos` beyond.
#[inline(always)]
pub fn sin_cos_small(x: Real) -> (Real, Real) {
    if x.abs() > SIN_COS_SMALL_MAX { x.sin_cos() } else { sin_cos_small_lanes(x) }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// fdlibm's lane sine and cosine (the gyrowheel's, [`sin_cos_lanes`]) are within 2.3e-16 of the platform's (about one unit in
    /// the last place) for |x| < 4 (the tilt, the platform's swing, β), and within 3.5e-16
    /// for headings up to 2000 rad; exact at 0.
    #[test]
    fn sin_cos_is_accurate() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for (range, bound) in [(4.0, 2.3e-16), (2000.0, 3.5e-16)] {
            let mut worst: f64 = 0.0;
            for _ in 0..200_000 {
                let x: f64 = rng.random_range(-range..range);
                let (s, c) = sin_cos_lanes::<f64>(x);
                worst = worst.max((s - x.sin()).abs()).max((c - x.cos()).abs());
            }
            assert!(worst < bound, "|x| < {range}: worst error {worst:e}");
        }
        assert_eq!(sin_cos_lanes::<f64>(0.0), (0.0, 1.0));
    }

    /// Double-double `a + b` (both normalized), normalized.
    fn dd_add(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
        let s = a.0 + b.0;
        let bb = s - a.0;
        let e = (a.0 - (s - bb)) + (b.0 - bb) + a.1 + b.1;
        let h = s + e;
        (h, e - (h - s))
    }

    /// Double-double `a · b`.
    fn dd_mul(a: (f64, f64), b: (f64, f64)) -> (f64, f64) {
        let (p, e) = two_prod(a.0, b.0);
        let e = e + a.0 * b.1 + a.1 * b.0;
        let h = p + e;
        (h, e - (h - p))
    }

    /// Double-double `a / d` for a small integer `d`.
    fn dd_div(a: (f64, f64), d: f64) -> (f64, f64) {
        let q = a.0 / d;
        let (p, e) = two_prod(q, d);
        let r = (a.0 - p - e + a.1) / d;
        let h = q + r;
        (h, r - (h - q))
    }

    /// sin x and cos x to about 2⁻¹⁰⁰ relative (double-double Taylor series), each rounded to
    /// the nearest double: the correctly rounded values.
    fn sin_cos_reference(x: f64) -> (f64, f64) {
        let x2 = two_prod(x, x);
        let (mut sin, mut term) = ((x, 0.0), (x, 0.0));
        let (mut cos, mut cterm) = ((1.0, 0.0), (1.0, 0.0));
        for k in 1..30 {
            let k = k as f64;
            term = dd_div(dd_mul(term, x2), -(2.0 * k) * (2.0 * k + 1.0));
            cterm = dd_div(dd_mul(cterm, x2), -(2.0 * k - 1.0) * (2.0 * k));
            sin = dd_add(sin, term);
            cos = dd_add(cos, cterm);
        }
        (sin.0, cos.0)
    }

    /// How many doubles lie from `a` to `b` (both finite, of one sign).
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    /// `sin_cos_small` (CartPole-v1's sine and cosine) is never more than one unit in the last
    /// place off, and of the 400,000 values of 200,000 random arguments of |x| ≤ 0.3 fewer than
    /// 1 in 10⁴ are rounded the wrong way (24 here); glibc's `sin`, by the same reference,
    /// rounds about 3 in 10³ the wrong way. Below |x| = 0.01 it
    /// is correctly rounded every time tried. Beyond 0.3 it is the platform's.
    #[test]
    fn sin_cos_small_is_correctly_rounded_but_for_rare_arguments() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for (range, n, allowed) in [(0.3, 200_000, 40), (0.01, 50_000, 0)] {
            let mut wrong = 0;
            for _ in 0..n {
                let x: f64 = rng.random_range(-range..=range);
                let (s, c) = sin_cos_small(x);
                let (rs, rc) = sin_cos_reference(x);
                assert!(ulps(s, rs) <= 1 && ulps(c, rc) <= 1, "x = {x:e}: ({s:e}, {c:e}) against ({rs:e}, {rc:e})");
                wrong += usize::from(s != rs) + usize::from(c != rc);
            }
            assert!(wrong <= allowed, "|x| <= {range}: {wrong} of {} values rounded the wrong way", 2 * n);
        }
        for x in [0.0, 1e-300, f64::MIN_POSITIVE, 1e-8, 0.2, 0.3, -0.3] {
            assert_eq!(sin_cos_small(x), sin_cos_reference(x), "x = {x:e}");
        }
        assert_eq!(sin_cos_small(0.0), (0.0, 1.0));
        for x in [0.300_000_000_000_000_1, -3.0, 1e10] {
            assert_eq!(sin_cos_small(x), x.sin_cos(), "x = {x:e}");
        }
        let (s, c) = sin_cos_small(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
    }

    #[test]
    fn small_sin_cos_matches_libm() {
        let mut d = -0.3;
        while d <= 0.3 {
            let (s, c) = small_sin_cos(d);
            assert!((s - d.sin()).abs() <= 2e-16, "sin {d}");
            assert!((c - d.cos()).abs() <= 2e-16, "cos {d}");
            d += 1e-3;
        }
    }

    #[test]
    fn fast_floor_is_floor() {
        for x in [
            -3.5,
            -3.0,
            -2.9999,
            -0.5,
            -0.0,
            0.0,
            0.2,
            0.5,
            1.0,
            1.5,
            2.5,
            2.0 - 1e-12,
            1e15 + 0.5,
            -1e15 - 0.5,
            3e15,
            1e300,
            -1e300,
        ] {
            assert_eq!(fast_floor(x), x.floor(), "{x}");
        }
        assert!(fast_floor(f64::NAN).is_nan());
        let mut x = -1000.0;
        while x < 1000.0 {
            assert_eq!(fast_floor(x), x.floor(), "{x}");
            x += 0.0137;
        }
    }

    #[test]
    fn round_to_i64_is_round() {
        let mut cases = vec![
            -3.5,
            -2.5,
            -0.5,
            -0.499_999_999_999_999_94,
            -0.0,
            0.0,
            0.499_999_999_999_999_94,
            0.5,
            1.5,
            2.5,
            4_503_599_627_370_495.5,
            -4_503_599_627_370_495.5,
            4_503_599_627_370_496.0,
            1e19,
            -1e19,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        let mut x = -700.0;
        while x < 700.0 {
            cases.extend([x, x + 0.5, x - 0.5]);
            x += 0.0731;
        }
        for x in cases {
            assert_eq!(round_to_i64(x), x.round() as i64, "{x}");
        }
    }

    #[test]
    fn wrap_angle_range() {
        for k in -20..20 {
            let a = k as f64 * 0.7;
            let w = wrap_angle(a);
            assert!(w > -std::f64::consts::PI && w <= std::f64::consts::PI);
            assert!(
                ((a - w) / std::f64::consts::TAU).fract().abs() < 1e-9
                    || ((a - w) / std::f64::consts::TAU).fract().abs() > 1.0 - 1e-9
            );
        }
    }
}
