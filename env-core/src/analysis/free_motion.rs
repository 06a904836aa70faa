//! Long runs of the dimensionless free motion (2.35) at `u_σ = α`, `u_δ = 0` (§2.3): what the
//! paper's figs. 2.8–2.12 show, and the bifurcation at `α = −ν`.
//!
//! * [`FIGURE_SETS`]: the `(τ, ν, α)` of figs. 2.8–2.12.
//! * [`long_run`]: a run with the largest `V` of (2.46) and the extrema of `ξ2` located to the
//!   integrator's accuracy; a limit cycle repeats its extrema, an irregular attractor does not.
//! * [`lyapunov_exponents`]: the two largest finite-time Lyapunov exponents (Benettin's method
//!   with Gram–Schmidt on the tangent flow of the analytic [`jacobian`]). On a limit cycle the
//!   largest is 0 (the flow direction) and the next negative; on an irregular attractor the
//!   largest is positive and the next is the flow's 0.
//! * [`settle`]: where a run ends, for the bifurcation: straight motion (2.36) for `α > −ν`,
//!   one of the circles (2.37) for `α < −ν` (where they are stable, (2.43)–(2.45)).

use super::dimensionless::{circling_equilibria, jacobian, lyapunov, rhs, rhs_reduced, straight_equilibrium};
use super::rk4;
use crate::math::Real;

/// The `(name, τ, ν, α)` of the paper's figs. 2.8–2.12 (the digest's §3.B): limit cycles for
/// the first three, irregular bounded attractors for the last two.
pub const FIGURE_SETS: [(&str, Real, Real, Real); 5] = [
    ("2.8", 0.69, 1.51, -1.5),
    ("2.9", 0.53, 2.2, -1.98),
    ("2.10", 0.2, 11.2, -5.3),
    ("2.11", 0.7, 3.5, -5.3),
    ("2.12", 0.5, 8.0, -16.3),
];

/// The step [`long_run`] and [`lyapunov_exponents`] integrate (2.35) with (dimensionless).
pub const LONG_RUN_STEP: Real = 0.005;

/// The extrema of `ξ2` along a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Extrema {
    /// The maxima, in time order.
    pub maxima: Vec<Real>,
    /// The minima, in time order.
    pub minima: Vec<Real>,
    /// The times of the maxima.
    pub maxima_times: Vec<Real>,
}

impl Extrema {
    /// The mean of the maxima and their largest deviation from it.
    pub fn maxima_spread(&self) -> (Real, Real) {
        spread(&self.maxima)
    }

    /// The mean of the minima and their largest deviation from it.
    pub fn minima_spread(&self) -> (Real, Real) {
        spread(&self.minima)
    }

    /// The mean time between successive maxima (the period of a limit cycle), NaN with fewer
    /// than two.
    pub fn mean_period(&self) -> Real {
        let t = &self.maxima_times;
        if t.len() < 2 { Real::NAN } else { (t[t.len() - 1] - t[0]) / (t.len() - 1) as Real }
    }
}

fn spread(v: &[Real]) -> (Real, Real) {
    if v.is_empty() {
        return (Real::NAN, Real::NAN);
    }
    let mean = v.iter().sum::<Real>() / v.len() as Real;
    (mean, v.iter().fold(0.0, |m: Real, p| m.max((p - mean).abs())))
}

/// A long run of (2.35) at `u_σ = α`, `u_δ = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct LongRun {
    /// The largest `V` of (2.46) over the run (with its start).
    pub v_max: Real,
    /// The largest `‖ξ‖∞` over the run.
    pub peak: Real,
    /// The state at the end.
    pub end: [Real; 4],
    /// The `ξ2` extrema after `record_from`.
    pub extrema: Extrema,
    /// Whether every state stayed finite.
    pub finite: bool,
}

