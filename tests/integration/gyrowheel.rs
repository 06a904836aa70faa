//! The gyrowheel's integrator against high-accuracy references (order, the default accuracy,
//! energy, the rolling constraint, finiteness under saturated inputs).

use env_core::analysis::gyrowheel::steady_voltage;
use env_core::models::gyrowheel::{
    GyroInput, GyroIntegrator, GyroParams, GyroState, GyroStepper, Trig, forward_speed, ix, speeds, steady_state,
    total_energy,
};
use rand::{Rng, SeedableRng};

/// A state away from (5.2) with the nutation excited: rolling at 0.75 m/s, tilted, the
/// housing turned and turning.
fn perturbed() -> GyroState {
    let mut s = steady_state(3.0, 0.4);
    s[ix::LAM] = 0.03;
    s[ix::W_LAM] = 0.1;
    s[ix::BETA] = 0.1;
    s[ix::W_BETA] = 0.5;
    s[ix::W_PSI] = 0.2;
    s[ix::ALPHA] = 0.05;
    s
}

fn run(stepper: &GyroStepper, mut s: GyroState, input: &GyroInput, dt: f64, periods: usize) -> GyroState {
    for _ in 0..periods {
        stepper.step(&mut s, input, dt);
    }
    s
}

fn max_diff(a: &GyroState, b: &GyroState) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// RK4 is fourth order: halving the substep divides the error against a reference (RK4 at
/// 10 µs) by about 16, over 0.5 s of free motion with the nutation excited.
#[test]
fn rk4_is_fourth_order_on_the_gyrowheel() {
    let p = GyroParams::proposed();
    let input = GyroInput { voltage: 3.0, torque: 0.5 };
    let reference =
        run(&GyroStepper::new(p, GyroIntegrator::Reference { max_step: 1e-5 }), perturbed(), &input, 0.01, 50);
    let errors: Vec<f64> = [2, 4, 8, 16]
        .iter()
        .map(|&n| {
            let s = run(&GyroStepper::new(p, GyroIntegrator::Rk4 { substeps: n }), perturbed(), &input, 0.01, 50);
            max_diff(&s, &reference)
        })
        .collect();
    for w in errors.windows(2) {
        let ratio = w[0] / w[1];
        assert!((12.0..20.0).contains(&ratio), "error ratio {ratio} ({errors:?})");
    }
}

/// The default (10 ms, 5 substeps) under the β-loop and the speed held: every state within
/// 5e-6 (rad, rad/s, m) of the reference after 10 s (measured: 2.5e-6, in the rates).
#[test]
fn the_default_integration_is_accurate_over_10_s() {
    let p = GyroParams::proposed();
    let fast = GyroStepper::new(p, GyroIntegrator::Rk4 { substeps: 5 });
    let reference = GyroStepper::new(p, GyroIntegrator::Reference { max_step: 1e-5 });
    let (mut a, mut b) = (perturbed(), perturbed());
    let voltage = steady_voltage(&p, 3.0);
    let input = |s: &GyroState| GyroInput { voltage, torque: -(0.5 * s[ix::W_BETA] + 40.0 * s[ix::BETA]) };
    for _ in 0..1000 {
        // Each in its own closed loop (open loop the lateral motion is unstable, and any
        // difference would grow at 5.7/s), the input held over the period.
        let (ia, ib) = (input(&a), input(&b));
        fast.step(&mut a, &ia, 0.01);
        reference.step(&mut b, &ib, 0.01);
    }
    let err = max_diff(&a, &b);
    assert!(err < 5e-6, "largest difference after 10 s: {err:e}");
}

/// Without friction the energy is conserved: the rotor's gyroscopic moment and the rolling
/// constraint do no work. Free motion (no input, no back-EMF) for 0.8 s, in which the unstable
/// wheel falls to a tilt of 0.74 rad: the reference integration (10 µs steps) keeps the energy
/// to 1e-11 J (rounding: the derived energy and forcing are consistent), the default step
/// (2 ms) to 5e-5 J of the 0.018 J the perturbation adds (measured 3.1e-5 J; 20 substeps:
/// 3.1e-8 J, fourth order).
#[test]
fn energy_is_conserved_in_free_motion() {
    let p = GyroParams { c_v: 0.0, ..GyroParams::proposed() };
    let bodies = p.bodies();
    let mut start = perturbed();
    start[ix::LAM] = 1e-3;
    let e0 = total_energy(&bodies, &start);
    let scale = e0 - total_energy(&bodies, &steady_state(start[ix::W_PHI], 0.0));
    assert!((scale - 0.018).abs() < 1e-3, "{scale}");
    for (integrator, bound) in [
        (GyroIntegrator::Reference { max_step: 1e-5 }, 1e-11),
        (GyroIntegrator::Rk4 { substeps: 5 }, 5e-5),
        (GyroIntegrator::Rk4 { substeps: 20 }, 5e-8),
    ] {
        let stepper = GyroStepper::new(p, integrator);
        let mut s = start;
        let mut drift: f64 = 0.0;
        for _ in 0..80 {
            stepper.step(&mut s, &GyroInput::default(), 0.01);
            drift = drift.max((total_energy(&bodies, &s) - e0).abs());
        }
        assert!(s[ix::LAM].abs() > 0.5, "it falls");
        assert!(drift < bound, "{integrator:?}: drift {drift:e} J");
    }
}

