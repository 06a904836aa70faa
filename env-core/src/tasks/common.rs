//! What every task shares: the `[task]` keys of episode timing and integration, declared once
//! (each task picks its defaults), and the helper that declares a space entry.
//!
//! Every environment has `task.control_period` and `task.time_limit`; an environment whose
//! robot is integrated as an ODE has `task.substeps`, `task.integrator` and
//! `task.reference_step` too, with the same names, docs and checks everywhere.

use crate::config::{ConfigError, KeySpec, Range, Reader};
use crate::math::Real;
use crate::tasks::SpaceEntry;

type Result<T> = std::result::Result<T, ConfigError>;

/// `task.control_period` with the task's default (s): the time between actions.
pub const fn control_period_key(default: Real) -> KeySpec {
    KeySpec::real("task.control_period", default, Range::open_closed(0.0, 1.0))
        .unit("s")
        .doc("Time between actions; the action is held constant over it (zero-order hold).")
}

/// `task.time_limit` with the task's default (s): the episode length before truncation.
pub const fn time_limit_key(default: Real) -> KeySpec {
    KeySpec::real("task.time_limit", default, Range::positive())
        .unit("s")
        .doc("Episode length: the episode is truncated after this much simulated time.")
}

/// `task.substeps`: integrator steps per control period (`doc` names the integrator).
pub const fn substeps_key(default: i64, doc: &'static str) -> KeySpec {
    KeySpec::int("task.substeps", default, 1, 10_000).doc(doc)
}

/// `task.integrator`: the fast integrator of the robot or the `reference` one (`options` lists
/// both, the fast one first; `doc` says what they are).
pub const fn integrator_key(options: &'static [&'static str], doc: &'static str) -> KeySpec {
    KeySpec::choice("task.integrator", options[0], options).doc(doc)
}

/// `task.reference_step`: the longest step of the `reference` integrator (s).
pub const fn reference_step_key(default: Real, doc: &'static str) -> KeySpec {
    KeySpec::real("task.reference_step", default, Range::positive()).unit("s").doc(doc)
}

/// The name of the reference choice of `task.integrator`.
pub const REFERENCE_INTEGRATOR: &str = "reference";

/// Episode timing, as read from `task.control_period` and `task.time_limit`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Episode {
    /// Control period T (s).
    pub control_period: Real,
    /// Time limit (s), at least one control period.
    pub time_limit: Real,
}

impl Episode {
    /// Reads the two keys, checking that the time limit is at least one control period.
    pub fn read(r: &Reader, control_period: &'static KeySpec, time_limit: &'static KeySpec) -> Result<Self> {
        let period = r.real(control_period)?;
        let limit = r.real(time_limit)?;
        if limit < period {
            return Err(ConfigError::InvalidValue {
                path: time_limit.path.into(),
                value: limit.to_string(),
                expected: format!("at least one control period ({period} s)"),
            });
        }
        Ok(Episode { control_period: period, time_limit: limit })
    }

    /// Steps after which an episode is truncated: the time limit in control periods, rounded
    /// up (a limit within 1e-9 of a whole number of periods is that number).
    pub fn max_steps(&self) -> u64 {
        ((self.time_limit / self.control_period) - 1e-9).ceil().max(1.0) as u64
    }
}

/// How a robot's ODE is integrated over a control period.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Integration {
    /// The robot's own fast integrator with this many substeps per control period.
    Fast {
        /// Substeps per control period (≥ 1).
        substeps: u32,
    },
    /// Classical RK4 on the model's derivative at steps of at most `max_step` (s): slow, for
    /// checking the fast integrator's accuracy in any scenario.
    Reference {
        /// Longest step (s).
        max_step: Real,
    },
}

impl Integration {
    /// Reads `task.substeps`, `task.integrator` and `task.reference_step`.
    pub fn read(
        r: &Reader,
        substeps: &'static KeySpec,
        integrator: &'static KeySpec,
        reference_step: &'static KeySpec,
    ) -> Result<Self> {
        let n = r.int(substeps)? as u32;
        let step = r.real(reference_step)?;
        Ok(if r.choice(integrator)? == REFERENCE_INTEGRATOR {
            Integration::Reference { max_step: step }
        } else {
            Integration::Fast { substeps: n }
        })
    }
}

/// One space entry: name, SI unit (`""` if dimensionless), bounds and a one-line meaning.
pub fn entry(name: impl Into<String>, unit: &'static str, low: f32, high: f32, doc: impl Into<String>) -> SpaceEntry {
    SpaceEntry { name: name.into(), unit, low, high, doc: doc.into() }
}

/// Sets what `slot` points to: in place when this is its only reference (an env's own
/// parameters redrawn at an autoreset allocate nothing), else by a new allocation.
pub(crate) fn set_own<T>(slot: &mut std::sync::Arc<T>, value: T) {
    match std::sync::Arc::get_mut(slot) {
        Some(own) => *own = value,
        None => *slot = std::sync::Arc::new(value),
    }
}

/// A noise-free sensor reading of the two-wheeled robot as a function of its state, for
/// [`drive_linear_model`]: its name and the function.
pub(crate) type DriveOutput<'a> = (String, Box<dyn Fn(&crate::models::DriveState) -> Real + 'a>);

