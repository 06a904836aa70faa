//! The gyrowheel's nonlinear model linearized at (5.2), beside the digest's §3.G.
//!
//! `cargo run --release -p env-core --example gyrowheel_linearization` prints, for the
//! proposed robot as shipped (`configs/gyrowheel.toml`: the pinion at its place, with its
//! weight) and for the digest's lateral idealization (the pinion's mass at the wheel centre),
//! the lateral eigenvalues at ω = 0 and 4 rad/s, the (5.6) bounds, H_min and the longitudinal
//! eigenvalues of (5.9).

use env_core::analysis::gyrowheel::{linearize_lateral, linearize_longitudinal};
use env_core::models::gyrowheel::GyroParams;
use nalgebra::Complex;

fn show(ev: &[Complex<f64>]) -> String {
    let mut v: Vec<String> = ev
        .iter()
        .filter(|z| z.im >= 0.0)
        .map(|z| if z.im == 0.0 { format!("{:.5}", z.re) } else { format!("{:.5} ± {:.5}i", z.re, z.im) })
        .collect();
    v.sort();
    v.join(", ")
}

fn main() {
    let shipped = GyroParams::proposed();
    let lumped = GyroParams { m1: 10.0, m3: 0.0, Ip: 0.0, ..shipped };
    for (name, p) in
        [("shipped robot (configs/gyrowheel.toml)", shipped), ("digest's lateral model (pinion at the centre)", lumped)]
    {
        println!("{name}:");
        for omega in [0.0, 4.0] {
            let l = p.lateral(omega);
            let (b, c) = (l.g12 + l.g21, l.g12 * l.g21 - l.a11 * l.c2);
            let h_min = (-b + (b * b - 4.0 * c).sqrt()) / 2.0;
            println!(
                "  ω = {omega}: lateral eigenvalues {}; k5 bound {:.4} (printed {:.4}); H_min {:.4} N m s",
                show(&linearize_lateral(&p, omega).eigenvalues()),
                l.k5_bound(),
                l.k5_bound_printed(),
                h_min
            );
        }
        let lon = linearize_longitudinal(&p, 0.8);
        println!("  longitudinal (5.9) eigenvalues: {}", show(&lon.eigenvalues()));
    }
}
