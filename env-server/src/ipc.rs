//! The iceoryx2 ports both sides use, built in one place so their settings always agree.

use crate::protocol::{ALIGN, ActHeader, ObsHeader, iceoryx_config};
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use std::time::Duration;

/// The service type: inter-process, single-threaded ports (each side owns its ports in one
/// thread).
pub type Svc = ipc::Service;
/// Publishes actions (client side).
pub type ActPublisher = Publisher<Svc, [u8], ActHeader>;
/// Receives actions (server side).
pub type ActSubscriber = Subscriber<Svc, [u8], ActHeader>;
/// Publishes outputs (server side).
pub type ObsPublisher = Publisher<Svc, [u8], ObsHeader>;
/// Receives outputs (client side).
pub type ObsSubscriber = Subscriber<Svc, [u8], ObsHeader>;
/// A received output sample.
pub type ObsSample = iceoryx2::sample::Sample<Svc, [u8], ObsHeader>;
/// A received action sample.
pub type ActSample = iceoryx2::sample::Sample<Svc, [u8], ActHeader>;

/// Output samples a client may hold at once (its numpy views keep them); one more can be
/// received, copied and released when that many are held.
pub const MAX_HELD_SAMPLES: usize = 4;

/// Event id of "a sample was published".
pub const EV_SAMPLE: EventId = EventId::new(1);
/// Event id iceoryx2 sends when a dead notifier (a killed peer) is cleaned up.
pub const EV_PEER_DEAD: EventId = EventId::new(2);

/// A node of ours, without iceoryx2's signal handling (the server handles signals itself; in
/// a Python process, Python does).
pub fn node(name: &str) -> Result<Node<Svc>, String> {
    let node_name: NodeName = name.try_into().map_err(|e| format!("node name `{name}`: {e:?}"))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&iceoryx_config())
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Svc>()
        .map_err(|e| format!("could not create the iceoryx2 node `{name}`: {e:?}"))
}

fn service_name(name: &str) -> Result<ServiceName, String> {
    name.try_into().map_err(|e| format!("service name `{name}`: {e:?}"))
}

/// One direction of a session: a publish-subscribe service and its wake-up event.
pub struct Channel<P, S> {
    /// How many publishers the service has (0: the other side dropped its end).
    pub publishers: Box<dyn Fn() -> usize>,
    /// The publishing end, if this side publishes.
    pub publisher: Option<P>,
    /// The subscribing end, if this side receives.
    pub subscriber: Option<S>,
    /// Notifies the other side after a publish.
    pub notifier: Option<Notifier<Svc>>,
    /// Wakes this side on the other's publish.
    pub listener: Option<Listener<Svc>>,
}

macro_rules! channel_fn {
    ($fname:ident, $header:ty, $buffer:expr, $borrowed:expr) => {
        /// Creates (server) or opens (client) the service pair and this side's ports:
        /// `publish` for the sending end, otherwise the receiving end.
        pub fn $fname(
            node: &Node<Svc>,
            name: &str,
            create: bool,
            publish: bool,
            payload_bytes: usize,
            in_flight: usize,
        ) -> Result<Channel<Publisher<Svc, [u8], $header>, Subscriber<Svc, [u8], $header>>, String> {
            let sn = service_name(name)?;
            let buffer: usize = $buffer(in_flight);
            let borrowed: usize = $borrowed;
            let builder = node
                .service_builder(&sn)
                .publish_subscribe::<[u8]>()
                .user_header::<$header>()
                .payload_alignment(Alignment::new(ALIGN).expect("a power of two"))
                .max_publishers(1)
                .max_subscribers(1)
                .max_nodes(4)
                .history_size(0)
                .subscriber_max_buffer_size(buffer)
                .subscriber_max_borrowed_samples(borrowed)
                .enable_safe_overflow(false);
            let svc = if create {
                builder.create().map_err(|e| format!("could not create service `{name}`: {e:?}"))?
            } else {
                builder.open().map_err(|e| format!("could not open service `{name}`: {e:?}"))?
            };
            let ev_builder = node
                .service_builder(&sn)
                .event()
                .max_notifiers(1)
                .max_listeners(1)
                .max_nodes(4)
                .notifier_dead_event(EV_PEER_DEAD);
            let ev = if create {
                ev_builder.create().map_err(|e| format!("could not create event `{name}`: {e:?}"))?
            } else {
                ev_builder.open().map_err(|e| format!("could not open event `{name}`: {e:?}"))?
            };
            let mut ch = Channel {
                publishers: Box::new(|| 1),
                publisher: None,
                subscriber: None,
                notifier: None,
                listener: None,
            };
            if publish {
                ch.publisher = Some(
                    svc.publisher_builder()
                        .initial_max_slice_len(payload_bytes)
                        .allocation_strategy(AllocationStrategy::Static)
                        .max_loaned_samples(1)
                        .create()
                        .map_err(|e| format!("could not create a publisher on `{name}`: {e:?}"))?,
                );
                ch.notifier = Some(
                    ev.notifier_builder()
                        .default_event_id(EV_SAMPLE)
                        .create()
                        .map_err(|e| format!("could not create a notifier on `{name}`: {e:?}"))?,
                );
            } else {
                ch.subscriber = Some(
                    svc.subscriber_builder()
                        .buffer_size(buffer)
                        .create()
                        .map_err(|e| format!("could not create a subscriber on `{name}`: {e:?}"))?,
                );
                ch.listener = Some(
                    ev.listener_builder()
                        .create()
                        .map_err(|e| format!("could not create a listener on `{name}`: {e:?}"))?,
                );
            }
            ch.publishers = Box::new(move || svc.dynamic_config().number_of_publishers());
            Ok(ch)
        }
    };
}

