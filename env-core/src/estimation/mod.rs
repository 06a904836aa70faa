//! The robot's on-board estimation of §4.2: dead reckoning, beacon coordinates, pose fixes.
//!
//! * [`DeadReckoning`]: the model equations (4.12) by the corrected Euler update (4.13);
//!   [`fundamental_matrix`] (4.15) of the error equations (4.14), and the rates (4.18) of their
//!   coordinates (4.17).
//! * [`fix_from_one_beacon`]: the position fix (4.11), corrected.
//! * [`WindowCorrection`]: the multi-beacon correction — the linearized bearings (4.16) in the
//!   form (4.19), solved by least squares over a window; one beacon leaves a rotation about it
//!   unobservable (digest §1.7), two or more do not.
//! * [`RayFix`], [`BeaconMapper`], [`assign_to_layout`]: beacon coordinates as the
//!   intersection of bearing rays (the start's straight run of §4.1, refined later if asked).
//! * [`PoseEkf`]: a modern option beside the paper's, an extended Kalman filter over bearings.

mod beacon_map;
mod correction;
mod dead_reckoning;
mod ekf;
mod fix;

pub use beacon_map::{BeaconMapper, RayFix, assign_to_layout};
pub use correction::{WindowCorrection, bearing_row, z_row};
pub use dead_reckoning::{DeadReckoning, error_rates, fundamental_matrix, z_rates};
pub use ekf::PoseEkf;
pub use fix::fix_from_one_beacon;
