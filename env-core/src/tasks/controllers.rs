//! Controllers that run inside the batch, for control engineers: each env's paper controller
//! with its gains per env, and general state feedback `u = u* − K (x − x*)` with `K` per env.
//!
//! * The **paper controller** of a task ([`TaskSpec::controller`]) is what
//!   [`Task::baseline_action`] computes: the corrected ruler law (4.8)–(4.9) in LineFollow, the
//!   Snake's navigation pipeline, the gyrowheel's β-loop with its speed loop. Its gains live in
//!   each env (the robot's on-board computer holds them), start at the config's values and are
//!   set per env with [`Task::set_gains`]; on-board filters the controller keeps (the
//!   gyrowheel's yaw prefilter and integral) advance in `step` with the env's own gains.
//! * **State feedback** ([`TaskSpec::feedback`]) acts on the true state (an oracle: the robot's
//!   sensors do not measure all of it) in the coordinates of the task's linear model about its
//!   equilibrium ([`Task::linear_model`]), so that a `K` designed on `venv.linearize(...)`
//!   (e.g. by `control.lqr`) applies as is. [`Task::feedback_error`] gives `x − x*`, `u*` and
//!   the input scale per env.
//!
//! [`Batch::evaluate`](crate::batch::Batch::evaluate) runs either in closed loop for whole
//! episodes without leaving Rust.

use crate::math::Real;
use crate::tasks::{Task, TaskSpec};

/// One gain of a paper controller: its name, unit, default (the config's value), the range it
/// may be set in, and what it does.
#[derive(Clone, Debug, PartialEq)]
pub struct GainEntry {
    /// Name, e.g. `k1` or `base_voltage` (the config key's last part where there is one).
    pub name: &'static str,
    /// SI unit.
    pub unit: &'static str,
    /// The value the config gives.
    pub default: Real,
    /// Smallest value accepted.
    pub low: Real,
    /// Largest value accepted.
    pub high: Real,
    /// The interval a gain search explores by default (`wheelgym.tune`).
    pub search: (Real, Real),
    /// One line, with the paper's symbol.
    pub doc: &'static str,
}

/// A task's paper controller: what [`Task::baseline_action`] runs.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerSpec {
    /// Its name (`ruler_law`, `snake_pipeline`, `beta_loop`).
    pub name: &'static str,
    /// What it is, with the paper's equations.
    pub doc: &'static str,
    /// Its gains, in the order of the gain arrays.
    pub gains: Vec<GainEntry>,
}

impl ControllerSpec {
    /// The gains' count.
    pub fn dim(&self) -> usize {
        self.gains.len()
    }

    /// The config's gains.
    pub fn defaults(&self) -> Vec<Real> {
        self.gains.iter().map(|g| g.default).collect()
    }

    /// Checks one env's gain row: finite and inside each gain's range; the error names env
    /// `env`, the gain and its range.
    pub fn check(&self, env: usize, row: &[Real]) -> Result<(), String> {
        for (g, v) in self.gains.iter().zip(row) {
            if !(v.is_finite() && *v >= g.low && *v <= g.high) {
                return Err(format!(
                    "gain {:?} of env {env} is {v}; {} takes a finite number in [{}, {}] ({})",
                    g.name, self.name, g.low, g.high, g.unit
                ));
            }
        }
        Ok(())
    }
}

/// The most states and inputs a state feedback may have (its error and input vectors live on
/// the stack).
pub const MAX_FEEDBACK_STATES: usize = 16;
/// See [`MAX_FEEDBACK_STATES`].
pub const MAX_FEEDBACK_INPUTS: usize = 4;

/// A task's state feedback `u = u* − K (x − x*)`: the coordinates of `x` and `u`.
#[derive(Clone, Debug, PartialEq)]
pub struct FeedbackSpec {
    /// The equilibrium `x*` is on ([`Task::equilibria`]): `K` is designed on
    /// `linearize(about=...)` of it.
    pub about: &'static str,
    /// The states (those of the linear model), `n`.
    pub state_names: Vec<String>,
    /// The inputs (physical: volts, newton metres), `m`, in the order of the actions.
    pub input_names: Vec<String>,
    /// How `x*` follows the robot, for the docs.
    pub doc: &'static str,
}

impl FeedbackSpec {
    /// `(n, m)`.
    pub fn dims(&self) -> (usize, usize) {
        (self.state_names.len(), self.input_names.len())
    }
}

/// What a state feedback needs of one env now: `x − x*`, `u*` and the physical input of an
/// action of 1 ([`Task::feedback_error`] writes them).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FeedbackPoint {
    /// `x − x*` (first `n` entries).
    pub dx: [Real; MAX_FEEDBACK_STATES],
    /// `u*` (first `m`).
    pub u_star: [Real; MAX_FEEDBACK_INPUTS],
    /// The physical input of an action of 1, per input.
    pub scale: [Real; MAX_FEEDBACK_INPUTS],
}

