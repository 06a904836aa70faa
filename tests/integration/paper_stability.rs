//! §2.3 stability of free motion, (2.40)–(2.45), from a numerical linearization of our
//! dimensional model (2.25) — not of (2.35) — for robots realizing given `(τ, ν)` (digest §1.4
//! and table 3.B).

use env_core::analysis::dimensionless::{
    Scales, circling_char_poly, circling_conditions, circling_equilibria, drive_to_dimensionless, hurwitz_delta3,
    jacobian, realize, straight_eigenvalues, straight_equilibrium, straight_stable, sum_voltage_for_alpha,
};
use env_core::analysis::{Linearization, linearize_drive, straight_motion};
use env_core::models::DriveParams;
use wheelgym_tests::{
    FIG_SETS, abscissa, assert_abs, assert_rel, assert_spectra, c, poly_eval, poly_from_roots, poly_scale,
};

/// The base robot for realizations: the proposed one with the battery limit lifted, since the
/// sets of figs 2.8–2.12 need sum voltages of up to some hundred volts.
fn base() -> DriveParams {
    DriveParams { battery_voltage: f64::INFINITY, ..DriveParams::proposed() }
}

/// The dimensional model linearized at straight motion with dimensionless `α`, for the robot
/// realizing `(τ, ν)`, and that robot.
fn straight_linearization(tau: f64, nu: f64, alpha: f64) -> (DriveParams, Linearization<4, 2>) {
    let p = realize(&base(), tau, nu);
    let (s, u) = straight_motion(&p, alpha * Scales::of(&p).speed());
    assert_rel("U_σ of the straight motion", u.voltage_right + u.voltage_left, sum_voltage_for_alpha(&p, alpha), 1e-12);
    (p, linearize_drive(&p, &s, u))
}

/// The eigenvalues of the 4×4 Jacobian in (V, Ω, i1, i2), times `T_h`.
fn scaled_eigenvalues(p: &DriveParams, lin: &Linearization<4, 2>) -> Vec<nalgebra::Complex<f64>> {
    lin.eigenvalues().into_iter().map(|z| z * p.time_scale()).collect()
}

/// (2.40) at (2.36) for the sets of figs 2.8–2.12 (digest table 3.B): the eigenvalues of our
/// dimensional Jacobian times `T_h` are the roots of (2.40) (1e-6 relative) and the digest's
/// listed eigenvalues (to their 6 decimals: 5e-7 plus 1e-9 relative). The mapped Jacobian is
/// also the analytic Jacobian of (2.35) entry by entry (1e-8 relative).
#[test]
fn straight_motion_spectra_2_40_fig_sets() {
    let listed = [
        vec![c(0.025362, 0.117684), c(0.025362, -0.117684), c(-0.724638, 0.961341), c(-0.724638, -0.961341)],
        vec![c(0.046604, 0.642590), c(0.046604, -0.642590), c(-0.943396, 0.998397), c(-0.943396, -0.998397)],
        vec![c(0.15, 5.429319), c(0.15, -5.429319), c(-1.381966, 0.0), c(-3.618034, 0.0)],
        vec![c(4.449361, 0.0), c(-0.577932, 0.0), c(-0.714286, 0.958315), c(-0.714286, -0.958315)],
        vec![c(15.379368, 0.0), c(-1.0, 1.0), c(-1.0, -1.0), c(-1.079368, 0.0)],
    ];
    for ((name, tau, nu, alpha), want) in FIG_SETS.iter().zip(listed) {
        let (p, lin) = straight_linearization(*tau, *nu, *alpha);
        let ev = scaled_eigenvalues(&p, &lin);
        assert_spectra(
            &format!("{name}: vs roots of (2.40)"),
            &ev,
            &straight_eigenvalues(*tau, *nu, *alpha),
            1e-6,
            0.0,
        );
        assert_spectra(&format!("{name}: vs digest 3.B"), &ev, &want, 1e-9, 5e-7);
        assert!(!straight_stable(*tau, *nu, *alpha) && abscissa(&ev) > 0.0, "{name}: the digest lists it unstable");
        let mapped = drive_to_dimensionless(&p, &lin);
        let exact = jacobian(&straight_equilibrium(*alpha), *tau, *nu);
        let scale = exact.abs().max();
        assert!((mapped.a - exact).abs().max() < 1e-8 * scale, "{name}: mapped A = {} vs {}", mapped.a, exact);
    }
}

/// (2.41) on a grid (digest §1.4): straight motion of our dimensional model is stable (all
/// eigenvalues of the numerical Jacobian in the open left half-plane) iff `α > −1/τ` and
/// `α > −ν`, for α on both sides of −1/τ and of −ν (5 % away from each boundary), and
/// positive α (backward motion); the spectra match (2.40) to 1e-6 relative throughout.
#[test]
fn straight_motion_stability_2_41_grid() {
    let mut counts = [0usize; 2];
    for tau in [0.05, 0.2, 0.69] {
        for nu in [0.5f64, 1.5, 4.0, 11.2] {
            let mut alphas = vec![0.7, -0.2 * nu.min(1.0 / tau)];
            for edge in [-1.0 / tau, -nu] {
                alphas.extend([0.95 * edge, 1.05 * edge]);
            }
            for alpha in alphas {
                let (p, lin) = straight_linearization(tau, nu, alpha);
                let ev = scaled_eigenvalues(&p, &lin);
                assert_spectra(
                    &format!("τ = {tau}, ν = {nu}, α = {alpha}"),
                    &ev,
                    &straight_eigenvalues(tau, nu, alpha),
                    1e-6,
                    1e-12,
                );
                let stable = abscissa(&ev) < 0.0;
                assert_eq!(
                    stable,
                    straight_stable(tau, nu, alpha),
                    "(2.41) at τ = {tau}, ν = {nu}, α = {alpha}: {ev:?}"
                );
                counts[stable as usize] += 1;
            }
        }
    }
    assert!(counts[0] >= 10 && counts[1] >= 10, "both outcomes occur: {counts:?}");
}

