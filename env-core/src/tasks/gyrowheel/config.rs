//! Gyrowheel-v0's scenario: every key with its default, range, unit and meaning.

use crate::config::{ConfigError, KeySection, KeySpec, RandomizedParam, Range, Reader, physical_key};
use crate::math::Real;
use crate::models::gyrowheel::GyroParams;
use crate::tasks::common::{
    Episode, Integration, REFERENCE_INTEGRATOR, control_period_key, integrator_key, reference_step_key, substeps_key,
    time_limit_key,
};

type Result<T> = std::result::Result<T, ConfigError>;

/// Key specs of Gyrowheel-v0.
pub mod keys {
    use super::*;

    physical_key!(R, "robot.wheel_radius", 0.25, Range::positive(), "m", "r", "Wheel radius.");
    physical_key!(
        M1,
        "robot.centre_mass",
        9.85,
        Range::positive(),
        "kg",
        "m1",
        "Mass at the wheel centre: the wheel, the gyroscope housing and the rotor (all on the axle), without the pinion."
    );
    physical_key!(
        A1,
        "robot.wheel_inertia_diameter",
        0.18,
        Range::positive(),
        "kg m^2",
        "A1",
        "Wheel inertia about a diameter."
    );
    physical_key!(
        C1,
        "robot.wheel_inertia_axle",
        0.35,
        Range::positive(),
        "kg m^2",
        "C1",
        "Wheel inertia about its axle."
    );
    physical_key!(M2, "robot.platform_mass", 4.0, Range::positive(), "kg", "m2", "Platform mass.");
    physical_key!(
        A,
        "robot.platform_offset",
        0.12,
        Range::non_negative(),
        "m",
        "a",
        "Distance from the wheel centre down to the platform's centre of mass (hanging platform)."
    );
    physical_key!(
        A2,
        "robot.platform_inertia_roll",
        0.05,
        Range::positive(),
        "kg m^2",
        "A2",
        "Platform inertia about the direction of travel."
    );
    physical_key!(
        B2,
        "robot.platform_inertia_yaw",
        0.05,
        Range::positive(),
        "kg m^2",
        "B2",
        "Platform inertia about the vertical."
    );
    physical_key!(
        C2,
        "robot.platform_inertia_pitch",
        0.05,
        Range::positive(),
        "kg m^2",
        "C2",
        "Platform inertia about the axle."
    );
    physical_key!(
        A3,
        "robot.housing_inertia_transverse",
        0.010,
        Range::positive(),
        "kg m^2",
        "A3",
        "Gyroscope housing inertia about its precession axis (and the third axis)."
    );
    physical_key!(
        C3,
        "robot.housing_inertia_spin",
        0.012,
        Range::non_negative(),
        "kg m^2",
        "C3",
        "Housing inertia about the rotor's spin axis."
    );
    physical_key!(
        A4,
        "robot.rotor_inertia_transverse",
        0.0075,
        Range::non_negative(),
        "kg m^2",
        "A4",
        "Rotor inertia about a diameter."
    );
    physical_key!(
        C4,
        "robot.rotor_inertia_spin",
        0.015,
        Range::non_negative(),
        "kg m^2",
        "C4",
        "Rotor inertia about its spin axis; H = C4 * rotor_speed."
    );
    physical_key!(
        ROTOR_SPEED,
        "robot.rotor_speed",
        628.3185307179587,
        Range::non_negative(),
        "rad/s",
        "Omega",
        "Rotor spin (absolute, constant: the rotor turns freely on its axis). 628.3 rad/s = 6000 rpm."
    );
    physical_key!(M3, "robot.pinion_mass", 0.15, Range::non_negative(), "kg", "m3", "Mass of the drive's pinion.");
    physical_key!(
        IP,
        "robot.pinion_inertia",
        2e-5,
        Range::non_negative(),
        "kg m^2",
        "I_p (C3 of (5.7))",
        "Pinion inertia about its axis."
    );
    physical_key!(
        R2,
        "robot.gear_radius",
        0.06,
        Range::positive(),
        "m",
        "r2",
        "Radius of the gear on the wheel the pinion meshes with."
    );
    physical_key!(
        R3,
        "robot.pinion_radius",
        0.015,
        Range::positive(),
        "m",
        "r3",
        "Pinion radius; the gear ratio is i1 = r2/r3."
    );
    physical_key!(
        PREC_FRICTION,
        "robot.precession_friction",
        0.0,
        Range::non_negative(),
        "N m s/rad",
        "",
        "Viscous friction of the housing's precession bearing."
    );
    physical_key!(G, "robot.gravity", 9.81, Range::positive(), "m/s^2", "g", "Gravitational acceleration.");
    physical_key!(
        CU,
        "motor.drive_torque_constant",
        0.05,
        Range::positive(),
        "N m/V",
        "c_u (5.7)",
        "Drive motor torque per volt at stall, c/R."
    );
    physical_key!(
        CV,
        "motor.drive_damping",
        0.0025,
        Range::non_negative(),
        "N m s/rad",
        "c_v (5.7)",
        "Drive motor back-EMF damping, c^2/R."
    );
    /// Battery voltage.
    pub const BATTERY: KeySpec = KeySpec::real("motor.battery_voltage", 24.0, Range::positive())
        .randomizable()
        .unit("V")
        .doc("Battery voltage: a drive action of 1 applies this voltage (and it is the limit).");
    /// Precession torque limit.
    pub const MAX_TORQUE: KeySpec = KeySpec::real("motor.max_torque", 20.0, Range::positive())
        .randomizable()
        .unit("N m")
        .doc("Precession motor torque of a torque action of 1 (and its limit).");

