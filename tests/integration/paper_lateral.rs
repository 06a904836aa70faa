//! §2.4: controllability and observability of the lateral motion with the ruler sensor,
//! (2.51)–(2.56), from a numerical linearization of our dimensional model (digest §1.5,
//! errata 20–22, table 3.C).

use env_core::analysis::dimensionless::{
    Scales, controllability_det, critical_ruler_positions, dimensional_ruler_position, lateral_b4,
    lateral_to_dimensionless, observability_det, realize, reduced_critical_ruler_position, ruler_output,
};
use env_core::analysis::{
    Linearization, controllability_matrix, linearize_lateral, linearize_lateral_reduced, observability_matrix,
};
use env_core::models::DriveParams;
use nalgebra::{DMatrix, RowVector3, RowVector4, Vector4};
use wheelgym_tests::{assert_abs, assert_rel, printed_critical_ruler_positions};

/// The sets of digest table 3.C: (τ, ν, α), the corrected critical h (None: complex), the
/// printed (2.56) values, det K for B4 = (0,0,0,1/τ)ᵀ.
type TableRow = ((f64, f64, f64), Option<(f64, f64)>, (f64, f64), f64);
const TABLE_3C: [TableRow; 4] = [
    ((0.1, 1.0, 1.0), Some((0.114922, 0.435078)), (0.079744, 0.470256), 10000.0),
    ((0.3, 0.5, 0.7), Some((0.307638, 0.398196)), (0.186871, 0.518962), 86.4198),
    ((0.05, 0.75, -0.05), Some((-0.002601, -0.068649)), (-0.001183, -0.070067), -8000.0),
    ((0.2, 2.0, -1.0), None, (0.0, -0.8), -625.0),
];

/// The dimensional lateral system (y, ψ, Ω, i_δ) of the robot realizing `(τ, ν)` at the
/// straight motion of `α`, linearized numerically and mapped onto (2.51).
fn lateral(tau: f64, nu: f64, alpha: f64) -> Linearization<4, 1> {
    let p = realize(&DriveParams { battery_voltage: f64::INFINITY, ..DriveParams::proposed() }, tau, nu);
    let v0 = alpha * Scales::of(&p).speed();
    lateral_to_dimensionless(&p, &linearize_lateral(&p, v0))
}

/// `σ_min / σ_max` of a matrix.
fn singular_ratio(m: &DMatrix<f64>) -> f64 {
    let sv = m.singular_values();
    sv.min() / sv.max()
}

