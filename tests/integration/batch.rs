//! LineFollow's batch paths beyond the properties every environment has (`every_env`): its
//! SIMD group steps and sensor lanes equal single runs, the vectorized action check finds a
//! bad value at every position, drawn parameters are read back, observation bounds in every
//! observation layout, subset calls refuse bad ids.

use crate::every_env::check_batch_equals_single_runs;
use env_core::batch::{AutoresetMode, Batch, BatchError, OwnedBuffers};
use env_core::tasks::{LineFollowConfig, LineFollowTask};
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

/// A batch of N equals N single runs with every draw of LineFollow randomized (drive
/// parameters, so that every env has its own stepper and steps env by env; noisy rulers;
/// random courses; random starts).
#[test]
fn randomized_batch_equals_single_runs() {
    check_batch_equals_single_runs::<LineFollowTask>("randomized", &table(RANDOMIZED), 40, 200);
}

fn table(text: &str) -> toml::Table {
    env_core::config::parse_toml(text, "test.toml").unwrap()
}

/// The same with the drive parameters fixed, where the batch advances groups of
/// `STEP_GROUP` robots together on SIMD lanes (`DriveStepper::step_group`, at the widest
/// level this CPU has): full groups, a partial last group, and groups broken up by envs that
/// reset, all equal to `Task::step` on each env alone, bit for bit.
#[test]
fn simd_groups_equal_single_runs() {
    let text = "[task]\ntime_limit = 0.7";
    assert!(LineFollowConfig::from_toml_str(text, "short").unwrap().robot.drive.is_fixed());
    check_batch_equals_single_runs::<LineFollowTask>(
        "SIMD groups",
        &table(text),
        5 * env_core::tasks::STEP_GROUP + 3,
        200,
    );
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
        check_batch_equals_single_runs::<LineFollowTask>(
            "sensor lanes",
            &table(&toml),
            3 * env_core::tasks::STEP_GROUP + 5,
            200,
        );
    }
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

/// `Batch::step_observed` hands over each stepped chunk's episode outputs: the chunks cover
/// the batch once each (on 1 and 2 threads, a size that is no multiple of the step group), and
/// each holds exactly the rows the step wrote to its buffers; the trajectory is `step`'s, bit
/// for bit; a refused step observes nothing.
#[test]
fn observed_steps_hand_over_every_chunk_once() {
    use std::sync::Mutex;
    let n = 1001;
    for threads in [1, 2] {
        let (mut plain, mut seen) = (
            batch(randomized(), n, 9, AutoresetMode::NextStep, threads),
            batch(randomized(), n, 9, AutoresetMode::NextStep, threads),
        );
        let (mut pb, mut sb) = (OwnedBuffers::for_batch(&plain), OwnedBuffers::for_batch(&seen));
        plain.reset(None, &mut pb.obs).unwrap();
        seen.reset(None, &mut sb.obs).unwrap();
        let mut actions = vec![0.0f32; 2 * n];
        let mut ended = 0;
        for t in 0..150 {
            for (i, a) in actions.iter_mut().enumerate() {
                *a = (((i * 7 + t * 13) % 17) as f32 / 8.0 - 1.0).clamp(-1.0, 1.0);
            }
            plain.step(&actions, pb.view()).unwrap();
            let chunks = Mutex::new(Vec::new());
            seen.step_observed(&actions, sb.view(), &|c| {
                chunks.lock().unwrap().push((
                    c.first,
                    c.end_reason.to_vec(),
                    c.episode_return.to_vec(),
                    c.episode_length.to_vec(),
                    c.final_metrics.to_vec(),
                ))
            })
            .unwrap();
            let mut chunks = chunks.into_inner().unwrap();
            chunks.sort_by_key(|c| c.0);
            let md = seen.spec().metric_names.len();
            let mut next = 0;
            for (first, reason, ret, len, met) in &chunks {
                assert_eq!(*first, next, "chunks cover the batch in order, none twice (threads {threads})");
                let k = reason.len();
                assert!(k > 0);
                assert_eq!(reason[..], sb.end_reason[next..next + k]);
                assert_eq!(
                    ret.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                    sb.episode_return[next..next + k].iter().map(|v| v.to_bits()).collect::<Vec<_>>()
                );
                assert_eq!(len[..], sb.episode_length[next..next + k]);
                assert_eq!(met.len(), k * md);
                assert!(
                    met.iter()
                        .zip(&sb.final_metrics[next * md..(next + k) * md])
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                );
                next += k;
            }
            assert_eq!(next, n, "threads {threads}");
            if threads == 2 {
                assert!(chunks.len() > 1, "two threads step in several chunks");
            }
            assert_eq!(
                pb.obs.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                sb.obs.iter().map(|v| v.to_bits()).collect::<Vec<_>>()
            );
            assert_eq!(pb.end_reason, sb.end_reason);
            ended += sb.end_reason.iter().filter(|&&r| r != 0).count();
        }
        assert!(ended > 100, "episodes end during the run: {ended}");
        actions[5] = f32::NAN;
        let called = std::sync::atomic::AtomicBool::new(false);
        let e = seen.step_observed(&actions, sb.view(), &|_| called.store(true, std::sync::atomic::Ordering::Relaxed));
        assert!(matches!(e, Err(BatchError::InvalidAction { env: 2, .. })), "{e:?}");
        assert!(!called.into_inner(), "a refused step observes nothing");
    }
}
