//! What the server and its clients say to each other, and where in shared memory.
//!
//! * **Control** (`wheelgym/<server>/control`, iceoryx2 request-response of byte slices): a
//!   JSON [`Request`] in an [`Envelope`] carrying [`PROTOCOL_VERSION`], answered by a JSON
//!   [`ReplyEnvelope`]. Opening a session creates its step services *before* the reply.
//! * **Steps** (per session, iceoryx2 publish-subscribe of byte slices with a user header,
//!   each paired with an event service of the same name for wake-ups): the client publishes
//!   on `act` a [`ActHeader`] and the actions (and env ids), the server answers on `obs` with
//!   an [`ObsHeader`] and the outputs laid out by [`Layout`]: the batch writes them straight
//!   into the loaned sample and the client reads them in place.

use iceoryx2::prelude::*;
use serde::{Deserialize, Serialize};

/// Bumped on any incompatible change of the messages below; checked in every request.
pub const PROTOCOL_VERSION: u32 = 4;

/// The iceoryx2 version both sides must run (processes of different versions cannot share
/// memory; the crate is pinned to it in the workspace).
pub const ICEORYX2_VERSION: &str = "0.10.0";

/// Largest control request or reply, bytes (a config is a few kB).
pub const CONTROL_MAX_BYTES: usize = 256 * 1024;

/// Largest scene or error text in a step reply, bytes.
pub const TEXT_MAX_BYTES: usize = 256 * 1024;

/// Alignment of every region of a step sample.
pub const ALIGN: usize = 64;

/// The iceoryx2 config of wheelgym: our own "domain" (file prefix) per user, so different
/// users' servers never share, or even see, each other's resources, and shared memory is
/// owner-only (iceoryx2's default permissions).
pub fn iceoryx_config() -> Config {
    let mut cfg = Config::default();
    // SAFETY: getuid has no preconditions and cannot fail.
    let uid = unsafe { libc::getuid() };
    let prefix = format!("wheelgym_{uid}_");
    cfg.global.prefix = FileName::new(prefix.as_bytes()).expect("a valid file name prefix");
    cfg
}

/// The control service of server `name`.
pub fn control_service(name: &str) -> String {
    format!("wheelgym/{name}/control")
}

/// The step services of session `id` of the server `name` started as process `pid`.
pub fn session_services(name: &str, pid: u32, id: u64) -> (String, String) {
    let base = format!("wheelgym/{name}/{pid}/session/{id}");
    (format!("{base}/act"), format!("{base}/obs"))
}

/// Checks a server name: letters, digits, `-`, `_` and `.`, at most 64 characters.
pub fn check_server_name(name: &str) -> Result<(), String> {
    if name.is_empty() || name.len() > 64 {
        return Err(format!("server name must have 1 to 64 characters, got {}", name.len()));
    }
    if let Some(c) = name.chars().find(|c| !(c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.'))) {
        return Err(format!("server name `{name}`: character {c:?} not allowed (use letters, digits, - _ .)"));
    }
    Ok(())
}

/// iceoryx2 node ids (u128) as decimal strings: JSON numbers cannot carry them.
mod u128_text {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &u128, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&v.to_string())
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<u128, D::Error> {
        String::deserialize(d)?.parse().map_err(serde::de::Error::custom)
    }
}

