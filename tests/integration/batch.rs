//! The batch: N envs equal N single runs, determinism across thread counts, autoreset modes,
//! bad input refused with nothing lost, per-env parameter draws, observation bounds.

use env_core::batch::{AutoresetMode, Batch, BatchError, OwnedBuffers, env_rng};
use env_core::tasks::{LineFollowConfig, LineFollowTask, Task};
use proptest::prelude::*;

/// A scenario that exercises every random draw: randomized robot and sensors, noise, random
/// courses, random starts, and short episodes so that autoresets happen often.
const RANDOMIZED: &str = r#"
[robot]
platform_mass = { uniform = [5.0, 9.0] }
com_offset = { normal = [-0.08, 0.03] }
[motor]
inductance = { log_uniform = [2e-4, 2e-3] }
[[ruler]]
noise_std = 0.002
distance = { uniform = [0.1, 0.2] }
[encoder]
bias_right = { uniform = [-0.01, 0.01] }
[course]
kind = "random"
length = 8.0
[start]
lateral_offset = { uniform = [-0.02, 0.02] }
heading_error = { uniform = [-0.3, 0.3] }
[task]
time_limit = 0.7
"#;

fn randomized() -> LineFollowConfig {
    LineFollowConfig::from_toml_str(RANDOMIZED, "randomized").unwrap()
}

fn batch(cfg: LineFollowConfig, n: usize, seed: u64, mode: AutoresetMode, threads: usize) -> Batch<LineFollowTask> {
    Batch::new(LineFollowTask::new(cfg), n, seed, mode, Some(threads)).unwrap()
}

/// A deterministic, state-dependent action sequence: the baseline plus a per-env wiggle.
fn actions_for(b: &Batch<LineFollowTask>, t: usize, out: &mut [f32]) {
    b.baseline_actions(out).unwrap();
    for (i, a) in out.iter_mut().enumerate() {
        *a = (*a + 0.3 * ((t * 7 + i * 13) as f32 * 0.37).sin()).clamp(-1.0, 1.0);
    }
}

/// Every output of `steps` steps, concatenated bit for bit.
fn rollout(mut b: Batch<LineFollowTask>, steps: usize) -> Vec<u32> {
    let mut bufs = OwnedBuffers::for_batch(&b);
    let n = b.num_envs();
    b.reset(None, &mut bufs.obs).unwrap();
    let mut log: Vec<u32> = bufs.obs.iter().map(|v| v.to_bits()).collect();
    let mut actions = vec![0.0; 2 * n];
    for t in 0..steps {
        actions_for(&b, t, &mut actions);
        b.step(&actions, bufs.view()).unwrap();
        log.extend(bufs.obs.iter().chain(&bufs.rewards).map(|v| v.to_bits()));
        log.extend(bufs.terminated.iter().zip(&bufs.truncated).map(|(a, c)| *a as u32 * 2 + *c as u32));
        log.extend(bufs.end_reason.iter().map(|&r| r as u32));
        if b.autoreset_mode() == AutoresetMode::SameStep {
            log.extend(bufs.final_obs.iter().map(|v| v.to_bits()));
        }
    }
    let mut state = vec![0.0; n * b.spec().state_names.len()];
    b.state(&mut state).unwrap();
    log.extend(state.iter().map(|v| v.to_bits() as u32));
    log
}

/// Same seed, same trajectory, bit for bit, on 1, 2 and 3 threads and in every autoreset mode
/// that runs unattended.
#[test]
fn same_seed_same_trajectory_on_any_thread_count() {
    for mode in [AutoresetMode::NextStep, AutoresetMode::SameStep] {
        // Enough envs (and an odd count) for the pool to run with uneven chunks.
        let n = 3 * env_core::batch::MIN_ENVS_PER_THREAD + 67;
        let one = rollout(batch(randomized(), n, 42, mode, 1), 150);
        for threads in [2, 3] {
            let b = batch(randomized(), n, 42, mode, threads);
            assert_eq!(b.num_threads(), threads, "the pool must be in use");
            assert!(one == rollout(b, 150), "{mode} on {threads} threads");
        }
        assert!(one != rollout(batch(randomized(), n, 43, mode, 1), 150), "a different seed gave the same run");
    }
}

