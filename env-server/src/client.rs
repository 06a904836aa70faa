//! The client side: the control channel and a session's step channels, as the Python
//! extension (and Rust programs and tests) use them. Every wait has a timeout and checks
//! that the server is still alive, so a dead server is an error within a second, not a hang.

use crate::ipc::{self, ActPublisher, Liveness, ObsSample, ObsSubscriber, Svc};
use crate::protocol::*;
use iceoryx2::port::client::Client as RrClient;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use std::time::{Duration, Instant};

/// How long a blocked wait sleeps before checking the server's liveness.
pub const LIVENESS_SLICE: Duration = Duration::from_millis(100);
/// How many times a control request whose reply was lost goes again (see `Control::exchange`).
pub const CONTROL_RESENDS: u32 = 3;
/// The longest a client spins for a reply before sleeping (when replies usually come within
/// half of it; see [`ipc::SpinBudget`]).
pub const CLIENT_SPIN: Duration = Duration::from_micros(200);

/// Why a client call failed.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClientError {
    /// No server of that name runs.
    #[error("{0}")]
    NoServer(String),
    /// The server refused the request (the kind says which exception).
    #[error("{message}")]
    Refused {
        /// The kind of refusal.
        kind: ErrorKind,
        /// What was wrong.
        message: String,
    },
    /// The server died or went away.
    #[error("{0}")]
    ServerGone(String),
    /// No answer in time.
    #[error("{0}")]
    Timeout(String),
    /// iceoryx2 failed, or the protocol was violated.
    #[error("{0}")]
    Ipc(String),
    /// The caller misused the session (e.g. more requests in flight than declared).
    #[error("{0}")]
    Usage(String),
    /// The interrupt check (see [`Session::set_interrupt_check`]) abandoned a wait.
    #[error("interrupted while waiting for the server")]
    Interrupted,
}

/// The control channel of one server.
pub struct Control {
    node: Node<Svc>,
    client: RrClient<Svc, [u8], (), [u8], ()>,
    name: String,
    timeout: Duration,
}

