//! The beacon locator of §4 with a rotating mirror, (4.1).
//!
//! The mirror turns counter-clockwise in the robot's frame at `turn_rate` turns per second and
//! takes `readings_per_turn` readings per turn, at the mirror angles `θ_i = 2π i / N` from the
//! robot's axis (the paper's locator: 200, so 1.8° apart). A beacon that is on and within
//! `range` is read when the mirror passes it, from the robot's pose at that instant inside the
//! control period (interpolated, see [`PeriodMotion`]); its bearing is the angle of the reading
//! whose sector `[θ_i − δ/2, θ_i + δ/2)` holds the true bearing `α_R` (so quantized to the
//! grid), and the sensor reports `α_S = k_α θ_i + Δ_α + noise` (4.1). Beacons that fall in the
//! same reading of a turn merge into one blip (the paper's fig. 4.2 shows four beacons seen as
//! three). A turn starts and ends when the mirror points straight back (θ = π), so the blips
//! of a turn run from −π to π in bearing.

use crate::courses::numeric::polar_angle;
use crate::field::Beacon;
use crate::math::{Real, Vec2, small_sin_cos, wrap_angle};
use rand::Rng;
use rand_distr::StandardNormal;
use std::f64::consts::{PI, TAU};

/// Most blips in one turn (the most beacons a field has).
pub const MAX_BLIPS: usize = crate::field::MAX_BEACONS;

/// The locator's geometry and imperfections.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocatorSpec {
    /// Readings per mirror turn `N` (the paper's: 200).
    pub readings_per_turn: u32,
    /// Mirror turns per second.
    pub turn_rate: Real,
    /// Scale factor `k_α` of (4.1).
    pub scale: Real,
    /// Bias `Δ_α` of (4.1) (rad).
    pub bias: Real,
    /// Standard deviation of Gaussian noise added to each reading (rad).
    pub noise_std: Real,
    /// Beacons farther than this are not seen (m).
    pub range: Real,
}

impl Default for LocatorSpec {
    fn default() -> Self {
        LocatorSpec { readings_per_turn: 200, turn_rate: 10.0, scale: 1.0, bias: 0.0, noise_std: 0.0, range: 15.0 }
    }
}

/// One blip: a reading in which the mirror saw one beacon, or several merged.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Blip {
    /// The reading's index `i` in `0..N` (its mirror angle is `2π i / N`, wrapped to (−π, π]).
    pub cell: u32,
    /// The reported bearing `α_S` (rad), counter-clockwise from the robot's axis.
    pub bearing: Real,
    /// When it was read (s since the episode started).
    pub time: Real,
    /// The beacon it saw (the first of those merged into it): ground truth, for tests and
    /// rendering only; the on-board computer does not know it.
    pub beacon: u8,
}

/// The motion of the robot over one control period, for poses inside it: cubic Hermite
/// interpolation of `x`, `y` and `ψ` from their values and rates at both ends (error of order
/// `T⁴`, far below a millimetre at 10 ms).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodMotion {
    /// Pose `(x, y, ψ)` at the period's start.
    pub start: [Real; 3],
    /// Rates `(ẋ, ẏ, ψ̇)` at the start.
    pub start_rate: [Real; 3],
    /// Pose at the end.
    pub end: [Real; 3],
    /// Rates at the end.
    pub end_rate: [Real; 3],
    /// The period `T` (s).
    pub period: Real,
}

impl PeriodMotion {
    /// The motion of a robot with pose `(x, y, ψ)`, speed `V` and yaw rate `Ω` at the start
    /// (`a`) and the end (`b`) of a period `period` long.
    pub fn new(a: (Real, Real, Real, Real, Real), b: (Real, Real, Real, Real, Real), period: Real) -> Self {
        Self::with_sin_cos(a, b, a.2.sin_cos(), b.2.sin_cos(), period)
    }

    /// [`new`](PeriodMotion::new) given `(sin ψ, cos ψ)` at both ends (a caller that has them,
    /// e.g. from the drive's integrator, saves their evaluation).
    #[inline]
    pub fn with_sin_cos(
        a: (Real, Real, Real, Real, Real),
        b: (Real, Real, Real, Real, Real),
        sin_cos_a: (Real, Real),
        sin_cos_b: (Real, Real),
        period: Real,
    ) -> Self {
        let rate = |(_, _, _, v, w): (Real, Real, Real, Real, Real), (s, c): (Real, Real)| [v * c, v * s, w];
        PeriodMotion {
            start: [a.0, a.1, a.2],
            start_rate: rate(a, sin_cos_a),
            end: [b.0, b.1, b.2],
            end_rate: rate(b, sin_cos_b),
            period,
        }
    }