    /// The per-env physical parameters, in the order of [`params_of`].
    pub const PHYSICAL: [&KeySpec; super::PHYSICAL_COUNT] = [
        &R,
        &M1,
        &A1,
        &C1,
        &M2,
        &A,
        &A2,
        &B2,
        &C2,
        &A3,
        &C3,
        &A4,
        &C4,
        &ROTOR_SPEED,
        &M3,
        &IP,
        &R2,
        &R3,
        &PREC_FRICTION,
        &G,
        &CU,
        &CV,
        &BATTERY,
        &MAX_TORQUE,
    ];

    /// All `[robot]` keys: the physical parameters before the motors'.
    pub const ROBOT: &[&KeySpec] = PHYSICAL.split_at(20).0;
    /// All `[motor]` keys.
    pub const MOTOR: &[&KeySpec] = PHYSICAL.split_at(20).1;

    physical_key!(
        ANGLE_NOISE,
        "imu.angle_noise_std",
        0.002,
        Range::non_negative(),
        "rad",
        "",
        "Noise of the IMU's tilt and pitch angles."
    );
    physical_key!(
        RATE_NOISE,
        "imu.rate_noise_std",
        0.005,
        Range::non_negative(),
        "rad/s",
        "",
        "Noise of the IMU's rates and of the housing encoder's rate (by pulse timing)."
    );
    physical_key!(
        TILT_BIAS,
        "imu.tilt_bias",
        0.0,
        Range::any(),
        "rad",
        "",
        "Bias of the measured tilt (drawn per env when randomized)."
    );
    physical_key!(
        ROLL_RATE_BIAS,
        "imu.roll_rate_bias",
        0.0,
        Range::any(),
        "rad/s",
        "",
        "Bias of the measured tilt rate."
    );
    physical_key!(YAW_RATE_BIAS, "imu.yaw_rate_bias", 0.0, Range::any(), "rad/s", "", "Bias of the measured yaw rate.");
    /// All `[imu]` keys.
    pub const IMU: &[&KeySpec] = &[&ANGLE_NOISE, &RATE_NOISE, &TILT_BIAS, &ROLL_RATE_BIAS, &YAW_RATE_BIAS];

    /// Encoder resolution.
    pub const PULSE: KeySpec = KeySpec::real("encoder.pulse_angle", 0.0015339807878856412, Range::non_negative())
        .unit("rad")
        .doc("Angle per pulse of the housing's encoder (beta; its rate by pulse timing) and the drive motor's encoder (the wheel relative to the platform, alpha), 2 pi/4096; 0: exact angles. The wheel rate is the IMU's pitch rate less alpha's count difference over a control period.");
    /// All `[encoder]` keys.
    pub const ENCODER: &[&KeySpec] = &[&PULSE];