/// A space bound as JSON: a number, or `"inf"` / `"-inf"` (JSON has no infinities; an
/// unbounded observation entry would otherwise arrive as `null`).
mod bound {
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(v: &f32, s: S) -> Result<S::Ok, S::Error> {
        if v.is_finite() {
            s.serialize_f32(*v)
        } else if *v > 0.0 {
            s.serialize_str("inf")
        } else if *v < 0.0 {
            s.serialize_str("-inf")
        } else {
            s.serialize_str("nan")
        }
    }

    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Bound {
        Number(f32),
        Text(String),
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f32, D::Error> {
        match Bound::deserialize(d)? {
            Bound::Number(v) => Ok(v),
            Bound::Text(t) => match t.as_str() {
                "inf" => Ok(f32::INFINITY),
                "-inf" => Ok(f32::NEG_INFINITY),
                "nan" => Ok(f32::NAN),
                other => Err(serde::de::Error::custom(format!("a bound: expected a number or \"inf\", got {other:?}"))),
            },
        }
    }
}

/// Every control request, with who sends it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Envelope {
    /// The client's [`PROTOCOL_VERSION`].
    pub protocol: u32,
    /// The client's process id.
    pub client_pid: u32,
    /// The client's iceoryx2 node id (its liveness is watched while it has sessions).
    #[serde(with = "u128_text")]
    pub client_node: u128,
    /// What it asks.
    pub request: Request,
    /// A number the client draws for this request, echoed in the reply: a reply with another
    /// is not this request's (iceoryx2 0.10 can hand a client that took a killed client's
    /// port slot the reply meant for the dead one) and is ignored. 0 for none.
    #[serde(default)]
    pub nonce: u64,
}

/// A control request.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case")]
pub enum Request {
    /// Opens a session: a batch of its own, stepped on the server's pool.
    Open(OpenRequest),
    /// Closes a session of this client.
    Close {
        /// The session id.
        session: u64,
    },
    /// Lists the sessions.
    List,
    /// Whether the server is up; replies [`Reply::Pong`].
    Ping,
}

/// What a session runs.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct OpenRequest {
    /// The environment id, e.g. `LineFollow-v0`.
    pub env_id: String,
    /// The config as TOML text, overrides already applied (empty: the shipped default).
    pub config_toml: String,
    /// Number of envs.
    pub num_envs: usize,
    /// The batch seed.
    pub seed: u64,
    /// `next_step`, `same_step` or `disabled`.
    pub autoreset_mode: String,
    /// Most requests the client will have in flight at once (asynchronous stepping).
    pub max_in_flight: usize,
}

/// A control reply.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ReplyEnvelope {
    /// The server's [`PROTOCOL_VERSION`].
    pub protocol: u32,
    /// The wheelgym version of the server.
    pub server_version: String,
    /// The answer.
    pub reply: Reply,
    /// The request's [`Envelope::nonce`] (0 when the request could not be read).
    #[serde(default)]
    pub nonce: u64,
}

/// The answer to a [`Request`].
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "reply", rename_all = "snake_case")]
pub enum Reply {
    /// The session is open and its step services exist.
    Opened(Box<SessionInfo>),
    /// The session is closed.
    Closed,
    /// The sessions.
    Sessions {
        /// One entry per session.
        sessions: Vec<SessionSummary>,
    },
    /// The server is up.
    Pong {
        /// The server's process id.
        pid: u32,
        /// The server's iceoryx2 node id.
        server_node: u128,
    },
    /// The request was refused; the server keeps serving.
    Error {
        /// Which kind of error.
        kind: ErrorKind,
        /// What was wrong and what was expected.
        message: String,
    },
}

/// The kinds of refusal, each raised as its own Python exception.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorKind {
    /// A bad config, env id or argument (`wheelgym.ConfigError`).
    Config,
    /// Bad actions or env ids (`wheelgym.ActionError`).
    Action,
    /// A well-formed request the env refuses in its state, e.g. stepping a finished env
    /// without autoreset (`wheelgym.WheelgymError`).
    Env,
    /// Protocol mismatch, limits, unknown sessions, internal failures (`wheelgym.ServerError`).
    Server,
    /// The session would not fit in the server's memory or shared memory (`MemoryError`).
    Memory,
}

