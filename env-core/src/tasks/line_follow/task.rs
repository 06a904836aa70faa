//! The LineFollow task: one env's reset, step, observation and reward.

use super::config::{CourseConfig, LineFollowConfig, ObservationMode};
use crate::control::RulerLaw;
use crate::courses::lanes::{GroupAnswer, GroupProbe, LANES};
use crate::courses::{Course, RandomCourseScratch};
use crate::math::{Real, Vec2, wrap_angle};
use crate::models::{
    DRIVE_STATE_NAMES, DriveInput, DriveParams, DriveState, DriveStepper, GROUP, GroupPoses, Robots, StepElectrics,
};
use crate::robots::DiffDriveConfig;
use crate::robots::diff_drive::ENCODER_PARAM_NAMES;
use crate::scene::{Panel, Point, Scene, Shape, Stroke};
use crate::sensors::{EncoderSpec, Encoders, Ruler, RulerReading, RulerSpec, WheelSpeeds};
use crate::simd::SimdLevel;
use crate::tasks::common::{drive_feedback_error, drive_feedback_spec, entry, set_own};
use crate::tasks::{ControllerSpec, EndCode, EnvRng, STEP_GROUP, StepItem, Task, TaskSpec, Termination, Transition};
use std::sync::Arc;

/// Names of the per-episode metrics, in order.
pub const METRIC_NAMES: [&str; 6] =
    ["distance", "mean_abs_deviation", "max_abs_deviation", "energy", "time", "line_lost_steps"];

/// How a LineFollow episode terminates, code `k` for entry `k − 1` (the truncation by the
/// time limit is the batch's).
pub const TERMINATIONS: [Termination; 2] = [
    Termination { name: "line_lost", doc: "no ruler sees the line (with `task.terminate_on_line_lost`)" },
    Termination { name: "course_completed", doc: "on an open course, ruler 0 reached the end of the line" },
];
const LINE_LOST: EndCode = EndCode::terminated(1);
const COURSE_COMPLETED: EndCode = EndCode::terminated(2);

/// One LineFollow env.
///
/// Laid out (`repr(C)`) with what every step reads first and the rulers last, the first
/// ruler's spec, reading and hint together, so that a step of the usual one-ruler scenario
/// touches few cache lines: a batch of thousands of envs streams through them every step.
#[derive(Clone, Debug)]
#[repr(C)]
pub struct LineFollowEnv {
    /// Shared by every env when the drive parameters are fixed (so that a batch of thousands
    /// keeps one copy of the integrator's coefficients in cache), own when they are drawn.
    stepper: Arc<DriveStepper>,
    course: Arc<Course>,
    state: DriveState,
    sin_cos: (Real, Real),
    nearest_hint: usize,
    course_s: Real,
    lateral: Real,
    course_heading: Real,
    curvature: Real,
    encoders: Encoders,
    wheel_speeds: WheelSpeeds,
    prev_action: [f32; 2],
    /// The on-board ruler law's gains (the config's until [`Task::set_gains`]).
    law: RulerLaw,
    // Episode metrics.
    distance: Real,
    abs_deviation_sum: Real,
    max_abs_deviation: Real,
    energy: Real,
    steps: u64,
    line_lost_steps: u64,
    rulers: RulerSlots,
    /// The working memory of random course draws (random courses only).
    course_scratch: Option<Box<RandomCourseScratch>>,
}

/// One ruler of an env: its spec as drawn at reset, its latest reading and its course hint.
#[derive(Clone, Copy, Debug, Default)]
struct RulerSlot {
    ruler: Ruler,
    reading: RulerReading,
    hint: usize,
}

/// An env's rulers: the first inline (every scenario has it, and most only it), the others
/// (up to [`MAX_RULERS`](super::config::MAX_RULERS) in all) out of line, so that the env stays small in the cache.
#[derive(Clone, Debug)]
struct RulerSlots {
    first: RulerSlot,
    rest: Box<[RulerSlot]>,
}

impl RulerSlots {
    /// Slots for `rulers` (at least one; no allocation for one).
    fn new(mut rulers: impl Iterator<Item = Ruler>) -> Self {
        let slot = |ruler| RulerSlot { ruler, ..Default::default() };
        let first = slot(rulers.next().expect("at least one ruler"));
        RulerSlots { first, rest: rulers.map(slot).collect() }
    }

    fn iter(&self) -> impl Iterator<Item = &RulerSlot> {
        std::iter::once(&self.first).chain(self.rest.iter())
    }

    fn iter_mut(&mut self) -> impl Iterator<Item = &mut RulerSlot> {
        std::iter::once(&mut self.first).chain(self.rest.iter_mut())
    }
}

