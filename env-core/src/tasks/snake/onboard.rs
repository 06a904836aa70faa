//! The robot's on-board computer of §4.1 (fig. 4.1): dead reckoning and pose corrections,
//! beacon coordinates, path planning and the virtual ruler. It knows only what the robot
//! knows: its nominal geometry and calibration, the layout's nominal positions and route, the
//! encoder speeds and the locator's blips.

use super::config::{Method, SnakeConfig};
use crate::courses::{Course, Piece, RulerCache};
use crate::estimation::{DeadReckoning, PoseEkf, RayFix, WindowCorrection, bearing_row};
use crate::field::{MAX_BEACONS, RouteItem};
use crate::math::{Real, Vec2, fast_atan2, wrap_angle};
use crate::planning::{Waypoint, max_waypoints, path_pieces, route_waypoints, turning_points};
use crate::sensors::{Blip, LocatorSpec, Ruler, RulerReading, RulerSpec, WheelSpeeds};
use rand::Rng;
use std::f64::consts::FRAC_PI_2;

/// How often the map is checked for a replan (s).
const REPLAN_EVERY: Real = 0.5;
/// The prior variances of the error at a window's start (m², m², rad²) in the paper's
/// correction: what dead reckoning may have drifted since the last one.
const WINDOW_PRIOR: [Real; 3] = [0.02 * 0.02, 0.02 * 0.02, 0.03 * 0.03];
/// The EKF's variance of a wheel's displacement per metre it travels (m²/m).
const ODOMETRY_VARIANCE_PER_METRE: Real = 0.005 * 0.005;
/// The uncertainty of the start pose the robot is placed at (m, m, rad).
const INITIAL_SIGMA: [Real; 3] = [0.005, 0.005, 0.002];
/// How many standard deviations beyond the association gate a rival beacon's predicted
/// bearing must lie for a blip to count as unambiguous.
const AMBIGUITY_MARGIN: Real = 2.0;
/// The most the baseline's steering signal reaches when the virtual ruler lost the path (m).
pub(super) const STEERING_LIMIT: Real = 1.0;
/// How far past the straight run the lead-in line goes (m).
const LEAD_MARGIN: Real = 0.5;

/// What the robot knows of its layout and route (shared by every env of a fixed layout).
#[derive(Clone, Debug)]
pub(super) struct RouteKnowledge {
    /// The route.
    pub route: Vec<RouteItem>,
    /// The beacons' nominal positions.
    pub nominal: Vec<Vec2>,
    /// The route's turning points, judged on the nominal positions.
    pub turning: Vec<bool>,
    /// The start pose the robot is placed at (nominal).
    pub start: (Vec2, Real),
    /// The covariance of each beacon about its nominal position (m²).
    pub nominal_cov: Vec<[Real; 3]>,
}

impl RouteKnowledge {
    /// The knowledge of a layout, with room for `max_beacons` beacons and `max_route_items`
    /// route items in [`assign`](RouteKnowledge::assign)s.
    pub fn new(
        route: &[RouteItem],
        nominal: &[Vec2],
        nominal_cov: &[[Real; 3]],
        start: (Vec2, Real),
        (max_beacons, max_route_items): (usize, usize),
    ) -> Self {
        let mut k = RouteKnowledge {
            route: Vec::with_capacity(max_route_items.max(route.len())),
            nominal: Vec::with_capacity(max_beacons.max(nominal.len())),
            turning: Vec::with_capacity(max_route_items.max(route.len())),
            start,
            nominal_cov: Vec::with_capacity(max_beacons.max(nominal.len())),
        };
        k.assign(route, nominal, nominal_cov, start);
        k
    }

    /// Replaces the knowledge in place (allocation-free within the room it was made with).
    pub fn assign(&mut self, route: &[RouteItem], nominal: &[Vec2], nominal_cov: &[[Real; 3]], start: (Vec2, Real)) {
        self.route.clear();
        self.route.extend_from_slice(route);
        self.nominal.clear();
        self.nominal.extend_from_slice(nominal);
        self.nominal_cov.clear();
        self.nominal_cov.extend_from_slice(nominal_cov);
        turning_points(nominal, route, &mut self.turning);
        self.start = start;
    }
}

/// The estimation phase.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Phase {
    /// The start's straight run: beacon coordinates are being estimated.
    Mapping,
    /// Following the planned path.
    Navigating,
}

