//! The interface every environment implements, and what it declares about itself.

use crate::math::Real;
use crate::scene::Scene;
use crate::tasks::controllers::{ControllerSpec, FeedbackPoint, FeedbackSpec};
use crate::tasks::linear::{LinearModel, OperatingPoint};
use rand_chacha::ChaCha8Rng;

/// The random stream of one env: ChaCha8 keyed by the batch seed, on the env's own stream
/// number, so that env `i` of a batch seeded `s` draws the same numbers whatever the thread
/// count or backend (a counter-based generator: no state is shared between envs).
pub type EnvRng = ChaCha8Rng;

/// One way an episode of a task ends by termination (gymnasium's `terminated`: the MDP reached
/// a terminal state), as the task declares it in [`TaskSpec::terminations`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Termination {
    /// A short lowercase name, reported as `info["episode"]["end_reason"]` (`"line_lost"`).
    pub name: &'static str,
    /// What it means, for the docs.
    pub doc: &'static str,
}

/// The end reason name of a step during which no episode ended.
pub const RUNNING_NAME: &str = "running";
/// The end reason name of a truncation by the time limit (the batch's, for every task).
pub const TIME_LIMIT_NAME: &str = "time_limit";

/// How one step of one env ended: [`EndCode::RUNNING`], or termination `k` (1-based) of the
/// task's [`TaskSpec::terminations`]. The batch reports the code in its `end_reason` buffer,
/// with [`TaskSpec::time_limit_code`] for a truncation by the time limit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct EndCode(pub u8);

impl EndCode {
    /// The episode goes on.
    pub const RUNNING: EndCode = EndCode(0);

    /// Termination `k` (1-based) of the task's table.
    pub const fn terminated(k: u8) -> EndCode {
        EndCode(k)
    }

    /// Whether the step terminated the episode.
    pub fn is_termination(self) -> bool {
        self.0 != 0
    }
}

/// What one step of one env produced besides the observation (written in place).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transition {
    /// The reward of the step.
    pub reward: f32,
    /// [`EndCode::RUNNING`] or the termination.
    pub end: EndCode,
}

/// One entry of a vector space (observation or action): its name, unit and bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct SpaceEntry {
    /// Name, e.g. `ruler0_signal`.
    pub name: String,
    /// SI unit, or `""` for dimensionless entries.
    pub unit: &'static str,
    /// Lower bound (may be −∞).
    pub low: f32,
    /// Upper bound (may be +∞).
    pub high: f32,
    /// One-line description.
    pub doc: String,
}

/// How a task's actions are given.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ActionKind {
    /// A vector of reals, each inside its entry's bounds (gymnasium's `Box`).
    #[default]
    Continuous,
    /// One integer in `0..n` (gymnasium's `Discrete(n)`): the action's only entry, with bounds
    /// `0` and `n − 1`, given as an `f32` holding the integer (exact below 2^24).
    Discrete(u32),
}

/// What a task declares about itself: spaces, read-outs, episode ends and length.
#[derive(Clone, Debug, PartialEq)]
pub struct TaskSpec {
    /// The observation entries, in order.
    pub observation: Vec<SpaceEntry>,
    /// The action entries, in order.
    pub action: Vec<SpaceEntry>,
    /// Whether the actions are continuous or one discrete choice.
    pub action_kind: ActionKind,
    /// Names of the physical state read-out (SI units).
    pub state_names: Vec<String>,
    /// Names of the per-env parameter read-out.
    pub param_names: Vec<String>,
    /// Names of the per-episode metrics (e.g. distance, mean deviation).
    pub metric_names: Vec<String>,
    /// The ways an episode terminates, code `k` for entry `k − 1` (at most 250).
    pub terminations: &'static [Termination],
    /// Steps after which an episode is truncated.
    pub max_episode_steps: u64,
    /// Simulated time per step (s).
    pub control_period: Real,
    /// The paper controller [`Task::baseline_action`] runs, with its gains
    /// ([`crate::tasks::controllers`]).
    pub controller: ControllerSpec,
    /// The state feedback's coordinates, where the task has one ([`Task::feedback_error`]).
    pub feedback: Option<FeedbackSpec>,
}

impl TaskSpec {
    /// Observation length.
    pub fn obs_dim(&self) -> usize {
        self.observation.len()
    }
    /// Action length.
    pub fn action_dim(&self) -> usize {
        self.action.len()
    }

    /// The code of a truncation by the time limit: the one after the last termination.
    pub fn time_limit_code(&self) -> u8 {
        self.terminations.len() as u8 + 1
    }

    /// The end reason names by code: `running`, the terminations, `time_limit`.
    pub fn end_reason_names(&self) -> Vec<&'static str> {
        let mut v = vec![RUNNING_NAME];
        v.extend(self.terminations.iter().map(|t| t.name));
        v.push(TIME_LIMIT_NAME);
        v
    }

    /// The end reasons by code with their kind (`"termination"`, `"truncation"`, or `""` for
    /// `running`) and meaning.
    pub fn end_reasons(&self) -> Vec<(&'static str, &'static str, &'static str)> {
        let mut v = vec![(RUNNING_NAME, "", "the episode goes on")];
        v.extend(self.terminations.iter().map(|t| (t.name, "termination", t.doc)));
        v.push((TIME_LIMIT_NAME, "truncation", "the time limit (`task.time_limit`) elapsed"));
        v
    }
}

