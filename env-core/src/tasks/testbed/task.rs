//! Testbed-v0: config, env, task (see the module docs).

use crate::config::{ConfigError, KeySection, KeySpec, RandomizedParam, Range, Reader, physical_key};
use crate::math::Real;
use crate::scene::{Panel, Scene, Shape, Stroke};
use crate::tasks::common::{Episode, control_period_key, entry, time_limit_key};
use crate::tasks::{EndCode, EnvRng, Task, TaskSpec, Termination, Transition};
use rand::Rng;
use rand_distr::StandardNormal;

type Result<T> = std::result::Result<T, ConfigError>;

/// Key specs of Testbed-v0.
pub mod keys {
    use super::*;

    physical_key!(MASS, "robot.mass", 1.0, Range::positive(), "kg", "", "Mass of the puck.");
    physical_key!(DAMPING, "robot.damping", 0.5, Range::positive(), "N s/m", "", "Viscous drag on the puck.");
    physical_key!(INERTIA, "robot.inertia", 0.01, Range::positive(), "kg m^2", "", "Inertia about the vertical.");
    physical_key!(
        SPIN_DAMPING,
        "robot.spin_damping",
        0.02,
        Range::positive(),
        "N m s",
        "",
        "Viscous drag on the spin."
    );
    /// Thruster force scale.
    pub const MAX_FORCE: KeySpec =
        KeySpec::real("robot.max_force", 2.0, Range::positive()).unit("N").doc("Force of a thrust action of 1.");
    /// Torque scale.
    pub const MAX_TORQUE: KeySpec =
        KeySpec::real("robot.max_torque", 0.1, Range::positive()).unit("N m").doc("Torque of a torque action of 1.");
    /// All `[robot]` keys.
    pub const ROBOT: &[&KeySpec] = &[&MASS, &DAMPING, &INERTIA, &SPIN_DAMPING, &MAX_FORCE, &MAX_TORQUE];

    /// Table radius.
    pub const RADIUS: KeySpec =
        KeySpec::real("arena.radius", 1.0, Range::positive()).unit("m").doc("Radius R of the table.");
    /// Target tolerance.
    pub const TOLERANCE: KeySpec = KeySpec::real("arena.tolerance", 0.05, Range::positive())
        .unit("m")
        .doc("The target is reached within this distance.");
    /// All `[arena]` keys.
    pub const ARENA: &[&KeySpec] = &[&RADIUS, &TOLERANCE];

    physical_key!(NOISE, "sensor.noise_std", 0.01, Range::non_negative(), "m/s", "", "Noise of the velocity sensor.");
    /// Velocity sensor range.
    pub const MAX_SPEED: KeySpec = KeySpec::real("sensor.max_speed", 3.0, Range::positive())
        .unit("m/s")
        .doc("Range of the velocity sensor: readings are clipped to plus or minus this.");
    /// All `[sensor]` keys.
    pub const SENSOR: &[&KeySpec] = &[&NOISE, &MAX_SPEED];

    /// Control period.
    pub const CONTROL_PERIOD: KeySpec = control_period_key(0.05);
    /// Time limit.
    pub const TIME_LIMIT: KeySpec = time_limit_key(5.0);
    /// All `[task]` keys.
    pub const TASK: &[&KeySpec] = &[&CONTROL_PERIOD, &TIME_LIMIT];

    /// The documentation sections.
    pub const SECTIONS: [KeySection; 4] = [
        KeySection { title: "`[robot]`", what: "The puck.", keys: ROBOT },
        KeySection { title: "`[arena]`", what: "The table and the target.", keys: ARENA },
        KeySection { title: "`[sensor]`", what: "The velocity sensor.", keys: SENSOR },
        KeySection { title: "`[task]`", what: "Episode timing.", keys: TASK },
    ];
}

use keys::*;