/// A batch of N equals N single runs: env i driven alone through the `Task` interface on the
/// stream `env_rng(seed, i)` reproduces the batch's row i exactly, through several autoresets.
#[test]
fn batch_of_n_equals_n_single_runs() {
    // Drawn drive parameters: every env has its own stepper, so the batch steps env by env.
    check_batch_equals_single_runs(randomized(), 40);
}

/// The same with the drive parameters fixed, where the batch advances groups of
/// `STEP_GROUP` robots together on SIMD lanes (`DriveStepper::step_group`, at the widest
/// level this CPU has): full groups, a partial last group, and groups broken up by envs that
/// reset, all equal to `Task::step` on each env alone, bit for bit.
#[test]
fn simd_groups_equal_single_runs() {
    let cfg = LineFollowConfig::from_toml_str("[task]\ntime_limit = 0.7", "short episodes").unwrap();
    assert!(cfg.drive.is_fixed());
    check_batch_equals_single_runs(cfg, 5 * env_core::tasks::STEP_GROUP + 3);
}

/// The same where the group's first rulers and nearest points are also found on lanes
/// (`Course::probe_group`, one shared course): noisy, biased, scaled rulers, a second
/// ruler behind the axle (stepped by the scalar query), a course of lines and arcs with a
/// wider start spread (some robots lose the line and reset), on a half-turn course of arcs.
#[test]
fn sensor_lanes_equal_single_runs() {
    let ruler = |h: f64| {
        format!(
            "[[ruler]]\ndistance = {h}\nhalf_length = 0.08\ncells = 64\nnoise_std = 0.002\nscale = 1.05\nbias = 0.001\n"
        )
    };
    for course in ["", "[course]\nkind = \"quarter_circles\"\nradius = 1.0\n"] {
        let toml = format!(
            "[task]\ntime_limit = 0.7\n[start]\nlateral_offset = {{ uniform = [-0.06, 0.06] }}\nheading_error = {{ uniform = [-0.4, 0.4] }}\n{}{}{course}",
            ruler(0.15),
            ruler(-0.05)
        );
        let cfg = LineFollowConfig::from_toml_str(&toml, "noisy rulers").unwrap();
        check_batch_equals_single_runs(cfg, 3 * env_core::tasks::STEP_GROUP + 5);
    }
}

fn check_batch_equals_single_runs(cfg: LineFollowConfig, n: usize) {
    let (seed, steps) = (5, 200);
    let mut b = batch(cfg.clone(), n, seed, AutoresetMode::SameStep, 2);
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let task = LineFollowTask::new(cfg);
    let od = task.spec().obs_dim();
    let max_steps = task.spec().max_episode_steps;
    let mut singles: Vec<_> = (0..n).map(|_| task.make_env()).collect();
    let mut rngs: Vec<_> = (0..n).map(|i| env_rng(seed, i)).collect();
    let mut obs = vec![0.0f32; od];
    let mut elapsed = vec![0u64; n];
    for i in 0..n {
        task.reset(&mut singles[i], &mut rngs[i], &mut obs);
        assert_eq!(obs[..], bufs.obs[i * od..(i + 1) * od]);
    }
    let mut actions = vec![0.0; 2 * n];
    let mut ends = 0;
    for t in 0..steps {
        actions_for(&b, t, &mut actions);
        b.step(&actions, bufs.view()).unwrap();
        for i in 0..n {
            let tr = task.step(&mut singles[i], &mut rngs[i], &actions[2 * i..2 * i + 2], &mut obs);
            elapsed[i] += 1;
            assert_eq!(tr.reward, bufs.rewards[i], "env {i} step {t}");
            let done = tr.end.is_termination() || elapsed[i] >= max_steps;
            assert_eq!(done, bufs.terminated[i] || bufs.truncated[i], "env {i} step {t}");
            if done {
                ends += 1;
                assert_eq!(obs[..], bufs.final_obs[i * od..(i + 1) * od]);
                task.reset(&mut singles[i], &mut rngs[i], &mut obs);
                elapsed[i] = 0;
            }
            assert_eq!(obs[..], bufs.obs[i * od..(i + 1) * od], "env {i} step {t}");
            // The whole state and the episode's figures so far (course position, deviation), bit
            // for bit.
            let (mine, theirs) = (b.env(i), &singles[i]);
            let bits = |e: &<LineFollowTask as Task>::Env| {
                let mut m = vec![0.0; task.spec().metric_names.len()];
                task.metrics(e, &mut m);
                let mut v = e.drive_state().to_array().to_vec();
                v.extend(m);
                v.push(e.lateral_deviation());
                v.extend(e.readings().map(|r| r.exact));
                v.into_iter().map(f64::to_bits).collect::<Vec<_>>()
            };
            assert_eq!(bits(mine), bits(theirs), "env {i} step {t}");
        }
    }
    assert!(ends > n, "only {ends} episode ends: the test did not exercise autoreset");
}

