//! x
use env_core::models::gyrowheel::*;
fn main() {
    let p = GyroParams::proposed();
    let st = GyroStepper::new(p, GyroIntegrator::Rk4 { substeps: 5 });
    let mut s = steady_state(3.0, 0.4);
    s[ix::W_LAM] = 0.1;
    s[ix::W_BETA] = 0.5;
    let n = 200_000;
    let t = std::time::Instant::now();
    for _ in 0..n {
        let input = GyroInput { voltage: 1.0, torque: -(0.5 * s[ix::W_BETA] + 40.0 * s[ix::BETA]) };
        st.step(&mut s, &input, 0.01);
    }
    let dt = t.elapsed().as_secs_f64();
    println!(
        "{:.1} ns per control step ({:.1} ns per derivative) {:?}",
        dt / n as f64 * 1e9,
        dt / n as f64 * 1e9 / 20.0,
        s[3]
    );
}
