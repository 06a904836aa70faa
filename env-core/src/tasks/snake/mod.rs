#![doc = include_str!("README.md")]

pub mod config;
mod onboard;
mod task;

pub use config::{SnakeConfig, SnakeObservation};
pub use task::{METRIC_NAMES, SnakeEnv, SnakeTask, TERMINATIONS};
