//! Dumps a deterministic LineFollow-v0 run of one env, step by step, as CSV: the reference the
//! Python re-implementations in `benches/python/` are checked against (`test_faithful.py`).
//!
//! ```text
//! cargo run --release -p wheelgym-benches --example dump_line_follow -- OUT.csv
//!     [--scenario baseline|line_loss]
//! ```
//!
//! The env is env-core's default LineFollow-v0 (`LineFollowConfig::default()`, the same as
//! `configs/line_follow.toml`), one env, seed 0, autoreset `NextStep`, one thread. The action
//! sequences are fixed functions of the step and of what the robot's own sensors report:
//!
//! * `baseline` (default, 3000 steps: one whole episode, truncated at 30 s): the built-in
//!   ruler law (4.8)–(4.9) (`Batch::baseline_actions`) plus a small deterministic dither on
//!   each motor, `+0.04 sin(2πk/250)` on the right and `+0.03 sin(2πk/170)` on the left at
//!   step `k` (from 1), the sum clipped to [−1, 1] and rounded to `f32`; the robot stays
//!   within about a centimetre of the line.
//! * `line_loss` (1500 steps): the baseline for the first 150 steps of every episode, then the
//!   constant action (0.7, 0.3), a hard left turn off the oval's first straight, until the
//!   ruler loses the line (termination); the next step is the autoreset step (its action,
//!   here zeros, is ignored), and the pattern repeats.
//!
//! Rows: `step = 0` is the reset (actions empty, reward 0, flags 0), then one row per step
//! with the action applied, the observation, reward, flags and the physical state after the
//! step. Floating-point values are written with Rust's shortest round-trip formatting of the
//! `f64` value (`f32` values converted to `f64` exactly first), so they parse back bit for bit.

use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
use env_core::tasks::{LineFollowConfig, LineFollowTask};
use std::fmt::Write as _;

/// One of the documented action sequences.
#[derive(Clone, Copy, PartialEq)]
enum Scenario {
    Baseline,
    LineLoss,
}

fn parse_args() -> Result<(String, Scenario), String> {
    let mut out = None;
    let mut scenario = Scenario::Baseline;
    let mut it = std::env::args().skip(1);
    while let Some(a) = it.next() {
        match a.as_str() {
            "--scenario" => {
                scenario = match it.next().as_deref() {
                    Some("baseline") => Scenario::Baseline,
                    Some("line_loss") => Scenario::LineLoss,
                    other => return Err(format!("--scenario: expected baseline or line_loss, got {other:?}")),
                }
            }
            "-h" | "--help" => {
                println!(
                    "Usage: dump_line_follow OUT.csv [--scenario baseline|line_loss]\n\n\
                     Writes a deterministic LineFollow-v0 run of one env as CSV (see the file's docs)."
                );
                std::process::exit(0);
            }
            path if out.is_none() && !path.starts_with('-') => out = Some(path.to_string()),
            other => return Err(format!("unexpected argument `{other}` (try --help)")),
        }
    }
    Ok((out.ok_or("missing OUT.csv (try --help)")?, scenario))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (path, scenario) = parse_args()?;
    let steps = match scenario {
        Scenario::Baseline => 3000,
        Scenario::LineLoss => 1500,
    };
    let task = LineFollowTask::new(LineFollowConfig::default());
    let mut batch = Batch::new(task, 1, 0, AutoresetMode::NextStep, Some(1))?;
    let mut bufs = OwnedBuffers::for_batch(&batch);
    let state_names = batch.spec().state_names.clone();
    let mut state = vec![0.0f64; state_names.len()];
    batch.reset(Some(0), &mut bufs.obs)?;

    let mut csv = String::new();
    write!(csv, "step,action_right,action_left,ruler0_signal,ruler0_detected,wheel_speed_right,wheel_speed_left")?;
    write!(csv, ",reward,terminated,truncated")?;
    for name in &state_names {
        write!(csv, ",{name}")?;
    }
    csv.push('\n');
    let row = |csv: &mut String, k: usize, action: Option<[f32; 2]>, bufs: &OwnedBuffers, state: &[f64]| {
        let f = |v: f32| v as f64;
        let _ = match action {
            Some(a) => write!(csv, "{k},{},{}", f(a[0]), f(a[1])),
            None => write!(csv, "{k},,"),
        };
        for &o in &bufs.obs {
            let _ = write!(csv, ",{}", f(o));
        }
        let _ = write!(
            csv,
            ",{},{},{}",
            if action.is_some() { f(bufs.rewards[0]) } else { 0.0 },
            u8::from(action.is_some() && bufs.terminated[0]),
            u8::from(action.is_some() && bufs.truncated[0])
        );
        for &s in state {
            let _ = write!(csv, ",{s}");
        }
        csv.push('\n');
    };
    batch.state(&mut state)?;
    row(&mut csv, 0, None, &bufs, &state);

    let mut action = [0.0f32; 2];
    // Steps into the current episode, and whether the last step ended it (next: autoreset).
    let mut episode_step = 0usize;
    let mut ended = false;
    for k in 1..=steps {
        if ended {
            action = [0.0, 0.0];
            episode_step = 0;
        } else {
            batch.baseline_actions(&mut action)?;
            match scenario {
                Scenario::Baseline => {
                    let t = k as f64;
                    let dither = [
                        0.04 * (std::f64::consts::TAU * t / 250.0).sin(),
                        0.03 * (std::f64::consts::TAU * t / 170.0).sin(),
                    ];
                    for (a, d) in action.iter_mut().zip(dither) {
                        *a = (*a as f64 + d).clamp(-1.0, 1.0) as f32;
                    }
                }
                Scenario::LineLoss => {
                    if episode_step >= 150 {
                        action = [0.7, 0.3];
                    }
                }
            }
            episode_step += 1;
        }
        batch.step(&action, bufs.view())?;
        batch.state(&mut state)?;
        ended = bufs.terminated[0] || bufs.truncated[0];
        row(&mut csv, k, Some(action), &bufs, &state);
    }
    std::fs::write(&path, csv)?;
    eprintln!(
        "wrote {steps} steps ({}) to {path}",
        if scenario == Scenario::Baseline { "baseline" } else { "line_loss" }
    );
    Ok(())
}
