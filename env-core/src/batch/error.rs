//! Errors of the batch: bad buffers and bad actions, impossible batches.

use super::memory::human_bytes;

/// Why a batch refused a call. Nothing was stepped or reset when one is returned.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum BatchError {
    /// An action entry is NaN, infinite or outside the action space.
    #[error("action for env {env}, entry {index} ({name}): {reason}, got {value}")]
    InvalidAction {
        /// The env (row).
        env: usize,
        /// The entry (column).
        index: usize,
        /// The entry's name in the action space.
        name: String,
        /// The value given.
        value: f32,
        /// What was expected, e.g. "expected a finite number in [-1, 1]".
        reason: String,
    },
    /// A `Discrete(n)` task's integer choice is outside `0..n`.
    #[error("action for env {env}: expected an integer in [0, {}] (Discrete({n})), got {value}", n.saturating_sub(1))]
    InvalidChoice {
        /// The env.
        env: usize,
        /// The number of choices.
        n: u32,
        /// The choice given.
        value: i64,
    },
    /// A caller-provided buffer has the wrong length.
    #[error("buffer `{buffer}` has {got} elements, expected {expected}")]
    BufferSize {
        /// Which buffer.
        buffer: &'static str,
        /// The expected length.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// With autoreset disabled, an env whose episode ended was stepped before being reset.
    #[error(
        "env {env} finished its episode and autoreset is disabled: reset it (with a reset mask) before stepping it"
    )]
    NeedsReset {
        /// The env.
        env: usize,
    },
    /// The env ids of a subset step or reset are out of range or repeated.
    #[error("env_ids: {0}")]
    EnvIds(String),
    /// The batch could not be built.
    #[error("invalid batch: {0}")]
    Invalid(String),
    /// A controller's gains or its closed-loop run were refused (bad gains, shapes, episodes).
    #[error("{0}")]
    Controller(String),
    /// The batch would need more memory than the process can have; nothing was allocated.
    #[error("{what}: needs about {} of memory, and {} are available", human_bytes(*needed), human_bytes(*available))]
    OutOfMemory {
        /// What was asked, e.g. "a batch of 1000000000 envs of 456 B each (with their buffers)".
        what: String,
        /// Bytes it would need.
        needed: u64,
        /// Bytes available.
        available: u64,
    },
}
