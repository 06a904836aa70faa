//! # env-server: wheelgym batches served over iceoryx2 shared memory
//!
//! `env-server serve` hosts sessions, one per trainer, each its own env-core batch stepped on
//! the server's shared thread pool. Trainers in other processes (the Python package's
//! `backend="server"`) attach over shared memory: actions go in a loaned sample, the batch
//! writes its outputs straight into a loaned sample, and the trainer reads them in place.
//!
//! * [`protocol`]: the control messages (JSON over request-response), the step headers and
//!   the layout of a step sample, the service names and the per-user iceoryx2 domain.
//! * [`ipc`]: the iceoryx2 ports both sides build, waits that spin briefly then sleep, node
//!   liveness and stale-resource cleanup.
//! * [`server`]: the control loop, the session threads, the watch on dead clients.
//! * [`client`]: the client side the Python extension wraps.
//! * [`log`], [`signals`]: structured logs to stderr; SIGINT/SIGTERM as a clean shutdown.

pub mod client;
pub mod ipc;
pub mod log;
pub mod protocol;
pub mod server;
pub mod signals;

pub use server::{ServerOptions, StartError, serve};

/// Quiets iceoryx2's own logger to errors only (its warnings, such as "no config file",
/// are noise for our users), unless `IOX2_LOG_LEVEL` says otherwise.
pub fn quiet_iceoryx_logs() {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
}