impl Control {
    /// Connects to the server `name`; fails with [`ClientError::NoServer`] when none runs.
    pub fn connect(name: &str, timeout: Duration) -> Result<Self, ClientError> {
        check_server_name(name).map_err(ClientError::Usage)?;
        let node = ipc::node(&format!("wheelgym-client-{}", std::process::id())).map_err(ClientError::Ipc)?;
        let ctl = control_service(name);
        let sn: ServiceName = ctl.as_str().try_into().map_err(|e| ClientError::Ipc(format!("{e:?}")))?;
        let no_server = || {
            ClientError::NoServer(format!(
                "no wheelgym server named `{name}` is running (start one with `env-server serve --name {name}`, \
                 or pass server=None to start a private one)"
            ))
        };
        let svc = node.service_builder(&sn).request_response::<[u8], [u8]>().open().map_err(|_| no_server())?;
        let client = svc
            .client_builder()
            .initial_max_slice_len(CONTROL_MAX_BYTES)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| ClientError::Ipc(format!("could not create a control client: {e:?}")))?;
        if svc.dynamic_config().number_of_servers() == 0 {
            return Err(no_server());
        }
        Ok(Control { node, client, name: name.into(), timeout })
    }

    /// This client's node.
    pub fn node(&self) -> &Node<Svc> {
        &self.node
    }

    /// The server name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Sends `request` and waits for the reply; a refusal is [`ClientError::Refused`].
    pub fn request(&self, request: Request) -> Result<Reply, ClientError> {
        self.request_as(PROTOCOL_VERSION, request)
    }

    /// [`Control::request`] claiming protocol version `protocol` (for testing the handshake).
    pub fn request_as(&self, protocol: u32, request: Request) -> Result<Reply, ClientError> {
        let nonce = next_nonce(self.node.id().value());
        let env =
            Envelope { protocol, client_pid: std::process::id(), client_node: self.node.id().value(), request, nonce };
        let bytes = serde_json::to_vec(&env).expect("requests serialize");
        if bytes.len() > CONTROL_MAX_BYTES {
            return Err(ClientError::Usage(format!(
                "request of {} bytes exceeds the control channel's {CONTROL_MAX_BYTES} (is the config that large?)",
                bytes.len()
            )));
        }
        self.exchange(&bytes, Some(nonce))
    }

    /// Sends `bytes` as a control request as they are, and waits for the reply (any reply):
    /// for testing how the server answers malformed, truncated, oversized or forged requests.
    pub fn request_bytes(&self, bytes: &[u8]) -> Result<Reply, ClientError> {
        self.exchange(bytes, None)
    }

    /// Sends `bytes` and waits for the reply whose nonce is `nonce` (any reply when None),
    /// ignoring others.
    ///
    /// When the server drops the request without its reply reaching us while it still runs
    /// (iceoryx2 0.10 can route a reply to the port slot of a client killed before us), the
    /// same request goes again, up to [`CONTROL_RESENDS`] times: the server answers a
    /// repeated nonce with its first reply without acting twice (see `server::ReplyCache`).
    fn exchange(&self, bytes: &[u8], nonce: Option<u64>) -> Result<Reply, ClientError> {
        let start = Instant::now();
        let mut resends = 0;
        'send: loop {
            let pending = self
                .client
                .loan_slice_uninit(bytes.len())
                .map_err(|e| ClientError::Ipc(format!("{e:?}")))?
                .write_from_slice(bytes)
                .send()
                .map_err(|e| ClientError::Ipc(format!("could not send the request: {e:?}")))?;
            let mut last_check = Instant::now();
            loop {
                if let Some(r) = pending.receive().map_err(|e| ClientError::Ipc(format!("{e:?}")))? {
                    let reply: ReplyEnvelope = serde_json::from_slice(r.payload())
                        .map_err(|e| ClientError::Ipc(format!("malformed reply from the server: {e}")))?;
                    if nonce.is_some_and(|n| reply.nonce != n) {
                        // Another request's reply (see `Envelope::nonce`): not ours.
                        continue;
                    }
                    if reply.protocol != PROTOCOL_VERSION {
                        return Err(ClientError::Refused {
                            kind: ErrorKind::Server,
                            message: format!(
                                "protocol mismatch: the server speaks wheelgym protocol {} (wheelgym {}), this client {}",
                                reply.protocol, reply.server_version, PROTOCOL_VERSION
                            ),
                        });
                    }
                    return match reply.reply {
                        Reply::Error { kind, message } => Err(ClientError::Refused { kind, message }),
                        other => Ok(other),
                    };
                }
                if last_check.elapsed() >= LIVENESS_SLICE {
                    last_check = Instant::now();
                    if !pending.is_connected() {
                        if nonce.is_some() && resends < CONTROL_RESENDS && ipc::server_alive(&self.name) {
                            resends += 1;
                            continue 'send;
                        }
                        return Err(ClientError::ServerGone(format!("the server `{}` went away", self.name)));
                    }
                }
                if start.elapsed() >= self.timeout {
                    return Err(ClientError::Timeout(format!(
                        "the server `{}` did not answer within {:.1} s",
                        self.name,
                        self.timeout.as_secs_f64()
                    )));
                }
                std::thread::sleep(Duration::from_micros(50));
            }
        }
    }

    /// Lists the server's sessions.
    pub fn list(&self) -> Result<Vec<SessionSummary>, ClientError> {
        match self.request(Request::List)? {
            Reply::Sessions { sessions } => Ok(sessions),
            other => Err(ClientError::Ipc(format!("unexpected reply {other:?}"))),
        }
    }
}