/// An open session, as its client needs it.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SessionInfo {
    /// The session id.
    pub session: u64,
    /// The actions service (client → server).
    pub act_service: String,
    /// The outputs service (server → client).
    pub obs_service: String,
    /// The server's iceoryx2 node id, watched by the client.
    #[serde(with = "u128_text")]
    pub server_node: u128,
    /// The server's process id.
    pub server_pid: u32,
    /// The environment's spaces and names.
    pub spec: SpecInfo,
    /// Where the outputs are in a step sample.
    pub layout: Layout,
    /// Bytes of an `act` sample.
    pub act_bytes: usize,
}

/// One entry of an observation or action space.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct EntryInfo {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// Lower bound (may be −∞).
    #[serde(with = "bound")]
    pub low: f32,
    /// Upper bound (may be +∞).
    #[serde(with = "bound")]
    pub high: f32,
    /// Meaning.
    pub doc: String,
}

/// An environment's spaces, names and settings.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SpecInfo {
    /// The environment id.
    pub env_id: String,
    /// Number of envs.
    pub num_envs: usize,
    /// Observation entries.
    pub observation: Vec<EntryInfo>,
    /// Action entries.
    pub action: Vec<EntryInfo>,
    /// `state()` columns.
    pub state_names: Vec<String>,
    /// `params()` columns.
    pub param_names: Vec<String>,
    /// `metrics()` columns.
    pub metric_names: Vec<String>,
    /// The end reasons by code: (name, kind, meaning), kind `termination`, `truncation` or
    /// empty (code 0, running).
    pub end_reasons: Vec<(String, String, String)>,
    /// Steps after which an episode is truncated.
    pub max_episode_steps: u64,
    /// Simulated seconds per step.
    pub control_period: f64,
    /// Threads stepping the batch on the server.
    pub num_threads: usize,
    /// The autoreset mode.
    pub autoreset_mode: String,
    /// The effective config as TOML.
    pub config_toml: String,
    /// The paper controller and the state feedback ([`env_core::tasks::controllers`]).
    pub controller: ControllerInfo,
    /// `Some(n)` for one discrete choice in `0..n` ([`env_core::tasks::ActionKind`]).
    pub discrete_actions: Option<u32>,
}

/// One gain of a paper controller ([`env_core::tasks::GainEntry`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GainInfo {
    /// Name.
    pub name: String,
    /// Unit.
    pub unit: String,
    /// The config's value.
    pub default: f64,
    /// Smallest value accepted (may be −∞, sent as `null`).
    pub low: Option<f64>,
    /// Largest value accepted (may be +∞, sent as `null`).
    pub high: Option<f64>,
    /// The default search interval.
    pub search: (f64, f64),
    /// Meaning.
    pub doc: String,
}

/// The state feedback's coordinates ([`env_core::tasks::FeedbackSpec`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FeedbackInfo {
    /// The equilibrium.
    pub about: String,
    /// The states.
    pub state_names: Vec<String>,
    /// The inputs.
    pub input_names: Vec<String>,
    /// How `x*` follows the robot.
    pub doc: String,
}

/// A task's paper controller with its gains, and its state feedback.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerInfo {
    /// The paper controller's name.
    pub name: String,
    /// What it is.
    pub doc: String,
    /// Its gains, in order.
    pub gains: Vec<GainInfo>,
    /// The state feedback, where the task has one.
    pub feedback: Option<FeedbackInfo>,
}

impl ControllerInfo {
    /// The description of a task's controllers.
    pub fn of(spec: &env_core::tasks::TaskSpec) -> Self {
        let finite = |v: f64| v.is_finite().then_some(v);
        let c = &spec.controller;
        ControllerInfo {
            name: c.name.into(),
            doc: c.doc.into(),
            gains: c
                .gains
                .iter()
                .map(|g| GainInfo {
                    name: g.name.into(),
                    unit: g.unit.into(),
                    default: g.default,
                    low: finite(g.low),
                    high: finite(g.high),
                    search: g.search,
                    doc: g.doc.into(),
                })
                .collect(),
            feedback: spec.feedback.as_ref().map(|f| FeedbackInfo {
                about: f.about.into(),
                state_names: f.state_names.clone(),
                input_names: f.input_names.clone(),
                doc: f.doc.into(),
            }),
        }
    }
}

