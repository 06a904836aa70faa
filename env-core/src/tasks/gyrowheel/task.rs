//! Gyrowheel-v0: the env, its sensors, commands, reward, baseline and scene (see README.md).

use super::config::{BaselineGains, GyrowheelConfig, ObsMode, keys, params_of, physical_values};
use crate::math::{Real, wrap_angle};
use crate::models::gyrowheel::{
    GYRO_STATE_DIM, GYRO_STATE_NAMES, GroupRobot, GyroInput, GyroIntegrator, GyroParams, GyroState, GyroStepper, Trig,
    forward_speed, ix, speeds, steady_state, step_group,
};
use crate::scene::{Panel, Scene, Shape, Stroke};
use crate::simd::SimdLevel;
use crate::tasks::common::Integration;
use crate::tasks::common::entry;
use crate::tasks::{EndCode, EnvRng, STEP_GROUP, SpaceEntry, StepItem, Task, TaskSpec, Termination, Transition};
use rand::Rng;
use rand_distr::StandardNormal;
use std::f64::consts::PI;

/// How a Gyrowheel episode terminates.
pub const TERMINATIONS: [Termination; 2] = [
    Termination { name: "fell", doc: "the tilt exceeded `task.fall_angle`" },
    Termination {
        name: "precession_stop",
        doc: "the housing reached its mechanical stop, |β| ≥ `task.precession_limit`",
    },
];

/// The state read-out: the model's state and the forward speed.
pub const STATE_NAMES: [&str; 13] = [
    "x",
    "y",
    "heading",
    "tilt",
    "wheel_angle",
    "platform_angle",
    "precession_angle",
    "heading_rate",
    "tilt_rate",
    "wheel_rate",
    "platform_rate",
    "precession_rate",
    "speed",
];

/// The parameter read-out after the physical parameters (named by their config keys,
/// [`keys::PHYSICAL`]): the IMU's drawn noise and biases, then the paper's derived coefficients
/// of (5.3) at rest.
pub const EXTRA_PARAM_NAMES: [&str; 10] = [
    "angle_noise_std",
    "rate_noise_std",
    "tilt_bias",
    "roll_rate_bias",
    "yaw_rate_bias",
    "H",
    "a11",
    "a22",
    "a3",
    "c2",
];

/// The episode metrics.
pub const METRIC_NAMES: [&str; 8] = [
    "time_upright",
    "speed_error_rms",
    "yaw_rate_error_rms",
    "max_tilt",
    "distance",
    "energy",
    "mean_speed",
    "torque_saturation",
];

/// Points of the track kept for the scene (one per [`TRAIL_EVERY`] steps).
const TRAIL: usize = 512;
/// Steps between two kept track points.
const TRAIL_EVERY: u64 = 5;

/// What the robot's sensors read at the end of the last step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Measured {
    /// IMU tilt (rad).
    pub tilt: Real,
    /// IMU tilt rate (rad/s).
    pub tilt_rate: Real,
    /// IMU yaw rate (rad/s).
    pub yaw_rate: Real,
    /// IMU pitch of the platform, σ (rad).
    pub pitch: Real,
    /// IMU pitch rate σ̇ (rad/s).
    pub pitch_rate: Real,
    /// Housing encoder β (rad).
    pub beta: Real,
    /// β̇ from the housing encoder by pulse timing (rad/s): the encoder's rate read from the
    /// time between its last pulses (the M/T method), effectively the instantaneous rate, with
    /// the IMU's rate noise. (Not the counts' difference over the period: over 10 ms the
    /// 143 rad/s nutation turns β back and forth faster than a difference can follow, and a
    /// β-loop fed such a rate excites the nutation.)
    pub beta_rate: Real,
    /// Wheel rate φ̇: the IMU's pitch rate less the drive encoder's α̇ (rad/s).
    pub wheel_rate: Real,
}

/// One gyrowheel and its episode.
#[derive(Clone, Debug)]
pub struct GyrowheelEnv {
    stepper: GyroStepper,
    state: GyroState,
    /// Drawn per env: angle noise, rate noise, tilt bias, roll-rate bias, yaw-rate bias.
    imu: [Real; 5],
    measured: Measured,
    /// Encoder counts of β and α at the last step.
    counts: [Real; 2],
    speed_command: Real,
    yaw_rate_command: Real,
    next_command: Real,
    time: Real,
    steps: u64,
    previous_action: [f32; 2],
    /// The on-board β-loop's gains (the config's until [`Task::set_gains`]).
    gains: BaselineGains,
    /// The baseline's yaw-rate integral, kept by the on-board computer from the sensors.
    yaw_integral: Real,
    /// The baseline's smoothed yaw-rate command (a first-order prefilter).
    yaw_filtered: Real,
    // Metrics.
    upright_time: Real,
    speed_error_sq: Real,
    yaw_error_sq: Real,
    max_tilt: Real,
    distance: Real,
    energy: Real,
    speed_sum: Real,
    /// Steps whose precession torque command was at its limit.
    saturated_steps: u64,
    trail: Vec<[Real; 2]>,
    trail_head: usize,
}

