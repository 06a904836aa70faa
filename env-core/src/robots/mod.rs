//! Robots as scenarios configure them: each robot's parameters as documented keys and
//! distributions, its sensors' keys, and the integrator built from a drawn parameter set.
//! The equations themselves are in [`crate::models`]; the tasks that drive a robot share its
//! section here, so that they have the same keys with the same names, docs and checks.
//!
//! * [`diff_drive`]: the two-wheeled robot with two DC motors of §2.2 (LineFollow, Snake).

pub mod diff_drive;

pub use diff_drive::{DiffDriveConfig, DriveParamDists, EncoderConfig};