#[test]
fn next_step_autoreset_follows_gymnasium() {
    let cfg = LineFollowConfig::from_toml_str("[task]\ntime_limit = 0.05", "short").unwrap();
    let mut b = batch(cfg, 3, 0, AutoresetMode::NextStep, 1);
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(Some(1), &mut bufs.obs).unwrap();
    let first = bufs.obs.clone();
    let actions = vec![0.5f32; 6];
    for _ in 0..4 {
        b.step(&actions, bufs.view()).unwrap();
        assert!(!bufs.truncated[0]);
    }
    b.step(&actions, bufs.view()).unwrap();
    assert!(bufs.truncated.iter().all(|&t| t) && bufs.terminated.iter().all(|&t| !t));
    assert!(bufs.end_reason.iter().all(|&r| r == 3) && bufs.episode_length.iter().all(|&l| l == 5));
    // The next step resets: first observation, reward 0, no flags, the action ignored.
    let nan = vec![f32::NAN; 6];
    b.step(&nan, bufs.view()).unwrap();
    assert_eq!(bufs.obs, first);
    assert!(bufs.rewards.iter().all(|&r| r == 0.0));
    assert!(bufs.terminated.iter().chain(&bufs.truncated).all(|&f| !f));
    assert!(bufs.end_reason.iter().all(|&r| r == 0));
    assert_eq!(b.elapsed_steps().collect::<Vec<_>>(), vec![0, 0, 0]);
}

#[test]
fn same_step_autoreset_reports_the_final_observation() {
    let cfg = LineFollowConfig::from_toml_str("[task]\ntime_limit = 0.05", "short").unwrap();
    let mut b = batch(cfg.clone(), 2, 0, AutoresetMode::SameStep, 1);
    let mut next = batch(cfg, 2, 0, AutoresetMode::NextStep, 1);
    let (mut bufs, mut nbufs) = (OwnedBuffers::for_batch(&b), OwnedBuffers::for_batch(&next));
    b.reset(None, &mut bufs.obs).unwrap();
    next.reset(None, &mut nbufs.obs).unwrap();
    let first = bufs.obs.clone();
    let actions = vec![0.4f32; 4];
    for _ in 0..5 {
        b.step(&actions, bufs.view()).unwrap();
        next.step(&actions, nbufs.view()).unwrap();
    }
    assert!(bufs.truncated.iter().all(|&t| t));
    assert_eq!(bufs.final_obs, nbufs.obs, "final observation");
    assert_eq!(bufs.obs, first, "the new episode's first observation");
    assert_eq!(bufs.rewards, nbufs.rewards);
    assert!((bufs.episode_return[0] - nbufs.episode_return[0]).abs() < 1e-6);
}