/// How many envs the batch hands to [`Task::step_group`] at once.
pub const STEP_GROUP: usize = 8;

/// One env's part of a grouped step ([`Task::step_group`]): what [`Task::step`] takes.
pub struct StepItem<'a, E> {
    /// The env.
    pub env: &'a mut E,
    /// Its random stream.
    pub rng: &'a mut EnvRng,
    /// Its action (already checked against the action bounds).
    pub action: &'a [f32],
    /// Its observation row, written by the step.
    pub obs: &'a mut [f32],
}

/// An environment family: its config, its spaces, `reset` and `step` of one env.
///
/// The batch machinery (parallel stepping, seeding, autoreset, time limits, episode returns)
/// lives once in [`crate::batch::Batch`]; a task only says what one env does. Implementations
/// must be deterministic functions of the env state, the action and the draws from the env's
/// [`EnvRng`], and must not allocate in `step`.
pub trait Task: Send + Sync {
    /// The state of one env: robot, sensors, episode bookkeeping.
    type Env: Send + Sync + Clone;

    /// Spaces, read-out names and episode length.
    fn spec(&self) -> &TaskSpec;

    /// A fresh env, before its first reset.
    fn make_env(&self) -> Self::Env;

    /// About how many bytes one env owns on the heap beyond `size_of::<Self::Env>()` (its own
    /// integrator, extra sensors, a course of its own...), after a reset: the batch checks
    /// that N envs fit in memory before allocating them.
    fn env_heap_bytes(&self) -> usize {
        0
    }

    /// Starts a new episode: draws the per-env parameters and the starting state from `rng`
    /// and writes the first observation.
    fn reset(&self, env: &mut Self::Env, rng: &mut EnvRng, obs: &mut [f32]);

    /// Applies `action` (already checked against the action bounds) for one control period and
    /// writes the next observation.
    fn step(&self, env: &mut Self::Env, rng: &mut EnvRng, action: &[f32], obs: &mut [f32]) -> Transition;

    /// Steps [`STEP_GROUP`] envs at once, `out[k]` for `items[k]`: exactly what [`step`]
    /// on each would do (envs are independent, so their order does not matter). The default
    /// calls `step` on each; a task overrides it to advance the robots' physics together,
    /// one robot per SIMD lane (LineFollow does, with
    /// [`DriveStepper::step_group`](crate::models::DriveStepper::step_group)). The batch
    /// steps full groups of consecutive running envs this way and the rest with `step`.
    ///
    /// [`step`]: Task::step
    #[inline]
    fn step_group(&self, items: &mut [StepItem<'_, Self::Env>; STEP_GROUP], out: &mut [Transition; STEP_GROUP]) {
        for (it, o) in items.iter_mut().zip(out) {
            *o = self.step(it.env, it.rng, it.action, it.obs);
        }
    }

    /// Writes the physical state, in the order of [`TaskSpec::state_names`].
    fn state(&self, env: &Self::Env, out: &mut [Real]);

    /// Writes the parameters in use, in the order of [`TaskSpec::param_names`].
    fn params(&self, env: &Self::Env, out: &mut [Real]);

    /// Writes the running episode's metrics, in the order of [`TaskSpec::metric_names`].
    fn metrics(&self, env: &Self::Env, out: &mut [Real]);

    /// Writes the action the paper's baseline controller for this task would take now, from
    /// what the robot's own sensors measured at the last step (a policy, not an oracle), with
    /// the env's own gains ([`Task::set_gains`]).
    fn baseline_action(&self, env: &Self::Env, action: &mut [f32]);

    /// Writes the env's paper-controller gains, in the order of [`TaskSpec::controller`].
    fn gains(&self, env: &Self::Env, out: &mut [Real]);

    /// Sets the env's paper-controller gains (already checked against
    /// [`TaskSpec::controller`]'s ranges). They stay across resets.
    fn set_gains(&self, env: &mut Self::Env, gains: &[Real]);

    /// Writes `x − x*`, `u*` and the input scale of the state feedback ([`TaskSpec::feedback`])
    /// for the env now, `x*` on the equilibrium at `speed` (`None`: the task's own choice, as
    /// its docs say). Not called for a task without [`TaskSpec::feedback`].
    fn feedback_error(&self, _env: &Self::Env, _speed: Option<Real>, _out: &mut FeedbackPoint) {}

    /// What to draw of the env now, in world units (not on the per-step path: it may allocate).
    fn scene(&self, env: &Self::Env) -> Scene;

    /// The named equilibria [`linear_model`](Task::linear_model) accepts besides `"current"`.
    fn equilibria(&self) -> &'static [&'static str] {
        &[]
    }

    /// A linear model of `env`'s own dynamics about `about` (see [`crate::tasks::linear`]), or
    /// why there is none.
    fn linear_model(&self, _env: &Self::Env, _about: &OperatingPoint) -> Result<LinearModel, String> {
        Err("this environment has no linear model".into())
    }

    /// The open-loop actions of program (contour) motion of §3 from `env`'s state now: the
    /// tracked point moves along the env's path at `speed` (m/s) and the actions realize it by
    /// the inverted model, one row of the action's width per control period for `steps`
    /// periods into `out`; or why there are none (not on the per-step path: it allocates).
    fn program_actions(&self, _env: &Self::Env, _speed: Real, _steps: usize, _out: &mut [f32]) -> Result<(), String> {
        Err("this environment has no program motion".into())
    }
}
