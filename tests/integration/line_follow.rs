//! LineFollow-v0 end to end: the baseline on the shipped courses, episode ends, the reward's
//! decomposition, and observations that say what they claim.

use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
use env_core::tasks::{LineFollowConfig, LineFollowTask};

fn config(text: &str) -> LineFollowConfig {
    LineFollowConfig::from_toml_str(text, "test.toml").unwrap()
}

struct Episode {
    /// The end reason's name.
    end: &'static str,
    steps: u32,
    metrics: Vec<f64>,
    names: Vec<String>,
    total_reward: f64,
    episode_return: f32,
}

impl Episode {
    fn metric(&self, name: &str) -> f64 {
        self.metrics[self.names.iter().position(|n| n == name).unwrap()]
    }
}

/// Runs one episode of env 0 with the baseline (or a fixed action).
fn episode(cfg: LineFollowConfig, seed: u64, fixed: Option<[f32; 2]>) -> Episode {
    let mut b = Batch::new(LineFollowTask::new(cfg), 1, seed, AutoresetMode::Disabled, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let mut action = [0.0f32; 2];
    let mut total = 0.0;
    loop {
        match fixed {
            Some(a) => action = a,
            None => b.baseline_actions(&mut action).unwrap(),
        }
        b.step(&action, bufs.view()).unwrap();
        total += bufs.rewards[0] as f64;
        if bufs.end_reason[0] != 0 {
            return Episode {
                end: b.spec().end_reason_names()[bufs.end_reason[0] as usize],
                steps: bufs.episode_length[0],
                metrics: bufs.final_metrics.clone(),
                names: b.spec().metric_names.clone(),
                total_reward: total,
                episode_return: bufs.episode_return[0],
            };
        }
    }
}

/// The paper's ruler law, corrected, follows the default oval for the whole 30 s episode at
/// about 1 m/s, within a centimetre of the line.
#[test]
fn baseline_follows_the_oval_for_a_whole_episode() {
    let e = episode(LineFollowConfig::default(), 0, None);
    assert_eq!(e.end, "time_limit");
    assert_eq!(e.steps, 3000);
    assert_eq!(e.metric("line_lost_steps"), 0.0);
    assert!(e.metric("distance") > 30.0, "distance {}", e.metric("distance"));
    assert!(e.metric("mean_abs_deviation") < 0.006, "mean deviation {}", e.metric("mean_abs_deviation"));
    assert!(e.metric("max_abs_deviation") < 0.015, "max deviation {}", e.metric("max_abs_deviation"));
    assert!((e.total_reward - e.episode_return as f64).abs() < 1e-3);
}

/// The reward is the documented sum: progress − deviation cost − energy cost.
#[test]
fn reward_decomposes_as_documented() {
    let only_progress = episode(config("[reward]\ndeviation = 0.0\nenergy = 0.0"), 0, None);
    assert!((only_progress.total_reward - only_progress.metric("distance")).abs() < 1e-4);
    let only_energy = episode(config("[reward]\nprogress = 0.0\ndeviation = 0.0\nenergy = 1.0"), 0, None);
    assert!((only_energy.total_reward + only_energy.metric("energy")).abs() < 1e-3 * only_energy.metric("energy"));
    assert!(only_energy.metric("energy") > 0.0);
}

/// The baseline completes the paper's two quarter circles (3.4) and the hand-built turtle
/// course with its Hermite piece, and ends them as completed, not lost.
#[test]
fn baseline_completes_the_open_courses() {
    let dir = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs");
    for file in ["quarter_circles.toml", "slalom_turtle.toml"] {
        let cfg = LineFollowConfig::from_file(&dir.join(file), &[]).unwrap();
        let e = episode(cfg, 0, None);
        assert_eq!(e.end, "course_completed", "{file}");
        assert!(e.metric("max_abs_deviation") < 0.03, "{file}: {}", e.metric("max_abs_deviation"));
    }
}

/// Random curvature-bounded courses (domain randomization) are followable by the baseline.
#[test]
fn baseline_follows_random_courses() {
    for seed in 0..8 {
        let e = episode(config("[course]\nkind = \"random\"\nlength = 20.0\nmax_curvature = 1.0"), seed, None);
        assert_eq!(e.end, "course_completed", "seed {seed}: {:?} after {} steps", e.end, e.steps);
    }
}

/// Driving straight on at a fixed action leaves the oval's first turn: the episode terminates
/// with the line lost; with termination switched off it runs to the time limit.
#[test]
fn losing_the_line_terminates_unless_switched_off() {
    let e = episode(LineFollowConfig::default(), 0, Some([0.5, 0.5]));
    assert_eq!(e.end, "line_lost");
    assert!(e.metric("distance") > 2.5 && e.metric("distance") < 4.0, "{}", e.metric("distance"));
    let e = episode(config("[task]\nterminate_on_line_lost = false\ntime_limit = 8.0"), 0, Some([0.5, 0.5]));
    assert_eq!(e.end, "time_limit");
    assert!(e.metric("line_lost_steps") > 100.0);
}

/// The privileged observation is the physical state, and the sensor observation measures it:
/// encoder speeds within one pulse per period of the true wheel speeds, the ruler signal the
/// exact offset within half a cell.
#[test]
fn observations_measure_the_state() {
    let cfg = config("[observation]\nmode = \"full\"\ninclude_currents = true\ninclude_previous_action = true");
    let mut b = Batch::new(LineFollowTask::new(cfg), 1, 0, AutoresetMode::Disabled, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let names: Vec<String> = b.spec().observation.iter().map(|e| e.name.clone()).collect();
    let idx = |n: &str| names.iter().position(|x| x == n).unwrap_or_else(|| panic!("no {n} in {names:?}"));
    let mut state = vec![0.0; b.spec().state_names.len()];
    b.state(&mut state).unwrap();
    let mut action = [0.0f32; 2];
    for _ in 0..400 {
        let (phi_r, phi_l) = (state[3], state[4]);
        b.baseline_actions(&mut action).unwrap();
        b.step(&action, bufs.view()).unwrap();
        b.state(&mut state).unwrap();
        let o = &bufs.obs;
        let (x, y, psi, v, om, i1, i2) = (state[0], state[1], state[2], state[5], state[6], state[7], state[8]);
        assert!((o[idx("x")] as f64 - x).abs() < 1e-5 && (o[idx("y")] as f64 - y).abs() < 1e-5);
        assert!((o[idx("cos_heading")] as f64 - psi.cos()).abs() < 1e-6);
        assert!((o[idx("speed")] as f64 - v).abs() < 1e-5 && (o[idx("yaw_rate")] as f64 - om).abs() < 1e-5);
        assert!(
            (o[idx("current_right")] as f64 - i1).abs() < 1e-4 && (o[idx("current_left")] as f64 - i2).abs() < 1e-4
        );
        assert_eq!([o[idx("previous_action_right")], o[idx("previous_action_left")]], action);
        // The wheel centre speeds r φ̇ averaged over the period, within one pulse's resolution
        // (π/1024 · r / T = 0.023 m/s).
        let resolution = std::f64::consts::PI / 1024.0 * 0.075 / 0.01;
        let (mean_r, mean_l) = (0.075 * (state[3] - phi_r) / 0.01, 0.075 * (state[4] - phi_l) / 0.01);
        assert!((o[idx("wheel_speed_right")] as f64 - mean_r).abs() <= resolution * 1.0001);
        assert!((o[idx("wheel_speed_left")] as f64 - mean_l).abs() <= resolution * 1.0001);
        let exact = b.env(0).readings().next().expect("a ruler").exact;
        assert!((o[idx("ruler0_signal")] as f64 - exact).abs() <= 0.08 / 128.0 + 1e-6);
        assert_eq!(o[idx("ruler0_detected")], 1.0);
    }
}

/// With several rulers at different distances (the paper mentions it), each observes its own
/// crossing: on a straight line with a heading error the nearer ruler reads less.
#[test]
fn several_rulers_read_their_own_crossings() {
    let cfg = config(
        "[[ruler]]\ndistance = 0.2\ncells = 0\n[[ruler]]\ndistance = 0.05\ncells = 0\n[course]\nkind = \"straight\"\n[start]\nheading_error = 0.1",
    );
    let mut b = Batch::new(LineFollowTask::new(cfg), 1, 0, AutoresetMode::Disabled, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_batch(&b);
    b.reset(None, &mut bufs.obs).unwrap();
    let (far, near) = (bufs.obs[0] as f64, bufs.obs[2] as f64);
    assert!((far + 0.2 * 0.1f64.tan()).abs() < 1e-6, "{far}");
    assert!((near + 0.05 * 0.1f64.tan()).abs() < 1e-6, "{near}");
}

/// The env's linear model about `straight` (issue 13's `linearize`): its dynamic block
/// (V, Ω, i1, i2) is the drive model's linearization of the paper tests ((2.40), (2.53)), and
/// each ruler reads −scale (y + h ψ) to first order (2.52).
#[test]
fn the_linear_model_about_straight_motion_is_the_drive_linearization() {
    use env_core::analysis::{linearize_drive, straight_motion};
    use env_core::tasks::{OperatingPoint, Task};
    let cfg = env_core::tasks::LineFollowConfig::default();
    let task = env_core::tasks::LineFollowTask::new(cfg);
    let b = env_core::batch::Batch::new(task, 1, 0, env_core::batch::AutoresetMode::NextStep, Some(1)).unwrap();
    let m = b.task().linear_model(b.env(0), &OperatingPoint::Equilibrium { name: "straight", speed: 0.5 }).unwrap();
    let p = *b.env(0).drive_params();
    let (s0, u0) = straight_motion(&p, 0.5);
    let lin = linearize_drive(&p, &s0, u0);
    let n = m.state_names.len();
    assert_eq!(m.state_names, ["x", "y", "heading", "speed", "yaw_rate", "current_right", "current_left"]);
    let dynamic = [3, 4, 5, 6];
    for (i, &r) in dynamic.iter().enumerate() {
        for (j, &c) in dynamic.iter().enumerate() {
            let (got, want) = (m.a[r * n + c], lin.a[(i, j)]);
            assert!((got - want).abs() <= 1e-8 * want.abs().max(1.0), "A({r},{c}) {got} vs {want}");
        }
        for j in 0..2 {
            let (got, want) = (m.b[r * 2 + j], lin.b[(i, j)]);
            assert!((got - want).abs() <= 1e-8 * want.abs().max(1.0), "B({r},{j}) {got} vs {want}");
        }
    }
    // Kinematics: ẏ = V ψ, ψ̇ = Ω about straight motion along Ox.
    assert!((m.a[n + 2] - 0.5).abs() < 1e-9 && (m.a[2 * n + 4] - 1.0).abs() < 1e-9);
    // The ruler (2.52): −(y + h ψ) with the default h = 0.15 m.
    let k = m.output_names.iter().position(|o| o == "ruler0_signal").unwrap();
    assert!(
        (m.c[k * n + 1] + 1.0).abs() < 1e-9 && (m.c[k * n + 2] + 0.15).abs() < 1e-9,
        "{:?}",
        &m.c[k * n..k * n + n]
    );
    // The encoders: v ± l Ω.
    assert!((m.c[3] - 1.0).abs() < 1e-9 && (m.c[4] - p.half_track).abs() < 1e-9);
}

/// Program motion of §3 as a feed-forward controller (digest §3.E: driven open loop, the
/// computed voltages keep M on the path): ruler 0's centre M, 0.15 m ahead of A, follows the
/// default oval for a whole lap at 1 m/s under the actions of `program_actions` alone, within
/// 0.03 mm on the reduced model (2.28) — the curvature jumps at the four joints included;
/// measured 0.012 mm, against the digest's 0.19 mm with tabulated voltages — and within 0.2 mm
/// on the full model (2.25), whose currents lag by L/R (measured 0.057 mm). A start at rest, a speed
/// that needs more than the battery and an env index out of range are errors.
#[test]
fn program_motion_drives_the_ruler_centre_along_the_line_open_loop() {
    use env_core::registry::{AnyBatch, Threads};
    let lap = 6.0 + std::f64::consts::TAU; // the default oval: two 3 m straights, two 1 m arcs
    let steps = (lap / 0.01).round() as usize;
    let run = |model: &str| {
        let cfg = config(&format!(
            "[motor]\nmodel = \"{model}\"\n[start]\nspeed = 1.0\n[task]\nterminate_on_line_lost = false"
        ));
        let mut b = Batch::new(LineFollowTask::new(cfg), 1, 0, AutoresetMode::Disabled, Some(1)).unwrap();
        let mut bufs = OwnedBuffers::for_batch(&b);
        b.reset(None, &mut bufs.obs).unwrap();
        let mut actions = vec![0.0f32; 2 * steps];
        use env_core::tasks::Task;
        b.task().program_actions(b.env(0), 1.0, steps, &mut actions).unwrap();
        let mut worst: f64 = 0.0;
        for a in actions.chunks_exact(2) {
            b.step(a, bufs.view()).unwrap();
            let e = b.env(0);
            let s = e.drive_state();
            let m = env_core::math::Vec2::new(s.x + 0.15 * s.heading.cos(), s.y + 0.15 * s.heading.sin());
            worst = worst.max(e.course().nearest_global(m).lateral.abs());
        }
        let s = b.env(0).drive_state();
        (worst, s.x.hypot(s.y))
    };
    let (reduced, end) = run("reduced");
    eprintln!("reduced model: M within {reduced:e} m; A ends {end:.4} m from the start");
    assert!(reduced < 3e-5, "reduced model: M strays {reduced} m");
    let (full, _) = run("full");
    eprintln!("full model: M within {full:e} m");
    assert!(full < 2e-4 && full > reduced, "full model: M strays {full} m");

    let table: toml::Table = toml::from_str("").unwrap();
    let mut b = AnyBatch::build("LineFollow-v0", &table, 2, 0, AutoresetMode::Disabled, Threads::Own(Some(1))).unwrap();
    let mut obs = vec![0.0f32; 2 * b.spec().observation.len()];
    b.reset(None, &mut obs).unwrap();
    let mut out = vec![0.0f32; 20];
    let err = b.program_actions(0, 1.0, 10, &mut out).unwrap_err();
    assert!(err.contains("start.speed"), "{err}");
    assert!(b.program_actions(5, 1.0, 10, &mut out).unwrap_err().contains("out of range"));
    let table: toml::Table = toml::from_str("[start]\nspeed = 4.0").unwrap();
    let mut b = AnyBatch::build("LineFollow-v0", &table, 1, 0, AutoresetMode::Disabled, Threads::Own(Some(1))).unwrap();
    let mut obs = vec![0.0f32; b.spec().observation.len()];
    b.reset(None, &mut obs).unwrap();
    let mut out = vec![0.0f32; 2 * 600];
    let err = b.program_actions(0, 4.0, 600, &mut out).unwrap_err();
    assert!(err.contains("beyond the 24 V battery"), "{err}");
}
