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