    /// The pose `(A, ψ)` at the period's start, as given: what [`pose_at`](Self::pose_at)`(0)`
    /// interpolates to, bit for bit for finite nonzero coordinates (it adds zero multiples of
    /// the other terms, which can only flip a zero's sign or spread a NaN of the end).
    #[inline]
    pub fn start_pose(&self) -> (Vec2, Real) {
        (Vec2::new(self.start[0], self.start[1]), self.start[2])
    }

    /// The pose `(A, ψ)` at the period's end, as given: what
    /// [`pose_at`](Self::pose_at)`(period)` interpolates to (as [`start_pose`](Self::start_pose)
    /// is `pose_at(0)`).
    #[inline]
    pub fn end_pose(&self) -> (Vec2, Real) {
        (Vec2::new(self.end[0], self.end[1]), self.end[2])
    }

    /// The pose `(A, ψ)` at time `tau` into the period.
    #[inline]
    pub fn pose_at(&self, tau: Real) -> (Vec2, Real) {
        let t = (tau / self.period).clamp(0.0, 1.0);
        let (t2, t3) = (t * t, t * t * t);
        let (h00, h10, h01, h11) = (2.0 * t3 - 3.0 * t2 + 1.0, t3 - 2.0 * t2 + t, 3.0 * t2 - 2.0 * t3, t3 - t2);
        let p = |k: usize| {
            h00 * self.start[k]
                + h10 * self.period * self.start_rate[k]
                + h01 * self.end[k]
                + h11 * self.period * self.end_rate[k]
        };
        (Vec2::new(p(0), p(1)), p(2))
    }
}

/// A locator in use: its spec, the mirror's angle, and the blips of the turn in progress and
/// of the last complete one.
///
/// Laid out (`repr(C)`) with what every period reads first, so that a batch of thousands of
/// locators touches few cache lines of each.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Locator {
    /// The mirror's angle in the robot frame (rad, in [−π, π)), at the current time.
    mirror: Real,
    /// The mirror's world direction now (a unit vector), once the first sweep set it.
    dir: Vec2,
    /// A whole slice's sweep (rad) and its `(sin, cos)`.
    slice_sweep: (Real, (Real, Real)),
    /// `2π · turn_rate` (rad/s).
    mirror_rate: Real,
    /// `2π / N`.
    cell: Real,
    spec: LocatorSpec,
    /// Sub-intervals per control period, each sweeping at most a quarter turn.
    slices: u32,
    dir_valid: bool,
    current_len: u8,
    last_len: u8,
    fresh_len: u8,
    /// The last complete turn's bearings wrapped to (−π, π], as an observation reads them.
    last_bearings: [f32; MAX_BLIPS],
    current: [Blip; MAX_BLIPS],
    last: [Blip; MAX_BLIPS],
    /// Blips read during the latest `sweep`, in the order read.
    fresh: [Blip; MAX_BLIPS],
}

impl Locator {
    /// A locator per `spec` read every `period` seconds, its mirror at `phase` (rad from the
    /// robot's axis).
    pub fn new(spec: LocatorSpec, period: Real, phase: Real) -> Self {
        let mirror_rate = TAU * spec.turn_rate;
        let slices = ((mirror_rate * period) / (0.5 * PI)).ceil().max(1.0) as u32;
        Locator {
            spec,
            cell: TAU / spec.readings_per_turn.max(1) as Real,
            mirror_rate,
            mirror: wrap_mirror(phase),
            slices,
            current: [Blip::default(); MAX_BLIPS],
            current_len: 0,
            last: [Blip::default(); MAX_BLIPS],
            last_len: 0,
            last_bearings: [0.0; MAX_BLIPS],
            fresh: [Blip::default(); MAX_BLIPS],
            fresh_len: 0,
            dir: Vec2::new(1.0, 0.0),
            dir_valid: false,
            slice_sweep: {
                let sweep = mirror_rate * (period / slices as Real);
                (sweep, sweep.sin_cos())
            },
        }
    }

    /// Asks the CPU for what every sweep reads (a hint): the fields before the turn's blips,
    /// and room for a turn's first few.
    #[inline(always)]
    pub fn prefetch_hot(&self) {
        let hot = std::mem::offset_of!(Locator, current) + 4 * std::mem::size_of::<Blip>();
        crate::batch::prefetch::bytes(self as *const Locator as *const u8, hot);
    }

    /// The spec.
    pub fn spec(&self) -> &LocatorSpec {
        &self.spec
    }

    /// The mirror's angle now (rad from the robot's axis, in [−π, π)).
    pub fn mirror_angle(&self) -> Real {
        self.mirror
    }