/// The on-board computer's state.
#[derive(Clone, Debug)]
#[repr(C)]
pub(super) struct OnBoard {
    // What every period reads first (`repr(C)` keeps the order: a batch of thousands touches
    // few cache lines of each computer).
    pub dr: DeadReckoning,
    /// `(φ, (sin φ, cos φ))` of the last estimated heading they were wanted for.
    heading_sin_cos: (Real, (Real, Real)),
    pub reading: RulerReading,
    pub ruler_hint: usize,
    /// The copy of the planned path's piece the virtual ruler crosses.
    ruler_cache: RulerCache,
    pub ruler: Ruler,
    travelled: Real,
    window_started: Real,
    last_replan_check: Real,
    /// The assumed locator calibration (nominal scale and bias) and reading noise (rad).
    calibration: (Real, Real),
    sigma_bearing: Real,
    /// The locator's reading spacing `2π/N` (rad).
    cell: Real,
    /// Nominal half-track (m).
    half_track: Real,
    /// Displacement variance per metre (m²/m) and per step (m²) for the EKF.
    pulse_var: Real,
    pub n: usize,
    pub phase: Phase,
    method: Method,
    pub replans: u32,
    // What a blip reads.
    window: WindowCorrection,
    pub map_pos: [Vec2; MAX_BEACONS],
    pub ekf: PoseEkf,
    // What a plan reads.
    map: Box<[RayFix; MAX_BEACONS]>,
    planned_pos: [Vec2; MAX_BEACONS],
    /// Where the robot was placed (the lead-in starts there).
    start: (Vec2, Real),
    pub course: Course,
    waypoints: Vec<Waypoint>,
    pieces: Vec<Piece>,
}

impl OnBoard {
    /// A fresh computer for a robot starting at its known start, planning with the nominal
    /// layout until the beacons are estimated, with room to plan any layout of the scenario.
    pub fn new(cfg: &SnakeConfig, knowledge: &RouteKnowledge, locator: &LocatorSpec) -> Self {
        let nominal = cfg.robot.drive.nominal();
        let (start, heading) = knowledge.start;
        let max_waypoints = max_waypoints(&knowledge.route).max(2 * cfg.max_route_items());
        let n = knowledge.nominal.len();
        let mut map_pos = [Vec2::ZERO; MAX_BEACONS];
        map_pos[..n].copy_from_slice(&knowledge.nominal);
        let quantization = std::f64::consts::TAU / locator.readings_per_turn as Real;
        let sigma_bearing = (quantization * quantization / 12.0 + locator.noise_std * locator.noise_std).sqrt();
        let pulse = cfg.robot.encoder.pulse_angle * nominal.wheel_radius;
        let mut ob = OnBoard {
            phase: Phase::Mapping,
            dr: DeadReckoning::new(start.x, start.y, heading, nominal.half_track),
            ekf: PoseEkf::new(start.x, start.y, heading, INITIAL_SIGMA),
            method: cfg.estimation.method,
            window: WindowCorrection::new(start),
            window_started: 0.0,
            map: Box::new([RayFix::default(); MAX_BEACONS]),
            map_pos,
            planned_pos: map_pos,
            n,
            travelled: 0.0,
            last_replan_check: 0.0,
            course: Course::straight(1.0),
            waypoints: Vec::with_capacity(max_waypoints),
            pieces: Vec::with_capacity(max_waypoints + 2),
            ruler: Ruler::new(RulerSpec {
                distance: cfg.ruler_distance,
                half_length: cfg.ruler_half_length,
                cells: 0,
                noise_std: 0.0,
                scale: 1.0,
                bias: 0.0,
            }),
            ruler_hint: 0,
            reading: RulerReading::default(),
            ruler_cache: RulerCache::default(),
            calibration: (locator.scale, locator.bias),
            sigma_bearing,
            cell: quantization,
            half_track: nominal.half_track,
            pulse_var: pulse * pulse / 12.0,
            replans: 0,
            start: knowledge.start,
            heading_sin_cos: (0.0, (0.0, 1.0)),
        };
        for j in 0..n {
            let k = knowledge;
            ob.map[j] = RayFix::with_prior_cov(k.nominal[j], k.nominal_cov[j], cfg.estimation.prior_std);
        }
        ob.plan(cfg, knowledge, true, true);
        ob.course.reserve(max_waypoints + 2, max_waypoints);
        ob
    }