#[test]
fn disabled_autoreset_needs_a_masked_reset() {
    let cfg = LineFollowConfig::from_toml_str("[task]\ntime_limit = 0.02", "short").unwrap();
    let mut b = batch(cfg, 3, 0, AutoresetMode::Disabled, 1);
    let mut bufs = OwnedBuffers::for_batch(&b);
    let actions = vec![0.3f32; 6];
    assert_eq!(b.step(&actions, bufs.view()), Err(BatchError::NeedsReset { env: 0 }), "stepping before any reset");
    b.reset(None, &mut bufs.obs).unwrap();
    b.step(&actions, bufs.view()).unwrap();
    b.step(&actions, bufs.view()).unwrap();
    assert!(bufs.truncated.iter().all(|&t| t));
    assert_eq!(b.step(&actions, bufs.view()), Err(BatchError::NeedsReset { env: 0 }));
    let before = bufs.obs.clone();
    b.reset_masked(&[true, true, false], None, &mut bufs.obs).unwrap();
    assert_eq!(bufs.obs[8..], before[8..], "an unmasked row changed");
    assert_eq!(b.step(&actions, bufs.view()), Err(BatchError::NeedsReset { env: 2 }));
    b.reset_masked(&[false, false, true], None, &mut bufs.obs).unwrap();
    b.step(&actions, bufs.view()).unwrap();
}

/// Bad actions and buffers are refused with what was expected and what came; nothing is
/// stepped (the state and the random streams are untouched: the next good step gives what it
/// would have given).
#[test]
fn bad_input_is_refused_and_loses_nothing() {
    let mut b = batch(randomized(), 4, 3, AutoresetMode::NextStep, 1);
    let mut reference = batch(randomized(), 4, 3, AutoresetMode::NextStep, 1);
    let (mut bufs, mut rbufs) = (OwnedBuffers::for_batch(&b), OwnedBuffers::for_batch(&reference));
    b.reset(None, &mut bufs.obs).unwrap();
    reference.reset(None, &mut rbufs.obs).unwrap();
    let good = vec![0.5f32; 8];
    for (bad, env, index) in [(f32::NAN, 1, 0), (f32::INFINITY, 2, 1), (1.5, 3, 0), (-1.0001, 0, 1)] {
        let mut a = good.clone();
        a[2 * env + index] = bad;
        match b.step(&a, bufs.view()) {
            Err(BatchError::InvalidAction { env: e, index: i, value, reason, .. }) => {
                assert_eq!((e, i), (env, index));
                assert!(value.is_nan() == bad.is_nan() && (bad.is_nan() || value == bad));
                assert!(reason.contains("expected"), "{reason}");
            }
            other => panic!("{bad}: {other:?}"),
        }
    }
    let err = b.step(&good[..6], bufs.view()).unwrap_err();
    assert_eq!(err, BatchError::BufferSize { buffer: "actions", expected: 8, got: 6 });
    assert!(err.to_string().contains("expected 8"));
    b.step(&good, bufs.view()).unwrap();
    reference.step(&good, rbufs.view()).unwrap();
    assert_eq!(bufs.obs, rbufs.obs);
    assert_eq!(bufs.rewards, rbufs.rewards);
}

/// A bad value anywhere in the actions is found, in a whole block of eight values or in the
/// tail after the last (13 envs: 26 values), and nothing is stepped.
#[test]
fn bad_actions_are_found_at_every_position() {
    let n = 13;
    let mut b = batch(LineFollowConfig::default(), n, 3, AutoresetMode::NextStep, 1);
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let first = bufs.obs.clone();
    let good = vec![-1.0f32; 2 * n];
    for pos in 0..2 * n {
        for bad in [f32::NAN, f32::NEG_INFINITY, 1.0 + f32::EPSILON, -1.0001] {
            let mut a = good.clone();
            a[pos] = bad;
            match b.step(&a, bufs.view()) {
                Err(BatchError::InvalidAction { env, index, .. }) => assert_eq!((env, index), (pos / 2, pos % 2)),
                other => panic!("{bad} at {pos}: {other:?}"),
            }
        }
    }
    assert_eq!(bufs.obs, first, "a refused step wrote nothing");
    b.step(&good, bufs.view()).unwrap();
    b.step(&vec![1.0f32; 2 * n], bufs.view()).unwrap();
}

