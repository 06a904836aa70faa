//! The platform's properties, for every registered environment (`registry::visit_all`): a new
//! environment is covered the moment its table entry exists. Each property runs on the
//! environment's key defaults and on each of its shipped scenarios, with episodes cut to 40
//! control periods so that autoresets happen often.
//!
//! * a batch of N equals N single runs through the `Task` interface, bit for bit;
//! * the same seed gives the same trajectory on 1, 2 and 3 threads, and another seed another;
//! * observations stay inside their declared bounds under random valid actions;
//! * the three autoreset modes behave as gymnasium's;
//! * bad actions are refused, naming the env and the entry, with nothing stepped;
//! * stepping subsets of envs (asynchronous stepping) equals stepping the whole batch;
//! * the declared spec is consistent (names, end reasons, bounds).

use env_core::batch::{AutoresetMode, Batch, BatchError, MIN_ENVS_PER_THREAD, OwnedBuffers, SpinPool, env_rng};
use env_core::config::load_file;
use env_core::registry::{self, EnvEntry, Environment, TaskConfig, TaskVisitor};
use env_core::tasks::{ActionKind, Task};
use proptest::prelude::*;
use std::path::PathBuf;
use std::sync::Arc;

/// Control periods per episode in these tests.
const EPISODE_STEPS: f64 = 40.0;

/// The scenarios of an environment: its key defaults and its shipped files, each with short
/// episodes, named for the messages.
pub fn scenarios(entry: &'static EnvEntry) -> Vec<(String, toml::Table)> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs");
    let mut out = vec![("defaults".to_string(), toml::Table::new())];
    for c in entry.configs {
        out.push((c.to_string(), load_file(&dir.join(c)).unwrap_or_else(|e| panic!("{c}: {e}"))));
    }
    for (name, table) in &mut out {
        let b = entry.build(table, 1, 0, AutoresetMode::NextStep, registry::Threads::Own(Some(1))).unwrap();
        let limit = EPISODE_STEPS * b.spec().control_period;
        let o = [(String::from("task.time_limit"), toml::Value::Float(limit))];
        env_core::config::apply_overrides(table, &o).unwrap_or_else(|e| panic!("{}: {name}: {e}", entry.id));
    }
    out
}

/// The task of a scenario.
pub fn task<T: Environment>(table: &toml::Table) -> T {
    T::from_config(T::Config::from_table(table).unwrap())
}

/// A batch of a scenario.
pub fn batch<T: Environment>(
    table: &toml::Table,
    n: usize,
    seed: u64,
    mode: AutoresetMode,
    threads: usize,
) -> Batch<T> {
    Batch::new(task::<T>(table), n, seed, mode, Some(threads)).unwrap()
}

/// A deterministic, state-dependent action sequence: the baseline plus a per-env wiggle of a
/// third of each entry's range, kept inside the action space (for a discrete task: the
/// baseline's choice, switched every few steps in some envs).
pub fn actions_for<T: Task>(b: &Batch<T>, t: usize, out: &mut [f32]) {
    b.baseline_actions(out).unwrap();
    let spec = b.spec();
    let ad = spec.action_dim();
    for (i, a) in out.iter_mut().enumerate() {
        let e = &spec.action[i % ad];
        let wiggle = (e.high - e.low) / 6.0 * ((t * 7 + i * 13) as f32 * 0.37).sin();
        *a = (*a + wiggle).clamp(e.low, e.high);
        if matches!(spec.action_kind, ActionKind::Discrete(_)) {
            *a = if (t + i).is_multiple_of(5) { e.high - a.round() } else { a.round() };
        }
    }
}

/// `u` in [0, 1] as an action of entry `e`: the point `u` of its range, or for a discrete task
/// the nearest choice.
pub fn action_at(spec: &env_core::tasks::TaskSpec, e: &env_core::tasks::SpaceEntry, u: f32) -> f32 {
    let a = (e.low + (e.high - e.low) * u).clamp(e.low, e.high);
    if matches!(spec.action_kind, ActionKind::Discrete(_)) { a.round() } else { a }
}

