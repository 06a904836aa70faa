//! Round trip of a step through the env server from a Rust client, without Python: the
//! server's own cost. Starts a server in this process (its own threads and nodes).
//!
//! `cargo run --release -p env-server --example rtt -- [N] [STEPS] [THREADS]`

use env_server::client::{Ask, Session};
use env_server::protocol::{ActKind, OpenRequest};
use env_server::{ServerOptions, serve};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

static STOP: AtomicBool = AtomicBool::new(false);

fn main() {
    env_server::quiet_iceoryx_logs();
    let mut args = std::env::args().skip(1);
    let n: usize = args.next().map_or(1, |s| s.parse().expect("N"));
    let steps: usize = args.next().map_or(20000, |s| s.parse().expect("STEPS"));
    let threads: usize = args.next().map_or(2, |s| s.parse().expect("THREADS"));
    let name = format!("rtt-{}", std::process::id());
    let opts = ServerOptions { name: name.clone(), threads: Some(threads), ..Default::default() };
    let server = std::thread::spawn(move || serve(&opts, &STOP).unwrap());
    let req = OpenRequest {
        env_id: "LineFollow-v0".into(),
        config_toml: String::new(),
        num_envs: n,
        seed: 0,
        autoreset_mode: "next_step".into(),
        max_in_flight: 1,
    };
    let start = Instant::now();
    let mut session = loop {
        match Session::open(&name, req.clone(), Duration::from_secs(10)) {
            Ok(s) => break s,
            Err(_) if start.elapsed() < Duration::from_secs(10) => std::thread::sleep(Duration::from_millis(10)),
            Err(e) => panic!("{e}"),
        }
    };
    session.call(Ask::of(ActKind::Reset)).unwrap();
    let actions = vec![0.0f32; 2 * n];
    let mut t = Vec::with_capacity(steps);
    for _ in 0..steps {
        let s = Instant::now();
        drop(session.call(Ask { actions: &actions, ..Ask::of(ActKind::Step) }).unwrap());
        t.push(s.elapsed().as_secs_f64() * 1e6);
    }
    let mut w = t[steps / 10..].to_vec();
    w.sort_by(f64::total_cmp);
    let q = |p: f64| w[((w.len() - 1) as f64 * p) as usize];
    println!(
        "N = {n}: round trip median {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs; {:.0} env-steps/s",
        q(0.5),
        q(0.99),
        q(0.999),
        n as f64 / (w.iter().sum::<f64>() / w.len() as f64 * 1e-6)
    );
    drop(session);
    STOP.store(true, Ordering::SeqCst);
    server.join().unwrap();
}