/// Parameters given as distributions are drawn per env at reset, inside their ranges, and
/// read back by `params()`; fixed ones are the same everywhere.
#[test]
fn parameters_are_drawn_per_env_and_read_back() {
    let n = 64;
    let mut b = batch(randomized(), n, 9, AutoresetMode::NextStep, 2);
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let names = b.spec().param_names.clone();
    let mut params = vec![0.0; n * names.len()];
    b.params(&mut params).unwrap();
    let column = |name: &str| -> Vec<f64> {
        let j = names.iter().position(|x| x == name).unwrap();
        params.chunks(names.len()).map(|r| r[j]).collect()
    };
    let mass = column("platform_mass");
    assert!(mass.iter().all(|m| (5.0..=9.0).contains(m)));
    assert!(mass.iter().any(|&m| (m - mass[0]).abs() > 0.1), "no spread: {mass:?}");
    let ind = column("inductance");
    assert!(ind.iter().all(|l| (2e-4..=2e-3).contains(l)));
    assert!(column("wheel_radius").iter().all(|&r| r == 0.075));
    let m = column("m");
    let pm = column("platform_mass");
    assert!(
        m.iter()
            .zip(&pm)
            .all(|(m, p)| (m - p - 0.8 - 2.0 * (0.00084375 + 361.0 * 1.2e-6) / 0.075f64.powi(2)).abs() < 1e-9)
    );
    // A new reset draws again.
    b.reset(None, &mut bufs.obs).unwrap();
    let mut again = vec![0.0; n * names.len()];
    b.params(&mut again).unwrap();
    assert_ne!(params, again);
}

fn config_with(mode: &str, currents: bool, previous: bool) -> LineFollowConfig {
    let text = format!(
        "{RANDOMIZED}\n[observation]\nmode = \"{mode}\"\ninclude_currents = {currents}\ninclude_previous_action = {previous}\n"
    );
    LineFollowConfig::from_toml_str(&text, "bounds").unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, .. ProptestConfig::default() })]

    /// Observations stay inside the declared bounds for any seed, observation layout and
    /// (valid) random actions, through terminations and autoresets.
    #[test]
    fn observations_stay_inside_their_declared_bounds(
        seed in 0u64..1000,
        mode in prop::sample::select(vec!["sensors", "privileged", "full"]),
        currents: bool,
        previous: bool,
        actions in prop::collection::vec(-1.0f32..=1.0, 2 * 8 * 60),
    ) {
        let mut b = batch(config_with(mode, currents, previous), 8, seed, AutoresetMode::SameStep, 1);
        let mut bufs = OwnedBuffers::for_batch(&b);
        b.reset(None, &mut bufs.obs).unwrap();
        let spec = b.spec().clone();
        let check = |obs: &[f32]| {
            for row in obs.chunks(spec.obs_dim()) {
                for (v, e) in row.iter().zip(&spec.observation) {
                    prop_assert!(v.is_finite() || e.high.is_infinite(), "{} = {v}", e.name);
                    prop_assert!(*v >= e.low && *v <= e.high, "{} = {v} outside [{}, {}]", e.name, e.low, e.high);
                }
            }
            Ok(())
        };
        check(&bufs.obs)?;
        for step in actions.chunks(16) {
            b.step(step, bufs.view()).unwrap();
            check(&bufs.obs)?;
            check(&bufs.final_obs)?;
            prop_assert!(bufs.rewards.iter().all(|r| r.is_finite()));
        }
    }
}