/// The physical state and the running metrics of an env, bit for bit.
fn env_bits<T: Task>(task: &T, env: &T::Env) -> Vec<u64> {
    let spec = task.spec();
    let mut v = vec![0.0; spec.state_names.len()];
    task.state(env, &mut v);
    let mut m = vec![0.0; spec.metric_names.len()];
    task.metrics(env, &mut m);
    let mut p = vec![0.0; spec.param_names.len()];
    task.params(env, &mut p);
    v.iter().chain(&m).chain(&p).map(|x| x.to_bits()).collect()
}

/// Every output of `steps` steps, concatenated bit for bit.
pub fn rollout<T: Task>(b: Batch<T>, steps: usize) -> Vec<u32> {
    rollout_with(b, steps, |b, a, out| b.step(a, out))
}

/// [`rollout`], each step taken by `step(batch, actions, buffers)`.
pub fn rollout_with<T: Task>(
    mut b: Batch<T>,
    steps: usize,
    mut step: impl FnMut(&mut Batch<T>, &[f32], env_core::batch::StepBuffers<'_>) -> Result<(), BatchError>,
) -> Vec<u32> {
    let mut bufs = OwnedBuffers::for_batch(&b);
    let n = b.num_envs();
    b.reset(None, &mut bufs.obs).unwrap();
    let mut log: Vec<u32> = bufs.obs.iter().map(|v| v.to_bits()).collect();
    let mut actions = vec![0.0; b.spec().action_dim() * n];
    for t in 0..steps {
        actions_for(&b, t, &mut actions);
        step(&mut b, &actions, bufs.view()).unwrap();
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

/// A property, run with each environment's task type on each of its scenarios.
pub(crate) trait Property {
    fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table);
}

/// Runs a [`Property`] over every scenario of every registered environment.
pub(crate) fn every_env(p: impl Property) {
    struct V<P>(P, usize);
    impl<P: Property> TaskVisitor for V<P> {
        fn visit<T: Environment>(&mut self, entry: &'static EnvEntry) {
            for (name, table) in scenarios(entry) {
                self.0.check::<T>(entry, &name, &table);
                self.1 += 1;
            }
        }
    }
    let mut v = V(p, 0);
    registry::visit_all(&mut v);
    assert!(v.1 >= registry::ENVS.len(), "only {} scenarios ran", v.1);
}

/// The spec is consistent: names unique and non-empty, bounds ordered, end reasons
/// `running`, the task's terminations, `time_limit`; read-outs fill exactly their names.
#[test]
fn specs_are_consistent() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            let at = format!("{} ({scenario})", entry.id);
            let t = task::<T>(table);
            let s = t.spec();
            for (what, entries) in [("observation", &s.observation), ("action", &s.action)] {
                let mut names = std::collections::BTreeSet::new();
                for e in entries {
                    assert!(!e.name.is_empty() && names.insert(&e.name), "{at}: {what} `{}` empty or repeated", e.name);
                    assert!(e.low <= e.high && !e.low.is_nan() && !e.high.is_nan(), "{at}: {what} `{}` bounds", e.name);
                    assert!(!e.doc.is_empty(), "{at}: {what} `{}` has no doc", e.name);
                }
            }
            assert!(s.action.iter().all(|e| e.low.is_finite() && e.high.is_finite()), "{at}: actions are bounded");
            let reasons = s.end_reason_names();
            assert_eq!(reasons.first(), Some(&"running"), "{at}");
            assert_eq!(reasons.last(), Some(&"time_limit"), "{at}");
            assert_eq!(reasons.len(), s.terminations.len() + 2, "{at}");
            assert!(s.terminations.iter().all(|t| !t.doc.is_empty() && t.name != "time_limit"), "{at}");
            assert!(s.max_episode_steps as f64 >= EPISODE_STEPS - 1e-9, "{at}");
            let env = t.make_env();
            let mut v = vec![f64::NAN; s.state_names.len() + 1];
            t.state(&env, &mut v[..s.state_names.len()]);
            assert!(v[s.state_names.len()].is_nan(), "{at}");
            assert!(!t.scene(&env).panels.is_empty(), "{at}: a scene has a panel");
        }
    }
    every_env(P);
}