impl LineFollowEnv {
    /// The robot's physical state.
    pub fn drive_state(&self) -> &DriveState {
        &self.state
    }
    /// The drive parameters in use.
    pub fn drive_params(&self) -> &DriveParams {
        self.stepper.params()
    }
    /// The painted line of this env.
    pub fn course(&self) -> &Course {
        &self.course
    }
    /// The rulers of this env (as drawn at reset).
    pub fn rulers(&self) -> impl Iterator<Item = &RulerSpec> {
        self.rulers.iter().map(|r| r.ruler.spec())
    }
    /// The latest ruler readings, one per ruler.
    pub fn readings(&self) -> impl Iterator<Item = &RulerReading> {
        self.rulers.iter().map(|r| &r.reading)
    }
    /// Signed lateral deviation of A from the line (m, positive when A is left of the line).
    pub fn lateral_deviation(&self) -> Real {
        self.lateral
    }
    /// The latest measured wheel speeds.
    pub fn wheel_speeds(&self) -> WheelSpeeds {
        self.wheel_speeds
    }
}

/// The LineFollow environment family (see the module documentation for the contract).
#[derive(Clone, Debug)]
pub struct LineFollowTask {
    config: LineFollowConfig,
    spec: TaskSpec,
    /// Built once when the drive parameters are fixed, and shared by every env.
    fixed_stepper: Option<Arc<DriveStepper>>,
    /// The first ruler's `(h, half-length)` when every env has the same (a fresh env's rulers
    /// are the nominal ones, so this holds before the first reset too).
    fixed_ruler: Option<(Real, Real)>,
    n_rulers: usize,
}