/// The arguments of a [`ActKind::ControllerActions`] or [`ActKind::Evaluate`] request, sent as
/// the payload's first bytes (`extra` = their size).
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlArgs {
    /// [`ControlArgs::BASELINE`], [`ControlArgs::GAINS`] or [`ControlArgs::STATE_FEEDBACK`].
    pub controller: u32,
    /// 1: `speed` is given.
    pub has_speed: u32,
    /// `evaluate(scenarios=...)`, 0 for none.
    pub scenarios: u32,
    /// Reserved, 0.
    pub reserved: u32,
    /// The state feedback's equilibrium speed (m/s).
    pub speed: f64,
}

impl ControlArgs {
    /// The paper controller with the envs' own gains.
    pub const BASELINE: u32 = 0;
    /// The paper controller with the staged gains, `[N × k]`.
    pub const GAINS: u32 = 1;
    /// State feedback with the staged `K`s, `[N × m × n]`.
    pub const STATE_FEEDBACK: u32 = 2;
    /// Its size on the wire.
    pub const BYTES: usize = std::mem::size_of::<ControlArgs>();

    /// Its bytes, for a request's payload.
    pub fn to_bytes(&self) -> [u8; Self::BYTES] {
        let mut b = [0u8; Self::BYTES];
        b[0..4].copy_from_slice(&self.controller.to_le_bytes());
        b[4..8].copy_from_slice(&self.has_speed.to_le_bytes());
        b[8..12].copy_from_slice(&self.scenarios.to_le_bytes());
        b[12..16].copy_from_slice(&self.reserved.to_le_bytes());
        b[16..24].copy_from_slice(&self.speed.to_le_bytes());
        b
    }

    /// From a request's payload, or `None` if it is too short.
    pub fn from_bytes(b: &[u8]) -> Option<Self> {
        let b = b.get(..Self::BYTES)?;
        let u = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().expect("4 bytes"));
        Some(ControlArgs {
            controller: u(0),
            has_speed: u(4),
            scenarios: u(8),
            reserved: u(12),
            speed: f64::from_le_bytes(b[16..24].try_into().expect("8 bytes")),
        })
    }
}

/// Most values a session stages per env ([`ActKind::Stage`]): a state feedback's `K` at most.
pub const STAGED_PER_ENV: usize =
    env_core::tasks::controllers::MAX_FEEDBACK_STATES * env_core::tasks::controllers::MAX_FEEDBACK_INPUTS;

/// Where the arrays of an [`ActKind::EvaluationPage`] reply of `records` episodes with
/// `metric_dim` metrics are: `(returns f32, lengths u32, end_reasons u8, metrics f64)` offsets,
/// and the bytes used.
pub fn page_layout(records: usize, metric_dim: usize) -> ([usize; 4], usize) {
    let returns = 0;
    let lengths = align(records * 4);
    let reasons = lengths + align(records * 4);
    let metrics = reasons + align(records);
    ([returns, lengths, reasons, metrics], metrics + records * metric_dim * 8)
}

/// Most episodes one [`ActKind::EvaluationPage`] reply of a sample of `total` bytes carries.
pub fn page_capacity(total: usize, metric_dim: usize) -> usize {
    let per = 4 + 4 + 1 + 8 * metric_dim;
    (total.saturating_sub(3 * ALIGN) / per).max(1)
}

/// A session as listed.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct SessionSummary {
    /// The session id.
    pub session: u64,
    /// The environment id.
    pub env_id: String,
    /// Number of envs.
    pub num_envs: usize,
    /// The client's process id.
    pub client_pid: u32,
    /// The client's iceoryx2 node id.
    #[serde(with = "u128_text")]
    pub client_node: u128,
    /// Requests served (steps, resets, read-outs).
    pub requests: u64,
    /// Env-steps stepped.
    pub env_steps: u64,
    /// Seconds since it was opened.
    pub age_seconds: f64,
}

