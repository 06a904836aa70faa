#![doc = include_str!("README.md")]

pub mod config;
mod task;

pub use config::GyrowheelConfig;
pub use task::{GyrowheelEnv, GyrowheelTask, METRIC_NAMES, Measured, PARAM_NAMES, STATE_NAMES, TERMINATIONS};
