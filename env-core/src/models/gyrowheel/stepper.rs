//! Integrating the gyrowheel over a control period.
//!
//! The fast integrator is classical RK4 at `substeps` equal steps per control period. The
//! stiffest motion is the gyroscope's nutation, a pure oscillation at about
//! `H/√(a11 a3)` (143 rad/s for the proposed robot): RK4 is stable up to `|λh| < 2.83` and
//! damps an oscillation by `(λh)⁶/144` per step. At the default 10 ms period and 5 substeps
//! (`h` = 2 ms, `λh` = 0.29) the nutation loses 4e-6 of its amplitude per step, and the
//! integrator is fourth-order accurate in every state (the tests measure both against a
//! high-accuracy reference).

use super::{Bodies, GyroInput, GyroParams, GyroState, derivative};
use crate::math::Real;

/// How the gyrowheel is integrated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GyroIntegrator {
    /// Classical RK4 at this many equal steps per control period.
    Rk4 {
        /// Steps per control period (≥ 1).
        substeps: u32,
    },
    /// Classical RK4 at steps of at most `max_step` (s): slow, for checking the fast one.
    Reference {
        /// Longest step (s).
        max_step: Real,
    },
}

/// The gyrowheel's parameters with its integrator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GyroStepper {
    /// The robot.
    pub params: GyroParams,
    /// The values the equations use, from `params`.
    pub bodies: Bodies,
    /// The integrator.
    pub integrator: GyroIntegrator,
}

impl GyroStepper {
    /// A stepper for `params`.
    pub fn new(params: GyroParams, integrator: GyroIntegrator) -> Self {
        GyroStepper { params, bodies: params.bodies(), integrator }
    }

    /// The derivative of `s` under `input`.
    #[inline]
    pub fn derivative(&self, s: &GyroState, input: &GyroInput) -> GyroState {
        derivative(&self.params, &self.bodies, s, input)
    }

    /// Advances `s` by `dt` under the constant `input`.
    pub fn step(&self, s: &mut GyroState, input: &GyroInput, dt: Real) {
        let n = match self.integrator {
            GyroIntegrator::Rk4 { substeps } => substeps.max(1),
            GyroIntegrator::Reference { max_step } => (dt / max_step).ceil().max(1.0) as u32,
        };
        let h = dt / n as Real;
        for _ in 0..n {
            self.rk4(s, input, h);
        }
    }

    /// One classical RK4 step of length `h` (the lane kernel's `f64` instance).
    #[inline]
    pub fn rk4(&self, s: &mut GyroState, input: &GyroInput, h: Real) {
        let (bodies, motors) = self.lane_values();
        super::lanes::rk4::<Real>(&super::lanes::LaneModel { bodies, motors }, s, &[input.voltage, input.torque], h);
    }
}
