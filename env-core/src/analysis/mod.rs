//! Analysis tools: reference integrations, linearization, controllability and observability.
//!
//! * [`rk4`], [`drive_reference`]: high-accuracy reference integration.
//! * [`jacobians`], [`linearize_drive`], [`linearize_lateral`] and their reduced-model
//!   variants: numerical linearization of any model, and of the drive model (2.25)/(2.28).
//! * [`dimensionless`]: the dimensionless model (2.34)–(2.35), its equilibria and stability
//!   (2.36)–(2.47), and the lateral controllability and observability with the ruler
//!   (2.48)–(2.56), in the digest's corrected forms.
//! * [`free_motion`]: long runs of (2.35), the limit cycles and irregular attractors of figs.
//!   2.8–2.12 with their Lyapunov exponents, and the bifurcation at `α = −ν`.
//! * [`navigation`]: the simulated experiments of §4: the ruler law's closed loop, the virtual
//!   ruler, dead reckoning against (4.14)–(4.15), the beacons mapped on a straight run.
//! * [`program`]: program (contour) motion of §3, (3.2)–(3.6), and the voltages that realize it
//!   from the reduced model (2.28).
//! * [`gyrowheel`]: the gyrowheel's nonlinear model linearized at (5.2) into the lateral (5.5)
//!   and longitudinal (5.9) systems, beside their closed forms.

pub mod dimensionless;
pub mod free_motion;
pub mod gyrowheel;
mod linearize;
pub mod navigation;
pub mod program;
mod reference;

pub use dimensionless::{controllability_matrix, observability_matrix};
pub use linearize::{
    Linearization, eigenvalues, jacobians, jacobians_dyn, jacobians_scaled, linearize_drive, linearize_drive_reduced,
    linearize_lateral, linearize_lateral_reduced, sort_eigenvalues, straight_motion, straight_motion_voltage,
};
pub use reference::{drive_reference, rk4};