channel_fn!(act_channel, ActHeader, |f: usize| f + 1, ACT_BORROWED);
channel_fn!(obs_channel, ObsHeader, |f: usize| f + 1, OBS_BORROWED);

/// Samples the client may hold of the `act` and the `obs` channel.
const ACT_BORROWED: usize = 1;
const OBS_BORROWED: usize = MAX_HELD_SAMPLES + 1;

/// About how many bytes of shared memory a session's two channels take: each publisher's data
/// segment holds a sample for every buffer and borrow slot of its subscriber, its own loan and
/// one more (iceoryx2's sizing), plus headers.
pub fn session_shm_bytes(layout: &crate::protocol::Layout, in_flight: usize) -> u64 {
    let samples = |borrowed: usize| (in_flight + 1 + borrowed + 2) as u64;
    let sample = |payload: usize| payload as u64 + 4096;
    samples(ACT_BORROWED) * sample(layout.act_bytes()) + samples(OBS_BORROWED) * sample(layout.total)
}

/// Free bytes of the file system iceoryx2 puts shared memory on (`/dev/shm`), if known.
pub fn shm_free_bytes() -> Option<u64> {
    let path = std::ffi::CString::new("/dev/shm").expect("no NUL");
    let mut st = std::mem::MaybeUninit::<libc::statvfs>::uninit();
    // SAFETY: a valid NUL-terminated path and a buffer for one statvfs.
    let rc = unsafe { libc::statvfs(path.as_ptr(), st.as_mut_ptr()) };
    if rc != 0 {
        return None;
    }
    // SAFETY: statvfs succeeded, so it filled the struct.
    let st = unsafe { st.assume_init() };
    // The field types are not u64 on every target.
    #[allow(clippy::unnecessary_cast)]
    Some(st.f_bavail as u64 * st.f_frsize as u64)
}

/// Waits for the next sample on `sub`: spins `spin` first (a reply to a short step arrives
/// within microseconds), then sleeps on `listener` in slices of `slice`, calling `on_slice`
/// after each empty slice; `on_slice` returning an error ends the wait with it.
pub fn wait_for<T, E>(
    mut receive: impl FnMut() -> Result<Option<T>, E>,
    listener: &Listener<Svc>,
    spin: Duration,
    slice: Duration,
    mut on_slice: impl FnMut() -> Result<(), E>,
    to_err: impl Fn(String) -> E,
) -> Result<T, E> {
    let start = std::time::Instant::now();
    let mut n = 0u32;
    while !spin.is_zero() {
        if let Some(s) = receive()? {
            return Ok(s);
        }
        n = n.wrapping_add(1);
        if n.is_multiple_of(64) && start.elapsed() >= spin {
            break;
        }
        // Yield rather than burn: on a machine with as many stepping threads as cores, the
        // peer's threads may need this core to produce what we wait for.
        if n > 256 { std::thread::yield_now() } else { std::hint::spin_loop() }
    }
    loop {
        if let Some(s) = receive()? {
            return Ok(s);
        }
        let mut woke = false;
        match listener.timed_wait(|_| woke = true, slice) {
            Ok(_) => {}
            // A signal (Ctrl-C, SIGTERM) cut the sleep short: `on_slice` decides what it means.
            Err(ListenerWaitError::InterruptSignal) => woke = false,
            Err(e) => return Err(to_err(format!("waiting failed: {e:?}"))),
        }
        if let Some(s) = receive()? {
            return Ok(s);
        }
        if !woke {
            on_slice()?;
        }
    }
}

