//! The paper, reproduced: each analytic result of the paper as a [`Check`], the value the paper
//! prints beside the digest's corrected one (where an erratum applies) and what the simulator's
//! models give, with a pass/fail against a stated tolerance. `python -m wheelgym repro` prints
//! them and writes the report; the Rust tests run them too.
//!
//! The simulator's value is computed from the models the environments run, not from the
//! closed form under test: eigenvalues of the numerical linearization of the nonlinear model,
//! roots of the numerical observability determinant, the heading by integrating (3.2), the
//! inverse model's voltages, the tricycle's Jacobians. Sections so far: §2.1, §2.3–2.4, §3, §4, §5.

use crate::analysis::dimensionless::{
    circling_conditions, circling_equilibria, jacobian, lateral_a4, observability_matrix, ruler_output,
    straight_equilibrium, straight_stable,
};
use crate::analysis::gyrowheel::linearize_lateral;
use crate::analysis::program::{ProgramMotion, TrackedPoint, TwoQuarterCircles};
use crate::analysis::{drive_reference, eigenvalues, rk4};
use crate::math::Real;
use crate::models::gyrowheel::GyroParams;
use crate::models::tricycle::singular_points;
use crate::models::{DriveParams, DriveState};
use nalgebra::{Complex, SMatrix};

/// One analytic result of the paper, checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Check {
    /// The paper's section, e.g. `"2.4"`.
    pub section: &'static str,
    /// The equations or figure it checks, e.g. `"(2.56)"`.
    pub equation: &'static str,
    /// What is compared.
    pub quantity: String,
    /// What the paper prints (`"—"` where it prints nothing to compare, e.g. only a plot).
    pub paper: String,
    /// The digest's corrected or computed value: the reference.
    pub reference: String,
    /// What the simulator's models give.
    pub simulated: String,
    /// The tolerance the comparison uses.
    pub tolerance: String,
    /// Whether the simulated value is within the tolerance of the reference.
    pub passed: bool,
}

/// The sections [`checks`] knows, in the paper's order.
pub const SECTIONS: [&str; 6] = ["2.1", "2.3", "2.4", "3", "4", "5"];

/// `x` to 7 significant digits.
fn num(x: Real) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (6 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{x:.decimals$}")
}

fn close(sim: Real, reference: Real, tol: Real) -> bool {
    (sim - reference).abs() <= tol
}

struct Sink {
    out: Vec<Check>,
}

impl Sink {
    #[allow(clippy::too_many_arguments)]
    fn value(
        &mut self,
        section: &'static str,
        eq: &'static str,
        q: impl Into<String>,
        paper: Option<Real>,
        reference: Real,
        sim: Real,
        tol: Real,
    ) {
        self.out.push(Check {
            section,
            equation: eq,
            quantity: q.into(),
            paper: paper.map_or("—".into(), num),
            reference: num(reference),
            simulated: num(sim),
            tolerance: format!("± {tol:.1e}"),
            passed: close(sim, reference, tol),
        });
    }

    #[allow(clippy::too_many_arguments)]
    fn text(
        &mut self,
        section: &'static str,
        eq: &'static str,
        q: impl Into<String>,
        paper: &str,
        reference: &str,
        sim: &str,
    ) {
        self.out.push(Check {
            section,
            equation: eq,
            quantity: q.into(),
            paper: paper.into(),
            reference: reference.into(),
            simulated: sim.into(),
            tolerance: "equal".into(),
            passed: reference == sim,
        });
    }
}

