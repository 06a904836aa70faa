//! §5, the gyrowheel: the nonlinear model (Kane's equations, `env-core/derive/gyrowheel.py`)
//! against the paper's linearizations and stability results, with the digest's corrections
//! (§1.8, errata 33–39) and reference numbers (§3.G).
//!
//! The digest's numbers idealize the pinion two ways: its lateral model puts the pinion's
//! mass at the wheel centre (`m1 = 10 kg` of wheel, housing, rotor and pinion), its (5.9)
//! numbers keep the pinion's mass at `r2 + r3` below the centre but not its weight. The default
//! robot has the pinion where it is, with its weight (erratum 36), so the tests check (a) the
//! linearization against the closed forms with the pinion's terms for the default and random
//! robots, and (b) the §3.G numbers on the robot of the digest's own lateral model
//! ([`lumped`]) and for the terms the pinion's weight does not enter.

use env_core::analysis::gyrowheel::{
    lateral_closed_form, linearize_lateral, linearize_longitudinal, longitudinal_closed_form, steady_voltage,
};
use env_core::analysis::{Linearization, controllability_matrix, eigenvalues, observability_matrix};
use env_core::models::gyrowheel::{GyroInput, GyroParams, GyroState, derivative, ix, steady_state};
use nalgebra::{Complex, DMatrix, SMatrix};
use rand::{Rng, SeedableRng};
use wheelgym_tests::{assert_abs, assert_rel, c};

/// The digest's lateral model of the proposed robot (§3.G): wheel, housing, rotor and pinion
/// as one 10 kg mass at the wheel centre, no pinion inertia.
fn lumped() -> GyroParams {
    GyroParams { m1: 10.0, m3: 0.0, Ip: 0.0, ..GyroParams::proposed() }
}

/// Each wanted eigenvalue has its own computed one within `tol` (real and imaginary parts).
fn assert_near_spectrum(what: &str, got: &[Complex<f64>], want: &[Complex<f64>], tol: f64) {
    assert_eq!(got.len(), want.len(), "{what}");
    let mut used = vec![false; got.len()];
    for w in want {
        let (k, err) = got
            .iter()
            .enumerate()
            .filter(|(k, _)| !used[*k])
            .map(|(k, g)| (k, (g.re - w.re).abs().max((g.im - w.im).abs())))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(err <= tol, "{what}: {w} is {err:.2e} from the nearest of {got:.7?}");
        used[k] = true;
    }
}

/// A random robot about the proposed one (each parameter within ±30 %).
fn random_robot(rng: &mut impl Rng) -> GyroParams {
    let mut f = || rng.random_range(0.7..1.3);
    let p = GyroParams::proposed();
    GyroParams {
        r: p.r * f(),
        m1: p.m1 * f(),
        A1: p.A1 * f(),
        C1: p.C1 * f(),
        m2: p.m2 * f(),
        a: p.a * f(),
        A2: p.A2 * f(),
        B2: p.B2 * f(),
        C2: p.C2 * f(),
        A3: p.A3 * f(),
        C3: p.C3 * f(),
        A4: p.A4 * f(),
        C4: p.C4 * f(),
        m3: p.m3 * f(),
        Ip: p.Ip * f(),
        r3: p.r3 * f(),
        ..p
    }
}

fn assert_matrices_close<const R: usize, const C: usize>(
    what: &str,
    got: &SMatrix<f64, R, C>,
    want: &SMatrix<f64, R, C>,
    rel: f64,
) {
    let scale = want.amax().max(1e-300);
    for i in 0..R {
        for j in 0..C {
            let (g, w) = (got[(i, j)], want[(i, j)]);
            // Relative to the entry, with a floor of 1e-3 of the largest (for the zeros).
            assert!((g - w).abs() <= rel * w.abs().max(1e-3 * scale), "{what} ({i},{j}): got {g}, want {w}");
        }
    }
}

