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
        /// Most sessions one client process may have open at once.
        #[arg(long, default_value_t = 16)]
        max_sessions_per_client: usize,
        /// Most memory all sessions together may take: their batches and shared-memory
        /// channels, e.g. `8GiB`, `512MiB` or bytes (default: what the machine has free,
        /// checked per session).
        #[arg(long, value_parser = parse_bytes)]
        max_memory: Option<u64>,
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
        Command::Serve { name, max_sessions, max_envs, max_sessions_per_client, max_memory, threads } => {
            signals::install();
            let opts = ServerOptions { name, max_sessions, max_envs, max_sessions_per_client, max_memory, threads };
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

/// A size: bytes, or a number with `KiB`, `MiB`, `GiB` (powers of 1024) or `kB`, `MB`, `GB`.
fn parse_bytes(text: &str) -> Result<u64, String> {
    let t = text.trim();
    let split = t.find(|c: char| !(c.is_ascii_digit() || c == '.')).unwrap_or(t.len());
    let (number, unit) = t.split_at(split);
    let scale: f64 = match unit.trim() {
        "" | "B" => 1.0,
        "KiB" => 1024.0,
        "MiB" => 1024.0 * 1024.0,
        "GiB" => 1024.0 * 1024.0 * 1024.0,
        "kB" => 1e3,
        "MB" => 1e6,
        "GB" => 1e9,
        other => return Err(format!("unknown unit `{other}` (use B, KiB, MiB, GiB, kB, MB or GB)")),
    };
    let value: f64 = number.parse().map_err(|_| format!("`{text}` is not a size (e.g. 8GiB)"))?;
    let bytes = value * scale;
    if !(1.0..1.8e19).contains(&bytes) {
        return Err(format!("`{text}`: expected a size of at least one byte"));
    }
    Ok(bytes as u64)
}

#[cfg(test)]
mod tests {
    use super::parse_bytes;

    #[test]
    fn sizes_parse_with_their_units_and_bad_ones_are_refused() {
        assert_eq!(parse_bytes("4096"), Ok(4096));
        assert_eq!(parse_bytes("8GiB"), Ok(8 << 30));
        assert_eq!(parse_bytes("512MiB"), Ok(512 << 20));
        assert_eq!(parse_bytes("1.5KiB"), Ok(1536));
        assert_eq!(parse_bytes("2GB"), Ok(2_000_000_000));
        assert_eq!(parse_bytes(" 3 MB "), Ok(3_000_000));
        for bad in ["", "GiB", "8 GiBs", "-1MiB", "0", "1e3", "lots"] {
            assert!(parse_bytes(bad).is_err(), "{bad}");
        }
    }
}
