//! Steps a batch of one environment (LineFollow-v0 unless `PROFILE_ENV` names another, with
//! its default scenario or the config file `PROFILE_CONFIG`) driven by its baseline, for a few
//! seconds: a target for `perf record`.
//!
//! `cargo run --release -p wheelgym-benches --example profile_step -- [SECONDS] [THREADS] [N]`
//!
//! `PROFILE_ACTIONS=random` drives it with uniform random actions over the action space
//! instead (drawn outside the timed region), `PROFILE_ACTIONS=constant` with the action space's
//! midpoint held.
//!
//! With `PROFILE_STEPS=K` it runs exactly K steps instead (for `valgrind --tool=callgrind`,
//! whose instruction counts, unlike times, repeat exactly on a noisy machine).

use env_core::batch::{AutoresetMode, OwnedBuffers};
use env_core::registry::{AnyBatch, Threads};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let seconds: f64 = args.next().map_or(3.0, |s| s.parse().expect("SECONDS"));
    let threads: usize = args.next().map_or(1, |s| s.parse().expect("THREADS"));
    let n: usize = args.next().map_or(4096, |s| s.parse().expect("N"));
    let env_id = std::env::var("PROFILE_ENV").unwrap_or_else(|_| "LineFollow-v0".into());
    let table = match std::env::var("PROFILE_CONFIG") {
        Ok(path) => env_core::config::load_file(std::path::Path::new(&path)).expect("PROFILE_CONFIG"),
        Err(_) => toml::Table::new(),
    };
    let mut batch =
        AnyBatch::build(&env_id, &table, n, 0, AutoresetMode::NextStep, Threads::Own(Some(threads))).unwrap();
    let mut bufs = OwnedBuffers::new(n, batch.spec());
    batch.reset(Some(0), &mut bufs.obs).unwrap();
    let mut actions = vec![0.0f32; batch.spec().action_dim() * n];
    wheelgym_benches::actions::constant(batch.spec(), &mut actions);
    let regime = std::env::var("PROFILE_ACTIONS").unwrap_or_else(|_| "baseline".into());
    let mut rng = <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(1);
    let fixed: Option<u64> = std::env::var("PROFILE_STEPS").ok().map(|s| s.parse().expect("PROFILE_STEPS"));
    let (start, mut steps, mut stepping) = (Instant::now(), 0u64, 0.0);
    while fixed.map_or(start.elapsed().as_secs_f64() < seconds, |k| steps < k) {
        match regime.as_str() {
            "baseline" => batch.baseline_actions(&mut actions).unwrap(),
            "random" => wheelgym_benches::actions::random(batch.spec(), &mut rng, &mut actions),
            "constant" => {}
            other => panic!("PROFILE_ACTIONS: {other} is not baseline, random or constant"),
        }
        let t = Instant::now();
        batch.step(&actions, bufs.view()).unwrap();
        stepping += t.elapsed().as_secs_f64();
        steps += 1;
    }
    println!(
        "{env_id}: {:.1} ns per env-step ({regime} actions, {threads} threads, N = {n})",
        stepping / (steps as f64 * n as f64) * 1e9
    );
}
