//! §2: the tricycle (2.16), the drive model's scales, equilibria, stability and bounded
//! solutions (2.34)–(2.47), and the lateral system with the ruler (2.48)–(2.56).

use super::{Sink, roots};
use crate::analysis::dimensionless::{
    circle_radius, circling_conditions, circling_equilibria, jacobian, lateral_a4, lateral_to_dimensionless,
    observability_matrix, realize, ruler_output, straight_equilibrium, straight_stable, sum_voltage_for_alpha,
};
use crate::analysis::free_motion::{FIGURE_SETS, long_run, lyapunov_exponents, settle};
use crate::analysis::{drive_reference, eigenvalues, linearize_lateral, rk4};
use crate::math::Real;
use crate::models::tricycle::singular_points;
use crate::models::{DriveInput, DriveParams, DriveState};

/// §2.1: the singular points of (2.16) for the paper's p (the digest's §3.D).
pub(super) fn tricycle(s: &mut Sink) {
    let p = [0.671, 0.664, 0.456, 6.0, 4.12];
    let want = [
        ("P1", "saddle", [-0.66839, 3.45339]),
        ("P2", "stable node", [-3.45963, -0.66737]),
        ("P3", "unstable node", [0.66737, 3.45963]),
        ("P4", "saddle", [-3.45339, 0.66839]),
    ];
    for (pt, (name, kind, ev)) in singular_points(&p).iter().zip(want) {
        s.text("2.1", "(2.16)", format!("{name}: type"), kind, kind, pt.kind.name());
        let mut got: Vec<Real> = pt.eigenvalues.iter().map(|z| z.re).collect();
        got.sort_by(Real::total_cmp);
        for (i, (g, w)) in got.iter().zip(ev).enumerate() {
            s.value("2.1", "(2.16)", format!("{name}: eigenvalue {}", i + 1), None, w, *g, 5e-6);
        }
    }
}

/// §2.3: the scales (2.34) of the proposed robot, the steady motion (2.36) by simulation, the
/// straight and circling equilibria of (2.35) at the figures' parameters.
pub(super) fn drive(s: &mut Sink) {
    let p = DriveParams::proposed();
    s.value("2.3", "(2.34)", "T_h of the proposed robot (s)", None, 0.0603365, p.time_scale(), 5e-8);
    s.value("2.3", "(2.34)", "L_h (m)", None, -0.391223, p.length_scale(), 5e-7);
    s.value("2.3", "(2.34)", "tau", None, 0.00523381, p.tau(), 5e-9);
    s.value("2.3", "(2.34)", "nu", None, 1.08881, p.nu(), 5e-6);
    // (2.36): the speed the full model settles at under U1 = U2 = 12 V, by RK4 over 3 s.
    let u = DriveInput { voltage_right: 12.0, voltage_left: 12.0 };
    let st = drive_reference(&p, &DriveState::default(), u, 3.0, 1e-5);
    let v0 = p.wheel_radius * 12.0 / (p.gear_ratio * p.motor_constant);
    s.value("2.3", "(2.36)", "straight speed at U1 = U2 = 12 V (m/s), V = rU/(nc)", None, v0, st.speed, 1e-6);
    // (2.35): eigenvalues at the straight equilibrium (fig. 2.11's parameters), numerically.
    let (tau, nu, alpha) = (0.7, 3.5, -5.3);
    let j = jacobian(&straight_equilibrium(alpha), tau, nu);
    let ev = eigenvalues(&j);
    s.value(
        "2.3",
        "(2.36), (2.40)",
        "fig. 2.11, straight motion: the unstable eigenvalue",
        None,
        4.449361,
        ev[0].re,
        5e-7,
    );
    let circ = circling_equilibria(nu, alpha).expect("alpha < -nu");
    s.value("2.3", "(2.37)", "fig. 2.11, circling equilibrium: xi2", None, 1.341641, circ[0][1].abs(), 5e-7);
    s.value("2.3", "(2.37)", "fig. 2.11, circling equilibrium: xi4", None, 4.695743, circ[0][3].abs(), 5e-7);
    let ev = eigenvalues(&jacobian(&circ[0], tau, nu));
    s.value("2.3", "(2.42)–(2.45)", "fig. 2.11, circling: the largest real part", None, 1.272998, ev[0].re, 5e-7);
    // The stability conditions on a grid of (τ, ν, α), against the numerical eigenvalues of
    // (2.35)'s Jacobian at each equilibrium (points within 1e-9 of the boundary left out).
    let (mut straight, mut circling) = ((0, 0, 0), (0, 0, 0));
    for tau in [0.05, 0.2, 0.5, 0.7, 1.0, 2.0] {
        for nu in [0.3, 1.0, 2.2, 3.5, 8.0, 11.2] {
            let n = if s.quick { 41 } else { 161 };
            for k in 0..n {
                let alpha = -20.0 + 22.0 * k as Real / (n - 1) as Real;
                let abscissa = |xi: &[Real; 4]| eigenvalues(&jacobian(xi, tau, nu))[0].re;
                let a = abscissa(&straight_equilibrium(alpha));
                if a.abs() > 1e-9 {
                    straight.0 += 1;
                    straight.1 += usize::from((a < 0.0) == straight_stable(tau, nu, alpha));
                    straight.2 += usize::from(a < 0.0);
                }
                if let Some(c) = circling_equilibria(nu, alpha) {
                    let a = abscissa(&c[0]);
                    if a.abs() > 1e-9 {
                        circling.0 += 1;
                        circling.1 += usize::from((a < 0.0) == circling_conditions(tau, nu, alpha).all());
                        circling.2 += usize::from(a < 0.0);
                    }
                }
            }
        }
    }
    s.value(
        "2.3",
        "(2.40)–(2.41)",
        format!(
            "straight motion: grid points where the conditions agree with the eigenvalues (of {}, {} stable)",
            straight.0, straight.2
        ),
        None,
        straight.0 as Real,
        straight.1 as Real,
        0.0,
    );
    s.value(
        "2.3",
        "(2.42)–(2.45)",
        format!(
            "circling: grid points where the corrected conditions agree with the eigenvalues (of {}, {} stable)",
            circling.0, circling.2
        ),
        None,
        circling.0 as Real,
        circling.1 as Real,
        0.0,
    );
}