/// A request to send on a session's step channel.
#[derive(Clone, Copy, Debug)]
pub struct Ask<'a> {
    /// What.
    pub kind: ActKind,
    /// Actions (`[K × action_dim]`), for a step.
    pub actions: &'a [f32],
    /// The envs concerned; `None` for all of them in order.
    pub env_ids: Option<&'a [u32]>,
    /// The seed of a reset.
    pub seed: Option<u64>,
    /// For a scene, a linear model or a program: the env index; for a stage, the staging buffer's length;
    /// for an evaluation, the episodes per env; for an evaluation page, its records.
    pub index: u32,
    /// For a linear model: the operating point's name, sent as the payload's bytes; for a
    /// stage, the values' bytes; for controller requests, their [`ControlArgs`].
    pub text: &'a [u8],
}

impl Ask<'_> {
    /// A request of `kind` about every env, without actions.
    pub fn of(kind: ActKind) -> Ask<'static> {
        Ask { kind, actions: &[], env_ids: None, seed: None, index: 0, text: &[] }
    }
}

/// An open session: its batch lives in the server; this steps it.
pub struct Session {
    control: Control,
    info: SessionInfo,
    publisher: ActPublisher,
    notifier: Notifier<Svc>,
    subscriber: ObsSubscriber,
    listener: Listener<Svc>,
    /// Publishers on the outputs service: 0 once the server dropped the session.
    obs_publishers: Box<dyn Fn() -> usize>,
    next_seq: u64,
    in_flight: usize,
    max_in_flight: usize,
    timeout: Duration,
    closed: bool,
    budget: ipc::SpinBudget,
    received_at: Instant,
    may_spin: bool,
    interrupt: Option<Box<dyn FnMut() -> bool>>,
    /// Replies still to come for interrupted waits, discarded on arrival.
    abandoned: usize,
}

impl Session {
    /// Opens a session on the server `name`.
    pub fn open(name: &str, req: OpenRequest, timeout: Duration) -> Result<Self, ClientError> {
        let max_in_flight = req.max_in_flight;
        let control = Control::connect(name, timeout.max(Duration::from_secs(10)))?;
        let info = match control.request(Request::Open(req))? {
            Reply::Opened(info) => *info,
            other => return Err(ClientError::Ipc(format!("unexpected reply {other:?}"))),
        };
        let node = control.node();
        let act = ipc::act_channel(node, &info.act_service, false, true, info.act_bytes, max_in_flight)
            .map_err(ClientError::Ipc)?;
        let obs = ipc::obs_channel(node, &info.obs_service, false, false, info.layout.total, max_in_flight)
            .map_err(ClientError::Ipc)?;
        let may_spin_threads = info.spec.num_threads;
        let publisher = act.publisher.expect("publishing side");
        let subscriber = obs.subscriber.expect("receiving side");
        publisher.update_connections().map_err(|e| ClientError::Ipc(format!("{e:?}")))?;
        Ok(Session {
            control,
            info,
            publisher,
            notifier: act.notifier.expect("publishing side"),
            subscriber,
            listener: obs.listener.expect("receiving side"),
            obs_publishers: obs.publishers,
            next_seq: 1,
            in_flight: 0,
            max_in_flight,
            timeout,
            closed: false,
            budget: ipc::SpinBudget::new(CLIENT_SPIN),
            received_at: Instant::now(),
            may_spin: may_spin_threads < std::thread::available_parallelism().map_or(1, |n| n.get()),
            interrupt: None,
            abandoned: 0,
        })
    }

    /// What the server said about the session.
    pub fn info(&self) -> &SessionInfo {
        &self.info
    }

    /// The control channel.
    pub fn control(&self) -> &Control {
        &self.control
    }

    /// Requests sent and not yet received.
    pub fn in_flight(&self) -> usize {
        self.in_flight
    }