/// Over 10 s: a precession spring u = −k5 β (k5 = 40 N m/rad, a conservative torque of
/// potential ½k5β², applied continuously) keeps the wheel up without damping, rocking by up
/// to 0.35 rad with the nutation excited. RK4 at the default substep (2 ms) loses 2.6e-3 J of
/// the 0.186 J of this motion over 10 s (1.4 %: its damping of the 143 rad/s nutation and of
/// the fast rocking); at 1 ms the loss is over 10 times smaller (fourth order).
#[test]
fn energy_drift_over_10_s_at_the_default_step() {
    let p = GyroParams { c_v: 0.0, ..GyroParams::proposed() };
    let bodies = p.bodies();
    let k5 = 40.0;
    let f = |s: &GyroState| {
        env_core::models::gyrowheel::derivative(&p, &bodies, s, &GyroInput { voltage: 0.0, torque: -k5 * s[ix::BETA] })
    };
    let energy = |s: &GyroState| total_energy(&bodies, s) + 0.5 * k5 * s[ix::BETA].powi(2);
    let drift = |h: f64| {
        let mut s = perturbed();
        let e0 = energy(&s);
        let mut drift: f64 = 0.0;
        for _ in 0..(10.0 / h).round() as usize {
            s = env_core::analysis::rk4(f, s, h, 1);
            drift = drift.max((energy(&s) - e0).abs());
        }
        assert!(s[ix::LAM].abs() < 0.5, "stayed up: {}", s[ix::LAM]);
        drift
    };
    let scale = energy(&perturbed()) - total_energy(&bodies, &steady_state(perturbed()[ix::W_PHI], 0.0));
    assert!((scale - 0.186).abs() < 1e-3, "{scale}");
    let (d2, d1) = (drift(2e-3), drift(1e-3));
    assert!(d2 < 3e-3, "drift at 2 ms: {d2:e} J of {scale:e} J");
    assert!(d1 < d2 / 10.0, "drift at 1 ms: {d1:e} J (2 ms: {d2:e} J)");
}

/// The wheel rolls without slipping along the integrated trajectory: the wheel centre
/// `(x, y, 0) + r e3(ψ, λ)` moves (by central differences of the trajectory) with the
/// velocity of the wheel's rotation about its contact point, `ω_wheel × r e3`.
#[test]
fn the_rolling_constraint_holds_along_the_trajectory() {
    let p = GyroParams::proposed();
    let stepper = GyroStepper::new(p, GyroIntegrator::Reference { max_step: 1e-4 });
    let bodies = p.bodies();
    let centre = |s: &GyroState| {
        let (sp, cp) = s[ix::PSI].sin_cos();
        let (sl, cl) = s[ix::LAM].sin_cos();
        [s[ix::X] - p.r * sl * sp, s[ix::Y] + p.r * sl * cp, p.r * cl]
    };
    let rolling_velocity = |s: &GyroState| {
        // ω = ψ̇ z − λ̇ Y.x + φ̇ W.y, e3 = W.z, in the ground frame.
        let (sp, cp) = s[ix::PSI].sin_cos();
        let (sl, cl) = s[ix::LAM].sin_cos();
        let yx = [cp, sp, 0.0];
        let yy = [-sp, cp, 0.0];
        let wy = [cl * yy[0], cl * yy[1], -sl];
        let e3 = [sl * yy[0], sl * yy[1], cl];
        let w: Vec<f64> =
            (0..3).map(|i| s[ix::W_PSI] * [0.0, 0.0, 1.0][i] - s[ix::W_LAM] * yx[i] + s[ix::W_PHI] * wy[i]).collect();
        let v = [w[1] * e3[2] - w[2] * e3[1], w[2] * e3[0] - w[0] * e3[2], w[0] * e3[1] - w[1] * e3[0]];
        v.map(|c| p.r * c)
    };
    let mut s = perturbed();
    let input = GyroInput { voltage: 2.0, torque: 0.3 };
    let h = 1e-4;
    for _ in 0..40 {
        stepper.step(&mut s, &input, 0.01);
        let (mut back, mut ahead) = (s, s);
        stepper.rk4(&mut ahead, &input, h);
        stepper.rk4(&mut back, &input, -h); // backwards in time
        let (ca, cb) = (centre(&ahead), centre(&back));
        let fd: Vec<f64> = (0..3).map(|i| (ca[i] - cb[i]) / (2.0 * h)).collect();
        let v = rolling_velocity(&s);
        for i in 0..3 {
            assert!((fd[i] - v[i]).abs() < 1e-6, "component {i}: {} vs {}", fd[i], v[i]);
        }
        // The generated forward speed is the same velocity along the heading.
        let (sp, cp) = s[ix::PSI].sin_cos();
        let along = v[0] * cp + v[1] * sp;
        assert!((forward_speed(&bodies, &Trig::of(&s), &speeds(&s)) - along).abs() < 1e-12);
    }
}

/// Random saturated inputs (bang-bang voltage and torque, switching at random every period)
/// keep the state finite until the wheel is down (tilt beyond 1.2 rad), over 200 seeds.
#[test]
fn random_saturated_inputs_stay_finite() {
    let p = GyroParams::proposed();
    let stepper = GyroStepper::new(p, GyroIntegrator::Rk4 { substeps: 5 });
    for seed in 0..200 {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
        let mut s = steady_state(rng.random_range(-4.0..4.0), 0.0);
        for _ in 0..500 {
            let pick = |rng: &mut rand_chacha::ChaCha8Rng, m: f64| if rng.random_bool(0.5) { m } else { -m };
            let input = GyroInput { voltage: pick(&mut rng, p.battery_voltage), torque: pick(&mut rng, p.max_torque) };
            stepper.step(&mut s, &input, 0.01);
            assert!(s.iter().all(|v| v.is_finite()), "seed {seed}: {s:?}");
            if s[ix::LAM].abs() > 1.2 {
                break;
            }
        }
    }
}