    /// Resets for a new episode of a robot placed at `start` (the true pose), knowing
    /// `k`nowledge of its layout; `true_positions` are the beacons' (given to the robot only
    /// with `estimation.map = "known"`). Allocation-free: the path is replanned in place.
    pub fn reset(&mut self, cfg: &SnakeConfig, k: &RouteKnowledge, true_positions: &[Vec2], start: (Vec2, Real)) {
        let (p, heading) = start;
        self.phase = Phase::Mapping;
        self.dr = DeadReckoning::new(p.x, p.y, heading, self.half_track);
        self.ekf = PoseEkf::new(p.x, p.y, heading, INITIAL_SIGMA);
        self.window = WindowCorrection::new(p);
        self.window_started = 0.0;
        self.n = k.nominal.len();
        for j in 0..self.n {
            self.map[j] = RayFix::with_prior_cov(k.nominal[j], k.nominal_cov[j], cfg.estimation.prior_std);
            self.map_pos[j] = k.nominal[j];
        }
        if cfg.estimation.known_map {
            self.map_pos[..self.n].copy_from_slice(&true_positions[..self.n]);
        }
        self.travelled = 0.0;
        self.last_replan_check = 0.0;
        self.ruler_hint = 0;
        self.replans = 0;
        self.start = start;
        self.plan(cfg, k, false, true);
    }

    /// The virtual ruler's distance ahead of A, `h_B` of (4.6) (m).
    pub fn ruler_distance(&self) -> Real {
        self.ruler.spec().distance
    }

    /// Moves the virtual ruler to `h_B` ahead of A (m, positive): a gain of the pipeline, read
    /// from the next step on.
    pub fn set_ruler_distance(&mut self, distance: Real) {
        if distance != self.ruler.spec().distance {
            self.ruler = Ruler::new(RulerSpec { distance, ..*self.ruler.spec() });
            self.ruler_cache = RulerCache::default();
        }
    }

    /// `(sin φ, cos φ)`, computed once per value of `φ`.
    #[inline]
    fn sin_cos(&mut self, phi: Real) -> (Real, Real) {
        if phi != self.heading_sin_cos.0 {
            self.heading_sin_cos = (phi, phi.sin_cos());
        }
        self.heading_sin_cos.1
    }

    /// Asks the CPU for what every period reads (a hint): the fields before the EKF's (the
    /// dead reckoning, the ruler and its cached piece, the window, the map's positions) and
    /// the course's own fields (its generation, which the cached ruler checks, first).
    #[inline(always)]
    pub fn prefetch_hot(&self) {
        let hot = match self.method {
            Method::Paper => std::mem::offset_of!(OnBoard, ekf),
            Method::Ekf => std::mem::offset_of!(OnBoard, map),
        };
        crate::batch::prefetch::bytes(self as *const OnBoard as *const u8, hot);
        crate::batch::prefetch::lines_of(&self.course);
    }

    /// Asks the CPU for the map entries a blip's association reads (a hint).
    #[inline(always)]
    pub fn prefetch_map(&self) {
        crate::batch::prefetch::first_of(&self.map[..], self.n);
    }

    /// The estimated pose `(A, φ)`.
    pub fn pose(&self) -> (Vec2, Real) {
        match self.method {
            Method::Paper => (Vec2::new(self.dr.x, self.dr.y), self.dr.phi),
            Method::Ekf => (Vec2::new(self.ekf.state[0], self.ekf.state[1]), self.ekf.state[2]),
        }
    }

    /// The variance (rad²) the pose's uncertainty gives the bearing of `beacon` from `p`:
    /// `h P hᵀ` with the row (4.16).
    fn pose_bearing_variance(&self, beacon: Vec2, p: Vec2) -> Real {
        let h = bearing_row(p.x, p.y, beacon);
        match self.method {
            Method::Paper => (h[0] * h[0] + h[1] * h[1]) * WINDOW_PRIOR[0] + WINDOW_PRIOR[2],
            Method::Ekf => {
                let h = nalgebra::Vector3::from(h);
                (h.transpose() * self.ekf.cov * h)[0]
            }
        }
    }

