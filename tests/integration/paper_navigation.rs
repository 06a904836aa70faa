//! §4, navigation with beacons (digest §1.7, §3.F), on simulated runs of the drive model
//! (2.28)/(2.26) with the robot's own sensors: the corrected Euler update (4.13), the dead
//! reckoning error against the linear error equations (4.14)–(4.15), the closed loop of the
//! virtual ruler (4.6)–(4.7) with the ruler law (4.8)–(4.9) about the critical ruler distance,
//! and the beacon-coordinate accuracy of §4.1. The analytic pieces (the fix (4.11) exact on
//! noiseless data, the fundamental matrix, one beacon's unobservable z*, the spline's curvature
//! jumps, the locator's quantization and merging) are the unit tests of `env-core`'s
//! `estimation`, `planning` and `sensors::locator`; the Snake end to end is `super::snake`.

use env_core::analysis::straight_motion_voltage;
use env_core::control::RulerLaw;
use env_core::courses::Course;
use env_core::estimation::{DeadReckoning, RayFix, fundamental_matrix, z_rates};
use env_core::field::Beacon;
use env_core::math::{Real, Vec2};
use env_core::models::{DriveInput, DriveParams, DriveState, DriveStepper};
use env_core::sensors::{EncoderSpec, Encoders, Locator, LocatorSpec, PeriodMotion, Ruler, RulerSpec};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const PERIOD: Real = 0.01;
const SUBSTEPS: u32 = 4;

/// `(sin ψ, cos ψ)` of a state.
fn sc(s: &DriveState) -> (Real, Real) {
    s.heading.sin_cos()
}

/// (4.13) as corrected (erratum: `φ_{k+1} = φ_k + Δφ r/(2l) (n_k − m_k)` with `n` the right
/// wheel's pulses): on a left turn of the drive model the pulses' estimate turns left with the
/// robot, within the pulse quantization; the printed `m_k − n_k` turns it the other way.
#[test]
fn the_corrected_euler_update_4_13_turns_with_the_robot() {
    let p = DriveParams::proposed();
    let stepper = DriveStepper::new(p, PERIOD, SUBSTEPS);
    let spec = EncoderSpec::default();
    let mut s = DriveState::default();
    let mut sin_cos = sc(&s);
    let mut enc = Encoders::new(spec, p.wheel_radius, PERIOD, 0.0, 0.0);
    let (mut corrected, mut printed) = (DeadReckoning::new(0.0, 0.0, 0.0, p.half_track), 0.0);
    let u = DriveInput { voltage_right: 9.0, voltage_left: 5.0 };
    let (mut last_n, mut last_m) = (0i64, 0i64);
    for _ in 0..300 {
        stepper.step(&mut s, &mut sin_cos, u);
        enc.read(s.wheel_angle_right, s.wheel_angle_left);
        let counts = enc.counts();
        let (n, m) = (counts.right - last_n, counts.left - last_m);
        (last_n, last_m) = (counts.right, counts.left);
        corrected.advance_pulses(n, m, spec.pulse_angle, p.wheel_radius);
        printed += spec.pulse_angle * p.wheel_radius / (2.0 * p.half_track) * (m - n) as Real;
    }
    assert!(s.heading > 1.0, "the robot turned left by {} rad", s.heading);
    // The estimate errs by at most a pulse of each wheel in heading.
    let pulse_heading = spec.pulse_angle * p.wheel_radius / p.half_track;
    assert!((corrected.phi - s.heading).abs() <= pulse_heading, "{} vs {}", corrected.phi, s.heading);
    assert!((printed + s.heading).abs() <= pulse_heading, "the printed sign gives {printed}");
    let (dx, dy) = (corrected.x - s.x, corrected.y - s.y);
    assert!(dx.hypot(dy) < 0.01, "position error {} m after {} m", dx.hypot(dy), 3.0);
}

