//! The environments: what one env observes, how it is rewarded and when its episode ends.
//!
//! * [`Task`]: the interface every environment family implements; the batch drives it.
//! * [`common`]: what every task shares (the `[task]` keys, space entries).
//! * [`linear`]: linear models of an env's dynamics ([`Task::linear_model`]).
//! * [`controllers`]: the paper controllers' gains, state feedback, closed-loop policies.
//! * One folder per environment, each with its gymnasium-style docs page (`README.md`):
//!   * [`line_follow`]: `LineFollow-v0`, the two-wheeled robot on a painted line (§2.2–2.4).
//!   * [`snake`]: `Snake-v0`, the same robot through a snake of beacon gates (§4).
//!   * [`gyrowheel`]: `Gyrowheel-v0`, the single-wheel robot with a gyroscopic stabilizer (§5).
//!   * [`cartpole`]: `CartPole-v1`, gymnasium's CartPole-v1 exactly, a calibration env for
//!     benchmarks against other engines.
//!   * `testbed` (with the `test-envs` feature): `Testbed-v0`, a test-only puck whose
//!     dimensions differ from every real environment's.
//!
//! The environments' module declarations and the registry table ([`ENVS`]) are both here,
//! at the end of this file: adding an environment is its folder, its `mod` line and its
//! table entry (see [`crate::registry`]).

pub mod common;
pub mod controllers;
pub mod linear;
mod task;

pub use controllers::{ControllerSpec, Evaluation, FeedbackPoint, FeedbackSpec, GainEntry};
pub use line_follow::{LineFollowConfig, LineFollowEnv, LineFollowTask};
pub use linear::{LinearModel, OperatingPoint};
pub use task::{
    ActionKind, EndCode, EnvRng, RUNNING_NAME, STEP_GROUP, SpaceEntry, StepItem, TIME_LIMIT_NAME, Task, TaskSpec,
    Termination, Transition,
};

// ---------------------------------------------------------------------------------------------
// The registry table: one folder, one `mod` line and one entry per environment.

pub mod cartpole;
pub mod gyrowheel;
pub mod line_follow;
pub mod snake;
#[cfg(feature = "test-envs")]
pub mod testbed;

crate::registry::registry! {
    "LineFollow-v0" => line_follow::LineFollowTask, line_follow::LineFollowConfig {
        summary: "A two-wheeled robot with two DC motors follows a painted line, seen by an optical ruler (§2.2–2.4).",
        docs: "env-core/src/tasks/line_follow/README.md",
        configs: &[
            "line_follow.toml",
            "line_follow_randomized.toml",
            "quarter_circles.toml",
            "slalom_turtle.toml",
            "circling_variant_b.toml",
        ],
        test_only: false,
    }
    "Snake-v0" => snake::SnakeTask, snake::SnakeConfig {
        summary: "The same robot slaloms through a snake of beacon gates (§4): locator, dead reckoning, beacon estimates, Hermite spline, virtual ruler.",
        docs: "env-core/src/tasks/snake/README.md",
        configs: &["snake.toml", "snake_randomized.toml"],
        test_only: false,
    }
    "Gyrowheel-v0" => gyrowheel::GyrowheelTask, gyrowheel::GyrowheelConfig {
        summary: "The single-wheel robot with a gyroscopic stabilizer (§5) on its nonlinear model: stay upright, follow commanded speed and yaw rate.",
        docs: "env-core/src/tasks/gyrowheel/README.md",
        configs: &["gyrowheel.toml", "gyrowheel_randomized.toml"],
        test_only: false,
    }
    "CartPole-v1" => cartpole::CartPoleTask, cartpole::CartPoleConfig {
        summary: "Calibration: gymnasium's CartPole-v1 exactly (Euler at 0.02 s, its thresholds, reward, 500 steps, Discrete(2) actions), for comparing engines on the same work.",
        docs: "env-core/src/tasks/cartpole/README.md",
        configs: &["cartpole.toml"],
        test_only: false,
    }
    #[cfg(feature = "test-envs")]
    "Testbed-v0" => testbed::TestbedTask, testbed::TestbedConfig {
        summary: "Test-only: a puck pushed onto a target (3 actions, 5 observations, its own terminations).",
        docs: "env-core/src/tasks/testbed/mod.rs",
        configs: &[],
        test_only: true,
    }
}
