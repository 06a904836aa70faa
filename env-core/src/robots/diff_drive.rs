//! The two-wheeled robot with two DC motors of §2.2 as a scenario configures it: the `[robot]`,
//! `[motor]` and `[encoder]` keys, their distributions, the integration keys of `[task]`, and
//! the integrator built from a parameter set. LineFollow and Snake drive this same robot with
//! the same keys, docs and checks.

use crate::config::{ConfigError, KeySection, KeySpec, ParamDist, RandomizedParam, Range, Reader, physical_key};
use crate::math::Real;
use crate::models::{DRIVE_PARAM_DIM, DRIVE_PARAM_NAMES, DriveParams, DriveStepper};
use crate::sensors::EncoderSpec;
use crate::tasks::common::{Integration, integrator_key, reference_step_key, substeps_key};
use rand::Rng;

type Result<T> = std::result::Result<T, ConfigError>;

/// Key specs of the diff-drive robot.
pub mod keys {
    use super::*;

    physical_key!(
        PLATFORM_MASS,
        "robot.platform_mass",
        7.0,
        Range::positive(),
        "kg",
        "m1 (2.20)",
        "Platform mass (chassis, battery, electronics) without the drive wheels."
    );
    physical_key!(
        PLATFORM_INERTIA,
        "robot.platform_inertia",
        0.1372,
        Range::non_negative(),
        "kg m^2",
        "J1 (2.20)",
        "Platform inertia about the vertical through its own centre of mass."
    );
    physical_key!(
        COM_OFFSET,
        "robot.com_offset",
        -0.08,
        Range::any(),
        "m",
        "a (2.20)",
        "Signed x1-coordinate of the platform centre of mass, positive ahead of the drive axle; the paper's fig. 2.1 robot has a < 0."
    );
    physical_key!(
        WHEEL_MASS,
        "robot.wheel_mass",
        0.4,
        Range::non_negative(),
        "kg",
        "m_k (2.20)",
        "Mass of one drive wheel with its motor rotor and gear."
    );
    physical_key!(
        WHEEL_INERTIA_AXLE,
        "robot.wheel_inertia_axle",
        0.00084375,
        Range::non_negative(),
        "kg m^2",
        "J_ky (2.20)",
        "Inertia of one drive wheel about its axle."
    );
    physical_key!(
        WHEEL_INERTIA_VERTICAL,
        "robot.wheel_inertia_vertical",
        0.000421875,
        Range::non_negative(),
        "kg m^2",
        "J_kz (2.20)",
        "Inertia of one drive wheel about the vertical through its centre."
    );
    physical_key!(
        HALF_TRACK,
        "robot.half_track",
        0.17,
        Range::positive(),
        "m",
        "l (2.1)",
        "Half the track: distance from the axle midpoint A to each wheel."
    );
    physical_key!(WHEEL_RADIUS, "robot.wheel_radius", 0.075, Range::positive(), "m", "r (2.1)", "Drive wheel radius.");
    physical_key!(
        VISCOUS_FRICTION,
        "robot.viscous_friction",
        0.0,
        Range::non_negative(),
        "N m s/rad",
        "",
        "Viscous friction at each wheel axle (torque -b*phi_dot on each wheel); the paper has none."
    );
    physical_key!(
        GEAR_RATIO,
        "motor.gear_ratio",
        19.0,
        Range::positive(),
        "",
        "n (2.21)",
        "Gear ratio: motor turns per wheel turn."
    );
    physical_key!(
        MOTOR_CONSTANT,
        "motor.constant",
        0.045,
        Range::positive(),
        "N m/A",
        "c (2.21)",
        "Motor torque constant, equal to the back-EMF constant in V s/rad."
    );
    physical_key!(
        RESISTANCE,
        "motor.resistance",
        1.9,
        Range::positive(),
        "ohm",
        "R (2.22)",
        "Armature resistance of each motor."
    );
    physical_key!(
        INDUCTANCE,
        "motor.inductance",
        0.0006,
        Range::positive(),
        "H",
        "L (2.21)",
        "Armature inductance of each motor (unused by the reduced model)."
    );
    physical_key!(
        ROTOR_INERTIA,
        "motor.rotor_inertia",
        1.2e-6,
        Range::non_negative(),
        "kg m^2",
        "J_ry (2.20)",
        "Motor rotor inertia about its axis; reflected to the wheel as n^2 J_ry."
    );
    physical_key!(
        BATTERY_VOLTAGE,
        "motor.battery_voltage",
        24.0,
        Range::positive(),
        "V",
        "",
        "Battery voltage: each motor voltage saturates at plus or minus this value, and an action of 1 applies it."
    );
    /// Which drive model to integrate.
    pub const MODEL: KeySpec = KeySpec::choice("motor.model", "full", &["full", "reduced"])
        .doc("`full`: currents are states, (2.25). `reduced`: the L -> 0 limit (2.27)-(2.28), currents algebraic.");

