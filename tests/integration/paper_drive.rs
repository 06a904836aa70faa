//! §2.2–§2.3 on the dimensional drive model: straight motion (2.36), the scales (2.34) of the
//! proposed robots (digest §3.A, §4.1), and the loss of stability at α = −ν with the circling
//! motion (2.37)/(2.39) that replaces it (digest §1.4).

use env_core::analysis::dimensionless::{
    Scales, circle_radius, circling_equilibria, straight_eigenvalues, sum_voltage_for_alpha,
};
use env_core::analysis::{drive_reference, straight_motion};
use env_core::models::{DriveInput, DriveParams, DriveState, DriveStepper, consistent_currents};
use wheelgym_tests::{assert_abs, assert_rel, run};

fn equal(u: f64) -> DriveInput {
    DriveInput { voltage_right: u, voltage_left: u }
}

/// (2.36) in dimensional units (digest §1.4, §4.1): with equal voltages `U1 = U2 = U` the
/// proposed robot, started turning with unequal currents, settles on straight motion at
/// `V = rU/(nc)` with zero yaw rate and zero currents, both with the exponential stepper and
/// with the RK4 reference. Tolerances: V to 1e-9 relative, Ω to 1e-9 rad/s, currents 1e-7 A
/// after 3 s (the slowest mode decays like e^{−t/T_h}, T_h = 0.06 s); the two integrators'
/// headings agree to 1e-6 rad.
#[test]
fn equal_voltages_settle_on_straight_motion_2_36() {
    let p = DriveParams::proposed();
    let stepper = DriveStepper::new(p, 0.01, 4);
    let s0 = DriveState { yaw_rate: 0.8, speed: 0.2, current_right: 1.5, current_left: -0.4, ..Default::default() };
    let nc = p.gear_ratio * p.motor_constant;
    for u in [3.0, 6.0, 12.0, 20.0, -8.0] {
        let want = p.wheel_radius * u / nc;
        assert_rel("straight_speed", p.straight_speed(u), want, 1e-14);
        let fast = run(&stepper, s0, equal(u), 300);
        let reference = drive_reference(&p, &s0, equal(u), 3.0, p.electrical_time_constant() / 50.0);
        for (name, s) in [("stepper", &fast), ("reference", &reference)] {
            assert_rel(&format!("{name}: V at U = {u} V"), s.speed, want, 1e-9);
            assert_abs(&format!("{name}: Ω at U = {u} V"), s.yaw_rate, 0.0, 1e-9);
            assert_abs(&format!("{name}: i1 at U = {u} V"), s.current_right, 0.0, 1e-7);
            assert_abs(&format!("{name}: i2 at U = {u} V"), s.current_left, 0.0, 1e-7);
        }
        assert_abs(&format!("heading, stepper vs reference, U = {u} V"), fast.heading, reference.heading, 1e-6);
    }
}

/// Digest §3.A: the reduced mass and inertia of (2.25), the scales (2.34) and the dimensionless
/// parameters of the proposed robot (digest §4.1), to 1e-5 relative (the digest's 6 figures).
#[test]
fn proposed_robot_scales_3a() {
    let p = DriveParams::proposed();
    assert_rel("m", p.mass(), 8.25403, 1e-5);
    assert_rel("J", p.inertia(), 0.219085, 1e-5);
    assert_rel("T_h", p.time_scale(), 0.0603365, 1e-5);
    assert_rel("L_h", p.length_scale(), -0.391223, 1e-5);
    assert_rel("Ψ_h", p.angle_scale(), -2.40133, 1e-5);
    assert_rel("τ", p.tau(), 0.00523381, 1e-5);
    assert_rel("ν", p.nu(), 1.08881, 1e-5);
    assert_rel("α per volt", p.alpha_per_volt(), -0.00676426, 1e-5);
    assert_rel("α at U1 = U2 = 12 V", 24.0 * p.alpha_per_volt(), -0.162342, 1e-5);
    // The voltage scale of (2.34) is the inverse of α per volt.
    assert_rel("U_σ per u_σ", Scales::of(&p).voltage_sigma, 1.0 / p.alpha_per_volt(), 1e-12);
}

