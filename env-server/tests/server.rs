//! The real `env-server` binary: serving, equality with in-process stepping, bad requests,
//! asynchronous subsets, clean shutdown on SIGTERM.

use env_core::batch::{AutoresetMode, OwnedBuffers};
use env_core::registry::{AnyBatch, Threads};
use env_server::client::{Ask, ClientError, Control, Session, view};
use env_server::protocol::{ActKind, ErrorKind, OpenRequest};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

struct Server {
    child: Child,
    name: String,
}

impl Server {
    fn start(tag: &str, extra: &[&str]) -> Server {
        env_server::quiet_iceoryx_logs();
        let name = format!("rusttest-{tag}-{}", std::process::id());
        let child = Command::new(env!("CARGO_BIN_EXE_env-server"))
            .args(["serve", "--name", &name, "--threads", "2"])
            .args(extra)
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let start = Instant::now();
        while Control::connect(&name, Duration::from_secs(1)).is_err() {
            assert!(start.elapsed() < Duration::from_secs(10), "the server did not come up");
            std::thread::sleep(Duration::from_millis(20));
        }
        Server { child, name }
    }

    fn stop(mut self) -> std::process::ExitStatus {
        // SAFETY: plain kill(2) of our child.
        unsafe { libc::kill(self.child.id() as i32, libc::SIGTERM) };
        let status = self.child.wait().unwrap();
        std::mem::forget(self);
        status
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn open(server: &Server, n: usize, mode: &str, in_flight: usize) -> Result<Session, ClientError> {
    let req = OpenRequest {
        env_id: "LineFollow-v0".into(),
        config_toml: "[task]\ntime_limit = 0.5\n".into(),
        num_envs: n,
        seed: 7,
        autoreset_mode: mode.into(),
        max_in_flight: in_flight,
    };
    Session::open(&server.name, req, Duration::from_secs(20))
}

#[test]
fn served_steps_equal_in_process_steps_bit_for_bit() {
    let server = Server::start("equal", &[]);
    let n = 40;
    let mut s = open(&server, n, "same_step", 1).unwrap();
    let table: toml::Table = "[task]\ntime_limit = 0.5\n".parse().unwrap();
    let mut local =
        AnyBatch::build("LineFollow-v0", &table, n, 7, AutoresetMode::SameStep, Threads::Own(Some(1))).unwrap();
    let l = s.info().layout;
    let od = l.obs_dim;
    let mut bufs = OwnedBuffers {
        obs: vec![0.0; n * od],
        rewards: vec![0.0; n],
        terminated: vec![false; n],
        truncated: vec![false; n],
        final_obs: vec![0.0; n * od],
        end_reason: vec![0; n],
        episode_return: vec![0.0; n],
        episode_length: vec![0; n],
        final_metrics: vec![0.0; n * l.metric_dim],
    };
    local.reset(None, &mut bufs.obs).unwrap();
    let r = s.call(Ask::of(ActKind::Reset)).unwrap();
    assert_eq!(unsafe { view::slice::<f32>(&r, l.obs, n * od) }, &bufs.obs[..]);
    drop(r);
    let mut actions = vec![0.0f32; n * 2];
    let mut ended = 0;
    for _ in 0..120 {
        local.baseline_actions(&mut actions).unwrap();
        local.step(&actions, bufs.view()).unwrap();
        let r = s.call(Ask { actions: &actions, ..Ask::of(ActKind::Step) }).unwrap();
        // SAFETY: the regions of a step reply.
        unsafe {
            assert_eq!(view::slice::<f32>(&r, l.obs, n * od), &bufs.obs[..]);
            assert_eq!(view::slice::<f32>(&r, l.rewards, n), &bufs.rewards[..]);
            assert_eq!(view::slice::<bool>(&r, l.truncated, n), &bufs.truncated[..]);
            assert_eq!(view::slice::<u8>(&r, l.end_reason, n), &bufs.end_reason[..]);
        }
        ended += r.user_header().any_ended;
    }
    assert!(ended > 0, "episodes of 0.5 s must end within 1.2 s");
    let sessions = s.control().list().unwrap();
    assert_eq!(sessions.len(), 1);
    assert_eq!(sessions[0].env_steps, 120 * n as u64);
    s.close().unwrap();
    assert!(server.stop().success());
}

#[test]
fn bad_requests_get_reasons_and_the_server_keeps_serving() {
    let server = Server::start("bad", &["--max-envs", "100", "--max-sessions", "2"]);
    let e = open(&server, 101, "next_step", 1).err().unwrap();
    assert!(
        matches!(&e, ClientError::Refused { kind: ErrorKind::Config, message } if message.contains("--max-envs")),
        "{e}"
    );
    let mut bad = OpenRequest {
        env_id: "Nope-v0".into(),
        config_toml: String::new(),
        num_envs: 1,
        seed: 0,
        autoreset_mode: "next_step".into(),
        max_in_flight: 1,
    };
    let e = Session::open(&server.name, bad.clone(), Duration::from_secs(5)).err().unwrap();
    assert!(e.to_string().contains("unknown environment id"), "{e}");
    bad.env_id = "LineFollow-v0".into();
    bad.config_toml = "[robot]\nplatform_mass = -1.0\n".into();
    let e = Session::open(&server.name, bad, Duration::from_secs(5)).err().unwrap();
    assert!(e.to_string().contains("robot.platform_mass"), "{e}");
    let mut a = open(&server, 4, "next_step", 1).unwrap();
    let _b = open(&server, 4, "next_step", 1).unwrap();
    let e = open(&server, 4, "next_step", 1).err().unwrap();
    assert!(e.to_string().contains("too many sessions"), "{e}");
    // Bad actions: refused with the reason, nothing stepped, the session goes on.
    a.call(Ask::of(ActKind::Reset)).unwrap();
    let e = a.call(Ask { actions: &[0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 0.0], ..Ask::of(ActKind::Step) }).err().unwrap();
    assert!(
        matches!(&e, ClientError::Refused { kind: ErrorKind::Action, message } if message.contains("env 1")),
        "{e}"
    );
    a.call(Ask { actions: &[0.0; 8], ..Ask::of(ActKind::Step) }).unwrap();
    drop(a);
    assert!(server.stop().success());
}

#[test]
fn asynchronous_subsets_pipeline() {
    let server = Server::start("async", &[]);
    let n = 64;
    let mut s = open(&server, n, "next_step", 4).unwrap();
    let l = s.info().layout;
    for half in [0u32, 1] {
        let ids: Vec<u32> = (half * 32..half * 32 + 32).collect();
        s.send(Ask { env_ids: Some(&ids), seed: Some(3), ..Ask::of(ActKind::Reset) }).unwrap();
    }
    for half in [0u32, 1] {
        let r = s.recv().unwrap();
        assert_eq!(r.user_header().count, 32);
        let ids = unsafe { view::slice::<u32>(&r, l.env_ids, 32) };
        assert_eq!(ids[0], half * 32);
    }
    let e = s.recv().err().unwrap();
    assert!(matches!(e, ClientError::Usage(_)), "{e}");
    assert!(server.stop().success());
}

#[test]
fn a_protocol_mismatch_is_a_clear_error() {
    let server = Server::start("proto", &[]);
    let c = Control::connect(&server.name, Duration::from_secs(5)).unwrap();
    let e = c.request_as(999, env_server::protocol::Request::List).err().unwrap();
    let m = e.to_string();
    assert!(m.contains("protocol mismatch") && m.contains("999") && m.contains("same wheelgym version"), "{m}");
    assert!(c.list().is_ok(), "the server keeps serving");
    assert!(server.stop().success());
}

#[test]
fn help_explains_every_option() {
    let out = Command::new(env!("CARGO_BIN_EXE_env-server")).args(["serve", "--help"]).output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    for opt in ["--name", "--max-sessions", "--max-envs", "--threads"] {
        assert!(text.contains(opt), "{opt} missing from:\n{text}");
    }
    let out = Command::new(env!("CARGO_BIN_EXE_env-server")).arg("--help").output().unwrap();
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("SIGTERM") && text.contains("serve") && text.contains("list"), "{text}");
}

#[test]
fn sigint_shuts_down_cleanly_with_a_session_open_and_a_second_server_of_the_name_is_refused() {
    let server = Server::start("sigint", &[]);
    let dup = Command::new(env!("CARGO_BIN_EXE_env-server"))
        .args(["serve", "--name", &server.name])
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    assert!(!dup.status.success());
    let err = String::from_utf8_lossy(&dup.stderr);
    assert!(err.contains("already running"), "{err}");
    let mut s = open(&server, 4, "next_step", 1).unwrap();
    s.call(Ask::of(ActKind::Reset)).unwrap();
    // SAFETY: plain kill(2) of our child.
    unsafe { libc::kill(server.child.id() as i32, libc::SIGINT) };
    let mut server = server;
    let status = server.child.wait().unwrap();
    assert!(status.success(), "{status}");
    let e = s.call(Ask { actions: &[0.0; 8], ..Ask::of(ActKind::Step) }).err().unwrap();
    assert!(matches!(e, ClientError::ServerGone(_)), "{e}");
}

#[test]
fn a_client_cannot_close_another_clients_session() {
    let server = Server::start("owner", &[]);
    let s = open(&server, 2, "next_step", 1).unwrap();
    let other = Control::connect(&server.name, Duration::from_secs(5)).unwrap();
    let e = other.request(env_server::protocol::Request::Close { session: s.info().session }).err().unwrap();
    assert!(e.to_string().contains("belongs to another client"), "{e}");
    assert_eq!(other.list().unwrap().len(), 1);
    drop(s);
    assert!(other.list().unwrap().is_empty(), "dropping the session closes it");
    assert!(server.stop().success());
}

#[test]
fn a_request_sent_again_with_its_nonce_gets_the_first_reply_and_is_done_once() {
    // What a client does when its reply is lost in transit (client::Control::exchange): the same
    // bytes again. An Open sent twice opens one session and both replies name it.
    let server = Server::start("resend", &[]);
    let ctl = Control::connect(&server.name, Duration::from_secs(10)).unwrap();
    let envelope = |request: env_server::protocol::Request, nonce: u64| {
        serde_json::to_vec(&env_server::protocol::Envelope {
            protocol: env_server::protocol::PROTOCOL_VERSION,
            client_pid: std::process::id(),
            client_node: ctl.node().id().value(),
            request,
            nonce,
        })
        .unwrap()
    };
    let open_two = || {
        env_server::protocol::Request::Open(OpenRequest {
            env_id: "LineFollow-v0".into(),
            config_toml: String::new(),
            num_envs: 2,
            seed: 0,
            autoreset_mode: "next_step".into(),
            max_in_flight: 1,
        })
    };
    let open = envelope(open_two(), 0x5eed);
    let session = |r: env_server::protocol::Reply| match r {
        env_server::protocol::Reply::Opened(info) => info.session,
        other => panic!("expected Opened, got {other:?}"),
    };
    let first = session(ctl.request_bytes(&open).unwrap());
    let again = session(ctl.request_bytes(&open).unwrap());
    assert_eq!(first, again);
    assert_eq!(ctl.list().unwrap().len(), 1, "one session, not two");
    // A new nonce is a new request: a second Open opens a second session.
    let other = envelope(open_two(), 0x5eee);
    assert_ne!(session(ctl.request_bytes(&other).unwrap()), first);
    assert_eq!(ctl.list().unwrap().len(), 2);
    // Closing twice with one nonce: closed once, the second answer the first's.
    let close = envelope(env_server::protocol::Request::Close { session: first }, 0xc105e);
    assert!(matches!(ctl.request_bytes(&close).unwrap(), env_server::protocol::Reply::Closed));
    assert!(matches!(ctl.request_bytes(&close).unwrap(), env_server::protocol::Reply::Closed));
    assert_eq!(ctl.list().unwrap().len(), 1);
    assert!(server.stop().success());
}

/// A small deterministic generator for the fuzz cases (xorshift64*).
struct Fuzz(u64);

impl Fuzz {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
    fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.next() as u8).collect()
    }
    /// A number from the edges a parser meets: 0, 1, small, the type's limits, or any.
    fn edgy(&mut self) -> u64 {
        match self.below(6) {
            0 => 0,
            1 => 1,
            2 => self.below(10),
            3 => u32::MAX as u64,
            4 => u64::MAX - self.below(3),
            _ => self.next(),
        }
    }
}