/// Runs (2.35) for `t̃ = duration` from `xi0` with RK4 at [`LONG_RUN_STEP`], recording the
/// extrema of `ξ2` after `t̃ = record_from`: the states where `ξ2' = −ξ1ξ2 + ξ4` changes sign,
/// located inside the step that brackets them by bisection on the length of one RK4 step from
/// its start (so to the integrator's accuracy, not the sampling's).
pub fn long_run(tau: Real, nu: Real, alpha: Real, xi0: [Real; 4], duration: Real, record_from: Real) -> LongRun {
    let h = LONG_RUN_STEP;
    let f = |x: &[Real; 4]| rhs(x, tau, nu, alpha, 0.0);
    let slope = |x: &[Real; 4]| -x[0] * x[1] + x[3];
    let norm = |x: &[Real; 4]| x.iter().fold(0.0, |m: Real, v| m.max(v.abs()));
    let mut xi = xi0;
    let mut out =
        LongRun { v_max: lyapunov(&xi, tau, nu), peak: norm(&xi), end: xi, extrema: Extrema::default(), finite: true };
    let steps = (duration / h).round() as usize;
    for k in 0..steps {
        let next = rk4(f, xi, h, 1);
        if !next.iter().all(|v| v.is_finite()) {
            out.finite = false;
            break;
        }
        out.v_max = out.v_max.max(lyapunov(&next, tau, nu));
        out.peak = out.peak.max(norm(&next));
        let t = k as Real * h;
        let (s0, s1) = (slope(&xi), slope(&next));
        if t >= record_from && s0 * s1 < 0.0 {
            let (mut lo, mut hi) = (0.0, h);
            for _ in 0..50 {
                let mid = 0.5 * (lo + hi);
                if slope(&rk4(f, xi, mid, 1)) * s0 > 0.0 {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            let dt = 0.5 * (lo + hi);
            let at = rk4(f, xi, dt, 1)[1];
            if s0 > 0.0 {
                out.extrema.maxima.push(at);
                out.extrema.maxima_times.push(t + dt);
            } else {
                out.extrema.minima.push(at);
            }
        }
        xi = next;
    }
    out.end = xi;
    out
}

/// The two largest finite-time Lyapunov exponents of (2.35) at `u_σ = α` (per unit of
/// dimensionless time), measured over `t̃ ∈ [transient, transient + duration]` from `xi0`:
/// the state and two tangent vectors advanced together by RK4 at [`LONG_RUN_STEP`] on
/// `ξ' = f(ξ)`, `w' = J(ξ) w`, orthonormalized (Gram–Schmidt) every unit of time, the
/// exponents the mean logarithmic growth of the orthogonalized vectors.
pub fn lyapunov_exponents(
    tau: Real,
    nu: Real,
    alpha: Real,
    xi0: [Real; 4],
    transient: Real,
    duration: Real,
) -> [Real; 2] {
    let h = LONG_RUN_STEP;
    let xi = rk4(|x| rhs(x, tau, nu, alpha, 0.0), xi0, h, (transient / h).round() as usize);
    // y = (ξ, w1, w2).
    let f = |y: &[Real; 12]| {
        let x = [y[0], y[1], y[2], y[3]];
        let d = rhs(&x, tau, nu, alpha, 0.0);
        let j = jacobian(&x, tau, nu);
        let mut out = [0.0; 12];
        out[..4].copy_from_slice(&d);
        for v in 0..2 {
            for r in 0..4 {
                out[4 + 4 * v + r] = (0..4).map(|c| j[(r, c)] * y[4 + 4 * v + c]).sum();
            }
        }
        out
    };
    let mut y = [0.0; 12];
    y[..4].copy_from_slice(&xi);
    y[4] = 1.0;
    y[9] = 1.0;
    let per = (1.0 / h).round() as usize;
    let blocks = (duration.max(1.0)).round() as usize;
    let mut sums = [0.0; 2];
    for _ in 0..blocks {
        y = rk4(f, y, h, per);
        // Gram–Schmidt on w1, w2.
        let dot = |a: usize, b: usize, y: &[Real; 12]| (0..4).map(|i| y[a + i] * y[b + i]).sum::<Real>();
        let n1 = dot(4, 4, &y).sqrt();
        for i in 0..4 {
            y[4 + i] /= n1;
        }
        let p = dot(4, 8, &y);
        for i in 0..4 {
            y[8 + i] -= p * y[4 + i];
        }
        let n2 = dot(8, 8, &y).sqrt();
        for i in 0..4 {
            y[8 + i] /= n2;
        }
        sums[0] += n1.ln();
        sums[1] += n2.ln();
    }
    let t = blocks as Real * per as Real * h;
    [sums[0] / t, sums[1] / t]
}

/// The state (2.35) reaches from `xi0` after `t̃ = duration` at `u_σ = α`, by RK4 at
/// [`LONG_RUN_STEP`] (for the bifurcation at `α = −ν`: straight motion (2.36) above it, the
/// circles (2.37) below it where they are stable). At `τ = 0` it is the reduced model (2.38)
/// from `(ξ1, ξ2)` of `xi0`, with the currents algebraic: `ξ3 = α − ξ1`, `ξ4 = −νξ2`.
pub fn settle(tau: Real, nu: Real, alpha: Real, xi0: [Real; 4], duration: Real) -> [Real; 4] {
    let h = LONG_RUN_STEP;
    let steps = (duration / h).round() as usize;
    if tau == 0.0 {
        let x = rk4(|x| rhs_reduced(x, nu, alpha), [xi0[0], xi0[1]], h, steps);
        return [x[0], x[1], alpha - x[0], -nu * x[1]];
    }
    rk4(|x| rhs(x, tau, nu, alpha, 0.0), xi0, h, steps)
}

/// How [`sampled_run`] and [`path_of_a`] sample a run of `duration` every `every` time units:
/// `(RK4 steps of` [`LONG_RUN_STEP`] `per sample, samples after the start)`, a sample at least
/// every step.
pub fn sampling(duration: Real, every: Real) -> (usize, usize) {
    let per = (every / LONG_RUN_STEP).round().max(1.0) as usize;
    (per, (duration / (per as Real * LONG_RUN_STEP)).floor() as usize)
}

/// A run of (2.35) at `u_σ = α` from `xi0` (at `τ = 0` the reduced model, as [`settle`]),
/// `xi0` and then a state every `every` time units over `duration` into `out` (cleared first).
pub fn sampled_run(
    (tau, nu, alpha): (Real, Real, Real),
    xi0: [Real; 4],
    duration: Real,
    every: Real,
    out: &mut Vec<[Real; 4]>,
) {
    let (per, samples) = sampling(duration, every);
    out.clear();
    out.push(xi0);
    let mut x = xi0;
    for _ in 0..samples {
        x = settle(tau, nu, alpha, x, per as Real * LONG_RUN_STEP);
        out.push(x);
    }
}

/// The path of the axle midpoint A along a run of (2.35) at `u_σ = α` from `xi0`: the
/// kinematics `ẋ = V cos ψ`, `ẏ = V sin ψ`, `ψ̇ = Ω` in the scales (2.34),
/// `dx̃/dt̃ = ξ1 cos ψ`, `dỹ/dt̃ = ξ1 sin ψ`, `dψ/dt̃ = Ψ_h ξ2` (`x = L_h x̃`), integrated with the
/// state by RK4 at [`LONG_RUN_STEP`] from the origin heading along `x`. Samples every
/// `every` time units `(x̃, ỹ, ψ)` into `out` (cleared first), for `t̃ ∈ [0, duration]`. The
/// paths of figs. 2.8–2.12 need a robot for `Ψ_h`: [`realize`](super::dimensionless::realize)
/// gives one.
pub fn path_of_a(
    (tau, nu, alpha): (Real, Real, Real),
    xi0: [Real; 4],
    psi_h: Real,
    duration: Real,
    every: Real,
    out: &mut Vec<[Real; 3]>,
) {
    let h = LONG_RUN_STEP;
    let f = |y: &[Real; 7]| {
        let d = rhs(&[y[0], y[1], y[2], y[3]], tau, nu, alpha, 0.0);
        let (s, c) = y[6].sin_cos();
        [d[0], d[1], d[2], d[3], y[0] * c, y[0] * s, psi_h * y[1]]
    };
    let (per, samples) = sampling(duration, every);
    let mut y = [xi0[0], xi0[1], xi0[2], xi0[3], 0.0, 0.0, 0.0];
    out.clear();
    out.push([0.0; 3]);
    for _ in 0..samples {
        y = rk4(f, y, h, per);
        out.push([y[4], y[5], y[6]]);
    }
}

/// The spectral abscissa (largest real part of the eigenvalues of (2.35)'s Jacobian) at the
/// straight motion (2.36) (`circling = false`) or at the circles (2.37) (NaN where they do
/// not exist, `α ≥ −ν`): negative where the equilibrium is stable (figs. 2.7 a and b).
pub fn equilibrium_abscissa(tau: Real, nu: Real, alpha: Real, circling: bool) -> Real {
    let xi = if circling {
        match circling_equilibria(nu, alpha) {
            Some(c) => c[0],
            None => return Real::NAN,
        }
    } else {
        straight_equilibrium(alpha)
    };
    super::eigenvalues(&jacobian(&xi, tau, nu)).iter().map(|z| z.re).fold(Real::NEG_INFINITY, Real::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// On a stable equilibrium the exponents are its eigenvalues' real parts: at the straight
    /// motion of (τ, ν, α) = (0.1, 1, −0.5) the roots of (2.40) are −0.559, −8.941 (of
    /// `τλ² + (1 + ατ)λ + ν + α`) and −1.127, −8.873 (of `τλ² + λ + 1`), so −0.559 and −1.127.
    /// At τ = 0 a run is the reduced model (2.38): it ends on its circle (2.39),
    /// `(−ν, ±√(−α−ν))`, a stable focus for 8(−α−ν) > 1, with the currents algebraic.
    #[test]
    fn the_reduced_model_ends_on_its_circle() {
        let (nu, alpha) = (1.0, -2.0);
        let x = settle(0.0, nu, alpha, [alpha, 0.1, 0.0, 0.0], 200.0);
        assert!((x[0] + nu).abs() < 1e-9 && (x[1] - 1.0).abs() < 1e-9, "{x:?}");
        assert!((x[2] - (alpha - x[0])).abs() < 1e-15 && (x[3] + nu * x[1]).abs() < 1e-15);
        // Fig. 2.7: the straight motion loses stability at α = −ν, the circles gain it.
        assert!(equilibrium_abscissa(0.1, nu, -0.99, false) < 0.0);
        assert!(equilibrium_abscissa(0.1, nu, -1.01, false) > 0.0);
        assert!(equilibrium_abscissa(0.1, nu, -1.01, true) < 0.0);
        assert!(equilibrium_abscissa(0.1, nu, -0.99, true).is_nan());
    }

    /// On the circle (2.37) A's path is a circle of the radius `R_A/L_h = ξ1*/(Ψ_h ξ2*)`
    /// (dimensionless; (2.39)), here for (τ, ν, α) = (0.1, 1, −1.5) and Ψ_h = −2.4.
    #[test]
    fn the_path_of_a_on_the_circle_is_the_circle_of_2_39() {
        let (tau, nu, alpha, psi_h) = (0.1, 1.0, -1.5, -2.4);
        let xi = circling_equilibria(nu, alpha).unwrap()[0];
        let mut path = Vec::new();
        path_of_a((tau, nu, alpha), xi, psi_h, 20.0, 0.05, &mut path);
        let radius = (xi[0] / (psi_h * xi[1])).abs();
        // The centre is at distance R to the left or right of the start, across the heading.
        let centre = [0.0, if xi[0] * psi_h * xi[1] > 0.0 { radius } else { -radius }];
        for p in &path {
            let d = (p[0] - centre[0]).hypot(p[1] - centre[1]);
            assert!((d - radius).abs() < 1e-9 * radius.max(1.0), "{p:?}: {d} vs {radius}");
        }
    }

    #[test]
    fn the_exponents_of_a_stable_equilibrium_are_its_eigenvalues() {
        let (tau, nu, alpha) = (0.1, 1.0, -0.5);
        let ev = super::super::eigenvalues(&jacobian(&[alpha, 0.0, 0.0, 0.0], tau, nu));
        let mut re: Vec<Real> = ev.iter().map(|z| z.re).collect();
        re.sort_by(|a, b| b.total_cmp(a));
        let l = lyapunov_exponents(tau, nu, alpha, [alpha, 1e-3, 0.0, 0.0], 0.0, 4000.0);
        assert!((l[0] - re[0]).abs() < 0.003, "{l:?} vs {re:?}");
        assert!((l[1] - re[1]).abs() < 0.003, "{l:?} vs {re:?}");
    }

    /// The flow's direction gives a zero exponent: the largest on a limit cycle (fig. 2.9,
    /// the next negative), the second on the irregular attractor (fig. 2.12, the largest
    /// positive).
    #[test]
    fn limit_cycles_have_a_zero_exponent_and_irregular_attractors_a_positive_one() {
        let (_, tau, nu, alpha) = FIGURE_SETS[1];
        let l = lyapunov_exponents(tau, nu, alpha, [alpha + 0.1, 0.1, 0.0, 0.0], 500.0, 1000.0);
        assert!(l[0].abs() < 0.01 && l[1] < -0.05, "fig. 2.9: {l:?}");
        let (_, tau, nu, alpha) = FIGURE_SETS[4];
        let l = lyapunov_exponents(tau, nu, alpha, [alpha + 0.1, 0.1, 0.0, 0.0], 500.0, 1000.0);
        assert!(l[0] > 0.04 && l[1].abs() < 0.005, "fig. 2.12: {l:?}");
    }
}