/// The time to hand a message to the other side (publish, notice, receive) when it spins,
/// added to the expected work when deciding whether to spin.
pub const HANDOVER: Duration = Duration::from_micros(3);

/// An adaptive spin budget: spin for a reply only when replies usually come soon, otherwise
/// sleep at once and leave the core to others (the server's stepping threads, the trainer).
#[derive(Clone, Copy, Debug)]
pub struct SpinBudget {
    /// Running mean of the observed waits, seconds.
    mean: f64,
    /// Waits up to this long are spun for (twice the mean, at most this).
    max: Duration,
}

impl SpinBudget {
    /// Spins for waits that usually last up to `max / 2`.
    pub fn new(max: Duration) -> Self {
        SpinBudget { mean: 0.0, max }
    }

    /// How long to spin before sleeping.
    pub fn spin(&self) -> Duration {
        let twice = Duration::from_secs_f64(2.0 * self.mean);
        if twice <= self.max { twice.max(self.max / 4) } else { Duration::ZERO }
    }

    /// Records a wait.
    pub fn observe(&mut self, waited: Duration) {
        // Long idle periods count as 1 ms, so the budget recovers within a few dozen requests.
        let w = waited.as_secs_f64().min(1e-3);
        self.mean = if self.mean == 0.0 { w } else { self.mean + (w - self.mean) / 8.0 };
    }
}

/// Whether the node `id` is alive, dead (killed without cleaning up) or gone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Liveness {
    /// Its process runs.
    Alive,
    /// Its process died; its resources are stale.
    Dead,
    /// No such node (it was dropped cleanly, or never existed).
    Gone,
}

/// The liveness of node `id` under our config.
pub fn liveness(id: u128) -> Liveness {
    let mut found = Liveness::Gone;
    let _ = Node::<Svc>::list(&iceoryx_config(), |state| {
        let (nid, l) = match &state {
            NodeState::Alive(v) => (v.id().value(), Liveness::Alive),
            NodeState::Dead(v) => (v.id().value(), Liveness::Dead),
            NodeState::Inaccessible(i) | NodeState::Undefined(i) => (i.value(), Liveness::Alive),
        };
        if nid == id {
            found = l;
            CallbackProgression::Stop
        } else {
            CallbackProgression::Continue
        }
    });
    found
}

/// Removes the resources of every dead node of ours (killed servers or clients); returns how
/// many nodes were cleaned up.
pub fn remove_stale_resources() -> usize {
    let mut dead = Vec::new();
    let _ = Node::<Svc>::list(&iceoryx_config(), |state| {
        if let NodeState::Dead(v) = state {
            dead.push(v);
        }
        CallbackProgression::Continue
    });
    dead.into_iter().map(|v| v.try_remove_stale_resources().is_ok() as usize).sum()
}

/// Whether the server named `name` runs: a live node of its name (`wheelgym-server-<name>`).
pub fn server_alive(name: &str) -> bool {
    let want = format!("wheelgym-server-{name}");
    let mut alive = false;
    let _ = Node::<Svc>::list(&iceoryx_config(), |state| {
        if let NodeState::Alive(v) = &state
            && v.details().as_ref().is_some_and(|d| d.name().as_str() == want)
        {
            alive = true;
            return CallbackProgression::Stop;
        }
        CallbackProgression::Continue
    });
    alive
}

/// Every node of ours and its liveness (one listing).
pub fn all_nodes() -> Vec<(u128, Liveness)> {
    let mut out = Vec::new();
    let _ = Node::<Svc>::list(&iceoryx_config(), |state| {
        out.push(match &state {
            NodeState::Alive(v) => (v.id().value(), Liveness::Alive),
            NodeState::Dead(v) => (v.id().value(), Liveness::Dead),
            NodeState::Inaccessible(i) | NodeState::Undefined(i) => (i.value(), Liveness::Alive),
        });
        CallbackProgression::Continue
    });
    out
}