/// The Gyrowheel environment family.
#[derive(Clone, Debug)]
pub struct GyrowheelTask {
    config: GyrowheelConfig,
    spec: TaskSpec,
    nominal: GyroParams,
}

impl crate::registry::Environment for GyrowheelTask {
    type Config = GyrowheelConfig;

    fn from_config(config: GyrowheelConfig) -> Self {
        GyrowheelTask::new(config)
    }
}

impl GyrowheelTask {
    /// The task of a scenario.
    pub fn new(config: GyrowheelConfig) -> Self {
        let spec = TaskSpec {
            observation: observation_entries(&config),
            action: vec![
                entry("precession_torque", "", -1.0, 1.0, "precession motor torque u / motor.max_torque"),
                entry(
                    "drive_voltage",
                    "",
                    -1.0,
                    1.0,
                    "drive motor voltage U / motor.battery_voltage (positive drives forward)",
                ),
            ],
            action_kind: crate::tasks::ActionKind::Continuous,
            state_names: STATE_NAMES.map(String::from).to_vec(),
            param_names: keys::PHYSICAL.iter().map(|k| k.name()).chain(EXTRA_PARAM_NAMES).map(String::from).collect(),
            metric_names: METRIC_NAMES.map(String::from).to_vec(),
            terminations: &TERMINATIONS,
            max_episode_steps: config.episode.max_steps(),
            control_period: config.episode.control_period,
            controller: crate::tasks::ControllerSpec {
                name: "beta_loop",
                doc: "The precession loop (5.4) u = -(k4 beta' + k5 (beta - beta_ref)) with beta_ref from the \
                      yaw command through the steady-turn gain of (5.5), a prefilter and an integral; the \
                      drive's speed loop on the corrected (5.8) feed-forward with pitch damping.",
                gains: config.baseline.gain_entries(),
            },
            feedback: Some(crate::tasks::FeedbackSpec {
                about: "upright",
                state_names: GYRO_STATE_NAMES.map(String::from).to_vec(),
                input_names: vec!["precession_torque".into(), "drive_voltage".into()],
                doc: "about the steady motion (5.2) at `speed` (default: the env's speed command) with the \
                      robot's own position, heading and wheel angle: their errors are 0, the platform \
                      angle's is sigma = phi + alpha; the yaw-rate command is not tracked",
            }),
        };
        let nominal = config.nominal();
        GyrowheelTask { config, spec, nominal }
    }
}

/// Rate bounds of the observations (rad/s).
const RATE_RANGE: f32 = 30.0;
/// β̇ bound (rad/s): the nutation is fast.
const BETA_RATE_RANGE: f32 = 100.0;
/// Wheel rate bound (rad/s).
const WHEEL_RATE_RANGE: f32 = 200.0;
/// Speed bound (m/s).
const SPEED_RANGE: f32 = 50.0;

fn sensor_entries(c: &GyrowheelConfig) -> Vec<SpaceEntry> {
    let half = (PI / 2.0) as f32;
    vec![
        entry("tilt", "rad", -half, half, "IMU tilt (positive leaning left), with noise and bias"),
        entry("tilt_rate", "rad/s", -RATE_RANGE, RATE_RANGE, "IMU tilt rate"),
        entry("yaw_rate", "rad/s", -RATE_RANGE, RATE_RANGE, "IMU yaw rate"),
        entry("platform_pitch", "rad", -PI as f32, PI as f32, "IMU pitch of the platform from hanging, σ = φ + α"),
        entry("platform_pitch_rate", "rad/s", -RATE_RANGE, RATE_RANGE, "IMU pitch rate σ̇"),
        entry("precession_angle", "rad", -PI as f32, PI as f32, "housing encoder β"),
        entry(
            "precession_rate",
            "rad/s",
            -BETA_RATE_RANGE,
            BETA_RATE_RANGE,
            "β̇ from the housing encoder by pulse timing, with noise",
        ),
        entry(
            "wheel_rate",
            "rad/s",
            -WHEEL_RATE_RANGE,
            WHEEL_RATE_RANGE,
            "wheel rate φ̇: IMU pitch rate less the drive encoder's α̇",
        ),
        command_entry("speed_command", "m/s", c.speed_range.0, c.speed_range.1, "commanded forward speed"),
        command_entry("yaw_rate_command", "rad/s", -c.yaw_rate_max, c.yaw_rate_max, "commanded yaw rate"),
    ]
}

fn command_entry(name: &str, unit: &'static str, lo: Real, hi: Real, doc: &str) -> SpaceEntry {
    entry(name, unit, lo as f32, hi as f32, doc)
}

