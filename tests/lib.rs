//! Shared helpers of wheelgym's cross-crate tests (see `integration/main.rs` for the index).

use env_core::models::{DriveInput, DriveState, DriveStepper};
use nalgebra::Complex;

/// Relative difference `|got − want| / |want|` (absolute when `want` is 0).
pub fn rel_err(got: f64, want: f64) -> f64 {
    if want == 0.0 { got.abs() } else { (got - want).abs() / want.abs() }
}

/// Asserts `|got − want| ≤ tol |want|`, naming the quantity.
#[track_caller]
pub fn assert_rel(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol * want.abs() && got.is_finite(),
        "{what}: got {got:.10e}, want {want:.10e} (relative error {:.2e} > {tol:.1e})",
        rel_err(got, want)
    );
}

/// Asserts `|got − want| ≤ tol`, naming the quantity.
#[track_caller]
pub fn assert_abs(what: &str, got: f64, want: f64, tol: f64) {
    assert!(
        (got - want).abs() <= tol && got.is_finite(),
        "{what}: got {got:.10e}, want {want:.10e} (error {:.2e} > {tol:.1e})",
        (got - want).abs()
    );
}

/// A complex number from its real and imaginary parts.
pub fn c(re: f64, im: f64) -> Complex<f64> {
    Complex::new(re, im)
}

/// Sorts eigenvalues by decreasing real part, then decreasing imaginary part (the order of
/// `env_core::analysis::eigenvalues`), rounding the real part to `1e-9` relative first so that
/// conjugate pairs and near-equal real parts keep a deterministic order.
pub fn sorted(v: impl IntoIterator<Item = Complex<f64>>) -> Vec<Complex<f64>> {
    let mut v: Vec<Complex<f64>> = v.into_iter().collect();
    v.sort_by(|x, y| {
        let (a, b) = (x.re, y.re);
        if (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-300) { y.im.total_cmp(&x.im) } else { b.total_cmp(&a) }
    });
    v
}

/// Asserts two spectra agree entry by entry after [`sorted`]: the real and the imaginary parts
/// each within `rel |want| + abs` (so `abs = 5e-7` checks values printed to 6 decimals).
#[track_caller]
pub fn assert_spectra(what: &str, got: &[Complex<f64>], want: &[Complex<f64>], rel: f64, abs: f64) {
    assert_eq!(got.len(), want.len(), "{what}: spectrum sizes");
    let (g, w) = (sorted(got.iter().copied()), sorted(want.iter().copied()));
    for (a, b) in g.iter().zip(&w) {
        let err = (a.re - b.re).abs().max((a.im - b.im).abs());
        assert!(
            err <= rel * b.norm() + abs,
            "{what}: eigenvalue {a:.9} vs {b:.9} (error {err:.2e}); all: {g:.7?} vs {w:.7?}"
        );
    }
}

/// The largest real part of a spectrum.
pub fn abscissa(ev: &[Complex<f64>]) -> f64 {
    ev.iter().map(|z| z.re).fold(f64::NEG_INFINITY, f64::max)
}

/// Runs `periods` control periods of `stepper` from `s0` at constant voltages `u`.
pub fn run(stepper: &DriveStepper, s0: DriveState, u: DriveInput, periods: usize) -> DriveState {
    let mut s = s0;
    let mut sc = s.heading.sin_cos();
    for _ in 0..periods {
        stepper.step(&mut s, &mut sc, u);
    }
    s
}

/// Evaluates the polynomial `coeffs` (highest power first) at `z`.
pub fn poly_eval(coeffs: &[f64], z: Complex<f64>) -> Complex<f64> {
    coeffs.iter().fold(Complex::new(0.0, 0.0), |acc, &k| acc * z + k)
}

/// The size of the terms of `coeffs` at `z`, `Σ |a_i| |z|^i`: the scale for residuals of
/// [`poly_eval`].
pub fn poly_scale(coeffs: &[f64], z: Complex<f64>) -> f64 {
    coeffs.iter().fold(0.0, |acc, &k| acc * z.norm() + k.abs())
}

/// The real coefficients (highest power first, monic) of `Π (λ − z_i)` for a spectrum closed
/// under conjugation.
pub fn poly_from_roots(roots: &[Complex<f64>]) -> Vec<f64> {
    let mut p = vec![Complex::new(1.0, 0.0)];
    for z in roots {
        let mut q = vec![Complex::new(0.0, 0.0); p.len() + 1];
        for (i, a) in p.iter().enumerate() {
            q[i] += a;
            q[i + 1] -= a * z;
        }
        p = q;
    }
    p.iter().map(|z| z.re).collect()
}

/// The critical ruler positions of (2.56) **as printed** (with the wrong discriminant
/// `α²τ² − 2(ν + α)τ + 1`, digest erratum 21), for showing that they are not critical.
pub fn printed_critical_ruler_positions(tau: f64, nu: f64, alpha: f64) -> (f64, f64) {
    let disc = alpha * alpha * tau * tau - 2.0 * (nu + alpha) * tau + 1.0;
    let k = alpha / (2.0 * (nu + alpha));
    (k * (1.0 + alpha * tau - disc.sqrt()), k * (1.0 + alpha * tau + disc.sqrt()))
}

/// The `(name, τ, ν, α)` sets of the paper's figures 2.8–2.12 (digest table 3.B).
pub use env_core::analysis::free_motion::FIGURE_SETS as FIG_SETS;