    /// All `[robot]`/`[motor]` keys.
    pub const DRIVE: &[&KeySpec] = &[
        &PLATFORM_MASS,
        &PLATFORM_INERTIA,
        &COM_OFFSET,
        &WHEEL_MASS,
        &WHEEL_INERTIA_AXLE,
        &WHEEL_INERTIA_VERTICAL,
        &HALF_TRACK,
        &WHEEL_RADIUS,
        &VISCOUS_FRICTION,
        &GEAR_RATIO,
        &MOTOR_CONSTANT,
        &RESISTANCE,
        &INDUCTANCE,
        &ROTOR_INERTIA,
        &BATTERY_VOLTAGE,
        &MODEL,
    ];

    /// Encoder pulse angle.
    pub const PULSE_ANGLE: KeySpec =
        KeySpec::real("encoder.pulse_angle", std::f64::consts::PI / 1024.0, Range::positive())
            .unit("rad")
            .symbol("Delta_phi (4.13)")
            .doc("Wheel rotation per encoder pulse; the paper's encoders have pi/1024.");
    physical_key!(
        ENC_SCALE_RIGHT,
        "encoder.scale_right",
        1.0,
        Range::any(),
        "",
        "k_r (4.2)",
        "Scale factor of the right wheel's measured speed."
    );
    physical_key!(
        ENC_BIAS_RIGHT,
        "encoder.bias_right",
        0.0,
        Range::any(),
        "m/s",
        "Delta_r (4.2)",
        "Bias of the right wheel's measured speed."
    );
    physical_key!(
        ENC_SCALE_LEFT,
        "encoder.scale_left",
        1.0,
        Range::any(),
        "",
        "k_l (4.2)",
        "Scale factor of the left wheel's measured speed."
    );
    physical_key!(
        ENC_BIAS_LEFT,
        "encoder.bias_left",
        0.0,
        Range::any(),
        "m/s",
        "Delta_l (4.2)",
        "Bias of the left wheel's measured speed."
    );
    /// Encoder read-out range.
    pub const ENC_MAX_SPEED: KeySpec = KeySpec::real("encoder.max_speed", 5.0, Range::positive())
        .unit("m/s")
        .doc("Range of the measured wheel speeds: readings are clipped to plus or minus this.");
    /// All `[encoder]` keys.
    pub const ENCODER: &[&KeySpec] =
        &[&PULSE_ANGLE, &ENC_SCALE_RIGHT, &ENC_BIAS_RIGHT, &ENC_SCALE_LEFT, &ENC_BIAS_LEFT, &ENC_MAX_SPEED];

    /// Integrator substeps.
    pub const SUBSTEPS: KeySpec = substeps_key(
        1,
        "Integrator substeps per control period (exponential RK4, exact in the stiff current dynamics; see env-core models::DriveStepper).",
    );
    /// Integrator choice.
    pub const INTEGRATOR: KeySpec = integrator_key(
        &["exponential", "reference"],
        "`exponential`: the fast exponential RK4 (ETDRK4) with `task.substeps`. `reference`: classical RK4 on the model's derivative at steps of `task.reference_step`, slow, for checking accuracy.",
    );
    /// Reference step.
    pub const REFERENCE_STEP: KeySpec =
        reference_step_key(5e-6, "Longest RK4 step of the `reference` integrator; keep it well below L/R.");
    /// The integration keys of `[task]`.
    pub const INTEGRATION: &[&KeySpec] = &[&SUBSTEPS, &INTEGRATOR, &REFERENCE_STEP];

    /// The documentation sections of the robot's keys (the integration keys are documented
    /// with the task's other `[task]` keys).
    pub const SECTIONS: [KeySection; 2] = [
        KeySection { title: "`[robot]`, `[motor]`", what: "The drive model of §2.2, (2.20)–(2.28).", keys: DRIVE },
        KeySection { title: "`[encoder]`", what: "Wheel encoders and the measured speeds (4.2).", keys: ENCODER },
    ];
}