impl LineFollowTask {
    /// The task for a scenario.
    pub fn new(config: LineFollowConfig) -> Self {
        let n_rulers = config.rulers.len();
        let nominal = config.robot.drive.nominal();
        let fixed_stepper = config.robot.drive.is_fixed().then(|| Arc::new(config.stepper(nominal)));
        let mut observation = Vec::new();
        let sensors = matches!(config.observation, ObservationMode::Sensors | ObservationMode::Full);
        let privileged = matches!(config.observation, ObservationMode::Privileged | ObservationMode::Full);
        if sensors {
            for (k, rc) in config.rulers.iter().enumerate() {
                let h = rc.half_length as f32;
                observation.push(entry(format!("ruler{k}_signal"), "m", -h, h,
                    format!("ruler {k}: signed distance from its centre to the line, positive when the line is to the left; 0 when lost")));
                observation.push(entry(
                    format!("ruler{k}_detected"),
                    "",
                    0.0,
                    1.0,
                    format!("ruler {k}: 1 when the line crosses it, else 0"),
                ));
            }
            let v = config.robot.encoder.max_speed as f32;
            observation.push(entry(
                "wheel_speed_right",
                "m/s",
                -v,
                v,
                "right wheel centre speed measured by its encoder, (4.2)",
            ));
            observation.push(entry(
                "wheel_speed_left",
                "m/s",
                -v,
                v,
                "left wheel centre speed measured by its encoder, (4.2)",
            ));
            if config.include_currents {
                let c = config.current_range as f32;
                observation.push(entry(
                    "measured_current_right",
                    "A",
                    -c,
                    c,
                    "motor 1 (right) current i1, as measured",
                ));
                observation.push(entry("measured_current_left", "A", -c, c, "motor 2 (left) current i2, as measured"));
            }
        }
        if privileged {
            let inf = f32::INFINITY;
            let pi = std::f32::consts::PI;
            observation.extend([
                entry("x", "m", -inf, inf, "x of the axle midpoint A"),
                entry("y", "m", -inf, inf, "y of the axle midpoint A"),
                entry("cos_heading", "", -1.0, 1.0, "cos psi"),
                entry("sin_heading", "", -1.0, 1.0, "sin psi"),
                entry("speed", "m/s", -inf, inf, "V, forward speed of A"),
                entry("yaw_rate", "rad/s", -inf, inf, "Omega = psi_dot"),
                entry("current_right", "A", -inf, inf, "i1, motor 1 (right wheel)"),
                entry("current_left", "A", -inf, inf, "i2, motor 2 (left wheel)"),
                entry(
                    "lateral_deviation",
                    "m",
                    -inf,
                    inf,
                    "signed distance of A from the nearest point of the line, positive to the left",
                ),
                entry("heading_error", "rad", -pi, pi, "psi minus the line's heading at the nearest point, wrapped"),
                entry("curvature", "1/m", -inf, inf, "signed curvature of the line at the nearest point"),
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
        let mut param_names: Vec<String> = DiffDriveConfig::drive_param_names().collect();
        for k in 0..n_rulers {
            for f in ["distance", "noise_std", "scale", "bias"] {
                param_names.push(format!("ruler{k}_{f}"));
            }
        }
        param_names.extend(ENCODER_PARAM_NAMES.map(String::from));
        let max_episode_steps = config.episode.max_steps();
        let spec = TaskSpec {
            observation,
            action,
            action_kind: crate::tasks::ActionKind::Continuous,
            state_names: DRIVE_STATE_NAMES.iter().map(|s| s.to_string()).collect(),
            param_names,
            metric_names: METRIC_NAMES.iter().map(|s| s.to_string()).collect(),
            terminations: &TERMINATIONS,
            max_episode_steps,
            control_period: config.episode.control_period,
            controller: ControllerSpec {
                name: "ruler_law",
                doc: "The corrected ruler law (4.8)-(4.9) on ruler 0's signal and the encoders' yaw rate; \
                      on line loss it steers at full deflection toward the side the line was last seen.",
                gains: config.baseline.gain_entries(),
            },
            feedback: Some(drive_feedback_spec(
                config.robot.drive.reduced,
                "about steady straight motion (2.36) at `speed` along the line: x, y and heading in the \
                 frame of the line's nearest point (the along-line error is 0, y the lateral deviation, \
                 positive to the left, heading the heading error); default speed the steady speed \
                 under the env's ruler-law base voltage",
            )),
        };
        let r0 = config.rulers.first().expect("a LineFollow scenario has 1 to MAX_RULERS rulers");
        let fixed_ruler = r0.distance.is_fixed().then(|| (r0.distance.mean_or_value(), r0.half_length));
        LineFollowTask { config, spec, fixed_stepper, fixed_ruler, n_rulers }
    }

    /// The scenario.
    pub fn config(&self) -> &LineFollowConfig {
        &self.config
    }

    /// The paper's ruler law (4.8)–(4.9), corrected, as a policy: the action for env `env`
    /// from its ruler 0 signal and encoder speeds, as a controller on the robot would compute
    /// it. On line loss it keeps steering toward the side the line was last seen.
    pub fn ruler_law_action(&self, env: &LineFollowEnv) -> [f32; 2] {
        let law = &env.law;
        let p = env.stepper.params();
        let reading = env.rulers.first.reading;
        let delta = if reading.detected {
            reading.signal
        } else {
            // Line lost: keep the last sign at full ruler deflection.
            env.rulers.first.ruler.spec().half_length * (env.prev_action[0] - env.prev_action[1]).signum() as Real
        };
        let (_, yaw_rate) = env.wheel_speeds.speed_and_yaw_rate(p.half_track);
        let u = law.voltages(delta, yaw_rate).saturated(p.battery_voltage);
        let b = p.battery_voltage;
        [(u.voltage_right / b) as f32, (u.voltage_left / b) as f32]
    }

    #[inline(always)]
    fn update_course_relative(&self, env: &mut LineFollowEnv, probed: &Probed) {
        if let Some([s, lateral, heading, curvature]) = probed.near {
            // The group query's answer: what `nearest` returns, its hint unmoved.
            (env.course_s, env.lateral, env.course_heading, env.curvature) = (s, lateral, heading, curvature);
            return;
        }
        let a = Vec2::new(env.state.x, env.state.y);
        let near = env.course.nearest(a, &mut env.nearest_hint);
        env.course_s = near.s;
        env.lateral = near.lateral;
        env.course_heading = near.heading;
        env.curvature = near.curvature;
    }

    #[inline(always)]
    fn read_rulers(&self, env: &mut LineFollowEnv, rng: &mut EnvRng, probed: &Probed) {
        let a = Vec2::new(env.state.x, env.state.y);
        let (course, sin_cos) = (&*env.course, env.sin_cos);
        let first = &mut env.rulers.first;
        match probed.cross {
            // The group query's crossing: what `ruler_crossing` returns, its hint unmoved.
            // Field by field: a reading built whole and copied would be stored narrow and
            // loaded wide, which stalls.
            Some(exact) => {
                first.reading.signal = first.ruler.signal_at(exact, rng);
                first.reading.detected = true;
                first.reading.exact = exact;
            }
            None => first.reading = first.ruler.read(course, a, sin_cos, &mut first.hint, rng),
        }
        for r in env.rulers.rest.iter_mut() {
            r.reading = r.ruler.read(course, a, sin_cos, &mut r.hint, rng);
        }
    }

    /// The observation: the default layout inline, the others out of line.
    #[inline(always)]
    fn write_obs(&self, env: &LineFollowEnv, obs: &mut [f32]) {
        let c = &self.config;
        if c.observation == ObservationMode::Sensors && !c.include_currents && !c.include_previous_action {
            // The default layout, written without the general path's per-entry bookkeeping:
            // the same entries in the same order.
            let n = self.n_rulers;
            let (rulers, speeds) = obs[..2 * n + 2].split_at_mut(2 * n);
            for (pair, r) in rulers.chunks_exact_mut(2).zip(env.rulers.iter()) {
                let r = &r.reading;
                pair[0] = r.signal as f32;
                pair[1] = if r.detected { 1.0 } else { 0.0 };
            }
            speeds[0] = env.wheel_speeds.right as f32;
            speeds[1] = env.wheel_speeds.left as f32;
            return;
        }
        self.write_obs_general(env, obs)
    }

    #[inline(never)]
    fn write_obs_general(&self, env: &LineFollowEnv, obs: &mut [f32]) {
        let c = &self.config;
        let mut i = 0;
        let mut put = |v: Real| {
            obs[i] = v as f32;
            i += 1;
        };
        let sensors = matches!(c.observation, ObservationMode::Sensors | ObservationMode::Full);
        let privileged = matches!(c.observation, ObservationMode::Privileged | ObservationMode::Full);
        let s = &env.state;
        if sensors {
            for r in env.rulers.iter().map(|r| &r.reading) {
                put(r.signal);
                put(if r.detected { 1.0 } else { 0.0 });
            }
            put(env.wheel_speeds.right);
            put(env.wheel_speeds.left);
            if c.include_currents {
                put(s.current_right.clamp(-c.current_range, c.current_range));
                put(s.current_left.clamp(-c.current_range, c.current_range));
            }
        }
        if privileged {
            for v in [
                s.x,
                s.y,
                env.sin_cos.1,
                env.sin_cos.0,
                s.speed,
                s.yaw_rate,
                s.current_right,
                s.current_left,
                env.lateral,
                wrap_angle(s.heading - env.course_heading),
                env.curvature,
            ] {
                put(v);
            }
        }
        if c.include_previous_action {
            put(env.prev_action[0] as Real);
            put(env.prev_action[1] as Real);
        }
    }

    fn first_ruler_reached_end(&self, env: &LineFollowEnv) -> bool {
        !env.course.is_closed()
            && env.course_s + env.rulers.first.ruler.spec().distance.max(0.0) >= env.course.length() - 1e-6
    }
    /// Everything of a step after the drive's period: encoders, rulers, course position,
    /// reward, metrics, episode end and observation.
    #[inline(always)]
    fn sense_and_reward(
        &self,
        env: &mut LineFollowEnv,
        rng: &mut EnvRng,
        action: &[f32],
        obs: &mut [f32],
        electrics: StepElectrics,
        probed: &Probed,
    ) -> Transition {
        let c = &self.config;
        env.wheel_speeds = env.encoders.read(env.state.wheel_angle_right, env.state.wheel_angle_left);
        self.read_rulers(env, rng, probed);

        let previous_s = env.course_s;
        self.update_course_relative(env, probed);
        let mut ds = env.course_s - previous_s;
        if env.course.is_closed() {
            let length = env.course.length();
            if ds > 0.5 * length {
                ds -= length;
            } else if ds < -0.5 * length {
                ds += length;
            }
        }
        env.distance += ds;
        env.energy += electrics.energy;
        env.steps += 1;
        let dev = env.lateral.abs();
        env.abs_deviation_sum += dev;
        env.max_abs_deviation = env.max_abs_deviation.max(dev);
        env.prev_action = [action[0], action[1]];

        let w = &c.reward;
        let reward = w.progress * ds
            - w.deviation * env.lateral * env.lateral * c.episode.control_period
            - w.energy * electrics.energy;
        let detected = env.rulers.iter().any(|r| r.reading.detected);
        if !detected {
            env.line_lost_steps += 1;
        }
        let end = if self.first_ruler_reached_end(env) {
            COURSE_COMPLETED
        } else if !detected && c.terminate_on_line_lost {
            LINE_LOST
        } else {
            EndCode::RUNNING
        };
        self.write_obs(env, obs);
        Transition { reward: reward as f32, end }
    }
}

// A batch group is one drive group and one group query.
const _: () = assert!(GROUP == STEP_GROUP && LANES == STEP_GROUP);

/// What the group query answered for one env: the first ruler's exact crossing and the
/// nearest point's `s`, lateral offset, heading and curvature (`None`: ask the scalar query).
struct Probed {
    cross: Option<Real>,
    near: Option<[Real; 4]>,
}

impl Probed {
    const NONE: Probed = Probed { cross: None, near: None };
}

/// The voltages an action asks for: its entries times the battery voltage.
#[inline(always)]
fn voltages(action: &[f32], battery: Real) -> DriveInput {
    DriveInput { voltage_right: action[0] as Real * battery, voltage_left: action[1] as Real * battery }
}

impl Task for LineFollowTask {
    type Env = LineFollowEnv;

    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn env_heap_bytes(&self) -> usize {
        let rulers = (self.n_rulers - 1) * std::mem::size_of::<RulerSlot>();
        let stepper = if self.fixed_stepper.is_some() { 0 } else { std::mem::size_of::<DriveStepper>() + 16 };
        let course = match &self.config.course {
            CourseConfig::Random(spec) => {
                spec.max_pieces() * (Course::BYTES_PER_PIECE + RandomCourseScratch::BYTES_PER_PIECE) + 512
            }
            CourseConfig::Fixed(_) => 0,
        };
        rulers + stepper + course
    }

    fn make_env(&self) -> LineFollowEnv {
        let nominal = self.config.robot.drive.nominal();
        let stepper = self.fixed_stepper.clone().unwrap_or_else(|| Arc::new(self.config.stepper(nominal)));
        let (course, course_scratch) = match &self.config.course {
            CourseConfig::Fixed(c) => (c.clone(), None),
            CourseConfig::Random(spec) => {
                let mut c = Course::straight(1.0);
                c.reserve(spec.max_pieces(), 0);
                (Arc::new(c), Some(Box::new(RandomCourseScratch::for_spec(spec))))
            }
        };
        LineFollowEnv {
            stepper,
            state: DriveState::default(),
            sin_cos: (0.0, 1.0),
            course,
            rulers: RulerSlots::new(self.config.rulers.iter().map(|rc| Ruler::new(rc.nominal()))),
            encoders: Encoders::new(EncoderSpec::default(), 1.0, 1.0, 0.0, 0.0),
            wheel_speeds: WheelSpeeds::default(),
            prev_action: [0.0; 2],
            law: self.config.baseline,
            nearest_hint: 0,
            course_s: 0.0,
            lateral: 0.0,
            course_heading: 0.0,
            curvature: 0.0,
            distance: 0.0,
            abs_deviation_sum: 0.0,
            max_abs_deviation: 0.0,
            energy: 0.0,
            steps: 0,
            line_lost_steps: 0,
            course_scratch,
        }
    }

    fn reset(&self, env: &mut LineFollowEnv, rng: &mut EnvRng, obs: &mut [f32]) {
        let c = &self.config;
        // Draw order is part of the determinism contract: drive, rulers, encoder, course, start.
        match &self.fixed_stepper {
            Some(shared) => {
                if !Arc::ptr_eq(&env.stepper, shared) {
                    env.stepper = shared.clone();
                }
            }
            None => set_own(&mut env.stepper, c.stepper(c.robot.drive.sample(rng))),
        }
        for (slot, rc) in env.rulers.iter_mut().zip(&c.rulers) {
            slot.ruler = Ruler::new(rc.sample(rng));
        }
        let encoder = c.robot.encoder.sample(rng);
        if let CourseConfig::Random(spec) = &c.course {
            match (Arc::get_mut(&mut env.course), env.course_scratch.as_deref_mut()) {
                (Some(course), Some(scratch)) => course.redraw_random(spec, rng, scratch),
                _ => env.course = Arc::new(Course::random(spec, rng)),
            }
        }
        let [arc, lateral, heading_error, speed] = &c.start;
        let (arc, lateral, heading_error, speed) =
            (arc.sample(rng), lateral.sample(rng), heading_error.sample(rng), speed.sample(rng));
        let course = env.course.clone();
        let s0 = if course.is_closed() { arc.rem_euclid(course.length()) } else { arc.min(course.length()) };
        let (point, line_heading) = course.pose_at(s0);
        let a = point + Vec2::from_angle(line_heading).perp() * lateral;
        let heading = line_heading + heading_error;
        env.state = DriveState { x: a.x, y: a.y, heading, speed, ..Default::default() };
        env.sin_cos = heading.sin_cos();
        // Hints from an exhaustive search, once per episode.
        let near = course.nearest_global(a);
        env.nearest_hint = near.piece;
        for r in env.rulers.iter_mut() {
            r.hint = near.piece;
        }
        self.update_course_relative(env, &Probed::NONE);
        self.read_rulers(env, rng, &Probed::NONE);
        env.encoders = Encoders::new(encoder, env.stepper.params().wheel_radius, c.episode.control_period, 0.0, 0.0);
        // No period has elapsed to count pulses over: report the exact wheel speeds (Ω = 0).
        let e = &encoder;
        env.wheel_speeds = WheelSpeeds {
            right: (e.scale_right * speed + e.bias_right).clamp(-e.max_speed, e.max_speed),
            left: (e.scale_left * speed + e.bias_left).clamp(-e.max_speed, e.max_speed),
        };
        env.prev_action = [0.0; 2];
        env.distance = 0.0;
        env.abs_deviation_sum = 0.0;
        env.max_abs_deviation = env.lateral.abs();
        env.energy = 0.0;
        env.steps = 0;
        env.line_lost_steps = 0;
        self.write_obs(env, obs);
    }

    fn step(&self, env: &mut LineFollowEnv, rng: &mut EnvRng, action: &[f32], obs: &mut [f32]) -> Transition {
        let u = voltages(action, env.stepper.params().battery_voltage);
        let electrics = env.stepper.step(&mut env.state, &mut env.sin_cos, u);
        self.sense_and_reward(env, rng, action, obs, electrics, &Probed::NONE)
    }

    /// With the drive parameters fixed (one stepper shared by every env), the group's robots
    /// advance together on SIMD lanes ([`DriveStepper::step_group_posed`]); with one course for
    /// the group and AVX or AVX-512, the nearest points and the first rulers' crossings follow on
    /// lanes too (`Course::probe_group`, the lanes it cannot answer by the scalar queries); the rest of
    /// the sensing, the reward and the episode ends follow env by env. Identical results to
    /// [`step`](Task::step) on each, bit for bit.
    fn step_group(&self, items: &mut [StepItem<'_, LineFollowEnv>; STEP_GROUP], out: &mut [Transition; STEP_GROUP]) {
        let shared = match &self.fixed_stepper {
            Some(shared) if items.iter().all(|it| Arc::ptr_eq(&it.env.stepper, shared)) => &**shared,
            _ => {
                for (it, o) in items.iter_mut().zip(out) {
                    *o = self.step(it.env, it.rng, it.action, it.obs);
                }
                return;
            }
        };
        let battery = shared.params().battery_voltage;
        let u: [DriveInput; GROUP] = std::array::from_fn(|i| voltages(items[i].action, battery));
        let mut electrics = [StepElectrics::default(); GROUP];
        let mut poses: GroupPoses = [[0.0; GROUP]; 4];
        {
            let mut envs = items.iter_mut();
            let mut robots: Robots<'_> = std::array::from_fn(|_| {
                let env = &mut *envs.next().expect("a full group").env;
                (&mut env.state, &mut env.sin_cos)
            });
            shared.step_group_posed(&mut robots, &u, &mut electrics, &mut poses);
        }
        // With one course for the group, the first ruler's crossing and the nearest point run
        // on lanes too; the lanes the fast path does not answer ask the scalar queries. With
        // eight lanes (AVX-512) and with four (AVX): on the AMD EPYC development VM the AVX
        // lanes make the step 7 % faster under the baseline and 11 % under random actions
        // (`regimes` example, N = 4096, 1 thread); with two (SSE2) the lanes, which compute a
        // line's and an arc's answer for every env, lose (`profile_step` under `WHEELGYM_SIMD`).
        let course = &items[0].env.course;
        let mut answer = GroupAnswer::NONE;
        if SimdLevel::detect() >= SimdLevel::Avx && items.iter().all(|it| Arc::ptr_eq(&it.env.course, course)) {
            let env = |i: usize| &*items[i].env;
            let first = |i: usize| &env(i).rulers.first;
            let q = GroupProbe {
                near_hint: std::array::from_fn(|i| env(i).nearest_hint),
                ruler_hint: std::array::from_fn(|i| first(i).hint),
                ruler_shared: self.fixed_ruler,
                ruler_distance: std::array::from_fn(|i| first(i).ruler.spec().distance),
                ruler_half_length: std::array::from_fn(|i| first(i).ruler.spec().half_length),
            };
            course.probe_group(&poses, &q, &mut answer);
        }
        for (i, ((it, o), e)) in items.iter_mut().zip(out).zip(electrics).enumerate() {
            let probed = Probed {
                cross: (answer.cross >> i & 1 == 1).then_some(answer.t[i]),
                near: (answer.near >> i & 1 == 1).then_some([
                    answer.s[i],
                    answer.lateral[i],
                    answer.heading[i],
                    answer.curvature[i],
                ]),
            };
            *o = self.sense_and_reward(it.env, it.rng, it.action, it.obs, e, &probed);
        }
    }

    fn state(&self, env: &LineFollowEnv, out: &mut [Real]) {
        out.copy_from_slice(&env.state.to_array());
    }

    fn params(&self, env: &LineFollowEnv, out: &mut [Real]) {
        let mut i = DiffDriveConfig::write_drive_params(env.stepper.params(), out);
        for r in env.rulers.iter().map(|r| r.ruler.spec()) {
            out[i..i + 4].copy_from_slice(&[r.distance, r.noise_std, r.scale, r.bias]);
            i += 4;
        }
        DiffDriveConfig::write_encoder_params(env.encoders.spec(), &mut out[i..]);
    }

    fn baseline_action(&self, env: &LineFollowEnv, action: &mut [f32]) {
        action.copy_from_slice(&self.ruler_law_action(env));
    }

    fn gains(&self, env: &LineFollowEnv, out: &mut [Real]) {
        env.law.write_gains(out);
    }

    fn set_gains(&self, env: &mut LineFollowEnv, gains: &[Real]) {
        env.law = RulerLaw::from_gains(gains);
    }

    /// About straight motion along the line's nearest point (the true state: an oracle);
    /// `speed` defaults to the steady speed under the ruler law's base voltage.
    fn feedback_error(&self, env: &LineFollowEnv, speed: Option<Real>, out: &mut crate::tasks::FeedbackPoint) {
        let p = env.stepper.params();
        let v = speed.unwrap_or_else(|| p.straight_speed(env.law.base_voltage));
        let heading_error = wrap_angle(env.state.heading - env.course_heading);
        drive_feedback_error(p, &env.state, env.lateral, heading_error, v, out);
    }

    /// The course, the robot (platform, wheels, axle midpoint) and its rulers with the points
    /// where they see the line.
    fn equilibria(&self) -> &'static [&'static str] {
        &["straight"]
    }

    /// The drive model (2.19)/(2.25) about the current state (the last action's voltages held)
    /// or steady straight motion at a speed (2.36); outputs the encoders' wheel speeds and each
    /// ruler's noise-free signal (continuous readout, its scale and bias): on the env's own
    /// course about the current state, on the straight line the robot runs along at `straight`
    /// (the signal `−scale (y + h sin ψ)/cos ψ + bias`, (2.52) to first order).
    fn linear_model(
        &self,
        env: &LineFollowEnv,
        about: &crate::tasks::OperatingPoint,
    ) -> Result<crate::tasks::LinearModel, String> {
        use crate::tasks::OperatingPoint;
        use crate::tasks::common::{DriveOutput, drive_linear_model};
        let p = env.stepper.params();
        let specs: Vec<RulerSpec> = env.rulers.iter().map(|r| *r.ruler.spec()).collect();
        match *about {
            OperatingPoint::Current => {
                let u0 = voltages(&env.prev_action, p.battery_voltage);
                let course = &env.course;
                let outputs: Vec<DriveOutput<'_>> = specs
                    .iter()
                    .zip(env.rulers.iter())
                    .enumerate()
                    .map(|(k, (spec, slot))| {
                        let exact = Ruler::new(RulerSpec { cells: 0, noise_std: 0.0, ..*spec });
                        let hint0 = slot.hint;
                        let f = move |s: &DriveState| {
                            let mut hint = hint0;
                            let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0);
                            let r = exact.read(course, Vec2::new(s.x, s.y), s.heading.sin_cos(), &mut hint, &mut rng);
                            if r.detected { r.signal } else { Real::NAN }
                        };
                        (format!("ruler{k}_signal"), Box::new(f) as Box<dyn Fn(&DriveState) -> Real>)
                    })
                    .collect();
                Ok(drive_linear_model(p, &env.state, &u0, &outputs, "current"))
            }
            OperatingPoint::Equilibrium { speed, .. } => {
                let (s0, u0) = crate::analysis::straight_motion(p, speed);
                let outputs: Vec<DriveOutput<'_>> = specs
                    .iter()
                    .enumerate()
                    .map(|(k, spec)| {
                        let (h, scale, bias) = (spec.distance, spec.scale, spec.bias);
                        let f = move |s: &DriveState| -scale * (s.y + h * s.heading.sin()) / s.heading.cos() + bias;
                        (format!("ruler{k}_signal"), Box::new(f) as Box<dyn Fn(&DriveState) -> Real>)
                    })
                    .collect();
                Ok(drive_linear_model(p, &s0, &u0, &outputs, "straight"))
            }
        }
    }