    /// Lowest commanded speed.
    pub const SPEED_MIN: KeySpec = KeySpec::real("command.speed_min", 0.0, Range::closed(-100.0, 100.0))
        .unit("m/s")
        .doc("Lowest commanded forward speed.");
    /// Highest commanded speed.
    pub const SPEED_MAX: KeySpec = KeySpec::real("command.speed_max", 1.0, Range::closed(-100.0, 100.0))
        .unit("m/s")
        .doc("Highest commanded forward speed.");
    /// Largest commanded yaw rate.
    pub const YAW_MAX: KeySpec = KeySpec::real("command.yaw_rate_max", 0.3, Range::closed(0.0, 100.0))
        .unit("rad/s")
        .doc("Commanded yaw rates are uniform in plus or minus this.");
    /// Shortest hold.
    pub const HOLD_MIN: KeySpec = KeySpec::real("command.hold_min", 2.0, Range::positive())
        .unit("s")
        .doc("Each command pair holds for a time uniform between hold_min and hold_max, then a new one is drawn.");
    /// Longest hold.
    pub const HOLD_MAX: KeySpec =
        KeySpec::real("command.hold_max", 5.0, Range::positive()).unit("s").doc("See hold_min.");
    /// All `[command]` keys.
    pub const COMMAND: &[&KeySpec] = &[&SPEED_MIN, &SPEED_MAX, &YAW_MAX, &HOLD_MIN, &HOLD_MAX];

    /// Starting tilt.
    pub const START_TILT: KeySpec = KeySpec::real("start.tilt", 0.02, Range::closed(0.0, 1.5))
        .unit("rad")
        .doc("The starting tilt is uniform in plus or minus this (below task.fall_angle).");
    /// Starting tilt rate.
    pub const START_TILT_RATE: KeySpec = KeySpec::real("start.tilt_rate", 0.05, Range::closed(0.0, 100.0))
        .unit("rad/s")
        .doc("The starting tilt rate is uniform in plus or minus this.");
    /// Starting speed.
    pub const START_SPEED: KeySpec = KeySpec::real("start.speed", 0.0, Range::closed(-100.0, 100.0))
        .unit("m/s")
        .doc("Starting forward speed (rolling straight, the platform hanging, the housing at beta = 0).");
    /// All `[start]` keys.
    pub const START: &[&KeySpec] = &[&START_TILT, &START_TILT_RATE, &START_SPEED];

    /// Control period.
    pub const CONTROL_PERIOD: KeySpec = control_period_key(0.01);
    /// Time limit.
    pub const TIME_LIMIT: KeySpec = time_limit_key(20.0);
    /// RK4 substeps.
    pub const SUBSTEPS: KeySpec = substeps_key(
        5,
        "Classical RK4 steps per control period (5 at 10 ms: 2 ms, 0.29 rad per step of the 143 rad/s nutation).",
    );
    /// Integrator.
    pub const INTEGRATOR: KeySpec = integrator_key(
        &["rk4", REFERENCE_INTEGRATOR],
        "`rk4`: RK4 at `task.substeps` per period; `reference`: RK4 at steps of at most `task.reference_step` (slow, for checks).",
    );
    /// Reference step.
    pub const REFERENCE_STEP: KeySpec = reference_step_key(1e-4, "Longest step of the `reference` integrator.");
    /// Fall angle.
    pub const FALL_ANGLE: KeySpec = KeySpec::real("task.fall_angle", 0.5, Range::open_closed(0.0, 1.5))
        .unit("rad")
        .doc("The episode terminates (`fell`) when the tilt exceeds this in magnitude.");
    /// Precession stop.
    pub const PRECESSION_LIMIT: KeySpec = KeySpec::real("task.precession_limit", 1.2, Range::open_closed(0.0, 3.0))
        .unit("rad")
        .doc("The housing's mechanical stop: the episode terminates (`precession_stop`) when |beta| reaches it.");
    /// All `[task]` keys.
    pub const TASK: &[&KeySpec] =
        &[&CONTROL_PERIOD, &TIME_LIMIT, &SUBSTEPS, &INTEGRATOR, &REFERENCE_STEP, &FALL_ANGLE, &PRECESSION_LIMIT];