/// The two-wheeled robot's linear model ([`crate::tasks::linear`]) about `s0` under `u0`: the
/// states `x, y, heading, speed, yaw_rate` and, with the full motor model (2.25), the two
/// currents; the inputs `voltage_right, voltage_left` (an action of 1 is the battery's
/// voltage); the outputs the wheel speeds `r φ̇` as the encoders read them, then `extra`.
pub(crate) fn drive_linear_model(
    p: &crate::models::DriveParams,
    s0: &crate::models::DriveState,
    u0: &crate::models::DriveInput,
    extra: &[DriveOutput<'_>],
    about: &str,
) -> crate::tasks::LinearModel {
    use crate::models::{DriveInput, DriveState, derivative};
    let full = !p.reduced;
    let mut state_names: Vec<String> = ["x", "y", "heading", "speed", "yaw_rate"].map(String::from).to_vec();
    if full {
        state_names.extend(["current_right", "current_left"].map(String::from));
    }
    let pack = |s: &DriveState| {
        let mut v = vec![s.x, s.y, s.heading, s.speed, s.yaw_rate];
        if full {
            v.extend([s.current_right, s.current_left]);
        }
        v
    };
    let unpack = |x: &[Real]| {
        let mut s = DriveState { x: x[0], y: x[1], heading: x[2], speed: x[3], yaw_rate: x[4], ..*s0 };
        if full {
            s.current_right = x[5];
            s.current_left = x[6];
        }
        s
    };
    let input = |u: &[Real]| DriveInput { voltage_right: u[0], voltage_left: u[1] };
    let x0 = pack(s0);
    let u0v = vec![u0.voltage_right, u0.voltage_left];
    let dynamics = |x: &[Real], u: &[Real]| pack(&derivative(p, &unpack(x), input(u)));
    let outputs = |x: &[Real], u: &[Real]| {
        let s = unpack(x);
        let d = derivative(p, &s, input(u));
        let mut y = vec![p.wheel_radius * d.wheel_angle_right, p.wheel_radius * d.wheel_angle_left];
        y.extend(extra.iter().map(|(_, f)| f(&s)));
        y
    };
    let mut scale = vec![1.0; x0.len()];
    scale[3] = 0.1;
    scale[4] = 0.1;
    let u_scale = [1.0, 1.0];
    let (a, b) = crate::analysis::jacobians_dyn(dynamics, &x0, &u0v, &scale, &u_scale);
    let (c, d) = crate::analysis::jacobians_dyn(outputs, &x0, &u0v, &scale, &u_scale);
    let mut output_names = vec!["wheel_speed_right".to_string(), "wheel_speed_left".to_string()];
    output_names.extend(extra.iter().map(|(n, _)| n.clone()));
    crate::tasks::LinearModel {
        state_names,
        input_names: vec!["voltage_right".into(), "voltage_left".into()],
        output_names,
        a,
        b,
        c,
        d,
        y0: outputs(&x0, &u0v),
        x0,
        u0: u0v,
        action_scale: vec![p.battery_voltage; 2],
        about: about.into(),
    }
}

/// The two-wheeled robot's state feedback coordinates: those of [`drive_linear_model`] about
/// `straight` (`x, y, heading, speed, yaw_rate` and, with the full motor model, the currents),
/// `doc` saying what the path is.
pub(crate) fn drive_feedback_spec(reduced: bool, doc: &'static str) -> crate::tasks::FeedbackSpec {
    let mut state_names: Vec<String> = ["x", "y", "heading", "speed", "yaw_rate"].map(String::from).to_vec();
    if !reduced {
        state_names.extend(["current_right", "current_left"].map(String::from));
    }
    crate::tasks::FeedbackSpec {
        about: "straight",
        state_names,
        input_names: vec!["voltage_right".into(), "voltage_left".into()],
        doc,
    }
}

/// The two-wheeled robot's `x − x*` about steady straight motion (2.36) at `speed` along its
/// path, in the path's frame at the nearest point: `x` along the path is the equilibrium's
/// own (error 0), `y` the signed distance from the path (positive to the left), `heading` the
/// heading error, then speed, yaw rate and currents less their steady values; `u*` the
/// steady voltages; the battery's voltage as the scale.
pub(crate) fn drive_feedback_error(
    p: &crate::models::DriveParams,
    s: &crate::models::DriveState,
    lateral: Real,
    heading_error: Real,
    speed: Real,
    out: &mut crate::tasks::FeedbackPoint,
) {
    let (s0, u0) = crate::analysis::straight_motion(p, speed);
    out.dx[..5].copy_from_slice(&[0.0, lateral, heading_error, s.speed - s0.speed, s.yaw_rate]);
    if !p.reduced {
        out.dx[5] = s.current_right - s0.current_right;
        out.dx[6] = s.current_left - s0.current_left;
    }
    out.u_star[..2].copy_from_slice(&[u0.voltage_right, u0.voltage_left]);
    out.scale[..2].copy_from_slice(&[p.battery_voltage; 2]);
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD: KeySpec = control_period_key(0.01);
    const LIMIT: KeySpec = time_limit_key(30.0);

    #[test]
    fn episode_steps_round_up_and_a_limit_below_one_period_is_refused() {
        let e =
            |text: &str| Episode::read(&Reader::new(crate::config::parse_toml(text, "t").unwrap()), &PERIOD, &LIMIT);
        assert_eq!(e("").unwrap().max_steps(), 3000);
        assert_eq!(e("[task]\ntime_limit = 0.025").unwrap().max_steps(), 3);
        assert_eq!(e("[task]\ntime_limit = 0.03").unwrap().max_steps(), 3);
        let m = e("[task]\ntime_limit = 0.001").unwrap_err().to_string();
        assert!(m.contains("task.time_limit") && m.contains("control period"), "{m}");
    }
}