    /// Plans the path (in place after the first plan) through the map: every beacon's current
    /// estimate with `all`, else (a replan) only the estimates that moved more than
    /// `planning.replan_distance` since the path was last planned around them, the others
    /// keeping their planned positions (so that the pieces away from the moved beacons are
    /// copied, not recomputed).
    fn plan(&mut self, cfg: &SnakeConfig, k: &RouteKnowledge, first: bool, all: bool) {
        let mut around = self.planned_pos;
        for (a, (m, p)) in around.iter_mut().zip(self.map_pos.iter().zip(&self.planned_pos)).take(self.n) {
            if all || (*m - *p).length() > cfg.replan_distance {
                *a = *m;
            }
        }
        route_waypoints(&around[..self.n], &k.route, &k.turning, cfg.spline, &mut self.waypoints);
        let lead_in = cfg.estimation.straight_run + LEAD_MARGIN;
        path_pieces(self.start.0, self.start.1, lead_in, &self.waypoints, cfg.spline, cfg.run_out, &mut self.pieces);
        if first {
            if let Ok(c) = Course::new(self.pieces.clone(), false) {
                self.course = c;
            }
        } else if self.course.rebuild(&self.pieces, false).is_err() {
            // A degenerate spline (a cusp): keep the last path.
            return;
        }
        self.planned_pos = around;
        self.replans += 1;
    }