    /// Observation mode.
    pub const OBS_MODE: KeySpec = KeySpec::choice("observation.mode", "sensors", &["sensors", "privileged", "full"])
        .doc("`sensors`: the robot's IMU and encoders with the commands; `privileged`: the true state and the tracking errors; `full`: both.");
    /// Previous action.
    pub const OBS_PREV_ACTION: KeySpec =
        KeySpec::bool("observation.include_previous_action", false).doc("Append the previous action (2 entries).");
    /// All `[observation]` keys.
    pub const OBSERVATION: &[&KeySpec] = &[&OBS_MODE, &OBS_PREV_ACTION];

    /// Alive reward.
    pub const REWARD_ALIVE: KeySpec =
        KeySpec::real("reward.alive", 1.0, Range::non_negative()).unit("1/s").doc("Reward per second upright.");
    /// Speed tracking weight.
    pub const REWARD_SPEED: KeySpec = KeySpec::real("reward.speed", 1.0, Range::non_negative())
        .unit("s/m^2")
        .doc("Cost per second of the squared speed error (m/s)^2.");
    /// Yaw tracking weight.
    pub const REWARD_YAW: KeySpec = KeySpec::real("reward.yaw_rate", 1.0, Range::non_negative())
        .unit("s/rad^2")
        .doc("Cost per second of the squared yaw-rate error (rad/s)^2.");
    /// Tilt weight.
    pub const REWARD_TILT: KeySpec = KeySpec::real("reward.tilt", 1.0, Range::non_negative())
        .unit("1/(rad^2 s)")
        .doc("Cost per second of the squared tilt.");
    /// Effort weight.
    pub const REWARD_EFFORT: KeySpec = KeySpec::real("reward.effort", 0.01, Range::non_negative())
        .unit("1/s")
        .doc("Cost per second of the squared normalized actions, summed.");
    /// Fall penalty.
    pub const REWARD_FALL: KeySpec = KeySpec::real("reward.fall", 10.0, Range::non_negative())
        .doc("Penalty at a termination (`fell` or `precession_stop`).");
    /// All `[reward]` keys.
    pub const REWARD: &[&KeySpec] =
        &[&REWARD_ALIVE, &REWARD_SPEED, &REWARD_YAW, &REWARD_TILT, &REWARD_EFFORT, &REWARD_FALL];

    /// β damping gain.
    pub const K4: KeySpec = KeySpec::real("baseline.k4", 2.0, Range::non_negative())
        .unit("N m s/rad")
        .doc("The beta-loop's rate gain: u = -(k4 beta' + k5 (beta - beta_ref)).");
    /// β stiffness gain.
    pub const K5: KeySpec = KeySpec::real("baseline.k5", 50.0, Range::non_negative())
        .unit("N m/rad")
        .doc("The beta-loop's angle gain; balance needs it above the corrected (5.6) bound (32.2 at rest, 18.5 at 1 m/s for the proposed robot).");
    /// Yaw integral gain.
    pub const YAW_INTEGRAL: KeySpec = KeySpec::real("baseline.yaw_integral", 0.5, Range::non_negative())
        .unit("1/s")
        .doc("Integral gain of the yaw-rate loop that sets beta_ref.");
    /// Yaw command prefilter.
    pub const YAW_FILTER: KeySpec = KeySpec::real("baseline.yaw_filter", 0.5, Range::non_negative())
        .unit("s")
        .doc("Time constant of the first-order prefilter on the commanded yaw rate (0: none): a step of the command would jolt beta_ref.");
    /// Speed gain.
    pub const SPEED_GAIN: KeySpec = KeySpec::real("baseline.speed_gain", 20.0, Range::non_negative())
        .unit("V s/m")
        .doc("The speed loop's gain on the speed error, beside the (5.8) feed-forward c_v i1 v/(c_u r).");
    /// Pitch gain.
    pub const PITCH_GAIN: KeySpec = KeySpec::real("baseline.pitch_gain", 10.0, Range::any())
        .unit("V/rad")
        .doc("The speed loop's gain on the platform's pitch sigma (voltage -pitch_gain sigma).");
    /// Pitch rate gain.
    pub const PITCH_RATE_GAIN: KeySpec = KeySpec::real("baseline.pitch_rate_gain", 5.0, Range::any())
        .unit("V s/rad")
        .doc("The speed loop's gain on the platform's pitch rate (voltage +pitch_rate_gain sigma').");
    /// All `[baseline]` keys.
    pub const BASELINE: &[&KeySpec] =
        &[&K4, &K5, &YAW_INTEGRAL, &YAW_FILTER, &SPEED_GAIN, &PITCH_GAIN, &PITCH_RATE_GAIN];