/// `WHEELGYM_FUZZ_SCALE` multiplies the cases, as in the other hostile-input tests.
fn fuzz_scale() -> usize {
    std::env::var("WHEELGYM_FUZZ_SCALE").ok().and_then(|s| s.parse().ok()).unwrap_or(1).max(1)
}

/// The fuzz harness of the server's channels (issue 16, item 3). On the control channel:
/// random bytes, valid requests cut short or with characters changed, wrong protocol versions,
/// oversized requests, closes of other clients' and unknown sessions. On a session's step
/// channel: random headers (unknown kinds, counts and offsets at the integer limits, bad
/// flags) with random payloads. Every message gets a reply (a refusal with a reason, or a
/// result); no session thread dies; another client's session steps on exactly as its twin
/// that saw none of it; the server stops cleanly.
#[test]
fn malformed_and_hostile_messages_get_replies_and_the_server_keeps_serving() {
    let server = Server::start("fuzz", &[]);
    let mut victim = open(&server, 4, "next_step", 1).unwrap();
    let mut twin = {
        let req = OpenRequest {
            env_id: "LineFollow-v0".into(),
            config_toml: "[task]\ntime_limit = 0.5\n".into(),
            num_envs: 4,
            seed: 7,
            autoreset_mode: "next_step".into(),
            max_in_flight: 1,
        };
        let table: toml::Table = env_core::config::parse_toml(&req.config_toml, "twin").unwrap();
        AnyBatch::build("LineFollow-v0", &table, 4, 7, AutoresetMode::NextStep, Threads::Own(Some(1))).unwrap()
    };
    let mut bufs = OwnedBuffers::new(4, twin.spec());
    twin.reset(None, &mut bufs.obs).unwrap();
    victim.call(Ask::of(ActKind::Reset)).unwrap();
    let mut fz = Fuzz(0x9e37_79b9_7f4a_7c15);
    let ctl = Control::connect(&server.name, Duration::from_secs(10)).unwrap();
    let envelope = |request: env_server::protocol::Request| {
        serde_json::to_vec(&env_server::protocol::Envelope {
            protocol: env_server::protocol::PROTOCOL_VERSION,
            client_pid: 1,
            client_node: 2,
            request,
            nonce: 0,
        })
        .unwrap()
    };
    let open_req = OpenRequest {
        env_id: "LineFollow-v0".into(),
        config_toml: String::new(),
        num_envs: 2,
        seed: 0,
        autoreset_mode: "next_step".into(),
        max_in_flight: 1,
    };
    let valid = [
        envelope(env_server::protocol::Request::List),
        envelope(env_server::protocol::Request::Close { session: victim.info().session }),
        envelope(env_server::protocol::Request::Open(open_req)),
    ];
    // The templates are requests the server reads (so that their mutations probe its parser
    // deep inside, not only at the first byte).
    assert!(matches!(ctl.request_bytes(&valid[0]), Ok(env_server::protocol::Reply::Sessions { .. })));
    let mut opened = Vec::new();
    for case in 0..150 * fuzz_scale() {
        let bytes: Vec<u8> = match case % 6 {
            0 => {
                let n = fz.below(600) as usize;
                fz.bytes(n)
            }
            1 => {
                let v = &valid[fz.below(valid.len() as u64) as usize];
                v[..fz.below(v.len() as u64) as usize].to_vec()
            }
            2 => {
                let mut v = valid[fz.below(valid.len() as u64) as usize].clone();
                for _ in 0..1 + fz.below(3) {
                    let i = fz.below(v.len() as u64) as usize;
                    const CHARS: &[u8] = b"{}[]\":,0-9ex \\";
                    v[i] = CHARS[fz.below(CHARS.len() as u64) as usize];
                }
                v
            }
            3 => String::from_utf8(valid[0].clone())
                .unwrap()
                .replacen(
                    &format!("\"protocol\":{}", env_server::protocol::PROTOCOL_VERSION),
                    &format!("\"protocol\":{}", fz.edgy()),
                    1,
                )
                .into_bytes(),
            4 => vec![b'x'; 60_000 + fz.below(200_000) as usize],
            _ => {
                // A close of the victim's or any session, from a forged client id.
                let session = if fz.below(2) == 0 { victim.info().session } else { fz.edgy() };
                let mut v: serde_json::Value =
                    serde_json::from_slice(&envelope(env_server::protocol::Request::Close { session })).unwrap();
                v["client_pid"] = serde_json::json!(fz.next() as u32);
                v["client_node"] = serde_json::json!(fz.next().to_string());
                serde_json::to_vec(&v).unwrap()
            }
        };
        match ctl.request_bytes(&bytes) {
            Ok(env_server::protocol::Reply::Opened(info)) => opened.push(info.session),
            Ok(_) | Err(ClientError::Refused { .. }) => {}
            Err(e) => panic!(
                "control case {case}: no reply ({e}) to {:?}",
                String::from_utf8_lossy(&bytes[..bytes.len().min(200)])
            ),
        }
    }
    // A forged close may have closed the victim's session: the envelope's client ids are
    // taken as given (every client runs as the same user, whose shared memory this is). The
    // server still lists its sessions.
    ctl.request(env_server::protocol::Request::List).unwrap();
    let mut own = open(&server, 4, "next_step", 1).unwrap();
    for case in 0..150 * fuzz_scale() {
        let kind = match fz.below(4) {
            0 => fz.next() as u32,
            _ => 1 + fz.below(15) as u32,
        };
        let header = env_server::protocol::ActHeader {
            seq: 0,
            seed: fz.edgy(),
            kind,
            count: match kind {
                13 => fz.below(3) as u32, // evaluate: a few episodes (many are legitimate work)
                _ => fz.edgy() as u32,
            },
            all_envs: fz.below(3) as u32,
            has_seed: fz.below(3) as u32,
            extra: fz.edgy() as u32,
            think_ns: fz.next() as u32,
        };
        let n = fz.below(256) as usize;
        let payload = fz.bytes(n);
        own.send_raw(header, &payload).unwrap();
        match own.recv() {
            Ok(_) | Err(ClientError::Refused { .. }) => {}
            Err(e) => panic!("step case {case}: {header:?}: no reply ({e})"),
        }
    }
    // Targeted: staging at offsets whose end overflows (the seed is the offset), after a
    // stage that set the buffer's length.
    let h = |seed: u64, extra: u32| env_server::protocol::ActHeader {
        seq: 0,
        seed,
        kind: ActKind::Stage as u32,
        count: 4,
        all_envs: 1,
        has_seed: 1,
        extra,
        think_ns: 0,
    };
    for (seed, extra) in [(0, 8), (u64::MAX - 1, 16), (u64::MAX, 8), (3, 16), (usize::MAX as u64 / 8, 16)] {
        own.send_raw(h(seed, extra), &[0u8; 16]).unwrap();
        match own.recv() {
            Ok(_) | Err(ClientError::Refused { .. }) => {}
            Err(e) => panic!("stage at {seed}: no reply ({e})"),
        }
    }
    // Every session thread is alive: the own session and the victim's still step.
    own.call(Ask::of(ActKind::Reset)).unwrap();
    let sessions = ctl.list().unwrap();
    assert!(sessions.iter().any(|s| s.session == own.info().session));
    if sessions.iter().any(|s| s.session == victim.info().session) {
        let mut actions = vec![0.0f32; 8];
        for _ in 0..20 {
            twin.baseline_actions(&mut actions).unwrap();
            twin.step(&actions, bufs.view()).unwrap();
            let got = victim.call(Ask { actions: &actions, ..Ask::of(ActKind::Step) }).unwrap();
            let l = victim.info().layout;
            // SAFETY: the reply's layout is the session's.
            let obs = unsafe { view::slice::<f32>(&got, l.obs, bufs.obs.len()) };
            assert_eq!(obs, &bufs.obs[..], "the victim's session diverged");
        }
    }
    drop(own);
    drop(victim);
    assert!(server.stop().success());
}
