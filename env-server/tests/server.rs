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
