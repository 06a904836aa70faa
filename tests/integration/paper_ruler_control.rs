//! §4, the closed-loop linear ruler law (4.8)–(4.9) with the digest's sign correction
//! (erratum 29, digest §1.7 and §3.F), on a numerical linearization of our reduced model (2.28)
//! closed by `env_core::control::RulerLaw` (`env_core::analysis::navigation`).

use env_core::analysis::Linearization;
use env_core::analysis::navigation::{
    bisect_critical_ruler_distance, critical_ruler_distance, cubic_roots, ruler_loop_cubic, ruler_loop_linearization,
};
use env_core::models::DriveParams;
use nalgebra::Complex;
use wheelgym_tests::{abscissa, assert_abs, assert_rel, assert_spectra, c};

const V0: f64 = 0.8;

fn closed_loop(k1: f64, k2: f64, h: f64, printed: bool) -> Linearization<4, 0> {
    ruler_loop_linearization(&DriveParams::proposed(), V0, k1, k2, h, printed)
}

fn cubic(k1: f64, k2: f64, h: f64) -> [f64; 4] {
    ruler_loop_cubic(&DriveParams::proposed(), V0, k1, k2, h)
}

fn critical_h(k2: f64) -> f64 {
    critical_ruler_distance(&DriveParams::proposed(), V0, k2)
}

/// Digest §3.F: for k1 = 20 V/m, h_B = 0.25 m, k2 = 2 V s/rad, the linearized closed loop of
/// our reduced model has the roots −33.362 and −0.6308 ± 2.0169i (to the printed digits) plus
/// the longitudinal root −1/T_h (1e-8 relative), and the lateral roots are those of the
/// digest's cubic (1e-8 relative). With k2 = 0, h_B = 0.01 m (k1 = 20) the loop is unstable
/// with roots 0.219 ± 3.0025i.
#[test]
fn closed_loop_roots_3f() {
    let p = DriveParams::proposed();
    let lin = closed_loop(20.0, 2.0, 0.25, false);
    let ev = lin.eigenvalues();
    let mut want = cubic_roots(cubic(20.0, 2.0, 0.25));
    want.push(c(-1.0 / p.time_scale(), 0.0));
    assert_spectra("closed loop vs the cubic of §1.7 and −1/T_h", &ev, &want, 1e-8, 1e-12);
    let lateral: Vec<Complex<f64>> =
        ev.iter().copied().filter(|z| (z.re + 1.0 / p.time_scale()).abs() > 1e-3).collect();
    assert_spectra(
        "closed loop vs digest 3.F",
        &lateral,
        &[c(-33.362, 0.0), c(-0.6308, 2.0169), c(-0.6308, -2.0169)],
        0.0,
        5e-4,
    );
    assert_spectra(
        "closed loop vs digest 3.F (4 decimals)",
        &lateral[..2],
        &[c(-0.6308, 2.0169), c(-0.6308, -2.0169)],
        0.0,
        5e-5,
    );

    let lin = closed_loop(20.0, 0.0, 0.01, false);
    let ev = lin.eigenvalues();
    assert_spectra("k2 = 0, h = 0.01: vs cubic", &ev[..3], &cubic_roots(cubic(20.0, 0.0, 0.01)), 1e-8, 1e-12);
    assert_abs("k2 = 0, h = 0.01: Re", ev[0].re, 0.219, 5e-4);
    assert_abs("k2 = 0, h = 0.01: Im", ev[0].im.abs(), 3.0025, 5e-5);
    assert!(lin.spectral_abscissa() > 0.0);
}

fn bisect_critical(k1: f64, k2: f64) -> f64 {
    bisect_critical_ruler_distance(&DriveParams::proposed(), V0, k1, k2, 1e-4, 0.5).expect("a stability change")
}

/// Digest §1.7/§3.F: the corrected closed loop is stable iff
/// `h_B > J V0/(m1 a V0 + k_Ω + 2 k2 g)`, whatever k1: at V0 = 0.8 m/s the critical h_B is
/// 0.0500 m for k2 = 0 and 0.0231 m for k2 = 2 (to the printed digits); bisection on the
/// numerical closed loop finds the same value (1e-6 relative) for k1 = 5, 20 and 100; 0.1 %
/// either side of it the loop is unstable/stable.
#[test]
fn critical_ruler_distance_3f() {
    assert_abs("critical h_B, k2 = 0", critical_h(0.0), 0.0500, 5e-5);
    assert_abs("critical h_B, k2 = 2", critical_h(2.0), 0.0231, 5e-5);
    for k2 in [0.0, 2.0] {
        let hc = critical_h(k2);
        for k1 in [5.0, 20.0, 100.0] {
            assert_rel(&format!("bisected critical h_B, k1 = {k1}, k2 = {k2}"), bisect_critical(k1, k2), hc, 1e-6);
            assert!(!closed_loop(k1, k2, 0.999 * hc, false).is_stable());
            assert!(closed_loop(k1, k2, 1.001 * hc, false).is_stable());
        }
    }
}

/// Digest erratum 29 (§1.7): with the signs of (4.8)–(4.9) as printed and motor 1 on the
/// right wheel (2.25), the closed loop is unstable for every ruler distance tried (spectral
/// abscissa > 0.1 s⁻¹), while the corrected law is stable at the same gains for h_B above the
/// critical one.
#[test]
fn printed_ruler_law_signs_destabilize() {
    for h in [0.06, 0.1, 0.25, 0.5] {
        for (k1, k2) in [(20.0, 0.0), (20.0, 2.0), (100.0, 1.0)] {
            let printed = closed_loop(k1, k2, h, true);
            assert!(
                abscissa(&printed.eigenvalues()) > 0.1,
                "printed law at h = {h}, k1 = {k1}, k2 = {k2}: {:?}",
                printed.eigenvalues()
            );
            assert!(closed_loop(k1, k2, h, false).is_stable());
        }
    }
}
