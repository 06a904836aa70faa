//! The drive integrator (`models::DriveStepper`, ETDRK4) against high-accuracy references:
//! order of accuracy, finiteness across electrical time constants, energy bookkeeping and the
//! closed-loop baseline over 10 s.

use env_core::analysis::{drive_reference, rk4};
use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
use env_core::math::Real;
use env_core::models::{DriveInput, DriveParams, DriveState, DriveStepper, derivative, reduced_currents};
use env_core::tasks::{LineFollowConfig, LineFollowTask};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Largest error over position (m), heading (rad), speed (m/s) and yaw rate (rad/s).
fn motion_error(a: &DriveState, b: &DriveState) -> f64 {
    [a.x - b.x, a.y - b.y, a.heading - b.heading, a.speed - b.speed, a.yaw_rate - b.yaw_rate]
        .iter()
        .fold(0.0f64, |m, e| m.max(e.abs()))
}

fn run(stepper: &DriveStepper, s0: DriveState, u: DriveInput, periods: usize) -> DriveState {
    let mut s = s0;
    let mut sc = s.heading.sin_cos();
    for _ in 0..periods {
        stepper.step(&mut s, &mut sc, u);
    }
    s
}

/// A turning state whose currents sit on the slow manifold for `u` (as after a while at
/// constant voltage), so that the solution is smooth and the asymptotic order shows.
fn smooth_start(p: &DriveParams, u: DriveInput) -> DriveState {
    let mut s = DriveState { speed: 0.8, yaw_rate: 1.5, heading: 0.3, ..Default::default() };
    let (i1, i2) = reduced_currents(p, s.speed, s.yaw_rate, u);
    s.current_right = i1;
    s.current_left = i2;
    s
}

fn observed_order(p: DriveParams, period: Real, duration: Real) -> (f64, Vec<f64>) {
    let u = DriveInput { voltage_right: 20.0, voltage_left: 5.0 };
    // Start after the current transient has died out (on the slow manifold), so that the
    // solution is smooth.
    let settle = (50.0 * p.electrical_time_constant()).min(0.05);
    let s0 = drive_reference(&p, &smooth_start(&p, u), u, settle, 1e-6);
    let reference = drive_reference(&p, &s0, u, duration, 1e-6);
    let periods = (duration / period).round() as usize;
    let errors: Vec<f64> = [1u32, 2, 4, 8]
        .iter()
        .map(|&k| motion_error(&run(&DriveStepper::new(p, period, k), s0, u, periods), &reference))
        .collect();
    ((errors[0] / errors[3]).log2() / 3.0, errors)
}

/// ETDRK4 is fourth order in the substep when the linear part is not stiff (here L/R = 1 s,
/// a hundred times the control period): halving the substep divides the error by 2⁴.
#[test]
fn fourth_order_in_the_substep_in_the_non_stiff_regime() {
    let base = DriveParams::proposed();
    let p = DriveParams { inductance: 1.0 * base.resistance, ..base };
    let (order, errors) = observed_order(p, 0.02, 0.4);
    assert!(order >= 3.7, "observed order {order:.2}, errors {errors:?}");
}

/// In the stiff regime (the default L/R = 0.32 ms against 2.5–20 ms substeps) the observed
/// order of Cox–Matthews ETDRK4 drops towards its stiff order 2, at errors already below
/// 1e-7 for one substep of 20 ms.
#[test]
fn second_order_or_better_in_the_stiff_regime() {
    let (order, errors) = observed_order(DriveParams::proposed(), 0.02, 0.4);
    assert!(order >= 2.0, "observed order {order:.2}, errors {errors:?}");
    assert!(errors[0] < 1e-7, "errors {errors:?}");
}

/// With voltage jumps (currents far from the slow manifold, as after every control period
/// with a new action) the fast transient is integrated exactly by the linear part; the error
/// stays small at one substep per 10 ms period and converges at second order or better.
#[test]
fn accurate_through_current_transients() {
    let p = DriveParams::proposed();
    let u = DriveInput { voltage_right: 20.0, voltage_left: 5.0 };
    let s0 = DriveState {
        speed: 0.8,
        yaw_rate: 1.5,
        current_right: 2.0,
        current_left: -1.0,
        heading: 0.3,
        ..Default::default()
    };
    let reference = drive_reference(&p, &s0, u, 0.2, 1e-6);
    let errors: Vec<f64> = [1u32, 2, 4, 8]
        .iter()
        .map(|&k| motion_error(&run(&DriveStepper::new(p, 0.01, k), s0, u, 20), &reference))
        .collect();
    assert!(errors[0] < 5e-6, "one substep: {errors:?}");
    let order = (errors[0] / errors[3]).log2() / 3.0;
    assert!(order >= 2.0, "observed order {order:.2}, errors {errors:?}");
}

