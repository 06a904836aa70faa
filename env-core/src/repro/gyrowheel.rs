//! §5: the gyrowheel (the digest's §1.8, §3.G).

use super::{Sink, roots};
use crate::analysis::gyrowheel::{linearize_lateral, linearize_longitudinal, tilt_envelope};
use crate::analysis::{controllability_matrix, eigenvalues, observability_matrix};
use crate::math::Real;
use crate::models::gyrowheel::GyroParams;
use nalgebra::{Complex, SMatrix};

/// What the tilt did under the β-loop `(k4, k5)` in the nonlinear model after a push
/// ([`tilt_envelope`], over `t_end` seconds): its largest value over the last second against
/// the first second's, grown 5× or decayed to a fifth.
fn tilt_verdict(p: &GyroParams, omega: Real, (k4, k5): (Real, Real), push: Real, t_end: Real) -> &'static str {
    match tilt_envelope(p, omega, k4, k5, push, t_end, 1.0) {
        Some((first, last)) if last > 5.0 * first => "grows",
        Some((first, last)) if last < 0.2 * first => "decays",
        Some(_) => "unclear",
        None => "not finite",
    }
}

/// The digest's lateral model (§3.G): wheel, housing, rotor and pinion as one 10 kg mass at
/// the wheel centre (the default robot keeps the pinion below it).
fn lumped() -> GyroParams {
    GyroParams { m1: 10.0, m3: 0.0, Ip: 0.0, ..GyroParams::proposed() }
}

/// The closed loop's spectral abscissa under `u = −(k4 β̇ + k5 β)`, the first integral's
/// λ = 0 left out.
fn beta_loop_abscissa(l: &crate::analysis::Linearization<5, 1>, k4: Real, k5: Real) -> Real {
    let k = nalgebra::RowVector5::new(0.0, 0.0, 0.0, k4, k5);
    let a: SMatrix<Real, 5, 5> = l.a - l.b * k;
    eigenvalues(&a).iter().filter(|z| z.norm() > 1e-7).map(|z| z.re).fold(Real::MIN, Real::max)
}

/// §5: the gyrowheel's lateral model (5.5) from the numerical linearization of the nonlinear
/// model, and the stability bound (5.6) (the digest's §3.G).
pub(super) fn gyrowheel(s: &mut Sink) {
    let p = lumped();
    for (omega, fall, nutation) in [(0.0, 5.66671, 143.20708), (4.0, 5.66298, 143.30152)] {
        let l = linearize_lateral(&p, omega);
        let ev = eigenvalues(&l.a);
        let pick =
            |t: Complex<Real>| *ev.iter().min_by(|x, y| (*x - t).norm().total_cmp(&(*y - t).norm())).expect("5 roots");
        s.value(
            "5",
            "(5.5)",
            format!("open loop at omega = {omega}: the falling root"),
            None,
            fall,
            pick(Complex::new(fall, 0.0)).re,
            5e-6,
        );
        s.value(
            "5",
            "(5.5)",
            format!("open loop at omega = {omega}: the nutation"),
            None,
            nutation,
            pick(Complex::new(0.0, nutation)).im,
            5e-6,
        );
        // (5.6): the k5 at which the closed loop's movable roots cross into the left half-plane.
        let abscissa = |k5: Real| beta_loop_abscissa(&l, 0.5, k5);
        let bound = roots(abscissa, 5.0, 60.0, 550).first().copied().unwrap_or(Real::NAN);
        let c = p.lateral(omega);
        s.value(
            "5",
            "(5.6)",
            format!("k5 bound at omega = {omega} (N m/rad)"),
            Some(c.k5_bound_printed()),
            c.k5_bound(),
            bound,
            1e-4,
        );
    }
}