fn privileged_entries(c: &GyrowheelConfig) -> Vec<SpaceEntry> {
    let half = (PI / 2.0) as f32;
    let v = (c.speed_range.1.abs().max(c.speed_range.0.abs()) as f32) + SPEED_RANGE;
    let r = c.yaw_rate_max as f32 + RATE_RANGE;
    vec![
        entry("true_tilt", "rad", -half, half, "tilt λ"),
        entry("true_tilt_rate", "rad/s", -RATE_RANGE, RATE_RANGE, "λ̇"),
        entry("true_heading_rate", "rad/s", -RATE_RANGE, RATE_RANGE, "ψ̇"),
        entry("true_platform_pitch", "rad", -PI as f32, PI as f32, "σ = φ + α, wrapped to ±π"),
        entry("true_platform_pitch_rate", "rad/s", -RATE_RANGE, RATE_RANGE, "σ̇"),
        entry("true_precession_angle", "rad", -PI as f32, PI as f32, "β"),
        entry("true_precession_rate", "rad/s", -BETA_RATE_RANGE, BETA_RATE_RANGE, "β̇"),
        entry("true_wheel_rate", "rad/s", -WHEEL_RATE_RANGE, WHEEL_RATE_RANGE, "φ̇"),
        entry("speed", "m/s", -SPEED_RANGE, SPEED_RANGE, "forward speed of the wheel centre"),
        entry("speed_error", "m/s", -v, v, "speed minus the commanded speed"),
        entry("yaw_rate_error", "rad/s", -r, r, "heading rate minus the commanded yaw rate"),
        command_entry("privileged_speed_command", "m/s", c.speed_range.0, c.speed_range.1, "commanded forward speed"),
        command_entry("privileged_yaw_rate_command", "rad/s", -c.yaw_rate_max, c.yaw_rate_max, "commanded yaw rate"),
    ]
}

fn observation_entries(c: &GyrowheelConfig) -> Vec<SpaceEntry> {
    let mut v = match c.obs_mode {
        ObsMode::Sensors => sensor_entries(c),
        ObsMode::Privileged => privileged_entries(c),
        ObsMode::Full => {
            let mut v = sensor_entries(c);
            v.extend(privileged_entries(c));
            v
        }
    };
    if c.include_previous_action {
        v.push(entry("previous_precession_torque", "", -1.0, 1.0, "the previous action's torque"));
        v.push(entry("previous_drive_voltage", "", -1.0, 1.0, "the previous action's voltage"));
    }
    v
}

fn gauss(rng: &mut EnvRng) -> Real {
    rng.sample(StandardNormal)
}

/// `x` wrapped to (−π, π].
fn wrap(x: Real) -> Real {
    crate::math::wrap_angle(x)
}

impl GyrowheelTask {
    /// The scenario.
    pub fn config(&self) -> &GyrowheelConfig {
        &self.config
    }

    fn integrator(&self) -> GyroIntegrator {
        match self.config.integration {
            Integration::Fast { substeps } => GyroIntegrator::Rk4 { substeps },
            Integration::Reference { max_step } => GyroIntegrator::Reference { max_step },
        }
    }

    fn draw_commands(&self, env: &mut GyrowheelEnv, rng: &mut EnvRng) {
        let c = &self.config;
        env.speed_command = lerp(c.speed_range.0, c.speed_range.1, rng.random::<Real>());
        env.yaw_rate_command = c.yaw_rate_max * (2.0 * rng.random::<Real>() - 1.0);
        env.next_command = env.time + lerp(c.hold_range.0, c.hold_range.1, rng.random::<Real>());
    }

    fn quantize(&self, x: Real) -> Real {
        let q = self.config.pulse_angle;
        if q > 0.0 { (x / q).round() } else { x }
    }

    fn counts_to_angle(&self, n: Real) -> Real {
        let q = self.config.pulse_angle;
        if q > 0.0 { n * q } else { n }
    }

    /// Reads the sensors; `first` when there is no previous count (rates then read zero).
    fn measure(&self, env: &mut GyrowheelEnv, rng: &mut EnvRng, first: bool) {
        let s = &env.state;
        let [angle_noise, rate_noise, tilt_bias, roll_bias, yaw_bias] = env.imu;
        let t = self.config.episode.control_period;
        let counts = [self.quantize(s[ix::BETA]), self.quantize(s[ix::ALPHA])];
        let rate = |now: Real, before: Real| if first { 0.0 } else { self.counts_to_angle(now - before) / t };
        let alpha_rate = rate(counts[1], env.counts[1]);
        let sigma_rate = s[ix::W_PHI] + s[ix::W_ALPHA];
        let pitch_rate = sigma_rate + rate_noise * gauss(rng);
        env.measured = Measured {
            tilt: s[ix::LAM] + tilt_bias + angle_noise * gauss(rng),
            tilt_rate: s[ix::W_LAM] + roll_bias + rate_noise * gauss(rng),
            yaw_rate: s[ix::W_PSI] + yaw_bias + rate_noise * gauss(rng),
            pitch: wrap(s[ix::PHI] + s[ix::ALPHA]) + angle_noise * gauss(rng),
            pitch_rate,
            beta: self.counts_to_angle(counts[0]),
            beta_rate: s[ix::W_BETA] + rate_noise * gauss(rng),
            wheel_rate: if first { s[ix::W_PHI] } else { pitch_rate - alpha_rate },
        };
        env.counts = counts;
    }

    fn speed(env: &GyrowheelEnv) -> Real {
        forward_speed(&env.stepper.bodies, &Trig::of(&env.state), &speeds(&env.state))
    }