    /// Sends a request; its reply comes from [`Session::recv`], in order.
    pub fn send(&mut self, ask: Ask<'_>) -> Result<u64, ClientError> {
        if self.closed {
            return Err(ClientError::Usage("the session is closed".into()));
        }
        self.drain_abandoned()?;
        if self.in_flight >= self.max_in_flight {
            return Err(ClientError::Usage(format!(
                "{} requests already in flight (the most this env was opened for); recv() first",
                self.in_flight
            )));
        }
        let l = self.info.layout;
        let count = match (ask.kind, ask.env_ids) {
            (
                ActKind::Scene
                | ActKind::Linearize
                | ActKind::Stage
                | ActKind::Evaluate
                | ActKind::EvaluationPage
                | ActKind::Program,
                _,
            ) => ask.index,
            (_, Some(ids)) => ids.len() as u32,
            (_, None) => l.num_envs as u32,
        };
        let mut sample = self
            .publisher
            .loan_slice_uninit(self.info.act_bytes)
            .map_err(|e| ClientError::Ipc(format!("could not loan an action sample: {e:?}")))?;
        let seq = self.next_seq;
        *sample.user_header_mut() = ActHeader {
            seq,
            seed: ask.seed.unwrap_or(0),
            kind: ask.kind as u32,
            count,
            all_envs: ask.env_ids.is_none() as u32,
            has_seed: ask.seed.is_some() as u32,
            extra: ask.text.len() as u32,
            think_ns: self.received_at.elapsed().as_nanos().min(u32::MAX as u128) as u32,
        };
        let payload = sample.payload_mut();
        let base = payload.as_mut_ptr() as *mut u8;
        let a = std::mem::size_of_val(ask.actions);
        assert!(a <= l.act_ids_offset(), "actions larger than the session's batch");
        if ask.text.len() > l.act_ids_offset() || (!ask.text.is_empty() && a > 0) {
            return Err(ClientError::Usage(format!(
                "a request text of {} bytes does not fit the session's {}-byte action region",
                ask.text.len(),
                l.act_ids_offset()
            )));
        }
        // SAFETY: in bounds (checked above; ids fit by Layout::act_bytes for ≤ N ids); the
        // sample's bytes are ours until sent.
        unsafe {
            std::ptr::copy_nonoverlapping(ask.actions.as_ptr() as *const u8, base, a);
            std::ptr::copy_nonoverlapping(ask.text.as_ptr(), base, ask.text.len());
            if let Some(ids) = ask.env_ids {
                if ids.len() > l.num_envs {
                    return Err(ClientError::Usage(format!("{} env ids for {} envs", ids.len(), l.num_envs)));
                }
                std::ptr::copy_nonoverlapping(ids.as_ptr() as *const u8, base.add(l.act_ids_offset()), ids.len() * 4);
            }
        }
        // SAFETY: the server reads only the bytes written above (actions or text, ids).
        self.dispatch(unsafe { sample.assume_init() })
    }

    /// Sends a request with the header `header` as given (but for its sequence number, the
    /// session's next) and `payload` copied to the start of the sample (cut to its size):
    /// for testing how the server answers malformed requests on a session's step channel.
    /// Its reply comes from [`Session::recv`].
    pub fn send_raw(&mut self, header: ActHeader, payload: &[u8]) -> Result<u64, ClientError> {
        if self.closed || self.in_flight >= self.max_in_flight {
            return Err(ClientError::Usage("the session is closed or has its requests in flight".into()));
        }
        let mut sample = self
            .publisher
            .loan_slice_uninit(self.info.act_bytes)
            .map_err(|e| ClientError::Ipc(format!("could not loan an action sample: {e:?}")))?;
        let seq = self.next_seq;
        *sample.user_header_mut() = ActHeader { seq, ..header };
        let bytes = sample.payload_mut();
        for (d, s) in bytes.iter_mut().zip(payload.iter().chain(std::iter::repeat(&0))) {
            d.write(*s);
        }
        // SAFETY: every byte of the payload was written above.
        self.dispatch(unsafe { sample.assume_init() })
    }

