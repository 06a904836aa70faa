//! Linear models of an env's own dynamics, for control engineers: `ẋ = A (x − x0) + B (u − u0)`,
//! `y − y0 = C (x − x0) + D (u − u0)`, from the same derivative the simulator integrates,
//! linearized numerically ([`crate::analysis::jacobians_scaled`]: fourth-order central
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

/// Central-difference Jacobians of `f` at `x0`, `u0` with dynamic sizes (as
/// [`crate::analysis::jacobians_scaled`]: the fourth-order stencil, steps relative to the
/// components with floors `x_scale`, `u_scale`). Row-major `(∂f/∂x, ∂f/∂u)`.
pub fn jacobians_dyn(
    f: impl Fn(&[Real], &[Real]) -> Vec<Real>,
    x0: &[Real],
    u0: &[Real],
    x_scale: &[Real],
    u_scale: &[Real],
) -> (Vec<Real>, Vec<Real>) {
    let n_out = f(x0, u0).len();
    let h_of = |v: Real, s: Real| Real::EPSILON.powf(0.2) * v.abs().max(s);
    let column = |g: &dyn Fn(Real) -> Vec<Real>, h: Real| -> Vec<Real> {
        let (p1, m1, p2, m2) = (g(h), g(-h), g(2.0 * h), g(-2.0 * h));
        (0..n_out).map(|i| (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * h)).collect()
    };
    let (n, m) = (x0.len(), u0.len());
    let mut jx = vec![0.0; n_out * n];
    for j in 0..n {
        let g = |d: Real| {
            let mut x = x0.to_vec();
            x[j] += d;
            f(&x, u0)
        };
        let col = column(&g, h_of(x0[j], x_scale[j]));
        for i in 0..n_out {
            jx[i * n + j] = col[i];
        }
    }
    let mut ju = vec![0.0; n_out * m];
    for j in 0..m {
        let g = |d: Real| {
            let mut u = u0.to_vec();
            u[j] += d;
            f(x0, &u)
        };
        let col = column(&g, h_of(u0[j], u_scale[j]));
        for i in 0..n_out {
            ju[i * m + j] = col[i];
        }
    }
    (jx, ju)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobians_of_a_known_function() {
        // f = (x0² + 3 u0, sin x1 · u1)
        let f = |x: &[Real], u: &[Real]| vec![x[0] * x[0] + 3.0 * u[0], x[1].sin() * u[1]];
        let (jx, ju) = jacobians_dyn(f, &[2.0, 0.5], &[1.0, -2.0], &[1.0, 1.0], &[1.0, 1.0]);
        let want_x = [4.0, 0.0, 0.0, 0.5f64.cos() * -2.0];
        let want_u = [3.0, 0.0, 0.0, 0.5f64.sin()];
        for (g, w) in jx.iter().zip(want_x).chain(ju.iter().zip(want_u)) {
            assert!((g - w).abs() < 1e-10, "{g} vs {w}");
        }
    }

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
