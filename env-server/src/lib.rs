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
//!
//! ## Example
//! A server in a thread of this process, one session of 8 envs, a reset and a step through
//! shared memory, then a clean shutdown:
//! ```
//! use env_server::client::{Ask, Session, view};
//! use env_server::protocol::{ActKind, OpenRequest};
//! use std::sync::atomic::{AtomicBool, Ordering};
//! use std::time::Duration;
//!
//! static STOP: AtomicBool = AtomicBool::new(false);
//! let name = format!("doc-{}", std::process::id());
//! let opts = env_server::ServerOptions { name: name.clone(), threads: Some(1), ..Default::default() };
//! let server = std::thread::spawn(move || env_server::serve(&opts, &STOP));
//! let req = OpenRequest {
//!     env_id: "LineFollow-v0".into(),
//!     config_toml: String::new(), // the shipped defaults
//!     num_envs: 8,
//!     seed: 0,
//!     autoreset_mode: "next_step".into(),
//!     max_in_flight: 1,
//! };
//! let mut session = loop {
//!     match Session::open(&name, req.clone(), Duration::from_secs(10)) {
//!         Ok(s) => break s,
//!         Err(_) => std::thread::sleep(Duration::from_millis(10)), // the server is starting
//!     }
//! };
//! let layout = session.info().layout;
//! session.call(Ask::of(ActKind::Reset)).unwrap();
//! let actions = [0.5f32; 16]; // 8 envs × (right, left) voltages in [-1, 1]
//! let reply = session.call(Ask { actions: &actions, ..Ask::of(ActKind::Step) }).unwrap();
//! // SAFETY: the rewards region of a step reply about 8 envs.
//! let rewards: &[f32] = unsafe { view::slice(&reply, layout.rewards, 8) };
//! assert!(rewards.iter().all(|r| r.is_finite()));
//! drop(reply);
//! drop(session); // closes the session on the server
//! STOP.store(true, Ordering::SeqCst);
//! server.join().unwrap().unwrap();
//! ```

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
