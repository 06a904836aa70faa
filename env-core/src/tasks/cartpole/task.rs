//! CartPole-v1: config, env, task (see the docs page, `README.md`).

use super::lanes::{GROUP, accelerations, group_accelerations};
use crate::config::{ConfigError, KeySection, KeySpec, Reader};
use crate::math::Real;
use crate::math::sin_cos_small;
use crate::scene::{Panel, Scene, Shape, Stroke};
use crate::simd::SimdLevel;
use crate::tasks::common::{Episode, entry, time_limit_key};
use crate::tasks::{
    ActionKind, ControllerSpec, EndCode, EnvRng, GainEntry, STEP_GROUP, StepItem, Task, TaskSpec, Termination,
    Transition,
};
use rand::Rng;

type Result<T> = std::result::Result<T, ConfigError>;

/// gymnasium's constants (`gymnasium.envs.classic_control.CartPoleEnv`), fixed: the point of
/// the environment is to be exactly that one.
pub mod constants {
    use crate::math::Real;
    /// g (m/s²).
    pub const GRAVITY: Real = 9.8;
    /// Cart mass (kg).
    pub const MASS_CART: Real = 1.0;
    /// Pole mass (kg).
    pub const MASS_POLE: Real = 0.1;
    /// Cart plus pole (kg).
    pub const TOTAL_MASS: Real = MASS_POLE + MASS_CART;
    /// Half the pole's length (m).
    pub const LENGTH: Real = 0.5;
    /// Pole mass × half length (kg m).
    pub const POLEMASS_LENGTH: Real = MASS_POLE * LENGTH;
    /// The push's force (N).
    pub const FORCE_MAG: Real = 10.0;
    /// Seconds per step (explicit Euler).
    pub const TAU: Real = 0.02;
    /// The pole's angle limit (rad): 12°, as gymnasium computes it.
    pub const THETA_THRESHOLD: Real = 12.0 * 2.0 * std::f64::consts::PI / 360.0;
    /// The cart's position limit (m).
    pub const X_THRESHOLD: Real = 2.4;
    /// Half width of the uniform start (each state entry).
    pub const START: Real = 0.05;
}

use constants::*;

/// Key specs of CartPole-v1.
pub mod keys {
    use super::*;
    /// Time limit: gymnasium registers CartPole-v1 with 500 steps.
    pub const TIME_LIMIT: KeySpec = time_limit_key(10.0);
    /// All `[task]` keys.
    pub const TASK: &[&KeySpec] = &[&TIME_LIMIT];
    /// The documentation sections.
    pub const SECTIONS: [KeySection; 1] = [KeySection {
        title: "`[task]`",
        what: "Episode length (gymnasium's CartPole-v1 is 500 steps of 0.02 s; its physics is fixed).",
        keys: TASK,
    }];
}

/// The CartPole scenario: only the episode length is configurable.
#[derive(Clone, Debug)]
pub struct CartPoleConfig {
    /// Timing: the control period is gymnasium's τ.
    pub episode: Episode,
}

impl crate::registry::TaskConfig for CartPoleConfig {
    fn from_table(table: &toml::Table) -> Result<Self> {
        let r = Reader::new(table);
        let limit = r.real(&keys::TIME_LIMIT)?;
        if limit < TAU {
            return Err(ConfigError::InvalidValue {
                path: keys::TIME_LIMIT.path.into(),
                value: limit.to_string(),
                expected: format!("at least one step ({TAU} s)"),
            });
        }
        r.finish()?;
        Ok(CartPoleConfig { episode: Episode { control_period: TAU, time_limit: limit } })
    }

    fn sections() -> &'static [KeySection] {
        &keys::SECTIONS
    }
}

/// One cart and pole.
#[derive(Clone, Debug, Default)]
pub struct CartPoleEnv {
    /// x, ẋ, θ, θ̇ (gymnasium's `state`, float64).
    pub(super) state: [Real; 4],
    pub(super) steps: u64,
    /// The episode's largest |x| and |θ| so far (never NaN: set from the start's, then only
    /// raised by `f64::max`, which passes over NaN).
    pub(super) max_abs: [Real; 2],
    /// The baseline's gains on x, ẋ, θ, θ̇.
    gains: [Real; 4],
}

impl CartPoleEnv {
    /// gymnasium's `state`: x, ẋ, θ, θ̇.
    pub fn state(&self) -> [Real; 4] {
        self.state
    }

    /// Sets the state (to step from a given one, as a test against gymnasium does).
    pub fn set_state(&mut self, state: [Real; 4]) {
        self.state = state;
    }
}

/// How a CartPole-v1 episode terminates.
pub const TERMINATIONS: [Termination; 1] = [Termination {
    name: "fell",
    doc: "the cart left ±2.4 m or the pole tilted past ±12° (gymnasium's `terminated`)",
}];

/// The metric read-out.
pub const METRIC_NAMES: [&str; 3] = ["time", "max_abs_x", "max_abs_theta"];

/// The baseline's default gains on x, ẋ, θ, θ̇.
const DEFAULT_GAINS: [Real; 4] = [0.1, 0.5, 10.0, 2.0];

