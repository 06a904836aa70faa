//! The Snake task: one env's reset, step, observation, reward and scoring.

use super::config::{DrawnLayout, SnakeConfig, SnakeObservation};
use super::onboard::{OnBoard, Phase, RouteKnowledge};
use crate::control::RulerLaw;
use crate::field::{Field, Footprint, MAX_BEACONS, segment_crosses_gate};
use crate::math::{Real, Vec2, wrap_angle};
use crate::models::{DRIVE_STATE_NAMES, DriveInput, DriveState, DriveStepper, GROUP, Robots, StepElectrics};
use crate::robots::DiffDriveConfig;
use crate::robots::diff_drive::ENCODER_PARAM_NAMES;
use crate::scene::{Panel, Point, Scene, Shape, Stroke};
use crate::sensors::{EncoderSpec, Encoders, Locator, PeriodMotion, WheelSpeeds};
use crate::tasks::common::{drive_feedback_error, drive_feedback_spec, entry, set_own};
use crate::tasks::{
    ControllerSpec, EndCode, EnvRng, GainEntry, STEP_GROUP, SpaceEntry, StepItem, Task, TaskSpec, Termination,
    Transition,
};
use rand::{Rng, SeedableRng};
use std::f64::consts::PI;
use std::sync::Arc;

/// The motor voltages of an action (entries in [−1, 1] of the battery voltage).
#[inline]
fn voltages(action: &[f32], battery: Real) -> DriveInput {
    DriveInput { voltage_right: action[0] as Real * battery, voltage_left: action[1] as Real * battery }
}

/// How a Snake episode terminates, code `k` for entry `k − 1`.
pub const TERMINATIONS: [Termination; 2] = [
    Termination { name: "finished", doc: "the robot passed the last gate (the finish)" },
    Termination {
        name: "left_field",
        doc: "the axle midpoint left the field (`layout.margin` around the beacons and the start)",
    },
];
const FINISHED: EndCode = EndCode::terminated(1);
const LEFT_FIELD: EndCode = EndCode::terminated(2);

/// Names of the per-episode metrics, in order.
pub const METRIC_NAMES: [&str; 12] = [
    "gates_passed",
    "gates_missed",
    "beacon_contacts",
    "penalty_time",
    "finished",
    "finish_time",
    "result_time",
    "time",
    "distance",
    "energy",
    "mean_position_error",
    "max_position_error",
];

/// One Snake env.
#[derive(Clone, Debug)]
#[repr(C)]
pub struct SnakeEnv {
    // What every period reads first (`repr(C)` keeps the order: a batch of thousands touches
    // few cache lines of each env).
    stepper: Arc<DriveStepper>,
    layout: Arc<Layout>,
    state: DriveState,
    sin_cos: (Real, Real),
    wheel_speeds: WheelSpeeds,
    encoders: Encoders,
    time: Real,
    distance_to_go: Real,
    prev_action: [f32; 2],
    /// The on-board ruler law's gains (the config's until [`Task::set_gains`]).
    law: RulerLaw,
    next_gate: usize,
    touching: u32,
    /// The field's area (m): leaving it terminates.
    area: (Vec2, Vec2),
    // Episode figures.
    gates_passed: u32,
    gates_missed: u32,
    /// Which gates were missed (bit `k`: gate `k`; gates beyond 63 are not marked).
    missed_mask: u64,
    contacts: u32,
    penalty: Real,
    finish_time: Option<Real>,
    travelled: Real,
    energy: Real,
    error_sum: Real,
    error_max: Real,
    steps: u64,
    path_lateral: Real,
    path_heading: Real,
    path_hint: usize,
    onboard: OnBoard,
    locator: Locator,
}

impl SnakeEnv {
    /// Asks the CPU for the lines of this env that every period reads (a hint): its own
    /// fields, the on-board computer's and the locator's leading ones. Issued an env ahead, they
    /// arrive while the env before is stepped; the env is a few kilobytes, so a batch of
    /// thousands outgrows the core's cache and the rest would be read line by line on demand.
    #[inline(always)]
    fn prefetch_hot(&self) {
        let base = self as *const SnakeEnv as *const u8;
        crate::batch::prefetch::bytes(base, std::mem::offset_of!(SnakeEnv, onboard));
        self.onboard.prefetch_hot();
        self.locator.prefetch_hot();
    }

