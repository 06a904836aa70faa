//! Controllers in closed loop inside the batch (issue 13), for every registered environment:
//!
//! * `evaluate` runs exactly the episodes of stepping the same controller through
//!   `policy_actions` (the paper controller with per-env gains, and state feedback), on 1 and
//!   2 threads, whatever the autoreset mode of the reference;
//! * the envs' own gains survive an `evaluate_gains`; bad gains are refused naming the env and
//!   the gain, with nothing set;
//! * state feedback with `K = 0` drives the equilibrium's input `u*`.

use crate::every_env::{Property, batch, every_env};
use env_core::batch::{AutoresetMode, Batch, BatchError, MIN_ENVS_PER_THREAD, OwnedBuffers};
use env_core::registry::{EnvEntry, Environment};
use env_core::tasks::controllers::{Baseline, Policy, StateFeedback};
use env_core::tasks::{Evaluation, Task};

/// The episodes of stepping `b` with `policy`'s actions from `reset(seed)` on until every env
/// has finished `episodes`, recorded as `evaluate` records them.
fn stepped<T: Task, P: Policy<T>>(b: &mut Batch<T>, policy: &P, episodes: usize, seed: u64) -> Evaluation {
    let n = b.num_envs();
    let md = b.spec().metric_names.len();
    let mut bufs = OwnedBuffers::for_batch(b);
    let mut actions = vec![0.0f32; n * b.spec().action_dim()];
    b.reset(Some(seed), &mut bufs.obs).unwrap();
    let mut e = Evaluation {
        episodes,
        returns: vec![0.0; n * episodes],
        lengths: vec![0; n * episodes],
        end_reasons: vec![0; n * episodes],
        metrics: vec![0.0; n * episodes * md],
        env_steps: 0,
    };
    let mut done = vec![0usize; n];
    while done.iter().any(|&d| d < episodes) {
        b.policy_actions(policy, &mut actions).unwrap();
        b.step(&actions, bufs.view()).unwrap();
        for (i, d) in done.iter_mut().enumerate() {
            if bufs.end_reason[i] == 0 || *d == episodes {
                continue;
            }
            let at = i * episodes + *d;
            e.returns[at] = bufs.episode_return[i];
            e.lengths[at] = bufs.episode_length[i];
            e.end_reasons[at] = bufs.end_reason[i];
            e.metrics[at * md..(at + 1) * md].copy_from_slice(&bufs.final_metrics[i * md..(i + 1) * md]);
            e.env_steps += bufs.episode_length[i] as u64;
            *d += 1;
        }
    }
    e
}

fn assert_same(at: &str, a: &Evaluation, b: &Evaluation) {
    assert_eq!(a.lengths, b.lengths, "{at}: lengths");
    assert_eq!(a.end_reasons, b.end_reasons, "{at}: end reasons");
    let bits32 = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let bits64 = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits32(&a.returns), bits32(&b.returns), "{at}: returns");
    assert_eq!(bits64(&a.metrics), bits64(&b.metrics), "{at}: metrics");
    assert_eq!(a.env_steps, a.lengths.iter().map(|&l| l as u64).sum::<u64>(), "{at}: env steps");
}

/// Gains for env `i`: each default moved by a per-env fraction of its search interval, kept
/// in range.
fn spread_gains(spec: &env_core::tasks::TaskSpec, n: usize) -> Vec<f64> {
    let c = &spec.controller;
    let mut g = Vec::with_capacity(n * c.dim());
    for i in 0..n {
        for (j, e) in c.gains.iter().enumerate() {
            let w = 0.15 * ((i * 7 + j * 3) as f64 * 0.61).sin() * (e.search.1 - e.search.0);
            g.push((e.default + w).clamp(e.low.max(e.search.0), e.high.min(e.search.1)));
        }
    }
    g
}

/// `evaluate` of the paper controller with per-env gains equals stepping it through
/// `baseline_actions` after `set_gains`, on 1 and 2 threads (a batch large enough for the
/// pool), against a reference under `next_step` autoresets; the envs' own gains are back
/// afterwards.
#[test]
fn evaluate_equals_stepping_the_paper_controller() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            let n = 2 * MIN_ENVS_PER_THREAD + 5;
            let seed = 11;
            let mut reference = batch::<T>(table, n, 0, AutoresetMode::NextStep, 1);
            let gains = spread_gains(reference.spec(), n);
            reference.set_gains(&gains).unwrap();
            let want = stepped(&mut reference, &Baseline, 2, seed);
            for threads in [1, 2] {
                let at = format!("{} ({scenario}), {threads} threads", entry.id);
                let mut b = batch::<T>(table, n, 3, AutoresetMode::SameStep, threads);
                let k = b.spec().controller.dim();
                let mut own = vec![0.0; n * k];
                b.gains(&mut own).unwrap();
                assert_eq!(own, b.spec().controller.defaults().repeat(n), "{at}: the config's gains");
                let got = b.evaluate_gains(&gains, 2, seed, None).unwrap();
                assert_same(&at, &got, &want);
                let mut after = vec![0.0; n * k];
                b.gains(&mut after).unwrap();
                assert_eq!(after, own, "{at}: the envs' own gains are restored");
            }
        }
    }
    every_env(P);
}