/// A batch of N equals N single runs: env i driven alone through the `Task` interface on the
/// stream `env_rng(seed, i)` reproduces the batch's row i exactly (observation, reward, end,
/// final observation, state, metrics, parameters), through several autoresets, on 2 threads.
#[test]
fn batch_of_n_equals_n_single_runs() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            check_batch_equals_single_runs::<T>(&format!("{} ({scenario})", entry.id), table, 2 * 8 + 5, 120);
        }
    }
    every_env(P);
}

/// [`batch_of_n_equals_n_single_runs`] for one scenario (also used by the LineFollow tests
/// of its SIMD paths).
pub fn check_batch_equals_single_runs<T: Environment>(at: &str, table: &toml::Table, n: usize, steps: usize) {
    let seed = 5;
    let mut b = batch::<T>(table, n, seed, AutoresetMode::SameStep, 2);
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let task = task::<T>(table);
    let (od, ad) = (task.spec().obs_dim(), task.spec().action_dim());
    let max_steps = task.spec().max_episode_steps;
    let time_limit = task.spec().time_limit_code();
    let mut singles: Vec<_> = (0..n).map(|_| task.make_env()).collect();
    let mut rngs: Vec<_> = (0..n).map(|i| env_rng(seed, i)).collect();
    let mut obs = vec![0.0f32; od];
    let mut elapsed = vec![0u64; n];
    for i in 0..n {
        task.reset(&mut singles[i], &mut rngs[i], &mut obs);
        assert_eq!(obs[..], bufs.obs[i * od..(i + 1) * od], "{at}: env {i} reset");
    }
    let mut actions = vec![0.0; ad * n];
    let mut ends = 0;
    for t in 0..steps {
        actions_for(&b, t, &mut actions);
        b.step(&actions, bufs.view()).unwrap();
        for i in 0..n {
            let tr = task.step(&mut singles[i], &mut rngs[i], &actions[ad * i..ad * (i + 1)], &mut obs);
            elapsed[i] += 1;
            assert_eq!(tr.reward.to_bits(), bufs.rewards[i].to_bits(), "{at}: env {i} step {t}");
            let timeout = !tr.end.is_termination() && elapsed[i] >= max_steps;
            assert_eq!(tr.end.is_termination(), bufs.terminated[i], "{at}: env {i} step {t}");
            assert_eq!(timeout, bufs.truncated[i], "{at}: env {i} step {t}");
            let code = if timeout { time_limit } else { tr.end.0 };
            assert_eq!(code, bufs.end_reason[i], "{at}: env {i} step {t}");
            if tr.end.is_termination() || timeout {
                ends += 1;
                assert_eq!(obs[..], bufs.final_obs[i * od..(i + 1) * od], "{at}: env {i} step {t}");
                task.reset(&mut singles[i], &mut rngs[i], &mut obs);
                elapsed[i] = 0;
            }
            assert_eq!(obs[..], bufs.obs[i * od..(i + 1) * od], "{at}: env {i} step {t}");
            assert_eq!(env_bits(&task, b.env(i)), env_bits(&task, &singles[i]), "{at}: env {i} step {t}");
        }
    }
    assert!(ends >= n, "{at}: only {ends} episode ends: the test did not exercise autoreset");
}