/// The corrected (2.53) (digest erratum 20): the controllability matrix of the numerically
/// linearized lateral system has `det K = α/τ⁴` (1e-7 relative), the digest's table 3.C values
/// (10000, 86.4198, −8000, −625, to their printed digits), and NOT the printed `det K = α`
/// (which belongs to `B4 = (0,0,0,1)ᵀ`: reproduced with that B to 1e-7). The numerical B is
/// the corrected `B4 = (0,0,0,1/τ)ᵀ` (1e-9 relative).
#[test]
fn controllability_det_2_53_corrected() {
    for ((tau, nu, alpha), _, _, det_k) in TABLE_3C {
        let lin = lateral(tau, nu, alpha);
        assert!((lin.b - lateral_b4(tau)).abs().max() < 1e-9 / tau, "B = {}", lin.b);
        let det = controllability_matrix(&lin.a, &lin.b).determinant();
        assert_rel(&format!("det K at {tau}, {nu}, {alpha}"), det, controllability_det(tau, alpha), 1e-7);
        assert_abs(&format!("det K at {tau}, {nu}, {alpha} vs table 3.C"), det, det_k, 5e-5 * det_k.abs().max(1.0));
        assert!(rel(det, alpha) > 0.5, "det K must not be the printed α: {det} vs {alpha}");
        let printed_b = Vector4::new(0.0, 0.0, 0.0, 1.0);
        assert_rel("det K with B = e4", controllability_matrix(&lin.a, &printed_b).determinant(), alpha, 1e-7);
    }
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// (2.55) (digest §1.5, confirmed): the observability determinant of the numerically
/// linearized lateral system with the ruler row (1, h, 0, 0) of (2.52) is
/// `α[(ν + α)h² − α(1 + ατ)h + α²τ]/τ`, to 1e-7 of the size of its terms, for several h.
#[test]
fn observability_det_2_55() {
    for ((tau, nu, alpha), ..) in TABLE_3C {
        let lin = lateral(tau, nu, alpha);
        for h in [-1.0, -0.3, -0.05, 0.0, 0.2, 0.45, 2.0] {
            let det = observability_matrix(&lin.a, &ruler_output(h)).determinant();
            let want = observability_det(tau, nu, alpha, h);
            let size = alpha.abs()
                * ((nu + alpha).abs() * h * h + (alpha * (1.0 + alpha * tau) * h).abs() + alpha * alpha * tau)
                / tau;
            assert_abs(&format!("det N at τ = {tau}, ν = {nu}, α = {alpha}, h = {h}"), det, want, 1e-7 * size);
        }
    }
}

/// The corrected critical ruler positions (2.56) (digest erratum 21, table 3.C): our closed
/// form gives the table's h1, h2 (to their 6 decimals) and None for the complex case; at them
/// the observability matrix of the numerical linearization is singular (σ_min/σ_max ≤ 1e-10),
/// while at the printed (2.56) values (reproduced to 6 decimals) it is not (σ_min/σ_max ≥ 1e-5,
/// as it is for the spurious printed 0.0, −0.8 of the complex case).
#[test]
fn critical_ruler_positions_2_56_corrected() {
    for ((tau, nu, alpha), corrected, printed, _) in TABLE_3C {
        let lin = lateral(tau, nu, alpha);
        let ratio = |h: f64| singular_ratio(&observability_matrix(&lin.a, &ruler_output(h)));
        let ours = critical_ruler_positions(tau, nu, alpha);
        match (ours, corrected) {
            (Some((h1, h2)), Some((w1, w2))) => {
                assert_abs("h1 vs table 3.C", h1, w1, 5e-7);
                assert_abs("h2 vs table 3.C", h2, w2, 5e-7);
                for h in [h1, h2] {
                    assert!(
                        ratio(h) <= 1e-10,
                        "N not singular at the corrected h = {h} ({tau}, {nu}, {alpha}): {:e}",
                        ratio(h)
                    );
                }
            }
            (None, None) => {}
            other => panic!("critical positions at ({tau}, {nu}, {alpha}): {other:?}"),
        }
        let (p1, p2) = printed_critical_ruler_positions(tau, nu, alpha);
        assert_abs("printed h1", p1, printed.0, 5e-7);
        assert_abs("printed h2", p2, printed.1, 5e-7);
        for h in [p1, p2] {
            assert!(ratio(h) >= 1e-5, "N singular at the printed h = {h} ({tau}, {nu}, {alpha}): {:e}", ratio(h));
        }
    }
}

/// The roots in h0 (m) of `det N(h0)` for the dimensional lateral system with the ruler output
/// `y + h0 ψ`, a quadratic in h0 fitted through three exact evaluations.
fn dimensional_critical_positions(a: &nalgebra::SMatrix<f64, 4, 4>) -> (f64, f64) {
    let det = |h0: f64| observability_matrix(a, &RowVector4::new(1.0, h0, 0.0, 0.0)).determinant();
    let (d0, d1, dm) = (det(0.0), det(0.1), det(-0.1));
    let qa = (d1 + dm - 2.0 * d0) / (2.0 * 0.01);
    let qb = (d1 - dm) / (2.0 * 0.1);
    let disc = (qb * qb - 4.0 * qa * d0).sqrt();
    let (r1, r2) = ((-qb - disc) / (2.0 * qa), (-qb + disc) / (2.0 * qa));
    (r1.min(r2), r1.max(r2))
}

/// The proposed robot at U1 = U2 = 12 V (digest table 3.C, erratum 22): α = −0.16234,
/// V0 = 1.053 m/s; dimensionless critical h = −0.000855 and −0.174224, i.e. ruler distances
/// ahead of the axle h0 = h L_h = 0.33 mm and 68.16 mm (to the printed digits), found both from
/// the closed form and as the roots of the observability determinant of the numerically
/// linearized dimensional system with output `y + h0 ψ` (1e-6 relative). Without drive
/// transients (τ = 0, the reduced model) a single critical position remains,
/// h0 = L_h α/(α+ν) = 68.553 mm, equal to the stability boundary of the proportional ruler law
/// J V0/(m1 a V0 + k_Ω) (1e-9 relative) and the root of the reduced 3×3 observability
/// determinant.
#[test]
fn proposed_robot_critical_ruler_positions() {
    let p = DriveParams::proposed();
    let s = Scales::of(&p);
    let alpha = 24.0 * p.alpha_per_volt();
    let v0 = p.straight_speed(12.0);
    assert_abs("α", alpha, -0.16234, 5e-6);
    assert_abs("V0", v0, 1.053, 5e-4);
    assert_rel("α = V0 T_h / L_h", alpha, v0 / s.speed(), 1e-12);
    let (h1, h2) = critical_ruler_positions(p.tau(), p.nu(), alpha).expect("real critical positions");
    assert_abs("h1", h1, -0.000855, 5e-7);
    assert_abs("h2", h2, -0.174224, 5e-7);
    let (mm1, mm2) = (1e3 * dimensional_ruler_position(&p, h1), 1e3 * dimensional_ruler_position(&p, h2));
    assert_abs("h0_1 (mm)", mm1, 0.33, 0.005);
    assert_abs("h0_2 (mm)", mm2, 68.16, 0.005);
    let lin = linearize_lateral(&p, v0);
    let (n1, n2) = dimensional_critical_positions(&lin.a);
    assert_rel("h0_1 from the numerical det N", n1, mm1 * 1e-3, 1e-6);
    assert_rel("h0_2 from the numerical det N", n2, mm2 * 1e-3, 1e-6);

    let h0 = dimensional_ruler_position(&p, reduced_critical_ruler_position(p.nu(), alpha));
    assert_abs("τ = 0 critical h0 (mm)", 1e3 * h0, 68.553, 5e-4);
    let k = p.force_constant();
    let k_omega = 2.0 * k * k * p.half_track * p.half_track / p.resistance;
    let boundary = p.inertia() * v0 / (p.platform_mass * p.com_offset * v0 + k_omega);
    assert_rel("P-law boundary = τ = 0 critical h0", boundary, h0, 1e-9);
    let red = linearize_lateral_reduced(&p, v0);
    let det = |h: f64| observability_matrix(&red.a, &RowVector3::new(1.0, h, 0.0)).determinant();
    let (d0, d1) = (det(0.0), det(0.1));
    let root = -d0 * 0.1 / (d1 - d0);
    assert!((det(0.05) - 0.5 * (d0 + d1)).abs() < 1e-9 * d0.abs(), "det N3 is linear in h0");
    assert_rel("τ = 0 critical h0 from the numerical reduced det N", root, h0, 1e-6);
}
