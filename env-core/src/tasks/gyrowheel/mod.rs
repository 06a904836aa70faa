#![doc = include_str!("README.md")]

pub mod config;
mod task;

pub use config::GyrowheelConfig;
pub use task::{EXTRA_PARAM_NAMES, GyrowheelEnv, GyrowheelTask, METRIC_NAMES, Measured, STATE_NAMES, TERMINATIONS};