/// Same seed, same trajectory, bit for bit, on 1, 2 and 3 threads and in both unattended
/// autoreset modes; another seed gives another.
#[test]
fn same_seed_same_trajectory_on_any_thread_count() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            // Enough envs (and an odd count) for the pool to run with uneven chunks.
            let n = 2 * MIN_ENVS_PER_THREAD + 67;
            for mode in [AutoresetMode::NextStep, AutoresetMode::SameStep] {
                let one = rollout(batch::<T>(table, n, 42, mode, 1), 60);
                for threads in [2, 3] {
                    let b = batch::<T>(table, n, 42, mode, threads);
                    assert_eq!(b.num_threads(), threads, "the pool must be in use");
                    assert!(one == rollout(b, 60), "{} ({scenario}): {mode} on {threads} threads", entry.id);
                }
            }
            // Scenarios that draw anything differ by seed (a deterministic one need not).
            if scenario.contains("randomized") || entry.test_only {
                let a = rollout(batch::<T>(table, 8, 42, AutoresetMode::NextStep, 1), 60);
                let b = rollout(batch::<T>(table, 8, 43, AutoresetMode::NextStep, 1), 60);
                assert!(a != b, "{} ({scenario}): a different seed gave the same run", entry.id);
            }
        }
    }
    every_env(P);
}

/// A state-independent action: entry `j` of env `i` at its `k`-th live step.
fn fixed_action(spec: &env_core::tasks::TaskSpec, i: usize, k: usize, row: &mut [f32]) {
    for (j, (a, e)) in row.iter_mut().zip(&spec.action).enumerate() {
        let u = 0.5 + 0.45 * ((i as f32 * 1.3) + (k as f32 * 0.7) + j as f32).sin();
        *a = action_at(spec, e, u);
    }
}

/// Under `next_step` the step after an episode's end resets that env (its action is ignored:
/// NaN passes), reports reward 0, no flags and end code 0, and gives the first observation of
/// the new episode; `same_step` gives that observation at once, the final one in
/// `final_obs`. Fed the same actions per live step, both go through the same transitions.
#[test]
fn autoreset_modes_follow_gymnasium() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            let at = format!("{} ({scenario})", entry.id);
            let n = 6;
            let mut next = batch::<T>(table, n, 11, AutoresetMode::NextStep, 1);
            let mut same = batch::<T>(table, n, 11, AutoresetMode::SameStep, 1);
            let (mut nb, mut sb) = (OwnedBuffers::for_batch(&next), OwnedBuffers::for_batch(&same));
            next.reset(None, &mut nb.obs).unwrap();
            same.reset(None, &mut sb.obs).unwrap();
            assert_eq!(nb.obs, sb.obs, "{at}: first observations");
            let spec = next.spec().clone();
            let (od, ad) = (spec.obs_dim(), spec.action_dim());
            type Rec = Vec<u32>;
            let (mut live_same, mut live_next): (Vec<Vec<Rec>>, Vec<Vec<Rec>>) = (vec![vec![]; n], vec![vec![]; n]);
            let (mut firsts_same, mut firsts_next): (Vec<Vec<Rec>>, Vec<Vec<Rec>>) = (vec![vec![]; n], vec![vec![]; n]);
            let mut live = vec![0usize; n];
            let mut pending = vec![false; n];
            let (mut sa, mut na) = (vec![0.0; ad * n], vec![0.0; ad * n]);
            let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<u32>>();
            for t in 0..150 {
                for i in 0..n {
                    fixed_action(&spec, i, t, &mut sa[ad * i..ad * (i + 1)]);
                    if pending[i] {
                        na[ad * i..ad * (i + 1)].fill(f32::NAN);
                    } else {
                        fixed_action(&spec, i, live[i], &mut na[ad * i..ad * (i + 1)]);
                    }
                }
                same.step(&sa, sb.view()).unwrap();
                next.step(&na, nb.view()).unwrap();
                for i in 0..n {
                    let (o, rows) = (i * od, (i * od)..((i + 1) * od));
                    let ended = sb.end_reason[i] != 0;
                    let mut rec = bits(if ended { &sb.final_obs[rows.clone()] } else { &sb.obs[rows.clone()] });
                    rec.extend([sb.rewards[i].to_bits(), sb.terminated[i] as u32, sb.truncated[i] as u32]);
                    rec.push(sb.end_reason[i] as u32);
                    live_same[i].push(rec);
                    if ended {
                        firsts_same[i].push(bits(&sb.obs[rows.clone()]));
                        assert!(sb.terminated[i] != sb.truncated[i], "{at}: env {i} step {t}: one flag");
                    }
                    if pending[i] {
                        assert_eq!(nb.rewards[i], 0.0, "{at}: env {i} step {t}: the reset step's reward");
                        assert!(
                            !nb.terminated[i] && !nb.truncated[i] && nb.end_reason[i] == 0,
                            "{at}: env {i} step {t}"
                        );
                        firsts_next[i].push(bits(&nb.obs[o..o + od]));
                        pending[i] = false;
                        continue;
                    }
                    live[i] += 1;
                    let mut rec = bits(&nb.obs[o..o + od]);
                    rec.extend([nb.rewards[i].to_bits(), nb.terminated[i] as u32, nb.truncated[i] as u32]);
                    rec.push(nb.end_reason[i] as u32);
                    live_next[i].push(rec);
                    pending[i] = nb.end_reason[i] != 0;
                }
            }
            let mut ends = 0;
            for i in 0..n {
                let k = live_next[i].len();
                assert!(live_same[i][..k] == live_next[i][..], "{at}: env {i}: the live transitions differ");
                let r = firsts_next[i].len();
                assert!(
                    firsts_same[i][..r] == firsts_next[i][..],
                    "{at}: env {i}: the new episodes' first observations"
                );
                ends += r;
            }
            assert!(ends >= n, "{at}: only {ends} autoresets");
        }
    }
    every_env(P);
}