    /// The documentation sections.
    pub const SECTIONS: [KeySection; 10] = [
        KeySection {
            title: "`[robot]`",
            what: "The wheel, the platform, the gyroscope and the drive's gears (§5, the digest's §4.2).",
            keys: ROBOT,
        },
        KeySection { title: "`[motor]`", what: "The drive motor (5.7) and the precession motor.", keys: MOTOR },
        KeySection {
            title: "`[imu]`",
            what: "The platform's IMU: tilt, pitch and their rates, the yaw rate.",
            keys: IMU,
        },
        KeySection { title: "`[encoder]`", what: "The housing's and the wheel's encoders.", keys: ENCODER },
        KeySection {
            title: "`[command]`",
            what: "The commanded forward speed and yaw rate, drawn per episode and changing within it.",
            keys: COMMAND,
        },
        KeySection { title: "`[start]`", what: "The starting state.", keys: START },
        KeySection { title: "`[task]`", what: "Episode timing, integration and episode ends.", keys: TASK },
        KeySection { title: "`[observation]`", what: "What the agent observes.", keys: OBSERVATION },
        KeySection { title: "`[reward]`", what: "The reward's terms.", keys: REWARD },
        KeySection {
            title: "`[baseline]`",
            what: "The baseline controller's gains (the beta-loop of §5 and a speed loop).",
            keys: BASELINE,
        },
    ];
}

use keys::*;

/// The physical parameters' count (the `[robot]` and `[motor]` keys).
pub const PHYSICAL_COUNT: usize = 24;

/// A robot from the physical parameters in the order of [`keys::PHYSICAL`].
pub fn params_of(v: &[Real; PHYSICAL_COUNT]) -> GyroParams {
    GyroParams {
        r: v[0],
        m1: v[1],
        A1: v[2],
        C1: v[3],
        m2: v[4],
        a: v[5],
        A2: v[6],
        B2: v[7],
        C2: v[8],
        A3: v[9],
        C3: v[10],
        A4: v[11],
        C4: v[12],
        rotor_speed: v[13],
        m3: v[14],
        Ip: v[15],
        r2: v[16],
        r3: v[17],
        precession_friction: v[18],
        g: v[19],
        c_u: v[20],
        c_v: v[21],
        battery_voltage: v[22],
        max_torque: v[23],
    }
}

/// The physical parameters of a robot in the order of [`keys::PHYSICAL`]: the inverse of
/// [`params_of`].
pub fn physical_values(p: &GyroParams) -> [Real; PHYSICAL_COUNT] {
    [
        p.r,
        p.m1,
        p.A1,
        p.C1,
        p.m2,
        p.a,
        p.A2,
        p.B2,
        p.C2,
        p.A3,
        p.C3,
        p.A4,
        p.C4,
        p.rotor_speed,
        p.m3,
        p.Ip,
        p.r2,
        p.r3,
        p.precession_friction,
        p.g,
        p.c_u,
        p.c_v,
        p.battery_voltage,
        p.max_torque,
    ]
}

/// What the agent observes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObsMode {
    /// The robot's sensors and the commands.
    Sensors,
    /// The true state and the tracking errors.
    Privileged,
    /// Both.
    Full,
}

/// The reward's weights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardWeights {
    /// Per second upright.
    pub alive: Real,
    /// Per second per (m/s)².
    pub speed: Real,
    /// Per second per (rad/s)².
    pub yaw_rate: Real,
    /// Per second per rad².
    pub tilt: Real,
    /// Per second per squared action.
    pub effort: Real,
    /// At a termination.
    pub fall: Real,
}

/// The baseline's gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaselineGains {
    /// β rate gain (N m s/rad).
    pub k4: Real,
    /// β angle gain (N m/rad).
    pub k5: Real,
    /// Yaw-rate loop integral gain (1/s).
    pub yaw_integral: Real,
    /// Yaw command prefilter time constant (s).
    pub yaw_filter: Real,
    /// Speed gain (V s/m).
    pub speed: Real,
    /// Pitch gain (V/rad).
    pub pitch: Real,
    /// Pitch rate gain (V s/rad).
    pub pitch_rate: Real,
}