/// The CartPole-v1 environment family.
#[derive(Clone, Debug)]
pub struct CartPoleTask {
    config: CartPoleConfig,
    spec: TaskSpec,
    /// The lanes of the group step.
    simd: SimdLevel,
}

impl crate::registry::Environment for CartPoleTask {
    type Config = CartPoleConfig;

    fn from_config(config: CartPoleConfig) -> Self {
        CartPoleTask::new(config)
    }
}

/// gymnasium's observation bound for the unbounded entries (`np.finfo(np.float32).max`, which
/// its `Box` turns into infinity).
const F32_MAX: f32 = f32::INFINITY;

impl CartPoleTask {
    /// The task of a scenario.
    pub fn new(config: CartPoleConfig) -> Self {
        let theta2 = (THETA_THRESHOLD * 2.0) as f32;
        let x2 = (X_THRESHOLD * 2.0) as f32;
        let spec = TaskSpec {
            observation: vec![
                entry("cart_position", "m", -x2, x2, "x"),
                entry("cart_velocity", "m/s", -F32_MAX, F32_MAX, "x_dot"),
                entry("pole_angle", "rad", -theta2, theta2, "theta, from upright, positive clockwise"),
                entry("pole_angular_velocity", "rad/s", -F32_MAX, F32_MAX, "theta_dot"),
            ],
            action: vec![entry("push", "", 0.0, 1.0, "0: push the cart left, 1: push it right (10 N)")],
            action_kind: ActionKind::Discrete(2),
            state_names: ["x", "x_dot", "theta", "theta_dot"].map(String::from).to_vec(),
            param_names: ["gravity", "masscart", "masspole", "length", "force_mag", "tau"].map(String::from).to_vec(),
            metric_names: METRIC_NAMES.map(String::from).to_vec(),
            terminations: &TERMINATIONS,
            max_episode_steps: config.episode.max_steps(),
            control_period: TAU,
            controller: ControllerSpec {
                name: "linear_sign",
                doc: "push right when k_x x + k_v x_dot + k_theta theta + k_omega theta_dot > 0, else left",
                gains: ["k_x", "k_v", "k_theta", "k_omega"]
                    .into_iter()
                    .zip(DEFAULT_GAINS)
                    .zip(["1/m", "s/m", "1/rad", "s/rad"])
                    .map(|((name, default), unit)| GainEntry {
                        name,
                        unit,
                        default,
                        low: Real::NEG_INFINITY,
                        high: Real::INFINITY,
                        search: (-20.0, 20.0),
                        doc: "a weight of the switching line",
                    })
                    .collect(),
            },
            feedback: None,
        };
        CartPoleTask { config, spec, simd: SimdLevel::detect() }
    }

    /// The scenario.
    pub fn config(&self) -> &CartPoleConfig {
        &self.config
    }

    #[inline(always)]
    fn write_obs(env: &CartPoleEnv, obs: &mut [f32]) {
        // As a fixed-size row: one length check, then four conversions and stores.
        *obs.first_chunk_mut::<4>().expect("a row of four") = env.state.map(|s| s as f32);
    }

    /// A group's accelerations on the lanes `group_accelerations` has below AVX (SSE2, or one),
    /// then each env's Euler update; false, with nothing written, when some `|θ|` is beyond the
    /// sine's polynomial range.
    #[inline]
    fn accelerations_then_updates(
        &self,
        items: &mut [StepItem<'_, CartPoleEnv>; STEP_GROUP],
        out: &mut [Transition; STEP_GROUP],
    ) -> bool {
        let theta: [Real; GROUP] = std::array::from_fn(|i| items[i].env.state[2]);
        let theta_dot: [Real; GROUP] = std::array::from_fn(|i| items[i].env.state[3]);
        let push: [Real; GROUP] = std::array::from_fn(|i| force(items[i].action));
        let mut acc = [[0.0; GROUP]; 2];
        if !group_accelerations(self.simd, &push, &theta_dot, &theta, &mut acc) {
            return false;
        }
        for (i, (it, o)) in items.iter_mut().zip(out).enumerate() {
            *o = advance(it.env, acc[0][i], acc[1][i], it.obs);
        }
        true
    }
}

/// gymnasium's force: `force_mag` to the right for action 1, to the left for 0.
#[inline(always)]
fn force(action: &[f32]) -> Real {
    if action[0] == 1.0 { FORCE_MAG } else { -FORCE_MAG }
}

/// gymnasium's Euler update, the episode's bookkeeping, the observation and the end.
#[inline(always)]
fn advance(env: &mut CartPoleEnv, thetaacc: Real, xacc: Real, obs: &mut [f32]) -> Transition {
    let [x, x_dot, theta, theta_dot] = env.state;
    let x = x + TAU * x_dot;
    let x_dot = x_dot + TAU * xacc;
    let theta = theta + TAU * theta_dot;
    let theta_dot = theta_dot + TAU * thetaacc;
    env.state = [x, x_dot, theta, theta_dot];
    env.steps += 1;
    env.max_abs = [env.max_abs[0].max(x.abs()), env.max_abs[1].max(theta.abs())];
    CartPoleTask::write_obs(env, obs);
    // gymnasium's comparisons as written (a range's `contains` would differ for NaN).
    #[allow(clippy::manual_range_contains)]
    let fell = x < -X_THRESHOLD || x > X_THRESHOLD || theta < -THETA_THRESHOLD || theta > THETA_THRESHOLD;
    Transition { reward: 1.0, end: if fell { EndCode::terminated(1) } else { EndCode::RUNNING } }
}

impl Task for CartPoleTask {
    type Env = CartPoleEnv;

    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn make_env(&self) -> CartPoleEnv {
        CartPoleEnv { gains: DEFAULT_GAINS, ..Default::default() }
    }

