//! Times `step()` of one environment under three action regimes, alternating them so that the
//! machine's drift hits all alike: the baseline controller, uniform random actions over the
//! action space, and a constant action (the box's midpoint, or action 0). Each regime steps its
//! own batch; only `step` is timed (actions are made before it).
//!
//! `cargo run --release -p wheelgym-benches --example regimes -- [ENV] [THREADS] [N] [ROUNDS] [STEPS]`
//!
//! `REGIMES_CONFIG=path.toml` uses that scenario instead of the env's default.
//!
//! Prints ns per env-step for each regime and round, then the medians and the share of envs
//! that ended per step.

use env_core::batch::{AutoresetMode, OwnedBuffers};
use env_core::registry::{AnyBatch, Threads};
use std::time::Instant;
use wheelgym_benches::actions;

fn main() {
    let mut args = std::env::args().skip(1);
    let env_id = args.next().unwrap_or_else(|| "LineFollow-v0".into());
    let threads: usize = args.next().map_or(2, |s| s.parse().expect("THREADS"));
    let n: usize = args.next().map_or(4096, |s| s.parse().expect("N"));
    let rounds: usize = args.next().map_or(4, |s| s.parse().expect("ROUNDS"));
    let steps: usize = args.next().map_or(200, |s| s.parse().expect("STEPS"));
    let regimes = ["baseline", "random", "constant"];
    let mut runs: Vec<Run> = regimes.iter().map(|r| Run::new(&env_id, n, threads, r)).collect();
    let mut times = vec![Vec::new(); regimes.len()];
    for round in 0..rounds {
        for (k, run) in runs.iter_mut().enumerate() {
            let ns = run.time(steps);
            times[k].push(ns);
            print!("{:>9} {ns:6.1}   ", regimes[k]);
        }
        println!("(round {round})");
    }
    println!("{env_id}, {threads} threads, N = {n}, SIMD {}:", env_core::simd::SimdLevel::detect().name());
    for (k, run) in runs.iter().enumerate() {
        let mut t = times[k].clone();
        t.sort_by(f64::total_cmp);
        println!(
            "  {:>9}: median {:6.1} ns per env-step, {:.3} % of envs ending per step",
            regimes[k],
            t[t.len() / 2],
            100.0 * run.ended as f64 / (run.stepped as f64 * n as f64)
        );
    }
}

struct Run {
    batch: AnyBatch,
    bufs: OwnedBuffers,
    actions: Vec<f32>,
    regime: &'static str,
    rng: rand_chacha::ChaCha8Rng,
    ended: u64,
    stepped: u64,
}

impl Run {
    fn new(env_id: &str, n: usize, threads: usize, regime: &'static str) -> Run {
        let table = match std::env::var("REGIMES_CONFIG") {
            Ok(path) => env_core::config::load_file(std::path::Path::new(&path)).expect("REGIMES_CONFIG"),
            Err(_) => toml::Table::new(),
        };
        let mut batch =
            AnyBatch::build(env_id, &table, n, 0, AutoresetMode::NextStep, Threads::Own(Some(threads))).unwrap();
        let mut bufs = OwnedBuffers::new(n, batch.spec());
        batch.reset(Some(0), &mut bufs.obs).unwrap();
        let mut actions = vec![0.0f32; batch.spec().action_dim() * n];
        actions::constant(batch.spec(), &mut actions);
        let rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
        Run { batch, bufs, actions, regime, rng, ended: 0, stepped: 0 }
    }

    /// ns per env-step over `steps` steps.
    fn time(&mut self, steps: usize) -> f64 {
        let mut spent = 0.0;
        for _ in 0..steps {
            match self.regime {
                "baseline" => self.batch.baseline_actions(&mut self.actions).unwrap(),
                "random" => actions::random(self.batch.spec(), &mut self.rng, &mut self.actions),
                _ => {}
            }
            let t = Instant::now();
            self.batch.step(&self.actions, self.bufs.view()).unwrap();
            spent += t.elapsed().as_secs_f64();
            self.ended += self.bufs.end_reason.iter().filter(|&&r| r != 0).count() as u64;
            self.stepped += 1;
        }
        spent / (steps as f64 * self.bufs.end_reason.len() as f64) * 1e9
    }
}