    fn write_obs(&self, env: &GyrowheelEnv, obs: &mut [f32]) {
        let mut k = 0;
        let spec = &self.spec.observation;
        let mut put = |x: Real| {
            let e = &spec[k];
            obs[k] = (x as f32).clamp(e.low, e.high);
            k += 1;
        };
        let m = &env.measured;
        let s = &env.state;
        let sensors = |put: &mut dyn FnMut(Real)| {
            for x in [
                m.tilt,
                m.tilt_rate,
                m.yaw_rate,
                m.pitch,
                m.pitch_rate,
                m.beta,
                m.beta_rate,
                m.wheel_rate,
                env.speed_command,
                env.yaw_rate_command,
            ] {
                put(x);
            }
        };
        let privileged = |put: &mut dyn FnMut(Real)| {
            let v = Self::speed(env);
            for x in [
                s[ix::LAM],
                s[ix::W_LAM],
                s[ix::W_PSI],
                wrap(s[ix::PHI] + s[ix::ALPHA]),
                s[ix::W_PHI] + s[ix::W_ALPHA],
                s[ix::BETA],
                s[ix::W_BETA],
                s[ix::W_PHI],
                v,
                v - env.speed_command,
                s[ix::W_PSI] - env.yaw_rate_command,
                env.speed_command,
                env.yaw_rate_command,
            ] {
                put(x);
            }
        };
        match self.config.obs_mode {
            ObsMode::Sensors => sensors(&mut put),
            ObsMode::Privileged => privileged(&mut put),
            ObsMode::Full => {
                sensors(&mut put);
                privileged(&mut put);
            }
        }
        if self.config.include_previous_action {
            put(env.previous_action[0] as Real);
            put(env.previous_action[1] as Real);
        }
    }

    /// The baseline's β reference for the commanded yaw rate: the steady turn of the linear
    /// lateral model (5.5) under the β-loop has `r = G (β_ref + C/H)`, `G = k5/(H + k5 D/H)`,
    /// `D = a11 − (H+g12)(H+g21)/c2`, C the first integral; so `β_ref = (r_f + k_i ∫(r_f − r))/G`
    /// with the nominal robot's coefficients at the measured wheel rate, `r_f` the commanded
    /// yaw rate through a first-order prefilter (`baseline.yaw_filter`).
    fn beta_reference(&self, env: &GyrowheelEnv) -> Real {
        let g = &env.gains;
        let l = self.nominal.lateral(env.measured.wheel_rate);
        let d = l.a11 - (l.h + l.g12) * (l.h + l.g21) / l.c2;
        let gain = g.k5 / (l.h + g.k5 * d / l.h);
        // Without the rotor's momentum (H = 0: no rotor spin or no spin inertia) a precession
        // turns nothing: no reference to steer by (the gain is 0, or undefined).
        if !(gain.is_finite() && gain != 0.0) {
            return 0.0;
        }
        (env.yaw_filtered + g.yaw_integral * env.yaw_integral) / gain
    }

    /// The motors' input of an action (the robot's own limits).
    fn input(env: &GyrowheelEnv, action: &[f32]) -> GyroInput {
        let p = &env.stepper.params;
        GyroInput { voltage: action[1] as Real * p.battery_voltage, torque: action[0] as Real * p.max_torque }
    }

    /// The step after the integration: sensors, commands, the on-board state, reward, metrics,
    /// episode end, observation. `before` is the contact point before the step.
    fn after_physics(
        &self,
        env: &mut GyrowheelEnv,
        rng: &mut EnvRng,
        action: &[f32],
        input: &GyroInput,
        before: [Real; 2],
        obs: &mut [f32],
    ) -> Transition {
        let c = &self.config;
        let t = c.episode.control_period;
        let p = env.stepper.params;
        let (voltage, torque) = (input.voltage, input.torque);
        let (x0, y0) = (before[0], before[1]);
        env.time += t;
        env.steps += 1;
        if env.time >= env.next_command - 1e-9 {
            self.draw_commands(env, rng);
        }
        self.measure(env, rng, false);
        // The on-board computer's state of the baseline, from the sensors: the prefiltered yaw
        // command and the yaw-rate error's integral.
        let tau = env.gains.yaw_filter;
        env.yaw_filtered +=
            (env.yaw_rate_command - env.yaw_filtered) * if tau > 0.0 { (t / tau).min(1.0) } else { 1.0 };
        let share = YAW_INTEGRAL_SHARE / env.gains.yaw_integral.max(1e-12);
        env.yaw_integral = (env.yaw_integral + (env.yaw_filtered - env.measured.yaw_rate) * t).clamp(-share, share);
        env.previous_action = [action[0], action[1]];

        let s = &env.state;
        let v = Self::speed(env);
        let tilt = s[ix::LAM];
        let (dv, dr) = (v - env.speed_command, s[ix::W_PSI] - env.yaw_rate_command);
        // Energy: the drive's electrical power U I and the precession motor's |u β̇|.
        let i1 = p.i1();
        let (c_motor, resistance) = (p.c_v / p.c_u, p.c_v / (p.c_u * p.c_u));
        let shaft = -i1 * s[ix::W_ALPHA];
        let applied = voltage.clamp(-p.battery_voltage, p.battery_voltage);
        let drive_power = applied * (applied - c_motor * shaft) / resistance;
        let precession_power = (torque.clamp(-p.max_torque, p.max_torque) * s[ix::W_BETA]).abs();
        env.energy += (drive_power.abs() + precession_power) * t;
        env.distance += (s[ix::X] - x0).hypot(s[ix::Y] - y0);
        env.speed_error_sq += dv * dv;
        env.yaw_error_sq += dr * dr;
        env.speed_sum += v;
        env.saturated_steps += (action[0].abs() >= 1.0) as u64;
        env.max_tilt = env.max_tilt.max(tilt.abs());

        let end = if !tilt.is_finite() || tilt.abs() > c.fall_angle {
            EndCode::terminated(1)
        } else if s[ix::BETA].abs() >= c.precession_limit {
            EndCode::terminated(2)
        } else {
            env.upright_time += t;
            EndCode::RUNNING
        };
        let w = &c.reward;
        let effort = (action[0] as Real).powi(2) + (action[1] as Real).powi(2);
        let mut reward =
            t * (w.alive - w.speed * dv * dv - w.yaw_rate * dr * dr - w.tilt * tilt * tilt - w.effort * effort);
        if end.is_termination() {
            reward = t * (-w.speed * dv * dv - w.yaw_rate * dr * dr - w.effort * effort) - w.fall;
        }
        if env.steps.is_multiple_of(TRAIL_EVERY) {
            let point = [env.state[ix::X], env.state[ix::Y]];
            if env.trail.len() < TRAIL {
                env.trail.push(point);
            } else {
                env.trail[env.trail_head % TRAIL] = point;
            }
            env.trail_head += 1;
        }
        self.write_obs(env, obs);
        Transition { reward: reward as f32, end }
    }
}

