//! Gyrowheel-v0 end to end: the baseline over whole episodes, episode ends, the reward, the
//! observations and read-outs.

use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
use env_core::config::{ConfigError, load_file, parse_toml};
use env_core::math::Real;
use env_core::registry::TaskConfig;
use env_core::tasks::Task;
use env_core::tasks::gyrowheel::{GyrowheelConfig, GyrowheelTask};
use std::path::PathBuf;

fn config(text: &str) -> Result<GyrowheelConfig, ConfigError> {
    GyrowheelConfig::from_table(&parse_toml(text, "test.toml")?)
}

fn shipped(name: &str) -> GyrowheelConfig {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs").join(name);
    GyrowheelConfig::from_table(&load_file(&path).unwrap()).unwrap()
}

/// One finished episode of one env.
#[derive(Debug)]
struct Episode {
    end: &'static str,
    metrics: Vec<Real>,
    names: Vec<String>,
    ret: f64,
}

impl Episode {
    fn metric(&self, name: &str) -> Real {
        self.metrics[self.names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no metric {name}"))]
    }
}

/// The first episode of each of `n` envs under the baseline, or a policy of the step index.
/// A policy of the step index writing every env's action.
type Policy<'a> = Option<&'a dyn Fn(usize, &mut [f32])>;

fn episodes(cfg: GyrowheelConfig, n: usize, seed: u64, policy: Policy<'_>) -> Vec<Episode> {
    let mut b = Batch::new(GyrowheelTask::new(cfg), n, seed, AutoresetMode::Disabled, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let names = b.spec().metric_names.clone();
    let m = names.len();
    let mut actions = vec![0.0f32; 2 * n];
    let mut returns = vec![0.0f64; n];
    let mut out: Vec<Option<Episode>> = (0..n).map(|_| None).collect();
    let mut k = 0;
    while out.iter().any(Option::is_none) {
        match policy {
            Some(f) => f(k, &mut actions),
            None => b.baseline_actions(&mut actions).unwrap(),
        }
        k += 1;
        b.step(&actions, bufs.view()).unwrap();
        let ended: Vec<bool> = bufs.end_reason.iter().map(|&r| r != 0).collect();
        for i in 0..n {
            returns[i] += bufs.rewards[i] as f64;
            if out[i].is_none() && ended[i] {
                out[i] = Some(Episode {
                    end: b.spec().end_reason_names()[bufs.end_reason[i] as usize],
                    metrics: bufs.final_metrics[i * m..(i + 1) * m].to_vec(),
                    names: names.clone(),
                    ret: returns[i],
                });
            }
        }
        if ended.iter().any(|e| *e) {
            b.reset_masked(&ended, None, &mut bufs.obs).unwrap();
        }
    }
    out.into_iter().map(Option::unwrap).collect()
}

/// Item 6 of the issue: the baseline (the β-loop above the corrected (5.6) bound, a yaw-rate
/// loop through β_ref and a speed loop through the drive) keeps the proposed robot upright for
/// whole 20 s episodes on 48 seeds, tracking commands over 0–1 m/s and ±0.3 rad/s.
#[test]
fn the_baseline_keeps_the_proposed_robot_up_and_tracks_the_commands() {
    let eps = episodes(GyrowheelConfig::default(), 48, 7, None);
    for (i, e) in eps.iter().enumerate() {
        assert_eq!(e.end, "time_limit", "env {i}: {e:?}");
        assert!((e.metric("time_upright") - 20.0).abs() < 1e-9, "env {i}: {e:?}");
        assert!(e.metric("max_tilt") < 0.35, "env {i}: {e:?}");
        assert!(e.metric("speed_error_rms") < 0.35, "env {i}: {e:?}");
        assert!(e.metric("yaw_rate_error_rms") < 0.35, "env {i}: {e:?}");
        assert!(e.ret > 14.0, "env {i}: return {}", e.ret);
    }
    let mean = |name: &str| eps.iter().map(|e| e.metric(name)).sum::<Real>() / eps.len() as Real;
    assert!(mean("speed_error_rms") < 0.2, "{}", mean("speed_error_rms"));
    assert!(mean("yaw_rate_error_rms") < 0.2, "{}", mean("yaw_rate_error_rms"));
}

/// With the robot, motors and IMU biases drawn per env (configs/gyrowheel_randomized.toml), the
/// same baseline with the nominal robot's feed-forward keeps nearly every robot up (on 200
/// seeds 193, with yaw commands up to ±0.4 rad/s: its falls are slow turns near standstill),
/// tracking less well.
#[test]
fn the_baseline_copes_with_the_randomized_robots() {
    let eps = episodes(shipped("gyrowheel_randomized.toml"), 48, 3, None);
    let upright = eps.iter().filter(|e| e.end == "time_limit").count();
    assert!(upright >= 44, "{upright} of 48 upright");
    let up: Vec<&Episode> = eps.iter().filter(|e| e.end == "time_limit").collect();
    let mean = |name: &str| up.iter().map(|e| e.metric(name)).sum::<Real>() / up.len() as Real;
    assert!(mean("speed_error_rms") < 0.25, "{}", mean("speed_error_rms"));
    assert!(mean("yaw_rate_error_rms") < 0.3, "{}", mean("yaw_rate_error_rms"));
}

/// Without control the wheel falls (the open loop's +5.67/s root): `fell` within a few
/// seconds, with the fall penalty, and no alive reward on the terminal step. A β-loop below
/// the corrected bound (k5 = 25 < 32.2, the robot commanded to stand still) cannot hold it
/// either.
#[test]
fn without_control_or_below_the_bound_it_falls() {
    let zero = |_: usize, a: &mut [f32]| a.fill(0.0);
    for e in episodes(GyrowheelConfig::default(), 8, 1, Some(&zero)) {
        assert_eq!(e.end, "fell", "{e:?}");
        assert!(e.metric("time_upright") < 3.0, "{e:?}");
        assert!(e.ret < -9.0, "{e:?}");
    }
    // At rest the corrected bound is 32.2 N m/rad (rolling lowers it: 18.4 at 1 m/s).
    let weak = config("[baseline]\nk5 = 25.0\n[command]\nspeed_max = 0.0\nyaw_rate_max = 0.0\n").unwrap();
    for e in episodes(weak, 8, 1, None) {
        assert_ne!(e.end, "time_limit", "{e:?}");
    }
}

/// A saturated precession torque drives the housing onto its stop: `precession_stop`.
#[test]
fn the_housing_stop_ends_the_episode() {
    let cfg = config("[task]\nprecession_limit = 0.3\n").unwrap();
    let push = |_: usize, a: &mut [f32]| a.chunks_mut(2).for_each(|c| c.copy_from_slice(&[1.0, 0.0]));
    for e in episodes(cfg, 4, 2, Some(&push)) {
        assert_eq!(e.end, "precession_stop", "{e:?}");
    }
}

/// The reward's decomposition: with weights zeroed but one, a step's reward is that term; the
/// alive term is T per step upright.
#[test]
fn the_reward_is_its_documented_terms() {
    let cfg = config("[reward]\nspeed = 0.0\nyaw_rate = 0.0\ntilt = 0.0\neffort = 0.0\n").unwrap();
    under_the_baseline(cfg, 4, 5, 50, |_, bufs| {
        for r in &bufs.rewards {
            assert!((*r as f64 - 0.01).abs() < 1e-9, "{r}");
        }
    });
    // Only the effort term: −0.01 · T · |a|² for the constant action (0.5, 0.5).
    let cfg = config("[reward]\nalive = 0.0\nspeed = 0.0\nyaw_rate = 0.0\ntilt = 0.0\n").unwrap();
    let mut b = Batch::new(GyrowheelTask::new(cfg), 2, 5, AutoresetMode::NextStep, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    b.step(&[0.5, 0.5, 0.5, 0.5], bufs.view()).unwrap();
    for r in &bufs.rewards {
        assert!((*r as f64 + 0.01 * 0.01 * 0.5).abs() < 1e-9, "{r}");
    }
}

/// The observation modes' sizes and what the sensors measure: the sensors' tilt and rates
/// track the truth within their noise, the commands are the privileged ones, the state's
/// speed is the wheel's r φ̇ when upright, and `params()` names the paper's H, a11, a22,
/// a3, c2 with the proposed robot's values.
#[test]
fn observations_state_and_params() {
    let full = config("[observation]\nmode = \"full\"\ninclude_previous_action = true\n").unwrap();
    let task = GyrowheelTask::new(full);
    assert_eq!(task.spec().obs_dim(), 10 + 13 + 2);
    assert_eq!(GyrowheelTask::new(config("[observation]\nmode = \"privileged\"\n").unwrap()).spec().obs_dim(), 13);
    let mut b = Batch::new(task, 4, 9, AutoresetMode::NextStep, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let mut actions = vec![0.0f32; 8];
    let d = b.spec().obs_dim();
    for _ in 0..300 {
        b.baseline_actions(&mut actions).unwrap();
        b.step(&actions, bufs.view()).unwrap();
        for i in 0..4 {
            let o = &bufs.obs[i * d..(i + 1) * d];
            assert!((o[0] - o[10]).abs() < 0.02, "tilt {} vs {}", o[0], o[10]);
            assert!((o[2] - o[12]).abs() < 0.05, "yaw rate {} vs {}", o[2], o[12]);
            assert!((o[6] - o[16]).abs() < 0.05, "β̇ {} vs {}", o[6], o[16]);
            assert!((o[5] - o[15]).abs() < 1e-3, "β {} vs {}", o[5], o[15]);
            assert_eq!(o[8], o[21]);
            assert_eq!(o[9], o[22]);
            assert_eq!(&o[23..25], &actions[2 * i..2 * i + 2]);
        }
    }
    let names = b.spec().state_names.clone();
    let mut state = vec![0.0; names.len() * 4];
    b.state(&mut state).unwrap();
    let at = |n: &str| names.iter().position(|x| x == n).unwrap();
    let s = &state[..names.len()];
    // The wheel centre's forward speed: r (φ̇ − ψ̇ sin λ) (the rolling wheel's ω × r e3).
    let want = 0.25 * (s[at("wheel_rate")] - s[at("heading_rate")] * s[at("tilt")].sin());
    assert!((s[at("speed")] - want).abs() < 1e-12, "{} vs {want}", s[at("speed")]);
    let pn = b.spec().param_names.clone();
    let mut params = vec![0.0; pn.len() * 4];
    b.params(&mut params).unwrap();
    let p = |n: &str| params[pn.iter().position(|x| x == n).unwrap_or_else(|| panic!("{n}"))];
    assert!((p("H") - 9.42478).abs() < 1e-5);
    assert!((p("a11") - 0.2475).abs() < 1e-12 && (p("a3") - 0.0175).abs() < 1e-12);
    assert!((p("max_torque") - 20.0).abs() < 1e-12 && (p("battery_voltage") - 24.0).abs() < 1e-12);
}

/// Bad scenarios are `ConfigError`s naming the key.
#[test]
fn bad_scenarios_name_the_key() {
    let m = |t: &str| config(t).unwrap_err().to_string();
    assert!(m("[robot]\nplatform_offset = 0.3\n").contains("robot.platform_offset"));
    assert!(m("[robot]\ngear_radius = 0.3\n").contains("robot.gear_radius"));
    assert!(m("[command]\nspeed_min = 2.0\n").contains("command.speed_max"));
    assert!(m("[command]\nhold_max = 0.5\n").contains("command.hold_max"));
    assert!(m("[task]\nfall_angle = 2.0\n").contains("task.fall_angle"));
    assert!(m("[robot]\nwheel_radius = -1.0\n").contains("robot.wheel_radius"));
    assert!(m("[robot]\nwheel_radus = 0.2\n").contains("wheel_radius"));
}

/// A robot of values the keys' ranges admit but the model cannot step is refused, naming the
/// key: a parameter a million times its default (an exponent too many), a distribution that
/// reaches so far, and a rotor so fast that RK4 at the given substeps would diverge on the
/// linearized robot's fastest mode (the error says how many substeps it needs).
#[test]
fn robots_out_of_scale_or_too_stiff_name_the_key() {
    let m = |t: &str| config(t).unwrap_err().to_string();
    let e = m("[robot]\nplatform_inertia_pitch = 0.051e308\n");
    assert!(e.contains("robot.platform_inertia_pitch") && e.contains("times the default"), "{e}");
    let e = m("[motor]\ndrive_torque_constant = { uniform = [0.045, 5.5e6] }\n");
    assert!(e.contains("motor.drive_torque_constant"), "{e}");
    let e = m("[robot]\nrotor_inertia_spin = { normal = [0.015, 1e5] }\n");
    assert!(e.contains("robot.rotor_inertia_spin"), "{e}");
    let e = m("[robot]\nrotor_speed = 1e5\n[task]\nsubsteps = 10\n");
    assert!(e.contains("task.substeps") && e.contains("substeps (a step of at most"), "{e}");
    let needed: f64 = e.split("at least ").nth(1).unwrap().split(' ').next().unwrap().parse().unwrap();
    let ok = config(&format!("[robot]\nrotor_speed = 1e5\n[task]\nsubsteps = {needed}\n"));
    assert!(ok.is_ok(), "{needed} substeps: {:?}", ok.err());
    assert!(config(&format!("[robot]\nrotor_speed = 1e5\n[task]\nsubsteps = {}\n", needed - 1.0)).is_err());
}

/// Without the rotor's momentum (no spin, or no spin inertia) the precession turns nothing:
/// the baseline then has no β reference to steer by and commands none (it was 0/0, a NaN
/// action); over 3 s of episodes and autoresets its actions and the observations stay finite.
#[test]
fn without_rotor_momentum_the_baseline_stays_finite() {
    for key in ["rotor_speed", "rotor_inertia_spin"] {
        let cfg = config(&format!("[robot]\n{key} = 0.0\n")).unwrap();
        under_the_baseline(cfg, 2, 1, 300, |actions, bufs| {
            assert!(actions.iter().all(|a| a.is_finite()), "{key} = 0: {actions:?}");
            assert!(bufs.obs.iter().all(|x| x.is_finite()), "{key} = 0");
        });
    }
}

/// `steps` steps of `n` envs seeded `seed` under the baseline (next-step autoreset, one
/// thread), `check(actions, outputs)` after each.
fn under_the_baseline(
    cfg: GyrowheelConfig,
    n: usize,
    seed: u64,
    steps: usize,
    mut check: impl FnMut(&[f32], &OwnedBuffers),
) {
    let mut b = Batch::new(GyrowheelTask::new(cfg), n, seed, AutoresetMode::NextStep, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let mut actions = vec![0.0f32; 2 * n];
    for _ in 0..steps {
        b.baseline_actions(&mut actions).unwrap();
        b.step(&actions, bufs.view()).unwrap();
        check(&actions, &bufs);
    }
}

/// The env's linear model about `upright` at 1 m/s (issue 13's `linearize`): its lateral and
/// longitudinal blocks are the corrected (5.5) and the (5.9) of the paper tests, its inputs in
/// the actions' order (torque, voltage) with their scales.
#[test]
fn the_linear_model_about_upright_is_5_5_and_5_9() {
    use env_core::analysis::gyrowheel::{lateral_closed_form, linearize_lateral};
    use env_core::models::gyrowheel::ix;
    use env_core::tasks::OperatingPoint;
    let task = GyrowheelTask::new(GyrowheelConfig::default());
    let b = Batch::new(task, 1, 0, AutoresetMode::NextStep, Some(1)).unwrap();
    let p = b.task().config().nominal();
    let m = b.task().linear_model(b.env(0), &OperatingPoint::Equilibrium { name: "upright", speed: 1.0 }).unwrap();
    let n = m.state_names.len();
    assert_eq!(n, 12);
    assert_eq!(m.input_names, ["precession_torque", "drive_voltage"]);
    assert_eq!(m.action_scale, [20.0, 24.0]);
    let omega = 1.0 / p.r;
    let closed = lateral_closed_form(&p, omega);
    let num = linearize_lateral(&p, omega);
    let lateral = [ix::W_PSI, ix::LAM, ix::W_LAM, ix::W_BETA, ix::BETA];
    for (i, &r) in lateral.iter().enumerate() {
        for (j, &c) in lateral.iter().enumerate() {
            let (got, want) = (m.a[r * n + c], closed.a[(i, j)]);
            assert!((got - want).abs() <= 1e-7 * want.abs().max(1.0), "A({r},{c}) {got} vs {want}");
            assert!((got - num.a[(i, j)]).abs() <= 1e-9 * want.abs().max(1.0));
        }
        let (got, want) = (m.b[r * 2], closed.b[(i, 0)]);
        assert!((got - want).abs() <= 1e-7 * want.abs().max(1.0), "B({r}) {got} vs {want}");
    }
    // The outputs: tilt and β read the states themselves.
    let (tilt, beta) = (0, 5);
    assert!((m.c[tilt * n + ix::LAM] - 1.0).abs() < 1e-9 && (m.c[beta * n + ix::BETA] - 1.0).abs() < 1e-9);
    // About the current state at the start the model is finite and names the inputs.
    let cur = b.task().linear_model(b.env(0), &OperatingPoint::Current).unwrap();
    assert!(cur.a.iter().chain(&cur.b).all(|v| v.is_finite()));
    assert_eq!(cur.about, "current");
}
