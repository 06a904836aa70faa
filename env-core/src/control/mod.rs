//! The paper's baseline controllers, usable as policies.
//!
//! * [`RulerLaw`]: line following with the optical ruler, (4.8)–(4.9) corrected.

mod ruler_law;

pub use ruler_law::RulerLaw;
