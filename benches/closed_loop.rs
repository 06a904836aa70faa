//! Closed-loop stepping inside the batch (`evaluate`) against the plain batch step.
//!
//! `cargo bench -p wheelgym-benches --bench closed_loop` runs, for every environment's default
//! scenario at N = 1024 and 4096 envs on 2 threads, alternating the two regimes five times so
//! that machine drift hits both alike:
//! * `step`: the plain batch step, only `step()` timed, the baseline's actions computed
//!   between steps untimed (as `line_follow/step` of the criterion benches);
//! * `evaluate`: one `evaluate` call of the same controller (its actions computed inside the
//!   step, one episode per env), timed whole, env-steps counted.
//!
//! It prints env-steps/s of each (best of five) and their ratio, with the CPU and the SIMD
//! level; the target of issue 13 is a ratio of at least 0.8.
#![allow(missing_docs)]

use env_core::batch::{AutoresetMode, OwnedBuffers};
use env_core::registry::{self, AnyBatch, Threads};
use env_core::simd::SimdLevel;
use env_core::tasks::controllers::Controller;
use std::time::Instant;

const SIZES: [usize; 2] = [1024, 4096];
const THREADS: usize = 2;
const ROUNDS: usize = 5;
/// Episode length (s) for the runs: long enough to be mostly stepping, short enough to run often.
const TIME_LIMIT: f64 = 2.0;

fn build(id: &str, n: usize) -> AnyBatch {
    let mut table = toml::Table::new();
    let o = [(String::from("task.time_limit"), toml::Value::Float(TIME_LIMIT))];
    env_core::config::apply_overrides(&mut table, &o).unwrap();
    AnyBatch::build(id, &table, n, 0, AutoresetMode::NextStep, Threads::Own(Some(THREADS))).unwrap()
}

/// Env-steps/s of the plain step over one episode length, only `step()` timed.
fn plain(b: &mut AnyBatch) -> f64 {
    let n = b.num_envs();
    let steps = b.spec().max_episode_steps as usize;
    let mut bufs = OwnedBuffers::new(n, b.spec());
    let mut actions = vec![0.0f32; n * b.spec().action_dim()];
    b.reset(Some(1), &mut bufs.obs).unwrap();
    let mut t = 0.0;
    for _ in 0..steps {
        b.baseline_actions(&mut actions).unwrap();
        let t0 = Instant::now();
        b.step(std::hint::black_box(&actions), bufs.view()).unwrap();
        t += t0.elapsed().as_secs_f64();
    }
    (n * steps) as f64 / t
}

/// Env-steps/s of one `evaluate` of the baseline, one episode per env.
fn closed(b: &mut AnyBatch) -> f64 {
    let t0 = Instant::now();
    let e = b.evaluate(&Controller::Baseline, 1, 1, None).unwrap();
    e.env_steps as f64 / t0.elapsed().as_secs_f64()
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

fn main() {
    // `cargo bench` passes `--bench`; a filter argument picks environments by id substring.
    let filter: Option<String> = std::env::args().skip(1).find(|a| !a.starts_with("--"));
    println!("CPU: {}, SIMD level: {}, {THREADS} threads", cpu_model(), SimdLevel::detect().name());
    println!("{:<14} {:>6} {:>14} {:>14} {:>7}", "env", "N", "step (M/s)", "evaluate (M/s)", "ratio");
    for entry in registry::ENVS.iter().filter(|e| !e.test_only) {
        if filter.as_ref().is_some_and(|f| !entry.id.contains(f.as_str())) {
            continue;
        }
        for n in SIZES {
            let mut b = build(entry.id, n);
            let (mut best_plain, mut best_closed) = (0.0f64, 0.0f64);
            for _ in 0..ROUNDS {
                best_plain = best_plain.max(plain(&mut b));
                best_closed = best_closed.max(closed(&mut b));
            }
            println!(
                "{:<14} {:>6} {:>14.3} {:>14.3} {:>7.2}",
                entry.id,
                n,
                best_plain / 1e6,
                best_closed / 1e6,
                best_closed / best_plain
            );
        }
    }
}
