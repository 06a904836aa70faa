//! Sensors: what the robot's controller can measure.
//!
//! * [`RulerSpec`]: the optical line ruler of §2.4 (exact geometry on any course).
//! * [`EncoderSpec`]: incremental wheel encoders and the measured wheel speeds of (4.2).

mod encoder;
mod ruler;

pub use encoder::{EncoderCounts, EncoderSpec, Encoders, WheelSpeeds};
pub use ruler::{Ruler, RulerReading, RulerSpec};
