//! Small numerical kernels shared by the pieces: real roots of low-degree polynomials on an
//! interval, 5-point Gauss–Legendre quadrature, and fast arctangents for the arcs' polar
//! angles.
//!
//! Everything here works on fixed-size stack arrays so the per-step queries stay
//! allocation-free.

use std::f64::consts::{FRAC_PI_4, FRAC_PI_8};

use crate::math::Real;
use crate::simd::Lane;

/// Highest polynomial degree [`roots_in`] accepts (the Hermite nearest-point equation is a
/// quintic).
pub(crate) const MAX_DEG: usize = 5;

/// Evaluates `c[0] + c[1] x + … + c[n] x^n` by Horner's rule.
#[inline(always)]
pub(crate) fn eval(c: &[Real], x: Real) -> Real {
    let mut acc = 0.0;
    for &ci in c.iter().rev() {
        acc = acc * x + ci;
    }
    acc
}

/// The polynomial and its first derivative at `x` (one Horner pass for both).
#[inline(always)]
fn eval_with_derivative(c: &[Real], x: Real) -> (Real, Real) {
    let mut p = 0.0;
    let mut dp = 0.0;
    for &ci in c.iter().rev() {
        dp = dp * x + p;
        p = p * x + ci;
    }
    (p, dp)
}

/// The real roots in `[lo, hi]` of the polynomial with ascending coefficients `c`
/// (`c.len() - 1 <= MAX_DEG`), written in ascending order into `out`; returns their count.
///
/// Why this scheme: the roots of `c'` split `[lo, hi]` into intervals on which `c` is
/// monotone, so every sign change there brackets exactly one simple root, which a
/// safeguarded Newton iteration then finds to rounding. Applied recursively this isolates all
/// roots of degree ≤ 5 without the branch cuts and cancellation of closed-form formulas.
/// Double roots where the polynomial only touches zero are found only if it evaluates to
/// exactly zero there; otherwise they are (correctly, for crossings) treated as "no sign
/// change". Non-finite coefficients produce no roots rather than NaNs.
pub(crate) fn roots_in(c: &[Real], lo: Real, hi: Real, out: &mut [Real; MAX_DEG]) -> usize {
    roots_in_tol(c, lo, hi, out, 1e-12)
}

/// [`roots_in`] with Newton stopping once a step is below `tol · (1 + |x|)`.
///
/// Each degree runs the same scheme on a fixed-size array (so that its loops unroll): the
/// operations, and so the roots, are those of one generic loop over a slice.
fn roots_in_tol(c: &[Real], lo: Real, hi: Real, out: &mut [Real; MAX_DEG], tol: Real) -> usize {
    let deg = c.len().saturating_sub(1).min(MAX_DEG);
    let c = &c[..(deg + 1).min(c.len())];
    if deg == 0 || lo.is_nan() || hi.is_nan() || lo > hi {
        return 0;
    }
    match deg {
        1 => linear_root_in(c[0], c[1], lo, hi, out),
        2 => roots_of::<3>(c.try_into().expect("degree 2"), lo, hi, out, tol),
        3 => roots_of::<4>(c.try_into().expect("degree 3"), lo, hi, out, tol),
        4 => roots_of::<5>(c.try_into().expect("degree 4"), lo, hi, out, tol),
        _ => roots_of::<6>(c.try_into().expect("degree 5"), lo, hi, out, tol),
    }
}

/// The root of `c0 + c1 x` in `[lo, hi]`, if any.
#[inline(always)]
fn linear_root_in(c0: Real, c1: Real, lo: Real, hi: Real, out: &mut [Real; MAX_DEG]) -> usize {
    if c1 != 0.0 {
        let x = -c0 / c1;
        if x >= lo && x <= hi {
            out[0] = x;
            return 1;
        }
    }
    0
}