/// §2.3: the Lyapunov-like function (2.46) and its derivative (2.47) along (2.35), and the
/// boundedness of the figures' runs.
pub(super) fn lyapunov_checks(s: &mut Sink) {
    use crate::analysis::dimensionless::{lyapunov, lyapunov_derivative, lyapunov_derivative_max, rhs};
    let step =
        |xi: &[Real; 4], tau: Real, nu: Real, alpha: Real, h: Real| rk4(|x| rhs(x, tau, nu, alpha, 0.0), *xi, h, 1);
    // (2.47) against the rate of (2.46) along a simulated run (central differences).
    let (tau, nu, alpha) = (0.69, 1.51, -1.5);
    let h = 1e-4;
    let mut xi = [0.3, -0.8, 0.5, 1.2];
    let mut worst: Real = 0.0;
    for _ in 0..5000 {
        let next = step(&xi, tau, nu, alpha, h);
        let prev = step(&xi, tau, nu, alpha, -h);
        let rate = (lyapunov(&next, tau, nu) - lyapunov(&prev, tau, nu)) / (2.0 * h);
        worst = worst.max((rate - lyapunov_derivative(&xi, nu, alpha, 0.0)).abs());
        xi = next;
    }
    s.value(
        "2.3",
        "(2.46), (2.47)",
        "V' by (2.47) against the rate of V along a run of fig. 2.8: largest difference",
        None,
        0.0,
        worst,
        1e-6,
    );
    // The digest's note: V' is at most α²/2, on the hyperplane ξ3 = α/2, ξ4 = 0, however far out.
    let far = [1e3, -1e3, 0.5 * alpha, 0.0];
    s.value(
        "2.3",
        "(2.47)",
        "V' far from the origin (ξ1 = 10³, ξ2 = −10³, ξ3 = α/2, ξ4 = 0); the paper: < 0",
        None,
        lyapunov_derivative_max(alpha),
        lyapunov_derivative(&far, nu, alpha, 0.0),
        1e-12,
    );
    // Every run of figs. 2.8–2.12 stays bounded (the digest's §3.B).
    for (fig, (tau, nu, alpha)) in [
        ("2.8", (0.69, 1.51, -1.5)),
        ("2.9", (0.53, 2.2, -1.98)),
        ("2.10", (0.2, 11.2, -5.3)),
        ("2.11", (0.7, 3.5, -5.3)),
        ("2.12", (0.5, 8.0, -16.3)),
    ] {
        let mut xi = [alpha + 0.1, 0.1, 0.0, 0.0];
        let mut peak: Real = 0.0;
        for _ in 0..100_000 {
            xi = step(&xi, tau, nu, alpha, 2e-3);
            peak = peak.max(xi.iter().fold(0.0, |m: Real, x| m.max(x.abs())));
        }
        let bounded = if peak.is_finite() && peak < 1e3 { "bounded" } else { "unbounded" };
        s.text(
            "2.3",
            "(2.35)",
            format!("fig. {fig}: the run over 200 time units (largest ‖ξ‖∞ {peak:.2})"),
            "bounded",
            "bounded",
            bounded,
        );
    }
}