    /// The robot's physical state.
    pub fn drive_state(&self) -> &DriveState {
        &self.state
    }
    /// The field.
    pub fn field(&self) -> &Field {
        &self.layout.drawn.field
    }
    /// The estimated pose `(A, φ)` of the on-board computer.
    pub fn estimated_pose(&self) -> (Vec2, Real) {
        self.onboard.pose()
    }
    /// The on-board map of the beacons (m), in layout order.
    pub fn beacon_estimates(&self) -> &[Vec2] {
        &self.onboard.map_pos[..self.onboard.n]
    }
    /// The planned path.
    pub fn planned_path(&self) -> &crate::courses::Course {
        &self.onboard.course
    }
    /// Whether the start's straight run (the beacon mapping) is over.
    pub fn mapped(&self) -> bool {
        self.onboard.phase == Phase::Navigating
    }
    /// The index of the next gate to pass.
    pub fn next_gate(&self) -> usize {
        self.next_gate
    }
    /// The locator.
    pub fn locator(&self) -> &Locator {
        &self.locator
    }
    /// The on-board virtual ruler's latest reading on the planned path (the long ruler the
    /// baseline steers with).
    pub fn ruler_reading(&self) -> crate::sensors::RulerReading {
        self.onboard.reading
    }
}

/// An env's layout: the field, what the robot knows of it and the distances to go. Shared
/// by every env when the layout is fixed, each env's own (redrawn in place) when it is drawn.
#[derive(Clone, Debug)]
struct Layout {
    drawn: DrawnLayout,
    knowledge: RouteKnowledge,
    /// Distance to go from each gate's middle through the later ones (m).
    rest: Vec<Real>,
}

impl Layout {
    fn new(config: &SnakeConfig, drawn: DrawnLayout) -> Self {
        let f = &drawn.field;
        let room = (config.max_beacons(), config.max_route_items());
        let knowledge = RouteKnowledge::new(f.route(), &drawn.nominal, &drawn.nominal_cov, f.start(), room);
        let mut layout = Layout { knowledge, rest: Vec::with_capacity(room.1), drawn };
        layout.derive();
        layout
    }

    /// A fresh draw of the scenario's layout, in place (a draw that is no field, which the
    /// config's checks make rare, gives the nominal layout).
    fn redraw(&mut self, config: &SnakeConfig, rng: &mut EnvRng) {
        if config.draw_layout_into(rng, false, &mut self.drawn).is_err() {
            config.draw_layout_into(rng, true, &mut self.drawn).expect("checked at load");
        }
        self.derive();
    }

    /// The knowledge and distances to go of the drawn layout.
    fn derive(&mut self) {
        let (d, f) = (&self.drawn, &self.drawn.field);
        self.knowledge.assign(f.route(), &d.nominal, &d.nominal_cov, f.start());
        let k = f.gates().len();
        self.rest.clear();
        self.rest.resize(k, 0.0);
        for i in (0..k.saturating_sub(1)).rev() {
            self.rest[i] = self.rest[i + 1] + (f.gate_middle(i + 1) - f.gate_middle(i)).norm();
        }
    }
}

/// The Snake environment family (see the module documentation for the contract).
#[derive(Clone, Debug)]
pub struct SnakeTask {
    config: SnakeConfig,
    spec: TaskSpec,
    fixed_stepper: Option<Arc<DriveStepper>>,
    fixed_layout: Option<Arc<Layout>>,
    max_beacons: usize,
    /// The robot's nominal half-track (m), what the baseline computes its yaw rate with.
    nominal_half_track: Real,
}

