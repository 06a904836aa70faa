//! Hashes runs of environments (every shipped config of each, both autoreset modes, and the
//! `full` observation where the env has one; 300 envs, 1500 steps): a bit-level fingerprint
//! of observations, rewards, flags, episode figures, states and metrics, for checking that a
//! change leaves trajectories unchanged. The actions are the baseline's, perturbed by a
//! sinusoid where they are continuous, so that the runs leave the baseline's beaten track.
//!
//! `cargo run --release -p wheelgym-benches --example hash_env -- [ENV_ID ...]` (default: every
//! registered environment)

use env_core::batch::{AutoresetMode, OwnedBuffers};
use env_core::registry::{self, Threads};
use env_core::tasks::ActionKind;

fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= *b as u64;
        *h = h.wrapping_mul(0x100_0000_01b3);
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let mut ids: Vec<String> = std::env::args().skip(1).collect();
    if ids.is_empty() {
        ids = registry::env_ids().map(str::to_string).collect();
    }
    let mut total = 0xcbf2_9ce4_8422_2325u64;
    for id in &ids {
        let entry = registry::lookup(id)?;
        for config in entry.configs {
            let file = env_core::config::load_file(&root.join(config))?;
            let mut full = file.clone();
            let observation = full.entry("observation").or_insert_with(|| toml::Value::Table(Default::default()));
            if let Some(t) = observation.as_table_mut() {
                t.insert("mode".into(), toml::Value::String("full".into()));
            }
            let mut runs =
                vec![(AutoresetMode::NextStep, "as given", &file), (AutoresetMode::SameStep, "as given", &file)];
            if entry.validate(&full).is_ok() {
                runs.push((AutoresetMode::NextStep, "full", &full));
            }
            for (mode, observation, table) in runs {
                let n = 300;
                let mut batch = entry.build(table, n, 7, mode, Threads::Own(Some(2)))?;
                let mut bufs = OwnedBuffers::new(n, batch.spec());
                batch.reset(Some(7), &mut bufs.obs)?;
                let spec = batch.spec().clone();
                let mut actions = vec![0.0f32; spec.action_dim() * n];
                let mut state = vec![0.0f64; n * spec.state_names.len()];
                let mut metrics = vec![0.0f64; n * spec.metric_names.len()];
                let mut h = 0xcbf2_9ce4_8422_2325u64;
                for k in 0..1500 {
                    batch.baseline_actions(&mut actions)?;
                    if spec.action_kind == ActionKind::Continuous {
                        let dim = spec.action_dim();
                        for (i, a) in actions.iter_mut().enumerate() {
                            let (lo, hi) = (spec.action[i % dim].low, spec.action[i % dim].high);
                            let d = 0.15 * (hi - lo) * ((k as f32) * 0.05 + i as f32 * 0.37).sin();
                            *a = (*a + d).clamp(lo, hi);
                        }
                    }
                    batch.step(&actions, bufs.view())?;
                    batch.state(&mut state)?;
                    batch.metrics(&mut metrics)?;
                    for v in bufs.obs.iter().chain(bufs.final_obs.iter()).chain(bufs.rewards.iter()) {
                        fnv(&mut h, &v.to_bits().to_le_bytes());
                    }
                    for v in bufs.episode_return.iter() {
                        fnv(&mut h, &v.to_bits().to_le_bytes());
                    }
                    for v in bufs.episode_length.iter() {
                        fnv(&mut h, &v.to_le_bytes());
                    }
                    fnv(&mut h, &bufs.end_reason);
                    for (t, u) in bufs.terminated.iter().zip(bufs.truncated.iter()) {
                        fnv(&mut h, &[*t as u8, *u as u8]);
                    }
                    for v in state.iter().chain(&metrics).chain(bufs.final_metrics.iter()) {
                        fnv(&mut h, &v.to_bits().to_le_bytes());
                    }
                }
                println!("{id:>16} {config:>28} {observation:>8} {mode:?}: {h:016x}");
                fnv(&mut total, &h.to_le_bytes());
            }
        }
    }
    println!("total {total:016x}");
    Ok(())
}