/// §2.4: the critical ruler positions (2.56), as the roots of the numerical observability
/// determinant of the lateral model (2.48)–(2.52) with the ruler output.
pub(super) fn ruler(s: &mut Sink) {
    for ((tau, nu, alpha), corrected, printed) in [
        ((0.1, 1.0, 1.0), [0.114922, 0.435078], [0.079744, 0.470256]),
        ((0.3, 0.5, 0.7), [0.307638, 0.398196], [0.186871, 0.518962]),
        ((0.05, 0.75, -0.05), [-0.068649, -0.002601], [-0.070067, -0.001183]),
    ] {
        let a = lateral_a4(tau, nu, alpha);
        let det = |h: Real| observability_matrix::<4, 1>(&a, &ruler_output(h)).determinant();
        let mut r = roots(det, -1.0, 1.0, 20_000);
        r.sort_by(Real::total_cmp);
        for (k, (want, pr)) in corrected.iter().zip(printed).enumerate() {
            let got = r.get(k).copied().unwrap_or(Real::NAN);
            s.value(
                "2.4",
                "(2.55), (2.56)",
                format!("(tau, nu, alpha) = ({tau}, {nu}, {alpha}): h{}", k + 1),
                Some(pr),
                *want,
                got,
                5e-7,
            );
        }
    }
    // (2.55): the observability determinant in closed form against the numerical one.
    for ((tau, nu, alpha), h) in [((0.1, 1.0, 1.0), 0.3), ((0.3, 0.5, 0.7), -0.2), ((0.05, 0.75, -0.05), 0.1)] {
        let a = lateral_a4(tau, nu, alpha);
        let det = observability_matrix::<4, 1>(&a, &ruler_output(h)).determinant();
        let closed = crate::analysis::dimensionless::observability_det(tau, nu, alpha, h);
        s.value(
            "2.4",
            "(2.54), (2.55)",
            format!("det N at (tau, nu, alpha) = ({tau}, {nu}, {alpha}), h = {h}, relative to the closed form"),
            None,
            1.0,
            det / closed,
            1e-9,
        );
    }
    // The controllability determinant (2.53), det K = alpha/tau^4, numerically.
    let (tau, nu, alpha) = (0.1, 1.0, 1.0);
    let a = lateral_a4(tau, nu, alpha);
    let b = crate::analysis::dimensionless::lateral_b4(tau);
    let k = crate::analysis::controllability_matrix::<4, 1>(&a, &b).determinant();
    s.value("2.4", "(2.53)", "det K at (0.1, 1, 1)", None, 10000.0, k, 1e-6);
    // The proposed robot at U1 = U2 = 12 V: the ruler distances h0 (m) where the numerical
    // lateral linearization (y, ψ, Ω, i_δ) with the output y + h0 ψ loses observability,
    // against the corrected (2.56) (the digest's §3.C: 0.33 mm and 68.16 mm).
    let p = DriveParams::proposed();
    let v0 = p.wheel_radius * 12.0 / (p.gear_ratio * p.motor_constant);
    let lin = linearize_lateral(&p, v0);
    let dimless = lateral_to_dimensionless(&p, &lin);
    let alpha = v0 * p.time_scale() / p.length_scale();
    let det = |h0: Real| {
        let c = nalgebra::RowVector4::new(1.0, h0, 0.0, 0.0);
        observability_matrix::<4, 1>(&lin.a, &c).determinant()
    };
    let mut got = roots(det, -0.2, 0.2, 40_000);
    got.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
    let (tau, nu) = (p.tau(), p.nu());
    if let Some((h1, h2)) = crate::analysis::dimensionless::critical_ruler_positions(tau, nu, alpha) {
        let mut want = [h1 * p.length_scale(), h2 * p.length_scale()];
        want.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
        for (k, w) in want.iter().enumerate() {
            s.value(
                "2.4",
                "(2.56)",
                format!("proposed robot at 12 V: critical ruler distance h0 {} (m)", k + 1),
                None,
                *w,
                got.get(k).copied().unwrap_or(Real::NAN),
                1e-7,
            );
        }
    }
    // The same from the dimensionless image of that linearization: α of (2.34) and A4.
    let a4 = lateral_a4(tau, nu, alpha);
    let worst = (dimless.a - a4).abs().max();
    s.value(
        "2.4",
        "(2.51)",
        "the proposed robot's lateral linearization, scaled by (2.34), against A4: largest difference",
        None,
        0.0,
        worst,
        1e-6,
    );
}