/// The corrected (5.5) (reconstructed row 4, digest erratum 33) is the numerical linearization
/// of the nonlinear model at (5.2), entry by entry, for the proposed robot at ω = 0 and
/// 4 rad/s and for 20 random robots at random speeds.
#[test]
fn lateral_linearization_is_the_corrected_5_5() {
    let p = GyroParams::proposed();
    for omega in [0.0, 4.0] {
        let (num, closed) = (linearize_lateral(&p, omega), lateral_closed_form(&p, omega));
        assert_matrices_close(&format!("A at ω = {omega}"), &num.a, &closed.a, 1e-8);
        assert_matrices_close(&format!("U at ω = {omega}"), &num.b, &closed.b, 1e-8);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for k in 0..20 {
        let p = random_robot(&mut rng);
        let omega = rng.random_range(-8.0..8.0);
        let (num, closed) = (linearize_lateral(&p, omega), lateral_closed_form(&p, omega));
        assert_matrices_close(&format!("robot {k}, A at ω = {omega}"), &num.a, &closed.a, 1e-7);
        assert_matrices_close(&format!("robot {k}, U at ω = {omega}"), &num.b, &closed.b, 1e-7);
    }
}

/// §3.G: the open-loop eigenvalues of the lateral motion, 0, ±5.66671, ±143.20708i at ω = 0
/// and 0, ±5.66298, ±143.30152i at ω = 4 rad/s (one positive, one negative, one zero and a
/// pure-imaginary pair, as §5 states), from the nonlinear model of the digest's robot.
#[test]
fn lateral_eigenvalues_are_those_of_3g() {
    let p = lumped();
    let cases = [(0.0, 5.66671, 143.20708), (4.0, 5.66298, 143.30152)];
    for (omega, real, nutation) in cases {
        let ev = linearize_lateral(&p, omega).eigenvalues();
        let want = [c(real, 0.0), c(0.0, nutation), c(0.0, -nutation), c(0.0, 0.0), c(-real, 0.0)];
        // Printed to 5 decimals: half a unit of the last digit.
        assert_near_spectrum(&format!("ω = {omega}"), &ev, &want, 0.5e-5);
    }
    // The coefficients of the table.
    let l0 = p.lateral(0.0);
    assert_abs("a11", l0.a11, 0.2475, 1e-12);
    assert_abs("a22", l0.a22, 0.9226, 1e-12);
    assert_abs("a3", l0.a3, 0.0175, 1e-12);
    assert_abs("H", l0.h, 9.42478, 0.5e-5);
    assert_abs("c2", l0.c2, 29.6262, 0.5e-4);
    let l4 = p.lateral(4.0);
    assert_abs("g12", l4.g12, 1.4, 1e-12);
    assert_abs("g21", l4.g21, 4.42, 1e-12);
}

/// The first integral a11ψ̇ − (H+g12)θ − Hβ of the linear lateral model: w = (a11, −(H+g12),
/// 0, 0, −H) is a left null vector of both A and U of the numerical linearization, so the
/// lateral system is not controllable (det ≡ 0), and every closed loop keeps λ = 0.
#[test]
fn the_first_integral_and_uncontrollability() {
    for p in [GyroParams::proposed(), lumped()] {
        for omega in [0.0, 4.0, -3.0] {
            let l = linearize_lateral(&p, omega);
            let k = p.lateral(omega);
            let w = nalgebra::RowVector5::new(k.a11, -(k.h + k.g12), 0.0, 0.0, -k.h);
            let wa = w * l.a;
            let scale = l.a.amax() * w.amax();
            assert!(wa.amax() < 1e-9 * scale, "wA = {wa} at ω = {omega}");
            assert!((w * l.b)[0].abs() < 1e-9 * l.b.amax() * w.amax(), "wU at ω = {omega}");
            let ctrb = controllability_matrix(&l.a, &l.b);
            let sv = ctrb.singular_values();
            assert!(sv.min() < 1e-9 * sv.max(), "controllability matrix of full rank at ω = {omega}: {sv}");
            // Any β feedback keeps the zero root.
            let ev = closed_loop(&l, 0.5, 40.0).eigenvalues();
            assert!(ev.iter().any(|z| z.norm() < 1e-7), "{ev:?}");
        }
    }
}

/// The lateral observability with β measured, h = e5 (erratum 34: five entries): the digest's
/// determinant −7.296466e12 at ω = 0 and −9.451094e12 at 4 rad/s, and its closed form;
/// measuring only β̇ (e4) is not enough.
#[test]
fn lateral_observability_from_beta() {
    let p = lumped();
    for (omega, want) in [(0.0, -7.296466e12), (4.0, -9.451094e12)] {
        let l = linearize_lateral(&p, omega);
        let h = nalgebra::RowVector5::new(0.0, 0.0, 0.0, 0.0, 1.0);
        let det = observability_matrix(&l.a, &h).determinant();
        assert_abs(&format!("det at ω = {omega}"), det, want, 0.5e6);
        let k = p.lateral(omega);
        let (h_, a11, a22, a3, c2, g12, g21) = (k.h, k.a11, k.a22, k.a3, k.c2, k.g12, k.g21);
        let inner = h_ * h_ * a22 + h_ * a22 * g12 - h_ * a3 * g21 + a11 * a3 * c2 - a3 * g12 * g21;
        let closed = -h_ * c2 * inner * inner / (a11 * a11 * a22.powi(3) * a3.powi(3));
        assert_rel("closed form", det, closed, 1e-6);
        let h4 = nalgebra::RowVector5::new(0.0, 0.0, 0.0, 1.0, 0.0);
        let sv = observability_matrix(&l.a, &h4).singular_values();
        assert!(sv.min() < 1e-9 * sv.max(), "observable from β̇ alone: {sv}");
    }
}

/// `A − U K` for `u = −(k4 β̇ + k5 β)`.
fn closed_loop(l: &Linearization<5, 1>, k4: f64, k5: f64) -> Linearization<5, 1> {
    let k = nalgebra::RowVector5::new(0.0, 0.0, 0.0, k4, k5);
    Linearization { a: l.a - l.b * k, b: l.b }
}

/// The corrected second condition of (5.6) (erratum 35): k5 > c2H²/((H+g12)(H+g21) − a11c2),
/// 32.2918 at ω = 0 and 18.4629 at 4 rad/s (printed: 29.6262, 17.5595), with the first
/// condition's margins 81.4940 and 142.5342; the digest's closed loops at k4 = 0.5: k5 =
/// 30.959 has the eigenvalue 0.89874, k5 = 32.615 the pair −0.22781 ± 0.49255i; and the
/// linearization's abscissa changes sign at the corrected bound, not at the printed one.
#[test]
fn the_corrected_k5_bound_of_5_6() {
    let p = lumped();
    for (omega, bound, printed, margin) in [(0.0, 32.2918, 29.6262, 81.4940), (4.0, 18.4629, 17.5595, 142.5342)] {
        let k = p.lateral(omega);
        // Printed to 4 decimals: half a unit of the last digit.
        assert_abs("bound", k.k5_bound(), bound, 0.5e-4);
        assert_abs("printed bound", k.k5_bound_printed(), printed, 0.5e-4);
        assert_abs("margin", k.gyro_margin(), margin, 0.5e-4);
        let l = linearize_lateral(&p, omega);
        let abscissa = |k5: f64| {
            // The movable roots: all but the zero root of the first integral.
            eigenvalues(&closed_loop(&l, 0.5, k5).a)
                .iter()
                .filter(|z| z.norm() > 1e-7)
                .map(|z| z.re)
                .fold(f64::MIN, f64::max)
        };
        assert!(abscissa(bound * 0.999) > 0.0 && abscissa(bound * 1.001) < 0.0, "ω = {omega}");
        assert!(abscissa((printed + bound) / 2.0) > 0.0, "between the printed and the corrected bound");
    }
    let l = linearize_lateral(&p, 0.0);
    let ev = eigenvalues(&closed_loop(&l, 0.5, 30.959).a);
    assert!(ev.iter().any(|z| (z.re - 0.89874).abs() < 0.5e-5 && z.im == 0.0), "{ev:?}");
    assert!(ev.iter().any(|z| (z.re + 1.35825).abs() < 1e-5 && z.im == 0.0), "{ev:?}");
    let ev = eigenvalues(&closed_loop(&l, 0.5, 32.615).a);
    // The digest prints −0.22781 ± 0.49255i; its own (5.5) and coefficients give
    // −0.22781 ± 0.49277i (the real part to its digits, the imaginary part 2.2e-4 off, a slip
    // of the digest's): the real part is checked to the printed digits, the imaginary to 3e-4.
    assert!(ev.iter().any(|z| (z.re + 0.22781).abs() < 0.5e-5 && (z.im.abs() - 0.49255).abs() < 3e-4), "{ev:?}");
}

fn tilt_envelope(p: &GyroParams, omega: f64, k4: f64, k5: f64, push: f64, t_end: f64, window: f64) -> (f64, f64) {
    env_core::analysis::gyrowheel::tilt_envelope(p, omega, k4, k5, push, t_end, window).expect("finite")
}

/// The corrected bound separates growing from decaying tilt in the nonlinear simulation: at
/// ω = 0 the digest's k5 = 30.959 (above the printed bound, below the corrected one) lets the
/// tilt grow until the wheel falls, k5 = 32.615 damps it; at ω = 4 rad/s the same 3 % either
/// side of the corrected 18.4629.
#[test]
fn the_k5_bound_separates_growing_from_decaying_tilt_in_the_nonlinear_model() {
    let p = GyroParams { max_torque: 1e3, ..lumped() };
    let push = 0.01; // rad/s
    let (first, last) = tilt_envelope(&p, 0.0, 0.5, 30.959, push, 10.0, 1.0);
    assert!(last > 20.0 * first, "k5 = 30.959 at rest: {first} -> {last}");
    let (first, last) = tilt_envelope(&p, 0.0, 0.5, 32.615, push, 20.0, 1.0);
    assert!(last < 0.1 * first, "k5 = 32.615 at rest: {first} -> {last}");
    let bound = p.lateral(4.0).k5_bound();
    for (k5, grows) in [(0.97 * bound, true), (1.03 * bound, false)] {
        let l = closed_loop(&linearize_lateral(&p, 4.0), 0.5, k5);
        let rate = l.eigenvalues().iter().filter(|z| z.norm() > 1e-7).map(|z| z.re).fold(f64::MIN, f64::max);
        assert_eq!(rate > 0.0, grows);
        let t_end = 2.0 + 3.0 / rate.abs();
        let (first, last) = tilt_envelope(&p, 4.0, 0.5, k5, push, t_end, 1.0);
        if grows {
            assert!(last > 5.0 * first, "k5 = {k5} at 1 m/s: {first} -> {last} (rate {rate})");
        } else {
            assert!(last < 0.2 * first, "k5 = {k5} at 1 m/s: {first} -> {last} (rate {rate})");
        }
    }
}

/// The first condition of (5.6), H > H_min with (H_min + g12)(H_min + g21) = a11 c2: 2.7079
/// N m s at rest and 0.1904 at 4 rad/s (§3.G). Below it no β feedback stabilizes (the λ¹
/// coefficient k4[(H+g12)(H+g21) − a11c2] is negative for every k4 > 0); above it the β-loop
/// with k5 beyond the corrected bound does.
#[test]
fn h_min_of_the_first_condition() {
    let base = lumped();
    for (omega, want) in [(0.0, 2.7079), (4.0, 0.1904)] {
        let k = base.lateral(omega);
        // (H + g12)(H + g21) = a11 c2: a quadratic in H.
        let (b, cc) = (k.g12 + k.g21, k.g12 * k.g21 - k.a11 * k.c2);
        let h_min = (-b + (b * b - 4.0 * cc).sqrt()) / 2.0;
        assert_abs(&format!("H_min at ω = {omega}"), h_min, want, 0.5e-4);
        for (factor, stabilizable) in [(0.9, false), (1.1, true)] {
            let p = GyroParams { rotor_speed: factor * h_min / base.C4, ..base };
            let l = linearize_lateral(&p, omega);
            let best = [0.05, 0.5, 5.0]
                .iter()
                .flat_map(|&k4| (1..400).map(move |i| (k4, i as f64 * 0.5)))
                .map(|(k4, k5)| {
                    eigenvalues(&closed_loop(&l, k4, k5).a)
                        .iter()
                        .filter(|z| z.norm() > 1e-7)
                        .map(|z| z.re)
                        .fold(f64::MIN, f64::max)
                })
                .fold(f64::MAX, f64::min);
            assert_eq!(best < 0.0, stabilizable, "H = {factor} H_min at ω = {omega}: best abscissa {best}");
        }
    }
}

/// (5.9) is the numerical linearization of the nonlinear model about the steady motion, with
/// the pinion's weight kept (erratum 36: `a_c12 g` for `m2 g a` in k1, k2), for the proposed
/// robot and random ones; b1 and b2, which the weight does not enter, are §3.G's −0.000171 and
/// 0.331427, and with `m2 g a` the closed form gives §3.G's k1, k2 and eigenvalues.
#[test]
fn longitudinal_linearization_is_5_9() {
    let p = GyroParams::proposed();
    for voltage in [0.0, 0.8, -2.0] {
        let (num, closed) = (linearize_longitudinal(&p, voltage), longitudinal_closed_form(&p));
        assert_matrices_close(&format!("A3 at U = {voltage}"), &num.a, &closed.a, 1e-7);
        assert_matrices_close(&format!("B at U = {voltage}"), &num.b, &closed.b, 1e-7);
    }
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    for k in 0..10 {
        let p = random_robot(&mut rng);
        let (num, closed) = (linearize_longitudinal(&p, 1.0), longitudinal_closed_form(&p));
        assert_matrices_close(&format!("robot {k}: A3"), &num.a, &closed.a, 1e-7);
        assert_matrices_close(&format!("robot {k}: B"), &num.b, &closed.b, 1e-7);
    }
    let c = p.longitudinal();
    assert_abs("a11", c.a11, 19.60512, 0.5e-5);
    assert_abs("a12", c.a12, 0.00160, 0.5e-5);
    assert_abs("a_c12", c.ac12, 0.49125, 0.5e-5);
    assert_abs("a22", c.a22, 0.12094, 0.5e-5);
    assert_abs("a11 r - ā12", c.a11 * p.r - c.a12_bar, 4.40843, 0.5e-5);
    assert_abs("b1", c.b1, -0.000171, 0.5e-6);
    assert_abs("b2", c.b2, 0.331427, 0.5e-6);
    // §3.G's k1, k2 neglect the pinion's weight (m2 g a).
    let weightless = |k: f64| k * p.m2 * p.a / c.ac12;
    assert_abs("k1 (m2 g a)", weightless(c.k1), 1.090459, 0.5e-6);
    assert_abs("k2 (m2 g a)", weightless(c.k2), 43.377461, 0.5e-6);
    #[rustfmt::skip]
    let a3 = SMatrix::<f64, 3, 3>::from_row_slice(&[
        0.0, 0.0, 1.0,
        weightless(c.k1), -c.b1 / p.r, -c.b1,
        -weightless(c.k2), -c.b2 / p.r, -c.b2,
    ]);
    let want = [
        wheelgym_tests::c(-0.149047, 6.583731),
        wheelgym_tests::c(-0.149047, -6.583731),
        wheelgym_tests::c(-0.032652, 0.0),
    ];
    assert_near_spectrum("§3.G eigenvalues of A3", &eigenvalues(&a3), &want, 0.5e-6);
}

/// The controllability determinant of (5.9), corrected (erratum 38: Δ³, not Δ²), and the
/// observability determinant with z = σ̇ + ẋ/r, H3 = (0, 1/r, 1) (erratum 39), from the
/// numerical linearization: the closed forms with `a_c12 g`; §3.G's 4.860727 and −6088.876
/// with the weightless pinion.
#[test]
fn longitudinal_controllability_and_observability() {
    let p = GyroParams::proposed();
    let l = linearize_longitudinal(&p, 0.8);
    let c = p.longitudinal();
    let (cu, cv, i1, r, g) = (p.c_u, p.c_v, p.i1(), p.r, p.g);
    let det_c = controllability_matrix(&l.a, &l.b).determinant();
    let left = (cu / (cv * i1)).powi(3) * (c.b1 * c.k2 + c.b2 * c.k1) * c.b2 * c.b2;
    let right = cu.powi(3) * i1.powi(3) * c.ac12 * g * (c.a11 * r - c.a12_bar).powi(2) / (c.delta.powi(3) * r.powi(3));
    assert_rel("det K, left form", det_c, left, 1e-7);
    assert_rel("det K, corrected right form", det_c, right, 1e-7);
    let h3 = nalgebra::RowVector3::new(0.0, 1.0 / r, 1.0);
    let det_o = observability_matrix(&l.a, &h3).determinant();
    assert_rel("det O", det_o, -(c.k1 - c.k2 * r).powi(2) / r.powi(3), 1e-7);
    let closed_o = -(c.ac12 * g).powi(2) * (c.a11 * r - c.a12_bar).powi(2) / (c.delta.powi(2) * r.powi(3));
    assert_rel("det O closed form", det_o, closed_o, 1e-7);
    // §3.G (m2 g a for a_c12 g): 4.860727 and −6088.876.
    let w = p.m2 * p.a / c.ac12;
    assert_abs("§3.G det K", det_c * w, 4.860727, 0.5e-6);
    assert_abs("§3.G det O", det_o * w * w, -6088.876, 0.5e-3);
}

/// (5.10): a design with a11 r = ā12 (the platform's centre of mass moved down until it
/// holds) is neither controllable nor observable: b2 = 0 and both determinants vanish, while
/// the proposed robot is far from it (a11 r − ā12 = 4.41 kg m).
#[test]
fn the_singular_design_5_10() {
    let base = GyroParams::proposed();
    // a11 r − (a12 + m2 a + m3 d3) = 0, linear in a.
    let c = base.longitudinal();
    let a = (c.a11 * base.r - c.a12 - base.m3 * (base.r2 + base.r3)) / base.m2;
    let p = GyroParams { a, ..base };
    let c = p.longitudinal();
    assert!((c.a11 * p.r - c.a12_bar).abs() < 1e-12, "{}", c.a11 * p.r - c.a12_bar);
    let l = linearize_longitudinal(&p, 0.5);
    let nominal = linearize_longitudinal(&base, 0.5);
    let dk = |l: &Linearization<3, 1>| controllability_matrix(&l.a, &l.b).determinant();
    let h3 = nalgebra::RowVector3::new(0.0, 1.0 / p.r, 1.0);
    let dobs = |l: &Linearization<3, 1>| observability_matrix(&l.a, &h3).determinant();
    assert!(dk(&l).abs() < 1e-9 * dk(&nominal).abs(), "det K {} vs {}", dk(&l), dk(&nominal));
    assert!(dobs(&l).abs() < 1e-9 * dobs(&nominal).abs(), "det O {} vs {}", dobs(&l), dobs(&nominal));
    assert!(l.a[(2, 1)].abs() < 1e-9, "b2/r = {}", l.a[(2, 1)]);
}

/// The corrected (5.8) (erratum 37: c_v, not c_u, below): the nonlinear model driven at a
/// constant voltage, balanced by the β-loop, settles at r φ̇ = c_u r U/(c_v i1), upright and
/// with the platform hanging (σ → 0).
#[test]
fn the_corrected_steady_speed_5_8() {
    let p = GyroParams::proposed();
    let voltage = 0.8;
    let want = p.steady_speed(voltage);
    assert_rel("(5.8)", want, 1.0, 1e-12);
    let s = env_core::analysis::gyrowheel::settle_driven(&p, voltage, (0.5, 40.0), 250.0);
    let speed = p.r * s[ix::W_PHI];
    assert_rel("settled speed", speed, want, 2e-3);
    assert!(s[ix::LAM].abs() < 1e-3 && (s[ix::PHI] + s[ix::ALPHA]).abs() < 1e-3, "{s:?}");
}

/// The rolling-disc limit (digest §1.8, check 2): H = 0 and nothing but a thin uniform disc
/// (A1 = m r²/4, C1 = m r²/2; platform, housing and pinion vanishingly light) rolls upright
/// when ω² > g/(3r) and falls when ω² < g/(3r), in the nonlinear simulation.
#[test]
fn the_rolling_disc_is_stable_above_g_over_3r() {
    let (m, r) = (5.0, 0.25);
    let tiny = 1e-7;
    let p = GyroParams {
        r,
        m1: m,
        A1: m * r * r / 4.0,
        C1: m * r * r / 2.0,
        m2: tiny,
        a: 0.0,
        A2: tiny,
        B2: tiny,
        C2: tiny,
        A3: tiny,
        C3: tiny,
        A4: tiny,
        C4: 0.0,
        m3: 0.0,
        Ip: 0.0,
        c_v: 0.0,
        c_u: 0.0,
        ..GyroParams::proposed()
    };
    let critical = (p.g / (3.0 * r)).sqrt();
    let k = p.lateral(critical);
    assert!((k.g12 * k.g21 - k.a11 * k.c2).abs() < 1e-5 * k.a11 * k.c2, "the condition's zero is at g/(3r)");
    for (factor, upright) in [(1.15, true), (0.85, false)] {
        let omega = factor * critical;
        let bodies = p.bodies();
        let f = |s: &GyroState| derivative(&p, &bodies, s, &GyroInput::default());
        let mut s = steady_state(omega, 0.0);
        s[ix::W_LAM] = 0.02;
        let mut worst: f64 = 0.0;
        for _ in 0..20_000 {
            s = env_core::analysis::rk4(f, s, 5e-4, 1);
            worst = worst.max(s[ix::LAM].abs());
            if worst > 0.6 {
                break;
            }
        }
        assert_eq!(worst < 0.05, upright, "ω = {factor} ω*: largest tilt {worst}");
    }
}

/// The lateral and longitudinal motions decouple at (5.2), as §5 says: the full 12-state
/// Jacobian has no entry between the lateral states and (σ, φ̇, α̇).
#[test]
fn lateral_and_longitudinal_decouple_at_5_2() {
    let p = GyroParams::proposed();
    let omega = 4.0;
    let full = env_core::analysis::gyrowheel::linearize_full(
        &p,
        &steady_state(omega, 0.3),
        &GyroInput { voltage: steady_voltage(&p, omega), torque: 0.0 },
    );
    let lateral = [ix::W_PSI, ix::LAM, ix::W_LAM, ix::W_BETA, ix::BETA];
    let longitudinal = [ix::PHI, ix::ALPHA, ix::W_PHI, ix::W_ALPHA];
    let a = DMatrix::from_fn(12, 12, |i, j| full.a[(i, j)]);
    for &i in &lateral {
        for &j in &longitudinal {
            assert!(a[(i, j)].abs() < 1e-9 && a[(j, i)].abs() < 1e-9, "({i},{j}): {} {}", a[(i, j)], a[(j, i)]);
        }
    }
}