/// The Testbed scenario.
#[derive(Clone, Debug)]
pub struct TestbedConfig {
    /// Mass, damping, inertia, spin damping, each fixed or drawn per env.
    pub body: [RandomizedParam; 4],
    /// Force and torque scales (N, N m).
    pub max_force: Real,
    /// See `max_force`.
    pub max_torque: Real,
    /// Table radius R (m).
    pub radius: Real,
    /// Target tolerance (m).
    pub tolerance: Real,
    /// Velocity noise (m/s), fixed or drawn.
    pub noise: RandomizedParam,
    /// Velocity sensor range (m/s).
    pub max_speed: Real,
    /// Timing.
    pub episode: Episode,
}

impl crate::registry::TaskConfig for TestbedConfig {
    fn from_table(table: &toml::Table) -> Result<Self> {
        let r = Reader::new(table);
        let p = |s: &'static KeySpec| -> Result<RandomizedParam> { Ok(RandomizedParam { spec: s, dist: r.param(s)? }) };
        let cfg = TestbedConfig {
            body: [p(&MASS)?, p(&DAMPING)?, p(&INERTIA)?, p(&SPIN_DAMPING)?],
            max_force: r.real(&MAX_FORCE)?,
            max_torque: r.real(&MAX_TORQUE)?,
            radius: r.real(&RADIUS)?,
            tolerance: r.real(&TOLERANCE)?,
            noise: p(&NOISE)?,
            max_speed: r.real(&MAX_SPEED)?,
            episode: Episode::read(&r, &CONTROL_PERIOD, &TIME_LIMIT)?,
        };
        r.finish()?;
        Ok(cfg)
    }

    fn sections() -> &'static [KeySection] {
        &SECTIONS
    }
}

/// One puck.
#[derive(Clone, Debug, Default)]
pub struct TestbedEnv {
    /// x, y, heading, vx, vy, yaw rate.
    state: [Real; 6],
    target: [Real; 2],
    /// Mass, damping, inertia, spin damping as drawn.
    body: [Real; 4],
    noise: Real,
    travelled: Real,
    measured: [Real; 2],
    /// The baseline's gains: position, velocity, spin.
    gains: [Real; 3],
}

/// The baseline's gains: position, velocity, spin.
const DEFAULT_GAINS: [Real; 3] = [4.0, 3.0, 0.5];

/// Range of the yaw-rate gyro (rad/s).
const GYRO_RANGE: Real = 10.0;

/// How a Testbed episode terminates.
pub const TERMINATIONS: [Termination; 2] = [
    Termination { name: "target_reached", doc: "the puck is within `arena.tolerance` of the target" },
    Termination { name: "left_table", doc: "the puck is farther than `arena.radius` from the centre" },
];

/// The Testbed environment family.
#[derive(Clone, Debug)]
pub struct TestbedTask {
    config: TestbedConfig,
    spec: TaskSpec,
}

impl crate::registry::Environment for TestbedTask {
    type Config = TestbedConfig;

    fn from_config(config: TestbedConfig) -> Self {
        let (r, v) = (config.radius as f32, config.max_speed as f32);
        let spec = TaskSpec {
            observation: vec![
                entry("target_dx", "m", -2.0 * r, 2.0 * r, "target minus puck, x"),
                entry("target_dy", "m", -2.0 * r, 2.0 * r, "target minus puck, y"),
                entry("velocity_x", "m/s", -v, v, "measured velocity, x"),
                entry("velocity_y", "m/s", -v, v, "measured velocity, y"),
                entry(
                    "yaw_rate",
                    "rad/s",
                    -GYRO_RANGE as f32,
                    GYRO_RANGE as f32,
                    "yaw rate (gyro, clipped to its range)",
                ),
            ],
            action: vec![
                entry("thrust_x", "", -1.0, 1.0, "force along +x / robot.max_force"),
                entry("thrust_y", "", -1.0, 1.0, "force along +y / robot.max_force"),
                entry("torque", "", -0.5, 0.5, "torque / robot.max_torque"),
            ],
            action_kind: crate::tasks::ActionKind::Continuous,
            state_names: ["x", "y", "heading", "velocity_x", "velocity_y", "yaw_rate"].map(String::from).to_vec(),
            param_names: ["mass", "damping", "inertia", "spin_damping", "noise_std"].map(String::from).to_vec(),
            metric_names: vec!["distance_travelled".into(), "final_distance".into()],
            terminations: &TERMINATIONS,
            max_episode_steps: config.episode.max_steps(),
            control_period: config.episode.control_period,
            controller: crate::tasks::ControllerSpec {
                name: "pd",
                doc: "PD on the target offset and the measured velocity, damping on the spin.",
                gains: ["kp", "kd", "kspin"]
                    .into_iter()
                    .zip(DEFAULT_GAINS)
                    .map(|(name, default)| crate::tasks::GainEntry {
                        name,
                        unit: "",
                        default,
                        low: 0.0,
                        high: 100.0,
                        search: (0.0, 10.0),
                        doc: "a PD gain",
                    })
                    .collect(),
            },
            feedback: None,
        };
        TestbedTask { config, spec }
    }
}

