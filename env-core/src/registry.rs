//! The environments by id: building a batch of any of them from a config table, and stepping
//! it without knowing which one it is.
//!
//! The Python package and the env server both go through here, so an environment added to
//! [`ENV_IDS`] and [`AnyBatch`] is available everywhere at once.

use crate::batch::{AutoresetMode, Batch, BatchError, SpinPool, StepBuffers};
use crate::config::ConfigError;
use crate::math::{Real, Vec2};
use crate::tasks::{LineFollowConfig, LineFollowTask, TaskSpec};
use std::sync::Arc;

/// The environment ids this build provides.
pub const ENV_IDS: [&str; 1] = ["LineFollow-v0"];
/// Ids of the environment families announced but not in this build yet.
pub const PLANNED_IDS: [&str; 2] = ["Snake-v0", "Gyrowheel-v0"];

/// Why a batch could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// The id is not one of [`ENV_IDS`].
    #[error("{0}")]
    UnknownId(String),
    /// The config was refused (the message names the dotted key).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The batch itself was refused (number of envs or threads).
    #[error(transparent)]
    Batch(#[from] BatchError),
}

/// The error for an id that is not in this build.
pub fn unknown_id(id: &str) -> BuildError {
    BuildError::UnknownId(if PLANNED_IDS.contains(&id) {
        format!("environment `{id}` is not in this version of wheelgym yet; available: {}", ENV_IDS.join(", "))
    } else {
        format!("unknown environment id `{id}`; available: {}", ENV_IDS.join(", "))
    })
}

/// The Markdown reference of every config key of an environment.
pub fn config_reference(env_id: &str) -> Result<String, BuildError> {
    match env_id {
        "LineFollow-v0" => Ok(crate::tasks::line_follow::config::keys::reference_markdown()),
        other => Err(unknown_id(other)),
    }
}

/// Where a batch's threads come from.
pub enum Threads {
    /// A pool of the batch's own with this many threads (`None`: one per core).
    Own(Option<usize>),
    /// A pool shared with other batches (the env server's).
    Shared(Arc<SpinPool>),
}

/// One batch of some environment; every method dispatches on it.
pub enum AnyBatch {
    /// `LineFollow-v0`.
    LineFollow(Batch<LineFollowTask>),
}

/// `each!(batch, b => expr)`: `expr` with `b` bound to the typed batch inside an [`AnyBatch`].
#[macro_export]
macro_rules! each_batch {
    ($self:expr, $b:ident => $e:expr) => {
        match $self {
            $crate::registry::AnyBatch::LineFollow($b) => $e,
        }
    };
}

/// What a renderer needs to draw one env: the course, the robot's pose and size, the rulers.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RenderInfo {
    /// The painted line as a polyline, metres.
    pub course: Vec<[Real; 2]>,
    /// Whether the course is a closed loop.
    pub course_closed: bool,
    /// Point A (the axle midpoint), metres.
    pub x: Real,
    /// Point A, metres.
    pub y: Real,
    /// Heading ψ, rad.
    pub heading: Real,
    /// Half-track l, metres.
    pub half_track: Real,
    /// Wheel radius r, metres.
    pub wheel_radius: Real,
    /// Centre-of-mass offset a, metres.
    pub com_offset: Real,
    /// Each ruler: its two ends and, when it sees the line, the crossing point.
    pub rulers: Vec<RulerDrawing>,
}

/// One ruler as drawn.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct RulerDrawing {
    /// Its right end (x, y), metres.
    pub start: (Real, Real),
    /// Its left end (x, y), metres.
    pub end: (Real, Real),
    /// Where the line crosses it, when it does.
    pub hit: Option<(Real, Real)>,
}

impl AnyBatch {
    /// A batch of `num_envs` envs of `env_id` from a config table (keys not given take their
    /// defaults).
    pub fn build(
        env_id: &str,
        table: &toml::Table,
        num_envs: usize,
        seed: u64,
        mode: AutoresetMode,
        threads: Threads,
    ) -> Result<Self, BuildError> {
        match env_id {
            "LineFollow-v0" => {
                let task = LineFollowTask::new(LineFollowConfig::from_table(table)?);
                let b = match threads {
                    Threads::Own(t) => Batch::new(task, num_envs, seed, mode, t)?,
                    Threads::Shared(pool) => Batch::with_pool(task, num_envs, seed, mode, pool)?,
                };
                Ok(AnyBatch::LineFollow(b))
            }
            other => Err(unknown_id(other)),
        }
    }

