//! The environments: what one env observes, how it is rewarded and when its episode ends.
//!
//! * [`Task`]: the interface every environment family implements; the batch drives it.
//! * [`line_follow`]: `LineFollow-v0`, the two-wheeled robot on a painted line (§2.2–2.4).

pub mod line_follow;
mod task;

pub use line_follow::{LineFollowConfig, LineFollowEnv, LineFollowTask};
pub use task::{
    EndCode, EnvRng, RUNNING_NAME, STEP_GROUP, SpaceEntry, StepItem, TIME_LIMIT_NAME, Task, TaskSpec, Termination, Transition,
};