/// §5: the longitudinal system (5.9) from the numerical linearization of the nonlinear model
/// about the steady motion at 1 m/s (0.8 V), against §3.G. §3.G's `k1`, `k2` leave out the
/// pinion's weight (erratum 36: the model keeps it, `a_c12 g` for `m2 g a`), so they are
/// compared scaled by `w = m2 a / a_c12`, and the determinants by `w` and `w²`.
pub(super) fn longitudinal(s: &mut Sink) {
    let p = GyroParams::proposed();
    let l = linearize_longitudinal(&p, 0.8);
    let c = p.longitudinal();
    let w = p.m2 * p.a / c.ac12;
    let (b1, b2) = (-l.a[(1, 2)], -l.a[(2, 2)]);
    let (k1, k2) = (l.a[(1, 0)], -l.a[(2, 0)]);
    s.value("5", "(5.9)", "b1", None, -0.000171, b1, 5e-7);
    s.value("5", "(5.9)", "b2", None, 0.331427, b2, 5e-7);
    s.value("5", "(5.9)", "k1 (pinion weightless, × m2 a/a_c12)", None, 1.090459, k1 * w, 5e-7);
    s.value("5", "(5.9)", "k2 (pinion weightless)", None, 43.377461, k2 * w, 5e-7);
    let mut a3 = l.a;
    a3[(1, 0)] *= w;
    a3[(2, 0)] *= w;
    let ev = eigenvalues(&a3);
    let pair = ev.iter().find(|z| z.im > 0.0).copied().unwrap_or(Complex::new(Real::NAN, Real::NAN));
    let real = ev.iter().find(|z| z.im == 0.0).map_or(Real::NAN, |z| z.re);
    s.value("5", "(5.9)", "A3 (pinion weightless): the oscillation's real part", None, -0.149047, pair.re, 5e-7);
    s.value("5", "(5.9)", "A3: the oscillation's frequency (rad/s)", None, 6.583731, pair.im, 5e-7);
    s.value("5", "(5.9)", "A3: the real root", None, -0.032652, real, 5e-7);
    let det_c = controllability_matrix(&l.a, &l.b).determinant();
    let h3 = nalgebra::RowVector3::new(0.0, 1.0 / p.r, 1.0);
    let det_o = observability_matrix(&l.a, &h3).determinant();
    let printed = det_c * c.delta; // the printed Δ² for the corrected Δ³
    s.value("5", "(5.9)", "det of controllability (× w), corrected Δ³", Some(printed * w), 4.860727, det_c * w, 5e-6);
    s.value("5", "(5.9)", "det of observability from z = σ̇ + ẋ/r (× w²)", None, -6088.876, det_o * w * w, 5e-3);
    // (5.10): the design a11 r = ā12 (the platform's centre of mass lowered until it holds).
    let a = (c.a11 * p.r - c.a12 - p.m3 * (p.r2 + p.r3)) / p.m2;
    let q = GyroParams { a, ..p };
    let lq = linearize_longitudinal(&q, 0.8);
    let rel = controllability_matrix(&lq.a, &lq.b).determinant() / det_c;
    s.value(
        "5",
        "(5.10)",
        "a11 r = ā12: det of controllability relative to the proposed robot's",
        None,
        0.0,
        rel,
        1e-9,
    );
}

/// §5: the corrected (5.8) (erratum 37: `c_v`, not `c_u`, below): the nonlinear model driven
/// at 0.8 V and balanced by the β-loop settles at `r φ̇ = c_u r U/(c_v i1)`.
pub(super) fn steady_speed(s: &mut Sink) {
    use crate::models::gyrowheel::ix;
    let p = GyroParams::proposed();
    let voltage = 0.8;
    let printed = p.c_u * p.r * voltage / (p.c_u * p.i1()); // the printed c_u below
    let st = crate::analysis::gyrowheel::settle_driven(&p, voltage, (0.5, 40.0), 250.0);
    s.value(
        "5",
        "(5.8)",
        "speed settled at 0.8 V under the β-loop, 250 s of the nonlinear model (m/s)",
        Some(printed),
        p.steady_speed(voltage),
        p.r * st[ix::W_PHI],
        2e-3,
    );
}

/// §5: the stability bound (5.6), corrected, in the nonlinear model: under the β-loop with k4
/// = 0.5 N m s/rad a push's tilt grows 3 % below the bound and decays 3 % above it (at rest
/// and at 4 rad/s); at rest also the digest's k5 = 30.959 (above the printed bound 29.63,
/// below the corrected 32.29) lets the wheel fall.
pub(super) fn nonlinear(s: &mut Sink) {
    let p = GyroParams { max_torque: 1e3, ..lumped() };
    let push = 0.01;
    let omegas: &[Real] = if s.quick { &[0.0, 4.0] } else { &[0.0, 2.0, 4.0] };
    let mut cases: Vec<(Real, Real, &str)> = vec![(0.0, 30.959, "the digest's k5 = 30.959")];
    for &omega in omegas {
        let bound = p.lateral(omega).k5_bound();
        cases.push((omega, 0.97 * bound, "0.97 × the corrected bound"));
        cases.push((omega, 1.03 * bound, "1.03 × the corrected bound"));
    }
    for (omega, k5, what) in cases {
        let rate = beta_loop_abscissa(&linearize_lateral(&p, omega), 0.5, k5);
        let want = if rate > 0.0 { "grows" } else { "decays" };
        let t_end = (2.0 + 3.0 / rate.abs()).min(40.0);
        let got = tilt_verdict(&p, omega, (0.5, k5), push, t_end);
        s.text(
            "5",
            "(5.6)",
            format!(
                "nonlinear model, ω = {omega} rad/s, k5 = {k5:.3} ({what}): the tilt after a push over {t_end:.1} s"
            ),
            want,
            want,
            got,
        );
    }
}