/// (4.14)–(4.15): the dead-reckoning error that initial errors `δ0` and encoder scale errors
/// cause along a run of the drive model is, to second order in the errors, `Φ(t) z(t)` with
/// the fundamental matrix (4.15) and `z` integrated by (4.18) (`ż = Φ⁻¹ B δV`) along the run:
/// checked on a curving 8 s run, both estimates taking the same discrete update (4.13).
#[test]
fn dead_reckoning_errors_follow_the_linear_error_equations() {
    let p = DriveParams::proposed();
    let stepper = DriveStepper::new(p, PERIOD, SUBSTEPS);
    let l = p.half_track;
    let (kr, kl) = (1.0005, 0.9997);
    let d0 = [0.01, -0.008, 0.002];
    let mut s = DriveState::default();
    let mut sin_cos = sc(&s);
    let exact_spec = EncoderSpec { pulse_angle: 1e-9, ..EncoderSpec::default() };
    let mut enc = Encoders::new(exact_spec, p.wheel_radius, PERIOD, 0.0, 0.0);
    let mut reference = DeadReckoning::new(0.0, 0.0, 0.0, l);
    let mut perturbed = DeadReckoning::new(d0[0], d0[1], d0[2], l);
    let mut z = d0;
    for k in 0..800 {
        let t = k as Real * PERIOD;
        let steer = 3.0 * (0.7 * t).sin();
        stepper.step(&mut s, &mut sin_cos, DriveInput { voltage_right: 8.0 + steer, voltage_left: 8.0 - steer });
        let w = enc.read(s.wheel_angle_right, s.wheel_angle_left);
        let (dr, dl) = (w.right * PERIOD, w.left * PERIOD);
        // The speed errors, and z advanced along the reference before its own update (the
        // same left-point rule as (4.13)).
        let dv = ((kr - 1.0) * w.right, (kl - 1.0) * w.left);
        let rates = z_rates(Vec2::new(reference.x, reference.y), reference.phi, Vec2::ZERO, dv, l);
        for i in 0..3 {
            z[i] += PERIOD * rates[i];
        }
        reference.advance(dr, dl);
        perturbed.advance(kr * dr, kl * dl);
    }
    let f = fundamental_matrix(reference.x, reference.y, 0.0, 0.0);
    let predicted: Vec<Real> = (0..3).map(|i| (0..3).map(|j| f[i][j] * z[j]).sum()).collect();
    let actual = [perturbed.x - reference.x, perturbed.y - reference.y, perturbed.phi - reference.phi];
    let size = actual.iter().map(|a| a * a).sum::<Real>().sqrt();
    assert!(size > 0.02, "the errors grew to {size}: a run that tests something");
    for i in 0..3 {
        assert!(
            (predicted[i] - actual[i]).abs() < 0.02 * size,
            "component {i}: linear {} vs actual {} (size {size})",
            predicted[i],
            actual[i]
        );
    }
}

/// One closed-loop run of the virtual ruler: the drive model (reduced, L = 0, as in the linear
/// analysis) steered every `period` seconds by the ruler law (4.8)–(4.9) on the virtual ruler
/// (4.6)–(4.7) `h` ahead of the dead-reckoned pose (encoder pulses, (4.13)) on a straight
/// planned path, from 1 cm off it at `V0 = 0.8` m/s. Returns the largest lateral deviation in
/// the first and in the last two seconds of `seconds`.
fn virtual_ruler_run(h: Real, k1: Real, k2: Real, seconds: Real, period: Real) -> (Real, Real) {
    let p = DriveParams { reduced: true, ..DriveParams::proposed() };
    let stepper = DriveStepper::new(p, period, SUBSTEPS);
    let v0 = 0.8;
    let law = RulerLaw { base_voltage: straight_motion_voltage(&p, v0), gain: k1, damping: k2 };
    let path = Course::straight(200.0);
    let ruler =
        Ruler::new(RulerSpec { distance: h, half_length: 0.5, cells: 0, noise_std: 0.0, scale: 1.0, bias: 0.0 });
    let mut s = DriveState { x: 1.0, y: 0.01, speed: v0, ..DriveState::default() };
    let mut sin_cos = sc(&s);
    let mut enc = Encoders::new(EncoderSpec::default(), p.wheel_radius, period, 0.0, 0.0);
    let mut dr = DeadReckoning::new(s.x, s.y, s.heading, p.half_track);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let (mut hint, mut yaw) = (0, 0.0);
    let steps = (seconds / period).round() as usize;
    let (mut first, mut last) = (0.0 as Real, 0.0 as Real);
    for k in 0..steps {
        let reading = ruler.read(&path, Vec2::new(dr.x, dr.y), dr.phi.sin_cos(), &mut hint, &mut rng);
        assert!(reading.detected, "h = {h}: the ruler lost the path at step {k}");
        let u = law.voltages(reading.signal, yaw).saturated(p.battery_voltage);
        stepper.step(&mut s, &mut sin_cos, u);
        let w = enc.read(s.wheel_angle_right, s.wheel_angle_left);
        yaw = w.speed_and_yaw_rate(p.half_track).1;
        dr.advance(w.right * period, w.left * period);
        let t = (k + 1) as Real * period;
        if t <= 2.0 {
            first = first.max(s.y.abs());
        }
        if t > seconds - 2.0 {
            last = last.max(s.y.abs());
        }
    }
    (first, last)
}

