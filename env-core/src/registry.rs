//! The environments by id: one table, [`ENVS`], from which everything that names an
//! environment is derived — building a batch of any of them ([`AnyBatch::build`]),
//! [`env_ids`], the config reference ([`config_reference`], `configs/README.md`), the env
//! server's sessions and the Python package's spaces and gymnasium registrations.
//!
//! The table itself is in `env-core/src/tasks/mod.rs`, beside the environments' module
//! declarations: registering an environment is its `mod` line there and one entry of the
//! `registry!` table below it — its id, its task type and config type, a one-line summary,
//! its docs page and its shipped scenarios. The task type implements [`Task`] and
//! [`Environment`]; its config implements [`TaskConfig`]. Nothing else in the workspace names
//! an environment.

use crate::batch::{AutoresetMode, Batch, BatchError, ChunkEpisodes, SpinPool, StepBuffers};
use crate::config::{ConfigError, KeySection};
use crate::math::Real;
use crate::scene::Scene;
use crate::tasks::controllers::{Baseline, Controller, StateFeedback};
use crate::tasks::{Evaluation, LinearModel, OperatingPoint, Task, TaskSpec};
use std::sync::Arc;

/// A scenario config of an environment: read from a TOML table, documented by its key
/// sections.
pub trait TaskConfig: Sized {
    /// Reads a scenario from a TOML table (already merged with overrides), every key checked:
    /// unknown keys and bad values are refused with their dotted path.
    fn from_table(table: &toml::Table) -> Result<Self, ConfigError>;

    /// The documented key sections, in reference order (every key the reader accepts).
    fn sections() -> &'static [KeySection];
}

/// A task the registry can build: its config type and how a config makes the task.
pub trait Environment: Task + Sized + 'static {
    /// Its scenario config.
    type Config: TaskConfig;

    /// The task for a scenario.
    fn from_config(config: Self::Config) -> Self;
}

/// How an entry builds its batch.
type BuildFn = fn(&'static EnvEntry, &toml::Table, usize, u64, AutoresetMode, Threads) -> Result<AnyBatch, BuildError>;

/// One registered environment (an entry of [`ENVS`]).
pub struct EnvEntry {
    /// The id, e.g. `LineFollow-v0` (gymnasium registers it as `wheelgym/<id>`).
    pub id: &'static str,
    /// One line on what it is.
    pub summary: &'static str,
    /// Its gymnasium-style docs page, relative to the repository root.
    pub docs: &'static str,
    /// Its shipped scenarios, file names in `configs/`; the first is the default (the key
    /// specs' defaults, which a test checks).
    pub configs: &'static [&'static str],
    /// A test-only environment (compiled with the `test-envs` feature): left out of the user
    /// docs, covered by every test.
    pub test_only: bool,
    pub(crate) build: BuildFn,
    pub(crate) sections: fn() -> &'static [KeySection],
    pub(crate) validate: fn(&toml::Table) -> Result<(), ConfigError>,
}

impl EnvEntry {
    /// A batch of `num_envs` envs from a config table (keys not given take their defaults).
    pub fn build(
        &'static self,
        table: &toml::Table,
        num_envs: usize,
        seed: u64,
        mode: AutoresetMode,
        threads: Threads,
    ) -> Result<AnyBatch, BuildError> {
        (self.build)(self, table, num_envs, seed, mode, threads)
    }

    /// The documented key sections of its config.
    pub fn sections(&self) -> &'static [KeySection] {
        (self.sections)()
    }

    /// Checks a config table as building would, without building anything.
    pub fn validate(&self, table: &toml::Table) -> Result<(), ConfigError> {
        (self.validate)(table)
    }
}

impl std::fmt::Debug for EnvEntry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EnvEntry").field("id", &self.id).field("configs", &self.configs).finish_non_exhaustive()
    }
}

/// Ids of the environment families announced but not in this build yet (for a clearer error).
pub const PLANNED_IDS: [&str; 0] = [];

/// Why a batch could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum BuildError {
    /// The id is not registered.
    #[error("{0}")]
    UnknownId(String),
    /// The config was refused (the message names the dotted key).
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The batch itself was refused (number of envs or threads, memory).
    #[error(transparent)]
    Batch(#[from] BatchError),
}