impl SnakeTask {
    /// The task for a scenario.
    pub fn new(config: SnakeConfig) -> Self {
        let max_beacons = config.max_beacons();
        let nominal = config.robot.drive.nominal();
        let fixed_stepper = config
            .robot
            .drive
            .is_fixed()
            .then(|| Arc::new(config.robot.stepper(nominal, config.episode.control_period)));
        let fixed_layout = config.layout_is_fixed().then(|| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
            Arc::new(Layout::new(&config, config.draw_layout(&mut rng, true).expect("checked at load")))
        });
        let mut observation = Vec::new();
        let sensors = matches!(config.observation, SnakeObservation::Sensors | SnakeObservation::Full);
        let navigation = matches!(config.observation, SnakeObservation::Navigation | SnakeObservation::Full);
        let privileged = matches!(config.observation, SnakeObservation::Privileged | SnakeObservation::Full);
        let v = config.robot.encoder.max_speed as f32;
        let speeds = |o: &mut Vec<SpaceEntry>| {
            o.push(entry("wheel_speed_right", "m/s", -v, v, "right wheel centre speed measured by its encoder, (4.2)"));
            o.push(entry("wheel_speed_left", "m/s", -v, v, "left wheel centre speed measured by its encoder, (4.2)"));
        };
        let pi = std::f32::consts::PI;
        if sensors {
            for k in 0..config.locator.slots {
                observation.push(entry(
                    format!("blip{k}_bearing"),
                    "rad",
                    -pi,
                    pi,
                    format!("blip {k} of the last mirror turn, in order from behind on the right: its bearing alpha_S (4.1); 0 when absent"),
                ));
                observation.push(entry(format!("blip{k}_valid"), "", 0.0, 1.0, format!("1 when blip {k} exists")));
            }
        }
        if navigation {
            let h = config.ruler_half_length as f32;
            observation.push(entry(
                "ruler0_signal",
                "m",
                -h,
                h,
                "the virtual ruler's signal (4.6)-(4.7) on the planned path, from the estimated pose; 0 when lost",
            ));
            observation.push(entry(
                "ruler0_detected",
                "",
                0.0,
                1.0,
                "1 when the planned path crosses the virtual ruler",
            ));
        }
        if sensors || navigation {
            speeds(&mut observation);
        }
        if (sensors || navigation) && config.include_currents {
            let c = config.current_range as f32;
            observation.push(entry("measured_current_right", "A", -c, c, "motor 1 (right) current i1, as measured"));
            observation.push(entry("measured_current_left", "A", -c, c, "motor 2 (left) current i2, as measured"));
        }
        if privileged {
            let inf = f32::INFINITY;
            observation.extend([
                entry("x", "m", -inf, inf, "x of the axle midpoint A"),
                entry("y", "m", -inf, inf, "y of the axle midpoint A"),
                entry("cos_heading", "", -1.0, 1.0, "cos psi"),
                entry("sin_heading", "", -1.0, 1.0, "sin psi"),
                entry("speed", "m/s", -inf, inf, "V, forward speed of A"),
                entry("yaw_rate", "rad/s", -inf, inf, "Omega"),
                entry("next_gate_forward", "m", -inf, inf, "the next gate's middle ahead of A, in the robot frame"),
                entry("next_gate_left", "m", -inf, inf, "the next gate's middle to the left of A"),
                entry(
                    "path_lateral",
                    "m",
                    -inf,
                    inf,
                    "the true A's signed distance from the planned path, positive to its left",
                ),
                entry(
                    "path_heading_error",
                    "rad",
                    -pi,
                    pi,
                    "psi minus the planned path's heading at the nearest point",
                ),
            ]);
        }
        if config.include_previous_action {
            observation.push(entry("previous_action_right", "", -1.0, 1.0, "the previous action's right motor entry"));
            observation.push(entry("previous_action_left", "", -1.0, 1.0, "the previous action's left motor entry"));
        }
        let action = vec![
            entry(
                "voltage_right",
                "",
                -1.0,
                1.0,
                "motor 1 (right wheel) voltage U1 as a fraction of the battery voltage",
            ),
            entry(
                "voltage_left",
                "",
                -1.0,
                1.0,
                "motor 2 (left wheel) voltage U2 as a fraction of the battery voltage",
            ),
        ];
        let mut state_names: Vec<String> = DRIVE_STATE_NAMES.iter().map(|s| s.to_string()).collect();
        state_names.extend(["estimated_x", "estimated_y", "estimated_heading"].map(String::from));
        let mut param_names: Vec<String> = DiffDriveConfig::drive_param_names().collect();
        param_names.extend(ENCODER_PARAM_NAMES.map(String::from));
        param_names.extend(
            ["locator_scale", "locator_bias", "locator_noise_std", "beacon_count", "beacon_radius"].map(String::from),
        );
        for k in 0..max_beacons {
            param_names.push(format!("beacon{k}_x"));
            param_names.push(format!("beacon{k}_y"));
        }
        let spec = TaskSpec {
            observation,
            action,
            action_kind: crate::tasks::ActionKind::Continuous,
            state_names,
            param_names,
            metric_names: METRIC_NAMES.iter().map(|s| s.to_string()).collect(),
            terminations: &TERMINATIONS,
            max_episode_steps: config.episode.max_steps(),
            control_period: config.episode.control_period,
            controller: ControllerSpec {
                name: "snake_pipeline",
                doc: "The navigation pipeline of section 4: locator, dead reckoning (4.13) with beacon fixes, \
                      the Hermite spline (4.3)-(4.5) through the estimated beacons, the virtual ruler \
                      (4.6)-(4.7) h_B ahead of A, and the corrected ruler law (4.8)-(4.9) on its signal.",
                gains: {
                    let mut g = config.law.gain_entries();
                    g.push(GainEntry {
                        name: "ruler_distance",
                        unit: "m",
                        default: config.ruler_distance,
                        low: 1e-3,
                        high: 10.0,
                        search: (0.02, 0.6),
                        doc: "h_B of (4.6): the virtual ruler's distance ahead of A",
                    });
                    g
                },
            },
            feedback: Some(drive_feedback_spec(
                config.robot.drive.reduced,
                "about steady straight motion (2.36) at `speed` along the planned path: x, y and heading \
                 in the frame of the path's point nearest the true A (the along-path error is 0, y the \
                 signed distance, positive to the left, heading the heading error); default speed the \
                 steady speed under the env's ruler-law base voltage",
            )),
        };
        let nominal_half_track = nominal.half_track;
        SnakeTask { config, spec, fixed_stepper, fixed_layout, max_beacons, nominal_half_track }
    }

    /// The scenario.
    pub fn config(&self) -> &SnakeConfig {
        &self.config
    }

    /// The baseline: the corrected ruler law (4.8)–(4.9) on the virtual ruler's signal and the
    /// encoders' yaw rate; when the ruler lost the path, on the ruler centre's signed distance
    /// from it (the virtual ruler extended: a virtual path is never really out of sight).
    pub fn ruler_law_action(&self, env: &SnakeEnv) -> [f32; 2] {
        let p = env.stepper.params();
        let delta = env.onboard.steering();
        let (_, yaw_rate) = env.wheel_speeds.speed_and_yaw_rate(self.nominal_half_track);
        let u = env.law.voltages(delta, yaw_rate).saturated(p.battery_voltage);
        let b = p.battery_voltage;
        [(u.voltage_right / b) as f32, (u.voltage_left / b) as f32]
    }

    #[inline(never)] // out of line, so that profiles split the step by part (benches/snake_cost_split.sh)
    fn write_obs(&self, env: &SnakeEnv, obs: &mut [f32]) {
        let c = &self.config;
        let sensors = matches!(c.observation, SnakeObservation::Sensors | SnakeObservation::Full);
        let navigation = matches!(c.observation, SnakeObservation::Navigation | SnakeObservation::Full);
        let privileged = matches!(c.observation, SnakeObservation::Privileged | SnakeObservation::Full);
        let mut i = 0;
        if sensors {
            // Each slot: the bearing (already f32) and 1, or 0 and 0 when the turn saw fewer.
            let (slots, bearings) = (c.locator.slots, env.locator.last_turn_bearings());
            let seen = bearings.len().min(slots);
            for (pair, &b) in obs[..2 * seen].chunks_exact_mut(2).zip(bearings) {
                pair[0] = b;
                pair[1] = 1.0;
            }
            obs[2 * seen..2 * slots].fill(0.0);
            i = 2 * slots;
        }
        let mut put = |v: Real| {
            obs[i] = v as f32;
            i += 1;
        };
        let s = &env.state;
        if navigation {
            let r = env.onboard.reading;
            put(r.signal);
            put(if r.detected { 1.0 } else { 0.0 });
        }
        if sensors || navigation {
            put(env.wheel_speeds.right);
            put(env.wheel_speeds.left);
            if c.include_currents {
                put(s.current_right.clamp(-c.current_range, c.current_range));
                put(s.current_left.clamp(-c.current_range, c.current_range));
            }
        }
        if privileged {
            let (sn, cs) = env.sin_cos;
            let g = if env.next_gate < env.layout.drawn.field.gates().len() {
                env.layout.drawn.field.gate_middle(env.next_gate) - Vec2::new(s.x, s.y)
            } else {
                Vec2::ZERO
            };
            for v in [
                s.x,
                s.y,
                cs,
                sn,
                s.speed,
                s.yaw_rate,
                cs * g.x + sn * g.y,
                -sn * g.x + cs * g.y,
                env.path_lateral,
                env.path_heading,
            ] {
                put(v);
            }
        }
        if c.include_previous_action {
            put(env.prev_action[0] as Real);
            put(env.prev_action[1] as Real);
        }
    }

    /// The step after the drive's integration from `(s0, sc0)`: encoders, locator, on-board
    /// computer, scoring, reward and observation.
    fn after_drive(
        &self,
        env: &mut SnakeEnv,
        rng: &mut EnvRng,
        action: &[f32],
        obs: &mut [f32],
        (s0, sc0): (DriveState, (Real, Real)),
        electrics: StepElectrics,
    ) -> Transition {
        let c = &self.config;
        let period = c.episode.control_period;
        let s1 = env.state;
        env.wheel_speeds = env.encoders.read(s1.wheel_angle_right, s1.wheel_angle_left);
        let motion = PeriodMotion::with_sin_cos(
            (s0.x, s0.y, s0.heading, s0.speed, s0.yaw_rate),
            (s1.x, s1.y, s1.heading, s1.speed, s1.yaw_rate),
            sc0,
            env.sin_cos,
            period,
        );
        env.locator.sweep(&motion, env.time, env.layout.drawn.field.beacons(), rng);
        env.onboard.update(c, &env.layout.knowledge, env.wheel_speeds, period, env.time, env.locator.fresh(), rng);
        env.time += period;
        env.steps += 1;
        env.energy += electrics.energy;
        env.prev_action = [action[0], action[1]];

        // Scoring, on the ground truth.
        let (a0, a1) = (Vec2::new(s0.x, s0.y), Vec2::new(s1.x, s1.y));
        env.travelled += (a1 - a0).length();
        let gates = env.layout.drawn.field.gates();
        let beacons = env.layout.drawn.field.beacons();
        let mut passed_now = 0;
        let mut penalty_now = 0.0;
        if let Some(k) = (env.next_gate..gates.len())
            .find(|&k| segment_crosses_gate(a0, a1, beacons[gates[k].left].position, beacons[gates[k].right].position))
        {
            let missed = (k - env.next_gate) as u32;
            env.gates_missed += missed;
            for g in env.next_gate..k.min(64) {
                env.missed_mask |= 1 << g;
            }
            penalty_now += missed as Real * c.missed_gate_penalty;
            env.gates_passed += 1;
            passed_now = 1;
            env.next_gate = k + 1;
        }
        let mut touching = 0u32;
        let reach = c.footprint.reach();
        for (j, b) in beacons.iter().enumerate() {
            if Footprint::may_touch(reach, a1, b.position, b.radius)
                && c.footprint.touches(a1, env.sin_cos, b.position, b.radius)
            {
                touching |= 1 << j;
            }
        }
        let new_contacts = (touching & !env.touching).count_ones();
        env.touching = touching;
        env.contacts += new_contacts;
        penalty_now += new_contacts as Real * c.contact_penalty;
        env.penalty += penalty_now;
        let finished_now = env.next_gate == gates.len() && env.finish_time.is_none();
        if finished_now {
            env.finish_time = Some(env.time);
        }
        let to_go = Self::distance_to_go(env, a1);
        let progress = env.distance_to_go - to_go;
        env.distance_to_go = to_go;
        let (ep, _) = env.onboard.pose();
        let err = (ep - a1).length();
        env.error_sum += err;
        env.error_max = env.error_max.max(err);
        self.update_path_errors(env);

        let w = &c.reward;
        let reward = w.progress * progress + w.gate * passed_now as Real + if finished_now { w.finish } else { 0.0 }
            - w.penalty * penalty_now
            - w.time * period
            - w.energy * electrics.energy;
        let (lo, hi) = env.area;
        let end = if finished_now {
            FINISHED
        } else if a1.x < lo.x || a1.y < lo.y || a1.x > hi.x || a1.y > hi.y {
            LEFT_FIELD
        } else {
            EndCode::RUNNING
        };
        self.write_obs(env, obs);
        Transition { reward: reward as f32, end }
    }

    fn needs_path_errors(&self) -> bool {
        matches!(self.config.observation, SnakeObservation::Privileged | SnakeObservation::Full)
    }

    fn update_path_errors(&self, env: &mut SnakeEnv) {
        if self.needs_path_errors() {
            let n = env.onboard.course.nearest(Vec2::new(env.state.x, env.state.y), &mut env.path_hint);
            env.path_lateral = n.lateral;
            env.path_heading = wrap_angle(env.state.heading - n.heading);
        }
    }

    fn distance_to_go(env: &SnakeEnv, a: Vec2) -> Real {
        if env.next_gate >= env.layout.drawn.field.gates().len() {
            0.0
        } else {
            (env.layout.drawn.field.gate_middle(env.next_gate) - a).length() + env.layout.rest[env.next_gate]
        }
    }
}