/// §2.3, figs. 2.8–2.12: what each run settles on. A limit cycle (figs. 2.8–2.10) has the
/// largest Lyapunov exponent 0 (the flow's direction) and the next negative, the same ξ2
/// maxima cycle after cycle and from every start; an irregular attractor (figs. 2.11–2.12)
/// has a positive largest exponent and the flow's 0 next.
pub(super) fn attractors(s: &mut Sink) {
    let (transient, duration) = if s.quick { (500.0, 1500.0) } else { (1000.0, 4000.0) };
    for (i, (fig, tau, nu, alpha)) in FIGURE_SETS.into_iter().enumerate() {
        let want = if i < 3 { "limit cycle" } else { "irregular attractor" };
        let start = [alpha + 0.1, 0.1, 0.0, 0.0];
        let l = lyapunov_exponents(tau, nu, alpha, start, transient, duration);
        // Classified by the exponents: 0.005 is 20× the 1/T resolution of the runs.
        let got = if l[0].abs() < 5e-3 && l[1] < -5e-3 {
            "limit cycle"
        } else if l[0] > 5e-3 && l[1].abs() < 5e-3 {
            "irregular attractor"
        } else {
            "unclear"
        };
        s.text(
            "2.3",
            "(2.35), figs. 2.8–2.12",
            format!("fig. {fig}: the attractor; Lyapunov exponents λ1 = {:.4}, λ2 = {:.4}", l[0], l[1]),
            want,
            want,
            got,
        );
        if i < 3 {
            // The cycle: its ξ2 amplitude from two far-apart starts (unique), and its period.
            let a = long_run(tau, nu, alpha, start, 2500.0, 2000.0);
            let b = long_run(tau, nu, alpha, [20.0, -15.0, 10.0, -30.0], 2500.0, 2000.0);
            let (amp_a, spread_a) = a.extrema.maxima_spread();
            let (amp_b, _) = b.extrema.maxima_spread();
            s.value(
                "2.3",
                "(2.35), figs. 2.8–2.10",
                format!(
                    "fig. {fig}: the cycle's ξ2 amplitude from ξ = (20, −15, 10, −30) against ξ = (α+0.1, 0.1, 0, 0) \
                     (period {:.4}, cycle to cycle within {spread_a:.1e})",
                    a.extrema.mean_period()
                ),
                None,
                amp_a,
                amp_b,
                1e-6 * amp_a.abs(),
            );
        }
    }
}

/// §2.3, figs. 2.5–2.6: the reduced model (2.38) (τ → 0). Its runs end on (α, 0) for
/// `α > −ν` and on a circle (2.39) for `α < −ν`; the types of the equilibria from the
/// numerical eigenvalues of its Jacobian against the digest's rule (trace −1, det 2(−α−ν):
/// nodes when 8(−α−ν) ≤ 1, foci otherwise; (α, 0) a node above −ν, a saddle below).
pub(super) fn reduced(s: &mut Sink) {
    use crate::analysis::dimensionless::rhs_reduced;
    use crate::analysis::free_motion::settle;
    let nu = 1.0;
    let kind = |xi: [Real; 2], alpha: Real| {
        let f = |x: &[Real; 2], _: &[Real; 0]| rhs_reduced(x, nu, alpha);
        let j = crate::analysis::jacobians(f, &xi, &[]).a;
        let ev = eigenvalues(&j);
        let (re0, re1) = (ev[0].re, ev[1].re);
        if ev[0].im.abs() > 1e-9 {
            if re0 < 0.0 { "stable focus" } else { "unstable focus" }
        } else if re0 * re1 < 0.0 {
            "saddle"
        } else if re0 < 0.0 && re1 < 0.0 {
            "stable node"
        } else {
            "unstable node"
        }
    };
    for (fig, alpha) in [("2.5", -0.5), ("2.6", -1.1), ("2.6", -2.0)] {
        let straight = if alpha > -nu { "stable node" } else { "saddle" };
        s.text(
            "2.3",
            "(2.38)",
            format!("fig. {fig}, ν = 1, α = {alpha}: (α, 0)"),
            straight,
            straight,
            kind([alpha, 0.0], alpha),
        );
        let end = settle(0.0, nu, alpha, [alpha, 0.05, 0.0, 0.0], 300.0);
        if let Some(c) = crate::analysis::dimensionless::reduced_circling_equilibria(nu, alpha) {
            let want = if 8.0 * (-alpha - nu) <= 1.0 { "stable node" } else { "stable focus" };
            s.text(
                "2.3",
                "(2.39)",
                format!("fig. {fig}, ν = 1, α = {alpha}: the circle (−ν, √(−α−ν))"),
                want,
                want,
                kind(c[0], alpha),
            );
            let d = (end[0] - c[0][0]).hypot(end[1] - c[0][1]);
            s.value(
                "2.3",
                "(2.38), (2.39)",
                format!("fig. {fig}, α = {alpha}: a run's distance from the circle at the end"),
                None,
                0.0,
                d,
                1e-9,
            );
        } else {
            let d = (end[0] - alpha).hypot(end[1]);
            s.value(
                "2.3",
                "(2.38)",
                format!("fig. {fig}, α = {alpha}: a run's distance from (α, 0) at the end"),
                None,
                0.0,
                d,
                1e-9,
            );
        }
    }
}