/// `evaluate` of state feedback equals stepping it through `policy_actions`, for every
/// environment that has one, with a different `K` per env.
#[test]
fn evaluate_equals_stepping_state_feedback() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            let n = 2 * MIN_ENVS_PER_THREAD + 3;
            let mut reference = batch::<T>(table, n, 0, AutoresetMode::NextStep, 1);
            let Some(f) = reference.spec().feedback.clone() else { return };
            let (ns, m) = f.dims();
            let k: Vec<f64> = (0..n * m * ns)
                .map(|i| 0.3 * ((i as f64) * 0.77).sin() * if i % 3 == 0 { 10.0 } else { 1.0 })
                .collect();
            let policy = StateFeedback::new(reference.spec(), n, &k, Some(0.4)).unwrap();
            let want = stepped(&mut reference, &policy, 1, 5);
            let mut b = batch::<T>(table, n, 9, AutoresetMode::Disabled, 2);
            let got = b.evaluate(&policy, 1, 5, None).unwrap();
            assert_same(&format!("{} ({scenario})", entry.id), &got, &want);
            // Afterwards every episode has ended: under `disabled` a step needs a reset.
            let mut bufs = OwnedBuffers::for_batch(&b);
            let actions = vec![0.0; n * m];
            assert!(matches!(b.step(&actions, bufs.view()), Err(BatchError::NeedsReset { env: 0 })));
        }
    }
    every_env(P);
}

/// Bad gains are refused with the env and the gain named, and nothing is set.
#[test]
fn bad_gains_are_refused_and_nothing_is_set() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            if scenario != "defaults" {
                return;
            }
            let at = entry.id;
            let n = 4;
            let mut b = batch::<T>(table, n, 0, AutoresetMode::NextStep, 1);
            let c = b.spec().controller.clone();
            let k = c.dim();
            let defaults = c.defaults().repeat(n);
            let mut bad = defaults.clone();
            bad[2 * k] = f64::NAN;
            let e = b.set_gains(&bad).unwrap_err().to_string();
            assert!(e.contains(&format!("gain \"{}\" of env 2", c.gains[0].name)) && e.contains("NaN"), "{at}: {e}");
            if let Some(j) = c.gains.iter().position(|g| g.low.is_finite()) {
                let mut bad = defaults.clone();
                bad[3 * k + j] = c.gains[j].low - 1.0;
                let e = b.set_gains(&bad).unwrap_err().to_string();
                assert!(e.contains(&format!("gain \"{}\" of env 3", c.gains[j].name)), "{at}: {e}");
            }
            let e = b.set_gains(&defaults[1..]).unwrap_err().to_string();
            assert!(e.contains("gains"), "{at}: {e}");
            let mut now = vec![0.0; n * k];
            b.gains(&mut now).unwrap();
            assert_eq!(now, defaults, "{at}: nothing was set");
            if let Some(f) = b.spec().feedback.clone() {
                let (ns, m) = f.dims();
                let mut kk = vec![0.0; n * m * ns];
                assert!(StateFeedback::new(b.spec(), n, &kk[1..], None).unwrap_err().contains("expected"), "{at}");
                kk[m * ns + 1] = f64::INFINITY;
                let e = StateFeedback::new(b.spec(), n, &kk, None).unwrap_err();
                assert!(e.contains("K of env 1"), "{at}: {e}");
            }
            assert!(matches!(b.evaluate(&Baseline, 0, 0, None), Err(BatchError::Controller(_))), "{at}");
            // Results that would not fit in memory are refused, not an abort.
            let e = b.evaluate(&Baseline, 1 << 40, 0, None).unwrap_err();
            assert!(matches!(e, BatchError::OutOfMemory { .. } | BatchError::Controller(_)), "{at}: {e}");
            let e = b.evaluate(&Baseline, usize::MAX / 2, 0, None).unwrap_err();
            assert!(matches!(e, BatchError::OutOfMemory { .. } | BatchError::Controller(_)), "{at}: {e}");
        }
    }
    every_env(P);
}