    /// The blips of the last complete turn, in order of bearing from −π.
    pub fn last_turn(&self) -> &[Blip] {
        &self.last[..self.last_len as usize]
    }

    /// The bearings of [`last_turn`](Locator::last_turn)'s blips wrapped to (−π, π], as `f32`.
    pub fn last_turn_bearings(&self) -> &[f32] {
        &self.last_bearings[..self.last_len as usize]
    }

    /// The blips read during the latest [`sweep`](Locator::sweep), in the order they were read.
    pub fn fresh(&self) -> &[Blip] {
        &self.fresh[..self.fresh_len as usize]
    }

    /// The bearing of reading `cell` (rad, in (−π, π]).
    pub fn cell_angle(&self, cell: u32) -> Real {
        wrap_angle(cell as Real * self.cell)
    }

    /// Sweeps the mirror over one control period of the robot's `motion`, starting at time
    /// `t0` (s since the episode started), reading the `targets` it passes. Allocation-free.
    ///
    /// The mirror's world direction is carried from slice to slice (and from period to
    /// period) by rotating it through the slice's sweep plus the heading's change, and taken
    /// afresh from its angle at every turn's end: a slice starts on exactly the direction the
    /// last one ended on, so a beacon at a slice boundary is read once.
    #[inline(never)] // out of line, so that profiles split a step by part
    pub fn sweep(&mut self, motion: &PeriodMotion, t0: Real, targets: &[Beacon], rng: &mut impl Rng) {
        self.fresh_len = 0;
        let period = motion.period;
        let dt = period / self.slices as Real;
        let mut tau_a = 0.0;
        let (mut a_pos, mut a_psi) = motion.start_pose();
        let mut a_mirror = self.mirror;
        if !self.dir_valid {
            self.dir = Vec2::from_angle(a_psi + a_mirror);
            self.dir_valid = true;
        }
        for k in 0..self.slices {
            let last = k + 1 == self.slices;
            let tau_b = if last { period } else { tau_a + dt };
            let (b_pos, b_psi) = if last { motion.end_pose() } else { motion.pose_at(tau_b) };
            let sweep = self.mirror_rate * (tau_b - tau_a);
            // The turn ends where the mirror points back (θ = π): split the slice there.
            let to_back = PI - a_mirror;
            let a = (tau_a, a_pos, a_psi, self.dir);
            if sweep >= to_back {
                let tau_m = tau_a + (tau_b - tau_a) * (to_back / sweep);
                let (m_pos, m_psi) = motion.pose_at(tau_m);
                let back = Vec2::from_angle(m_psi + PI);
                self.read_slice(motion, t0, a, (tau_m, m_pos, m_psi, back), targets, rng);
                self.finish_turn();
                let rest = sweep - to_back;
                a_mirror = -PI + rest;
                let b_dir = Vec2::from_angle(b_psi + a_mirror);
                self.read_slice(motion, t0, (tau_m, m_pos, m_psi, back), (tau_b, b_pos, b_psi, b_dir), targets, rng);
                self.dir = b_dir;
            } else {
                let (s1, c1) = if sweep == self.slice_sweep.0 { self.slice_sweep.1 } else { sweep.sin_cos() };
                let (s2, c2) = small_sin_cos(b_psi - a_psi);
                let (s, c) = (s1 * c2 + c1 * s2, c1 * c2 - s1 * s2);
                let u = self.dir;
                let b_dir = Vec2::new(c * u.x - s * u.y, s * u.x + c * u.y);
                self.read_slice(motion, t0, a, (tau_b, b_pos, b_psi, b_dir), targets, rng);
                self.dir = b_dir;
                a_mirror += sweep;
            }
            (tau_a, a_pos, a_psi) = (tau_b, b_pos, b_psi);
        }
        self.mirror = wrap_mirror(a_mirror);
    }

