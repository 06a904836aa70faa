//! Env-steps per second of Gyrowheel-v0, beside its bare integration.
//!
//! `cargo bench -p wheelgym-benches --bench gyrowheel` measures, for N = 1, 64, 1024, 4096 envs:
//! * `gyrowheel/step` (1 and 2 threads): the full batch step of the default scenario — the
//!   nonlinear model integrated by RK4 (5 substeps of 2 ms per 10 ms period, each stage the
//!   generated Kane equations and a 5×5 LDLᵀ solve), the IMU, encoders and tachometer, the
//!   commands, reward, observation, episode bookkeeping and autoreset — with the baseline's
//!   actions computed between steps, untimed, so that the robots stay up and drive;
//! * `gyrowheel/integration` (1 thread): the integration alone, one control period of N robots
//!   in mid-run states under a β-loop torque: `scalar`, robot by robot (`GyroStepper::step`),
//!   and `lanes`, eight robots at a time on the widest SIMD lanes of the CPU
//!   (`gyrowheel::step_group`, what the batch runs; `WHEELGYM_SIMD` caps the level).
//!
//! Throughput is reported in elements (env-steps) per second.
#![allow(missing_docs)] // criterion_group! generates undocumented items

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
use env_core::models::gyrowheel::{
    GROUP, GroupRobot, GyroInput, GyroIntegrator, GyroParams, GyroState, GyroStepper, ix, steady_state, step_group,
};
use env_core::simd::SimdLevel;
use env_core::tasks::gyrowheel::{GyrowheelConfig, GyrowheelTask};
use std::hint::black_box;
use std::time::{Duration, Instant};

const SIZES: [usize; 4] = [1, 64, 1024, 4096];
const THREADS: [usize; 2] = [1, 2];

fn bench_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("gyrowheel/step");
    for &threads in &THREADS {
        for &n in &SIZES {
            let task = GyrowheelTask::new(GyrowheelConfig::default());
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

fn bench_integration(c: &mut Criterion) {
    let mut group = c.benchmark_group("gyrowheel/integration");
    let stepper = GyroStepper::new(GyroParams::proposed(), GyroIntegrator::Rk4 { substeps: 5 });
    let level = SimdLevel::detect();
    let input = |s: &GyroState| GyroInput { voltage: 1.6, torque: -(2.0 * s[ix::W_BETA] + 50.0 * s[ix::BETA]) };
    for &n in &SIZES {
        let start: Vec<GyroState> = (0..n.max(GROUP))
            .map(|i| {
                let mut s = steady_state(2.0 + 0.001 * i as f64, 0.0);
                s[ix::LAM] = 0.01;
                s[ix::W_BETA] = 0.1;
                s
            })
            .collect();
        group.throughput(Throughput::Elements(n as u64));
        let mut states = start.clone();
        group.bench_with_input(BenchmarkId::new("scalar", n), &n, |b, _| {
            b.iter(|| {
                for s in states.iter_mut().take(n) {
                    let u = input(s);
                    stepper.step(black_box(s), &u, 0.01);
                }
            })
        });
        // Whole groups of eight (N = 1 steps one group).
        let mut states = start.clone();
        group.throughput(Throughput::Elements(n.max(GROUP) as u64));
        group.bench_with_input(BenchmarkId::new(format!("lanes_{}", level.name()), n), &n, |b, _| {
            b.iter(|| {
                for chunk in states.chunks_exact_mut(GROUP) {
                    let inputs: [GyroInput; GROUP] = std::array::from_fn(|k| input(&chunk[k]));
                    let mut it = chunk.iter_mut();
                    let mut robots: [GroupRobot<'_>; GROUP] = std::array::from_fn(|k| GroupRobot {
                        stepper: &stepper,
                        state: it.next().unwrap(),
                        input: inputs[k],
                    });
                    step_group(black_box(&mut robots), 0.01, level);
                }
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).warm_up_time(Duration::from_millis(500)).measurement_time(Duration::from_secs(2));
    targets = bench_step, bench_integration
}
criterion_main!(benches);