/// Digest §4.1: the straight-line critical speed `V* = 2n²c²l²/(|a| m1 r² R)` is 7.06 m/s for
/// the proposed robot and 0.90 m/s for variant B (to the digest's 0.005 m/s), equals the speed
/// `−ν L_h/T_h` of straight motion at `α = −ν` (1e-12 relative), and variant B reaches it at
/// `U_σ ≈ 13 V` (digest: "the bifurcation occurs at U_σ ≈ 13 V", checked within 0.5 V) with the
/// other variant-B numbers of §4.1 (ν = 0.387, τ = 0.0021, α = −0.02984 U_σ, top speed
/// 3.33 m/s, to their printed digits).
#[test]
fn critical_speed_4_1() {
    for (p, want) in [(DriveParams::proposed(), 7.06), (DriveParams::variant_b(), 0.90)] {
        assert_abs("V*", p.critical_speed(), want, 0.005);
        let s = Scales::of(&p);
        assert_rel("V* = −ν L_h/T_h", p.critical_speed(), -p.nu() * s.speed(), 1e-12);
        let u_crit = sum_voltage_for_alpha(&p, -p.nu());
        assert_rel("V at the critical U_σ", p.straight_speed(0.5 * u_crit), p.critical_speed(), 1e-12);
    }
    let b = DriveParams::variant_b();
    assert_abs("variant B: critical U_σ", sum_voltage_for_alpha(&b, -b.nu()), 13.0, 0.5);
    assert_abs("variant B: ν", b.nu(), 0.387, 5e-4);
    assert_abs("variant B: τ", b.tau(), 0.0021, 5e-5);
    assert_abs("variant B: α per volt", b.alpha_per_volt(), -0.02984, 5e-6);
    assert_abs("variant B: top speed at 24 V", b.straight_speed(24.0), 3.33, 0.005);
}