/// The ids of the environments of this build, in table order.
pub fn env_ids() -> impl Iterator<Item = &'static str> {
    ENVS.iter().map(|e| e.id)
}

/// The entry of `id`, or the error naming the ids there are.
pub fn lookup(id: &str) -> Result<&'static EnvEntry, BuildError> {
    ENVS.iter().find(|e| e.id == id).ok_or_else(|| {
        let available: Vec<&str> = env_ids().collect();
        BuildError::UnknownId(if PLANNED_IDS.contains(&id) {
            format!("environment `{id}` is not in this version of wheelgym yet; available: {}", available.join(", "))
        } else {
            format!("unknown environment id `{id}`; available: {}", available.join(", "))
        })
    })
}

/// The general part of every config reference: the file format, distributions, overrides.
const CONFIG_INTRO: &str = "A scenario file sets any of these keys; absent keys take their defaults, unknown keys \
and bad values are refused with their dotted path. Keys marked randomizable take either a number or a \
distribution drawn per env at every reset:\n\n\
```toml\n\
platform_mass = 7.0                       # fixed\n\
platform_mass = { uniform = [6.5, 7.5] }  # uniform on [low, high]\n\
inductance = { log_uniform = [2e-4, 2e-3] }\n\
half_track = { normal = [0.17, 0.005] }   # mean, std; truncated to the key's range\n\
gear_ratio = { choice = [12.0, 19.0] }\n\
```\n\n\
Overrides use the same dotted paths: `robot.platform_mass=9.0`, `ruler[0].distance=0.2`.\n";

/// The Markdown reference of every config key of an environment.
pub fn config_reference(env_id: &str) -> Result<String, BuildError> {
    let e = lookup(env_id)?;
    Ok(format!("# {} configuration keys\n\n{CONFIG_INTRO}{}", e.id, crate::config::sections_markdown(e.sections(), 2)))
}

/// `configs/README.md`: the shipped scenarios and the reference of every key of every
/// (user-facing) environment, generated from the table (a test keeps the file in step).
pub fn configs_readme() -> String {
    let public: Vec<&EnvEntry> = ENVS.iter().filter(|e| !e.test_only).collect();
    let mut out = String::from(
        "# Scenario files and their keys\n\n\
         Generated from the registry (`env-core/src/registry.rs`) and the key specs of each environment (run\n\
         `UPDATE_CONFIG_DOCS=1 cargo test -p wheelgym-tests config_reference` after changing them).\n\n\
         | file | environment |\n|---|---|\n",
    );
    for e in &public {
        for (k, c) in e.configs.iter().enumerate() {
            let default = if k == 0 { " (its default)" } else { "" };
            out.push_str(&format!("| `{c}` | `{}`{default} |\n", e.id));
        }
    }
    out.push_str(&format!("\n{CONFIG_INTRO}"));
    for e in &public {
        out.push_str(&format!("\n# {}\n\n{}\n", e.id, e.summary));
        out.push_str(&crate::config::sections_markdown(e.sections(), 2));
    }
    out
}

/// Where a batch's threads come from.
pub enum Threads {
    /// A pool of the batch's own with this many threads (`None`: one per core).
    Own(Option<usize>),
    /// A pool shared with other batches (the env server's).
    Shared(Arc<SpinPool>),
}