/// The corrected (2.42) at (2.37) for figs 2.11/2.12 (digest erratum 14, table 3.B): the
/// characteristic polynomial of our dimensional Jacobian at the circling motion, mapped to
/// dimensionless time and scaled to leading coefficient `τ²`, has the digest's coefficients
/// (0.49, −0.315, 1.014, 3.59, 3.6) and (0.25, −1, 1.65, 13.6, 16.6) (1e-7 relative, they are
/// exact) and equals [`circling_char_poly`]; `Δ3` is −7.819061 and −85.28 (to the printed
/// digits); the eigenvalues times `T_h` are the listed ones (5e-7) and are roots of the
/// corrected (2.42) but not of the printed one (λ² coefficient with `α − ν`); both circles are
/// unstable, as the corrected Hurwitz conditions (2.44)–(2.45) say (ν > 2/τ).
#[test]
fn circling_motion_2_42_figs_2_11_2_12() {
    let cases = [
        (
            FIG_SETS[3],
            [0.49, -0.315, 1.014, 3.59, 3.6],
            -7.819061,
            5e-7,
            vec![c(1.272998, 1.995784), c(1.272998, -1.995784), c(-0.951569, 0.636875), c(-0.951569, -0.636875)],
        ),
        (
            FIG_SETS[4],
            [0.25, -1.0, 1.65, 13.6, 16.6],
            -85.28,
            5e-3,
            vec![c(3.486133, 3.531869), c(3.486133, -3.531869), c(-1.486133, 0.698293), c(-1.486133, -0.698293)],
        ),
    ];
    for ((name, tau, nu, alpha), coeffs, delta3, delta3_tol, listed) in cases {
        let p = realize(&base(), tau, nu);
        let s = Scales::of(&p);
        for eq in circling_equilibria(nu, alpha).expect("α < −ν") {
            let st = s.state_of(&eq);
            let lin = linearize_drive(&p, &st, s.input_of(alpha, 0.0));
            let ev = scaled_eigenvalues(&p, &lin);
            assert_spectra(&format!("{name}: circling spectrum vs digest 3.B"), &ev, &listed, 1e-9, 5e-7);
            let monic = poly_from_roots(&ev);
            let numeric: Vec<f64> = monic.iter().map(|k| k * tau * tau).collect();
            let corrected = circling_char_poly(tau, nu, alpha);
            for i in 0..5 {
                assert_rel(&format!("{name}: coefficient a{i} vs digest"), numeric[i], coeffs[i], 1e-7);
                assert_rel(&format!("{name}: coefficient a{i} vs circling_char_poly"), corrected[i], coeffs[i], 1e-14);
            }
            let numeric: [f64; 5] = numeric.try_into().unwrap();
            assert_abs(&format!("{name}: Δ3"), hurwitz_delta3(&numeric), delta3, delta3_tol);
            let mut printed = corrected;
            printed[2] = 1.0 + tau * (1.0 - nu) - 2.0 * tau * tau * (alpha - nu);
            for z in &ev {
                let r = poly_eval(&corrected, *z).norm() / poly_scale(&corrected, *z);
                assert!(r < 1e-9, "{name}: {z} is not a root of corrected (2.42): {r:e}");
                let r = poly_eval(&printed, *z).norm() / poly_scale(&printed, *z);
                assert!(r > 1e-3, "{name}: {z} is a root of the printed (2.42): {r:e}");
            }
            let cond = circling_conditions(tau, nu, alpha);
            assert!(!cond.nu_below_two_over_tau && !cond.all() && abscissa(&ev) > 0.0, "{name}: {cond:?}");
        }
    }
}

/// The corrected Hurwitz conditions (2.43)–(2.45) against our dimensional model at the circling
/// motion (digest §1.4): stable circles exist (e.g. τ = 0.05, ν = 1, α = −3) and unstable ones
/// with all of (2.45) but not (2.44) (Δ3 < 0); the verdict of [`circling_conditions`] is the
/// sign of the numerical spectral abscissa at every point of a small grid.
#[test]
fn circling_stability_2_44_2_45_grid() {
    let mut counts = [0usize; 2];
    for tau in [0.02, 0.1, 0.3, 0.6] {
        for nu in [0.3, 1.0, 2.5, 5.0] {
            for k in [0.2, 1.0, 4.0, 12.0] {
                let alpha = -nu - k;
                let p = realize(&base(), tau, nu);
                let s = Scales::of(&p);
                let eq = circling_equilibria(nu, alpha).unwrap()[0];
                let lin = linearize_drive(&p, &s.state_of(&eq), s.input_of(alpha, 0.0));
                let ab = abscissa(&scaled_eigenvalues(&p, &lin));
                if ab.abs() < 1e-6 {
                    continue;
                }
                let verdict = circling_conditions(tau, nu, alpha).all();
                assert_eq!(verdict, ab < 0.0, "τ = {tau}, ν = {nu}, α = {alpha}: abscissa {ab}");
                counts[verdict as usize] += 1;
            }
        }
    }
    assert!(counts[0] >= 5 && counts[1] >= 5, "both outcomes occur: {counts:?}");
}