    /// Sends a written request sample (numbered `next_seq`), wakes the server and counts it
    /// in flight; its sequence number.
    fn dispatch(&mut self, sample: iceoryx2::sample_mut::SampleMut<Svc, [u8], ActHeader>) -> Result<u64, ClientError> {
        sample.send().map_err(|e| ClientError::Ipc(format!("could not send the request: {e:?}")))?;
        self.notifier.notify().map_err(|e| ClientError::Ipc(format!("could not notify the server: {e:?}")))?;
        let seq = self.next_seq;
        self.next_seq += 1;
        self.in_flight += 1;
        Ok(seq)
    }

    /// Sets a check run on every wait slice (100 ms) while a reply is awaited: returning true
    /// abandons the wait with [`ClientError::Interrupted`] (the Python extension checks for
    /// Ctrl-C there). The abandoned replies are discarded when they arrive.
    pub fn set_interrupt_check(&mut self, check: Box<dyn FnMut() -> bool>) {
        self.interrupt = Some(check);
    }

    /// Waits for the next sample, whatever request it answers.
    fn wait_reply(&mut self) -> Result<ObsSample, ClientError> {
        let start = Instant::now();
        let (server_node, server_pid, timeout) = (self.info.server_node, self.info.server_pid, self.timeout);
        // Spin only when the server's stepping leaves a core free for it.
        let spin = if self.may_spin { self.budget.spin() } else { Duration::ZERO };
        let publishers = &self.obs_publishers;
        let interrupt = &mut self.interrupt;
        let sample = ipc::wait_for(
            || self.subscriber.receive().map_err(|e| ClientError::Ipc(format!("receive failed: {e:?}"))),
            &self.listener,
            spin,
            LIVENESS_SLICE,
            || {
                if interrupt.as_mut().is_some_and(|check| check()) {
                    return Err(ClientError::Interrupted);
                }
                match ipc::liveness(server_node) {
                    Liveness::Alive if publishers() == 0 => Err(ClientError::ServerGone(format!(
                        "the wheelgym server (pid {server_pid}) closed this session (see its log)"
                    ))),
                    Liveness::Alive if start.elapsed() < timeout => Ok(()),
                    Liveness::Alive => Err(ClientError::Timeout(format!(
                        "the server (pid {server_pid}) did not answer within {:.1} s",
                        timeout.as_secs_f64()
                    ))),
                    Liveness::Dead => Err(ClientError::ServerGone(format!(
                        "the wheelgym server (pid {server_pid}) died; its session is lost"
                    ))),
                    Liveness::Gone => {
                        Err(ClientError::ServerGone(format!("the wheelgym server (pid {server_pid}) shut down")))
                    }
                }
            },
            ClientError::Ipc,
        );
        match sample {
            Ok(s) => Ok(s),
            Err(e) => {
                match e {
                    ClientError::ServerGone(_) => self.closed = true,
                    // The replies still to come answer requests nobody waits for any more.
                    ClientError::Interrupted => {
                        self.abandoned += self.in_flight;
                        self.in_flight = 0;
                    }
                    _ => {}
                }
                Err(e)
            }
        }
    }

    /// Discards the replies of interrupted waits (they come before any later reply; `send`
    /// drains them first, so nothing else is in flight meanwhile).
    fn drain_abandoned(&mut self) -> Result<(), ClientError> {
        while self.abandoned > 0 {
            debug_assert_eq!(self.in_flight, 0);
            let pending = self.abandoned;
            self.abandoned = 0;
            match self.wait_reply() {
                Ok(_) => self.abandoned = pending - 1,
                Err(e) => {
                    self.abandoned += pending;
                    return Err(e);
                }
            }
        }
        Ok(())
    }