    /// gymnasium's start: each of x, ẋ, θ, θ̇ uniform in ±0.05.
    fn reset(&self, env: &mut CartPoleEnv, rng: &mut EnvRng, obs: &mut [f32]) {
        for s in &mut env.state {
            *s = rng.random_range(-START..START);
        }
        env.steps = 0;
        env.max_abs = [env.state[0].abs(), env.state[2].abs()];
        Self::write_obs(env, obs);
    }

    /// gymnasium's step, operation for operation (explicit Euler at τ).
    fn step(&self, env: &mut CartPoleEnv, _rng: &mut EnvRng, action: &[f32], obs: &mut [f32]) -> Transition {
        let (sintheta, costheta) = sin_cos_small(env.state[2]);
        let (thetaacc, xacc) = accelerations::<Real>(force(action), env.state[3], sintheta, costheta);
        advance(env, thetaacc, xacc, obs)
    }

    /// [`step`](Task::step) on eight envs: their accelerations on SIMD lanes
    /// (`lanes::group_accelerations`), then the Euler updates one by one; the same operations on
    /// each env, bit for bit.
    fn step_group(&self, items: &mut [StepItem<'_, CartPoleEnv>; STEP_GROUP], out: &mut [Transition; STEP_GROUP]) {
        // AVX-512 CPUs have AVX: the whole step on four lanes beats the accelerations alone on
        // eight (the update and the rows' moves are most of a group's cost). Below AVX, the
        // accelerations on lanes and the updates env by env.
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the level, detected (or capped) from this CPU, has AVX.
        let stepped = matches!(self.simd, SimdLevel::Avx | SimdLevel::Avx512)
            && unsafe { super::lanes::step_group_avx(items, out) };
        #[cfg(not(target_arch = "x86_64"))]
        let stepped = false;
        if stepped || self.accelerations_then_updates(items, out) {
            return;
        }
        for (it, o) in items.iter_mut().zip(out) {
            *o = self.step(it.env, it.rng, it.action, it.obs);
        }
    }

    fn state(&self, env: &CartPoleEnv, out: &mut [Real]) {
        out.copy_from_slice(&env.state);
    }

    fn params(&self, _env: &CartPoleEnv, out: &mut [Real]) {
        out.copy_from_slice(&[GRAVITY, MASS_CART, MASS_POLE, LENGTH, FORCE_MAG, TAU]);
    }

    fn metrics(&self, env: &CartPoleEnv, out: &mut [Real]) {
        out.copy_from_slice(&[env.steps as Real * TAU, env.max_abs[0], env.max_abs[1]]);
    }

    /// A switching line on the state: push right when `k · (x, ẋ, θ, θ̇) > 0`.
    fn baseline_action(&self, env: &CartPoleEnv, action: &mut [f32]) {
        let s: Real = env.gains.iter().zip(env.state).map(|(k, v)| k * v).sum();
        action[0] = if s > 0.0 { 1.0 } else { 0.0 };
    }

    fn gains(&self, env: &CartPoleEnv, out: &mut [Real]) {
        out.copy_from_slice(&env.gains);
    }

    fn set_gains(&self, env: &mut CartPoleEnv, gains: &[Real]) {
        env.gains.copy_from_slice(gains);
    }

    /// The track, the cart and the pole.
    fn scene(&self, env: &CartPoleEnv) -> Scene {
        let [x, _, theta, _] = env.state;
        let mut panel = Panel::new([0.0, 0.6], 6.0);
        let (w, h) = (0.5, 0.3);
        let top = [x, h];
        let tip = [x + 2.0 * LENGTH * theta.sin(), h + 2.0 * LENGTH * theta.cos()];
        panel.shapes = vec![
            Shape::Polyline {
                points: vec![[-X_THRESHOLD, 0.0], [X_THRESHOLD, 0.0]],
                closed: false,
                stroke: Stroke::new([90, 90, 90], 0.01, 1.0),
            },
            Shape::Polygon {
                points: vec![[x - w / 2.0, 0.0], [x + w / 2.0, 0.0], [x + w / 2.0, h], [x - w / 2.0, h]],
                fill: Some([60, 60, 60]),
                stroke: None,
            },
            Shape::Polyline { points: vec![top, tip], closed: false, stroke: Stroke::new([202, 152, 101], 0.06, 3.0) },
        ];
        Scene { panels: vec![panel] }
    }
}