/// What an `act` sample asks.
#[repr(u32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActKind {
    /// Step the envs (all, or the listed ones) with the actions.
    Step = 1,
    /// Reset the envs (all, or the listed ones), re-seeding when `has_seed`.
    Reset = 2,
    /// `state()` of every env: `f64 [N × state_dim]`.
    State = 3,
    /// `params()`: `f64 [N × param_dim]`.
    Params = 4,
    /// `metrics()`: `f64 [N × metric_dim]`.
    Metrics = 5,
    /// The baseline controller's actions: `f32 [N × action_dim]`.
    Baseline = 6,
    /// The scene of env `count` (what to draw) as JSON text.
    Scene = 7,
    /// The linear model of env `count` about the operating point named by the payload's first
    /// `extra` bytes (UTF-8), at the speed `f64::from_bits(seed)` when `has_seed`, as JSON
    /// text: `{"equilibria": [...], "model": LinearModel}`.
    Linearize = 8,
    /// Stages `f64` values for a later request (gains, state-feedback `K`s): the payload's first
    /// `extra` bytes, written at value `seed` of a staging buffer of `count` values (cleared
    /// when `seed` is 0). Large arrays go in several requests.
    Stage = 9,
    /// Sets every env's paper-controller gains from the staged `[N × k]` values.
    SetGains = 10,
    /// Every env's paper-controller gains: `f64 [N × k]`.
    Gains = 11,
    /// Every env's action under the controller of the payload's [`ControlArgs`] (state
    /// feedback with the staged `K`s): `f32 [N × action_dim]`.
    ControllerActions = 12,
    /// Runs `count` closed-loop episodes per env under the payload's [`ControlArgs`] from a
    /// reset with `seed` (`Batch::evaluate`); the reply holds `u64` env-steps and records
    /// (`N × count`) at 0, the episodes wait for [`ActKind::EvaluationPage`] requests.
    Evaluate = 13,
    /// Records `seed .. seed + count` of the last evaluation, laid out by [`page_layout`].
    EvaluationPage = 14,
    /// Env `count`'s open-loop program-motion actions from its state now
    /// (`Task::program_actions`) at the speed `f64::from_bits(seed)`: the payload's 16 bytes
    /// are `steps` and `first` (`u64` LE); the reply holds `f32 [k × action_dim]` for periods
    /// `first .. first + k`, `k` (the reply's count) as many as fit.
    Program = 15,
}

impl ActKind {
    /// The kind of a raw code.
    pub fn from_code(code: u32) -> Option<Self> {
        Some(match code {
            1 => ActKind::Step,
            2 => ActKind::Reset,
            3 => ActKind::State,
            4 => ActKind::Params,
            5 => ActKind::Metrics,
            6 => ActKind::Baseline,
            7 => ActKind::Scene,
            8 => ActKind::Linearize,
            9 => ActKind::Stage,
            10 => ActKind::SetGains,
            11 => ActKind::Gains,
            12 => ActKind::ControllerActions,
            13 => ActKind::Evaluate,
            14 => ActKind::EvaluationPage,
            15 => ActKind::Program,
            _ => return None,
        })
    }
}

/// The header of an `act` sample. Payload: actions `f32 [count × action_dim]` at 0, then,
/// when `all_envs == 0`, env ids `u32 [count]` at [`Layout::act_ids_offset`].
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, ZeroCopySend)]
#[type_name("wheelgym::ActHeader")]
pub struct ActHeader {
    /// Request sequence number, echoed in the reply.
    pub seq: u64,
    /// The seed of a reset (when `has_seed`).
    pub seed: u64,
    /// An [`ActKind`] code.
    pub kind: u32,
    /// Number of envs concerned (for a scene: the env index).
    pub count: u32,
    /// 1: every env in order, no ids in the payload.
    pub all_envs: u32,
    /// 1: `seed` is given.
    pub has_seed: u32,
    /// Reserved, 0.
    pub extra: u32,
    /// Nanoseconds the client spent between its previous reply and this request (its
    /// "think time", saturating), which the server's spin-or-sleep choice follows.
    pub think_ns: u32,
}