fn lerp(a: Real, b: Real, t: Real) -> Real {
    a + (b - a) * t
}

/// The baseline's yaw integral is clamped so that its share of the commanded rate stays
/// within this (rad/s).
const YAW_INTEGRAL_SHARE: Real = 0.5;

impl Task for GyrowheelTask {
    type Env = GyrowheelEnv;

    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn make_env(&self) -> GyrowheelEnv {
        GyrowheelEnv {
            stepper: GyroStepper::new(self.nominal, self.integrator()),
            state: steady_state(0.0, 0.0),
            imu: self.config.imu.each_ref().map(|p| p.mean_or_value()),
            measured: Measured::default(),
            counts: [0.0; 2],
            speed_command: 0.0,
            yaw_rate_command: 0.0,
            next_command: 0.0,
            time: 0.0,
            steps: 0,
            previous_action: [0.0; 2],
            gains: self.config.baseline,
            yaw_integral: 0.0,
            yaw_filtered: 0.0,
            upright_time: 0.0,
            speed_error_sq: 0.0,
            yaw_error_sq: 0.0,
            max_tilt: 0.0,
            distance: 0.0,
            energy: 0.0,
            speed_sum: 0.0,
            saturated_steps: 0,
            trail: Vec::with_capacity(TRAIL),
            trail_head: 0,
        }
    }

    fn env_heap_bytes(&self) -> usize {
        TRAIL * std::mem::size_of::<[Real; 2]>()
    }

    fn reset(&self, env: &mut GyrowheelEnv, rng: &mut EnvRng, obs: &mut [f32]) {
        let c = &self.config;
        let p = params_of(&c.physical.each_ref().map(|p| p.sample(rng)));
        env.stepper = GyroStepper::new(p, self.integrator());
        env.imu = c.imu.each_ref().map(|p| p.sample(rng));
        let omega = c.start_speed / p.r;
        env.state = steady_state(omega, 0.0);
        env.state[ix::LAM] = c.start_tilt * (2.0 * rng.random::<Real>() - 1.0);
        env.state[ix::W_LAM] = c.start_tilt_rate * (2.0 * rng.random::<Real>() - 1.0);
        env.time = 0.0;
        env.steps = 0;
        self.draw_commands(env, rng);
        env.previous_action = [0.0; 2];
        env.yaw_integral = 0.0;
        env.yaw_filtered = 0.0;
        env.upright_time = 0.0;
        env.speed_error_sq = 0.0;
        env.yaw_error_sq = 0.0;
        env.max_tilt = env.state[ix::LAM].abs();
        env.distance = 0.0;
        env.energy = 0.0;
        env.speed_sum = 0.0;
        env.saturated_steps = 0;
        env.trail.clear();
        env.trail.push([0.0, 0.0]);
        env.trail_head = 1;
        self.measure(env, rng, true);
        self.write_obs(env, obs);
    }

    fn step(&self, env: &mut GyrowheelEnv, rng: &mut EnvRng, action: &[f32], obs: &mut [f32]) -> Transition {
        let input = Self::input(env, action);
        let before = [env.state[ix::X], env.state[ix::Y]];
        env.stepper.step(&mut env.state, &input, self.config.episode.control_period);
        self.after_physics(env, rng, action, &input, before, obs)
    }