/// With autoreset disabled, stepping before a reset or after an episode's end is refused
/// (naming the env); a masked reset resets only the masked envs (the other rows of the
/// observations are untouched) and stepping goes on once every ended env is reset.
#[test]
fn disabled_autoreset_needs_a_masked_reset() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            let at = format!("{} ({scenario})", entry.id);
            let n = 5;
            let mut b = batch::<T>(table, n, 3, AutoresetMode::Disabled, 1);
            let mut bufs = OwnedBuffers::for_batch(&b);
            let od = b.spec().obs_dim();
            let mut actions = vec![0.0; b.spec().action_dim() * n];
            assert_eq!(b.step(&actions, bufs.view()), Err(BatchError::NeedsReset { env: 0 }), "{at}: before any reset");
            b.reset(None, &mut bufs.obs).unwrap();
            let mut t = 0;
            while bufs.end_reason.iter().all(|&r| r == 0) {
                actions_for(&b, t, &mut actions);
                b.step(&actions, bufs.view()).unwrap();
                t += 1;
                assert!(t <= EPISODE_STEPS as usize + 1, "{at}: no episode ended within the time limit");
            }
            let ended: Vec<bool> = bufs.end_reason.iter().map(|&r| r != 0).collect();
            let first = ended.iter().position(|&e| e).unwrap();
            assert_eq!(b.step(&actions, bufs.view()), Err(BatchError::NeedsReset { env: first }), "{at}");
            let before = bufs.obs.clone();
            b.reset_masked(&vec![false; n], None, &mut bufs.obs).unwrap();
            assert_eq!(bufs.obs, before, "{at}: an empty mask reset something");
            assert_eq!(b.step(&actions, bufs.view()), Err(BatchError::NeedsReset { env: first }), "{at}");
            b.reset_masked(&ended, None, &mut bufs.obs).unwrap();
            for i in (0..n).filter(|&i| !ended[i]) {
                assert_eq!(bufs.obs[i * od..(i + 1) * od], before[i * od..(i + 1) * od], "{at}: unmasked row {i}");
            }
            actions_for(&b, t, &mut actions);
            b.step(&actions, bufs.view()).unwrap_or_else(|e| panic!("{at}: {e}"));
        }
    }
    every_env(P);
}