/// §3.F with the virtual ruler: the linear closed loop `J s³ + (m1 a V0 + k_Ω + 2 k2 g) s² +
/// 2 k1 g h_B s + 2 k1 g V0` is stable iff `h_B > J V0/(m1 a V0 + k_Ω + 2 k2 g)`, 0.0500 m
/// for k2 = 0 and 0.0231 m for k2 = 2 V s/rad at V0 = 0.8 m/s, whatever k1. The nonlinear loop
/// through the encoders, dead reckoning and the virtual ruler on a planned path grows at 0.7
/// of the critical distance and decays at 1.4 of it, at the rate of the cubic's dominant roots
/// (e.g. 0.219 ± 3.0025i for k1 = 20, k2 = 0, h = 0.01 m) to 15 % when sampled fast.
#[test]
fn the_virtual_ruler_loop_is_stable_beyond_the_critical_distance_3f() {
    use super::paper_ruler_control::{critical_h, cubic, cubic_roots};
    wheelgym_tests::assert_abs("critical h_B, k2 = 0", critical_h(0.0), 0.0500, 5e-5);
    wheelgym_tests::assert_abs("critical h_B, k2 = 2", critical_h(2.0), 0.0231, 5e-5);
    let mut cases = vec![(20.0, 0.0, 0.01)];
    for k2 in [0.0, 2.0] {
        for k1 in [20.0, 60.0] {
            cases.extend([(k1, k2, 0.7 * critical_h(k2)), (k1, k2, 1.4 * critical_h(k2))]);
        }
    }
    for (k1, k2, h) in cases {
        let sigma = cubic_roots(cubic(k1, k2, h)).iter().map(|r| r.re).fold(Real::NEG_INFINITY, Real::max);
        // Long enough to measure a slow rate, short enough that a growing deviation stays
        // within ~8× its start (the ruler keeps it in view).
        let seconds: Real = if sigma > 0.0 { (2.0 + (8.0 as Real).ln() / sigma).min(24.0) } else { 24.0 };
        let what = format!("k1 = {k1}, k2 = {k2}, h = {h:.4} (linear rate {sigma:.4} 1/s)");
        // Sampled every 2 ms the loop is the continuous one: its envelope's rate is the
        // dominant roots' real part.
        let (a, b) = virtual_ruler_run(h, k1, k2, seconds, 0.002);
        let rate = (b / a).ln() / (seconds - 2.0);
        assert!(rate.signum() == sigma.signum(), "{what}: measured {rate}");
        assert!((rate - sigma).abs() <= 0.15 * sigma.abs() + 0.005, "{what}: measured {rate}");
        // At the env's 10 ms the zero-order hold's lag shifts the rates by up to +0.05 1/s
        // (measured), and stability still changes at the critical distance.
        let (a, b) = virtual_ruler_run(h, k1, k2, seconds, PERIOD);
        let rate = (b / a).ln() / (seconds - 2.0);
        assert!(rate.signum() == sigma.signum(), "{what}, 10 ms: measured {rate}");
        assert!((rate - sigma).abs() <= 0.5 * sigma.abs() + 0.05, "{what}, 10 ms: measured {rate}");
    }
}

