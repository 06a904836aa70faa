//! `env-server`: serves wheelgym batches to trainers over iceoryx2 shared memory.

use clap::{Parser, Subcommand};
use env_server::{ServerOptions, client, log, signals};
use std::process::ExitCode;
use std::time::Duration;

/// Serves wheelgym environment batches to trainers in other processes over iceoryx2 shared
/// memory (same host, same user).
///
/// Each trainer opens a session: its own batch of N envs (environment id, config, seed,
/// autoreset mode), stepped on this server's thread pool. Observations are written straight
/// into shared memory and read in place by the trainer. In Python:
/// `wheelgym.make_vec("LineFollow-v0", num_envs=N, backend="server", server=NAME)`.
///
/// Logs go to stderr as logfmt lines (`ts=… level=… event=… key=value`). SIGINT or SIGTERM
/// closes every session and removes the server's shared memory. Clients killed mid-step are
/// noticed within a second and their sessions freed; resources left by a crashed server are
/// removed when the next one starts. Shared memory is owner-only, under the per-user
/// prefix `wheelgym_<uid>_`, so servers of other users are invisible.
#[derive(Parser)]
#[command(name = "env-server", version, about, long_about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Runs a server until SIGINT or SIGTERM.
    Serve {
        /// The name clients connect with (`server=NAME` in Python): letters, digits, - _ .
        #[arg(long, default_value = "default")]
        name: String,
        /// Most sessions open at once; further opens are refused with a reason.
        #[arg(long, default_value_t = 16)]
        max_sessions: usize,
        /// Most envs in one session.
        #[arg(long, default_value_t = 65536)]
        max_envs: usize,
        /// Threads of the pool all sessions step on (default: one per core). A session whose
        /// step finds the pool busy steps in its own thread meanwhile.
        #[arg(long)]
        threads: Option<usize>,
    },
    /// Lists the sessions of a running server.
    List {
        /// The server's name.
        #[arg(long, default_value = "default")]
        name: String,
    },
}

fn main() -> ExitCode {
    env_server::quiet_iceoryx_logs();
    match Cli::parse().command {
        Command::Serve { name, max_sessions, max_envs, threads } => {
            signals::install();
            let opts = ServerOptions { name, max_sessions, max_envs, threads };
            match env_server::serve(&opts, &signals::SHUTDOWN) {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    log::event("error", "server_failed", &[("error", &e)]);
                    ExitCode::FAILURE
                }
            }
        }
        Command::List { name } => {
            let listed = client::Control::connect(&name, Duration::from_secs(5)).and_then(|c| c.list());
            match listed {
                Ok(sessions) => {
                    println!(
                        "{:>8} {:<16} {:>8} {:>10} {:>12} {:>14} {:>9}",
                        "session", "env", "envs", "client", "requests", "env-steps", "age [s]"
                    );
                    for s in sessions {
                        println!(
                            "{:>8} {:<16} {:>8} {:>10} {:>12} {:>14} {:>9.1}",
                            s.session, s.env_id, s.num_envs, s.client_pid, s.requests, s.env_steps, s.age_seconds
                        );
                    }
                    ExitCode::SUCCESS
                }
                Err(e) => {
                    eprintln!("env-server list: {e}");
                    ExitCode::FAILURE
                }
            }
        }
    }
}