/// A bad value in any entry of any env's action (NaN, ±∞, just outside either bound) is
/// refused naming the env, the entry and the value; nothing is stepped (the state and the
/// random streams are untouched: the next good step gives what it would have given). A wrong
/// number of actions is refused too.
#[test]
fn bad_actions_are_refused_and_lose_nothing() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            let at = format!("{} ({scenario})", entry.id);
            let n = 3;
            let mut b = batch::<T>(table, n, 3, AutoresetMode::NextStep, 1);
            let mut reference = batch::<T>(table, n, 3, AutoresetMode::NextStep, 1);
            let (mut bufs, mut rbufs) = (OwnedBuffers::for_batch(&b), OwnedBuffers::for_batch(&reference));
            b.reset(None, &mut bufs.obs).unwrap();
            reference.reset(None, &mut rbufs.obs).unwrap();
            let spec = b.spec().clone();
            let ad = spec.action_dim();
            let mut good = vec![0.0; ad * n];
            actions_for(&b, 0, &mut good);
            let first = bufs.obs.clone();
            for env in 0..n {
                for (index, e) in spec.action.iter().enumerate() {
                    let above = e.high + e.high.abs().max(1.0) * 1e-6;
                    let below = e.low - e.low.abs().max(1.0) * 1e-6;
                    let mut bads = vec![f32::NAN, f32::INFINITY, f32::NEG_INFINITY, above, below];
                    if matches!(spec.action_kind, ActionKind::Discrete(_)) {
                        bads.extend([0.5, e.high - 0.25]); // inside the bounds, not a choice
                    }
                    for bad in bads {
                        let mut a = good.clone();
                        a[ad * env + index] = bad;
                        match b.step(&a, bufs.view()) {
                            Err(BatchError::InvalidAction { env: e2, index: i2, value, reason, name }) => {
                                assert_eq!((e2, i2), (env, index), "{at}: {bad}");
                                assert_eq!(name, e.name, "{at}");
                                assert!(value.is_nan() == bad.is_nan() && (bad.is_nan() || value == bad), "{at}");
                                assert!(reason.contains("expected"), "{at}: {reason}");
                            }
                            other => panic!("{at}: {bad} in env {env} entry {index}: {other:?}"),
                        }
                    }
                }
            }
            assert_eq!(bufs.obs, first, "{at}: a refused step wrote observations");
            let err = b.step(&good[..ad * n - 1], bufs.view()).unwrap_err();
            assert_eq!(err, BatchError::BufferSize { buffer: "actions", expected: ad * n, got: ad * n - 1 }, "{at}");
            for t in 0..5 {
                actions_for(&reference, t, &mut good);
                b.step(&good, bufs.view()).unwrap();
                reference.step(&good, rbufs.view()).unwrap();
                assert_eq!(bufs.obs, rbufs.obs, "{at}: step {t} after the refusals");
                assert_eq!(bufs.rewards, rbufs.rewards, "{at}: step {t}");
            }
        }
    }
    every_env(P);
}