/// [`roots_in_tol`] for the polynomial of degree `L − 1 ≥ 2` with coefficients `c`.
#[inline(always)]
fn roots_of<const L: usize>(c: &[Real; L], lo: Real, hi: Real, out: &mut [Real; MAX_DEG], tol: Real) -> usize {
    let deg = L - 1;
    // Critical points split the interval into monotone pieces.
    let mut dc = [0.0; MAX_DEG];
    for i in 1..=deg {
        dc[i - 1] = i as Real * c[i];
    }
    let mut crit = [0.0; MAX_DEG];
    // Critical points only delimit the monotone intervals: an error δ in one changes the
    // polynomial's value there by O(δ²), which can flip a sign only at a near-tangency
    // (|value| ≲ 1e-14), so they need far less accuracy than the roots themselves.
    let nc = match deg {
        2 => linear_root_in(dc[0], dc[1], lo, hi, &mut crit),
        3 => quadratic_roots_in(&dc[..3], lo, hi, &mut crit),
        _ => roots_in_tol(&dc[..deg], lo, hi, &mut crit, 1e-7),
    };
    let mut nodes = [0.0; MAX_DEG + 2];
    nodes[0] = lo;
    let mut nn = 1;
    for &x in &crit[..nc] {
        if x > nodes[nn - 1] && x < hi {
            nodes[nn] = x;
            nn += 1;
        }
    }
    nodes[nn] = hi;
    nn += 1;

    let mut n = 0;
    let mut push = |x: Real, out: &mut [Real; MAX_DEG]| {
        if n < MAX_DEG {
            out[n] = x;
            n += 1;
        }
    };
    let mut f_prev = eval(c, nodes[0]);
    if f_prev == 0.0 {
        push(nodes[0], out);
    }
    for j in 1..nn {
        let f = eval(c, nodes[j]);
        if f_prev != 0.0 && f != 0.0 && (f_prev < 0.0) != (f < 0.0) {
            let x = refine(c, nodes[j - 1], nodes[j], f_prev, f, tol);
            push(x, out);
        }
        if f == 0.0 && nodes[j] > nodes[j - 1] {
            push(nodes[j], out);
        }
        f_prev = f;
    }
    n
}

/// The simple real roots in `[lo, hi]` of the quadratic `c[0] + c[1] x + c[2] x²`, ascending,
/// by the closed form without cancellation (`q = −(b + sgn b √Δ)/2`, roots `q/a` and `c/q`),
/// accurate to a few ulps: the critical points of a cubic, which only delimit its monotone
/// intervals (see [`roots_in`]). A double root (Δ ≤ 0) is no sign change and gives none.
fn quadratic_roots_in(c: &[Real], lo: Real, hi: Real, out: &mut [Real; MAX_DEG]) -> usize {
    let (c0, b, a) = (c[0], c[1], c[2]);
    let mut n = 0;
    let mut put = |x: Real, out: &mut [Real; MAX_DEG]| {
        if x >= lo && x <= hi {
            out[n] = x;
            n += 1;
        }
    };
    if a == 0.0 {
        if b != 0.0 {
            put(-c0 / b, out);
        }
        return n;
    }
    let disc = b * b - 4.0 * a * c0;
    if !(disc > 0.0) {
        return 0;
    }
    let q = -0.5 * (b + disc.sqrt().copysign(b));
    let (r1, r2) = (q / a, c0 / q);
    let (lo_root, hi_root) = if r1 <= r2 { (r1, r2) } else { (r2, r1) };
    put(lo_root, out);
    if hi_root > lo_root {
        put(hi_root, out);
    }
    n
}

/// The root of `c` in `[l, r]` where `c` changes sign (`fl = c(l)`, `fr = c(r)`, of opposite
/// signs) to about `tol` (relative): a regula-falsi first guess, then Newton steps, replaced by bisection whenever they
/// would leave the shrinking bracket.
#[inline(always)]
fn refine(c: &[Real], mut l: Real, mut r: Real, fl: Real, fr: Real, tol: Real) -> Real {
    let neg_at_l = fl < 0.0;
    // The chord's zero is a much better start than the midpoint (typically saving 2–3 Newton
    // iterations, which dominate the cost).
    let mut x = l - fl * (r - l) / (fr - fl);
    if !(x > l && x < r) {
        x = 0.5 * (l + r);
    }
    for _ in 0..100 {
        let (f, df) = eval_with_derivative(c, x);
        if f == 0.0 {
            return x;
        }
        if (f < 0.0) == neg_at_l {
            l = x;
        } else {
            r = x;
        }
        let newton = x - f / df;
        // `!(a && b)` also catches a NaN step (df == 0).
        let nx = if newton > l && newton < r { newton } else { 0.5 * (l + r) };
        // A Newton step of `tol` means the iterate was already ~tol² from a simple root; near
        // a double root (linear convergence) the error is still ≲ tol.
        let scale = 1.0 + nx.abs();
        if (nx - x).abs() <= tol * scale || r - l <= 4.0 * Real::EPSILON * scale {
            return nx;
        }
        x = nx;
    }
    x
}

