//! x
use env_core::models::gyrowheel::*;
use std::hint::black_box;
fn main() {
    let p = GyroParams::proposed();
    let b = p.bodies();
    let mut s = steady_state(3.0, 0.4);
    s[ix::W_LAM] = 0.1;
    s[ix::W_BETA] = 0.5;
    s[ix::LAM] = 0.01;
    let n = 2_000_000;
    let k = Trig::of(&s);
    let w = speeds(&s);
    let t = std::time::Instant::now();
    let mut acc = 0.0;
    for i in 0..n {
        let mut ss = s;
        ss[3] += i as f64 * 1e-12;
        acc += Trig::of(black_box(&ss)).s_lam;
    }
    println!("trig {:.1} ns {acc}", t.elapsed().as_secs_f64() / n as f64 * 1e9);
    let t = std::time::Instant::now();
    for _ in 0..n {
        acc += mass_matrix(black_box(&b), black_box(&k))[1][1];
    }
    println!("mass {:.1} ns", t.elapsed().as_secs_f64() / n as f64 * 1e9);
    let t = std::time::Instant::now();
    for _ in 0..n {
        acc += forcing(black_box(&b), black_box(&k), black_box(&w))[1];
    }
    println!("forcing {:.1} ns", t.elapsed().as_secs_f64() / n as f64 * 1e9);
    let m = mass_matrix(&b, &k);
    let t = std::time::Instant::now();
    for _ in 0..n {
        acc += solve_spd5(black_box(&m), black_box(&w))[1];
    }
    println!("solve {:.1} ns {acc}", t.elapsed().as_secs_f64() / n as f64 * 1e9);
}
