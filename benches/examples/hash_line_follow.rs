//! Hashes LineFollow runs (every shipped LineFollow config, both autoreset modes, several hundred envs):
//! a bit-level fingerprint of observations, rewards, flags, states and metrics, for checking
//! that a change leaves trajectories unchanged.
//!
//! `cargo run --release -p wheelgym-benches --example hash_line_follow`

use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
use env_core::registry;
use env_core::tasks::{LineFollowConfig, LineFollowTask};

fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= *b as u64;
        *h = h.wrapping_mul(0x100_0000_01b3);
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let mut names: Vec<_> = registry::lookup("LineFollow-v0")?.configs.iter().map(|c| root.join(c)).collect();
    names.sort();
    let mut total = 0xcbf2_9ce4_8422_2325u64;
    for path in &names {
        for (mode, observation) in [
            (AutoresetMode::NextStep, "sensors"),
            (AutoresetMode::SameStep, "full"),
            (AutoresetMode::NextStep, "privileged"),
        ] {
            let overrides = [("observation.mode".to_string(), toml::Value::String(observation.into()))];
            let cfg = LineFollowConfig::from_file(path, &overrides)?;
            let n = 300;
            let mut batch = Batch::new(LineFollowTask::new(cfg), n, 7, mode, Some(2))?;
            let mut bufs = OwnedBuffers::for_batch(&batch);
            batch.reset(Some(7), &mut bufs.obs)?;
            let mut actions = vec![0.0f32; 2 * n];
            let mut state = vec![0.0f64; n * batch.spec().state_names.len()];
            let mut metrics = vec![0.0f64; n * batch.spec().metric_names.len()];
            let mut h = 0xcbf2_9ce4_8422_2325u64;
            for k in 0..1500 {
                batch.baseline_actions(&mut actions)?;
                for (i, a) in actions.iter_mut().enumerate() {
                    let d = 0.3 * ((k as f64) * 0.05 + i as f64 * 0.37).sin();
                    *a = (*a as f64 + d).clamp(-1.0, 1.0) as f32;
                }
                batch.step(&actions, bufs.view())?;
                batch.state(&mut state)?;
                batch.metrics(&mut metrics)?;
                for v in &bufs.obs {
                    fnv(&mut h, &v.to_bits().to_le_bytes());
                }
                for v in &bufs.final_obs {
                    fnv(&mut h, &v.to_bits().to_le_bytes());
                }
                for v in &bufs.rewards {
                    fnv(&mut h, &v.to_bits().to_le_bytes());
                }
                for v in bufs.episode_return.iter() {
                    fnv(&mut h, &v.to_bits().to_le_bytes());
                }
                fnv(&mut h, &bufs.end_reason);
                for (t, u) in bufs.terminated.iter().zip(bufs.truncated.iter()) {
                    fnv(&mut h, &[*t as u8, *u as u8]);
                }
                for v in state.iter().chain(&metrics) {
                    fnv(&mut h, &v.to_bits().to_le_bytes());
                }
            }
            println!("{:>28} {:>10} {:?}: {h:016x}", path.file_name().unwrap().to_string_lossy(), observation, mode);
            fnv(&mut total, &h.to_le_bytes());
        }
    }
    println!("total {total:016x}");
    Ok(())
}
