//! Env-steps per second of Snake, and the cost of its parts.
//!
//! `cargo bench -p wheelgym-benches --bench snake` measures, for N = 1, 64, 1024, 4096 envs:
//! * `snake/step` (1 and 2 threads): the full batch step of the default scenario — the drive's
//!   integration (eight envs at a time on SIMD lanes), the encoders, the locator (4.1), the
//!   on-board computer (dead reckoning (4.13), beacon association and mapping, window
//!   corrections (4.19), replanning the spline (4.4)–(4.5), the virtual ruler (4.6)–(4.7)),
//!   scoring, reward, observation, episode bookkeeping and autoreset — with the baseline's
//!   actions computed between steps, untimed, so that the robots drive the snake;
//! * the parts alone on one thread, over N copies of what the batch's envs hold mid-run (their
//!   states, locators and planned paths after the mapping run):
//!   * `snake_parts/integration`: the drive model's integration as the batch runs it
//!     (`DriveStepper::step_group`);
//!   * `snake_parts/locator`: one control period of each robot's locator past the field's
//!     beacons (`Locator::sweep`);
//!   * `snake_parts/virtual_ruler`: the virtual ruler on each robot's own planned path
//!     (`Ruler::read_cached`), the robots moving along it.
//!
//! The rest of a step (estimation and bookkeeping) is the step's cost less these three.
//! Throughput is reported in elements (env-steps) per second.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
use env_core::courses::{Course, RulerCache};
use env_core::math::{Real, Vec2};
use env_core::models::{DriveInput, DriveState, GROUP, Robots, StepElectrics};
use env_core::sensors::{Locator, PeriodMotion, Ruler, RulerSpec};
use env_core::tasks::snake::{SnakeConfig, SnakeTask};
use rand::SeedableRng;
use std::hint::black_box;
use std::time::{Duration, Instant};

const SIZES: [usize; 4] = [1, 64, 1024, 4096];
const THREADS: [usize; 2] = [1, 2];

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("snake/step");
    for &threads in &THREADS {
        for &n in &SIZES {
            let task = SnakeTask::new(SnakeConfig::default());
            let mut batch = Batch::new(task, n, 0, AutoresetMode::NextStep, Some(threads)).unwrap();
            let mut bufs = OwnedBuffers::for_batch(&batch);
            batch.reset(Some(0), &mut bufs.obs).unwrap();
            let mut actions = vec![0.0f32; 2 * n];
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::new(format!("threads={threads}"), n), &n, |b, _| {
                b.iter_custom(|iters| {
                    let mut total = Duration::ZERO;
                    for _ in 0..iters {
                        batch.baseline_actions(&mut actions).unwrap();
                        let t = Instant::now();
                        batch.step(black_box(&actions), bufs.view()).unwrap();
                        total += t.elapsed();
                    }
                    total
                })
            });
        }
    }
    group.finish();
}

/// A batch of `n` default envs driven by the baseline for 3 s (past the mapping run).
fn mid_run(n: usize) -> Batch<SnakeTask> {
    let mut batch = Batch::new(SnakeTask::new(SnakeConfig::default()), n, 1, AutoresetMode::NextStep, Some(1)).unwrap();
    let mut bufs = OwnedBuffers::for_batch(&batch);
    batch.reset(Some(1), &mut bufs.obs).unwrap();
    let mut actions = vec![0.0f32; 2 * n];
    for _ in 0..300 {
        batch.baseline_actions(&mut actions).unwrap();
        batch.step(&actions, bufs.view()).unwrap();
    }
    batch
}

fn bench_parts(c: &mut Criterion) {
    let cfg = SnakeConfig::default();
    let period = cfg.episode.control_period;
    let stepper = cfg.robot.stepper(cfg.robot.drive.nominal(), period);
    let mut group = c.benchmark_group("snake_parts");
    for &n in &SIZES {
        let batch = mid_run(n);
        group.throughput(Throughput::Elements(n as u64));

        let mut states: Vec<(DriveState, (Real, Real))> =
            (0..n).map(|i| (*batch.env(i).drive_state(), batch.env(i).drive_state().heading.sin_cos())).collect();
        let u = [DriveInput { voltage_right: 10.5, voltage_left: 9.5 }; GROUP];
        group.bench_with_input(BenchmarkId::new("integration", n), &n, |b, _| {
            b.iter(|| {
                let mut out = [StepElectrics::default(); GROUP];
                let mut groups = states.chunks_exact_mut(GROUP);
                for g in &mut groups {
                    let mut it = g.iter_mut();
                    let mut robots: Robots<'_> = std::array::from_fn(|_| {
                        let (s, sc) = it.next().expect("a full group");
                        (s, sc)
                    });
                    stepper.step_group(&mut robots, black_box(&u), &mut out);
                    black_box(&out);
                }
                for (s, sc) in groups.into_remainder() {
                    black_box(stepper.step(s, sc, u[0]));
                }
            })
        });

        let mut locators: Vec<(Locator, DriveState)> =
            (0..n).map(|i| (*batch.env(i).locator(), *batch.env(i).drive_state())).collect();
        let beacons = batch.env(0).field().beacons().to_vec();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let mut t0 = 0.0;
        group.bench_with_input(BenchmarkId::new("locator", n), &n, |b, _| {
            b.iter(|| {
                for (loc, s) in locators.iter_mut() {
                    let (sn, cs) = s.heading.sin_cos();
                    let a = (s.x, s.y, s.heading, 0.8, 0.3);
                    let (x1, y1) = (s.x + 0.008 * cs, s.y + 0.008 * sn);
                    let b1 = (x1, y1, s.heading + 0.003, 0.8, 0.3);
                    let motion = PeriodMotion::with_sin_cos(a, b1, (sn, cs), (s.heading + 0.003).sin_cos(), period);
                    loc.sweep(&motion, t0, &beacons, &mut rng);
                    (s.x, s.y, s.heading) = (x1, y1, s.heading + 0.003);
                    if s.x > 10.0 {
                        s.x = 0.0;
                    }
                }
                t0 += period;
            })
        });

        let ruler = Ruler::new(RulerSpec {
            distance: cfg.ruler_distance,
            half_length: cfg.ruler_half_length,
            cells: 0,
            noise_std: 0.0,
            scale: 1.0,
            bias: 0.0,
        });
        // Poses along env 0's path (the envs' paths are the same plan from slightly different
        // estimates), a robot every 8 mm with its ruler's centre on the path.
        let path0 = batch.env(0).planned_path();
        let poses: Vec<(Vec2, (Real, Real))> = (0..1000)
            .map(|k| {
                let (p, heading) = path0.pose_at(3.0 + 0.008 * k as Real);
                let sin_cos = heading.sin_cos();
                (p - Vec2::new(sin_cos.1, sin_cos.0) * cfg.ruler_distance, sin_cos)
            })
            .collect();
        let mut paths: Vec<(Course, RulerCache, usize)> =
            (0..n).map(|i| (batch.env(i).planned_path().clone(), RulerCache::default(), 0)).collect();
        let mut k = 0;
        group.bench_with_input(BenchmarkId::new("virtual_ruler", n), &n, |b, _| {
            b.iter(|| {
                let (a, sin_cos) = poses[k % poses.len()];
                for (course, cache, hint) in paths.iter_mut() {
                    black_box(ruler.read_cached(course, a, sin_cos, hint, cache, &mut rng));
                }
                k += 1;
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench_step, bench_parts
}
criterion_main!(benches);