use keys::*;

/// The drive parameters, each fixed or drawn per env at reset.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveParamDists {
    params: Vec<RandomizedParam>,
    /// Whether to integrate the reduced model (2.27)–(2.28).
    pub reduced: bool,
}

/// The drive keys in the order of [`crate::models::DRIVE_PARAM_NAMES`] (a test checks it).
const DRIVE_ORDER: [&KeySpec; DRIVE_PARAM_DIM] = [
    &PLATFORM_MASS,
    &PLATFORM_INERTIA,
    &COM_OFFSET,
    &WHEEL_MASS,
    &WHEEL_INERTIA_AXLE,
    &WHEEL_INERTIA_VERTICAL,
    &ROTOR_INERTIA,
    &HALF_TRACK,
    &WHEEL_RADIUS,
    &GEAR_RATIO,
    &MOTOR_CONSTANT,
    &RESISTANCE,
    &INDUCTANCE,
    &BATTERY_VOLTAGE,
    &VISCOUS_FRICTION,
];

impl DriveParamDists {
    /// Draws one parameter set (the fixed ones draw nothing from `rng`).
    pub fn sample(&self, rng: &mut impl Rng) -> DriveParams {
        let mut v = [0.0; DRIVE_PARAM_DIM];
        for (slot, p) in v.iter_mut().zip(&self.params) {
            *slot = p.sample(rng);
        }
        DriveParams::from_array(v, self.reduced)
    }

    /// The representative parameter set (fixed values, distribution means).
    pub fn nominal(&self) -> DriveParams {
        let mut v = [0.0; DRIVE_PARAM_DIM];
        for (slot, p) in v.iter_mut().zip(&self.params) {
            *slot = p.mean_or_value();
        }
        DriveParams::from_array(v, self.reduced)
    }

    /// Whether every parameter is fixed.
    pub fn is_fixed(&self) -> bool {
        self.params.iter().all(|p| p.is_fixed())
    }

    /// Fixes a parameter set (no randomization).
    pub fn fixed(p: &DriveParams) -> Self {
        let v = p.to_array();
        DriveParamDists {
            params: DRIVE_ORDER
                .iter()
                .zip(v)
                .map(|(spec, x)| RandomizedParam { spec, dist: ParamDist::Fixed(x) })
                .collect(),
            reduced: p.reduced,
        }
    }
}

/// The wheel encoders, with randomizable scale and bias.
#[derive(Clone, Debug, PartialEq)]
pub struct EncoderConfig {
    /// Pulse angle (rad).
    pub pulse_angle: Real,
    /// `k_r`, `Δ_r`, `k_l`, `Δ_l` of (4.2).
    pub scale_right: RandomizedParam,
    /// See `scale_right`.
    pub bias_right: RandomizedParam,
    /// See `scale_right`.
    pub scale_left: RandomizedParam,
    /// See `scale_right`.
    pub bias_left: RandomizedParam,
    /// Read-out range (m/s).
    pub max_speed: Real,
}

impl EncoderConfig {
    /// Draws one encoder pair.
    pub fn sample(&self, rng: &mut impl Rng) -> EncoderSpec {
        EncoderSpec {
            pulse_angle: self.pulse_angle,
            scale_right: self.scale_right.sample(rng),
            bias_right: self.bias_right.sample(rng),
            scale_left: self.scale_left.sample(rng),
            bias_left: self.bias_left.sample(rng),
            max_speed: self.max_speed,
        }
    }
}

/// Names of the derived quantities of (2.25) and (2.34) in a `params()` read-out, after the
/// drive parameters ([`DRIVE_PARAM_NAMES`]), under the paper's symbols.
pub const DERIVED_PARAM_NAMES: [&str; 5] = ["m", "J", "T_h", "tau", "nu"];

/// Names of the encoder entries of a `params()` read-out.
pub const ENCODER_PARAM_NAMES: [&str; 4] =
    ["encoder_scale_right", "encoder_bias_right", "encoder_scale_left", "encoder_bias_left"];

/// The diff-drive robot of a scenario: its drive parameters and encoders (each value fixed or
/// drawn per env at reset) and how its motion is integrated.
#[derive(Clone, Debug, PartialEq)]
pub struct DiffDriveConfig {
    /// The drive model's parameters.
    pub drive: DriveParamDists,
    /// The encoders.
    pub encoder: EncoderConfig,
    /// The integrator.
    pub integration: Integration,
}