impl Default for FeedbackPoint {
    fn default() -> Self {
        FeedbackPoint {
            dx: [0.0; MAX_FEEDBACK_STATES],
            u_star: [0.0; MAX_FEEDBACK_INPUTS],
            scale: [1.0; MAX_FEEDBACK_INPUTS],
        }
    }
}

/// How the batch computes an env's action in closed loop (see
/// [`Batch::evaluate`](crate::batch::Batch::evaluate)).
pub trait Policy<T: Task>: Sync {
    /// Writes env `id`'s action from its state now.
    fn act(&self, task: &T, env: &T::Env, id: usize, action: &mut [f32]);
}

/// The paper controller with each env's own gains: [`Task::baseline_action`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Baseline;

impl<T: Task> Policy<T> for Baseline {
    #[inline(always)]
    fn act(&self, task: &T, env: &T::Env, _id: usize, action: &mut [f32]) {
        task.baseline_action(env, action);
    }
}

/// State feedback `u = u* − K_i (x − x*)` with env `i`'s `K_i` (`m × n`, row-major), the
/// action `u / scale` clamped to the action space; a non-finite action (a diverged state) is
/// replaced by 0.
#[derive(Clone, Copy, Debug)]
pub struct StateFeedback<'a> {
    /// `[N × m × n]`.
    pub gains: &'a [Real],
    /// `n`.
    pub n: usize,
    /// `m`.
    pub m: usize,
    /// The equilibrium's speed (m/s), or `None` for the task's own (see [`Task::feedback_error`]).
    pub speed: Option<Real>,
}

impl<'a> StateFeedback<'a> {
    /// Checks `gains` against `spec` for `num_envs` envs (shape, finite).
    pub fn new(spec: &TaskSpec, num_envs: usize, gains: &'a [Real], speed: Option<Real>) -> Result<Self, String> {
        let f = spec.feedback.as_ref().ok_or("this environment has no state feedback")?;
        let (n, m) = f.dims();
        if gains.len() != num_envs * m * n {
            return Err(format!(
                "state feedback gains: expected {num_envs} x {m} x {n} values (one K of {m} inputs x {n} states per env), got {}",
                gains.len()
            ));
        }
        if let Some(i) = gains.iter().position(|g| !g.is_finite()) {
            return Err(format!(
                "state feedback gains: K of env {} has a non-finite entry ({})",
                i / (m * n),
                gains[i]
            ));
        }
        if let Some(v) = speed
            && !v.is_finite()
        {
            return Err(format!("state feedback: speed must be finite, not {v}"));
        }
        Ok(StateFeedback { gains, n, m, speed })
    }
}

impl<T: Task> Policy<T> for StateFeedback<'_> {
    #[inline]
    fn act(&self, task: &T, env: &T::Env, id: usize, action: &mut [f32]) {
        let (n, m) = (self.n, self.m);
        let mut p = FeedbackPoint::default();
        task.feedback_error(env, self.speed, &mut p);
        let k = &self.gains[id * m * n..(id + 1) * m * n];
        let spec = &task.spec().action;
        for (j, a) in action.iter_mut().enumerate().take(m) {
            let row = &k[j * n..(j + 1) * n];
            let mut u = p.u_star[j];
            for (kj, dx) in row.iter().zip(&p.dx[..n]) {
                u -= kj * dx;
            }
            let v = (u / p.scale[j]) as f32;
            *a = if v.is_finite() { v.clamp(spec[j].low, spec[j].high) } else { 0.0 };
        }
    }
}

/// The episodes [`Batch::evaluate`](crate::batch::Batch::evaluate) ran: `E` per env, in the
/// order each env finished them, every array `[N × E (× metric_count)]` row-major.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Evaluation {
    /// Episodes per env, `E`.
    pub episodes: usize,
    /// Each episode's return (as the step's `episode_return` reports it).
    pub returns: Vec<f32>,
    /// Each episode's length in steps.
    pub lengths: Vec<u32>,
    /// How each ended: code `k` of [`TaskSpec::end_reason_names`].
    pub end_reasons: Vec<u8>,
    /// Each episode's metrics, [`TaskSpec::metric_names`].
    pub metrics: Vec<Real>,
    /// Env-steps stepped in all.
    pub env_steps: u64,
}

/// A closed-loop controller by kind, for callers that do not know the task's type (the
/// registry's [`DynBatch`](crate::registry::DynBatch), the Python package, the env server).
#[derive(Clone, Copy, Debug)]
pub enum Controller<'a> {
    /// The paper controller with each env's own gains.
    Baseline,
    /// The paper controller with these gains, `[N × k]` (the envs' own are restored after).
    Gains(&'a [Real]),
    /// State feedback with `K` per env, `[N × m × n]`, about the equilibrium at `speed`.
    StateFeedback {
        /// `[N × m × n]`.
        gains: &'a [Real],
        /// See [`StateFeedback::speed`].
        speed: Option<Real>,
    },
}

/// The name of state feedback among a task's controllers.
pub const STATE_FEEDBACK: &str = "state_feedback";
