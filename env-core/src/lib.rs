//! env-core: to be written (crate map filled in as the modules land).
#![doc = "wheelgym core"]

pub mod math;
pub mod courses;
pub mod config;
