//! Env-steps per second of LineFollow, beside the bare model integration.
//!
//! `cargo bench -p wheelgym-benches --bench line_follow` measures, for N = 1, 64, 1024, 4096
//! envs on 1 and 2 threads:
//! * `line_follow/step`: the full batch step of the default scenario — integration, ruler,
//!   encoders, course queries, reward, episode bookkeeping and autoreset — with the actions of a
//!   baseline controller computed between steps, untimed (so the robots really follow the line);
//!   the batch runs the integration, the nearest points and the ruler crossings of eight envs
//!   at a time on SIMD lanes;
//! * `bare_integration/simd`: only the model integration, as the batch runs it: N robot
//!   states advanced with the same substeps by `DriveStepper::step_group`, eight robots at a
//!   time on SIMD lanes (AVX-512, AVX or SSE2, whichever the CPU has; `WHEELGYM_SIMD` caps
//!   it), the last partial group robot by robot, split over the same kind of pool as the
//!   batch's, so that the overhead of everything else shows;
//! * `bare_integration/scalar`: the same with `DriveStepper::step` robot by robot (the
//!   integration as it cost before the SIMD kernel, and what a task without a group step pays).
//!
//! Throughput is reported in elements (env-steps) per second.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use env_core::batch::{AutoresetMode, Batch, MIN_ENVS_PER_THREAD, OwnedBuffers, SpinPool};
use env_core::models::{DriveInput, DriveState, GROUP, Robots, StepElectrics};
use env_core::tasks::{LineFollowConfig, LineFollowTask};
use std::hint::black_box;
use std::time::{Duration, Instant};

const SIZES: [usize; 4] = [1, 64, 1024, 4096];
const THREADS: [usize; 2] = [1, 2];

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("line_follow/step");
    for &threads in &THREADS {
        for &n in &SIZES {
            let task = LineFollowTask::new(LineFollowConfig::default());
            let mut batch = Batch::new(task, n, 0, AutoresetMode::NextStep, Some(threads)).unwrap();
            let mut bufs = OwnedBuffers::for_batch(&batch);
            batch.reset(Some(0), &mut bufs.obs).unwrap();
            let mut actions = vec![0.0f32; 2 * n];
            group.throughput(Throughput::Elements(n as u64));
            group.bench_with_input(BenchmarkId::new(format!("threads={threads}"), n), &n, |b, _| {
                // Only the step is timed; between steps the baseline controller computes the
                // next actions, so the robots follow the line as in real use.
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

fn bench_bare(c: &mut Criterion) {
    let cfg = LineFollowConfig::default();
    let stepper = cfg.stepper(cfg.robot.drive.nominal());
    let u = DriveInput { voltage_right: 12.5, voltage_left: 11.5 };
    let scalar = |states: &mut [(DriveState, (f64, f64))]| {
        for (s, sc) in states {
            black_box(stepper.step(s, sc, black_box(u)));
        }
    };
    let simd = |states: &mut [(DriveState, (f64, f64))]| {
        let mut groups = states.chunks_exact_mut(GROUP);
        let mut out = [StepElectrics::default(); GROUP];
        for g in &mut groups {
            let mut it = g.iter_mut();
            let mut robots: Robots<'_> = std::array::from_fn(|_| {
                let (s, sc) = it.next().expect("a full group");
                (s, sc)
            });
            stepper.step_group(&mut robots, black_box(&[u; GROUP]), &mut out);
            black_box(&out);
        }
        scalar(groups.into_remainder());
    };
    for (name, integrate) in [("simd", &simd as &(dyn Fn(&mut [(DriveState, (f64, f64))]) + Sync)), ("scalar", &scalar)]
    {
        let mut group = c.benchmark_group(format!("bare_integration/{name}"));
        for &threads in &THREADS {
            // The batch's own kind of pool (caller plus workers), used as the batch uses it: the
            // pool starts at two chunks of `MIN_ENVS_PER_THREAD`, and so does this.
            let pool = (threads > 1).then(|| SpinPool::new(threads).unwrap());
            for &n in &SIZES {
                let mut states: Vec<(DriveState, (f64, f64))> = (0..n)
                    .map(|i| {
                        (DriveState { speed: 1.0, yaw_rate: 0.1 * (i % 7) as f64, ..Default::default() }, (0.0, 1.0))
                    })
                    .collect();
                group.throughput(Throughput::Elements(n as u64));
                group.bench_with_input(BenchmarkId::new(format!("threads={threads}"), n), &n, |b, _| {
                    b.iter(|| match &pool {
                        Some(pool) if n >= 2 * MIN_ENVS_PER_THREAD => {
                            pool.run_split(&mut states[..], n, |s, k| s.split_at_mut(k), |_, part| integrate(part))
                        }
                        _ => integrate(&mut states),
                    })
                });
            }
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = bench_step, bench_bare
}
criterion_main!(benches);