impl BaselineGains {
    /// The gains as the `beta_loop` controller's entries (named as the `[baseline]` keys),
    /// defaults from `self`.
    pub fn gain_entries(&self) -> Vec<crate::tasks::GainEntry> {
        use crate::tasks::GainEntry;
        let inf = Real::INFINITY;
        let g = |name, unit, default, low, search, doc| GainEntry { name, unit, default, low, high: inf, search, doc };
        vec![
            g(
                "k4",
                "N m s/rad",
                self.k4,
                0.0,
                (0.0, 8.0),
                "k4 of (5.4): the beta-loop's rate gain, u = -(k4 beta' + k5 (beta - beta_ref))",
            ),
            g(
                "k5",
                "N m/rad",
                self.k5,
                0.0,
                (0.0, 150.0),
                "k5 of (5.4): the beta-loop's angle gain; balance needs it above the corrected (5.6) bound",
            ),
            g(
                "yaw_integral",
                "1/s",
                self.yaw_integral,
                0.0,
                (0.0, 3.0),
                "integral gain of the yaw-rate loop that sets beta_ref",
            ),
            g(
                "yaw_filter",
                "s",
                self.yaw_filter,
                0.0,
                (0.0, 2.0),
                "time constant of the prefilter on the commanded yaw rate (0: none)",
            ),
            g(
                "speed_gain",
                "V s/m",
                self.speed,
                0.0,
                (0.0, 60.0),
                "the speed loop's gain on the speed error, beside the (5.8) feed-forward",
            ),
            g(
                "pitch_gain",
                "V/rad",
                self.pitch,
                -inf,
                (-30.0, 30.0),
                "the speed loop's gain on the platform's pitch sigma (voltage -pitch_gain sigma)",
            ),
            g(
                "pitch_rate_gain",
                "V s/rad",
                self.pitch_rate,
                -inf,
                (-20.0, 20.0),
                "the speed loop's gain on the pitch rate (voltage +pitch_rate_gain sigma')",
            ),
        ]
    }

    /// The gains `g` in the order of [`BaselineGains::gain_entries`].
    pub fn from_gains(g: &[Real]) -> Self {
        BaselineGains {
            k4: g[0],
            k5: g[1],
            yaw_integral: g[2],
            yaw_filter: g[3],
            speed: g[4],
            pitch: g[5],
            pitch_rate: g[6],
        }
    }

    /// Writes the gains in the order of [`BaselineGains::gain_entries`].
    pub fn write_gains(&self, out: &mut [Real]) {
        out[..7].copy_from_slice(&[
            self.k4,
            self.k5,
            self.yaw_integral,
            self.yaw_filter,
            self.speed,
            self.pitch,
            self.pitch_rate,
        ]);
    }
}

/// The Gyrowheel scenario.
#[derive(Clone, Debug)]
pub struct GyrowheelConfig {
    /// The physical parameters, each fixed or drawn per env, in the order of [`keys::PHYSICAL`].
    pub physical: [RandomizedParam; PHYSICAL_COUNT],
    /// IMU noise and biases: angle noise, rate noise, tilt bias, roll-rate bias, yaw-rate bias.
    pub imu: [RandomizedParam; 5],
    /// Encoder pulse angle (rad; 0: exact).
    pub pulse_angle: Real,
    /// Commanded speed range (m/s).
    pub speed_range: (Real, Real),
    /// Largest commanded yaw rate (rad/s).
    pub yaw_rate_max: Real,
    /// Command hold range (s).
    pub hold_range: (Real, Real),
    /// Start: tilt, tilt rate, speed.
    pub start_tilt: Real,
    /// See `start_tilt`.
    pub start_tilt_rate: Real,
    /// See `start_tilt`.
    pub start_speed: Real,
    /// Timing.
    pub episode: Episode,
    /// Integration.
    pub integration: Integration,
    /// Fall angle (rad).
    pub fall_angle: Real,
    /// The housing's stop (rad).
    pub precession_limit: Real,
    /// Observation mode.
    pub obs_mode: ObsMode,
    /// Whether the previous action is observed.
    pub include_previous_action: bool,
    /// The reward.
    pub reward: RewardWeights,
    /// The baseline.
    pub baseline: BaselineGains,
}

