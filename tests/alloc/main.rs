//! No allocation per step: a counting global allocator around the system one, in a test
//! binary of its own so that no other test's allocations are counted. One test function, so
//! that the harness never runs two at once and each counts only its own allocations.

use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
use env_core::registry::{EnvEntry, Environment, TaskConfig, TaskVisitor};
use env_core::tasks::{LineFollowConfig, LineFollowTask};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        // SAFETY: forwarded unchanged to the system allocator.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// How the counted steps choose their actions.
#[derive(Clone, Copy, Debug)]
enum Actions {
    /// The env's baseline controller (`baseline_actions`).
    Baseline,
    /// Uniform random over the action space (an untrained policy: robots that lose the line,
    /// fall, crash into beacons), from a fixed xorshift sequence.
    Random,
    /// `Random`, given to a `Discrete` task as integer choices (`Batch::step_choices`).
    RandomChoices,
}

/// Allocations made by `steps` steps of `batch` under `actions`, after `warmup` uncounted
/// ones, and how many episodes ended in the counted steps.
fn count<T: env_core::tasks::Task>(batch: &mut Batch<T>, warmup: usize, steps: usize, how: Actions) -> (usize, usize) {
    let n = batch.num_envs();
    let mut bufs = OwnedBuffers::for_batch(batch);
    let mut actions = vec![0.0f32; batch.spec().action_dim() * n];
    let spec = batch.spec().clone();
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut choose = |batch: &mut Batch<T>, actions: &mut [f32]| match how {
        Actions::Baseline => batch.baseline_actions(actions).unwrap(),
        Actions::Random | Actions::RandomChoices => {
            for row in actions.chunks_exact_mut(spec.action_dim()) {
                for (a, e) in row.iter_mut().zip(&spec.action) {
                    state ^= state << 13;
                    state ^= state >> 7;
                    state ^= state << 17;
                    let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                    *a = match spec.action_kind {
                        env_core::tasks::ActionKind::Discrete(k) => ((u * k as f64) as u32).min(k - 1) as f32,
                        env_core::tasks::ActionKind::Continuous => e.low + (e.high - e.low) * u as f32,
                    };
                }
            }
        }
    };
    let mut choices = vec![0i64; if matches!(how, Actions::RandomChoices) { n } else { 0 }];
    let mut step = |batch: &mut Batch<T>, actions: &[f32], bufs: &mut OwnedBuffers| {
        if matches!(how, Actions::RandomChoices) {
            for (c, a) in choices.iter_mut().zip(actions) {
                *c = *a as i64;
            }
            batch.step_choices(&choices, bufs.view()).unwrap();
        } else {
            batch.step(actions, bufs.view()).unwrap();
        }
    };
    batch.reset(None, &mut bufs.obs).unwrap();
    for _ in 0..warmup {
        choose(batch, &mut actions);
        step(batch, &actions, &mut bufs);
    }
    let before = ALLOCATIONS.load(Ordering::SeqCst);
    let mut ends = 0;
    for _ in 0..steps {
        choose(batch, &mut actions);
        step(batch, &actions, &mut bufs);
        ends += bufs.end_reason.iter().filter(|&&r| r != 0).count();
    }
    (ALLOCATIONS.load(Ordering::SeqCst) - before, ends)
}