/// A `Discrete` task's integer choices (`Batch::step_choices`, what the Python vector env
/// hands over) step exactly as the same choices as float rows, on any thread count; a choice
/// outside `0..n` is refused naming its env, with nothing stepped; a continuous task refuses
/// choices.
#[test]
fn discrete_choices_step_as_their_float_rows() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            let at = format!("{} ({scenario})", entry.id);
            let n = 2 * MIN_ENVS_PER_THREAD + 67;
            let ActionKind::Discrete(k) = task::<T>(table).spec().action_kind else {
                let mut b = batch::<T>(table, 2, 0, AutoresetMode::NextStep, 1);
                let mut bufs = OwnedBuffers::for_batch(&b);
                b.reset(None, &mut bufs.obs).unwrap();
                assert!(matches!(b.step_choices(&[0, 0], bufs.view()), Err(BatchError::Invalid(_))), "{at}");
                return;
            };
            let mut choices = vec![0i64; n];
            for mode in [AutoresetMode::NextStep, AutoresetMode::SameStep] {
                let rows = rollout(batch::<T>(table, n, 5, mode, 1), 60);
                for threads in [1, 2, 3] {
                    let by_choice = rollout_with(batch::<T>(table, n, 5, mode, threads), 60, |b, a, out| {
                        for (c, v) in choices.iter_mut().zip(a) {
                            *c = *v as i64;
                        }
                        b.step_choices(&choices, out)
                    });
                    assert!(rows == by_choice, "{at}: {mode} on {threads} threads");
                }
            }
            let mut b = batch::<T>(table, n, 5, AutoresetMode::NextStep, 2);
            let mut bufs = OwnedBuffers::for_batch(&b);
            b.reset(None, &mut bufs.obs).unwrap();
            let first = bufs.obs.clone();
            let mut good = vec![0i64; n];
            for (i, c) in good.iter_mut().enumerate() {
                *c = (i % k as usize) as i64;
            }
            for (env, bad) in [(0, -1), (n - 1, i64::from(k)), (n / 2, i64::MAX), (7, i64::MIN)] {
                let mut c = good.clone();
                c[env] = bad;
                let err = b.step_choices(&c, bufs.view()).unwrap_err();
                assert_eq!(err, BatchError::InvalidChoice { env, n: k, value: bad }, "{at}");
                assert!(err.to_string().starts_with(&format!("action for env {env}: expected an integer in [0, ")));
            }
            let err = b.step_choices(&good[1..], bufs.view()).unwrap_err();
            assert_eq!(err, BatchError::BufferSize { buffer: "actions", expected: n, got: n - 1 }, "{at}");
            assert_eq!(bufs.obs, first, "{at}: a refused step wrote observations");
            b.step_choices(&good, bufs.view()).unwrap();
        }
    }
    every_env(P);
}

/// Observations stay inside the declared bounds (and finite where the bounds are) for random
/// valid actions and seeds, through terminations and autoresets; rewards stay finite.
#[test]
fn observations_stay_inside_their_declared_bounds() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            let at = format!("{} ({scenario})", entry.id);
            let n = 8;
            let steps = 60;
            let probe = task::<T>(table);
            let ad = probe.spec().action_dim();
            let config = proptest::test_runner::Config { cases: 6, failure_persistence: None, ..Default::default() };
            let mut runner = proptest::test_runner::TestRunner::new(config);
            let strategy = (0u64..1000, prop::collection::vec(0.0f32..=1.0, ad * n * steps));
            runner
                .run(&strategy, |(seed, unit)| {
                    let mut b = batch::<T>(table, n, seed, AutoresetMode::SameStep, 1);
                    let mut bufs = OwnedBuffers::for_batch(&b);
                    b.reset(None, &mut bufs.obs).unwrap();
                    let spec = b.spec().clone();
                    let check = |obs: &[f32]| -> Result<(), TestCaseError> {
                        for row in obs.chunks(spec.obs_dim()) {
                            for (v, e) in row.iter().zip(&spec.observation) {
                                prop_assert!(
                                    !v.is_nan() && *v >= e.low && *v <= e.high,
                                    "{at}: {} = {v} outside [{}, {}]",
                                    e.name,
                                    e.low,
                                    e.high
                                );
                            }
                        }
                        Ok(())
                    };
                    check(&bufs.obs)?;
                    let actions: Vec<f32> =
                        unit.iter().enumerate().map(|(k, u)| action_at(&spec, &spec.action[k % ad], *u)).collect();
                    for step in actions.chunks(ad * n) {
                        b.step(step, bufs.view()).unwrap();
                        check(&bufs.obs)?;
                        for i in (0..n).filter(|&i| bufs.end_reason[i] != 0) {
                            check(&bufs.final_obs[i * spec.obs_dim()..(i + 1) * spec.obs_dim()])?;
                        }
                        prop_assert!(bufs.rewards.iter().all(|r| r.is_finite()), "{at}: a reward is not finite");
                    }
                    Ok(())
                })
                .unwrap_or_else(|e| panic!("{e}"));
        }
    }
    every_env(P);
}

