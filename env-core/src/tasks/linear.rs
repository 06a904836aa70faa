//! Linear models of an env's own dynamics, for control engineers: `ẋ = A (x − x0) + B (u − u0)`,
//! `y − y0 = C (x − x0) + D (u − u0)`, from the same derivative the simulator integrates,
//! linearized numerically ([`crate::analysis::jacobians_dyn`]: fourth-order central
//! differences, good to about 1e-10 relative for these smooth models) about the env's current
//! state or a named equilibrium.
//!
//! Inputs are physical (volts, newton metres), in the order of the env's actions, with the
//! scale that maps an action of 1 to them ([`LinearModel::action_scale`]); outputs are the
//! noise-free sensor readings the env's observations are made of.

use crate::math::Real;

/// Where to linearize.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OperatingPoint {
    /// The env's current state, with the input of its last action held.
    Current,
    /// A named equilibrium of the env's model at a forward speed (m/s): `"straight"` (the
    /// two-wheeled robot's steady straight motion (2.36)) or `"upright"` (the gyrowheel's
    /// (5.2)).
    Equilibrium {
        /// The equilibrium's name.
        name: &'static str,
        /// Its forward speed (m/s).
        speed: Real,
    },
}

impl OperatingPoint {
    /// From the Python-facing name (`"current"` or one of `equilibria`) and an optional speed
    /// (default 0 for an equilibrium; refused for `"current"`).
    pub fn parse(about: &str, speed: Option<Real>, equilibria: &[&'static str]) -> Result<Self, String> {
        if about == "current" {
            if speed.is_some() {
                return Err("linearize: `speed` goes with an equilibrium, not with about=\"current\"".into());
            }
            return Ok(OperatingPoint::Current);
        }
        match equilibria.iter().find(|e| **e == about) {
            Some(name) => {
                let speed = speed.unwrap_or(0.0);
                if !speed.is_finite() {
                    return Err(format!("linearize: speed must be finite, not {speed}"));
                }
                Ok(OperatingPoint::Equilibrium { name, speed })
            }
            None => {
                let mut names = vec!["\"current\"".to_string()];
                names.extend(equilibria.iter().map(|e| format!("\"{e}\"")));
                Err(format!("linearize: unknown operating point {about:?}; this environment has {}", names.join(", ")))
            }
        }
    }
}

/// A linear(ized) model of one env: matrices row-major, with the names of the states, inputs
/// and outputs and the operating point.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinearModel {
    /// The state's entries (SI units), `n` of them.
    pub state_names: Vec<String>,
    /// The inputs, `m`, in the order of the env's actions (physical units).
    pub input_names: Vec<String>,
    /// The outputs, `p`: noise-free sensor readings.
    pub output_names: Vec<String>,
    /// `A` (n × n), row-major.
    pub a: Vec<Real>,
    /// `B` (n × m).
    pub b: Vec<Real>,
    /// `C` (p × n).
    pub c: Vec<Real>,
    /// `D` (p × m).
    pub d: Vec<Real>,
    /// The operating point's state.
    pub x0: Vec<Real>,
    /// Its input.
    pub u0: Vec<Real>,
    /// Its outputs.
    pub y0: Vec<Real>,
    /// The physical input of an action of 1, per input (`u = action · scale`).
    pub action_scale: Vec<Real>,
    /// What it was linearized about (`"current"`, `"straight"`, `"upright"`).
    pub about: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn operating_points_parse_with_clear_errors() {
        let eq = ["straight"];
        assert_eq!(OperatingPoint::parse("current", None, &eq).unwrap(), OperatingPoint::Current);
        assert_eq!(
            OperatingPoint::parse("straight", Some(0.5), &eq).unwrap(),
            OperatingPoint::Equilibrium { name: "straight", speed: 0.5 }
        );
        let e = OperatingPoint::parse("upright", None, &eq).unwrap_err();
        assert!(e.contains("\"current\", \"straight\""), "{e}");
        assert!(OperatingPoint::parse("current", Some(1.0), &eq).unwrap_err().contains("speed"));
        assert!(OperatingPoint::parse("straight", Some(f64::NAN), &eq).unwrap_err().contains("finite"));
    }
}
