//! The server: a control loop answering requests and watching clients, and one thread per
//! session stepping its batch on the server's shared pool.

use crate::ipc::{self, ActSample, Liveness, ObsPublisher, Svc};
use crate::log;
use crate::protocol::*;
use env_core::batch::memory::human_bytes;
use env_core::batch::{AutoresetMode, BatchError, SpinPool, StepBuffers};
use env_core::registry::{AnyBatch, BuildError, Threads};
use env_core::tasks::controllers::Controller;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::*;
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, mpsc};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How the server runs.
#[derive(Clone, Debug)]
pub struct ServerOptions {
    /// The server name clients connect to.
    pub name: String,
    /// Most sessions open at once.
    pub max_sessions: usize,
    /// Most envs in one session.
    pub max_envs: usize,
    /// Most sessions one client process (by its pid: each of its envs connects on its own) may
    /// have open at once, so that one runaway script cannot take every session of a shared
    /// server.
    pub max_sessions_per_client: usize,
    /// Most memory all sessions together may take (bytes): each session's batch (its envs and
    /// output buffers) and its two shared-memory channels. `None`: only what the machine has
    /// free limits it (checked per session, as before).
    pub max_memory: Option<u64>,
    /// Threads of the shared stepping pool (`None`: one per core).
    pub threads: Option<usize>,
}

impl Default for ServerOptions {
    fn default() -> Self {
        ServerOptions {
            name: "default".into(),
            max_sessions: 16,
            max_envs: 65536,
            max_sessions_per_client: 16,
            max_memory: None,
            threads: None,
        }
    }
}

/// How often the control loop looks for requests when idle.
const CONTROL_POLL: Duration = Duration::from_millis(2);
/// How often dead clients are looked for.
const SWEEP_EVERY: Duration = Duration::from_millis(200);
/// The longest a session thread spins for the next request before sleeping (when requests
/// usually follow replies within half of it; see [`ipc::SpinBudget`]).
const SESSION_SPIN: Duration = Duration::from_micros(100);
/// Sessions of fewer envs step in their own thread only, without the shared pool.
const POOL_MIN_ENVS: usize = 1024;
/// How long the shared pool's idle workers spin before parking: short, since the server shares
/// the machine's cores with its trainers.
const POOL_SPIN: Duration = Duration::from_micros(100);
/// How long a session thread sleeps at most before checking whether it should stop.
const SESSION_SLICE: Duration = Duration::from_millis(100);

/// Why the server could not start.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StartError {
    /// Bad options.
    #[error("{0}")]
    Options(String),
    /// iceoryx2 refused.
    #[error("{0}")]
    Ipc(String),
    /// Another server of the same name runs.
    #[error("a wheelgym server named `{0}` is already running (pid {1})")]
    NameTaken(String, u32),
}

struct SessionHandle {
    stop: Arc<AtomicBool>,
    stats: Arc<SessionStats>,
    thread: Option<JoinHandle<()>>,
    env_id: String,
    num_envs: usize,
    client_pid: u32,
    client_node: u128,
    opened: Instant,
    /// What the session counts against `max_memory` (bytes).
    memory: u64,
}

#[derive(Default)]
struct SessionStats {
    requests: AtomicU64,
    env_steps: AtomicU64,
    finished: AtomicBool,
}