/// The header of an `obs` sample.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, ZeroCopySend)]
#[type_name("wheelgym::ObsHeader")]
pub struct ObsHeader {
    /// The request's sequence number.
    pub seq: u64,
    /// The request's [`ActKind`] code.
    pub kind: u32,
    /// 0: ok; otherwise an error and the payload holds its message (UTF-8, `text_len`
    /// bytes): 1 action error, 2 env error, 3 config error, 4 server error.
    pub status: u32,
    /// Number of env rows in the payload.
    pub count: u32,
    /// 1: some episode ended at this step (`end_reason` has non-zero entries).
    pub any_ended: u32,
    /// 1: rows are every env in order (otherwise `env_ids` lists them).
    pub all_envs: u32,
    /// Bytes of text (error message, scene JSON) at offset 0.
    pub text_len: u32,
    /// Nanoseconds the server spent on the request (saturating), which the client's
    /// spin-or-sleep choice follows.
    pub service_ns: u32,
    /// Reserved, 0.
    pub reserved: u32,
}

/// Status codes of an [`ObsHeader`].
pub mod status {
    /// Success.
    pub const OK: u32 = 0;
    /// Bad actions or env ids.
    pub const ACTION: u32 = 1;
    /// Refused by the env in its state.
    pub const ENV: u32 = 2;
    /// Bad arguments.
    pub const CONFIG: u32 = 3;
    /// Server failure.
    pub const SERVER: u32 = 4;
}

/// Byte offsets of the regions of an `obs` sample of a batch of `num_envs` envs; a reply
/// about K envs fills the first K rows of each region.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Layout {
    /// Number of envs (rows of each region).
    pub num_envs: usize,
    /// Observation entries.
    pub obs_dim: usize,
    /// Action entries.
    pub act_dim: usize,
    /// Metric entries.
    pub metric_dim: usize,
    /// `f32 [N × obs_dim]`.
    pub obs: usize,
    /// `f32 [N × obs_dim]`.
    pub final_obs: usize,
    /// `f32 [N]`.
    pub rewards: usize,
    /// `f32 [N]`.
    pub episode_return: usize,
    /// `u32 [N]`.
    pub episode_length: usize,
    /// `u32 [N]`.
    pub env_ids: usize,
    /// `bool [N]`.
    pub terminated: usize,
    /// `bool [N]`.
    pub truncated: usize,
    /// `u8 [N]`.
    pub end_reason: usize,
    /// `f64 [N × metric_dim]`.
    pub final_metrics: usize,
    /// Bytes of an `obs` sample (also fits the read-outs and texts).
    pub total: usize,
}

fn align(x: usize) -> usize {
    x.div_ceil(ALIGN) * ALIGN
}

impl Layout {
    /// The layout for a batch of `num_envs` envs with these dimensions; `readout_dim` is the
    /// widest read-out (state, params, metrics) in `f64` columns.
    pub fn new(num_envs: usize, obs_dim: usize, act_dim: usize, metric_dim: usize, readout_dim: usize) -> Self {
        let n = num_envs;
        let mut at = 0;
        let mut region = |bytes: usize| {
            let start = at;
            at = align(at + bytes);
            start
        };
        let obs = region(n * obs_dim * 4);
        let final_obs = region(n * obs_dim * 4);
        let rewards = region(n * 4);
        let episode_return = region(n * 4);
        let episode_length = region(n * 4);
        let env_ids = region(n * 4);
        let terminated = region(n);
        let truncated = region(n);
        let end_reason = region(n);
        let final_metrics = region(n * metric_dim * 8);
        let steps = at;
        let total = steps.max(align(n * readout_dim.max(act_dim) * 8)).max(TEXT_MAX_BYTES);
        Layout {
            num_envs,
            obs_dim,
            act_dim,
            metric_dim,
            obs,
            final_obs,
            rewards,
            episode_return,
            episode_length,
            env_ids,
            terminated,
            truncated,
            end_reason,
            final_metrics,
            total,
        }
    }