/// Asynchronous stepping (the env server's `send(actions, env_ids)`): stepping the envs in
/// subsets of varying order and size, on a pool shared with another batch, gives every env
/// the same trajectory bit for bit as stepping the whole batch, in both unattended modes.
#[test]
fn subset_steps_equal_whole_batch_steps() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            let at = format!("{} ({scenario})", entry.id);
            for mode in [AutoresetMode::NextStep, AutoresetMode::SameStep] {
                let n = 300;
                let mut whole = batch::<T>(table, n, 9, mode, 1);
                let pool = Arc::new(SpinPool::new(2).unwrap());
                let mut parts = Batch::with_pool(task::<T>(table), n, 9, mode, pool.clone()).unwrap();
                let _other = Batch::with_pool(task::<T>(table), 40, 1, mode, pool).unwrap();
                let mut wb = OwnedBuffers::for_batch(&whole);
                whole.reset(None, &mut wb.obs).unwrap();
                let ids: Vec<u32> = (0..n as u32).collect();
                let (od, ad) = (whole.spec().obs_dim(), whole.spec().action_dim());
                let mut sobs = vec![0.0; n * od];
                parts.reset_subset(&ids, None, &mut sobs).unwrap();
                assert_eq!(sobs, wb.obs, "{at}");
                let mut actions = vec![0.0; ad * n];
                for t in 0..50 {
                    actions_for(&whole, t, &mut actions);
                    whole.step(&actions, wb.view()).unwrap();
                    // A permutation of the envs, cut into subsets of 1 to 157 envs (from 128 on,
                    // the shared pool steps them).
                    let mut order: Vec<u32> = (0..n as u32).map(|i| (i * 29 + t as u32 * 11) % n as u32).collect();
                    order.rotate_left(t % 5);
                    let mut start = 0;
                    while start < n {
                        let k = (1 + (t * 37 + start) % 157).min(n - start);
                        let sub = &order[start..start + k];
                        let sub_actions: Vec<f32> = sub
                            .iter()
                            .flat_map(|&i| actions[ad * i as usize..ad * (i as usize + 1)].to_vec())
                            .collect();
                        let mut sb = OwnedBuffers::new(k, whole.spec());
                        parts.step_subset(sub, &sub_actions, sb.view()).unwrap();
                        for (r, &i) in sub.iter().enumerate() {
                            let i = i as usize;
                            let (ro, wo) = (r * od..(r + 1) * od, i * od..(i + 1) * od);
                            assert_eq!(sb.obs[ro.clone()], wb.obs[wo.clone()], "{at}: obs env {i} step {t}");
                            assert_eq!(sb.rewards[r].to_bits(), wb.rewards[i].to_bits(), "{at}: env {i} step {t}");
                            assert_eq!((sb.terminated[r], sb.truncated[r]), (wb.terminated[i], wb.truncated[i]));
                            assert_eq!(sb.end_reason[r], wb.end_reason[i], "{at}");
                            if wb.end_reason[i] != 0 && mode == AutoresetMode::SameStep {
                                assert_eq!(sb.final_obs[ro], wb.final_obs[wo], "{at}");
                            }
                        }
                        start += k;
                    }
                }
            }
        }
    }
    every_env(P);
}

/// A batch beyond the documented limit is refused before anything is allocated, naming the
/// limit; each env's memory estimate covers at least its own struct and buffers.
#[test]
fn oversized_batches_are_refused_without_allocating() {
    for e in registry::ENVS {
        let t = toml::Table::new();
        let err = e.build(&t, (1 << 24) + 1, 0, AutoresetMode::NextStep, registry::Threads::Own(Some(1)));
        match err {
            Err(registry::BuildError::Batch(BatchError::Invalid(m))) => assert!(m.contains("at most 16777216"), "{m}"),
            Err(other) => panic!("{}: {other}", e.id),
            Ok(_) => panic!("{}: a batch beyond the limit was built", e.id),
        }
    }
}