/// Nodes of the 5-point Gauss–Legendre rule on `[-1, 1]`.
const GL_X: [Real; 5] =
    [-0.906_179_845_938_664, -0.538_469_310_105_683_1, 0.0, 0.538_469_310_105_683_1, 0.906_179_845_938_664];
/// Weights of the 5-point Gauss–Legendre rule on `[-1, 1]`.
const GL_W: [Real; 5] = [
    0.236_926_885_056_189_1,
    0.478_628_670_499_366_5,
    0.568_888_888_888_888_9,
    0.478_628_670_499_366_5,
    0.236_926_885_056_189_1,
];

/// `∫_a^b f` by the 5-point Gauss–Legendre rule (exact for polynomials of degree ≤ 9).
#[inline]
pub(crate) fn gauss_legendre_5(a: Real, b: Real, f: impl Fn(Real) -> Real) -> Real {
    let half = 0.5 * (b - a);
    let mid = 0.5 * (a + b);
    let mut sum = 0.0;
    for k in 0..5 {
        sum += GL_W[k] * f(mid + half * GL_X[k]);
    }
    sum * half
}

/// [`gauss_legendre_5`] on each of the `N` equal intervals of `[0, 1]`: `out[k]` is
/// `gauss_legendre_5(k / N, (k + 1) / N, f)`, bit for bit (the same operations in the same
/// order per interval), with the intervals side by side at each node so that the evaluations
/// vectorize. A Hermite piece's arc-length table is 32 of them, built at every replan.
#[inline]
pub(crate) fn gauss_legendre_5_uniform<const N: usize>(f: impl Fn(Real) -> Real, out: &mut [Real; N]) {
    let mut half = [0.0; N];
    let mut mid = [0.0; N];
    for k in 0..N {
        let (a, b) = (k as Real / N as Real, (k + 1) as Real / N as Real);
        half[k] = 0.5 * (b - a);
        mid[k] = 0.5 * (a + b);
    }
    *out = [0.0; N];
    for j in 0..5 {
        for k in 0..N {
            out[k] += GL_W[j] * f(mid[k] + half[k] * GL_X[j]);
        }
    }
    for k in 0..N {
        out[k] *= half[k];
    }
}

/// `tan(kπ/16)` for `k = 0..=4`, the centres of [`polar_angle`]'s reduction sectors, and the
/// arctangents of those doubles.
const ATAN_TAN: [Real; 5] = [0.0, 0.198_912_367_379_658, 0.414_213_562_373_095_03, 0.668_178_637_919_298_9, 1.0];
const ATAN_ANGLE: [Real; 5] = [0.0, FRAC_PI_8 * 0.5, FRAC_PI_8, FRAC_PI_8 * 1.5, FRAC_PI_4];
/// `tan((2k+1)π/32)`, the sector boundaries (their exact values do not matter).
const ATAN_SPLIT: [Real; 4] =
    [0.098_491_403_357_164_25, 0.303_346_683_607_342_4, 0.534_511_135_950_791_6, 0.820_678_790_828_660_2];
/// `atan(w) / w` as a polynomial in `u = w²` for `u <= 0.0098`: the degree-5 Chebyshev
/// economization of the Taylor series (truncation error 3.3e-17 relative).
const ATAN_POLY: [Real; 6] = [
    1.0,
    -0.333_333_333_333_095_34,
    0.199_999_999_716_362_8,
    -0.142_857_019_170_159_14,
    0.111_086_705_042_320_5,
    -0.088_683_488_915_410_86,
];