    /// Offset of the env ids in an `act` sample.
    pub fn act_ids_offset(&self) -> usize {
        align(self.num_envs * self.act_dim * 4)
    }

    /// Bytes of an `act` sample.
    pub fn act_bytes(&self) -> usize {
        self.act_ids_offset() + align(self.num_envs * 4)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regions_are_aligned_and_disjoint() {
        for n in [1, 3, 64, 4097] {
            let l = Layout::new(n, 5, 2, 3, 20);
            let mut regions = [
                (l.obs, n * 20),
                (l.final_obs, n * 20),
                (l.rewards, n * 4),
                (l.episode_return, n * 4),
                (l.episode_length, n * 4),
                (l.env_ids, n * 4),
                (l.terminated, n),
                (l.truncated, n),
                (l.end_reason, n),
                (l.final_metrics, n * 24),
            ];
            regions.sort();
            for w in regions.windows(2) {
                assert!(w[0].0 + w[0].1 <= w[1].0, "{n}: {w:?} overlap");
            }
            assert!(regions.iter().all(|(o, _)| o % ALIGN == 0));
            let last = regions.last().unwrap();
            assert!(last.0 + last.1 <= l.total && n * 20 * 8 <= l.total && TEXT_MAX_BYTES <= l.total);
            assert!(l.act_ids_offset() >= n * 2 * 4 && l.act_ids_offset() + n * 4 <= l.act_bytes());
        }
    }

    #[test]
    fn infinite_bounds_cross_the_wire() {
        let e =
            EntryInfo { name: "v".into(), unit: "m/s".into(), low: f32::NEG_INFINITY, high: 3.5, doc: String::new() };
        let text = serde_json::to_string(&e).unwrap();
        let back: EntryInfo = serde_json::from_str(&text).unwrap();
        assert_eq!((back.low, back.high), (f32::NEG_INFINITY, 3.5), "{text}");
        let e = EntryInfo { high: f32::INFINITY, ..back };
        let back: EntryInfo = serde_json::from_str(&serde_json::to_string(&e).unwrap()).unwrap();
        assert_eq!(back.high, f32::INFINITY);
    }

    #[test]
    fn control_args_round_trip_and_pages_fit() {
        let a = ControlArgs {
            controller: ControlArgs::STATE_FEEDBACK,
            has_speed: 1,
            scenarios: 7,
            reserved: 0,
            speed: 0.25,
        };
        assert_eq!(ControlArgs::from_bytes(&a.to_bytes()), Some(a));
        assert_eq!(ControlArgs::from_bytes(&a.to_bytes()[..10]), None);
        for (total, md) in [(TEXT_MAX_BYTES, 7), (TEXT_MAX_BYTES, 0), (4 * 1024 * 1024, 12)] {
            let r = page_capacity(total, md);
            let (offsets, used) = page_layout(r, md);
            assert!(used <= total, "{total} {md}: {used}");
            assert!(offsets.iter().all(|o| o % ALIGN == 0));
            assert!(page_layout(r + 40, md).1 > total - 3 * ALIGN, "the capacity is near the most that fits");
        }
    }

    #[test]
    fn server_names_are_checked() {
        assert!(check_server_name("trainer-1.a_b").is_ok());
        assert!(check_server_name("").is_err());
        assert!(check_server_name("a/b").unwrap_err().contains("'/'"));
        assert!(check_server_name(&"x".repeat(65)).is_err());
    }
}