    /// The environment id.
    pub fn env_id(&self) -> &'static str {
        match self {
            AnyBatch::LineFollow(_) => "LineFollow-v0",
        }
    }

    /// The task's spaces and names.
    pub fn spec(&self) -> &TaskSpec {
        each_batch!(self, b => b.spec())
    }

    /// Number of envs.
    pub fn num_envs(&self) -> usize {
        each_batch!(self, b => b.num_envs())
    }

    /// Threads stepping the batch.
    pub fn num_threads(&self) -> usize {
        each_batch!(self, b => b.num_threads())
    }

    /// The autoreset mode.
    pub fn autoreset_mode(&self) -> AutoresetMode {
        each_batch!(self, b => b.autoreset_mode())
    }

    /// See [`Batch::rebuild_thread_pool`].
    pub fn rebuild_thread_pool(&mut self) -> Result<(), BatchError> {
        each_batch!(self, b => b.rebuild_thread_pool())
    }

    /// See [`Batch::reset`].
    pub fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError> {
        each_batch!(self, b => b.reset(seed, obs))
    }

    /// See [`Batch::reset_masked`].
    pub fn reset_masked(&mut self, mask: &[bool], seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError> {
        each_batch!(self, b => b.reset_masked(mask, seed, obs))
    }

    /// See [`Batch::reset_subset`].
    pub fn reset_subset(&mut self, ids: &[u32], seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError> {
        each_batch!(self, b => b.reset_subset(ids, seed, obs))
    }

    /// See [`Batch::step`].
    pub fn step(&mut self, actions: &[f32], out: StepBuffers<'_>) -> Result<(), BatchError> {
        each_batch!(self, b => b.step(actions, out))
    }

    /// See [`Batch::step_subset`].
    pub fn step_subset(&mut self, ids: &[u32], actions: &[f32], out: StepBuffers<'_>) -> Result<(), BatchError> {
        each_batch!(self, b => b.step_subset(ids, actions, out))
    }

    /// See [`Batch::baseline_actions`].
    pub fn baseline_actions(&self, out: &mut [f32]) -> Result<(), BatchError> {
        each_batch!(self, b => b.baseline_actions(out))
    }

    /// See [`Batch::state`].
    pub fn state(&self, out: &mut [Real]) -> Result<(), BatchError> {
        each_batch!(self, b => b.state(out))
    }

    /// See [`Batch::params`].
    pub fn params(&self, out: &mut [Real]) -> Result<(), BatchError> {
        each_batch!(self, b => b.params(out))
    }

    /// See [`Batch::metrics`].
    pub fn metrics(&self, out: &mut [Real]) -> Result<(), BatchError> {
        each_batch!(self, b => b.metrics(out))
    }

    /// What a renderer needs for env `index` (< `num_envs`), the course sampled at
    /// `course_points` points.
    pub fn render_info(&self, index: usize, course_points: usize) -> RenderInfo {
        match self {
            AnyBatch::LineFollow(b) => {
                let env = b.env(index);
                let course = env.course();
                let k = course_points.max(2);
                let points = (0..k)
                    .map(|i| {
                        let p = course.point_at(course.length() * i as Real / (k - 1) as Real);
                        [p.x, p.y]
                    })
                    .collect();
                let s = env.drive_state();
                let p = env.drive_params();
                let (sn, cs) = s.heading.sin_cos();
                let left = Vec2::new(-sn, cs);
                let rulers = env
                    .rulers()
                    .zip(env.readings())
                    .map(|(r, reading)| {
                        let c = r.centre(Vec2::new(s.x, s.y), (sn, cs));
                        let (a, e) = (c - left * r.half_length, c + left * r.half_length);
                        let hit = reading.detected.then(|| {
                            let q = c + left * reading.exact;
                            (q.x, q.y)
                        });
                        RulerDrawing { start: (a.x, a.y), end: (e.x, e.y), hit }
                    })
                    .collect();
                RenderInfo {
                    course: points,
                    course_closed: course.is_closed(),
                    x: s.x,
                    y: s.y,
                    heading: s.heading,
                    half_track: p.half_track,
                    wheel_radius: p.wheel_radius,
                    com_offset: p.com_offset,
                    rulers,
                }
            }
        }
    }
}