    /// Reads the targets the mirror passes between `a` and `b`, each `(τ, A, ψ, u)` with the
    /// mirror's world direction `u` (at most a quarter turn apart, counter-clockwise).
    fn read_slice(
        &mut self,
        motion: &PeriodMotion,
        t0: Real,
        a: (Real, Vec2, Real, Vec2),
        b: (Real, Vec2, Real, Vec2),
        targets: &[Beacon],
        rng: &mut impl Rng,
    ) {
        let (ua, ub) = (a.3, b.3);
        let range2 = self.spec.range * self.spec.range;
        for (j, t) in targets.iter().enumerate() {
            if !t.on {
                continue;
            }
            let (da, db) = (t.position - a.1, t.position - b.1);
            // cross(u, B − A) falls through zero as the ray sweeps counter-clockwise past B.
            let (fa, fb) = (ua.cross(da), ub.cross(db));
            if !(fa > 0.0 && fb <= 0.0) || ua.dot(da) + ub.dot(db) <= 0.0 {
                continue;
            }
            let tau = a.0 + (b.0 - a.0) * (fa / (fa - fb));
            let (pos, psi) = motion.pose_at(tau);
            let d = t.position - pos;
            if d.norm_squared() > range2 {
                continue;
            }
            // The bearing from the robot's axis is the world angle less the heading; the
            // reading's index is taken modulo N, so neither needs wrapping.
            let bearing = polar_angle(d.y, d.x) - psi;
            let n = self.spec.readings_per_turn;
            let cell = crate::math::round_to_i64(bearing / self.cell).rem_euclid(n as i64) as u32;
            self.record(cell, t0 + tau, j as u8, rng);
        }
    }

    /// Records a reading of `cell`, merging it into a blip of the same reading in this turn.
    fn record(&mut self, cell: u32, time: Real, beacon: u8, rng: &mut impl Rng) {
        let len = self.current_len as usize;
        if self.current[..len].iter().any(|b| b.cell == cell) || len == MAX_BLIPS {
            return;
        }
        let s = &self.spec;
        let noise: Real = if s.noise_std > 0.0 { s.noise_std * rng.sample::<Real, _>(StandardNormal) } else { 0.0 };
        let blip = Blip { cell, bearing: s.scale * self.cell_angle(cell) + s.bias + noise, time, beacon };
        self.current[len] = blip;
        self.current_len += 1;
        if (self.fresh_len as usize) < MAX_BLIPS {
            self.fresh[self.fresh_len as usize] = blip;
            self.fresh_len += 1;
        }
    }

    /// Publishes the turn in progress, sorted by bearing from −π, and starts the next.
    fn finish_turn(&mut self) {
        let len = self.current_len as usize;
        let cur = &mut self.current[..len];
        let mut keys = [0.0; MAX_BLIPS];
        for (k, b) in keys.iter_mut().zip(cur.iter()) {
            *k = wrap_angle(b.cell as Real * self.cell);
        }
        // Insertion sort (stable): at most a few blips.
        for i in 1..len {
            let mut j = i;
            while j > 0 && keys[j - 1] > keys[j] {
                cur.swap(j - 1, j);
                keys.swap(j - 1, j);
                j -= 1;
            }
        }
        self.last[..len].copy_from_slice(cur);
        self.last_len = self.current_len;
        for (w, b) in self.last_bearings.iter_mut().zip(&self.last[..self.last_len as usize]) {
            *w = wrap_angle(b.bearing) as f32;
        }
        self.current_len = 0;
    }
}