    /// Program motion of §3 as a feed-forward controller: M is ruler 0's centre (`h` ahead of A,
    /// `h > 0`), moving along the env's line at `speed` from where it is now (its nearest point
    /// on the line). The heading follows (3.2) from the env's heading, and the voltages are the
    /// reduced model (2.28) inverted, averaged over each control period ([`period_voltages`]),
    /// as fractions of the battery voltage. The env must already move as the program starts
    /// (speed `V(0)` of (3.3) and yaw rate `Ω(0)` of (3.2), e.g. `start.speed = speed` on a
    /// straight), M must be on the line, and no voltage may exceed the battery's (each is an
    /// error naming the value). Driven open loop, the reduced model keeps M on the line to
    /// tenths of a millimetre; the full model (2.25) lags by its `L/R`.
    ///
    /// [`period_voltages`]: crate::analysis::program::period_voltages
    fn program_actions(&self, env: &LineFollowEnv, speed: Real, steps: usize, out: &mut [f32]) -> Result<(), String> {
        use crate::analysis::program::{CoursePath, ProgramMotion, TrackedPoint, period_voltages};
        if !(speed.is_finite() && speed > 0.0) {
            return Err(format!("program: the speed must be a finite number > 0 m/s, got {speed}"));
        }
        if out.len() != 2 * steps {
            return Err(format!("program: the output holds {} values, {} steps need {}", out.len(), steps, 2 * steps));
        }
        let h = env.rulers.first.ruler.spec().distance;
        if h <= 0.0 {
            return Err(format!(
                "program: the tracked point is ruler 0's centre, which must be ahead of the axle (ruler distance {h} m)"
            ));
        }
        let p = DriveParams { reduced: true, ..*env.stepper.params() };
        let st = &env.state;
        let point = TrackedPoint::ahead(h);
        let m = point.position(st.x, st.y, st.heading);
        let near = env.course.nearest_global(Vec2::new(m[0], m[1]));
        if near.lateral.abs() > 1e-3 {
            return Err(format!(
                "program: ruler 0's centre is {:.4} m off the line; the program starts with it on the line",
                near.lateral
            ));
        }
        let period = self.config.episode.control_period;
        let t_end = period * steps as Real;
        if !env.course.is_closed() && near.s + speed * t_end > env.course.length() + 1e-9 {
            return Err(format!(
                "program: {steps} steps at {speed} m/s run {:.3} m past the end of the open course",
                near.s + speed * t_end - env.course.length()
            ));
        }
        let path = CoursePath { course: &env.course, start: near.s, speed };
        let prog = ProgramMotion { path: &path, point, robot: &p };
        let first = prog.at(0.0, st.heading, true);
        if (first.speed - st.speed).abs() > 1e-3 * speed.max(1.0) || (first.yaw_rate - st.yaw_rate).abs() > 1e-3 {
            return Err(format!(
                "program: it starts at V = {:.4} m/s, Ω = {:.4} rad/s, the env moves at {:.4} m/s, {:.4} rad/s \
                 (set start.speed so that they agree)",
                first.speed, first.yaw_rate, st.speed, st.yaw_rate
            ));
        }
        let u = period_voltages(&prog, st.heading, period, steps, &path.corner_times(t_end));
        let b = p.battery_voltage;
        for (k, (row, uk)) in out.chunks_exact_mut(2).zip(&u).enumerate() {
            if uk[0].abs() > b || uk[1].abs() > b {
                return Err(format!(
                    "program: period {k} needs U1 = {:.3} V, U2 = {:.3} V, beyond the {b} V battery (slow down)",
                    uk[0], uk[1]
                ));
            }
            row[0] = (uk[0] / b) as f32;
            row[1] = (uk[1] / b) as f32;
        }
        Ok(())
    }