/// §2.3: the bifurcation at `α = −ν` in simulation. For `(τ, ν) = (0.1, 1)` runs of (2.35)
/// from near straight motion end on it, `ξ2 → 0`, for `α > −ν`, and on the circle (2.37),
/// `|ξ2| = √(−α−ν)`, for `α < −ν`; the full dimensional model of a robot realizing `(τ, ν)`
/// ([`realize`]) traces a circle of the radius `R_A = √(J/m) ξ1*/ξ2*` of (2.38)–(2.39).
pub(super) fn bifurcation(s: &mut Sink) {
    let (tau, nu) = (0.1, 1.0);
    for alpha in [-0.5, -0.9, -1.1, -1.5, -2.5] {
        let end = settle(tau, nu, alpha, [alpha, 0.05, 0.0, 0.0], 400.0);
        let want = circling_equilibria(nu, alpha).map_or(0.0, |c| c[0][1]);
        let which = if alpha > -nu { "(2.36), straight" } else { "(2.37), circling" };
        s.value(
            "2.3",
            "(2.36)–(2.39)",
            format!("bifurcation, (τ, ν) = (0.1, 1), α = {alpha}: |ξ2| at the end, {which}"),
            None,
            want,
            end[1].abs(),
            1e-6,
        );
    }
    // The circle in the dimensional model: the proposed robot's motors and wheels, its platform
    // inertia and inductance set for (τ, ν) = (0.1, 1), the battery lifted for α = −1.5.
    let alpha = -1.5;
    let p = realize(&DriveParams { battery_voltage: 1e4, ..DriveParams::proposed() }, tau, nu);
    let u = 0.5 * sum_voltage_for_alpha(&p, alpha);
    let u = DriveInput { voltage_right: u, voltage_left: u };
    let t_h = p.time_scale();
    let start = DriveState { speed: alpha * p.length_scale() / t_h, yaw_rate: 0.3, ..DriveState::default() };
    let settled = drive_reference(&p, &start, u, 300.0 * t_h, tau * t_h / 50.0);
    // Three points a third of a turn apart on the traced path: their circumradius.
    let third = (std::f64::consts::TAU / 3.0 / settled.yaw_rate).abs();
    let b = drive_reference(&p, &settled, u, third, tau * t_h / 50.0);
    let c = drive_reference(&p, &b, u, third, tau * t_h / 50.0);
    let (pa, pb, pc) = ([settled.x, settled.y], [b.x, b.y], [c.x, c.y]);
    let d = |p: [Real; 2], q: [Real; 2]| (p[0] - q[0]).hypot(p[1] - q[1]);
    let area2 = ((pb[0] - pa[0]) * (pc[1] - pa[1]) - (pc[0] - pa[0]) * (pb[1] - pa[1])).abs();
    let traced = d(pa, pb) * d(pb, pc) * d(pc, pa) / (2.0 * area2);
    let xi = circling_equilibria(nu, alpha).expect("alpha < -nu")[0];
    s.value(
        "2.3",
        "(2.38)–(2.39)",
        "the circle's radius R_A = √(J/m) ξ1*/ξ2* (m), traced by the full model at (τ, ν, α) = (0.1, 1, −1.5)",
        None,
        circle_radius(&p, &xi).abs(),
        traced,
        1e-6 * circle_radius(&p, &xi).abs(),
    );
}