/// The polar angle of `(x, y)` in `[0, 2π)`: `y.atan2(x)`, plus 2π when that is negative,
/// to within 2e-15 rad, at a fraction of the library call's latency. NaN in gives NaN out;
/// the origin gives 0 (or π for `x = −0`), like `atan2`.
///
/// Why: the arc queries need the polar angle of a point every step, and `atan2` was the
/// most expensive part of them. The octant is reduced by comparisons to one of five sectors
/// of width π/16 centred at `kπ/16`; the rotation into the sector needs a single division,
/// after which `|w| <= tan(π/32) < 0.0985` and a degree-11 odd polynomial (Estrin's scheme,
/// for a short dependency chain) gives `atan(w)` to rounding. The octant, half-plane and
/// sign bookkeeping is folded into one constant `B` and a sign, so the chain after the
/// polynomial is a single addition.
#[inline(always)]
pub(crate) fn polar_angle(y: Real, x: Real) -> Real {
    use std::f64::consts::{FRAC_PI_2, PI, TAU};
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay > ax;
    let (num, den) = if swap { (ax, ay) } else { (ay, ax) };
    let k = (num > ATAN_SPLIT[0] * den) as usize
        + (num > ATAN_SPLIT[1] * den) as usize
        + (num > ATAN_SPLIT[2] * den) as usize
        + (num > ATAN_SPLIT[3] * den) as usize;
    let tk = ATAN_TAN[k];
    // tan(α − θk) for tan α = num / den: exactly num / den in the first sector.
    let w = (num - tk * den) / (den + tk * num);
    let u = w * w;
    let u2 = u * u;
    let c = &ATAN_POLY;
    let series = (c[0] + c[1] * u) + u2 * (c[2] + c[3] * u) + (u2 * u2) * (c[4] + c[5] * u);
    // atan(w); 0 at the origin (where w is 0/0).
    let p = if den == 0.0 && num == 0.0 { 0.0 } else { w * series };
    // α = θk + p in [0, π/4]; the first-quadrant angle is α or π/2 − α, the upper half-plane
    // one that or π minus it, the lower half-plane one 2π minus it: always B ± p.
    let a = ATAN_ANGLE[k];
    let (b, minus) = match (swap, x.is_sign_negative()) {
        (false, false) => (a, false),
        (true, false) => (FRAC_PI_2 - a, true),
        (false, true) => (PI - a, true),
        (true, true) => (FRAC_PI_2 + a, false),
    };
    let (b, minus) = if y < 0.0 { (TAU - b, !minus) } else { (b, minus) };
    b + if minus { -p } else { p }
}

/// `tan(kπ/8)` for `k = 0..=2` (the sector centres of [`atan_plus`]) and the arctangents of
/// those doubles; `tan(π/16)` and `tan(3π/16)` split the sectors.
const ATAN8_TAN: [Real; 3] = [0.0, 0.414_213_562_373_095_03, 1.0];
const ATAN8_ANGLE: [Real; 3] = [0.0, FRAC_PI_8, FRAC_PI_4];
const ATAN8_SPLIT: [Real; 2] = [0.198_912_367_379_658, 0.668_178_637_919_298_9];
/// `atan(w) / w` as a polynomial in `u = w²` for `u <= 0.0396`: the degree-7 Chebyshev
/// economization of the Taylor series (truncation error 9.4e-18 relative).
const ATAN8_POLY: [Real; 8] = [
    1.0,
    -0.333_333_333_333_303,
    0.199_999_999_983_872_6,
    -0.142_857_139_586_004_1,
    0.111_110_784_764_104_88,
    -0.090_891_360_699_019_32,
    0.076_386_416_752_446_63,
    -0.058_088_485_748_209_26,
];

/// `offset + atan(y / x)` for `x > 0`, to within 1e-15 rad (plus the rounding of the sum),
/// with a shorter dependency chain than [`polar_angle`]: no quadrant to sort out, three
/// sectors of width π/8 centred at `kπ/8` (two comparisons), one division, then
/// `|w| <= tan(π/16) < 0.199` and a degree-15 odd polynomial (Estrin's scheme). The offset,
/// the octant and the sign of `y` are folded into one constant and a sign, so the chain
/// ends with a single addition. `x <= 0` or NaN inputs give meaningless results: callers
/// test `x > 0` first.
///
/// Why: an arc of at most a half turn sees every point of its sector within ±π/2 of its
/// middle radius, so the polar angle of a point from the arc's start is `sweep / 2 +
/// atan(cross / dot)` against that radius, `dot > 0`.
#[inline(always)]
pub(crate) fn atan_plus(y: Real, x: Real, offset: Real) -> Real {
    use std::f64::consts::FRAC_PI_2;
    let ay = y.abs();
    let swap = ay > x;
    let (num, den) = if swap { (x, ay) } else { (ay, x) };
    let k = (num > ATAN8_SPLIT[0] * den) as usize + (num > ATAN8_SPLIT[1] * den) as usize;
    let tk = ATAN8_TAN[k];
    let w = (num - tk * den) / (den + tk * num);
    let u = w * w;
    let u2 = u * u;
    let u4 = u2 * u2;
    let c = &ATAN8_POLY;
    let series = ((c[0] + c[1] * u) + u2 * (c[2] + c[3] * u)) + u4 * ((c[4] + c[5] * u) + u2 * (c[6] + c[7] * u));
    let p = w * series;
    // atan(ay / x) = b ± p with b = θk or π/2 − θk; for y < 0 the whole is negated.
    let a = ATAN8_ANGLE[k];
    let (b, minus) = if swap { (FRAC_PI_2 - a, true) } else { (a, false) };
    let (b, minus) = if y < 0.0 { (offset - b, !minus) } else { (offset + b, minus) };
    b + if minus { -p } else { p }
}

