//! Snake-v0 end to end: the paper's pipeline as the baseline on the default and the randomized
//! snakes, the scoring (gates in order, misses, contacts, penalties), the episode ends, the
//! reward's decomposition, observations and read-outs that say what they claim, in-place
//! layout draws, and bad layouts refused naming their key.

use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
use env_core::config::{ConfigError, load_file, parse_toml};
use env_core::math::Real;
use env_core::registry::TaskConfig;
use env_core::tasks::Task;
use env_core::tasks::snake::{SnakeConfig, SnakeTask};
use rand::SeedableRng;
use std::path::PathBuf;

fn config(text: &str) -> Result<SnakeConfig, ConfigError> {
    SnakeConfig::from_table(&parse_toml(text, "test.toml")?)
}

fn shipped(name: &str) -> SnakeConfig {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs").join(name);
    SnakeConfig::from_table(&load_file(&path).unwrap()).unwrap()
}

/// One finished episode of one env.
#[derive(Debug)]
struct Episode {
    end: &'static str,
    metrics: Vec<Real>,
    names: Vec<String>,
}

impl Episode {
    fn metric(&self, name: &str) -> Real {
        self.metrics[self.names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no metric {name}"))]
    }
}

/// The first episode of each of `n` envs, driven by the baseline or a fixed action.
fn episodes(cfg: SnakeConfig, n: usize, seed: u64, fixed: Option<[f32; 2]>) -> Vec<Episode> {
    let mut b = Batch::new(SnakeTask::new(cfg), n, seed, AutoresetMode::Disabled, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let names = b.spec().metric_names.clone();
    let m = names.len();
    let mut actions = vec![0.0f32; 2 * n];
    let mut out: Vec<Option<Episode>> = (0..n).map(|_| None).collect();
    while out.iter().any(Option::is_none) {
        match fixed {
            Some(a) => actions.chunks_mut(2).for_each(|c| c.copy_from_slice(&a)),
            None => b.baseline_actions(&mut actions).unwrap(),
        }
        b.step(&actions, bufs.view()).unwrap();
        let ended: Vec<bool> = bufs.end_reason.iter().map(|&r| r != 0).collect();
        for i in 0..n {
            if out[i].is_none() && ended[i] {
                out[i] = Some(Episode {
                    end: b.spec().end_reason_names()[bufs.end_reason[i] as usize],
                    metrics: bufs.final_metrics[i * m..(i + 1) * m].to_vec(),
                    names: names.clone(),
                });
            }
        }
        // Under `Disabled` an ended env must be reset before the batch steps again; its later
        // episodes are not recorded.
        if ended.iter().any(|e| *e) {
            b.reset_masked(&ended, None, &mut bufs.obs).unwrap();
        }
    }
    out.into_iter().map(Option::unwrap).collect()
}

/// Item 7 of the issue: the paper's whole pipeline (beacons mapped on the straight run, the
/// spline planned through them, dead reckoning with window corrections, the virtual ruler and
/// the ruler law) passes the default snake with no contact and no missed gate under the
/// default sensor noise, every seed, in about 13 s, its position estimate within centimetres.
#[test]
fn the_baseline_passes_the_default_snake_cleanly() {
    let eps = episodes(SnakeConfig::default(), 48, 7, None);
    for (i, e) in eps.iter().enumerate() {
        assert_eq!(e.end, "finished", "env {i}: {e:?}");
        assert_eq!(e.metric("beacon_contacts"), 0.0, "env {i}: {e:?}");
        assert_eq!(e.metric("gates_missed"), 0.0, "env {i}: {e:?}");
        assert_eq!(e.metric("gates_passed"), 5.0, "env {i}: {e:?}");
        assert_eq!(e.metric("penalty_time"), 0.0);
        let t = e.metric("finish_time");
        assert!((10.0..16.0).contains(&t), "env {i}: finish time {t}");
        assert_eq!(e.metric("result_time"), t);
        assert!(e.metric("mean_position_error") < 0.03, "env {i}: {e:?}");
        assert!(e.metric("max_position_error") < 0.15, "env {i}: {e:?}");
    }
}

/// With the robot, encoders, locator and the snake itself drawn per env, the same baseline
/// (which believes the nominal layout until its estimates replace it) still finishes nearly
/// every random snake; and the EKF option in place of the paper's window correction passes
/// the default snake as cleanly.
#[test]
fn the_baseline_copes_with_random_snakes_and_the_ekf_option() {
    let eps = episodes(shipped("snake_randomized.toml"), 48, 3, None);
    let finished = eps.iter().filter(|e| e.end == "finished").count();
    let contacts: Real = eps.iter().map(|e| e.metric("beacon_contacts")).sum();
    let mean_error = eps.iter().map(|e| e.metric("mean_position_error")).sum::<Real>() / eps.len() as Real;
    assert!(finished >= 44, "{finished} of 48 finished");
    assert!(contacts <= 12.0, "{contacts} contacts in 48 episodes");
    assert!(mean_error < 0.2, "mean position error {mean_error} m");
    let ekf = config("[estimation]\nmethod = \"ekf\"").unwrap();
    for (i, e) in episodes(ekf, 16, 5, None).iter().enumerate() {
        assert_eq!(e.end, "finished", "EKF env {i}: {e:?}");
        assert_eq!(e.metric("beacon_contacts") + e.metric("gates_missed"), 0.0, "EKF env {i}: {e:?}");
    }
}

/// A straight drive along the row of beacons runs into each of them (a new contact each, 5 s
/// of penalty each, and no gate: it never crosses a gap) and leaves the field; one beside the
/// row touches nothing and leaves the field too.
#[test]
fn contacts_count_once_per_beacon_and_leaving_the_field_terminates() {
    let along = config("[start]\ny = 0.0").unwrap();
    let e = &episodes(along, 1, 0, Some([0.6, 0.6]))[0];
    assert_eq!(e.end, "left_field", "{e:?}");
    assert_eq!(e.metric("beacon_contacts"), 6.0, "{e:?}");
    assert_eq!(e.metric("penalty_time"), 30.0);
    assert_eq!(e.metric("gates_passed") + e.metric("gates_missed"), 0.0, "{e:?}");
    assert_eq!(e.metric("finished"), 0.0);
    let beside = &episodes(SnakeConfig::default(), 1, 0, Some([0.6, 0.6]))[0];
    assert_eq!(beside.end, "left_field");
    assert_eq!(beside.metric("beacon_contacts") + beside.metric("gates_passed"), 0.0, "{beside:?}");
}

/// Plain gates in a line, driven straight through: every gate passed in order and the finish
/// at the last; with the middle gate moved out of the way, it is missed (10 s) when the next
/// is passed, and the last still finishes. The result time is the finish plus the penalty.
#[test]
fn gates_count_in_order_and_a_skipped_gate_is_missed() {
    let gates = |middle_y: Real| {
        format!(
            "[layout]\nkind = \"gates\"\nx = [1.5, 1.5, 3.0, 3.0, 4.5, 4.5]\ny = [0.4, -0.4, {a}, {b}, 0.4, -0.4]\ngates = [0, 1, 2, 3, 4, 5]\n[start]\nx = 0.0\ny = 0.0\nheading = 0.0",
            a = middle_y + 0.4,
            b = middle_y - 0.4
        )
    };
    let e = &episodes(config(&gates(0.0)).unwrap(), 1, 0, Some([0.5, 0.5]))[0];
    assert_eq!(e.end, "finished", "{e:?}");
    assert_eq!((e.metric("gates_passed"), e.metric("gates_missed")), (3.0, 0.0));
    let e = &episodes(config(&gates(2.0)).unwrap(), 1, 0, Some([0.5, 0.5]))[0];
    assert_eq!(e.end, "finished", "{e:?}");
    assert_eq!((e.metric("gates_passed"), e.metric("gates_missed")), (2.0, 1.0));
    assert_eq!(e.metric("penalty_time"), 10.0);
    assert_eq!(e.metric("result_time"), e.metric("finish_time") + 10.0);
}

/// The episode's rewards add up to the documented sum: progress through the gates' middles,
/// gates, the finish bonus, minus the penalties, time and energy (to f32 rounding).
#[test]
fn the_reward_is_the_documented_sum() {
    let cfg = SnakeConfig::default();
    let w = cfg.reward;
    let task = SnakeTask::new(cfg.clone());
    let mut b = Batch::new(task, 1, 2, AutoresetMode::Disabled, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let d0 = b.env(0).field().distance_to_go(b.env(0).field().start().0, 0);
    let mut a = [0.0f32; 2];
    let mut total = 0.0f64;
    loop {
        b.baseline_actions(&mut a).unwrap();
        b.step(&a, bufs.view()).unwrap();
        total += bufs.rewards[0] as f64;
        if bufs.end_reason[0] != 0 {
            break;
        }
    }
    let names = &b.spec().metric_names;
    let m = |n: &str| bufs.final_metrics[names.iter().position(|x| x == n).unwrap()];
    assert_eq!(m("finished"), 1.0);
    let expected = w.progress * d0 + w.gate * m("gates_passed") + w.finish
        - w.penalty * m("penalty_time")
        - w.time * m("time")
        - w.energy * m("energy");
    assert!((total - expected).abs() < 1e-3 * expected.abs().max(1.0), "rewards {total} vs {expected}");
}

/// Each observation mode says what it claims: `navigation` is the virtual ruler's reading and
/// the encoder speeds, `privileged` the true pose and the next gate in the robot frame,
/// `sensors` the last mirror turn's bearings with their validity; `state()` ends with the
/// on-board estimate and `params()` holds the drawn layout.
#[test]
fn observations_and_read_outs_say_what_they_claim() {
    for mode in ["sensors", "navigation", "privileged"] {
        let cfg = config(&format!("[observation]\nmode = \"{mode}\"")).unwrap();
        let task = SnakeTask::new(cfg);
        let mut b = Batch::new(task, 2, 4, AutoresetMode::NextStep, Some(1)).unwrap();
        let mut bufs = OwnedBuffers::for_batch(&b);
        b.reset(None, &mut bufs.obs).unwrap();
        let d = b.spec().obs_dim();
        let mut a = [0.0f32; 4];
        for t in 0..400 {
            b.baseline_actions(&mut a).unwrap();
            b.step(&a, bufs.view()).unwrap();
            let env = b.env(0);
            let o = &bufs.obs[..d];
            match mode {
                "navigation" => {
                    let r = env.ruler_reading();
                    assert_eq!(o[0], r.signal as f32, "step {t}");
                    assert_eq!(o[1], if r.detected { 1.0 } else { 0.0 });
                }
                "privileged" => {
                    let s = env.drive_state();
                    assert_eq!((o[0], o[1]), (s.x as f32, s.y as f32), "step {t}");
                    let g = env.field().gate_middle(env.next_gate().min(env.field().gates().len() - 1));
                    let (sn, cs) = s.heading.sin_cos();
                    let fwd = cs * (g.x - s.x) + sn * (g.y - s.y);
                    if env.next_gate() < env.field().gates().len() {
                        assert!((o[6] as Real - fwd).abs() < 1e-4, "step {t}: {} vs {fwd}", o[6]);
                    }
                }
                _ => {
                    let blips = env.locator().last_turn();
                    let valid = (0..8).filter(|k| o[2 * k + 1] == 1.0).count();
                    assert_eq!(valid, blips.len().min(8), "step {t}");
                    for (k, bl) in blips.iter().take(8).enumerate() {
                        assert_eq!(o[2 * k], env_core::math::wrap_angle(bl.bearing) as f32);
                    }
                }
            }
        }
        let mut state = vec![0.0; 2 * b.spec().state_names.len()];
        b.state(&mut state).unwrap();
        let names = &b.spec().state_names;
        let at = |n: &str| state[names.iter().position(|x| x == n).unwrap()];
        let (p, phi) = b.env(0).estimated_pose();
        assert_eq!((at("estimated_x"), at("estimated_y"), at("estimated_heading")), (p.x, p.y, phi));
        let mut params = vec![0.0; 2 * b.spec().param_names.len()];
        b.params(&mut params).unwrap();
        let pn = &b.spec().param_names;
        let par = |n: &str| params[pn.iter().position(|x| x == n).unwrap()];
        let field = b.env(0).field();
        assert_eq!(par("beacon_count"), field.beacons().len() as Real);
        assert_eq!(
            (par("beacon2_x"), par("beacon2_y")),
            (field.beacons()[2].position.x, field.beacons()[2].position.y)
        );
    }
}

/// A layout drawn in place (what an autoreset does, without allocating) is the one a fresh
/// draw makes from the same rng state, draw after draw.
#[test]
fn in_place_layout_draws_equal_fresh_ones() {
    let cfg = shipped("snake_randomized.toml");
    let mut a = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let mut b = a.clone();
    let mut drawn = cfg.draw_layout(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0), true).unwrap();
    let mut counts = std::collections::BTreeSet::new();
    for k in 0..200 {
        let fresh = cfg.draw_layout(&mut a, false);
        let again = cfg.draw_layout_into(&mut b, false, &mut drawn);
        match fresh {
            Ok(f) => {
                again.unwrap();
                assert_eq!(f.field, drawn.field, "draw {k}");
                assert_eq!((f.nominal, f.nominal_cov), (drawn.nominal.clone(), drawn.nominal_cov.clone()), "draw {k}");
                counts.insert(f.field.beacons().len());
            }
            Err(e) => assert_eq!(again.unwrap_err(), e),
        }
    }
    assert!(counts.len() == 3, "the beacon count is drawn: {counts:?}");
}

/// Bad layouts are a `ConfigError` naming the key: overlapping beacons, a gate narrower than
/// the robot, fewer than two beacons, a gate of a beacon that is not there.
#[test]
fn bad_layouts_are_refused_naming_the_key() {
    let refused = |text: &str, key: &str| {
        let e = config(text).err().unwrap_or_else(|| panic!("accepted: {text}"));
        assert!(e.to_string().contains(key), "{text}: {e}");
    };
    refused("[layout]\nspacing = 0.08", "layout.spacing");
    refused("[layout]\nspacing = 0.4", "layout.spacing");
    refused("[layout]\nbeacons = 1", "layout.beacons");
    refused("[layout]\nkind = \"gates\"\nx = [0.0, 0.05]\ny = [0.0, 0.0]\ngates = [0, 1]", "layout.x");
    refused("[layout]\nkind = \"gates\"\nx = [0.0, 1.0]\ny = [0.0, 0.0]\ngates = [0, 2]", "layout.gates");
    refused("[layout]\nkind = \"gates\"\nx = [0.0, 1.0, 2.0]\ny = [0.0, 0.0]\ngates = [0, 1]", "layout.y");
}

/// The task's spec names the modes' observation sizes the docs give: `2K + 2` for `sensors`
/// (K = 8 blips), 4 for `navigation`, 10 for `privileged`, all of them for `full`.
#[test]
fn observation_sizes_are_the_documented_ones() {
    let dim =
        |mode: &str| SnakeTask::new(config(&format!("[observation]\nmode = \"{mode}\"")).unwrap()).spec().obs_dim();
    assert_eq!(dim("sensors"), 18);
    assert_eq!(dim("navigation"), 4);
    assert_eq!(dim("privileged"), 10);
    assert_eq!(dim("full"), 18 + 2 + 10);
}
