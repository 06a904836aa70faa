//! Equations of motion, each written once as the derivative of its state, with the integrators
//! that advance them over a control period.
//!
//! * [`DriveParams`], [`DriveState`], [`derivative`]: the two-wheeled robot with DC motors of
//!   §2.2, (2.19) and (2.25)–(2.28).
//! * [`DriveStepper`]: its exponential Runge–Kutta integrator (see the module docs there).
//! * [`tricycle`]: the tricycle with a caster wheel of §2.1, its Maggi equations (2.8) and the
//!   dimensionless free motion (2.13)–(2.16) with its singular points.
//! * [`gyrowheel`]: the single-wheel robot with a gyroscopic stabilizer of §5, its nonlinear
//!   equations derived by Kane's method (`env-core/derive/gyrowheel.py`), and its RK4 stepper.

mod drive;
mod drive_params;
mod drive_stepper;
pub mod gyrowheel;
pub mod tricycle;

pub use drive::{
    DRIVE_STATE_DIM, DRIVE_STATE_NAMES, DriveInput, DriveState, consistent_currents, derivative, reduced_currents,
};
pub use drive_params::{DRIVE_PARAM_DIM, DRIVE_PARAM_NAMES, DriveParams};
pub use drive_stepper::{DriveStepper, GROUP, GroupPoses, Robots, StepElectrics};