/// Asynchronous stepping (the env server's `send(actions, env_ids)`): stepping the envs in
/// subsets of varying order and size, on a pool shared with another batch, gives every env
/// the same trajectory bit for bit as stepping the whole batch, in every autoreset mode.
#[test]
fn subset_steps_equal_whole_batch_steps() {
    use env_core::batch::SpinPool;
    use std::sync::Arc;
    for mode in [AutoresetMode::NextStep, AutoresetMode::SameStep] {
        let n = 300;
        let mut whole = batch(randomized(), n, 9, mode, 1);
        let pool = Arc::new(SpinPool::new(2).unwrap());
        let mut parts = Batch::with_pool(LineFollowTask::new(randomized()), n, 9, mode, pool.clone()).unwrap();
        let _other = Batch::with_pool(LineFollowTask::new(randomized()), 40, 1, mode, pool).unwrap();
        let mut wb = OwnedBuffers::for_batch(&whole);
        whole.reset(None, &mut wb.obs).unwrap();
        let ids: Vec<u32> = (0..n as u32).collect();
        let od = whole.spec().obs_dim();
        let mut sobs = vec![0.0; n * od];
        parts.reset_subset(&ids, None, &mut sobs).unwrap();
        assert_eq!(sobs, wb.obs);
        let mut actions = vec![0.0; 2 * n];
        for t in 0..60 {
            actions_for(&whole, t, &mut actions);
            whole.step(&actions, wb.view()).unwrap();
            // A permutation of the envs, cut into subsets of 1 to 157 envs (from 128 on, the
            // shared pool steps them).
            let mut order: Vec<u32> = (0..n as u32).map(|i| (i * 29 + t as u32 * 11) % n as u32).collect();
            order.rotate_left(t % 5);
            let mut start = 0;
            while start < n {
                let k = (1 + (t * 37 + start) % 157).min(n - start);
                let sub = &order[start..start + k];
                let sub_actions: Vec<f32> =
                    sub.iter().flat_map(|&i| actions[2 * i as usize..2 * i as usize + 2].to_vec()).collect();
                let mut sb =
                    OwnedBuffers { obs: vec![0.0; k * od], final_obs: vec![0.0; k * od], ..Default::default() };
                sb.rewards = vec![0.0; k];
                sb.terminated = vec![false; k];
                sb.truncated = vec![false; k];
                sb.end_reason = vec![0; k];
                sb.episode_return = vec![0.0; k];
                sb.episode_length = vec![0; k];
                sb.final_metrics = vec![0.0; k * whole.spec().metric_names.len()];
                parts.step_subset(sub, &sub_actions, sb.view()).unwrap();
                for (r, &i) in sub.iter().enumerate() {
                    let i = i as usize;
                    assert_eq!(sb.obs[r * od..(r + 1) * od], wb.obs[i * od..(i + 1) * od], "obs env {i} step {t}");
                    assert_eq!(sb.rewards[r].to_bits(), wb.rewards[i].to_bits(), "reward env {i} step {t}");
                    assert_eq!((sb.terminated[r], sb.truncated[r]), (wb.terminated[i], wb.truncated[i]));
                    assert_eq!(sb.end_reason[r], wb.end_reason[i]);
                    if wb.end_reason[i] != 0 && mode == AutoresetMode::SameStep {
                        assert_eq!(sb.final_obs[r * od..(r + 1) * od], wb.final_obs[i * od..(i + 1) * od]);
                    }
                }
                start += k;
            }
        }
    }
}

/// Subset calls refuse repeated or out-of-range env ids, and bad actions, stepping nothing.
#[test]
fn subset_steps_refuse_bad_ids() {
    let mut b = batch(randomized(), 8, 0, AutoresetMode::NextStep, 1);
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let before = rollout_state(&b);
    let mut obs = vec![0.0; 2 * b.spec().obs_dim()];
    assert!(matches!(b.reset_subset(&[1, 1], None, &mut obs), Err(BatchError::EnvIds(m)) if m.contains("twice")));
    assert!(
        matches!(b.reset_subset(&[1, 8], None, &mut obs), Err(BatchError::EnvIds(m)) if m.contains("out of range"))
    );
    let mut one = OwnedBuffers::for_batch(&batch(randomized(), 1, 0, AutoresetMode::NextStep, 1));
    let e = b.step_subset(&[3], &[0.5, f32::NAN], one.view()).unwrap_err();
    assert!(matches!(e, BatchError::InvalidAction { env: 3, index: 1, .. }), "{e}");
    assert_eq!(before, rollout_state(&b));
}

fn rollout_state(b: &Batch<LineFollowTask>) -> Vec<u64> {
    let mut state = vec![0.0; b.num_envs() * b.spec().state_names.len()];
    b.state(&mut state).unwrap();
    state.iter().map(|v| v.to_bits()).collect()
}