impl crate::registry::Environment for SnakeTask {
    type Config = SnakeConfig;

    fn from_config(config: SnakeConfig) -> Self {
        SnakeTask::new(config)
    }
}

impl Task for SnakeTask {
    type Env = SnakeEnv;

    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn env_heap_bytes(&self) -> usize {
        let stepper = if self.fixed_stepper.is_some() { 0 } else { std::mem::size_of::<DriveStepper>() + 16 };
        // The on-board map and tracks, and the planned course (its pieces twice, for rebuilds).
        let pieces = 2 * self.max_beacons + 4;
        let course = 2 * pieces * crate::courses::Course::BYTES_PER_PIECE + 1024;
        let layout = if self.fixed_layout.is_some() { 0 } else { 4096 };
        stepper + 2 * MAX_BEACONS * 96 + course + layout
    }

    fn make_env(&self) -> SnakeEnv {
        let c = &self.config;
        let nominal = c.robot.drive.nominal();
        let stepper =
            self.fixed_stepper.clone().unwrap_or_else(|| Arc::new(c.robot.stepper(nominal, c.episode.control_period)));
        let layout = self.fixed_layout.clone().unwrap_or_else(|| {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
            Arc::new(Layout::new(c, c.draw_layout(&mut rng, true).expect("checked at load")))
        });
        let locator = c.locator.nominal();
        SnakeEnv {
            stepper,
            state: DriveState::default(),
            sin_cos: (0.0, 1.0),
            encoders: Encoders::new(EncoderSpec::default(), nominal.wheel_radius, c.episode.control_period, 0.0, 0.0),
            wheel_speeds: WheelSpeeds::default(),
            locator: Locator::new(locator, c.episode.control_period, 0.0),
            onboard: OnBoard::new(c, &layout.knowledge, &locator),
            area: layout.drawn.field.area(c.margin),
            layout,
            next_gate: 0,
            prev_action: [0.0; 2],
            law: self.config.law,
            time: 0.0,
            distance_to_go: 0.0,
            touching: 0,
            gates_passed: 0,
            gates_missed: 0,
            missed_mask: 0,
            contacts: 0,
            penalty: 0.0,
            finish_time: None,
            travelled: 0.0,
            energy: 0.0,
            error_sum: 0.0,
            error_max: 0.0,
            steps: 0,
            path_lateral: 0.0,
            path_heading: 0.0,
            path_hint: 0,
        }
    }