impl SessionHandle {
    fn stop(&mut self) {
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Runs the server until `shutdown` becomes true (the binary sets it on SIGINT/SIGTERM), then
/// closes every session and drops every port and node. Blocks.
pub fn serve(opts: &ServerOptions, shutdown: &AtomicBool) -> Result<(), StartError> {
    check_server_name(&opts.name).map_err(StartError::Options)?;
    if opts.max_sessions == 0 || opts.max_envs == 0 || opts.max_sessions_per_client == 0 || opts.max_memory == Some(0) {
        return Err(StartError::Options("--max-sessions and --max-envs must be at least 1".into()));
    }
    let threads = match opts.threads {
        Some(0) => return Err(StartError::Options("--threads must be at least 1".into())),
        Some(t) => t.min(env_core::batch::MAX_THREADS),
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let cleaned = ipc::remove_stale_resources();
    if cleaned > 0 {
        log::info("stale_resources_removed", &[("nodes", &cleaned)]);
    }
    let pid = std::process::id();
    let node = ipc::node(&format!("wheelgym-server-{}", opts.name)).map_err(StartError::Ipc)?;
    let server_node = node.id().value();
    let ctl_name = control_service(&opts.name);
    let sn: ServiceName = ctl_name.as_str().try_into().map_err(|e| StartError::Ipc(format!("{e:?}")))?;
    let ctl = node
        .service_builder(&sn)
        .request_response::<[u8], [u8]>()
        .max_servers(1)
        // Every session's client holds a control port, plus listings and pings.
        .max_clients(2 * opts.max_sessions + 32)
        .max_nodes(2 * opts.max_sessions + 40)
        .max_active_requests_per_client(2)
        .open_or_create()
        .map_err(|e| StartError::Ipc(format!("could not open the control service `{ctl_name}`: {e:?}")))?;
    let server = match ctl
        .server_builder()
        .initial_max_slice_len(CONTROL_MAX_BYTES)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
    {
        Ok(s) => s,
        Err(_) => {
            let other = running_server_pid(&opts.name).unwrap_or(0);
            return Err(StartError::NameTaken(opts.name.clone(), other));
        }
    };
    let pool = if threads > 1 {
        Some(Arc::new(
            SpinPool::with_spin(threads, POOL_SPIN).map_err(|e| StartError::Options(format!("threads: {e}")))?,
        ))
    } else {
        None
    };
    log::info(
        "server_started",
        &[
            ("name", &opts.name),
            ("pid", &pid),
            ("threads", &threads),
            ("simd", &env_core::simd::SimdLevel::detect().name()),
            ("max_sessions", &opts.max_sessions),
            ("max_envs", &opts.max_envs),
            ("max_sessions_per_client", &opts.max_sessions_per_client),
            ("max_memory", &opts.max_memory.map_or("none".to_string(), human_bytes)),
            ("control", &ctl_name),
        ],
    );
    let mut sessions: BTreeMap<u64, SessionHandle> = BTreeMap::new();
    let mut replies = ReplyCache::default();
    let mut next_id = 1u64;
    let mut last_sweep = Instant::now();
    while !shutdown.load(Ordering::SeqCst) {
        let mut handled = false;
        loop {
            let active = match server.receive() {
                Ok(Some(a)) => a,
                Ok(None) => break,
                Err(e) => {
                    log::warn("control_receive_failed", &[("error", &format!("{e:?}"))]);
                    break;
                }
            };
            handled = true;
            let parsed = serde_json::from_slice::<Envelope>(active.payload());
            let nonce = parsed.as_ref().map_or(0, |e| e.nonce);
            let client_node = parsed.as_ref().map_or(0, |e| e.client_node);
            if let Some(bytes) = replies.repeated(client_node, nonce) {
                // A request sent again because its reply was lost (see `client::Control`):
                // the first reply again, nothing done twice.
                log::info("control_request_repeated", &[("client_node", &client_node), ("nonce", &nonce)]);
                send_reply(active, bytes);
                continue;
            }
            let reply = match parsed {
                Err(e) => error(ErrorKind::Server, format!("malformed request: {e}")),
                Ok(env) if env.protocol != PROTOCOL_VERSION => error(
                    ErrorKind::Server,
                    format!(
                        "protocol mismatch: the client speaks wheelgym protocol {}, this server {} (wheelgym {}); \
                         use the same wheelgym version on both sides",
                        env.protocol,
                        PROTOCOL_VERSION,
                        env!("CARGO_PKG_VERSION")
                    ),
                ),
                Ok(env) => match env.request {
                    Request::Ping => Reply::Pong { pid, server_node },
                    Request::List => Reply::Sessions {
                        sessions: sessions
                            .iter()
                            .map(|(&id, s)| SessionSummary {
                                session: id,
                                env_id: s.env_id.clone(),
                                num_envs: s.num_envs,
                                client_pid: s.client_pid,
                                client_node: s.client_node,
                                requests: s.stats.requests.load(Ordering::Relaxed),
                                env_steps: s.stats.env_steps.load(Ordering::Relaxed),
                                age_seconds: s.opened.elapsed().as_secs_f64(),
                            })
                            .collect(),
                    },
                    Request::Close { session } => match sessions.get(&session) {
                        Some(s) if s.client_node != env.client_node => error(
                            ErrorKind::Server,
                            format!("session {session} belongs to another client (pid {})", s.client_pid),
                        ),
                        Some(_) => {
                            if let Some(mut s) = sessions.remove(&session) {
                                s.stop();
                            }
                            log::info("session_closed", &[("session", &session), ("reason", &"client closed it")]);
                            Reply::Closed
                        }
                        None => error(ErrorKind::Server, format!("no session {session} on this server")),
                    },
                    Request::Open(req) => {
                        if sessions.len() >= opts.max_sessions {
                            error(
                                ErrorKind::Server,
                                format!(
                                    "too many sessions: this server allows {} at once (--max-sessions)",
                                    opts.max_sessions
                                ),
                            )
                        } else if sessions.values().filter(|s| s.client_pid == env.client_pid).count()
                            >= opts.max_sessions_per_client
                        {
                            error(
                                ErrorKind::Server,
                                format!(
                                    "too many sessions for this client (pid {}): this server allows {} per client \
                                     (--max-sessions-per-client); close one first",
                                    env.client_pid, opts.max_sessions_per_client
                                ),
                            )
                        } else if req.num_envs > opts.max_envs {
                            error(
                                ErrorKind::Config,
                                format!(
                                    "num_envs: this server allows at most {} envs per session (--max-envs), got {}",
                                    opts.max_envs, req.num_envs
                                ),
                            )
                        } else {
                            let id = next_id;
                            next_id += 1;
                            let used: u64 = sessions.values().map(|s| s.memory).sum();
                            let room = opts.max_memory.map(|m| (m, used));
                            match open_session(&opts.name, pid, server_node, id, &req, pool.clone(), room) {
                                Ok((info, handle_parts, memory)) => {
                                    let (stop, stats, thread) = handle_parts;
                                    log::info(
                                        "session_opened",
                                        &[
                                            ("session", &id),
                                            ("env_id", &req.env_id),
                                            ("num_envs", &req.num_envs),
                                            ("seed", &req.seed),
                                            ("autoreset_mode", &req.autoreset_mode),
                                            ("client_pid", &env.client_pid),
                                        ],
                                    );
                                    sessions.insert(
                                        id,
                                        SessionHandle {
                                            stop,
                                            stats,
                                            thread: Some(thread),
                                            env_id: req.env_id.clone(),
                                            num_envs: req.num_envs,
                                            client_pid: env.client_pid,
                                            client_node: env.client_node,
                                            opened: Instant::now(),
                                            memory,
                                        },
                                    );
                                    Reply::Opened(Box::new(info))
                                }
                                Err((kind, message)) => {
                                    log::warn("session_refused", &[("env_id", &req.env_id), ("reason", &message)]);
                                    error(kind, message)
                                }
                            }
                        }
                    }
                },
            };
            let bytes = serde_json::to_vec(&ReplyEnvelope {
                protocol: PROTOCOL_VERSION,
                server_version: env!("CARGO_PKG_VERSION").into(),
                reply,
                nonce,
            })
            .expect("replies serialize");
            send_reply(active, &bytes);
            replies.remember(client_node, nonce, bytes);
        }
        if last_sweep.elapsed() >= SWEEP_EVERY {
            last_sweep = Instant::now();
            let nodes = sweep(&mut sessions);
            replies.forget_all_but(&nodes);
        }
        if !handled {
            std::thread::sleep(CONTROL_POLL);
        }
    }
    log::info("server_stopping", &[("sessions", &sessions.len())]);
    for (id, mut s) in std::mem::take(&mut sessions) {
        s.stop();
        log::info("session_closed", &[("session", &id), ("reason", &"server shutdown")]);
    }
    drop(server);
    drop(ctl);
    drop(node);
    log::info("server_stopped", &[("name", &opts.name)]);
    Ok(())
}

fn error(kind: ErrorKind, message: String) -> Reply {
    Reply::Error { kind, message }
}

type ControlRequest = iceoryx2::active_request::ActiveRequest<Svc, [u8], (), [u8], ()>;

/// Sends a control reply (a failure is logged: the client's wait then ends as the server's
/// dropping of the request, which it resends while the server lives).
fn send_reply(active: ControlRequest, bytes: &[u8]) {
    let sent = active
        .loan_slice_uninit(bytes.len())
        .map_err(|e| format!("{e:?}"))
        .and_then(|s| s.write_from_slice(bytes).send().map_err(|e| format!("{e:?}")));
    if let Err(e) = sent {
        log::warn("control_reply_failed", &[("error", &e)]);
    }
}

/// The last control reply sent to each client node, by the request's nonce: a client whose
/// reply was lost in transit sends the same request again (`client::Control::exchange`) and
/// gets this reply, so that an `Open` or a `Close` is done once. One entry per live client node
/// (a node has one request open at a time); entries of nodes no longer alive are dropped at
/// each sweep.
#[derive(Default)]
struct ReplyCache {
    last: BTreeMap<u128, (u64, Vec<u8>)>,
}

impl ReplyCache {
    /// The reply already sent for this request, if it is a repeat.
    fn repeated(&self, client_node: u128, nonce: u64) -> Option<&[u8]> {
        if nonce == 0 {
            return None;
        }
        self.last.get(&client_node).filter(|(n, _)| *n == nonce).map(|(_, b)| b.as_slice())
    }

    fn remember(&mut self, client_node: u128, nonce: u64, bytes: Vec<u8>) {
        if nonce != 0 {
            self.last.insert(client_node, (nonce, bytes));
        }
    }

    /// Drops the entries of nodes not alive in `nodes`.
    fn forget_all_but(&mut self, nodes: &[(u128, Liveness)]) {
        self.last.retain(|id, _| nodes.iter().any(|(n, l)| n == id && *l == Liveness::Alive));
    }
}

/// Closes the sessions whose client died or went away, or whose thread ended, and removes
/// the resources of dead nodes; returns the nodes it found.
fn sweep(sessions: &mut BTreeMap<u64, SessionHandle>) -> Vec<(u128, Liveness)> {
    let nodes = ipc::all_nodes();
    // A dead node anywhere (a client killed with or without a session open, between its
    // sessions or while connecting) leaves its shared memory behind: removed at once.
    let any_dead = nodes.iter().any(|(_, l)| *l == Liveness::Dead);
    let gone: Vec<(u64, &'static str)> = sessions
        .iter()
        .filter_map(|(&id, s)| {
            if s.stats.finished.load(Ordering::SeqCst) {
                return Some((id, "its thread ended"));
            }
            match nodes.iter().find(|(n, _)| *n == s.client_node).map(|(_, l)| *l) {
                Some(Liveness::Alive) => None,
                Some(Liveness::Dead) => Some((id, "the client process died")),
                _ => Some((id, "the client went away without closing it")),
            }
        })
        .collect();
    for (id, reason) in gone {
        if let Some(mut s) = sessions.remove(&id) {
            s.stop();
            log::warn("session_closed", &[("session", &id), ("client_pid", &s.client_pid), ("reason", &reason)]);
        }
    }
    if any_dead {
        let n = ipc::remove_stale_resources();
        log::info("stale_resources_removed", &[("nodes", &n)]);
    }
    nodes
}

/// The pid of the running server named `name`, asking it over its control service.
fn running_server_pid(name: &str) -> Option<u32> {
    let c = crate::client::Control::connect(name, Duration::from_millis(500)).ok()?;
    match c.request(Request::Ping).ok()? {
        Reply::Pong { pid, .. } => Some(pid),
        _ => None,
    }
}

type SessionParts = (Arc<AtomicBool>, Arc<SessionStats>, JoinHandle<()>);

/// Builds the batch, starts the session thread and waits until its services exist.
fn open_session(
    server_name: &str,
    pid: u32,
    server_node: u128,
    id: u64,
    req: &OpenRequest,
    pool: Option<Arc<SpinPool>>,
    budget: Option<(u64, u64)>,
) -> Result<(SessionInfo, SessionParts, u64), (ErrorKind, String)> {
    let mode: AutoresetMode = req.autoreset_mode.parse().map_err(|e: String| (ErrorKind::Config, e))?;
    if req.num_envs == 0 {
        return Err((ErrorKind::Config, "num_envs: expected an integer >= 1, got 0".into()));
    }
    if !(1..=256).contains(&req.max_in_flight) {
        return Err((ErrorKind::Config, format!("max_in_flight: expected 1 to 256, got {}", req.max_in_flight)));
    }
    let table: toml::Table =
        req.config_toml.parse().map_err(|e| (ErrorKind::Config, format!("config: not valid TOML: {e}")))?;
    // Small batches step in the session thread alone: waking the pool's workers costs more
    // than they save, and their spinning would take cores from the trainers.
    let threads = match pool {
        Some(p) if req.num_envs >= POOL_MIN_ENVS => Threads::Shared(p),
        _ => Threads::Own(Some(1)),
    };
    let batch = AnyBatch::build(&req.env_id, &table, req.num_envs, req.seed, mode, threads).map_err(|e| match e {
        BuildError::UnknownId(m) => (ErrorKind::Config, m),
        BuildError::Config(c) => (ErrorKind::Config, c.to_string()),
        BuildError::Batch(b @ BatchError::OutOfMemory { .. }) => (ErrorKind::Memory, b.to_string()),
        BuildError::Batch(b) => (ErrorKind::Config, b.to_string()),
        other => (ErrorKind::Config, other.to_string()),
    })?;
    let spec = batch.spec();
    let readout =
        spec.state_names.len().max(spec.param_names.len()).max(spec.metric_names.len()).max(spec.controller.dim());
    let layout = Layout::new(req.num_envs, spec.obs_dim(), spec.action_dim(), spec.metric_names.len(), readout);
    let entries = |v: &[env_core::tasks::SpaceEntry]| {
        v.iter()
            .map(|e| EntryInfo {
                name: e.name.clone(),
                unit: e.unit.into(),
                low: e.low,
                high: e.high,
                doc: e.doc.clone(),
            })
            .collect()
    };
    let spec_info = SpecInfo {
        env_id: batch.env_id().into(),
        num_envs: req.num_envs,
        observation: entries(&spec.observation),
        action: entries(&spec.action),
        state_names: spec.state_names.clone(),
        param_names: spec.param_names.clone(),
        metric_names: spec.metric_names.clone(),
        end_reasons: spec
            .end_reasons()
            .into_iter()
            .map(|(n, k, d)| (n.to_string(), k.to_string(), d.to_string()))
            .collect(),
        max_episode_steps: spec.max_episode_steps,
        control_period: spec.control_period,
        num_threads: batch.num_threads(),
        autoreset_mode: mode.name().into(),
        config_toml: toml::to_string(&table).unwrap_or_default(),
        controller: ControllerInfo::of(spec),
        discrete_actions: match spec.action_kind {
            env_core::tasks::ActionKind::Discrete(n) => Some(n),
            env_core::tasks::ActionKind::Continuous => None,
        },
    };
    check_shared_memory(&layout, req.max_in_flight)?;
    let memory = batch.memory_bytes() + ipc::session_shm_bytes(&layout, req.max_in_flight);
    if let Some((limit, used)) = budget
        && used + memory > limit
    {
        return Err((
            ErrorKind::Memory,
            format!(
                "the server's memory budget (--max-memory {}): this session ({} envs of {}) needs about {}, \
                 and the open sessions use {} of it",
                human_bytes(limit),
                req.num_envs,
                req.env_id,
                human_bytes(memory),
                human_bytes(used)
            ),
        ));
    }
    let (act_service, obs_service) = session_services(server_name, pid, id);
    let info = SessionInfo {
        session: id,
        act_service: act_service.clone(),
        obs_service: obs_service.clone(),
        server_node,
        server_pid: pid,
        spec: spec_info,
        layout,
        act_bytes: layout.act_bytes(),
    };
    let stop = Arc::new(AtomicBool::new(false));
    let stats = Arc::new(SessionStats::default());
    let (ready_tx, ready_rx) = mpsc::channel::<Result<(), String>>();
    let (stop2, stats2, in_flight) = (stop.clone(), stats.clone(), req.max_in_flight);
    let node_name = format!("wheelgym-{server_name}-session-{id}");
    let thread = std::thread::Builder::new()
        .name(format!("session-{id}"))
        .spawn(move || {
            let run = || -> Result<(), String> {
                let node = ipc::node(&node_name)?;
                let act = ipc::act_channel(&node, &act_service, true, false, layout.act_bytes(), in_flight)?;
                let obs = ipc::obs_channel(&node, &obs_service, true, true, layout.total, in_flight)?;
                let _ = ready_tx.send(Ok(()));
                let mut s = Session {
                    batch,
                    layout,
                    publisher: obs.publisher.expect("publishing side"),
                    notifier: obs.notifier.expect("publishing side"),
                    initialized: Vec::new(),
                    stats: stats2.clone(),
                    staged: Vec::new(),
                    evaluation: None,
                };
                let sub = act.subscriber.expect("receiving side");
                let listener = act.listener.expect("receiving side");
                let mut budget = ipc::SpinBudget::new(SESSION_SPIN);
                loop {
                    let got = ipc::wait_for(
                        || sub.receive().map_err(|e| Wake::Failed(format!("receive failed: {e:?}"))),
                        &listener,
                        budget.spin(),
                        SESSION_SLICE,
                        || if stop2.load(Ordering::SeqCst) { Err(Wake::Stop) } else { Ok(()) },
                        Wake::Failed,
                    );
                    match got {
                        Ok(sample) => {
                            // The client's think time plus the hand-over: what spinning waits.
                            let think = sample.user_header().think_ns as u64;
                            budget.observe(Duration::from_nanos(think) + ipc::HANDOVER);
                            s.serve(&sample)?
                        }
                        Err(Wake::Stop) => return Ok(()),
                        Err(Wake::Failed(m)) => return Err(m),
                    }
                    if stop2.load(Ordering::SeqCst) {
                        return Ok(());
                    }
                }
            };
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(run));
            match result {
                Ok(Ok(())) => {}
                Ok(Err(e)) => {
                    log::warn("session_failed", &[("session", &id), ("error", &e)]);
                    let _ = ready_tx.send(Err(e));
                }
                Err(_) => log::warn("session_failed", &[("session", &id), ("error", &"panic")]),
            }
            stats2.finished.store(true, Ordering::SeqCst);
        })
        .map_err(|e| (ErrorKind::Server, format!("could not start a session thread: {e}")))?;
    match ready_rx.recv_timeout(Duration::from_secs(10)) {
        Ok(Ok(())) => Ok((info, (stop, stats, thread), memory)),
        Ok(Err(e)) => {
            let _ = thread.join();
            Err((ErrorKind::Server, format!("could not set up the session: {e}")))
        }
        Err(_) => {
            stop.store(true, Ordering::SeqCst);
            Err((ErrorKind::Server, "the session did not come up within 10 s".into()))
        }
    }
}

/// Refuses a session whose step samples would not fit in the shared-memory file system: the
/// kernel would let the segments be created and then kill the server with SIGBUS when it
/// writes their pages.
fn check_shared_memory(layout: &Layout, in_flight: usize) -> Result<(), (ErrorKind, String)> {
    let needed = ipc::session_shm_bytes(layout, in_flight);
    let free = ipc::shm_free_bytes();
    let available = match (free, env_core::batch::memory::available_memory()) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    };
    match available {
        Some(a) if needed > a => Err((
            ErrorKind::Memory,
            format!(
                "the session's shared memory ({} envs, {} bytes per step reply): needs about {}, and {} are free",
                layout.num_envs,
                layout.total,
                human_bytes(needed),
                human_bytes(a)
            ),
        )),
        _ => Ok(()),
    }
}

/// Why a session thread's wait for the next request ended without one.
enum Wake {
    /// The control loop asked the session to stop.
    Stop,
    /// iceoryx2 failed.
    Failed(String),
}

/// A session's batch and its output port, owned by the session thread.
struct Session {
    batch: AnyBatch,
    layout: Layout,
    publisher: ObsPublisher,
    notifier: Notifier<Svc>,
    /// Output samples (by address) whose memory was zeroed once, so that typed views of it
    /// are always of initialized memory.
    initialized: Vec<usize>,
    stats: Arc<SessionStats>,
    /// Values staged by [`ActKind::Stage`] for the controller requests.
    staged: Vec<f64>,
    /// The last [`ActKind::Evaluate`]'s episodes, paged out by [`ActKind::EvaluationPage`].
    evaluation: Option<env_core::tasks::Evaluation>,
}

/// The typed region `[offset, offset + len × size_of::<T>())` of a sample's bytes.
///
/// # Safety
/// `base` is aligned to [`ALIGN`], the region is in bounds, initialized, and not aliased by
/// any other live reference; `T` is valid for any initialized bit pattern written by us
/// (f32, u32, f64, u8, or bool written only as 0/1).
/// The most periods one [`ActKind::Program`] request may ask for.
pub const MAX_PROGRAM_STEPS: usize = 1_000_000;

unsafe fn region<'a, T>(base: *mut u8, offset: usize, len: usize) -> &'a mut [T] {
    // SAFETY: the caller's contract.
    unsafe { std::slice::from_raw_parts_mut(base.add(offset) as *mut T, len) }
}

impl Session {
    /// Answers one request.
    fn serve(&mut self, req: &ActSample) -> Result<(), String> {
        let started = Instant::now();
        let h = *req.user_header();
        let l = self.layout;
        let mut sample = self.publisher.loan_slice_uninit(l.total).map_err(|e| format!("loan failed: {e:?}"))?;
        let base = sample.payload_mut().as_mut_ptr() as *mut u8;
        if !self.initialized.contains(&(base as usize)) {
            // SAFETY: the loaned slice has `total` bytes.
            unsafe { std::ptr::write_bytes(base, 0, l.total) };
            self.initialized.push(base as usize);
        }
        let mut out =
            ObsHeader { seq: h.seq, kind: h.kind, count: h.count, all_envs: h.all_envs, ..Default::default() };
        let result = self.handle(&h, req.payload(), base, &mut out);
        if let Err((code, message)) = result {
            let m = message.as_bytes();
            let len = m.len().min(l.total);
            // SAFETY: in bounds; nothing else references the sample's memory now.
            unsafe { std::ptr::copy_nonoverlapping(m.as_ptr(), base, len) };
            out.status = code;
            out.text_len = len as u32;
            out.count = 0;
        }
        out.service_ns = started.elapsed().as_nanos().min(u32::MAX as u128) as u32;
        *sample.user_header_mut() = out;
        // SAFETY: every byte was zeroed when this sample was first loaned, then written by us.
        let sample = unsafe { sample.assume_init() };
        sample.send().map_err(|e| format!("send failed: {e:?}"))?;
        self.notifier.notify().map_err(|e| format!("notify failed: {e:?}"))?;
        self.stats.requests.fetch_add(1, Ordering::Relaxed);
        Ok(())
    }

    fn handle(
        &mut self,
        h: &ActHeader,
        payload: &[u8],
        base: *mut u8,
        out: &mut ObsHeader,
    ) -> Result<(), (u32, String)> {
        let l = self.layout;
        let n = l.num_envs;
        let kind = ActKind::from_code(h.kind).ok_or((status::SERVER, format!("unknown request kind {}", h.kind)))?;
        let k = h.count as usize;
        let all = h.all_envs == 1;
        let seed = (h.has_seed == 1).then_some(h.seed);
        let ids = |need: usize| -> Result<&[u32], (u32, String)> {
            if all {
                return Ok(&[]);
            }
            let off = l.act_ids_offset();
            if k > n || payload.len() < off + need * 4 {
                return Err((status::ACTION, format!("env_ids: {k} ids for a batch of {n} envs")));
            }
            // SAFETY: the payload is ALIGN-aligned, the region in bounds and initialized by the
            // client; u32 is valid for any bits.
            Ok(unsafe { std::slice::from_raw_parts(payload.as_ptr().add(off) as *const u32, need) })
        };
        match kind {
            ActKind::Step => {
                let rows = if all { n } else { k };
                let ad = l.act_dim;
                if payload.len() < rows * ad * 4 || rows > n {
                    return Err((status::ACTION, format!("actions: expected {rows} rows of {ad}")));
                }
                // SAFETY: aligned, in bounds, initialized by the client.
                let actions = unsafe { std::slice::from_raw_parts(payload.as_ptr() as *const f32, rows * ad) };
                let env_ids = ids(rows)?;
                let (od, md) = (l.obs_dim, l.metric_dim);
                // SAFETY: the regions are disjoint and in bounds (Layout), the memory initialized.
                let bufs = unsafe {
                    StepBuffers {
                        obs: region(base, l.obs, rows * od),
                        rewards: region(base, l.rewards, rows),
                        terminated: region(base, l.terminated, rows),
                        truncated: region(base, l.truncated, rows),
                        final_obs: region(base, l.final_obs, rows * od),
                        end_reason: region(base, l.end_reason, rows),
                        episode_return: region(base, l.episode_return, rows),
                        episode_length: region(base, l.episode_length, rows),
                        final_metrics: region(base, l.final_metrics, rows * md),
                    }
                };
                let r =
                    if all { self.batch.step(actions, bufs) } else { self.batch.step_subset(env_ids, actions, bufs) };
                r.map_err(batch_status)?;
                // SAFETY: as above.
                let reasons: &[u8] = unsafe { region(base, l.end_reason, rows) };
                out.any_ended = reasons.iter().any(|&r| r != 0) as u32;
                if !all {
                    // SAFETY: as above.
                    unsafe { region::<u32>(base, l.env_ids, rows) }.copy_from_slice(env_ids);
                }
                out.count = rows as u32;
                self.stats.env_steps.fetch_add(rows as u64, Ordering::Relaxed);
            }
            ActKind::Reset => {
                let rows = if all { n } else { k };
                let env_ids = ids(rows)?;
                // SAFETY: as above.
                let obs = unsafe { region(base, l.obs, rows * l.obs_dim) };
                let r = if all { self.batch.reset(seed, obs) } else { self.batch.reset_subset(env_ids, seed, obs) };
                r.map_err(batch_status)?;
                if !all {
                    // SAFETY: as above.
                    unsafe { region::<u32>(base, l.env_ids, rows) }.copy_from_slice(env_ids);
                }
                out.count = rows as u32;
            }
            ActKind::State | ActKind::Params | ActKind::Metrics => {
                let spec = self.batch.spec();
                let d = match kind {
                    ActKind::State => spec.state_names.len(),
                    ActKind::Params => spec.param_names.len(),
                    _ => spec.metric_names.len(),
                };
                // SAFETY: the sample holds at least N × readout_dim f64 (Layout::total).
                let v = unsafe { region(base, 0, n * d) };
                match kind {
                    ActKind::State => self.batch.state(v),
                    ActKind::Params => self.batch.params(v),
                    _ => self.batch.metrics(v),
                }
                .map_err(batch_status)?;
                out.count = n as u32;
            }
            ActKind::Baseline => {
                // SAFETY: the sample holds at least N × act_dim f64.
                let v = unsafe { region(base, 0, n * l.act_dim) };
                self.batch.baseline_actions(v).map_err(batch_status)?;
                out.count = n as u32;
            }
            ActKind::Linearize => {
                let len = h.extra as usize;
                let about = payload
                    .get(..len)
                    .and_then(|b| std::str::from_utf8(b).ok())
                    .ok_or_else(|| (status::CONFIG, "linearize: the operating point is not UTF-8 text".to_string()))?;
                let speed = (h.has_seed == 1).then(|| f64::from_bits(h.seed));
                let model = self.batch.linearize_env(k, about, speed).map_err(|e| (status::CONFIG, e))?;
                let reply = serde_json::json!({ "equilibria": self.batch.equilibria(), "model": model });
                let text = serde_json::to_vec(&reply).expect("models serialize");
                if text.len() > l.total {
                    return Err((status::SERVER, format!("the model ({} bytes) exceeds the reply", text.len())));
                }
                // SAFETY: in bounds.
                unsafe { std::ptr::copy_nonoverlapping(text.as_ptr(), base, text.len()) };
                out.text_len = text.len() as u32;
            }
            ActKind::Program => {
                let bytes = payload.get(..h.extra as usize).filter(|b| b.len() == 16);
                let bytes =
                    bytes.ok_or_else(|| (status::CONFIG, "program: a payload of steps and first".to_string()))?;
                let word = |i: usize| u64::from_le_bytes(bytes[8 * i..8 * i + 8].try_into().expect("8 bytes"));
                let (steps, first) = (word(0) as usize, word(1) as usize);
                let ad = l.act_dim;
                // At most 10⁶ periods (8 MB of f32 pairs, ~3 h of a 10 ms env): a request is
                // served on its session's thread, so a larger one would only stall that session,
                // but its memory counts against everyone's.
                if !(1..=MAX_PROGRAM_STEPS).contains(&steps) || first >= steps {
                    return Err((
                        status::CONFIG,
                        format!(
                            "program: steps must be in 1..={MAX_PROGRAM_STEPS} and first below them, got {steps}, {first}"
                        ),
                    ));
                }
                if k >= n {
                    return Err((status::CONFIG, format!("env index {k} out of range for {n} envs")));
                }
                // A control request, not the step path: the whole program, then the page.
                let mut all = vec![0.0f32; steps * ad];
                self.batch
                    .program_actions(k, f64::from_bits(h.seed), steps, &mut all)
                    .map_err(|e| (status::CONFIG, e))?;
                let count = (steps - first).min(l.total / (4 * ad));
                // SAFETY: count × ad f32 fit the reply (l.total bytes).
                unsafe { region::<f32>(base, 0, count * ad) }.copy_from_slice(&all[first * ad..(first + count) * ad]);
                out.count = count as u32;
            }
            ActKind::Stage => {
                let total = k;
                if total > n * STAGED_PER_ENV + 1 {
                    return Err((status::CONFIG, format!("stage: {total} values exceed {STAGED_PER_ENV} per env")));
                }
                let offset = h.seed as usize;
                let bytes = payload.get(..h.extra as usize).filter(|b| b.len() % 8 == 0);
                let bytes =
                    bytes.ok_or_else(|| (status::CONFIG, "stage: a payload of whole f64 values".to_string()))?;
                if offset == 0 {
                    self.staged.clear();
                    self.staged.resize(total, 0.0);
                }
                let values = bytes.len() / 8;
                let end = offset.checked_add(values).filter(|&e| self.staged.len() == total && e <= total);
                let Some(end) = end else {
                    return Err((status::CONFIG, format!("stage: values {offset}..{offset}+{values} of {total}")));
                };
                let offset = end - values;
                for (d, c) in self.staged[offset..end].iter_mut().zip(bytes.chunks_exact(8)) {
                    *d = f64::from_le_bytes(c.try_into().expect("8 bytes"));
                }
            }
            ActKind::SetGains => {
                let staged = std::mem::take(&mut self.staged);
                let r = self.batch.set_gains(&staged);
                self.staged = staged;
                r.map_err(batch_status)?;
            }
            ActKind::Gains => {
                let kdim = self.batch.spec().controller.dim();
                // SAFETY: the sample holds at least N × controller dim f64 (Layout's read-outs).
                let v = unsafe { region(base, 0, n * kdim) };
                self.batch.gains(v).map_err(batch_status)?;
                out.count = n as u32;
            }
            ActKind::ControllerActions | ActKind::Evaluate => {
                let args = payload
                    .get(..h.extra as usize)
                    .and_then(ControlArgs::from_bytes)
                    .ok_or_else(|| (status::CONFIG, "controller request: malformed arguments".to_string()))?;
                let speed = (args.has_speed == 1).then_some(args.speed);
                let controller = match args.controller {
                    ControlArgs::BASELINE => Controller::Baseline,
                    ControlArgs::GAINS => Controller::Gains(&self.staged),
                    ControlArgs::STATE_FEEDBACK => Controller::StateFeedback { gains: &self.staged, speed },
                    c => return Err((status::CONFIG, format!("controller request: unknown controller code {c}"))),
                };
                if kind == ActKind::ControllerActions {
                    // SAFETY: the sample holds at least N × act_dim f64.
                    let v = unsafe { region(base, 0, n * l.act_dim) };
                    self.batch.controller_actions(&controller, v).map_err(batch_status)?;
                    out.count = n as u32;
                } else {
                    let scenarios = (args.scenarios > 0).then_some(args.scenarios as usize);
                    let e = self.batch.evaluate(&controller, k, h.seed, scenarios).map_err(batch_status)?;
                    self.stats.env_steps.fetch_add(e.env_steps, Ordering::Relaxed);
                    // SAFETY: in bounds (the sample has at least TEXT_MAX_BYTES).
                    let v: &mut [u64] = unsafe { region(base, 0, 2) };
                    v.copy_from_slice(&[e.env_steps, e.returns.len() as u64]);
                    self.evaluation = Some(e);
                }
            }
            ActKind::EvaluationPage => {
                let e = self
                    .evaluation
                    .as_ref()
                    .ok_or_else(|| (status::ENV, "evaluation page: no evaluation has run".to_string()))?;
                let md = l.metric_dim;
                let (first, records) = (h.seed as usize, k);
                let total = e.returns.len();
                let ([r0, l0, e0, m0], used) = page_layout(records, md);
                if first > total || records > total - first || used > l.total {
                    return Err((status::CONFIG, format!("evaluation page: records {first}..+{records} of {total}")));
                }
                let rows = first..first + records;
                // SAFETY: the regions are disjoint and in bounds (page_layout, checked above).
                unsafe {
                    region::<f32>(base, r0, records).copy_from_slice(&e.returns[rows.clone()]);
                    region::<u32>(base, l0, records).copy_from_slice(&e.lengths[rows.clone()]);
                    region::<u8>(base, e0, records).copy_from_slice(&e.end_reasons[rows.clone()]);
                    region::<f64>(base, m0, records * md)
                        .copy_from_slice(&e.metrics[first * md..(first + records) * md]);
                }
                out.count = records as u32;
            }
            ActKind::Scene => {
                let scene = self
                    .batch
                    .scene(k)
                    .ok_or_else(|| (status::CONFIG, format!("env index {k} out of range for {n} envs")))?;
                let text = serde_json::to_vec(&scene).expect("scenes serialize");
                if text.len() > l.total {
                    return Err((status::SERVER, format!("the scene ({} bytes) exceeds the reply", text.len())));
                }
                // SAFETY: in bounds.
                unsafe { std::ptr::copy_nonoverlapping(text.as_ptr(), base, text.len()) };
                out.text_len = text.len() as u32;
            }
        }
        Ok(())
    }
}

fn batch_status(e: BatchError) -> (u32, String) {
    let code = match e {
        BatchError::InvalidAction { .. }
        | BatchError::InvalidChoice { .. }
        | BatchError::BufferSize { .. }
        | BatchError::EnvIds(_) => status::ACTION,
        BatchError::NeedsReset { .. } => status::ENV,
        BatchError::Invalid(_) | BatchError::Controller(_) => status::CONFIG,
        _ => status::SERVER,
    };
    (code, e.to_string())
}