/// §5: the first condition of (5.6), `(H + g12)(H + g21) > a11 c2`, i.e. `H > H_min` (2.7079
/// N m s at rest, 0.1904 at 4 rad/s, §3.G): below it no β-loop stabilizes. The simulated
/// `H_min` is where the λ¹ coefficient of the β-loop's characteristic polynomial (from the
/// eigenvalues of the numerical linearization of the nonlinear model, the λ = 0 of the first
/// integral left out) changes sign; in the nonlinear model a rotor 10 % below it lets the
/// wheel fall even with k5 ten times the bound it would need, 10 % above it holds.
pub(super) fn first_condition(s: &mut Sink) {
    let base = GyroParams { max_torque: 1e3, ..lumped() };
    let with_h = |h: Real| GyroParams { rotor_speed: h / base.C4, ..base };
    for (omega, want) in [(0.0, 2.7079), (4.0, 0.1904)] {
        // The λ¹ coefficient of the quartic Π(λ − z) over the four movable roots: −e3(z).
        let lambda1 = |h: Real| {
            let l = linearize_lateral(&with_h(h), omega);
            let k = nalgebra::RowVector5::new(0.0, 0.0, 0.0, 0.5, 40.0);
            let a: SMatrix<Real, 5, 5> = l.a - l.b * k;
            let ev = eigenvalues(&a);
            let z: Vec<Complex<Real>> = {
                let mut v = ev.clone();
                v.sort_by(|x, y| x.norm().total_cmp(&y.norm()));
                v[1..].to_vec()
            };
            let mut e3 = Complex::new(0.0, 0.0);
            for i in 0..4 {
                for j in i + 1..4 {
                    for k in j + 1..4 {
                        e3 += z[i] * z[j] * z[k];
                    }
                }
            }
            -e3.re
        };
        let got = roots(lambda1, 0.5 * want, 2.0 * want, 200).first().copied().unwrap_or(Real::NAN);
        s.value(
            "5",
            "(5.6)",
            format!("H_min at omega = {omega} (N m s): the β-loop's λ¹ coefficient changes sign"),
            None,
            want,
            got,
            5e-5,
        );
    }
    for (factor, want) in [(0.9, "grows"), (1.1, "decays")] {
        let p = with_h(factor * 2.7079);
        let c = p.lateral(0.0);
        let margin = c.gyro_margin();
        // The best-damped β-loop of a small grid: above H_min the fastest decay, below it the
        // slowest growth (k5 up to ten times the bound the robot at H_min · 1.1 needs).
        let lin = linearize_lateral(&p, 0.0);
        let scale = if margin > 0.0 { c.k5_bound() } else { with_h(1.1 * 2.7079).lateral(0.0).k5_bound() };
        let (k4, k5, rate) = [0.05, 0.2, 0.5, 2.0, 5.0, 20.0]
            .iter()
            .flat_map(|&k4| [1.2, 1.5, 2.0, 3.0, 5.0, 10.0].map(|f| (k4, f * scale)))
            .map(|(k4, k5)| (k4, k5, beta_loop_abscissa(&lin, k4, k5)))
            .min_by(|a, b| a.2.total_cmp(&b.2))
            .expect("a grid");
        let t_end = (2.0 + 3.0 / rate.abs()).min(60.0);
        let got = tilt_verdict(&p, 0.0, (k4, k5), 0.01, t_end);
        s.text(
            "5",
            "(5.6)",
            format!(
                "nonlinear model at rest, H = {factor} × H_min, the best β-loop of a grid (k4 = {k4}, k5 = {k5:.1}): \
                 the tilt after a push over {t_end:.1} s (linear rate {rate:.4} 1/s)"
            ),
            want,
            want,
            got,
        );
    }
}