/// [`atan_plus`] on SIMD lanes: the same operations in the same order on every lane, so
/// each lane's result is the scalar one bit for bit (for `x >= 0`, as `atan_plus` requires;
/// the sector index is chosen by selects instead of a table lookup).
#[inline(always)]
pub(crate) fn atan_plus_lanes<S: Lane>(y: S, x: S, offset: S) -> S {
    use std::f64::consts::FRAC_PI_2;
    let ay = y.abs();
    let swap = ay.gt(x);
    let (num, den) = (S::select(swap, x, ay), S::select(swap, ay, x));
    let k1 = num.gt(den.scale(ATAN8_SPLIT[0]));
    let k2 = num.gt(den.scale(ATAN8_SPLIT[1]));
    // Macros, not closures: a closure might stay out of line, without the caller's target
    // features. The entry k = k1 + k2, as in the scalar code, whatever the two comparisons say.
    macro_rules! pick {
        ($v:expr) => {
            S::select(
                k2,
                S::select(k1, S::splat($v[2]), S::splat($v[1])),
                S::select(k1, S::splat($v[1]), S::splat($v[0])),
            )
        };
    }
    let (tk, a) = (pick!(ATAN8_TAN), pick!(ATAN8_ANGLE));
    let w = num.sub(tk.mul(den)).div(den.add(tk.mul(num)));
    let u = w.mul(w);
    let u2 = u.mul(u);
    let u4 = u2.mul(u2);
    let c = &ATAN8_POLY;
    macro_rules! term {
        ($i:expr) => {
            S::splat(c[$i]).add(u.scale(c[$i + 1]))
        };
    }
    let series = term!(0).add(u2.mul(term!(2))).add(u4.mul(term!(4).add(u2.mul(term!(6)))));
    let p = w.mul(series);
    let b = S::select(swap, S::splat(FRAC_PI_2).sub(a), a);
    let neg_y = y.lt(S::splat(0.0));
    let b = S::select(neg_y, offset.sub(b), offset.add(b));
    // `minus` is `swap` flipped where y < 0: `swap != neg_y`.
    let minus = S::or(S::andnot(neg_y, swap), S::andnot(swap, neg_y));
    b.add(S::select(minus, p.neg(), p))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_uniform_gauss_legendre_table_is_the_rule_per_interval_bit_for_bit() {
        // A Hermite speed's shape (the square root of a quartic) and a few others.
        let fs: [&dyn Fn(Real) -> Real; 3] = [
            &|t| ((3.0 * t * t - 2.0 * t + 0.7).powi(2) + (1.0 - 4.0 * t * t * t).powi(2)).sqrt(),
            &|t| (7.3 * t).sin() + 1e-3 / (t + 0.01),
            &|t| t.exp(),
        ];
        for f in fs {
            let mut table = [0.0; 32];
            gauss_legendre_5_uniform(f, &mut table);
            for (k, v) in table.iter().enumerate() {
                let one = gauss_legendre_5(k as Real / 32.0, (k + 1) as Real / 32.0, f);
                assert_eq!(v.to_bits(), one.to_bits(), "interval {k}");
            }
            let mut seven = [0.0; 7];
            gauss_legendre_5_uniform(f, &mut seven);
            assert_eq!(seven[3].to_bits(), gauss_legendre_5(3.0 / 7.0, 4.0 / 7.0, f).to_bits());
        }
    }

    fn roots(c: &[Real], lo: Real, hi: Real) -> Vec<Real> {
        let mut out = [0.0; MAX_DEG];
        let n = roots_in(c, lo, hi, &mut out);
        out[..n].to_vec()
    }

    #[test]
    fn cubic_with_three_roots() {
        // (x - 0.1)(x - 0.5)(x - 0.9)
        let (a, b, c) = (0.1, 0.5, 0.9);
        let coef = [-a * b * c, a * b + b * c + a * c, -(a + b + c), 1.0];
        let r = roots(&coef, 0.0, 1.0);
        assert_eq!(r.len(), 3);
        for (x, want) in r.iter().zip([a, b, c]) {
            assert!((x - want).abs() < 1e-14, "{x} vs {want}");
        }
    }

    #[test]
    fn quintic_and_degenerate_cases() {
        // (x-0.2)(x-0.4)(x-0.6)(x-0.8)(x-1.5): four roots in [0, 1].
        let mut c = vec![1.0];
        for z in [0.2, 0.4, 0.6, 0.8, 1.5] {
            let mut n = vec![0.0; c.len() + 1];
            for (i, &ci) in c.iter().enumerate() {
                n[i + 1] += ci;
                n[i] -= z * ci;
            }
            c = n;
        }
        let r = roots(&c, 0.0, 1.0);
        assert_eq!(r.len(), 4);
        for (x, want) in r.iter().zip([0.2, 0.4, 0.6, 0.8]) {
            assert!((x - want).abs() < 1e-12);
        }
        // No real roots, a touching double root that evaluates to exactly zero, a zero
        // polynomial and NaN coefficients must all be handled without panicking.
        assert!(roots(&[1.0, 0.0, 1.0], -2.0, 2.0).is_empty());
        assert_eq!(roots(&[0.25, -1.0, 1.0], 0.0, 1.0), vec![0.5]);
        assert!(roots(&[0.0, 0.0, 0.0, 0.0], 0.0, 1.0).len() <= 2);
        assert!(roots(&[Real::NAN, 1.0, 1.0], 0.0, 1.0).is_empty());
    }

    /// The closed-form critical points: both roots of well- and badly-scaled quadratics to a
    /// few ulps, none for a double or a complex pair, the linear case; and random cubics whose
    /// three roots in [0, 1] (at least 0.02 apart) are found through them to 1e-11, the
    /// Newton tolerance's reach (the recursive critical points gave the same roots).
    #[test]
    fn quadratic_critical_points_and_random_cubics() {
        let q = |c: [Real; 3], lo: Real, hi: Real| {
            let mut out = [0.0; MAX_DEG];
            let n = quadratic_roots_in(&c, lo, hi, &mut out);
            out[..n].to_vec()
        };
        // (x − 0.3)(x − 0.7) and 1e-9 · (x − 1e-6)(x − 0.5): no cancellation in the small root.
        let r = q([0.21, -1.0, 1.0], 0.0, 1.0);
        assert!(r.len() == 2 && (r[0] - 0.3).abs() < 1e-15 && (r[1] - 0.7).abs() < 1e-15, "{r:?}");
        let r = q([1e-9 * 0.5e-6, -1e-9 * 0.500001, 1e-9], 0.0, 1.0);
        assert!(r.len() == 2 && (r[0] / 1e-6 - 1.0).abs() < 1e-12 && (r[1] - 0.5).abs() < 1e-15, "{r:?}");
        assert!(q([0.25, -1.0, 1.0], 0.0, 1.0).is_empty(), "a double root is no sign change");
        assert!(q([1.0, 0.0, 1.0], -2.0, 2.0).is_empty());
        assert_eq!(q([-0.5, 2.0, 0.0], 0.0, 1.0), vec![0.25]);
        assert_eq!(q([0.21, -1.0, 1.0], 0.5, 1.0), vec![0.7]);
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for _ in 0..20_000 {
            let mut z: [Real; 3] = [rng.random(), rng.random(), rng.random()];
            z.sort_by(|a, b| a.total_cmp(b));
            if z[1] - z[0] < 0.02 || z[2] - z[1] < 0.02 {
                continue;
            }
            let k: Real = rng.random_range(-3.0..3.0);
            let coef =
                [-z[0] * z[1] * z[2] * k, (z[0] * z[1] + z[1] * z[2] + z[0] * z[2]) * k, -(z[0] + z[1] + z[2]) * k, k];
            let r = roots(&coef, 0.0, 1.0);
            assert_eq!(r.len(), 3, "{z:?}");
            for (x, want) in r.iter().zip(z) {
                assert!((x - want).abs() < 1e-11, "{x} vs {want}");
            }
        }
    }

    #[test]
    fn gauss_legendre_is_exact_for_degree_nine() {
        let f = |x: Real| x.powi(9) - 3.0 * x.powi(4) + 1.0;
        let exact = |x: Real| x.powi(10) / 10.0 - 3.0 * x.powi(5) / 5.0 + x;
        let got = gauss_legendre_5(0.3, 1.7, f);
        assert!((got - (exact(1.7) - exact(0.3))).abs() < 1e-12);
    }

    #[test]
    fn polar_angle_matches_the_library() {
        use rand::{Rng, SeedableRng};
        let reference = |y: Real, x: Real| {
            let a = y.atan2(x);
            if a < 0.0 { a + std::f64::consts::TAU } else { a }
        };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        let mut worst: Real = 0.0;
        for i in 0..2_000_000 {
            let (y, x): (Real, Real) = if i % 2 == 0 {
                (rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0))
            } else {
                let a: Real = rng.random_range(-4.0..4.0);
                let r: Real = 10f64.powf(rng.random_range(-6.0..6.0));
                (r * a.sin(), r * a.cos())
            };
            worst = worst.max((polar_angle(y, x) - reference(y, x)).abs());
        }
        assert!(worst < 2e-15, "worst error {worst:e}");
        // Axes, signed zeros, the diagonals, tiny angles and the sector boundaries.
        let mut special = vec![
            (0.0, 1.0),
            (0.0, -1.0),
            (-0.0, -1.0),
            (-0.0, 1.0),
            (1.0, 0.0),
            (-1.0, 0.0),
            (1.0, -0.0),
            (-1.0, -0.0),
            (0.0, 0.0),
            (0.0, -0.0),
            (-0.0, -0.0),
            (1.0, 1.0),
            (-1.0, -1.0),
            (1e-300, 1.0),
            (-1e-300, 1.0),
            (1.0, 1e-300),
        ];
        for b in ATAN_SPLIT.iter().chain(&ATAN_TAN) {
            special.extend([(*b, 1.0), (1.0, *b), (-*b, -1.0), (-1.0, *b)]);
        }
        for (y, x) in special {
            let (got, want) = (polar_angle(y, x), reference(y, x));
            assert!((got - want).abs() < 2e-15, "{y} {x}: {got} vs {want}");
        }
        for k in 0..5 {
            assert!((ATAN_TAN[k].atan() - ATAN_ANGLE[k]).abs() <= 1e-16);
            assert!((ATAN_ANGLE[k] - k as Real * std::f64::consts::PI / 16.0).abs() < 1e-15);
        }
        assert!(polar_angle(Real::NAN, 1.0).is_nan() && polar_angle(1.0, Real::NAN).is_nan());
        assert!(polar_angle(Real::NAN, 0.0).is_nan() && polar_angle(0.0, Real::NAN).is_nan());
    }

    #[test]
    fn atan_plus_matches_the_library() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut worst: Real = 0.0;
        for i in 0..2_000_000 {
            let (y, x, off): (Real, Real, Real) = if i % 2 == 0 {
                (rng.random_range(-2.0..2.0), rng.random_range(1e-9..2.0), 0.0)
            } else {
                let a: Real = rng.random_range(-1.57..1.57);
                let r: Real = 10f64.powf(rng.random_range(-6.0..6.0));
                (r * a.sin(), r * a.cos(), rng.random_range(0.0..1.6))
            };
            worst = worst.max((atan_plus(y, x, off) - (off + (y / x).atan())).abs());
        }
        assert!(worst < 2e-15, "worst error {worst:e}");
        for b in ATAN8_SPLIT.iter().chain(&ATAN8_TAN).chain(&[0.0, 1e-300, 1e300]) {
            for (y, x) in [(*b, 1.0), (1.0, *b), (-*b, 1.0), (-1.0, *b)] {
                if x > 0.0 {
                    assert!((atan_plus(y, x, 0.5) - (0.5 + (y / x).atan())).abs() < 2e-15, "{y} {x}");
                }
            }
        }
        for k in 0..3 {
            assert!((ATAN8_TAN[k].atan() - ATAN8_ANGLE[k]).abs() <= 1e-16);
        }
    }
}
