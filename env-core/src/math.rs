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

#[cfg(test)]
mod tests {
    use super::*;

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