/// Finite and accurate for electrical time constants L/R from 1e-4 s to 1 s under random
/// saturated voltages switching every 10 ms period, where explicit RK4 at the control period
/// diverges for L/R below about 3.6 ms.
#[test]
fn finite_for_electrical_time_constants_from_1e_4_to_1_s() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for tc in [1e-4, 3e-4, 1e-3, 1e-2, 1e-1, 1.0] {
        let base = DriveParams::proposed();
        let p = DriveParams { inductance: tc * base.resistance, ..base };
        let stepper = DriveStepper::new(p, 0.01, 1);
        let reference = DriveStepper::reference(p, 0.01, (tc / 50.0).min(1e-4));
        let (mut s, mut r) = (DriveState::default(), DriveState::default());
        let (mut sc, mut rc) = ((0.0, 1.0), (0.0, 1.0));
        let no_load = p.straight_speed(p.battery_voltage);
        for k in 0..3000 {
            let u = DriveInput {
                voltage_right: if rng.random::<bool>() { 30.0 } else { -30.0 },
                voltage_left: rng.random_range(-30.0..30.0),
            };
            stepper.step(&mut s, &mut sc, u);
            if k < 100 {
                reference.step(&mut r, &mut rc, u);
            }
            if k == 99 {
                // Relative to the size of the motion: bang-bang voltages every period are the
                // integrator's worst case (a full current transient in every step).
                let scale = 1.0 + [r.x, r.y, r.heading, r.speed, r.yaw_rate].iter().fold(0.0f64, |m, v| m.max(v.abs()));
                let e = motion_error(&s, &r) / scale;
                assert!(e < 1e-4, "L/R = {tc}: relative error {e:e} after 1 s against the reference");
            }
            let a = s.to_array();
            assert!(a.iter().all(|v| v.is_finite()), "L/R = {tc}: non-finite state at step {k}: {s:?}");
            assert!(s.speed.abs() <= 2.0 * no_load, "L/R = {tc}: speed {} runs away", s.speed);
            let stall = 3.0 * p.battery_voltage / p.resistance;
            assert!(s.current_right.abs() <= stall && s.current_left.abs() <= stall, "L/R = {tc}: currents {s:?}");
        }
    }
}

/// Explicit RK4 at the control period is unstable at the default L/R: the reason for the
/// exponential integrator (this documents the failure the design avoids).
#[test]
fn explicit_rk4_at_the_control_period_diverges_at_default_l_over_r() {
    let p = DriveParams::proposed();
    let rk4 = DriveStepper::reference(p, 0.01, 0.01);
    let mut s = DriveState::default();
    let mut sc = (0.0, 1.0);
    for _ in 0..50 {
        rk4.step(&mut s, &mut sc, DriveInput { voltage_right: 12.0, voltage_left: 11.0 });
    }
    assert!(!s.current_right.is_finite() || s.current_right.abs() > 1e6, "RK4 at h = 10 ms stayed bounded: {s:?}");
}

/// Straight motion at equal voltages is reproduced exactly: from rest the speed converges to
/// V = rU/(nc) of (2.36), and from the steady state nothing moves but the position.
#[test]
fn steady_straight_motion_is_exact() {
    let p = DriveParams::proposed();
    let stepper = DriveStepper::new(p, 0.01, 1);
    let u = DriveInput { voltage_right: 12.0, voltage_left: 12.0 };
    let v = p.straight_speed(12.0);
    assert!((v - 0.075 * 12.0 / (19.0 * 0.045)).abs() < 1e-12);
    let s = run(&stepper, DriveState::default(), u, 300);
    assert!((s.speed - v).abs() < 1e-9 * v, "{} vs {v}", s.speed);
    assert!(s.yaw_rate.abs() < 1e-15 && s.heading.abs() < 1e-15 && s.y.abs() < 1e-15);
    let steady = DriveState { speed: v, ..Default::default() };
    let s = run(&stepper, steady, u, 100);
    assert!((s.speed - v).abs() < 1e-12 && s.current_right.abs() < 1e-9);
    assert!((s.x - v).abs() < 1e-12, "x = {} after 1 s at {v} m/s", s.x);
}

