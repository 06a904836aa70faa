//! Sensors: what the robot's controller can measure.
//!
//! * [`RulerSpec`]: the optical line ruler of §2.4 (exact geometry on any course), also the
//!   virtual ruler of (4.6)–(4.7) on a planned path.
//! * [`EncoderSpec`]: incremental wheel encoders and the measured wheel speeds of (4.2).
//! * [`Locator`]: the beacon locator with a rotating mirror of (4.1) (Snake).

mod encoder;
mod locator;
mod ruler;

pub use encoder::{EncoderCounts, EncoderSpec, Encoders, WheelSpeeds};
pub use locator::{Blip, Locator, LocatorSpec, MAX_BLIPS, PeriodMotion};
pub use ruler::{Ruler, RulerReading, RulerSpec};