    fn reset(&self, env: &mut SnakeEnv, rng: &mut EnvRng, obs: &mut [f32]) {
        let c = &self.config;
        // Draw order is part of the determinism contract: drive, encoder, locator, layout, start.
        match &self.fixed_stepper {
            Some(shared) => {
                if !Arc::ptr_eq(&env.stepper, shared) {
                    env.stepper = shared.clone();
                }
            }
            None => set_own(&mut env.stepper, c.robot.stepper(c.robot.drive.sample(rng), c.episode.control_period)),
        }
        let encoder = c.robot.encoder.sample(rng);
        let locator = c.locator.sample(rng);
        let phase = rng.random::<Real>() * 2.0 * PI - PI;
        match &self.fixed_layout {
            Some(l) => {
                if !Arc::ptr_eq(&env.layout, l) {
                    env.layout = l.clone();
                }
            }
            None => match Arc::get_mut(&mut env.layout) {
                Some(own) => own.redraw(c, rng),
                None => {
                    let mut own = (*env.layout).clone();
                    own.redraw(c, rng);
                    env.layout = Arc::new(own);
                }
            },
        }
        let (x, y, heading) = (c.start[0].sample(rng), c.start[1].sample(rng), c.start[2].sample(rng));
        env.area = env.layout.drawn.field.area(c.margin);
        let n = env.layout.drawn.field.beacons().len();
        env.state = DriveState { x, y, heading, ..Default::default() };
        env.sin_cos = heading.sin_cos();
        let p = env.stepper.params();
        env.encoders = Encoders::new(encoder, p.wheel_radius, c.episode.control_period, 0.0, 0.0);
        env.wheel_speeds = WheelSpeeds { right: encoder.bias_right, left: encoder.bias_left };
        env.locator = Locator::new(locator, c.episode.control_period, phase);
        let mut true_positions = [Vec2::ZERO; MAX_BEACONS];
        for (t, b) in true_positions.iter_mut().zip(env.layout.drawn.field.beacons()) {
            *t = b.position;
        }
        // The robot is placed at its start: the on-board estimate starts from the true pose.
        env.onboard.reset(c, &env.layout.knowledge, &true_positions[..n], (Vec2::new(x, y), heading));
        env.onboard.read_ruler(rng);
        env.next_gate = 0;
        env.prev_action = [0.0; 2];
        env.time = 0.0;
        env.distance_to_go = Self::distance_to_go(env, Vec2::new(x, y));
        env.touching = 0;
        env.gates_passed = 0;
        env.gates_missed = 0;
        env.missed_mask = 0;
        env.contacts = 0;
        env.penalty = 0.0;
        env.finish_time = None;
        env.travelled = 0.0;
        env.energy = 0.0;
        env.error_sum = 0.0;
        env.error_max = 0.0;
        env.steps = 0;
        env.path_hint = 0;
        self.update_path_errors(env);
        self.write_obs(env, obs);
    }