/// `(v, x)` after `t` of `m v' = f − c v` from `(v0, x0)`, exactly.
fn advance(m: Real, c: Real, f: Real, v0: Real, x0: Real, t: Real) -> (Real, Real) {
    let v_inf = f / c;
    let decay = (-c * t / m).exp();
    let v = v_inf + (v0 - v_inf) * decay;
    let x = x0 + v_inf * t + (v0 - v_inf) * m / c * (1.0 - decay);
    (v, x)
}

impl TestbedTask {
    fn distance(env: &TestbedEnv) -> Real {
        (env.target[0] - env.state[0]).hypot(env.target[1] - env.state[1])
    }

    fn write_obs(&self, env: &TestbedEnv, obs: &mut [f32]) {
        let v = self.config.max_speed;
        obs[0] = (env.target[0] - env.state[0]) as f32;
        obs[1] = (env.target[1] - env.state[1]) as f32;
        obs[2] = env.measured[0].clamp(-v, v) as f32;
        obs[3] = env.measured[1].clamp(-v, v) as f32;
        obs[4] = env.state[5].clamp(-GYRO_RANGE, GYRO_RANGE) as f32;
    }

    fn measure(env: &mut TestbedEnv, rng: &mut EnvRng) {
        for k in 0..2 {
            let n: Real = rng.sample(StandardNormal);
            env.measured[k] = env.state[3 + k] + env.noise * n;
        }
    }
}

impl Task for TestbedTask {
    type Env = TestbedEnv;

    fn spec(&self) -> &TaskSpec {
        &self.spec
    }

    fn make_env(&self) -> TestbedEnv {
        TestbedEnv {
            body: self.config.body.each_ref().map(|p| p.mean_or_value()),
            gains: DEFAULT_GAINS,
            ..Default::default()
        }
    }

    fn reset(&self, env: &mut TestbedEnv, rng: &mut EnvRng, obs: &mut [f32]) {
        env.body = self.config.body.each_ref().map(|p| p.sample(rng));
        env.noise = self.config.noise.sample(rng);
        let mut point = || {
            let (r, a) =
                (0.5 * self.config.radius * rng.random::<Real>().sqrt(), rng.random::<Real>() * std::f64::consts::TAU);
            [r * a.cos(), r * a.sin()]
        };
        let start = point();
        env.target = point();
        env.state = [start[0], start[1], 0.0, 0.0, 0.0, 0.0];
        env.travelled = 0.0;
        Self::measure(env, rng);
        self.write_obs(env, obs);
    }

