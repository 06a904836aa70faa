//! # env-core: wheelgym's robots, sensors, courses, tasks and the parallel batch
//!
//! Pure Rust (no Python, no IPC): the physics of Yu. G. Martynenko, "Motion control of mobile
//! wheeled robots" (2005), with the corrections of the project's digest, as batched
//! reinforcement-learning environments. Everything else (the Python package, the
//! shared-memory server) drives this crate.
//!
//! ## Map
//! * [`models`]: equations of motion, each written once as the derivative of its state
//!   ([`models::derivative`] for the two-wheeled robot of §2.2), and their integrators
//!   ([`models::DriveStepper`], an exponential RK4 that is exact in the stiff motor currents,
//!   also for eight robots at once on SIMD lanes: [`models::DriveStepper::step_group`]).
//! * [`robots`]: robots as scenarios configure them — each robot's parameter keys and
//!   distributions and the integrator built from a drawn set, shared by the tasks that drive
//!   it ([`robots::DiffDriveConfig`] for LineFollow and Snake).
//! * [`sensors`]: the optical ruler of §2.4 ([`sensors::RulerSpec`]) and wheel encoders (4.2).
//! * [`courses`]: painted lines of segments, arcs and Hermite pieces (4.3), shipped shapes and
//!   a random generator, with hinted nearest-point and crossing queries.
//! * [`field`]: the beacon field of §4 (Snake): beacons, gates, routes of the run schemes,
//!   gate passages and footprint contacts.
//! * [`estimation`]: the robot's on-board estimation of §4.2 — dead reckoning (4.13), the fix
//!   (4.11), the multi-beacon correction (4.16)–(4.19), beacon coordinates from bearings, an
//!   EKF option.
//! * [`planning`]: the Hermite spline (4.3)–(4.5) through a route of beacons (Snake).
//! * [`control`]: the paper's baseline controllers, e.g. the ruler law (4.8)–(4.9).
//! * [`tasks`]: the environments, one folder each. A [`tasks::Task`] says what one env
//!   observes, how it is rewarded, how its episodes end ([`tasks::Termination`]s) and what to
//!   draw; [`tasks::LineFollowTask`] is `LineFollow-v0`. [`tasks::common`] holds the `[task]`
//!   keys every environment has. The registry table ([`tasks::ENVS`]) is at the end of
//!   `tasks/mod.rs`.
//! * [`batch`]: [`batch::Batch`] steps N envs of a task in parallel (on a pool of spinning workers) into flat
//!   caller-provided buffers, with per-env random streams and gymnasium's autoreset modes.
//! * [`config`]: scenario files (TOML): documented keys, distributions for domain
//!   randomization, dotted-key overrides, errors that name the key.
//! * [`analysis`]: reference integrations, linearizations, controllability and
//!   observability, the dimensionless model (2.35) and its closed-form results.
//! * [`math`]: the scalar type and the planar vector.
//! * [`simd`]: lane arithmetic for stepping several robots at once (AVX-512, AVX or SSE2,
//!   chosen at run time), rounding exactly as the scalar code, so results never depend on it.
//! * [`registry`]: the environments by id — [`registry::EnvEntry`], [`registry::env_ids`],
//!   the config references — and [`registry::AnyBatch`], a batch of any of them (what the
//!   Python package and the env server build); [`registry::visit_all`] runs generic code over
//!   every registered task type (the test suites' properties).
//! * [`scene`]: what a task draws of one env, as primitives in world units, for the one
//!   renderer of the Python package.
//!
//! ## Adding an environment
//! A new environment is its folder `tasks/<name>/` (config keys and [`registry::TaskConfig`]
//! in `config.rs`, the [`tasks::Task`] and [`registry::Environment`] in `task.rs`, its docs
//! page `README.md` as the module's rustdoc) plus its `mod` line and one `registry!` entry in
//! the table at the end of `tasks/mod.rs`, and its config files in `configs/`. A new robot
//! adds its equations to `models/` (the derivative and its integrator), its configured form to
//! `robots/` and, if it has one, its baseline to `control/`. The batch, the config machinery,
//! the Python package and the server need no change, and the platform's tests cover it at
//! once (`tests/integration/every_env.rs`, `py-bindings/tests/test_every_env.py`); the
//! top-level README's "Adding an environment" says what is left to write.
//!
//! ## Example
//! Run the paper's ruler law on the default oval for two seconds, 64 envs at once:
//! ```
//! use env_core::batch::{AutoresetMode, Batch, OwnedBuffers};
//! use env_core::tasks::{LineFollowConfig, LineFollowTask};
//!
//! let task = LineFollowTask::new(LineFollowConfig::default());
//! let mut batch = Batch::new(task, 64, 0, AutoresetMode::NextStep, None).unwrap();
//! let mut out = OwnedBuffers::for_batch(&batch);
//! batch.reset(Some(42), &mut out.obs).unwrap();
//! let mut actions = vec![0.0f32; 64 * batch.spec().action_dim()];
//! let mut distance = 0.0;
//! for _ in 0..200 {
//!     batch.baseline_actions(&mut actions).unwrap();
//!     batch.step(&actions, out.view()).unwrap();
//!     distance += out.rewards[0];
//!     assert!(!out.terminated[0], "the baseline keeps the line");
//! }
//! assert!(distance > 1.5, "about 1 m/s after the start: {distance}");
//! ```

pub mod analysis;
pub mod batch;
pub mod config;
pub mod control;
pub mod courses;
pub mod estimation;
pub mod field;
pub mod math;
pub mod models;
pub mod planning;
pub mod registry;
pub mod repro;
pub mod robots;
pub mod scene;
pub mod sensors;
pub mod simd;
pub mod tasks;