/// A batch of some registered environment, used without knowing which (the Python package
/// and the env server hold these). Every method is [`Batch`]'s of the same name.
pub trait DynBatch: Send + Sync {
    /// The environment id.
    fn env_id(&self) -> &'static str;
    /// The task's spaces and names.
    fn spec(&self) -> &TaskSpec;
    /// Number of envs.
    fn num_envs(&self) -> usize;
    /// About how many heap bytes the batch holds: its envs with their output buffers
    /// ([`Batch::bytes_per_env`] each).
    fn memory_bytes(&self) -> u64;
    /// Threads stepping the batch.
    fn num_threads(&self) -> usize;
    /// The autoreset mode.
    fn autoreset_mode(&self) -> AutoresetMode;
    /// See [`Batch::rebuild_thread_pool`].
    fn rebuild_thread_pool(&mut self) -> Result<(), BatchError>;
    /// See [`Batch::reset`].
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError>;
    /// See [`Batch::reset_masked`].
    fn reset_masked(&mut self, mask: &[bool], seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError>;
    /// See [`Batch::reset_subset`].
    fn reset_subset(&mut self, ids: &[u32], seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError>;
    /// See [`Batch::step`].
    fn step(&mut self, actions: &[f32], out: StepBuffers<'_>) -> Result<(), BatchError>;
    /// See [`Batch::step_observed`].
    fn step_observed(
        &mut self,
        actions: &[f32],
        out: StepBuffers<'_>,
        observe: &(dyn Fn(ChunkEpisodes<'_>) + Sync),
    ) -> Result<(), BatchError>;
    /// See [`Batch::step_choices`].
    fn step_choices(&mut self, choices: &[i64], out: StepBuffers<'_>) -> Result<(), BatchError>;
    /// See [`Batch::step_choices_observed`].
    fn step_choices_observed(
        &mut self,
        choices: &[i64],
        out: StepBuffers<'_>,
        observe: &(dyn Fn(ChunkEpisodes<'_>) + Sync),
    ) -> Result<(), BatchError>;
    /// See [`Batch::step_subset`].
    fn step_subset(&mut self, ids: &[u32], actions: &[f32], out: StepBuffers<'_>) -> Result<(), BatchError>;
    /// See [`Batch::baseline_actions`].
    fn baseline_actions(&self, out: &mut [f32]) -> Result<(), BatchError>;
    /// See [`Batch::state`].
    fn state(&self, out: &mut [Real]) -> Result<(), BatchError>;
    /// See [`Batch::params`].
    fn params(&self, out: &mut [Real]) -> Result<(), BatchError>;
    /// See [`Batch::metrics`].
    fn metrics(&self, out: &mut [Real]) -> Result<(), BatchError>;
    /// What to draw of env `index` ([`Task::scene`]); `None` when out of range.
    fn scene(&self, index: usize) -> Option<Scene>;
    /// Every env's linear model about `about` (`"current"` or a named equilibrium, at `speed`)
    /// ([`Task::linear_model`]).
    fn linearize(&self, about: &str, speed: Option<Real>) -> Result<Vec<LinearModel>, String>;
    /// The named equilibria of [`DynBatch::linearize`] besides `"current"`.
    fn equilibria(&self) -> &'static [&'static str];
    /// Env `index`'s linear model (as [`DynBatch::linearize`]); an index out of range is an
    /// error.
    fn linearize_env(&self, index: usize, about: &str, speed: Option<Real>) -> Result<LinearModel, String>;
    /// Env `index`'s open-loop program-motion actions from its state now
    /// ([`Task::program_actions`]), `[steps × A]` into `out`; an index out of range is an error.
    fn program_actions(&self, index: usize, speed: Real, steps: usize, out: &mut [f32]) -> Result<(), String>;
    /// See [`Batch::gains`].
    fn gains(&self, out: &mut [Real]) -> Result<(), BatchError>;
    /// See [`Batch::set_gains`].
    fn set_gains(&mut self, gains: &[Real]) -> Result<(), BatchError>;
    /// Every env's action under `controller` now ([`Batch::policy_actions`]); the paper
    /// controller runs with the envs' own gains, so [`Controller::Gains`] is refused (set them
    /// with [`DynBatch::set_gains`]).
    fn controller_actions(&self, controller: &Controller<'_>, out: &mut [f32]) -> Result<(), BatchError>;
    /// Whole closed-loop episodes under `controller` ([`Batch::evaluate`],
    /// [`Batch::evaluate_gains`]).
    fn evaluate(
        &mut self,
        controller: &Controller<'_>,
        episodes: usize,
        seed: u64,
        scenarios: Option<usize>,
    ) -> Result<Evaluation, BatchError>;
}

/// A typed batch with its entry.
struct Registered<T: Task> {
    id: &'static str,
    batch: Batch<T>,
}

impl<T: Environment> DynBatch for Registered<T> {
    fn env_id(&self) -> &'static str {
        self.id
    }
    fn spec(&self) -> &TaskSpec {
        self.batch.spec()
    }
    fn num_envs(&self) -> usize {
        self.batch.num_envs()
    }
    fn memory_bytes(&self) -> u64 {
        Batch::<T>::bytes_per_env(self.batch.task()) * self.batch.num_envs() as u64
    }
    fn num_threads(&self) -> usize {
        self.batch.num_threads()
    }
    fn autoreset_mode(&self) -> AutoresetMode {
        self.batch.autoreset_mode()
    }
    fn rebuild_thread_pool(&mut self) -> Result<(), BatchError> {
        self.batch.rebuild_thread_pool()
    }
    fn reset(&mut self, seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError> {
        self.batch.reset(seed, obs)
    }
    fn reset_masked(&mut self, mask: &[bool], seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError> {
        self.batch.reset_masked(mask, seed, obs)
    }
    fn reset_subset(&mut self, ids: &[u32], seed: Option<u64>, obs: &mut [f32]) -> Result<(), BatchError> {
        self.batch.reset_subset(ids, seed, obs)
    }
    fn step(&mut self, actions: &[f32], out: StepBuffers<'_>) -> Result<(), BatchError> {
        self.batch.step(actions, out)
    }
    fn step_observed(
        &mut self,
        actions: &[f32],
        out: StepBuffers<'_>,
        observe: &(dyn Fn(ChunkEpisodes<'_>) + Sync),
    ) -> Result<(), BatchError> {
        self.batch.step_observed(actions, out, observe)
    }
    fn step_choices(&mut self, choices: &[i64], out: StepBuffers<'_>) -> Result<(), BatchError> {
        self.batch.step_choices(choices, out)
    }
    fn step_choices_observed(
        &mut self,
        choices: &[i64],
        out: StepBuffers<'_>,
        observe: &(dyn Fn(ChunkEpisodes<'_>) + Sync),
    ) -> Result<(), BatchError> {
        self.batch.step_choices_observed(choices, out, observe)
    }
    fn step_subset(&mut self, ids: &[u32], actions: &[f32], out: StepBuffers<'_>) -> Result<(), BatchError> {
        self.batch.step_subset(ids, actions, out)
    }
    fn baseline_actions(&self, out: &mut [f32]) -> Result<(), BatchError> {
        self.batch.baseline_actions(out)
    }
    fn state(&self, out: &mut [Real]) -> Result<(), BatchError> {
        self.batch.state(out)
    }
    fn params(&self, out: &mut [Real]) -> Result<(), BatchError> {
        self.batch.params(out)
    }
    fn metrics(&self, out: &mut [Real]) -> Result<(), BatchError> {
        self.batch.metrics(out)
    }
    fn scene(&self, index: usize) -> Option<Scene> {
        (index < self.batch.num_envs()).then(|| self.batch.task().scene(self.batch.env(index)))
    }
    fn linearize(&self, about: &str, speed: Option<Real>) -> Result<Vec<LinearModel>, String> {
        let task = self.batch.task();
        let op = OperatingPoint::parse(about, speed, task.equilibria())?;
        (0..self.batch.num_envs()).map(|i| task.linear_model(self.batch.env(i), &op)).collect()
    }
    fn equilibria(&self) -> &'static [&'static str] {
        self.batch.task().equilibria()
    }
    fn linearize_env(&self, index: usize, about: &str, speed: Option<Real>) -> Result<LinearModel, String> {
        let n = self.batch.num_envs();
        if index >= n {
            return Err(format!("env index {index} out of range for {n} envs"));
        }
        let task = self.batch.task();
        let op = OperatingPoint::parse(about, speed, task.equilibria())?;
        task.linear_model(self.batch.env(index), &op)
    }
    fn program_actions(&self, index: usize, speed: Real, steps: usize, out: &mut [f32]) -> Result<(), String> {
        let n = self.batch.num_envs();
        if index >= n {
            return Err(format!("env index {index} out of range for {n} envs"));
        }
        self.batch.task().program_actions(self.batch.env(index), speed, steps, out)
    }
    fn gains(&self, out: &mut [Real]) -> Result<(), BatchError> {
        self.batch.gains(out)
    }
    fn set_gains(&mut self, gains: &[Real]) -> Result<(), BatchError> {
        self.batch.set_gains(gains)
    }
    fn controller_actions(&self, controller: &Controller<'_>, out: &mut [f32]) -> Result<(), BatchError> {
        match *controller {
            Controller::Baseline => self.batch.policy_actions(&Baseline, out),
            Controller::Gains(_) => Err(BatchError::Controller(
                "controller actions: the paper controller acts with the envs' own gains; set them with set_gains"
                    .into(),
            )),
            Controller::StateFeedback { gains, speed } => {
                let f = StateFeedback::new(self.batch.spec(), self.batch.num_envs(), gains, speed)
                    .map_err(BatchError::Controller)?;
                self.batch.policy_actions(&f, out)
            }
        }
    }
    fn evaluate(
        &mut self,
        controller: &Controller<'_>,
        episodes: usize,
        seed: u64,
        scenarios: Option<usize>,
    ) -> Result<Evaluation, BatchError> {
        match *controller {
            Controller::Baseline => self.batch.evaluate(&Baseline, episodes, seed, scenarios),
            Controller::Gains(gains) => self.batch.evaluate_gains(gains, episodes, seed, scenarios),
            Controller::StateFeedback { gains, speed } => {
                let f = StateFeedback::new(self.batch.spec(), self.batch.num_envs(), gains, speed)
                    .map_err(BatchError::Controller)?;
                self.batch.evaluate(&f, episodes, seed, scenarios)
            }
        }
    }
}

/// A batch of any registered environment: a [`DynBatch`] (call its methods through this).
pub struct AnyBatch(Box<dyn DynBatch>);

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
        lookup(env_id)?.build(table, num_envs, seed, mode, threads)
    }
}

impl std::ops::Deref for AnyBatch {
    type Target = dyn DynBatch;
    fn deref(&self) -> &Self::Target {
        &*self.0
    }
}

impl std::ops::DerefMut for AnyBatch {
    fn deref_mut(&mut self) -> &mut Self::Target {
        &mut *self.0
    }
}

#[doc(hidden)]
pub fn build<T: Environment>(
    entry: &'static EnvEntry,
    table: &toml::Table,
    num_envs: usize,
    seed: u64,
    mode: AutoresetMode,
    threads: Threads,
) -> Result<AnyBatch, BuildError> {
    let task = T::from_config(T::Config::from_table(table)?);
    let batch = match threads {
        Threads::Own(t) => Batch::new(task, num_envs, seed, mode, t)?,
        Threads::Shared(pool) => Batch::with_pool(task, num_envs, seed, mode, pool)?,
    };
    Ok(AnyBatch(Box::new(Registered { id: entry.id, batch })))
}

#[doc(hidden)]
pub fn validate<C: TaskConfig>(table: &toml::Table) -> Result<(), ConfigError> {
    C::from_table(table).map(|_| ())
}

/// Something done for every registered environment with its task type (the test suites run
/// their properties over every environment this way): see [`visit_all`].
pub trait TaskVisitor {
    /// Called once per registered environment, in table order.
    fn visit<T: Environment>(&mut self, entry: &'static EnvEntry);
}

/// `registry! { "Id-v0" => TaskType, ConfigType { summary: .., docs: .., configs: &[..], test_only: .. } ... }`:
/// the table [`ENVS`] and [`visit_all`] from one list of entries (invoked once, in
/// `tasks/mod.rs`, beside the environments' module declarations).
macro_rules! registry {
    ($($(#[$attr:meta])* $id:literal => $task:ty, $config:ty { $($field:ident: $value:expr),* $(,)? })*) => {
        /// Every environment of this build, in order.
        pub static ENVS: &[$crate::registry::EnvEntry] = &[$(
            $(#[$attr])*
            $crate::registry::EnvEntry {
                id: $id,
                $($field: $value,)*
                build: $crate::registry::build::<$task>,
                sections: <$config as $crate::registry::TaskConfig>::sections,
                validate: $crate::registry::validate::<$config>,
            },
        )*];

        /// Calls `visitor` with every registered environment's task type and entry.
        pub fn visit_all<V: $crate::registry::TaskVisitor>(visitor: &mut V) {
            let mut entries = ENVS.iter();
            $(
                $(#[$attr])*
                {
                    let entry = entries.next().expect("one entry per task");
                    debug_assert_eq!(entry.id, $id);
                    // The config type of the entry is the task's.
                    let _: fn($config) -> $task = <$task as $crate::registry::Environment>::from_config;
                    visitor.visit::<$task>(entry);
                }
            )*
        }
    };
}
pub(crate) use registry;

pub use crate::tasks::{ENVS, visit_all};