    /// Eight envs at once: their robots integrated together on SIMD lanes
    /// ([`step_group`](crate::models::gyrowheel::step_group), bit-identical to each robot's own
    /// step), the rest env by env as in [`Task::step`].
    fn step_group(&self, items: &mut [StepItem<'_, GyrowheelEnv>; STEP_GROUP], out: &mut [Transition; STEP_GROUP]) {
        let inputs: [GyroInput; STEP_GROUP] = std::array::from_fn(|k| Self::input(items[k].env, items[k].action));
        let before: [[Real; 2]; STEP_GROUP] =
            std::array::from_fn(|k| [items[k].env.state[ix::X], items[k].env.state[ix::Y]]);
        {
            let mut k = 0;
            let mut robots = items.each_mut().map(|it| {
                let env = &mut *it.env;
                let r = GroupRobot { stepper: &env.stepper, state: &mut env.state, input: inputs[k] };
                k += 1;
                r
            });
            step_group(&mut robots, self.config.episode.control_period, SimdLevel::detect());
        }
        for (k, (it, o)) in items.iter_mut().zip(out.iter_mut()).enumerate() {
            *o = self.after_physics(it.env, it.rng, it.action, &inputs[k], before[k], it.obs);
        }
    }

    fn state(&self, env: &GyrowheelEnv, out: &mut [Real]) {
        out[..12].copy_from_slice(&env.state);
        out[12] = Self::speed(env);
    }

    fn params(&self, env: &GyrowheelEnv, out: &mut [Real]) {
        let p = &env.stepper.params;
        out[..24].copy_from_slice(&physical_values(p));
        out[24..29].copy_from_slice(&env.imu);
        let l = p.lateral(0.0);
        out[29..34].copy_from_slice(&[l.h, l.a11, l.a22, l.a3, l.c2]);
    }

    fn metrics(&self, env: &GyrowheelEnv, out: &mut [Real]) {
        let n = env.steps.max(1) as Real;
        out[0] = env.upright_time;
        out[1] = (env.speed_error_sq / n).sqrt();
        out[2] = (env.yaw_error_sq / n).sqrt();
        out[3] = env.max_tilt;
        out[4] = env.distance;
        out[5] = env.energy;
        out[6] = env.speed_sum / n;
        out[7] = env.saturated_steps as Real / n;
    }

    /// The β-loop of §5 with a yaw-rate loop and a speed loop, from the sensors:
    /// `u = −(k4 β̇ + k5 (β − β_ref))` (k5 above the corrected (5.6) bound), `β_ref` from the
    /// commanded yaw rate (see `beta_reference`), and the voltage
    /// `U = c_v i1 v*/(c_u r) + k_v (v* − v) − k_σ σ + k_σ̇ σ̇` (the corrected (5.8) as
    /// feed-forward, the platform's swing damped), with the nominal robot's parameters.
    fn baseline_action(&self, env: &GyrowheelEnv, action: &mut [f32]) {
        let g = &env.gains;
        let p = &self.nominal;
        let m = &env.measured;
        let beta_ref = self.beta_reference(env);
        let torque = -(g.k4 * m.beta_rate + g.k5 * (m.beta - beta_ref));
        let v = m.wheel_rate * p.r;
        let v_star = env.speed_command;
        let voltage = p.c_v * p.i1() * v_star / (p.c_u * p.r) + g.speed * (v_star - v) - g.pitch * m.pitch
            + g.pitch_rate * m.pitch_rate;
        action[0] = (torque / p.max_torque).clamp(-1.0, 1.0) as f32;
        action[1] = (voltage / p.battery_voltage).clamp(-1.0, 1.0) as f32;
    }

    fn gains(&self, env: &GyrowheelEnv, out: &mut [Real]) {
        env.gains.write_gains(out);
    }

    fn set_gains(&self, env: &mut GyrowheelEnv, gains: &[Real]) {
        env.gains = BaselineGains::from_gains(gains);
    }

    /// About the steady motion (5.2) at `speed` (default: the env's speed command) with the
    /// robot's heading, position and wheel angle (the model does not depend on them, nor on
    /// φ and α apart from σ = φ + α): `x − x*` is 0 for x, y, heading and wheel angle, σ for
    /// the platform angle, the tilt, β and the rates less their steady values (ψ̇* = 0, so a
    /// yaw-rate command is not tracked). The true state: an oracle.
    fn feedback_error(&self, env: &GyrowheelEnv, speed: Option<Real>, out: &mut crate::tasks::FeedbackPoint) {
        let p = &env.stepper.params;
        let omega = speed.unwrap_or(env.speed_command) / p.r;
        let s = &env.state;
        let dx = &mut out.dx;
        dx[..ix::RATES].fill(0.0);
        dx[ix::LAM] = s[ix::LAM];
        dx[ix::ALPHA] = wrap_angle(s[ix::PHI] + s[ix::ALPHA]);
        dx[ix::BETA] = s[ix::BETA];
        dx[ix::RATES..GYRO_STATE_DIM].copy_from_slice(&s[ix::RATES..]);
        dx[ix::W_PHI] -= omega;
        dx[ix::W_ALPHA] += omega;
        out.u_star[..2].copy_from_slice(&[0.0, crate::analysis::gyrowheel::steady_voltage(p, omega)]);
        out.scale[..2].copy_from_slice(&[p.max_torque, p.battery_voltage]);
    }

    fn equilibria(&self) -> &'static [&'static str] {
        &["upright"]
    }