/// §2.1: the singular points of (2.16) for the paper's p (the digest's §3.D).
fn tricycle(s: &mut Sink) {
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
fn drive(s: &mut Sink) {
    let p = DriveParams::proposed();
    s.value("2.3", "(2.34)", "T_h of the proposed robot (s)", None, 0.0603365, p.time_scale(), 5e-8);
    s.value("2.3", "(2.34)", "L_h (m)", None, -0.391223, p.length_scale(), 5e-7);
    s.value("2.3", "(2.34)", "tau", None, 0.00523381, p.tau(), 5e-9);
    s.value("2.3", "(2.34)", "nu", None, 1.08881, p.nu(), 5e-6);
    // (2.36): the speed the full model settles at under U1 = U2 = 12 V, by RK4 over 3 s.
    let u = crate::models::DriveInput { voltage_right: 12.0, voltage_left: 12.0 };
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
            for k in 0..41 {
                let alpha = -20.0 + 0.55 * k as Real;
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
fn lyapunov_checks(s: &mut Sink) {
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

/// Roots in `[lo, hi]` of `f`, by a scan of `n` cells and bisection.
fn roots(f: impl Fn(Real) -> Real, lo: Real, hi: Real, n: usize) -> Vec<Real> {
    let mut out = Vec::new();
    let h = (hi - lo) / n as Real;
    for i in 0..n {
        let (mut a, mut b) = (lo + i as Real * h, lo + (i + 1) as Real * h);
        let (mut fa, fb) = (f(a), f(b));
        if fa == 0.0 {
            out.push(a);
            continue;
        }
        if fa * fb > 0.0 {
            continue;
        }
        for _ in 0..200 {
            let m = 0.5 * (a + b);
            let fm = f(m);
            if fa * fm <= 0.0 {
                b = m;
            } else {
                a = m;
                fa = fm;
            }
        }
        out.push(0.5 * (a + b));
    }
    out
}

/// §2.4: the critical ruler positions (2.56), as the roots of the numerical observability
/// determinant of the lateral model (2.48)–(2.52) with the ruler output.
fn ruler(s: &mut Sink) {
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
    // The controllability determinant (2.53), det K = alpha/tau^4, numerically.
    let (tau, nu, alpha) = (0.1, 1.0, 1.0);
    let a = lateral_a4(tau, nu, alpha);
    let b = crate::analysis::dimensionless::lateral_b4(tau);
    let k = crate::analysis::controllability_matrix::<4, 1>(&a, &b).determinant();
    s.value("2.4", "(2.53)", "det K at (0.1, 1, 1)", None, 10000.0, k, 1e-6);
}

/// §3: program motion along (3.4) (the digest's §3.E).
fn program(s: &mut Sink) {
    let robot = DriveParams { reduced: true, ..DriveParams::proposed() };
    let path = TwoQuarterCircles { radius: 1.0, speed: 1.0 };
    let t1 = path.t1();
    for (h, psi1) in [(0.1, 1.47063), (0.2, 1.36953), (0.5, 1.07802)] {
        let prog = ProgramMotion { path: &path, point: TrackedPoint::ahead(h), robot: &robot };
        let heading = prog.headings(0.0, t1, 1e-4, &[]).last().map_or(Real::NAN, |x| x.1);
        s.value("3", "(3.2), (3.5)", format!("psi(t1), h = {h} m, psi0 = 0 (rad)"), None, psi1, heading, 5e-6);
    }
    let prog = ProgramMotion { path: &path, point: TrackedPoint::ahead(0.2), robot: &robot };
    let psi = path.heading(t1, 0.2, 0.0);
    let (b, a) = (prog.at(t1, psi, false), prog.at(t1, psi, true));
    s.value(
        "3",
        "(3.3), (2.28)",
        "jump of U_delta at t1, h = 0.2 m (V)",
        None,
        -2.105,
        a.voltage_difference - b.voltage_difference,
        5e-4,
    );
    s.value("3", "(3.3), (2.28)", "jump of U_sigma at t1 (V)", None, 0.550, a.voltage_sum - b.voltage_sum, 5e-4);
    let prog = ProgramMotion { path: &path, point: TrackedPoint::ahead(0.1), robot: &robot };
    let u0 = prog.at(0.0, 1.0, true);
    s.value(
        "3",
        "fig. 3.3",
        "U2 at t = 0+, h = 0.1 m, psi0 = 1 (V): beyond the 24 V battery",
        None,
        24.51,
        u0.voltage_left,
        5e-3,
    );
}

/// §4: the fix from one beacon (4.11), corrected, on noiseless data (the printed sign puts it
/// on the far side of the beacon), and the spline's curvature jumps at its joints (the paper
/// calls the spline of (4.3)–(4.5) C²; the digest's 6-beacon example).
fn navigation(s: &mut Sink) {
    use crate::courses::{Course, Piece};
    use crate::estimation::fix_from_one_beacon;
    use crate::field::{Side, snake_route};
    use crate::math::Vec2;
    use crate::planning::{SplineShape, joint_curvature_jumps, route_waypoints, turning_points};

    let l = 0.17;
    let (x, y, phi, v, w, b) = (0.3, -0.2, 0.4, 1.0, 0.5, Vec2::new(3.0, 1.0));
    let d = b - Vec2::new(x, y);
    let (rho, alpha) = (d.norm(), d.angle() - phi);
    let alpha_rate = v * alpha.sin() / rho - w;
    let fix = fix_from_one_beacon(b, alpha, alpha_rate, v + w * l, v - w * l, phi, l)
        .unwrap_or(Vec2::new(Real::NAN, Real::NAN));
    let printed = Vec2::new(2.0 * b.x - fix.x, 2.0 * b.y - fix.y);
    s.value(
        "4",
        "(4.11)",
        "fix from one beacon, noiseless: its error (m)",
        Some((printed - Vec2::new(x, y)).norm()),
        0.0,
        (fix - Vec2::new(x, y)).norm(),
        1e-9,
    );

    let m: Vec<Vec2> = [(0.0, 0.0), (1.2, 0.1), (3.0, -0.1), (4.1, 0.2), (6.0, 0.0), (7.0, 0.1)]
        .map(|(x, y)| Vec2::new(x, y))
        .to_vec();
    let route = snake_route(6, Side::Left, false);
    let mut turning = vec![];
    turning_points(&m, &route, &mut turning);
    let mut wps = vec![];
    route_waypoints(&m, &route, &turning, SplineShape { offset: 0.5, tangent: 1.5 }, &mut wps);
    let pieces: Vec<Piece> = wps
        .windows(2)
        .map(|p| Piece::Hermite { p0: p[0].point, p1: p[1].point, q0: p[0].tangent, q1: p[1].tangent })
        .collect();
    let jumps = Course::new(pieces, false).map(|c| joint_curvature_jumps(&c)).unwrap_or_default();
    for (k, want) in [(1, 0.0888), (2, 0.0857)] {
        let got = jumps.get(k).copied().unwrap_or(Real::NAN);
        s.value(
            "4",
            "(4.3)–(4.5)",
            format!("the spline's curvature jump at joint {} (1/m); the paper: C²", k + 1),
            Some(0.0),
            want,
            got,
            5e-5,
        );
    }
}

/// §5: the gyrowheel's lateral model (5.5) from the numerical linearization of the nonlinear
/// model, and the stability bound (5.6) (the digest's §3.G).
fn gyrowheel(s: &mut Sink) {
    // The digest's lateral model (§3.G): wheel, housing, rotor and pinion as one 10 kg mass at
    // the wheel centre (the default robot keeps the pinion below it).
    let p = GyroParams { m1: 10.0, m3: 0.0, Ip: 0.0, ..GyroParams::proposed() };
    for (omega, fall, nutation) in [(0.0, 5.66671, 143.20708), (4.0, 5.66298, 143.30152)] {
        let l = linearize_lateral(&p, omega);
        let ev = eigenvalues(&l.a);
        let pick =
            |t: Complex<Real>| *ev.iter().min_by(|x, y| (*x - t).norm().total_cmp(&(*y - t).norm())).expect("5 roots");
        s.value(
            "5",
            "(5.5)",
            format!("open loop at omega = {omega}: the falling root"),
            None,
            fall,
            pick(Complex::new(fall, 0.0)).re,
            5e-6,
        );
        s.value(
            "5",
            "(5.5)",
            format!("open loop at omega = {omega}: the nutation"),
            None,
            nutation,
            pick(Complex::new(0.0, nutation)).im,
            5e-6,
        );
        // (5.6): the k5 at which the closed loop's movable roots cross into the left half-plane.
        let abscissa = |k5: Real| {
            let k = nalgebra::RowVector5::new(0.0, 0.0, 0.0, 0.5, k5);
            let a: SMatrix<Real, 5, 5> = l.a - l.b * k;
            eigenvalues(&a).iter().filter(|z| z.norm() > 1e-7).map(|z| z.re).fold(Real::MIN, Real::max)
        };
        let bound = roots(abscissa, 5.0, 60.0, 550).first().copied().unwrap_or(Real::NAN);
        let c = p.lateral(omega);
        s.value(
            "5",
            "(5.6)",
            format!("k5 bound at omega = {omega} (N m/rad)"),
            Some(c.k5_bound_printed()),
            c.k5_bound(),
            bound,
            1e-4,
        );
    }
}

/// The checks of `section` (every section when None), in the paper's order. `quick` is for
/// CI; every check is quick so far.
pub fn checks(section: Option<&str>, _quick: bool) -> Result<Vec<Check>, String> {
    if let Some(sec) = section
        && !SECTIONS.contains(&sec)
    {
        return Err(format!("repro: unknown section {sec:?}; expected one of {}", SECTIONS.join(", ")));
    }
    let mut s = Sink { out: Vec::new() };
    let want = |x: &str| section.is_none_or(|sec| sec == x);
    if want("2.1") {
        tricycle(&mut s);
    }
    if want("2.3") {
        drive(&mut s);
        lyapunov_checks(&mut s);
    }
    if want("2.4") {
        ruler(&mut s);
    }
    if want("3") {
        program(&mut s);
    }
    if want("4") {
        navigation(&mut s);
    }
    if want("5") {
        gyrowheel(&mut s);
    }
    Ok(s.out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_check_passes() {
        let all = checks(None, true).unwrap();
        assert!(all.len() > 30, "{}", all.len());
        for c in &all {
            assert!(c.passed, "{c:?}");
        }
        for sec in SECTIONS {
            assert!(all.iter().any(|c| c.section == sec), "{sec}");
        }
        assert!(checks(Some("9"), true).is_err());
        assert!(checks(Some("2.4"), true).unwrap().iter().all(|c| c.section == "2.4"));
    }
}