impl DiffDriveConfig {
    /// Reads the `[robot]`, `[motor]` and `[encoder]` keys and the integration keys of
    /// `[task]`; a parameter set that is no physical robot is refused.
    pub fn read(r: &Reader) -> Result<Self> {
        let p = |s: &'static KeySpec| -> Result<RandomizedParam> { Ok(RandomizedParam { spec: s, dist: r.param(s)? }) };
        let mut drive = Vec::with_capacity(DRIVE_ORDER.len());
        for s in DRIVE_ORDER {
            drive.push(p(s)?);
        }
        crate::config::check_in_scale(r, &drive)?;
        let reduced = r.choice(&MODEL)? == "reduced";
        let drive = DriveParamDists { params: drive, reduced };
        drive.nominal().validate().map_err(|e| ConfigError::InvalidValue {
            path: "robot".into(),
            value: "(the drive parameters)".into(),
            expected: format!("a physical robot: {e}"),
        })?;
        let encoder = EncoderConfig {
            pulse_angle: r.real(&PULSE_ANGLE)?,
            scale_right: p(&ENC_SCALE_RIGHT)?,
            bias_right: p(&ENC_BIAS_RIGHT)?,
            scale_left: p(&ENC_SCALE_LEFT)?,
            bias_left: p(&ENC_BIAS_LEFT)?,
            max_speed: r.real(&ENC_MAX_SPEED)?,
        };
        let integration = Integration::read(r, &SUBSTEPS, &INTEGRATOR, &REFERENCE_STEP)?;
        Ok(DiffDriveConfig { drive, encoder, integration })
    }

    /// The integrator for a parameter set over control periods of `control_period` (s).
    pub fn stepper(&self, params: DriveParams, control_period: Real) -> DriveStepper {
        match self.integration {
            Integration::Reference { max_step } => DriveStepper::reference(params, control_period, max_step),
            Integration::Fast { substeps } => DriveStepper::new(params, control_period, substeps),
        }
    }

    /// The names of the drive parameters and of the derived quantities in a `params()`
    /// read-out ([`write_drive_params`](Self::write_drive_params) writes them).
    pub fn drive_param_names() -> impl Iterator<Item = String> {
        DRIVE_PARAM_NAMES.iter().chain(&DERIVED_PARAM_NAMES).map(|s| s.to_string())
    }

    /// Writes a parameter set and its derived quantities ([`drive_param_names`] order) into
    /// the start of `out`; returns the number of entries written.
    ///
    /// [`drive_param_names`]: Self::drive_param_names
    pub fn write_drive_params(p: &DriveParams, out: &mut [Real]) -> usize {
        let mut drive = p.to_array();
        if p.reduced {
            drive[12] = 0.0; // the reduced model has no inductance
        }
        let derived = [p.mass(), p.inertia(), p.time_scale(), p.tau(), p.nu()];
        out[..drive.len()].copy_from_slice(&drive);
        out[drive.len()..drive.len() + derived.len()].copy_from_slice(&derived);
        drive.len() + derived.len()
    }

    /// Writes an encoder pair's drawn scale and bias values ([`ENCODER_PARAM_NAMES`] order).
    pub fn write_encoder_params(e: &EncoderSpec, out: &mut [Real]) -> usize {
        out[..4].copy_from_slice(&[e.scale_right, e.bias_right, e.scale_left, e.bias_left]);
        4
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn drive_keys_follow_the_model_parameter_order() {
        let names: Vec<&str> = DRIVE_ORDER.iter().map(|k| k.name()).collect();
        let expected: Vec<&str> = crate::models::DRIVE_PARAM_NAMES
            .iter()
            .map(|n| if *n == "motor_constant" { "constant" } else { n })
            .collect();
        assert_eq!(names, expected);
        let p = DriveParams::variant_b();
        assert_eq!(DriveParamDists::fixed(&p).nominal(), p);
    }

    #[test]
    fn every_key_is_documented_with_an_admissible_default() {
        let keys: Vec<&KeySpec> = [DRIVE, ENCODER, INTEGRATION].concat();
        let problems = crate::config::lint_specs(&keys);
        assert!(problems.is_empty(), "{problems:#?}");
    }
}