/// A straight run of the locator (4.1) past beacons `beacons` from the origin along +x at
/// 0.8 m/s for `length` metres, with bearing noise `noise` (rad); each beacon's position from
/// its bearing rays (no prior), or `None` where they do not cross. The robot's pose is known
/// (what dead reckoning gives over a short straight run to a millimetre).
fn map_from_a_straight_run(beacons: &[Beacon], length: Real, noise: Real, rng: &mut ChaCha8Rng) -> Vec<Option<Vec2>> {
    let spec = LocatorSpec { noise_std: noise, ..LocatorSpec::default() };
    let sigma = (spec_cell(&spec).powi(2) / 12.0 + noise * noise).sqrt();
    let mut locator = Locator::new(spec, PERIOD, rng.random_range(-3.0..3.0));
    let mut fixes = vec![RayFix::default(); beacons.len()];
    let v = 0.8;
    let steps = (length / (v * PERIOD)).round() as usize;
    for k in 0..steps {
        let t0 = k as Real * PERIOD;
        let (x0, x1) = (v * t0, v * (t0 + PERIOD));
        let motion = PeriodMotion::new((x0, 0.0, 0.0, v, 0.0), (x1, 0.0, 0.0, v, 0.0), PERIOD);
        locator.sweep(&motion, t0, beacons, rng);
        for b in locator.fresh() {
            let (pos, psi) = motion.pose_at(b.time - t0);
            let j = b.beacon as usize;
            let range = (beacons[j].position - pos).norm();
            fixes[j].add(pos, psi + b.bearing, sigma, range);
        }
    }
    fixes.iter().map(RayFix::estimate).collect()
}

fn spec_cell(spec: &LocatorSpec) -> Real {
    std::f64::consts::TAU / spec.readings_per_turn as Real
}

/// §4.1: "with locator errors of ±3° the beacons' coordinates are found to ±0.1 m during an
/// initial straight run of 1–2 m". Over 100 fields of four beacons 0.8–2 m to either side of
/// the run and up to 2.5 m along it, read by the 200-reading locator with Gaussian noise of
/// 1.5° (±3° at two standard deviations) on top of its 1.8° quantization: after 2 m at least
/// 95 % of the beacons are within 0.1 m, after 1.5 m at least 85 % (measured: 98 % and 88 %;
/// 61 % after 1 m), after a 0.3 m run under 20 % (9 %): the claim needs the baseline.
#[test]
fn beacons_are_mapped_to_a_decimetre_on_a_metre_and_a_half_of_straight_run() {
    let noise = 1.5_f64.to_radians();
    let mut within = [0usize; 3];
    let mut total = 0usize;
    for seed in 0..100 {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let beacons: Vec<Beacon> = (0..4)
            .map(|j| {
                let side = if j % 2 == 0 { 1.0 } else { -1.0 };
                let position = Vec2::new(rng.random_range(0.3..2.5), side * rng.random_range(0.8..2.0));
                Beacon { position, radius: 0.05, on: true }
            })
            .collect();
        for (i, length) in [2.0, 1.5, 0.3].into_iter().enumerate() {
            let mut run_rng = ChaCha8Rng::seed_from_u64(1000 + seed);
            let map = map_from_a_straight_run(&beacons, length, noise, &mut run_rng);
            for (b, e) in beacons.iter().zip(&map) {
                within[i] += e.is_some_and(|e| (e - b.position).norm() <= 0.1) as usize;
            }
        }
        total += beacons.len();
    }
    let frac = |n: usize| n as Real / total as Real;
    assert!(frac(within[0]) >= 0.95, "2 m run: {:.1} % within 0.1 m", 100.0 * frac(within[0]));
    assert!(frac(within[1]) >= 0.85, "1.5 m run: {:.1} % within 0.1 m", 100.0 * frac(within[1]));
    assert!(frac(within[2]) < 0.2, "0.3 m run: {:.1} % within 0.1 m", 100.0 * frac(within[2]));
}
