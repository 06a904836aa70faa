//! Small numerical kernels shared by the pieces: real roots of low-degree polynomials on an
//! interval and 5-point Gauss–Legendre quadrature.
//!
//! Everything here works on fixed-size stack arrays so the per-step queries stay
//! allocation-free.

use crate::math::Real;

/// Highest polynomial degree [`roots_in`] accepts (the Hermite nearest-point equation is a
/// quintic).
pub(crate) const MAX_DEG: usize = 5;

/// Evaluates `c[0] + c[1] x + … + c[n] x^n` by Horner's rule.
#[inline]
pub(crate) fn eval(c: &[Real], x: Real) -> Real {
    let mut acc = 0.0;
    for &ci in c.iter().rev() {
        acc = acc * x + ci;
    }
    acc
}

/// The polynomial and its first derivative at `x` (one Horner pass for both).
#[inline]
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
fn roots_in_tol(c: &[Real], lo: Real, hi: Real, out: &mut [Real; MAX_DEG], tol: Real) -> usize {
    let deg = c.len().saturating_sub(1).min(MAX_DEG);
    let c = &c[..(deg + 1).min(c.len())];
    if deg == 0 || lo.is_nan() || hi.is_nan() || lo > hi {
        return 0;
    }
    if deg == 1 {
        if c[1] != 0.0 {
            let x = -c[0] / c[1];
            if x >= lo && x <= hi {
                out[0] = x;
                return 1;
            }
        }
        return 0;
    }
    // Critical points split the interval into monotone pieces.
    let mut dc = [0.0; MAX_DEG];
    for i in 1..=deg {
        dc[i - 1] = i as Real * c[i];
    }
    let mut crit = [0.0; MAX_DEG];
    // Critical points only delimit the monotone intervals: an error δ in one changes the
    // polynomial's value there by O(δ²), which can flip a sign only at a near-tangency
    // (|value| ≲ 1e-14), so they need far less accuracy than the roots themselves.
    let nc = roots_in_tol(&dc[..deg], lo, hi, &mut crit, 1e-7);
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

/// The root of `c` in `[l, r]` where `c` changes sign (`fl = c(l)`, `fr = c(r)`, of opposite
/// signs) to about `tol` (relative): a regula-falsi first guess, then Newton steps, replaced by bisection whenever they
/// would leave the shrinking bracket.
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

/// `tan(kπ/16)` for `k = 0..=4` (the centres of [`atan2`]'s reduction sectors) and the
/// arctangents of those doubles.
const ATAN_TAN: [Real; 5] = [0.0, 0.198_912_367_379_658, 0.414_213_562_373_095_03, 0.668_178_637_919_298_9, 1.0];
const ATAN_ANGLE: [Real; 5] =
    [0.0, 0.196_349_540_849_362_07, 0.392_699_081_698_724_14, 0.589_048_622_548_086_2, 0.785_398_163_397_448_3];
/// `tan((2k+1)π/32)`, the sector boundaries (their exact values do not matter).
const ATAN_SPLIT: [Real; 4] = [0.098_491_403_357_164_25, 0.303_346_683_607_342_4, 0.534_511_135_950_791_6, 0.820_678_790_828_660_2];

/// `atan2(y, x)` in (−π, π], the same function as [`f64::atan2`] to within a few 1e-16 rad
/// (signed zeros and NaN propagate the same way), at a fraction of the cost.
///
/// Why: the arc queries need the polar angle of a point every step, and the library call is
/// the most expensive part of them. The octant is reduced by comparisons to one of five
/// sectors of width π/16 centred at `kπ/16`; the rotation into the sector needs a single
/// division, after which `|w| <= tan(π/32) < 0.0985` and eight terms of the Taylor series of
/// `atan` leave a truncation error below 1e-18.
#[inline]
pub(crate) fn atan2(y: Real, x: Real) -> Real {
    let (ax, ay) = (x.abs(), y.abs());
    let swap = ay > ax;
    let (num, den) = if swap { (ax, ay) } else { (ay, ax) };
    let k = (num > ATAN_SPLIT[0] * den) as usize
        + (num > ATAN_SPLIT[1] * den) as usize
        + (num > ATAN_SPLIT[2] * den) as usize
        + (num > ATAN_SPLIT[3] * den) as usize;
    let tk = ATAN_TAN[k];
    // tan(a − θk) for tan a = num / den; exactly num / den in the first sector.
    let w = (num - tk * den) / (den + tk * num);
    let u = w * w;
    let series = 1.0
        - u * (1.0 / 3.0
            - u * (1.0 / 5.0
                - u * (1.0 / 7.0 - u * (1.0 / 9.0 - u * (1.0 / 11.0 - u * (1.0 / 13.0 - u * (1.0 / 15.0)))))));
    // atan(num / den) in [0, π/4]; 0 for the origin (where w is 0/0).
    let mut a = if den == 0.0 { 0.0 } else { ATAN_ANGLE[k] + w * series };
    if swap {
        a = std::f64::consts::FRAC_PI_2 - a;
    }
    if x.is_sign_negative() {
        a = std::f64::consts::PI - a;
    }
    if y.is_sign_negative() { -a } else { a }
}

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn gauss_legendre_is_exact_for_degree_nine() {
        let f = |x: Real| x.powi(9) - 3.0 * x.powi(4) + 1.0;
        let exact = |x: Real| x.powi(10) / 10.0 - 3.0 * x.powi(5) / 5.0 + x;
        let got = gauss_legendre_5(0.3, 1.7, f);
        assert!((got - (exact(1.7) - exact(0.3))).abs() < 1e-12);
    }

    #[test]
    fn fast_atan2_matches_the_library() {
        use rand::{Rng, SeedableRng};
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
            let err = (atan2(y, x) - y.atan2(x)).abs();
            worst = worst.max(err);
        }
        assert!(worst < 1e-15, "worst error {worst:e}");
        // Axes, signed zeros, the diagonal and the sector boundaries.
        for (y, x) in [(0.0, 1.0), (0.0, -1.0), (-0.0, -1.0), (-0.0, 1.0), (1.0, 0.0), (-1.0, 0.0), (1.0, -0.0),
            (0.0, 0.0), (0.0, -0.0), (-0.0, -0.0), (1.0, 1.0), (-1.0, -1.0), (1e-300, 1.0), (1.0, 1e-300)]
        {
            let (got, want) = (atan2(y, x), y.atan2(x));
            assert!((got - want).abs() < 1e-15 && got.is_sign_negative() == want.is_sign_negative(), "{y} {x}: {got} vs {want}");
        }
        for b in ATAN_SPLIT.iter().chain(&ATAN_TAN) {
            for (y, x) in [(*b, 1.0), (1.0, *b), (-*b, -1.0)] {
                assert!((atan2(y, x) - y.atan2(x)).abs() < 1e-15);
            }
        }
        for k in 0..5 {
            assert!((ATAN_TAN[k].atan() - ATAN_ANGLE[k]).abs() <= 1e-16 && (ATAN_ANGLE[k] - k as Real * std::f64::consts::PI / 16.0).abs() < 1e-15);
        }
        assert!(atan2(Real::NAN, 1.0).is_nan() && atan2(1.0, Real::NAN).is_nan());
    }
}