/// Stepping (with autoresets under every mode, driven by the baseline and by random actions, for a
/// `Discrete` task also as integer choices) and computing the baseline actions allocate
/// nothing once the batch exists, and closed-loop `evaluate` allocates only per call, on one thread or on the batch's pool, for every registered
/// environment's default scenario; and LineFollow's SIMD group path, with starts that lose
/// the line (terminations as well as truncations), allocates nothing either.
#[test]
fn stepping_allocates_nothing() {
    struct V(Vec<&'static str>);
    impl TaskVisitor for V {
        fn visit<T: Environment>(&mut self, entry: &'static EnvEntry) {
            let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs");
            let mut scenarios = vec![("defaults", toml::Table::new())];
            for c in entry.configs {
                scenarios.push((c, env_core::config::load_file(&dir.join(c)).unwrap()));
            }
            for (name, mut table) in scenarios {
                // Episodes of 30 control periods, so that the counted steps include many
                // autoresets (with fresh draws of whatever the scenario randomizes).
                let probe = T::from_config(T::Config::from_table(&table).unwrap());
                let limit = 30.0 * probe.spec().control_period;
                let o = [(String::from("task.time_limit"), toml::Value::Float(limit))];
                env_core::config::apply_overrides(&mut table, &o).unwrap();
                for threads in [1, 2] {
                    let discrete = matches!(probe.spec().action_kind, env_core::tasks::ActionKind::Discrete(_));
                    for (mode, how) in [
                        (AutoresetMode::NextStep, Actions::Baseline),
                        (AutoresetMode::SameStep, Actions::Baseline),
                        (AutoresetMode::NextStep, Actions::Random),
                        (AutoresetMode::NextStep, Actions::RandomChoices),
                    ] {
                        if matches!(how, Actions::RandomChoices) && !discrete {
                            continue;
                        }
                        let task = T::from_config(T::Config::from_table(&table).unwrap());
                        let n = 1024;
                        let mut batch = Batch::new(task, n, 1, mode, Some(threads)).unwrap();
                        let (allocated, ends) = count(&mut batch, 40, 100, how);
                        let what = format!("{} {name} ({mode}, {threads} threads, {how:?} actions)", entry.id);
                        assert!(ends >= n, "{what}: {ends} episode ends: autoreset was not exercised");
                        assert_eq!(allocated, 0, "{what}: {allocated} allocations in 100 steps");
                    }
                    // Closed-loop episodes allocate their buffers and results once per call,
                    // nothing per step: as many allocations for four episodes as for one.
                    let task = T::from_config(T::Config::from_table(&table).unwrap());
                    let mut batch = Batch::new(task, 256, 1, AutoresetMode::NextStep, Some(threads)).unwrap();
                    let policy = env_core::tasks::controllers::Baseline;
                    // One call first: the pool's workers may set up thread-local state on their
                    // first jobs.
                    batch.evaluate(&policy, 1, 2, None).unwrap();
                    let mut per_call = [0; 2];
                    for (slot, episodes) in per_call.iter_mut().zip([1, 4]) {
                        let before = ALLOCATIONS.load(Ordering::SeqCst);
                        let e = batch.evaluate(&policy, episodes, 3, None).unwrap();
                        *slot = ALLOCATIONS.load(Ordering::SeqCst) - before;
                        assert!(e.env_steps >= 256 * episodes as u64, "{}", entry.id);
                    }
                    assert_eq!(
                        per_call[0], per_call[1],
                        "{} {name} ({threads} threads): evaluate allocates per step",
                        entry.id
                    );
                }
            }
            self.0.push(entry.id);
        }
    }
    let mut visited = V(Vec::new());
    env_core::registry::visit_all(&mut visited);
    assert_eq!(visited.0, env_core::registry::env_ids().collect::<Vec<_>>());

    let cfg =
        LineFollowConfig::from_toml_str("[task]\ntime_limit = 0.3\n[start]\nheading_error = 0.5", "alloc").unwrap();
    let mut batch = Batch::new(LineFollowTask::new(cfg), 2048, 1, AutoresetMode::SameStep, Some(2)).unwrap();
    let (allocated, ends) = count(&mut batch, 10, 200, Actions::Baseline);
    assert!(ends >= 2048);
    assert_eq!(allocated, 0, "LineFollow with terminations: {allocated} allocations in 200 steps");

    // Snake-v0's whole episodes: the straight run, the beacons mapped, the replans of the
    // path as the map is refined, the slalom, the finish and the autoreset (the short
    // episodes above never leave the straight run).
    let task = env_core::tasks::snake::SnakeTask::new(
        env_core::tasks::snake::SnakeConfig::from_table(&toml::Table::new()).unwrap(),
    );
    let mut batch = Batch::new(task, 64, 1, AutoresetMode::NextStep, Some(2)).unwrap();
    let (allocated, ends) = count(&mut batch, 10, 2500, Actions::Baseline);
    assert!(ends >= 32, "Snake-v0: {ends} episode ends in 2500 steps");
    assert_eq!(allocated, 0, "Snake-v0 over whole episodes: {allocated} allocations in 2500 steps");
}