    /// The reply to the oldest request in flight; the sample is the outputs, in shared memory.
    /// A refused request is [`ClientError::Refused`] (the session goes on).
    pub fn recv(&mut self) -> Result<ObsSample, ClientError> {
        if self.in_flight == 0 {
            return Err(ClientError::Usage("no request in flight: send() first".into()));
        }
        let sample = self.wait_reply()?;
        self.in_flight -= 1;
        self.received_at = Instant::now();
        let h = *sample.user_header();
        // What the wait costs when spun for: the server's service time plus the hand-over.
        self.budget.observe(Duration::from_nanos(h.service_ns as u64) + ipc::HANDOVER);
        let expected = self.next_seq - self.in_flight as u64 - 1;
        if h.seq != expected {
            return Err(ClientError::Ipc(format!("reply {} out of order (expected {expected})", h.seq)));
        }
        if h.status != status::OK {
            let len = (h.text_len as usize).min(sample.payload().len());
            let message = String::from_utf8_lossy(&sample.payload()[..len]).into_owned();
            let kind = match h.status {
                status::ACTION => ErrorKind::Action,
                status::ENV => ErrorKind::Env,
                status::CONFIG => ErrorKind::Config,
                _ => ErrorKind::Server,
            };
            return Err(ClientError::Refused { kind, message });
        }
        Ok(sample)
    }

    /// Sends and receives one request.
    pub fn call(&mut self, ask: Ask<'_>) -> Result<ObsSample, ClientError> {
        // Replies come in request order: with sends waiting, this call's recv would take the
        // oldest of their replies for its own.
        if self.in_flight > 0 {
            return Err(ClientError::Usage(format!(
                "{} results of send() are waiting: recv() them first (a synchronous call cannot overtake them)",
                self.in_flight
            )));
        }
        self.send(ask)?;
        self.recv()
    }

    /// [`Session::call`] for a request that may run long (an evaluation): the reply is awaited
    /// for as long as the server is alive (still interruptible), not only the session's timeout.
    pub fn call_patiently(&mut self, ask: Ask<'_>) -> Result<ObsSample, ClientError> {
        let timeout = self.timeout;
        self.timeout = Duration::from_secs(366 * 24 * 3600);
        let r = self.call(ask);
        self.timeout = timeout;
        r
    }

    /// Closes the session on the server (idempotent); the ports are dropped with `self`.
    pub fn close(&mut self) -> Result<(), ClientError> {
        if self.closed {
            return Ok(());
        }
        self.closed = true;
        match self.control.request(Request::Close { session: self.info.session }) {
            Ok(_) | Err(ClientError::ServerGone(_)) => Ok(()),
            Err(e) => Err(e),
        }
    }

    /// Whether the session was closed (or its server is gone).
    pub fn is_closed(&self) -> bool {
        self.closed
    }
}

impl Drop for Session {
    fn drop(&mut self) {
        if !self.closed {
            let _ = self.close();
        }
    }
}

/// Typed views of an output sample.
pub mod view {
    use super::*;

    /// `len` elements of `T` at byte `offset` of the sample.
    ///
    /// # Safety
    /// The region is one of the [`Layout`]'s, written by the server for this reply, and `T` is
    /// its element type.
    pub unsafe fn slice<T>(sample: &ObsSample, offset: usize, len: usize) -> &[T] {
        let p = sample.payload();
        assert!(offset + len * std::mem::size_of::<T>() <= p.len());
        // SAFETY: in bounds, aligned (ALIGN), initialized by the server.
        unsafe { std::slice::from_raw_parts(p.as_ptr().add(offset) as *const T, len) }
    }
}

/// A fresh nonce for a control request: this node's id mixed with a process-wide counter and
/// the clock (distinct across requests and, with overwhelming probability, across clients).
fn next_nonce(node: u128) -> u64 {
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
    let k = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let t = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64);
    let mut x = (node as u64) ^ ((node >> 64) as u64) ^ k.wrapping_mul(0x9e37_79b9_7f4a_7c15) ^ t;
    // splitmix64's finalizer; never 0 (the "none" of the protocol).
    x ^= x >> 30;
    x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x ^= x >> 27;
    x = x.wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^= x >> 31;
    x.max(1)
}