    fn step(&self, env: &mut TestbedEnv, rng: &mut EnvRng, action: &[f32], obs: &mut [f32]) -> Transition {
        let c = &self.config;
        let t = c.episode.control_period;
        let [m, damping, inertia, spin] = env.body;
        let before = Self::distance(env);
        let [x, y, heading, vx, vy, w] = env.state;
        let (vx, x1) = advance(m, damping, action[0] as Real * c.max_force, vx, x, t);
        let (vy, y1) = advance(m, damping, action[1] as Real * c.max_force, vy, y, t);
        let (w, heading) = advance(inertia, spin, action[2] as Real * c.max_torque, w, heading, t);
        env.travelled += (x1 - x).hypot(y1 - y);
        env.state = [x1, y1, heading, vx, vy, w];
        Self::measure(env, rng);
        self.write_obs(env, obs);
        let after = Self::distance(env);
        let effort: Real = action.iter().map(|a| (*a as Real).powi(2)).sum();
        let reward = (before - after) - 0.01 * effort * t;
        let end = if after <= c.tolerance {
            EndCode::terminated(1)
        } else if x1.hypot(y1) > c.radius {
            EndCode::terminated(2)
        } else {
            EndCode::RUNNING
        };
        Transition { reward: reward as f32, end }
    }

    fn state(&self, env: &TestbedEnv, out: &mut [Real]) {
        out.copy_from_slice(&env.state);
    }

    fn params(&self, env: &TestbedEnv, out: &mut [Real]) {
        out[..4].copy_from_slice(&env.body);
        out[4] = env.noise;
    }

    fn metrics(&self, env: &TestbedEnv, out: &mut [Real]) {
        out[0] = env.travelled;
        out[1] = Self::distance(env);
    }

    /// A PD law on the measured velocity: thrust toward the target, damp the spin.
    fn baseline_action(&self, env: &TestbedEnv, action: &mut [f32]) {
        let c = &self.config;
        let [kp, kd, kspin] = env.gains;
        for (k, a) in action[..2].iter_mut().enumerate() {
            let f = kp * (env.target[k] - env.state[k]) - kd * env.measured[k];
            *a = (f / c.max_force).clamp(-1.0, 1.0) as f32;
        }
        action[2] = (-kspin * env.state[5] / c.max_torque).clamp(-0.5, 0.5) as f32;
    }

    fn gains(&self, env: &TestbedEnv, out: &mut [Real]) {
        out.copy_from_slice(&env.gains);
    }

    fn set_gains(&self, env: &mut TestbedEnv, gains: &[Real]) {
        env.gains.copy_from_slice(gains);
    }

    fn scene(&self, env: &TestbedEnv) -> Scene {
        let r = self.config.radius;
        let mut panel = Panel::new([0.0, 0.0], 2.2 * r);
        panel.shapes = vec![
            Shape::Circle {
                centre: [0.0, 0.0],
                radius: r,
                fill: Some([225, 232, 220]),
                stroke: Some(Stroke::new([90, 90, 90], 0.01, 1.0)),
            },
            Shape::Circle {
                centre: env.target,
                radius: self.config.tolerance,
                fill: None,
                stroke: Some(Stroke::new([30, 150, 60], 0.01, 2.0)),
            },
            Shape::Marker { at: env.target, radius_px: 3.0, color: [30, 150, 60] },
            Shape::Body {
                pose: [env.state[0], env.state[1], env.state[2]],
                shapes: vec![Shape::Polygon {
                    points: vec![[0.06, 0.0], [-0.04, 0.04], [-0.04, -0.04]],
                    fill: Some([200, 90, 60]),
                    stroke: Some(Stroke::new([80, 30, 20], 0.0, 1.0)),
                }],
            },
            Shape::Text {
                at: [-r, 1.05 * r],
                text: format!("d = {:.3} m", Self::distance(env)),
                size_px: 12.0,
                color: [20, 20, 20],
            },
        ];
        Scene { panels: vec![panel] }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exact_step_matches_many_small_euler_steps() {
        let (m, c, f, t) = (1.3, 0.7, 0.9, 0.05);
        let (v, x) = advance(m, c, f, 0.2, 0.1, t);
        let (mut v2, mut x2) = (0.2, 0.1);
        let n = 100_000;
        let h = t / n as Real;
        for _ in 0..n {
            x2 += h * v2;
            v2 += h * (f - c * v2) / m;
        }
        assert!((v - v2).abs() < 1e-6 && (x - x2).abs() < 1e-6, "{v} {v2} {x} {x2}");
    }
}