    fn scene(&self, env: &LineFollowEnv) -> Scene {
        const COURSE_POINTS: usize = 400;
        let course = &*env.course;
        let points: Vec<Point> = (0..COURSE_POINTS)
            .map(|i| {
                let p = course.point_at(course.length() * i as Real / (COURSE_POINTS - 1) as Real);
                [p.x, p.y]
            })
            .collect();
        let s = &env.state;
        let (mut lo, mut hi) = ([s.x, s.y], [s.x, s.y]);
        for p in &points {
            lo = [lo[0].min(p[0]), lo[1].min(p[1])];
            hi = [hi[0].max(p[0]), hi[1].max(p[1])];
        }
        let mut panel = Panel::framing(lo, hi, 0.6);
        panel.shapes.push(Shape::Polyline {
            points,
            closed: course.is_closed(),
            stroke: Stroke::new([40, 40, 40], 0.02, 2.0),
        });
        let p = env.stepper.params();
        let (l, r) = (p.half_track, p.wheel_radius);
        let (front, back) = ((1.2 * r).max(0.1), -(3.0 * p.com_offset.abs()).max(0.25));
        let wheel = Stroke::new([15, 15, 15], 0.035, 3.0);
        panel.shapes.push(Shape::Body {
            pose: [s.x, s.y, s.heading],
            shapes: vec![
                Shape::Polygon {
                    points: vec![[front, l], [front, -l], [back, -l], [back, l]],
                    fill: Some([70, 130, 200]),
                    stroke: Some(Stroke::new([20, 50, 90], 0.0, 1.0)),
                },
                Shape::segment([-r, l], [r, l], wheel),
                Shape::segment([-r, -l], [r, -l], wheel),
                Shape::Marker { at: [0.0, 0.0], radius_px: 3.0, color: [255, 255, 255] },
            ],
        });
        let (sn, cs) = s.heading.sin_cos();
        let left = Vec2::new(-sn, cs);
        for (ruler, reading) in env.rulers().zip(env.readings()) {
            let c = ruler.centre(Vec2::new(s.x, s.y), (sn, cs));
            let (a, e) = (c - left * ruler.half_length, c + left * ruler.half_length);
            panel.shapes.push(Shape::segment([a.x, a.y], [e.x, e.y], Stroke::new([230, 120, 20], 0.012, 2.0)));
            if reading.detected {
                let q = c + left * reading.exact;
                panel.shapes.push(Shape::Marker { at: [q.x, q.y], radius_px: 4.0, color: [220, 30, 30] });
            }
        }
        Scene { panels: vec![panel] }
    }

    fn metrics(&self, env: &LineFollowEnv, out: &mut [Real]) {
        let mean = if env.steps > 0 { env.abs_deviation_sum / env.steps as Real } else { env.lateral.abs() };
        out.copy_from_slice(&[
            env.distance,
            mean,
            env.max_abs_deviation,
            env.energy,
            env.steps as Real * self.config.episode.control_period,
            env.line_lost_steps as Real,
        ]);
    }
}

impl crate::registry::Environment for LineFollowTask {
    type Config = LineFollowConfig;

    fn from_config(config: LineFollowConfig) -> Self {
        LineFollowTask::new(config)
    }
}
