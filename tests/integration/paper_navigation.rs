//! §4, navigation with beacons (digest §1.7, §3.F), on simulated runs of the drive model
//! (2.28)/(2.26) with the robot's own sensors: the corrected Euler update (4.13), the dead
//! reckoning error against the linear error equations (4.14)–(4.15), the closed loop of the
//! virtual ruler (4.6)–(4.7) with the ruler law (4.8)–(4.9) about the critical ruler distance,
//! and the beacon-coordinate accuracy of §4.1. The analytic pieces (the fix (4.11) exact on
//! noiseless data, the fundamental matrix, one beacon's unobservable z*, the spline's curvature
//! jumps, the locator's quantization and merging) are the unit tests of `env-core`'s
//! `estimation`, `planning` and `sensors::locator`; the Snake end to end is `super::snake`.

//!
//! The experiments themselves are `env_core::analysis::navigation`'s, which
//! `python -m wheelgym repro` reports too.

use env_core::analysis::navigation::{
    PERIOD, beacon_mapping_fractions, critical_ruler_distance, cubic_roots, dead_reckoning_vs_linear, ruler_loop_cubic,
    virtual_ruler_rate,
};
use env_core::estimation::DeadReckoning;
use env_core::math::Real;
use env_core::models::{DriveInput, DriveParams, DriveState, DriveStepper};
use env_core::sensors::{EncoderSpec, Encoders};

const V0: Real = 0.8;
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
    let c = dead_reckoning_vs_linear(&DriveParams::proposed(), [0.01, -0.008, 0.002], (1.0005, 0.9997), 8.0);
    let size = c.size();
    assert!(size > 0.02, "the errors grew to {size}: a run that tests something");
    for i in 0..3 {
        assert!(
            (c.predicted[i] - c.actual[i]).abs() < 0.02 * size,
            "component {i}: linear {} vs actual {} (size {size})",
            c.predicted[i],
            c.actual[i]
        );
    }
}

/// §3.F with the virtual ruler: the linear closed loop `J s³ + (m1 a V0 + k_Ω + 2 k2 g) s² +
/// 2 k1 g h_B s + 2 k1 g V0` is stable iff `h_B > J V0/(m1 a V0 + k_Ω + 2 k2 g)`, 0.0500 m
/// for k2 = 0 and 0.0231 m for k2 = 2 V s/rad at V0 = 0.8 m/s, whatever k1. The nonlinear loop
/// through the encoders, dead reckoning and the virtual ruler on a planned path grows at 0.7
/// of the critical distance and decays at 1.4 of it, at the rate of the cubic's dominant roots
/// (e.g. 0.219 ± 3.0025i for k1 = 20, k2 = 0, h = 0.01 m) to 15 % when sampled fast.
#[test]
fn the_virtual_ruler_loop_is_stable_beyond_the_critical_distance_3f() {
    let p = DriveParams::proposed();
    let critical_h = |k2: Real| critical_ruler_distance(&p, V0, k2);
    let cubic = |k1: Real, k2: Real, h: Real| ruler_loop_cubic(&p, V0, k1, k2, h);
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
        let run = |period| {
            virtual_ruler_rate(&p, V0, h, k1, k2, seconds, period)
                .unwrap_or_else(|| panic!("{what}: the ruler lost the path"))
        };
        let rate = run(0.002);
        assert!(rate.signum() == sigma.signum(), "{what}: measured {rate}");
        assert!((rate - sigma).abs() <= 0.15 * sigma.abs() + 0.005, "{what}: measured {rate}");
        // At the env's 10 ms the zero-order hold's lag shifts the rates by up to +0.05 1/s
        // (measured), and stability still changes at the critical distance.
        let rate = run(PERIOD);
        assert!(rate.signum() == sigma.signum(), "{what}, 10 ms: measured {rate}");
        assert!((rate - sigma).abs() <= 0.5 * sigma.abs() + 0.05, "{what}, 10 ms: measured {rate}");
    }
}

/// §4.1: "with locator errors of ±3° the beacons' coordinates are found to ±0.1 m during an
/// initial straight run of 1–2 m". Over 100 fields of four beacons 0.8–2 m to either side of
/// the run and up to 2.5 m along it, read by the 200-reading locator with Gaussian noise of
/// 1.5° (±3° at two standard deviations) on top of its 1.8° quantization: after 2 m at least
/// 95 % of the beacons are within 0.1 m, after 1.5 m at least 85 % (measured: 98 % and 88 %;
/// 61 % after 1 m), after a 0.3 m run under 20 % (9 %): the claim needs the baseline.
#[test]
fn beacons_are_mapped_to_a_decimetre_on_a_metre_and_a_half_of_straight_run() {
    let f = beacon_mapping_fractions(0..100, &[2.0, 1.5, 0.3], 1.5_f64.to_radians(), 0.1);
    assert!(f[0] >= 0.95, "2 m run: {:.1} % within 0.1 m", 100.0 * f[0]);
    assert!(f[1] >= 0.85, "1.5 m run: {:.1} % within 0.1 m", 100.0 * f[1]);
    assert!(f[2] < 0.2, "0.3 m run: {:.1} % within 0.1 m", 100.0 * f[2]);
}