/// The loss of stability at α = −ν (2.41) and the circling motion (2.37) that replaces it
/// (digest §1.4, §4.1 variant B), on the full dimensional model with the exponential stepper.
///
/// * At `U_σ = 0.9 U_σ*` a yaw-rate kick of 0.05 rad/s decays: after 60 s it is below 1e-5 of
///   the kick, and its decay rate over 20–40 s is the slow lateral root of (2.40) divided by
///   `T_h` (1e-3 relative).
/// * At `U_σ = 1.1 U_σ*` a kick of 0.01 rad/s grows and after 120 s the robot runs on the
///   circle of (2.37) mapped back to dimensional units, `V = ξ1* L_h/T_h`,
///   `Ω = ξ2* Ψ_h/T_h`, currents `I_σh ξ3*`, `I_δh ξ4*` (1e-6 relative; the brief asks 1e-4),
///   with radius `R_A = V/Ω = √(J/m) ξ1*/ξ2*` (1e-6 relative), and the centre of curvature
///   stays fixed over the last 5 s (1e-5 m).
#[test]
fn variant_b_loses_straight_motion_at_alpha_minus_nu() {
    let p = DriveParams::variant_b();
    let s = Scales::of(&p);
    let nu = p.nu();
    let u_crit = sum_voltage_for_alpha(&p, -nu);
    let period = 0.01;
    let stepper = DriveStepper::new(p, period, 4);

    // Below: stable straight motion.
    let alpha = -0.9 * nu;
    let (mut st, u) = straight_motion(&p, alpha * s.speed());
    assert_rel("U_σ below", u.voltage_right + u.voltage_left, 0.9 * u_crit, 1e-12);
    st.yaw_rate = 0.05;
    let at20 = run(&stepper, st, u, 2000);
    let at40 = run(&stepper, at20, u, 2000);
    let at60 = run(&stepper, at40, u, 2000);
    assert!(at60.yaw_rate.abs() < 1e-5 * 0.05, "yaw rate after 60 s: {}", at60.yaw_rate);
    let rate = (at40.yaw_rate / at20.yaw_rate).ln() / 20.0;
    let slow = straight_eigenvalues(p.tau(), nu, alpha)[2];
    assert!(slow.im == 0.0 && slow.re < 0.0);
    assert_rel("yaw decay rate vs (2.40)", rate, slow.re / s.time, 1e-3);

    // Above: the circle of (2.37).
    let alpha = -1.1 * nu;
    let (mut st, u) = straight_motion(&p, alpha * s.speed());
    assert!(u.voltage_right < p.battery_voltage);
    st.yaw_rate = 0.01;
    let mut end = run(&stepper, st, u, 11_500);
    let [plus, minus] = circling_equilibria(nu, alpha).expect("α < −ν");
    let eq = if end.yaw_rate * s.yaw_rate() > 0.0 { plus } else { minus };
    let want = s.state_of(&eq);
    let mut centres = Vec::new();
    for _ in 0..500 {
        let mut sc = end.heading.sin_cos();
        stepper.step(&mut end, &mut sc, u);
        let r = end.speed / end.yaw_rate;
        centres.push((end.x - r * sc.0, end.y + r * sc.1));
    }
    assert_rel("V on the circle", end.speed, want.speed, 1e-6);
    assert_rel("Ω on the circle", end.yaw_rate, want.yaw_rate, 1e-6);
    assert_rel("i1 on the circle", end.current_right, want.current_right, 1e-6);
    assert_rel("i2 on the circle", end.current_left, want.current_left, 1e-6);
    assert_rel("V on the circle = V*", end.speed, p.critical_speed(), 1e-6);
    assert_rel("R_A", end.speed / end.yaw_rate, circle_radius(&p, &eq), 1e-6);
    let (x0, y0) = centres[0];
    for (x, y) in &centres {
        assert!((x - x0).hypot(y - y0) < 1e-5, "centre moved from ({x0}, {y0}) to ({x}, {y})");
    }
}

/// The same bifurcation on the reduced model (2.28) (τ → 0, the model (2.38)) integrated with
/// the RK4 reference: at `U_σ = 1.1 U_σ*` the robot settles on the circling equilibrium (2.39)
/// mapped back to dimensional units (1e-6 relative after 120 s); at `0.9 U_σ*` it returns to
/// straight motion (|Ω| < 1e-5 of the kick after 60 s). Digest §1.4.
#[test]
fn reduced_variant_b_settles_on_2_39() {
    let p = DriveParams { reduced: true, ..DriveParams::variant_b() };
    let s = Scales::of(&p);
    let nu = p.nu();
    let stepper = DriveStepper::reference(p, 0.1, 1e-3);

    let (mut st, u) = straight_motion(&p, -0.9 * nu * s.speed());
    st.yaw_rate = 0.05;
    consistent_currents(&p, &mut st, u);
    let end = run(&stepper, st, u, 600);
    assert!(end.yaw_rate.abs() < 1e-5 * 0.05, "yaw rate after 60 s: {}", end.yaw_rate);

    let alpha = -1.1 * nu;
    let (mut st, u) = straight_motion(&p, alpha * s.speed());
    st.yaw_rate = -0.01;
    consistent_currents(&p, &mut st, u);
    let end = run(&stepper, st, u, 1200);
    let [plus, minus] = circling_equilibria(nu, alpha).expect("α < −ν");
    let eq = if end.yaw_rate * s.yaw_rate() > 0.0 { plus } else { minus };
    assert!(end.yaw_rate * st.yaw_rate > 0.0, "the kick's sign picks the branch");
    let want = s.state_of(&eq);
    assert_rel("V on the circle", end.speed, want.speed, 1e-6);
    assert_rel("Ω on the circle", end.yaw_rate, want.yaw_rate, 1e-6);
    assert_rel("R_A", end.speed / end.yaw_rate, circle_radius(&p, &eq), 1e-6);
}