    /// The nonlinear model about the current state (the last action's input held) or the
    /// steady motion (5.2) at a speed (upright, rolling straight, the drive's voltage cancelling
    /// its back-EMF); the 12 states of the model, the inputs `precession_torque` (N m) and
    /// `drive_voltage` (V) in the actions' order, the outputs the sensors' noise-free readings
    /// (tilt, tilt rate, yaw rate, platform pitch and its rate, β, β̇, wheel rate). About
    /// `upright` its lateral and longitudinal blocks are (5.5) and (5.9)
    /// ([`crate::analysis::gyrowheel`]).
    fn linear_model(
        &self,
        env: &GyrowheelEnv,
        about: &crate::tasks::OperatingPoint,
    ) -> Result<crate::tasks::LinearModel, String> {
        use crate::models::gyrowheel::{GYRO_STATE_NAMES, derivative};
        use crate::tasks::OperatingPoint;
        let p = env.stepper.params;
        let bodies = env.stepper.bodies;
        let (x0, u0) = match *about {
            OperatingPoint::Current => {
                let a = env.previous_action;
                (env.state, [a[0] as Real * p.max_torque, a[1] as Real * p.battery_voltage])
            }
            OperatingPoint::Equilibrium { speed, .. } => {
                let omega = speed / p.r;
                (steady_state(omega, 0.0), [0.0, crate::analysis::gyrowheel::steady_voltage(&p, omega)])
            }
        };
        let f = |x: &[Real], u: &[Real]| {
            let s: GyroState = x.try_into().expect("12 states");
            derivative(&p, &bodies, &s, &GyroInput { voltage: u[1], torque: u[0] }).to_vec()
        };
        let g = |x: &[Real], _u: &[Real]| {
            vec![
                x[ix::LAM],
                x[ix::W_LAM],
                x[ix::W_PSI],
                x[ix::PHI] + x[ix::ALPHA],
                x[ix::W_PHI] + x[ix::W_ALPHA],
                x[ix::BETA],
                x[ix::W_BETA],
                x[ix::W_PHI],
            ]
        };
        let scale = [1.0; 12];
        let (a, b) = crate::analysis::jacobians_dyn(f, &x0, &u0, &scale, &[1.0, 1.0]);
        let (c, d) = crate::analysis::jacobians_dyn(g, &x0, &u0, &scale, &[1.0, 1.0]);
        let about = match *about {
            OperatingPoint::Current => "current",
            OperatingPoint::Equilibrium { name, .. } => name,
        };
        Ok(crate::tasks::LinearModel {
            state_names: GYRO_STATE_NAMES.map(String::from).to_vec(),
            input_names: vec!["precession_torque".into(), "drive_voltage".into()],
            output_names: [
                "tilt",
                "tilt_rate",
                "yaw_rate",
                "platform_pitch",
                "platform_pitch_rate",
                "precession_angle",
                "precession_rate",
                "wheel_rate",
            ]
            .map(String::from)
            .to_vec(),
            a,
            b,
            c,
            d,
            y0: g(&x0, &u0),
            x0: x0.to_vec(),
            u0: u0.to_vec(),
            action_scale: vec![p.max_torque, p.battery_voltage],
            about: about.into(),
        })
    }

