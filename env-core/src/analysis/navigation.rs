//! Simulated experiments of §4 (the digest's §1.7 and §3.F), on the drive model with the
//! robot's own sensors and on-board estimators: what the integration tests check and
//! `python -m wheelgym repro` reports.
//!
//! * [`ruler_loop_cubic`], [`critical_ruler_distance`]: the linear closed loop of the ruler law
//!   (4.8)–(4.9), corrected, `J s³ + (m1 a V0 + k_Ω + 2 k2 g) s² + 2 k1 g h_B s + 2 k1 g V0`,
//!   and the ruler distance `J V0/(m1 a V0 + k_Ω + 2 k2 g)` beyond which it is stable.
//! * [`virtual_ruler_run`]: that loop closed in simulation through the encoders, dead
//!   reckoning (4.13) and the virtual ruler (4.6)–(4.7) on a planned path.
//! * [`dead_reckoning_vs_linear`]: the dead-reckoning error of a run against the linear error
//!   equations (4.14) with the fundamental matrix (4.15).
//! * [`map_from_straight_run`], [`beacon_mapping_fractions`]: the beacons' coordinates from
//!   the locator (4.1) on an initial straight run, the accuracy claim of §4.1.

use crate::analysis::straight_motion_voltage;
use crate::control::RulerLaw;
use crate::courses::Course;
use crate::estimation::{DeadReckoning, RayFix, fundamental_matrix, z_rates};
use crate::field::Beacon;
use crate::math::{Real, Vec2};
use crate::models::{DriveInput, DriveParams, DriveState, DriveStepper};
use crate::sensors::{EncoderSpec, Encoders, Locator, LocatorSpec, PeriodMotion, Ruler, RulerSpec};
use nalgebra::Complex;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The control period of the experiments (s), the environments' default.
pub const PERIOD: Real = 0.01;
/// The drive's substeps per period in the experiments.
const SUBSTEPS: u32 = 4;

/// The characteristic cubic of the corrected ruler law's linear closed loop about straight
/// motion at `v0` (m/s) with the ruler `h` (m) ahead of A, highest power first (§1.7 of the
/// digest): `g = ncl/(rR)`, `k_Ω = 2n²c²l²/(r²R)`.
pub fn ruler_loop_cubic(p: &DriveParams, v0: Real, k1: Real, k2: Real, h: Real) -> [Real; 4] {
    let k = p.force_constant();
    let l = p.half_track;
    let g = k * l / p.resistance;
    let k_omega = 2.0 * k * k * l * l / p.resistance;
    [p.inertia(), p.platform_mass * p.com_offset * v0 + k_omega + 2.0 * k2 * g, 2.0 * k1 * g * h, 2.0 * k1 * g * v0]
}