    /// One control period: dead reckoning from the measured wheel speeds, the blips read
    /// during it (`t0` is the period's start), the map and the plan, the virtual ruler.
    #[allow(clippy::too_many_arguments)]
    #[inline(never)] // out of line, so that profiles split the step by part (benches/snake_cost_split.sh)
    pub fn update(
        &mut self,
        cfg: &SnakeConfig,
        k: &RouteKnowledge,
        speeds: WheelSpeeds,
        period: Real,
        t0: Real,
        blips: &[Blip],
        rng: &mut impl Rng,
    ) {
        let (p0, phi0) = self.pose();
        let (d_right, d_left) = (speeds.right * period, speeds.left * period);
        match self.method {
            Method::Paper => {
                let sc = self.sin_cos(self.dr.phi);
                self.dr.advance_with(d_right, d_left, sc);
            }
            Method::Ekf => {
                // A random walk of the displacement errors, growing with the distance: it covers
                // the encoders' scale errors and the wheels' unknown differences (about half a
                // centimetre per metre and wheel), and the pulse quantization.
                let var = |d: Real| ODOMETRY_VARIANCE_PER_METRE * d.abs() + self.pulse_var;
                self.ekf.predict(d_right, d_left, var(d_right), var(d_left), self.half_track);
            }
        }
        self.travelled += 0.5 * (d_right + d_left).abs();
        let (p1, phi1) = self.pose();
        let (scale, bias) = self.calibration;
        let sigma = self.sigma_bearing;
        'blips: for blip in blips {
            let f = ((blip.time - t0) / period).clamp(0.0, 1.0);
            let p = p0 + (p1 - p0) * f;
            let phi = phi0 + (phi1 - phi0) * f;
            let alpha = (blip.bearing - bias) / scale;
            let theta = phi + alpha;
            // The blip is the layout beacon whose predicted direction lies within the gate in
            // standard deviations (of the reading and of the beacon's estimate across the line
            // of sight), if no other beacon lies within the wider ambiguity gate (an ambiguous
            // blip, of two beacons seen along nearly the same line or merged into one reading,
            // teaches nothing and could mislead).
            let u = Vec2::from_angle(theta);
            let gate2 = cfg.estimation.gate * cfg.estimation.gate;
            let ambiguity2 = (cfg.estimation.gate + AMBIGUITY_MARGIN).powi(2);
            let mut best = None::<(usize, Real, Real, Real)>;
            for j in 0..self.n {
                let d = self.map_pos[j] - p;
                let range2 = d.norm_squared();
                if range2 < 1e-12 {
                    continue;
                }
                let range = range2.sqrt();
                let (across, along) = (u.cross(d), u.dot(d));
                let map_var = if cfg.estimation.known_map {
                    0.0
                } else {
                    self.map[j].variance_across(d * (1.0 / range)).unwrap_or(cfg.estimation.prior_std.powi(2)) / range2
                };
                // The reading's and the map's variance (what an update weighs the residual by),
                // and the pose's on top for the gate.
                let var = sigma * sigma + map_var;
                let pose_var = self.pose_bearing_variance(self.map_pos[j], p);
                // A beacon beyond the wider ambiguity gate is no candidate and no rival. The
                // bearing offset is at least its sine, |across| / range, and at least π/2
                // behind: most beacons are rejected so, without the arctangent.
                let bound = ambiguity2 * (var + pose_var);
                if across * across > bound * range2 || (along <= 0.0 && FRAC_PI_2 * FRAC_PI_2 > bound) {
                    continue;
                }
                let off = fast_atan2(across, along);
                let m = off * off / (var + pose_var);
                if m > ambiguity2 {
                    continue;
                }
                if best.is_some() {
                    continue 'blips; // a second candidate: ambiguous
                }
                best = Some((j, m, var, range));
            }
            let Some((j, m, var, range)) = best else { continue };
            if m > gate2 {
                continue;
            }
            let b = self.map_pos[j];
            let learn = !cfg.estimation.known_map && (self.phase == Phase::Mapping || cfg.estimation.refine_map);
            if self.phase == Phase::Navigating {
                match self.method {
                    Method::Paper => {
                        let model = fast_atan2(b.y - p.y, b.x - p.x) - phi;
                        self.window.add_weighted(p.x, p.y, b, wrap_angle(model - alpha), 1.0 / var);
                    }
                    Method::Ekf => {
                        self.ekf.update_bearing(b, alpha, var, cfg.estimation.gate);
                    }
                }
            }
            // Rays from nearly the same place repeat the same quantization error (a slowly
            // moving bearing stays in one reading of the grid): a beacon takes a new ray only
            // once the robot moved far enough for its bearing to change by about a reading.
            let fix = &self.map[j];
            let baseline = (range * self.cell).max(0.02);
            if learn && (fix.rays == 0 || (p - fix.last_from).norm() >= baseline) {
                // The ray is as uncertain as the pose it was taken from, seen from the beacon.
                let sigma_ray = (sigma * sigma + self.pose_bearing_variance(b, p)).sqrt();
                self.map[j].add(p, theta, sigma_ray, range);
                if self.phase == Phase::Mapping
                    && let Some(e) = self.map[j].estimate()
                {
                    self.map_pos[j] = e;
                }
            }
        }
        let t1 = t0 + period;
        if self.method == Method::Paper && t1 - self.window_started >= cfg.estimation.window {
            if self.phase == Phase::Navigating && self.window.count > 0 {
                let z = self.window.solve_regularized(WINDOW_PRIOR);
                let e = self.window.error_at(z, self.dr.x, self.dr.y);
                self.dr.x -= e[0];
                self.dr.y -= e[1];
                self.dr.phi -= e[2];
            }
            self.window = WindowCorrection::new(Vec2::new(self.dr.x, self.dr.y));
            self.window_started = t1;
        }
        if self.phase == Phase::Mapping && self.travelled >= cfg.estimation.straight_run {
            self.finish_mapping(cfg, k);
        } else if self.phase == Phase::Navigating
            && cfg.estimation.refine_map
            && !cfg.estimation.known_map
            && t1 - self.last_replan_check >= REPLAN_EVERY
        {
            self.last_replan_check = t1;
            let mut moved = false;
            for j in 0..self.n {
                if let Some(e) = self.map[j].estimate() {
                    self.map_pos[j] = e;
                    moved |= (e - self.planned_pos[j]).length() > cfg.replan_distance;
                }
            }
            if moved {
                self.plan(cfg, k, false, false);
            }
        }
        self.read_ruler(rng);
    }

    /// The virtual ruler (4.6)–(4.7) on the planned path from the estimated pose.
    #[inline(never)] // out of line, so that profiles split the step by part (benches/snake_cost_split.sh)
    pub fn read_ruler(&mut self, rng: &mut impl Rng) {
        let (p, phi) = self.pose();
        let sin_cos = self.sin_cos(phi);
        self.reading =
            self.ruler.read_cached(&self.course, p, sin_cos, &mut self.ruler_hint, &mut self.ruler_cache, rng);
    }

    /// What the baseline steers on: the virtual ruler's signal while it sees the path, else
    /// the ruler centre's signed distance from the path's nearest point (the virtual ruler
    /// extended; positive when the path is to the left), within [`STEERING_LIMIT`].
    pub fn steering(&self) -> Real {
        if self.reading.detected {
            return self.reading.signal;
        }
        let (p, phi) = self.pose();
        let centre = self.ruler.spec().centre(p, phi.sin_cos());
        (-self.course.nearest_global(centre).lateral).clamp(-STEERING_LIMIT, STEERING_LIMIT)
    }

    /// Ends the straight run: the path is replanned through the beacons' estimates.
    fn finish_mapping(&mut self, cfg: &SnakeConfig, k: &RouteKnowledge) {
        self.phase = Phase::Navigating;
        if cfg.estimation.known_map {
            return;
        }
        for j in 0..self.n {
            if let Some(e) = self.map[j].estimate() {
                self.map_pos[j] = e;
            }
        }
        self.plan(cfg, k, false, true);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The default scenario's computer (six beacons 1.5 m apart on the x axis from x = 2.5;
    /// the robot placed at (0, 0.8) heading along +x), driven straight at 1 m/s for 2.5 m
    /// without a blip: past the straight run, so navigating, and beside beacon 0 (0.8 m to its
    /// right), which it sees alone at −90°, while beacons 2 and 3 lie 5° apart.
    fn navigating_beside_beacon_0() -> (SnakeConfig, RouteKnowledge, OnBoard, Real) {
        let cfg = SnakeConfig::default();
        let drawn = cfg.draw_layout(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0), true).expect("the default layout");
        let f = &drawn.field;
        let room = (cfg.max_beacons(), cfg.max_route_items());
        let k = RouteKnowledge::new(f.route(), &drawn.nominal, &drawn.nominal_cov, f.start(), room);
        let mut ob = OnBoard::new(&cfg, &k, &cfg.locator.nominal());
        let (period, mut t) = (0.01, 0.0);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for _ in 0..250 {
            ob.update(&cfg, &k, WheelSpeeds { right: 1.0, left: 1.0 }, period, t, &[], &mut rng);
            t += period;
        }
        assert_eq!(ob.phase, Phase::Navigating);
        let (p, phi) = ob.pose();
        assert!((p - Vec2::new(2.5, 0.8)).length() < 1e-9 && phi == 0.0, "{p:?} {phi}");
        (cfg, k, ob, t)
    }

    fn rays(ob: &OnBoard) -> Vec<u32> {
        ob.map[..ob.n].iter().map(|m| m.rays).collect()
    }

    /// A blip is the one beacon within the association gate only when no other lies within
    /// the wider ambiguity gate, whichever of them is nearer: a blip of a beacon seen alone
    /// teaches the map that beacon's ray; a blip between or at beacons seen along nearly the
    /// same line, or one towards no beacon, teaches nothing.
    #[test]
    fn only_an_unambiguous_blip_is_associated() {
        let (cfg, k, mut ob, t) = navigating_beside_beacon_0();
        let period = 0.01;
        let blip = |bearing: Real, t: Real| Blip { cell: 0, bearing, time: t + 0.5 * period, beacon: 0 };
        let still = WheelSpeeds { right: 0.0, left: 0.0 };
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let before = rays(&ob);
        let to = |b: Vec2| (b - Vec2::new(2.5, 0.8)).angle();
        let (b1, b2, b3) = (to(k.nominal[1]), to(k.nominal[2]), to(k.nominal[3]));
        assert!((b3 - b2).abs() < 0.1, "beacons 2 and 3 are seen along nearly the same line: {b2} {b3}");
        // At beacon 3 (the nearer in standard deviations; beacons 1 and 2, tested first, lie
        // within the ambiguity gate too), at beacon 2, between them, two fifths of the way
        // from beacon 1 to beacon 2 (both within the association gate, beacon 1 the nearer and
        // the first tested), and at nothing (to the left).
        for bearing in [b3, b2, 0.5 * (b2 + b3), b1 + 0.4 * (b2 - b1), std::f64::consts::FRAC_PI_2] {
            ob.update(&cfg, &k, still, period, t, &[blip(bearing, t)], &mut rng);
            assert_eq!(rays(&ob), before, "a blip at {bearing} rad taught the map");
        }
        // Beacon 0 alone, straight to the right, and beacon 1, 13° from beacon 2's line.
        let mut expected = before.clone();
        for j in [0, 1] {
            ob.update(&cfg, &k, still, period, t, &[blip(to(k.nominal[j]), t)], &mut rng);
            expected[j] += 1;
            assert_eq!(rays(&ob), expected, "the blip of beacon {j} seen alone added its ray");
        }
    }
}