    fn scene(&self, env: &GyrowheelEnv) -> Scene {
        let s = &env.state;
        let p = &env.stepper.params;
        // Top view: the track and the wheel's footprint.
        let mut points: Vec<[Real; 2]> = if env.trail.len() < TRAIL {
            env.trail.clone()
        } else {
            (0..TRAIL).map(|k| env.trail[(env.trail_head + k) % TRAIL]).collect()
        };
        points.push([s[ix::X], s[ix::Y]]);
        let (mut lo, mut hi) = ([s[ix::X] - 1.0, s[ix::Y] - 1.0], [s[ix::X] + 1.0, s[ix::Y] + 1.0]);
        for q in &points {
            lo = [lo[0].min(q[0]), lo[1].min(q[1])];
            hi = [hi[0].max(q[0]), hi[1].max(q[1])];
        }
        let mut top = Panel::framing(lo, hi, 0.5);
        let length = p.r * 2.0;
        let width = 0.06 + 2.0 * p.r * s[ix::LAM].sin().abs();
        top.shapes = vec![
            Shape::Polyline { points, closed: false, stroke: Stroke::new([70, 110, 200], 0.01, 1.5) },
            Shape::Body {
                pose: [s[ix::X], s[ix::Y], s[ix::PSI]],
                shapes: vec![
                    Shape::Polygon {
                        points: vec![
                            [-length / 2.0, -width / 2.0],
                            [length / 2.0, -width / 2.0],
                            [length / 2.0, width / 2.0],
                            [-length / 2.0, width / 2.0],
                        ],
                        fill: Some([60, 60, 70]),
                        stroke: None,
                    },
                    Shape::segment([0.0, 0.0], [length, 0.0], Stroke::new([200, 60, 40], 0.01, 2.0)),
                ],
            },
            Shape::Text {
                at: [lo[0], hi[1] + 0.2],
                text: format!(
                    "v {:.2} (cmd {:.2}) m/s  yaw {:.2} (cmd {:.2}) rad/s",
                    Self::speed(env),
                    env.speed_command,
                    s[ix::W_PSI],
                    env.yaw_rate_command
                ),
                size_px: 12.0,
                color: [20, 20, 20],
            },
        ];
        // From behind, to the right and a little above (an orthographic camera at 35° of
        // azimuth and 20° of elevation, so that the rim shows as an ellipse): the wheel leaning
        // by the tilt, the platform hanging below its centre and swinging with σ, the housing
        // turned by β with the rotor's axis. Robot frame: X forward, Y left, Z up.
        let r = p.r;
        let (sl, cl) = s[ix::LAM].sin_cos();
        let (ss, cs) = (s[ix::PHI] + s[ix::ALPHA]).sin_cos();
        let (sb, cb) = s[ix::BETA].sin_cos();
        let (se, ce) = 20f64.to_radians().sin_cos();
        let (sa, ca) = 35f64.to_radians().sin_cos();
        let view = [ce * ca, ce * sa, -se];
        let right = {
            let v = [view[1], -view[0], 0.0]; // view × Z
            let n = (v[0] * v[0] + v[1] * v[1]).sqrt();
            [v[0] / n, v[1] / n, 0.0]
        };
        let upv = [
            right[1] * view[2] - right[2] * view[1],
            right[2] * view[0] - right[0] * view[2],
            right[0] * view[1] - right[1] * view[0],
        ];
        let dot = |a: [Real; 3], b: [Real; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
        let project = |v: [Real; 3]| -> [Real; 2] { [dot(v, right), dot(v, upv)] };
        let add = |a: [Real; 3], b: [Real; 3], k: Real| [a[0] + k * b[0], a[1] + k * b[1], a[2] + k * b[2]];
        let fwd = [1.0, 0.0, 0.0];
        let up = [0.0, sl, cl]; // the wheel plane's up, leaning left
        let axle = [0.0, cl, -sl];
        let centre = add([0.0; 3], up, r);
        let rim: Vec<[Real; 2]> = (0..40)
            .map(|k| {
                let t = k as Real * std::f64::consts::TAU / 40.0;
                project(add(add(centre, fwd, r * t.cos()), up, r * t.sin()))
            })
            .collect();
        // The platform's axis from its centre of mass up to the wheel centre, P.z.
        let pz = [-ss * fwd[0] + cs * up[0], -ss * fwd[1] + cs * up[1], -ss * fwd[2] + cs * up[2]];
        let platform = add(centre, pz, -p.a);
        let spin = [cb * axle[0] - sb * pz[0], cb * axle[1] - sb * pz[1], cb * axle[2] - sb * pz[2]];
        let quad = |c: [Real; 3], u: [Real; 3], hu: Real, v: [Real; 3], hv: Real| -> Vec<[Real; 2]> {
            [(1.0, 1.0), (1.0, -1.0), (-1.0, -1.0), (-1.0, 1.0)]
                .iter()
                .map(|&(a, b)| project(add(add(c, u, a * hu), v, b * hv)))
                .collect()
        };
        let ground = quad([0.1, 0.0, 0.0], fwd, 0.7, [0.0, 1.0, 0.0], 1.6 * r);
        // The rim's far side, the tyre's width along the axle away: the wheel's thickness.
        let off = project(add([0.0; 3], axle, -0.04));
        let tread: Vec<[Real; 2]> = rim.iter().map(|q| [q[0] + off[0], q[1] + off[1]]).collect();
        let mut back = Panel::new([0.0, 1.1 * r], 4.4 * r);
        back.shapes = vec![
            Shape::Polygon { points: ground, fill: Some([226, 222, 210]), stroke: None },
            Shape::Polygon { points: tread, fill: Some([40, 40, 48]), stroke: None },
            Shape::Polygon {
                points: rim,
                fill: Some([72, 72, 84]),
                stroke: Some(Stroke::new([25, 25, 30], 0.006, 1.5)),
            },
            Shape::segment(project(centre), project(platform), Stroke::new([160, 160, 160], 0.01, 1.5)),
            Shape::Polygon {
                points: quad(platform, axle, 0.09, pz, 0.04),
                fill: Some([205, 170, 90]),
                stroke: Some(Stroke::new([120, 95, 40], 0.004, 1.0)),
            },
            Shape::Polygon {
                points: quad(centre, spin, 0.08, pz, 0.05),
                fill: Some([90, 140, 205]),
                stroke: Some(Stroke::new([40, 70, 120], 0.004, 1.0)),
            },
            Shape::segment(
                project(add(centre, spin, -0.13)),
                project(add(centre, spin, 0.13)),
                Stroke::new([200, 60, 40], 0.006, 1.5),
            ),
            Shape::Text {
                at: [-2.1 * r, 3.2 * r],
                text: format!("tilt {:+.3} rad  beta {:+.3} rad  t {:.2} s", s[ix::LAM], s[ix::BETA], env.time),
                size_px: 12.0,
                color: [20, 20, 20],
            },
        ];
        Scene { panels: vec![top, back] }
    }
}