/// An angle in [−π, π).
fn wrap_mirror(a: Real) -> Real {
    let w = wrap_angle(a);
    if w >= PI { w - TAU } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn still(x: Real, y: Real, psi: Real, period: Real) -> PeriodMotion {
        PeriodMotion::new((x, y, psi, 0.0, 0.0), (x, y, psi, 0.0, 0.0), period)
    }

    fn rng() -> rand_chacha::ChaCha8Rng {
        rand_chacha::ChaCha8Rng::seed_from_u64(1)
    }

    /// Runs the locator for whole turns and returns the last turn's blips.
    fn one_turn(spec: LocatorSpec, motion: impl Fn(Real) -> PeriodMotion, targets: &[Beacon]) -> Vec<Blip> {
        let period = 0.01;
        let mut loc = Locator::new(spec, period, 0.3);
        let mut r = rng();
        let steps = (2.5 / (spec.turn_rate * period)).ceil() as usize;
        for k in 0..steps {
            let t0 = k as Real * period;
            loc.sweep(&motion(t0), t0, targets, &mut r);
        }
        loc.last_turn().to_vec()
    }

    #[test]
    fn bearings_are_quantized_to_the_reading_grid() {
        let spec = LocatorSpec::default();
        let delta = TAU / 200.0;
        for angle in [0.1, 1.0, 2.0, -0.7, -2.9, 3.1] {
            let b = Vec2::from_angle(angle) * 3.0;
            let blips =
                one_turn(spec, |_| still(0.0, 0.0, 0.0, 0.01), &[Beacon { position: b, radius: 0.05, on: true }]);
            assert_eq!(blips.len(), 1, "{angle}");
            let err = wrap_angle(blips[0].bearing - angle);
            assert!(err.abs() <= 0.5 * delta + 1e-12, "{angle}: {}", blips[0].bearing);
            assert!((blips[0].bearing - wrap_angle((angle / delta).round() * delta)).abs() < 1e-12);
        }
    }

    #[test]
    fn scale_bias_and_the_robot_heading_enter_as_in_4_1() {
        let spec = LocatorSpec { scale: 1.02, bias: 0.01, ..Default::default() };
        let psi = 0.4;
        let b = Vec2::new(2.0, 1.5);
        let blips = one_turn(spec, |_| still(0.5, -0.5, psi, 0.01), &[Beacon { position: b, radius: 0.05, on: true }]);
        let alpha_r = (b - Vec2::new(0.5, -0.5)).angle() - psi;
        let delta = TAU / 200.0;
        assert!((blips[0].bearing - (1.02 * (alpha_r / delta).round() * delta + 0.01)).abs() < 1e-12);
    }

    #[test]
    fn beacons_in_one_reading_merge_and_off_or_distant_ones_are_unseen() {
        let spec = LocatorSpec { range: 10.0, ..Default::default() };
        let at = |a: Real, r: Real| Beacon { position: Vec2::from_angle(a) * r, radius: 0.05, on: true };
        let delta = TAU / 200.0;
        // Four beacons: two within one reading (fig. 4.2: four seen as three), one off, one
        // beyond range, and one more seen alone.
        let targets = [
            at(1.0 * delta * 10.0, 3.0),
            at(1.0 * delta * 10.0 + 0.2 * delta, 5.0),
            Beacon { on: false, ..at(1.0, 2.0) },
            at(-1.0, 12.0),
            at(-2.0, 4.0),
            at(2.5, 4.0),
        ];
        let blips = one_turn(spec, |_| still(0.0, 0.0, 0.0, 0.01), &targets);
        let cells: Vec<u32> = blips.iter().map(|b| b.cell).collect();
        assert_eq!(blips.len(), 3, "{cells:?}");
        assert!(cells.contains(&10));
        // Sorted by bearing from −π.
        assert!(blips.windows(2).all(|w| w[0].bearing < w[1].bearing));
    }

    #[test]
    fn a_beacon_is_read_from_the_pose_at_the_instant_the_mirror_passes_it() {
        // Spinning fast in place, the robot turns 0.2 rad per period: a reading taken from the
        // period's end pose would be off by up to that much.
        let (period, w) = (0.01, 20.0);
        let spec = LocatorSpec { readings_per_turn: 3600, turn_rate: 5.0, ..Default::default() };
        let mut loc = Locator::new(spec, period, -3.0);
        let b = Vec2::new(0.0, 3.0);
        let mut r = rng();
        let mut seen = 0;
        for k in 0..400 {
            let t0 = k as Real * period;
            let m = PeriodMotion::new((0.0, 0.0, w * t0, 0.0, w), (0.0, 0.0, w * (t0 + period), 0.0, w), period);
            loc.sweep(&m, t0, &[Beacon { position: b, radius: 0.05, on: true }], &mut r);
            for blip in loc.fresh() {
                let psi = w * blip.time;
                let alpha_r = wrap_angle(std::f64::consts::FRAC_PI_2 - psi);
                assert!(wrap_angle(blip.bearing - alpha_r).abs() < TAU / 3600.0, "{blip:?} vs {alpha_r}");
                seen += 1;
            }
        }
        // The mirror turns 5 turns/s in the robot frame, which itself turns 20/(2π) ≈ 3.18
        // turns/s: in 4 s the beacon is passed about 4 × 8.18 ≈ 32.7 times.
        assert!((32..=33).contains(&seen), "{seen}");
    }

    #[test]
    fn interpolated_poses_match_a_circle_to_a_micrometre() {
        let (v, w, period) = (1.0, 2.0, 0.01);
        let pose = |t: Real| ((w * t).sin() / w, (1.0 - (w * t).cos()) / w, w * t);
        let (a, b) = (pose(0.0), pose(period));
        let m = PeriodMotion::new((a.0, a.1, a.2, v, w), (b.0, b.1, b.2, v, w), period);
        // The ends are the given poses themselves, bit for bit.
        assert_eq!(m.start_pose(), m.pose_at(0.0));
        assert_eq!(m.end_pose(), m.pose_at(period));
        assert_eq!(m.end_pose(), (Vec2::new(b.0, b.1), b.2));
        for k in 0..=10 {
            let t = period * k as Real / 10.0;
            let (p, psi) = m.pose_at(t);
            let e = pose(t);
            assert!((p.x - e.0).abs() < 1e-6 && (p.y - e.1).abs() < 1e-6 && (psi - e.2).abs() < 1e-9);
        }
    }
}