/// With `K = 0` state feedback applies the equilibrium's input: for the two-wheeled robot the
/// steady voltages of straight motion (2.36) at the requested speed, for the gyrowheel the
/// drive's (5.8) voltage and no precession torque.
#[test]
fn zero_feedback_applies_the_equilibrium_input() {
    use env_core::tasks::LineFollowTask;
    let table = toml::Table::new();
    let mut b = batch::<LineFollowTask>(&table, 1, 0, AutoresetMode::NextStep, 1);
    let mut obs = vec![0.0; b.spec().obs_dim()];
    b.reset(Some(0), &mut obs).unwrap();
    let (ns, m) = b.spec().feedback.as_ref().unwrap().dims();
    let k = vec![0.0; ns * m];
    let mut a = [0.0f32; 2];
    let v = 0.6;
    b.policy_actions(&StateFeedback::new(b.spec(), 1, &k, Some(v)).unwrap(), &mut a).unwrap();
    let p = b.task().config().robot.drive.nominal();
    let u0 = env_core::analysis::straight_motion_voltage(&p, v);
    for x in a {
        assert!((x as f64 - u0 / p.battery_voltage).abs() < 1e-7, "{x} vs {}", u0 / p.battery_voltage);
    }

    use env_core::tasks::gyrowheel::GyrowheelTask;
    let mut g = batch::<GyrowheelTask>(&table, 1, 0, AutoresetMode::NextStep, 1);
    let mut obs = vec![0.0; g.spec().obs_dim()];
    g.reset(Some(0), &mut obs).unwrap();
    let (ns, m) = g.spec().feedback.as_ref().unwrap().dims();
    let k = vec![0.0; ns * m];
    g.policy_actions(&StateFeedback::new(g.spec(), 1, &k, Some(v)).unwrap(), &mut a).unwrap();
    let p = g.task().config().nominal();
    let u = env_core::analysis::gyrowheel::steady_voltage(&p, v / p.r);
    assert_eq!(a[0], 0.0);
    assert!((a[1] as f64 - u / p.battery_voltage).abs() < 1e-7, "{} vs {}", a[1], u / p.battery_voltage);
}

/// With `scenarios = Some(m)` envs `i` and `i + m` draw the same scenario: under the same
/// gains their episodes are identical, bit for bit, and equal to env `i mod m`'s episodes of
/// a plain evaluate; under other gains they differ.
#[test]
fn common_scenarios_repeat_every_m_envs() {
    struct P;
    impl Property for P {
        fn check<T: Environment>(&self, entry: &'static EnvEntry, scenario: &str, table: &toml::Table) {
            let at = format!("{} ({scenario})", entry.id);
            let (m, copies) = (5, 3);
            let n = m * copies;
            let mut b = batch::<T>(table, n, 0, AutoresetMode::NextStep, 2);
            let e = b.evaluate(&Baseline, 2, 4, Some(m)).unwrap();
            let mut plain = batch::<T>(table, m, 0, AutoresetMode::NextStep, 1);
            let p = plain.evaluate(&Baseline, 2, 4, None).unwrap();
            let md = b.spec().metric_names.len();
            for i in 0..n {
                let (a, r) = (i * 2..i * 2 + 2, (i % m) * 2..(i % m) * 2 + 2);
                assert_eq!(e.lengths[a.clone()], p.lengths[r.clone()], "{at}: env {i}");
                assert_eq!(e.returns[a.clone()], p.returns[r.clone()], "{at}: env {i}");
                assert_eq!(e.metrics[a.start * md..a.end * md], p.metrics[r.start * md..r.end * md], "{at}: env {i}");
            }
            let mut gains = b.spec().controller.defaults().repeat(n);
            let k = b.spec().controller.dim();
            let c = b.spec().controller.clone();
            // Env m (a copy of env 0) runs with another first gain.
            let g = &c.gains[0];
            gains[m * k] = (g.default + 0.2 * (g.search.1 - g.search.0)).clamp(g.low, g.high);
            let f = b.evaluate_gains(&gains, 1, 4, Some(m)).unwrap();
            let row = |i: usize| (f.returns[i], f.lengths[i], f.metrics[i * md..(i + 1) * md].to_vec());
            assert_eq!(row(2 * m), row(0), "{at}: env 2m is still env 0's copy");
            assert_ne!(row(m), row(0), "{at}: other gains, another episode");
            assert!(b.evaluate(&Baseline, 1, 0, Some(0)).is_err(), "{at}");
        }
    }
    every_env(P);
}
