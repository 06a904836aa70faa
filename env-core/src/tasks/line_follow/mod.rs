#![doc = include_str!("README.md")]

pub mod config;
mod task;

pub use config::{LineFollowConfig, ObservationMode};
pub use task::{LineFollowEnv, LineFollowTask, METRIC_NAMES, TERMINATIONS};
