//! N envs of one task stepped in parallel: seeding, autoreset, time limits, flat buffers.
//!
//! The batch is the only place that knows about parallelism and episodes; tasks only know one
//! env (see [`crate::tasks::Task`]).

mod autoreset;
#[allow(clippy::module_inception)]
mod batch;
mod error;
pub mod memory;
mod pool;
pub(crate) mod prefetch;

pub use autoreset::AutoresetMode;
pub use batch::{
    Batch, ChunkEpisodes, MAX_ENVS, MAX_TERMINATIONS, MIN_ENVS_PER_THREAD, OwnedBuffers, StepBuffers, check_choices,
    choices_into_rows, env_rng,
};
pub use error::BatchError;
pub use pool::{MAX_THREADS, SPIN_BEFORE_PARKING, SpinPool};