/// The roots of a cubic, highest power first.
pub fn cubic_roots(c3: [Real; 4]) -> Vec<Complex<Real>> {
    let m = nalgebra::Matrix3::new(-c3[1] / c3[0], -c3[2] / c3[0], -c3[3] / c3[0], 1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
    crate::analysis::eigenvalues(&m)
}

/// The reduced model (2.28) of `robot` closed by the ruler law with gains `k1`, `k2` on a
/// ruler `h` ahead of A, linearized numerically about straight motion along the line `y = 0`
/// at `v0`: states `(y, ψ, V, Ω)`. The ruler signal is exact, `Δ = −(y + h sin ψ)/cos ψ`
/// (the ruler axis (4.6)–(4.7) crossing the line). `printed` uses the signs of (4.8)–(4.9) as
/// printed (`U1 = U0 − k1Δ + k2Ω`, erratum 29).
pub fn ruler_loop_linearization(
    robot: &DriveParams,
    v0: Real,
    k1: Real,
    k2: Real,
    h: Real,
    printed: bool,
) -> crate::analysis::Linearization<4, 0> {
    let p = DriveParams { reduced: true, ..*robot };
    let u0 = straight_motion_voltage(&p, v0);
    let sign = if printed { -1.0 } else { 1.0 };
    let law = RulerLaw { base_voltage: u0, gain: sign * k1, damping: sign * k2 };
    let f = |x: &[Real; 4], _: &[Real; 0]| {
        let s = DriveState { y: x[0], heading: x[1], speed: x[2], yaw_rate: x[3], ..Default::default() };
        let signal = -(x[0] + h * x[1].sin()) / x[1].cos();
        let d = crate::models::derivative(&p, &s, law.voltages(signal, x[3]));
        [d.y, d.heading, d.speed, d.yaw_rate]
    };
    crate::analysis::jacobians(f, &[0.0, 0.0, v0, 0.0], &[])
}

/// The ruler distance (m) in `(lo, hi)` where [`ruler_loop_linearization`] changes stability,
/// by bisection (`None` if it is not unstable at `lo` and stable at `hi`).
pub fn bisect_critical_ruler_distance(
    robot: &DriveParams,
    v0: Real,
    k1: Real,
    k2: Real,
    lo: Real,
    hi: Real,
) -> Option<Real> {
    let stable = |h: Real| ruler_loop_linearization(robot, v0, k1, k2, h, false).is_stable();
    let (mut lo, mut hi) = (lo, hi);
    if stable(lo) || !stable(hi) {
        return None;
    }
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if stable(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Some(0.5 * (lo + hi))
}

/// The critical ruler distance of §1.7, `h_B = J V0 / (m1 a V0 + k_Ω + 2 k2 g)` (m): the loop
/// is stable for `h_B` beyond it, whatever `k1 > 0`.
pub fn critical_ruler_distance(p: &DriveParams, v0: Real, k2: Real) -> Real {
    let c3 = ruler_loop_cubic(p, v0, 0.0, k2, 0.0);
    c3[0] * v0 / c3[1]
}

/// One closed-loop run of the virtual ruler: the reduced drive model (L = 0, as in the linear
/// analysis) of `robot` steered every `period` seconds by the ruler law (4.8)–(4.9) with gains
/// `k1` (V/m), `k2` (V s/rad) on the virtual ruler (4.6)–(4.7) `h` ahead of the dead-reckoned
/// pose (encoder pulses, (4.13)) on a straight planned path, from 1 cm off it at `v0`. Returns
/// the largest lateral deviation (m) in the first and in the last two seconds of `seconds`,
/// or `None` if the ruler lost the path.
pub fn virtual_ruler_run(
    robot: &DriveParams,
    v0: Real,
    h: Real,
    k1: Real,
    k2: Real,
    seconds: Real,
    period: Real,
) -> Option<(Real, Real)> {
    let p = DriveParams { reduced: true, ..*robot };
    let stepper = DriveStepper::new(p, period, SUBSTEPS);
    let law = RulerLaw { base_voltage: straight_motion_voltage(&p, v0), gain: k1, damping: k2 };
    let path = Course::straight(200.0);
    let ruler =
        Ruler::new(RulerSpec { distance: h, half_length: 0.5, cells: 0, noise_std: 0.0, scale: 1.0, bias: 0.0 });
    let mut s = DriveState { x: 1.0, y: 0.01, speed: v0, ..DriveState::default() };
    let mut sin_cos = s.heading.sin_cos();
    let mut enc = Encoders::new(EncoderSpec::default(), p.wheel_radius, period, 0.0, 0.0);
    let mut dr = DeadReckoning::new(s.x, s.y, s.heading, p.half_track);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let (mut hint, mut yaw) = (0, 0.0);
    let steps = (seconds / period).round() as usize;
    let (mut first, mut last): (Real, Real) = (0.0, 0.0);
    for k in 0..steps {
        let reading = ruler.read(&path, Vec2::new(dr.x, dr.y), dr.phi.sin_cos(), &mut hint, &mut rng);
        if !reading.detected {
            return None;
        }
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
    Some((first, last))
}

/// The growth rate (1/s) of the lateral deviation's envelope in a [`virtual_ruler_run`] over
/// `seconds`: `ln(last/first)/(seconds − 2)`; `None` if the ruler lost the path.
pub fn virtual_ruler_rate(
    robot: &DriveParams,
    v0: Real,
    h: Real,
    k1: Real,
    k2: Real,
    seconds: Real,
    period: Real,
) -> Option<Real> {
    let (a, b) = virtual_ruler_run(robot, v0, h, k1, k2, seconds, period)?;
    Some((b / a).ln() / (seconds - 2.0))
}

/// The dead-reckoning error of a run against (4.14)–(4.15).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeadReckoningCheck {
    /// `Φ(t) z(t)`: the error the linear equations predict, `(δx, δy, δφ)` (m, m, rad).
    pub predicted: [Real; 3],
    /// The perturbed estimate minus the reference one.
    pub actual: [Real; 3],
    /// The distance driven (m).
    pub distance: Real,
}

impl DeadReckoningCheck {
    /// `|actual|`.
    pub fn size(&self) -> Real {
        self.actual.iter().map(|a| a * a).sum::<Real>().sqrt()
    }

    /// The largest component of `predicted − actual`.
    pub fn worst(&self) -> Real {
        (0..3).map(|i| (self.predicted[i] - self.actual[i]).abs()).fold(0.0, Real::max)
    }
}

/// The dead-reckoning error that initial errors `d0 = (δx, δy, δφ)` and encoder scale errors
/// `(k_r, k_l)` cause along a curving run of the drive model of `robot` over `seconds` (the
/// voltages `8 ± 3 sin(0.7 t)` V), beside what the linear error equations give: `Φ(t) z(t)`
/// with the fundamental matrix (4.15) and `z` integrated by (4.18) (`ż = Φ⁻¹ B δV`) along the
/// run, both estimates taking the same discrete update (4.13).
pub fn dead_reckoning_vs_linear(
    robot: &DriveParams,
    d0: [Real; 3],
    scales: (Real, Real),
    seconds: Real,
) -> DeadReckoningCheck {
    let p = *robot;
    let stepper = DriveStepper::new(p, PERIOD, SUBSTEPS);
    let l = p.half_track;
    let (kr, kl) = scales;
    let mut s = DriveState::default();
    let mut sin_cos = s.heading.sin_cos();
    let exact_spec = EncoderSpec { pulse_angle: 1e-9, ..EncoderSpec::default() };
    let mut enc = Encoders::new(exact_spec, p.wheel_radius, PERIOD, 0.0, 0.0);
    let mut reference = DeadReckoning::new(0.0, 0.0, 0.0, l);
    let mut perturbed = DeadReckoning::new(d0[0], d0[1], d0[2], l);
    let mut z = d0;
    let mut distance = 0.0;
    for k in 0..(seconds / PERIOD).round() as usize {
        let t = k as Real * PERIOD;
        let steer = 3.0 * (0.7 * t).sin();
        stepper.step(&mut s, &mut sin_cos, DriveInput { voltage_right: 8.0 + steer, voltage_left: 8.0 - steer });
        let w = enc.read(s.wheel_angle_right, s.wheel_angle_left);
        let (dr, dl) = (w.right * PERIOD, w.left * PERIOD);
        distance += 0.5 * (dr + dl).abs();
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
    let predicted = [0, 1, 2].map(|i| (0..3).map(|j| f[i][j] * z[j]).sum());
    let actual = [perturbed.x - reference.x, perturbed.y - reference.y, perturbed.phi - reference.phi];
    DeadReckoningCheck { predicted, actual, distance }
}

/// A straight run of the locator (4.1) past `beacons` from the origin along +x at 0.8 m/s for
/// `length` metres, with bearing noise `noise` (rad) on the default 200-reading locator; each
/// beacon's position from its bearing rays (no prior), or `None` where they do not cross.
/// The robot's pose is known (what dead reckoning gives over a short straight run to a
/// millimetre).
pub fn map_from_straight_run(beacons: &[Beacon], length: Real, noise: Real, rng: &mut ChaCha8Rng) -> Vec<Option<Vec2>> {
    let spec = LocatorSpec { noise_std: noise, ..LocatorSpec::default() };
    let cell = std::f64::consts::TAU / spec.readings_per_turn as Real;
    let sigma = (cell * cell / 12.0 + noise * noise).sqrt();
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

/// The §4.1 claim as a statistic: over the fields `seeds` of four beacons 0.8–2 m to either
/// side of the run and up to 2.5 m along it, read with Gaussian bearing noise `noise` (rad) on
/// top of the locator's 1.8° quantization, the fraction of beacons mapped within `within` (m)
/// after each straight run of `lengths` (m).
pub fn beacon_mapping_fractions(seeds: std::ops::Range<u64>, lengths: &[Real], noise: Real, within: Real) -> Vec<Real> {
    let mut hits = vec![0usize; lengths.len()];
    let mut total = 0usize;
    for seed in seeds {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let beacons: Vec<Beacon> = (0..4)
            .map(|j| {
                let side = if j % 2 == 0 { 1.0 } else { -1.0 };
                let position = Vec2::new(rng.random_range(0.3..2.5), side * rng.random_range(0.8..2.0));
                Beacon { position, radius: 0.05, on: true }
            })
            .collect();
        for (i, &length) in lengths.iter().enumerate() {
            let mut run_rng = ChaCha8Rng::seed_from_u64(1000 + seed);
            let map = map_from_straight_run(&beacons, length, noise, &mut run_rng);
            for (b, e) in beacons.iter().zip(&map) {
                hits[i] += usize::from(e.is_some_and(|e| (e - b.position).norm() <= within));
            }
        }
        total += beacons.len();
    }
    hits.iter().map(|&h| h as Real / total.max(1) as Real).collect()
}