impl Default for GyrowheelConfig {
    fn default() -> Self {
        <Self as crate::registry::TaskConfig>::from_table(&toml::Table::new()).expect("the defaults are valid")
    }
}

impl GyrowheelConfig {
    /// The robot of the parameters' means (or fixed values).
    pub fn nominal(&self) -> GyroParams {
        params_of(&self.physical.each_ref().map(|p| p.mean_or_value()))
    }
}

/// The largest `|h λ|` at which classical RK4 (the robot's integrator, fast or reference)
/// keeps a mode `λ` of the linearized robot from growing, with a margin: its stability region
/// reaches 2√2 on the imaginary axis and about 2.785 on the negative real one.
const RK4_STABLE_STEP: Real = 2.5;

/// The largest `|λ|` (1/s) of the linearized robot's modes (5.5), (5.9): lateral at rest and at
/// the wheel spin of 10 m/s, longitudinal; infinite when one is not finite.
fn fastest_mode(p: &GyroParams) -> Real {
    use crate::analysis::gyrowheel::{lateral_closed_form, longitudinal_closed_form};
    let lateral = |omega: Real| lateral_closed_form(p, omega).eigenvalues();
    let modes = lateral(0.0).into_iter().chain(lateral(10.0 / p.r)).chain(longitudinal_closed_form(p).eigenvalues());
    modes.map(|l| l.norm()).fold(0.0, |m: Real, x| if x.is_finite() { m.max(x) } else { Real::INFINITY })
}

/// Refuses an integrator step with which RK4 would blow up on the nominal robot's fastest mode
/// (a stiff robot: a fast rotor, a light body), naming the key to change and the value needed.
///
/// The fastest mode is taken over the nominal robot and over each drawn parameter at either
/// end of its reach (a normal's mean ± eight deviations, within the key's range), one at a
/// time: a rotor whose spin inertia is drawn wide is as stiff as its largest draw.
fn check_integrator_stability(r: &Reader, cfg: &GyrowheelConfig, nominal: &GyroParams) -> Result<()> {
    let values: [Real; PHYSICAL_COUNT] = cfg.physical.each_ref().map(|p| p.mean_or_value());
    let mut rho = fastest_mode(nominal);
    for (i, p) in cfg.physical.iter().enumerate() {
        if p.is_fixed() {
            continue;
        }
        let range = p.range();
        let (lo, hi) = match p.dist {
            crate::config::ParamDist::Normal { mean, std } => {
                (range.nearest_inside(mean - 8.0 * std), range.nearest_inside(mean + 8.0 * std))
            }
            ref other => other.bounds(&range),
        };
        for v in [lo, hi] {
            let mut at = values;
            at[i] = v;
            rho = rho.max(fastest_mode(&params_of(&at)));
        }
    }
    let why = |h: Real| {
        format!(
            "a step of at most {RK4_STABLE_STEP}/|λ| = {:.3e} s: the linearized robot's fastest mode has |λ| = {rho:.3e} 1/s, \
             and RK4 with the step of {h:.3e} s would diverge",
            RK4_STABLE_STEP / rho
        )
    };
    match cfg.integration {
        Integration::Fast { substeps } => {
            let h = cfg.episode.control_period / substeps as Real;
            if !(h * rho <= RK4_STABLE_STEP) {
                let needed = (cfg.episode.control_period * rho / RK4_STABLE_STEP).ceil();
                let hint = if needed <= 10_000.0 {
                    format!("at least {needed} substeps")
                } else {
                    "more than 10000 substeps: the robot's parameters are out of scale".into()
                };
                return Err(r.invalid(&SUBSTEPS, substeps, format!("{hint} ({})", why(h))));
            }
        }
        Integration::Reference { max_step } => {
            let h = max_step.min(cfg.episode.control_period);
            if !(h * rho <= RK4_STABLE_STEP) {
                return Err(r.invalid(&REFERENCE_STEP, max_step, why(h)));
            }
        }
    }
    Ok(())
}