/// The reduced model (L → 0, (2.27)–(2.28)) against its reference.
#[test]
fn reduced_model_matches_its_reference() {
    let p = DriveParams { reduced: true, ..DriveParams::proposed() };
    let u = DriveInput { voltage_right: 18.0, voltage_left: 6.0 };
    let s0 = DriveState { speed: 0.5, yaw_rate: -1.0, ..Default::default() };
    let reference = drive_reference(&p, &s0, u, 1.0, 1e-4);
    let s = run(&DriveStepper::new(p, 0.01, 1), s0, u, 100);
    let e = motion_error(&s, &reference);
    assert!(e < 1e-7, "error {e:e}");
    let (i1, i2) = reduced_currents(&p, s.speed, s.yaw_rate, u);
    assert_eq!((s.current_right, s.current_left), (i1, i2));
}

/// The per-period charge and energy from the integrated armature equation equal the charge
/// integrated as an extra state, `ė = i` (the paper's charge coordinates `e_k`), by the
/// reference.
#[test]
fn energy_bookkeeping_matches_the_integrated_charge() {
    let p = DriveParams::proposed();
    let u = DriveInput { voltage_right: 22.0, voltage_left: -4.0 };
    let s0 = DriveState { speed: 0.3, yaw_rate: 0.2, current_right: 1.0, ..Default::default() };
    // Many substeps, so that the integrator's own error is far below the tolerance: this
    // checks the bookkeeping, which is exact for exact states.
    let stepper = DriveStepper::new(p, 0.01, 64);
    let mut s = s0;
    let mut sc = s.heading.sin_cos();
    let e = stepper.step(&mut s, &mut sc, u);
    let f = |y: &[f64; 11]| {
        let mut state = [0.0; 9];
        state.copy_from_slice(&y[..9]);
        let d = derivative(&p, &DriveState::from_array(state), u).to_array();
        let mut out = [0.0; 11];
        out[..9].copy_from_slice(&d);
        out[9] = y[7];
        out[10] = y[8];
        out
    };
    let mut y0 = [0.0; 11];
    y0[..9].copy_from_slice(&s0.to_array());
    let y = rk4(f, y0, 1e-6, 10_000);
    assert!(
        (e.charge_right - y[9]).abs() < 1e-10 && (e.charge_left - y[10]).abs() < 1e-10,
        "{e:?} vs {}, {}",
        y[9],
        y[10]
    );
    assert!((e.energy - (22.0 * y[9] - 4.0 * y[10])).abs() < 1e-9);
}

fn trajectory(config: LineFollowConfig, steps: usize) -> Vec<(f64, f64)> {
    let mut batch = Batch::new(LineFollowTask::new(config), 1, 0, AutoresetMode::Disabled, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_batch(&batch);
    batch.reset(None, &mut bufs.obs).unwrap();
    let mut action = [0.0f32; 2];
    let mut state = vec![0.0; batch.spec().state_names.len()];
    let mut out = Vec::with_capacity(steps);
    for _ in 0..steps {
        batch.baseline_actions(&mut action).unwrap();
        batch.step(&action, bufs.view()).unwrap();
        assert_eq!(bufs.end_reason[0], 0, "the baseline lost the line");
        batch.state(&mut state).unwrap();
        out.push((state[0], state[1]));
    }
    out
}

/// With the default config, the baseline controller's closed-loop trajectory (sensors, ruler
/// cells, encoder pulses and all) stays within 1 mm of the same loop integrated by RK4 at
/// 5 µs steps, over 10 s.
#[test]
fn closed_loop_baseline_within_1_mm_of_the_reference_over_10_s() {
    let fast = trajectory(LineFollowConfig::default(), 1000);
    let mut table = toml::Table::new();
    let mut task = toml::Table::new();
    task.insert("integrator".into(), "reference".into());
    task.insert("reference_step".into(), 5e-6.into());
    table.insert("task".into(), task.into());
    let reference = trajectory(LineFollowConfig::from_table(&table).unwrap(), 1000);
    let worst = fast.iter().zip(&reference).map(|(a, b)| (a.0 - b.0).hypot(a.1 - b.1)).fold(0.0, f64::max);
    assert!(worst < 1e-3, "largest distance to the reference {worst:e} m");
}