    fn step(&self, env: &mut SnakeEnv, rng: &mut EnvRng, action: &[f32], obs: &mut [f32]) -> Transition {
        let u = voltages(action, env.stepper.params().battery_voltage);
        let (s0, sc0) = (env.state, env.sin_cos);
        let electrics = env.stepper.step(&mut env.state, &mut env.sin_cos, u);
        self.after_drive(env, rng, action, obs, (s0, sc0), electrics)
    }

    /// With the drive parameters shared (the default), the group's eight robots are
    /// integrated together on SIMD lanes (bit-identical to eight [`step`](Task::step)s' drive),
    /// then each env senses, estimates and scores alone.
    fn step_group(&self, items: &mut [StepItem<'_, SnakeEnv>; STEP_GROUP], out: &mut [Transition; STEP_GROUP]) {
        let shared = match &self.fixed_stepper {
            Some(shared) if items.iter().all(|it| Arc::ptr_eq(&it.env.stepper, shared)) => &**shared,
            _ => {
                for (it, o) in items.iter_mut().zip(out) {
                    *o = self.step(it.env, it.rng, it.action, it.obs);
                }
                return;
            }
        };
        // What a locator blip reads beside the env (its generator for the noise, the map for
        // the association) lies apart from it on the heap: asked for now, it arrives while the
        // group's drive integrates.
        for it in items.iter() {
            crate::batch::prefetch::lines_of(&*it.rng);
            it.env.onboard.prefetch_map();
        }
        let battery = shared.params().battery_voltage;
        let u: [DriveInput; GROUP] = std::array::from_fn(|i| voltages(items[i].action, battery));
        let before: [(DriveState, (Real, Real)); GROUP] =
            std::array::from_fn(|i| (items[i].env.state, items[i].env.sin_cos));
        let mut electrics = [StepElectrics::default(); GROUP];
        {
            let mut envs = items.iter_mut();
            let mut robots: Robots<'_> = std::array::from_fn(|_| {
                let env = &mut *envs.next().expect("a full group").env;
                (&mut env.state, &mut env.sin_cos)
            });
            shared.step_group(&mut robots, &u, &mut electrics);
        }
        items[0].env.prefetch_hot();
        for (i, ((o, e), b)) in out.iter_mut().zip(electrics).zip(before).enumerate() {
            if let Some(next) = items.get(i + 1) {
                next.env.prefetch_hot();
            }
            let it = &mut items[i];
            *o = self.after_drive(it.env, it.rng, it.action, it.obs, b, e);
        }
    }

    fn state(&self, env: &SnakeEnv, out: &mut [Real]) {
        let d = env.state.to_array();
        out[..d.len()].copy_from_slice(&d);
        let (p, phi) = env.onboard.pose();
        out[d.len()..d.len() + 3].copy_from_slice(&[p.x, p.y, phi]);
    }

    fn params(&self, env: &SnakeEnv, out: &mut [Real]) {
        let mut i = DiffDriveConfig::write_drive_params(env.stepper.params(), out);
        i += DiffDriveConfig::write_encoder_params(env.encoders.spec(), &mut out[i..]);
        let l = env.locator.spec();
        let beacons = env.layout.drawn.field.beacons();
        let radius = beacons.first().map_or(0.0, |b| b.radius);
        out[i..i + 5].copy_from_slice(&[l.scale, l.bias, l.noise_std, beacons.len() as Real, radius]);
        i += 5;
        for k in 0..self.max_beacons {
            let p = beacons.get(k).map_or(Vec2::ZERO, |b| b.position);
            out[i] = p.x;
            out[i + 1] = p.y;
            i += 2;
        }
    }

    fn metrics(&self, env: &SnakeEnv, out: &mut [Real]) {
        let finish = env.finish_time.unwrap_or(env.time);
        let mean_error = if env.steps > 0 { env.error_sum / env.steps as Real } else { 0.0 };
        out.copy_from_slice(&[
            env.gates_passed as Real,
            env.gates_missed as Real,
            env.contacts as Real,
            env.penalty,
            if env.finish_time.is_some() { 1.0 } else { 0.0 },
            finish,
            finish + env.penalty,
            env.time,
            env.travelled,
            env.energy,
            mean_error,
            env.error_max,
        ]);
    }

    fn baseline_action(&self, env: &SnakeEnv, action: &mut [f32]) {
        action.copy_from_slice(&self.ruler_law_action(env));
    }

    fn gains(&self, env: &SnakeEnv, out: &mut [Real]) {
        env.law.write_gains(out);
        out[3] = env.onboard.ruler_distance();
    }

    fn set_gains(&self, env: &mut SnakeEnv, gains: &[Real]) {
        env.law = RulerLaw::from_gains(gains);
        env.onboard.set_ruler_distance(gains[3]);
    }

    /// About straight motion along the planned path's point nearest the true A (an oracle);
    /// `speed` defaults to the steady speed under the ruler law's base voltage.
    fn feedback_error(&self, env: &SnakeEnv, speed: Option<Real>, out: &mut crate::tasks::FeedbackPoint) {
        let p = env.stepper.params();
        let v = speed.unwrap_or_else(|| p.straight_speed(env.law.base_voltage));
        drive_feedback_error(p, &env.state, env.path_lateral, env.path_heading, v, out);
    }

    /// The field (beacons on, off or touched; gates passed, next or missed), the planned path,
    /// the true robot and the estimated one, the locator's rays of the last turn.
    fn equilibria(&self) -> &'static [&'static str] {
        &["straight"]
    }

    /// The drive model (2.19)/(2.25) about the current state (the last action's voltages held)
    /// or steady straight motion at a speed (2.36); outputs the encoders' wheel speeds (the
    /// locator's bearings and the virtual ruler are the on-board computer's, not functions of
    /// the state alone).
    fn linear_model(
        &self,
        env: &SnakeEnv,
        about: &crate::tasks::OperatingPoint,
    ) -> Result<crate::tasks::LinearModel, String> {
        use crate::tasks::OperatingPoint;
        use crate::tasks::common::drive_linear_model;
        let p = env.stepper.params();
        Ok(match *about {
            OperatingPoint::Current => {
                let u0 = DriveInput {
                    voltage_right: env.prev_action[0] as Real * p.battery_voltage,
                    voltage_left: env.prev_action[1] as Real * p.battery_voltage,
                };
                drive_linear_model(p, &env.state, &u0, &[], "current")
            }
            OperatingPoint::Equilibrium { speed, .. } => {
                let (s0, u0) = crate::analysis::straight_motion(p, speed);
                drive_linear_model(p, &s0, &u0, &[], "straight")
            }
        })
    }

    fn scene(&self, env: &SnakeEnv) -> Scene {
        let (lo, hi) = env.area;
        let mut panel = Panel::framing([lo.x, lo.y], [hi.x, hi.y], 0.0);
        let f = &env.layout.drawn.field;
        let course = &env.onboard.course;
        let k = 300;
        let path: Vec<Point> = (0..k)
            .map(|i| {
                let p = course.point_at(course.length() * i as Real / (k - 1) as Real);
                [p.x, p.y]
            })
            .collect();
        panel.shapes.push(Shape::Polyline {
            points: path,
            closed: false,
            stroke: Stroke::new([120, 150, 200], 0.015, 1.0),
        });
        for (i, g) in f.gates().iter().enumerate() {
            let (a, b) = (f.beacons()[g.left].position, f.beacons()[g.right].position);
            let missed = i < 64 && env.missed_mask & (1 << i) != 0;
            let color = if missed {
                [220, 30, 30]
            } else if i < env.next_gate {
                [60, 170, 80]
            } else if i == env.next_gate {
                [230, 170, 30]
            } else {
                [190, 190, 190]
            };
            panel.shapes.push(Shape::segment([a.x, a.y], [b.x, b.y], Stroke::new(color, 0.01, 1.0)));
        }
        for (j, b) in f.beacons().iter().enumerate() {
            let touched = env.touching & (1 << j) != 0;
            let fill = if touched {
                [220, 30, 30]
            } else if b.on {
                [250, 200, 40]
            } else {
                [120, 120, 120]
            };
            panel.shapes.push(Shape::Circle {
                centre: [b.position.x, b.position.y],
                radius: b.radius,
                fill: Some(fill),
                stroke: Some(Stroke::new([40, 40, 40], 0.005, 1.0)),
            });
            // A beacon is a few centimetres across: a marker keeps it visible at any scale.
            panel.shapes.push(Shape::Marker { at: [b.position.x, b.position.y], radius_px: 4.0, color: fill });
        }
        for e in env.beacon_estimates() {
            panel.shapes.push(Shape::Marker { at: [e.x, e.y], radius_px: 1.5, color: [40, 90, 200] });
        }
        let s = &env.state;
        let fp = self.config.footprint.corners();
        let body = |pose: [Real; 3], fill: [u8; 3]| Shape::Body {
            pose,
            shapes: vec![Shape::Polygon {
                points: fp.to_vec(),
                fill: Some(fill),
                stroke: Some(Stroke::new([20, 40, 80], 0.0, 1.0)),
            }],
        };
        let (ep, ephi) = env.onboard.pose();
        panel.shapes.push(body([ep.x, ep.y, ephi], [190, 210, 240]));
        panel.shapes.push(body([s.x, s.y, s.heading], [70, 130, 200]));
        for b in env.locator.last_turn() {
            let ang = s.heading + b.bearing;
            let end = Vec2::new(s.x, s.y) + Vec2::from_angle(ang) * 1.0;
            panel.shapes.push(Shape::segment([s.x, s.y], [end.x, end.y], Stroke::new([230, 120, 20], 0.004, 1.0)));
        }
        let text = format!(
            "gates {}/{}  missed {}  contacts {}  penalty {:.0} s  t {:.1} s",
            env.gates_passed,
            f.gates().len(),
            env.gates_missed,
            env.contacts,
            env.penalty,
            env.time
        );
        panel.shapes.push(Shape::Text {
            at: [lo.x + 0.05 * (hi.x - lo.x), hi.y],
            text,
            size_px: 12.0,
            color: [20, 20, 20],
        });
        Scene { panels: vec![panel] }
    }
}