impl crate::registry::TaskConfig for GyrowheelConfig {
    fn from_table(table: &toml::Table) -> Result<Self> {
        let r = Reader::new(table);
        let p = |s: &'static KeySpec| -> Result<RandomizedParam> { Ok(RandomizedParam { spec: s, dist: r.param(s)? }) };
        let mut physical = Vec::with_capacity(PHYSICAL_COUNT);
        for s in PHYSICAL {
            physical.push(p(s)?);
        }
        let physical: [RandomizedParam; PHYSICAL_COUNT] = physical.try_into().expect("the table's length");
        crate::config::check_in_scale(&r, &physical)?;
        let nominal = params_of(&physical.each_ref().map(|p| p.mean_or_value()));
        if nominal.a >= nominal.r {
            return Err(r.invalid(
                &A,
                nominal.a,
                format!("below the wheel's radius ({} m): the platform hangs inside the wheel", nominal.r),
            ));
        }
        if nominal.r2 + nominal.r3 >= nominal.r {
            return Err(r.invalid(
                &R2,
                nominal.r2,
                format!("r2 + r3 below the wheel's radius ({} m): the pinion sits inside the wheel", nominal.r),
            ));
        }
        let speed_range = (r.real(&SPEED_MIN)?, r.real(&SPEED_MAX)?);
        if speed_range.1 < speed_range.0 {
            return Err(r.invalid(
                &SPEED_MAX,
                speed_range.1,
                format!("at least command.speed_min ({})", speed_range.0),
            ));
        }
        let hold_range = (r.real(&HOLD_MIN)?, r.real(&HOLD_MAX)?);
        if hold_range.1 < hold_range.0 {
            return Err(r.invalid(&HOLD_MAX, hold_range.1, format!("at least command.hold_min ({})", hold_range.0)));
        }
        let integration = Integration::read(&r, &SUBSTEPS, &INTEGRATOR, &REFERENCE_STEP)?;
        let cfg = GyrowheelConfig {
            physical,
            imu: [p(&ANGLE_NOISE)?, p(&RATE_NOISE)?, p(&TILT_BIAS)?, p(&ROLL_RATE_BIAS)?, p(&YAW_RATE_BIAS)?],
            pulse_angle: r.real(&PULSE)?,
            speed_range,
            yaw_rate_max: r.real(&YAW_MAX)?,
            hold_range,
            start_tilt: r.real(&START_TILT)?,
            start_tilt_rate: r.real(&START_TILT_RATE)?,
            start_speed: r.real(&START_SPEED)?,
            episode: Episode::read(&r, &CONTROL_PERIOD, &TIME_LIMIT)?,
            integration,
            fall_angle: r.real(&FALL_ANGLE)?,
            precession_limit: r.real(&PRECESSION_LIMIT)?,
            obs_mode: match r.choice(&OBS_MODE)? {
                "privileged" => ObsMode::Privileged,
                "full" => ObsMode::Full,
                _ => ObsMode::Sensors,
            },
            include_previous_action: r.bool(&OBS_PREV_ACTION)?,
            reward: RewardWeights {
                alive: r.real(&REWARD_ALIVE)?,
                speed: r.real(&REWARD_SPEED)?,
                yaw_rate: r.real(&REWARD_YAW)?,
                tilt: r.real(&REWARD_TILT)?,
                effort: r.real(&REWARD_EFFORT)?,
                fall: r.real(&REWARD_FALL)?,
            },
            baseline: BaselineGains {
                k4: r.real(&K4)?,
                k5: r.real(&K5)?,
                yaw_integral: r.real(&YAW_INTEGRAL)?,
                yaw_filter: r.real(&YAW_FILTER)?,
                speed: r.real(&SPEED_GAIN)?,
                pitch: r.real(&PITCH_GAIN)?,
                pitch_rate: r.real(&PITCH_RATE_GAIN)?,
            },
        };
        if cfg.start_tilt >= cfg.fall_angle {
            return Err(r.invalid(
                &START_TILT,
                cfg.start_tilt,
                format!("below task.fall_angle ({} rad): the robot would start fallen", cfg.fall_angle),
            ));
        }
        check_integrator_stability(&r, &cfg, &nominal)?;
        r.finish()?;
        Ok(cfg)
    }

    fn sections() -> &'static [KeySection] {
        &SECTIONS
    }
}
