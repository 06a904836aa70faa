//! Numerical linearization: Jacobians by central differences, and the drive model of §2.2
//! linearized about an operating point.
//!
//! [`jacobians`] differentiates any `ẋ = f(x, u)` with the fourth-order central stencil
//! `f'(x) ≈ [8(f(x+h) − f(x−h)) − (f(x+2h) − f(x−2h))] / (12h)`, with the step chosen per
//! component relative to its magnitude, `h_i = ε^{1/5} max(|x_i|, s_i)` (`ε` the machine epsilon,
//! `s_i` a scale floor, 1 by default). The truncation error is `O(h⁴)` and the rounding error
//! `O(ε/h)`, so the result is good to about `ε^{4/5} ≈ 3e-13` relative for smooth `f`, and
//! exact up to rounding for `f` linear in the perturbed component.
//!
//! The drive conveniences ([`linearize_drive`], [`linearize_drive_reduced`],
//! [`linearize_lateral`], [`linearize_lateral_reduced`]) differentiate
//! [`derivative`](crate::models::derivative) itself, the model the simulator integrates, so
//! their results can be checked against the paper's closed forms (2.40)–(2.42), (2.51)–(2.56).
//! The dynamic states (V, Ω, i1, i2) do not depend on position or heading, so the Jacobians in
//! those states are self-contained. Voltage saturation at ± `battery_voltage` is part of the
//! model: linearize only where both voltages are strictly inside it.

use crate::math::Real;
use crate::models::{DriveInput, DriveParams, DriveState, derivative};
use nalgebra::{Complex, DMatrix, SMatrix};

/// A linear(ized) system `ẋ = A x + B u` (deviations from the operating point).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Linearization<const N: usize, const M: usize> {
    /// `A = ∂f/∂x` (N×N).
    pub a: SMatrix<Real, N, N>,
    /// `B = ∂f/∂u` (N×M).
    pub b: SMatrix<Real, N, M>,
}

impl<const N: usize, const M: usize> Linearization<N, M> {
    /// The eigenvalues of `A`, sorted by decreasing real part, then by decreasing imaginary part.
    pub fn eigenvalues(&self) -> Vec<Complex<Real>> {
        eigenvalues(&self.a)
    }

    /// The largest real part of the eigenvalues of `A` (the spectral abscissa).
    pub fn spectral_abscissa(&self) -> Real {
        self.eigenvalues().first().map_or(Real::NEG_INFINITY, |z| z.re)
    }

    /// Whether every eigenvalue of `A` has a negative real part (asymptotic stability of the
    /// operating point).
    pub fn is_stable(&self) -> bool {
        self.spectral_abscissa() < 0.0
    }
}

/// The eigenvalues of a square matrix, sorted by decreasing real part, then by decreasing
/// imaginary part (real Schur decomposition).
///
/// nalgebra's shifted QR iteration has no exceptional shifts and can cycle without converging
/// on some matrices (e.g. (2.35)'s Jacobian at the circle (2.37) for τ = 0.07, ν = 2,
/// α = −2.4), so the iteration is bounded; when it does not converge the matrix is rotated by
/// a fixed orthogonal similarity (same eigenvalues, another Hessenberg form) and tried again.
/// NaN eigenvalues if none of the tries converges (never seen).
pub fn eigenvalues<const N: usize>(a: &SMatrix<Real, N, N>) -> Vec<Complex<Real>> {
    let m = DMatrix::from_column_slice(N, N, a.as_slice());
    let tries = [0.0, 0.3, 1.1, 2.3];
    let mut ev = tries
        .iter()
        .find_map(|&angle| {
            let m = if angle == 0.0 {
                m.clone()
            } else {
                // Givens rotations in the planes (k, k+1), the angle growing with k.
                let mut q = DMatrix::<Real>::identity(N, N);
                for k in 0..N.saturating_sub(1) {
                    let (s, c) = (angle * (k + 1) as Real).sin_cos();
                    let mut g = DMatrix::<Real>::identity(N, N);
                    g[(k, k)] = c;
                    g[(k + 1, k + 1)] = c;
                    g[(k, k + 1)] = -s;
                    g[(k + 1, k)] = s;
                    q = g * q;
                }
                &q * &m * q.transpose()
            };
            nalgebra::linalg::Schur::try_new(m, Real::EPSILON, 1000 * N.max(1))
                .map(|schur| schur.complex_eigenvalues().iter().copied().collect::<Vec<_>>())
        })
        .unwrap_or_else(|| vec![Complex::new(Real::NAN, Real::NAN); N]);
    sort_eigenvalues(&mut ev);
    ev
}

/// Sorts eigenvalues by decreasing real part, then by decreasing imaginary part: the order
/// [`Linearization::eigenvalues`] returns them in.
pub fn sort_eigenvalues(ev: &mut [Complex<Real>]) {
    ev.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
}

/// The step of the fourth-order stencil for one component, made exactly representable.
fn step(x: Real, scale: Real) -> Real {
    let h = Real::EPSILON.powf(0.2) * x.abs().max(scale.abs());
    let h = if h > 0.0 { h } else { Real::EPSILON.powf(0.2) };
    (x + h) - x
}

/// The fourth-order central difference of `g` at `x` along the unit direction, `g(x + s·h)`.
fn central<const N: usize>(g: impl Fn(Real) -> [Real; N], h: Real) -> [Real; N] {
    let (p1, m1, p2, m2) = (g(h), g(-h), g(2.0 * h), g(-2.0 * h));
    let mut d = [0.0; N];
    for i in 0..N {
        d[i] = (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * h);
    }
    d
}

/// [`jacobians_scaled`] with sizes known only at run time (the states, inputs and outputs of an
/// env's linear model): `(∂f/∂x, ∂f/∂u)` row-major, by the same steps and stencil.
pub fn jacobians_dyn(
    f: impl Fn(&[Real], &[Real]) -> Vec<Real>,
    x0: &[Real],
    u0: &[Real],
    x_scale: &[Real],
    u_scale: &[Real],
) -> (Vec<Real>, Vec<Real>) {
    let rows = f(x0, u0).len();
    // One column: ∂f/∂v_j of the point `v0` of `f` by the fourth-order stencil.
    let column = |v0: &[Real], j: usize, scale: Real, eval: &dyn Fn(&[Real]) -> Vec<Real>| -> Vec<Real> {
        let h = step(v0[j], scale);
        let at = |d: Real| {
            let mut v = v0.to_vec();
            v[j] += d;
            eval(&v)
        };
        let (p1, m1, p2, m2) = (at(h), at(-h), at(2.0 * h), at(-2.0 * h));
        (0..rows).map(|i| (8.0 * (p1[i] - m1[i]) - (p2[i] - m2[i])) / (12.0 * h)).collect()
    };
    let fill = |v0: &[Real], scale: &[Real], eval: &dyn Fn(&[Real]) -> Vec<Real>| {
        let n = v0.len();
        let mut jac = vec![0.0; rows * n];
        for j in 0..n {
            for (i, d) in column(v0, j, scale[j], eval).into_iter().enumerate() {
                jac[i * n + j] = d;
            }
        }
        jac
    };
    (fill(x0, x_scale, &|x| f(x, u0)), fill(u0, u_scale, &|u| f(x0, u)))
}

/// The Jacobians `A = ∂f/∂x` and `B = ∂f/∂u` of `f` at `(x0, u0)` by fourth-order central
/// differences with steps `ε^{1/5} max(|x_i|, 1)` (see the module docs). Use
/// [`jacobians_scaled`] when a component's natural size is far from 1.
pub fn jacobians<const N: usize, const M: usize>(
    f: impl Fn(&[Real; N], &[Real; M]) -> [Real; N],
    x0: &[Real; N],
    u0: &[Real; M],
) -> Linearization<N, M> {
    jacobians_scaled(f, x0, u0, &[1.0; N], &[1.0; M])
}

/// As [`jacobians`], with the steps `ε^{1/5} max(|x_i|, x_scale_i)` and
/// `ε^{1/5} max(|u_j|, u_scale_j)`: the scales are the typical sizes of the components, used
/// where a component of the operating point is zero or small.
pub fn jacobians_scaled<const N: usize, const M: usize>(
    f: impl Fn(&[Real; N], &[Real; M]) -> [Real; N],
    x0: &[Real; N],
    u0: &[Real; M],
    x_scale: &[Real; N],
    u_scale: &[Real; M],
) -> Linearization<N, M> {
    let mut a = SMatrix::<Real, N, N>::zeros();
    let mut b = SMatrix::<Real, N, M>::zeros();
    for j in 0..N {
        let h = step(x0[j], x_scale[j]);
        let col = central(
            |d| {
                let mut x = *x0;
                x[j] += d;
                f(&x, u0)
            },
            h,
        );
        for i in 0..N {
            a[(i, j)] = col[i];
        }
    }
    for j in 0..M {
        let h = step(u0[j], u_scale[j]);
        let col = central(
            |d| {
                let mut u = *u0;
                u[j] += d;
                f(x0, &u)
            },
            h,
        );
        for i in 0..N {
            b[(i, j)] = col[i];
        }
    }
    Linearization { a, b }
}

/// The drive model (2.25) linearized at `state`, `input`, in its dynamic states
/// `x = (V, Ω, i1, i2)` with input `u = (U1, U2)` (motor 1 on the right wheel).
///
/// For straight motion (Ω = 0) the eigenvalues of `A` times `T_h` are the roots of (2.40);
/// at the circling motion (2.37), those of the corrected (2.42). Friction, if any, is included.
///
/// # Panics
/// If `p.reduced` is set (the currents are then not states): use [`linearize_drive_reduced`].
pub fn linearize_drive(p: &DriveParams, state: &DriveState, input: DriveInput) -> Linearization<4, 2> {
    assert!(!p.reduced, "linearize_drive needs the full model (2.25); use linearize_drive_reduced for (2.28)");
    let f = |x: &[Real; 4], u: &[Real; 2]| {
        let s = DriveState { speed: x[0], yaw_rate: x[1], current_right: x[2], current_left: x[3], ..*state };
        let d = derivative(p, &s, DriveInput { voltage_right: u[0], voltage_left: u[1] });
        [d.speed, d.yaw_rate, d.current_right, d.current_left]
    };
    jacobians(
        f,
        &[state.speed, state.yaw_rate, state.current_right, state.current_left],
        &[input.voltage_right, input.voltage_left],
    )
}

/// The reduced drive model (2.28) (the limit `L → 0` of `p`, whatever `p.reduced` says)
/// linearized at `state`, `input`, in `x = (V, Ω)` with input `u = (U1, U2)`.
pub fn linearize_drive_reduced(p: &DriveParams, state: &DriveState, input: DriveInput) -> Linearization<2, 2> {
    let p = DriveParams { reduced: true, ..*p };
    let f = |x: &[Real; 2], u: &[Real; 2]| {
        let s = DriveState { speed: x[0], yaw_rate: x[1], ..*state };
        let d = derivative(&p, &s, DriveInput { voltage_right: u[0], voltage_left: u[1] });
        [d.speed, d.yaw_rate]
    };
    jacobians(f, &[state.speed, state.yaw_rate], &[input.voltage_right, input.voltage_left])
}

/// The equal voltage `U0 = U1 = U2` (V) for steady straight motion at speed `v0` (m/s), the
/// inverse of [`DriveParams::straight_speed`] (`U0 = nc V0 / r` without friction, (2.36)).
pub fn straight_motion_voltage(p: &DriveParams, v0: Real) -> Real {
    v0 / p.straight_speed(1.0)
}

/// Steady straight motion along `Ox` at speed `v0` (m/s): the state at the origin with heading
/// 0, yaw rate 0 and the steady currents `i1 = i2 = (U0 − nc V0 / r) / R`, and the equal
/// voltages `U0` that hold it ((2.36) in dimensional form).
pub fn straight_motion(p: &DriveParams, v0: Real) -> (DriveState, DriveInput) {
    let u0 = straight_motion_voltage(p, v0);
    let i0 = (u0 - p.force_constant() * v0) / p.resistance;
    let s = DriveState { speed: v0, current_right: i0, current_left: i0, ..Default::default() };
    (s, DriveInput { voltage_right: u0, voltage_left: u0 })
}

/// The lateral subsystem with kinematics of the full model about straight motion along `Ox`
/// at speed `v0` (m/s), the dimensional form of (2.50)–(2.51): states
/// `x = (y, ψ, Ω, i_δ)` with `i_δ = i1 − i2`, input `u = U_δ = U1 − U2` applied as
/// `U1,2 = U0 ± U_δ/2` about the straight-motion voltage `U0`.
///
/// At straight motion the speed and `i_σ` decouple from these states (their Jacobian entries
/// vanish at Ω = 0), so this 4×4 block is exact. [`lateral_to_dimensionless`] maps it onto
/// the paper's `(ς1, ς2, η1, η2)`, where it is (A4, B4) of (2.51).
///
/// [`lateral_to_dimensionless`]: super::dimensionless::lateral_to_dimensionless
///
/// # Panics
/// If `p.reduced` is set: use [`linearize_lateral_reduced`].
pub fn linearize_lateral(p: &DriveParams, v0: Real) -> Linearization<4, 1> {
    assert!(!p.reduced, "linearize_lateral needs the full model (2.25); use linearize_lateral_reduced for (2.28)");
    let (s0, u0) = straight_motion(p, v0);
    let i0 = s0.current_right;
    let u0 = u0.voltage_right;
    let f = |x: &[Real; 4], u: &[Real; 1]| {
        let s = DriveState {
            y: x[0],
            heading: x[1],
            yaw_rate: x[2],
            current_right: i0 + 0.5 * x[3],
            current_left: i0 - 0.5 * x[3],
            ..s0
        };
        let d = derivative(p, &s, DriveInput { voltage_right: u0 + 0.5 * u[0], voltage_left: u0 - 0.5 * u[0] });
        [d.y, d.heading, d.yaw_rate, d.current_right - d.current_left]
    };
    jacobians(f, &[0.0; 4], &[0.0])
}

/// The lateral subsystem with kinematics of the reduced model (2.28) (the limit `L → 0` of
/// `p`) about straight motion along `Ox` at speed `v0` (m/s): states `x = (y, ψ, Ω)`, input
/// `u = U_δ` applied as `U1,2 = U0 ± U_δ/2`. Its `τ → 0` counterpart of (2.51) is third order.
pub fn linearize_lateral_reduced(p: &DriveParams, v0: Real) -> Linearization<3, 1> {
    let p = DriveParams { reduced: true, ..*p };
    let (s0, u0) = straight_motion(&p, v0);
    let u0 = u0.voltage_right;
    let f = |x: &[Real; 3], u: &[Real; 1]| {
        let s = DriveState { y: x[0], heading: x[1], yaw_rate: x[2], ..s0 };
        let d = derivative(&p, &s, DriveInput { voltage_right: u0 + 0.5 * u[0], voltage_left: u0 - 0.5 * u[0] });
        [d.y, d.heading, d.yaw_rate]
    };
    jacobians(f, &[0.0; 3], &[0.0])
}

#[cfg(test)]
mod tests {
    /// A matrix on which nalgebra's unbounded QR iteration cycles forever: (2.35)'s Jacobian
    /// at the circle (2.37) for (τ, ν, α) = (0.07, 2, −2.4). The eigenvalues come out, and
    /// they are the roots of the corrected characteristic polynomial (2.42).
    #[test]
    fn eigenvalues_do_not_hang_where_the_plain_qr_iteration_cycles() {
        use crate::analysis::dimensionless::{circling_char_poly, circling_equilibria, jacobian};
        let (tau, nu, alpha) = (0.07, 2.0, -2.4);
        let xi = circling_equilibria(nu, alpha).unwrap()[0];
        let ev = eigenvalues(&jacobian(&xi, tau, nu));
        let c = circling_char_poly(tau, nu, alpha);
        for z in &ev {
            assert!(z.re.is_finite(), "{ev:?}");
            let p = c.iter().fold(Complex::new(0.0, 0.0), |acc, &k| acc * z + k);
            assert!(p.norm() < 1e-8 * c.iter().map(|k| k.abs()).sum::<Real>(), "{z}: residual {}", p.norm());
        }
    }

    #[test]
    fn dynamic_jacobians_of_a_known_function() {
        // f = (x0² + 3 u0, sin x1 · u1)
        let f = |x: &[Real], u: &[Real]| vec![x[0] * x[0] + 3.0 * u[0], x[1].sin() * u[1]];
        let (jx, ju) = jacobians_dyn(f, &[2.0, 0.5], &[1.0, -2.0], &[1.0, 1.0], &[1.0, 1.0]);
        let want_x = [4.0, 0.0, 0.0, 0.5f64.cos() * -2.0];
        let want_u = [3.0, 0.0, 0.0, 0.5f64.sin()];
        for (g, w) in jx.iter().zip(want_x).chain(ju.iter().zip(want_u)) {
            assert!((g - w).abs() < 1e-10, "{g} vs {w}");
        }
    }

    use super::*;

    #[test]
    fn jacobian_of_a_smooth_map_matches_the_analytic_one() {
        // f(x, u) = (x0² x1 + sin u0, exp(x1) − 3 x0 u1): the analytic Jacobians at a point.
        let f = |x: &[Real; 2], u: &[Real; 2]| [x[0] * x[0] * x[1] + u[0].sin(), x[1].exp() - 3.0 * x[0] * u[1]];
        let (x0, u0) = ([1.3, -0.7], [0.4, 2.5]);
        let lin = jacobians(f, &x0, &u0);
        let a = [[2.0 * x0[0] * x0[1], x0[0] * x0[0]], [-3.0 * u0[1], x0[1].exp()]];
        let b = [[u0[0].cos(), 0.0], [0.0, -3.0 * x0[0]]];
        for i in 0..2 {
            for j in 0..2 {
                assert!((lin.a[(i, j)] - a[i][j]).abs() < 1e-11, "A[{i},{j}] = {} vs {}", lin.a[(i, j)], a[i][j]);
                assert!((lin.b[(i, j)] - b[i][j]).abs() < 1e-11, "B[{i},{j}] = {} vs {}", lin.b[(i, j)], b[i][j]);
            }
        }
    }

    #[test]
    fn steps_are_relative_to_large_components() {
        // f = x² at x = 1e8: a fixed absolute step would lose everything to rounding.
        let lin = jacobians(|x: &[Real; 1], _: &[Real; 0]| [x[0] * x[0]], &[1e8], &[]);
        assert!((lin.a[(0, 0)] / 2e8 - 1.0).abs() < 1e-10, "{}", lin.a[(0, 0)]);
        // and scaled for small ones: f = sin(1e6 x) at x = 0 needs a step far below 1.
        let lin = jacobians_scaled(|x: &[Real; 1], _: &[Real; 0]| [(1e6 * x[0]).sin()], &[0.0], &[], &[1e-6], &[]);
        assert!((lin.a[(0, 0)] / 1e6 - 1.0).abs() < 1e-10, "{}", lin.a[(0, 0)]);
    }

    #[test]
    fn drive_jacobian_matches_the_hand_linearization_of_2_25() {
        let p = DriveParams::proposed();
        let s = DriveState { speed: 0.7, yaw_rate: 1.1, current_right: 2.0, current_left: -0.5, ..Default::default() };
        let u = DriveInput { voltage_right: 10.0, voltage_left: 4.0 };
        let lin = linearize_drive(&p, &s, u);
        let (m, j, k, l) = (p.mass(), p.inertia(), p.force_constant(), p.half_track);
        let (am1, ll, rr) = (p.com_offset * p.platform_mass, p.inductance, p.resistance);
        let (v, om) = (s.speed, s.yaw_rate);
        let a = [
            [0.0, 2.0 * am1 * om / m, k / m, k / m],
            [-am1 * om / j, -am1 * v / j, k * l / j, -k * l / j],
            [-k / ll, -k * l / ll, -rr / ll, 0.0],
            [-k / ll, k * l / ll, 0.0, -rr / ll],
        ];
        for (i, row) in a.iter().enumerate() {
            for (c, &w) in row.iter().enumerate() {
                let tol = 1e-10 * w.abs().max(1.0);
                assert!((lin.a[(i, c)] - w).abs() < tol, "A[{i},{c}] = {} vs {w}", lin.a[(i, c)]);
            }
        }
        let b = [[0.0, 0.0], [0.0, 0.0], [1.0 / ll, 0.0], [0.0, 1.0 / ll]];
        for (i, row) in b.iter().enumerate() {
            for (c, &w) in row.iter().enumerate() {
                assert!((lin.b[(i, c)] - w).abs() < 1e-10 * w.abs().max(1.0));
            }
        }
    }

    #[test]
    fn reduced_drive_jacobian_matches_2_28() {
        let p = DriveParams::proposed();
        let s = DriveState { speed: 0.9, yaw_rate: -0.6, ..Default::default() };
        let u = DriveInput { voltage_right: 7.0, voltage_left: 12.0 };
        let lin = linearize_drive_reduced(&p, &s, u);
        let (m, j, k, l, rr) = (p.mass(), p.inertia(), p.force_constant(), p.half_track, p.resistance);
        let am1 = p.com_offset * p.platform_mass;
        let a = [
            [-2.0 * k * k / (rr * m), 2.0 * am1 * s.yaw_rate / m],
            [-am1 * s.yaw_rate / j, -am1 * s.speed / j - 2.0 * k * k * l * l / (rr * j)],
        ];
        let b = [[k / (rr * m), k / (rr * m)], [k * l / (rr * j), -k * l / (rr * j)]];
        for i in 0..2 {
            for c in 0..2 {
                assert!((lin.a[(i, c)] - a[i][c]).abs() < 1e-10 * a[i][c].abs().max(1.0));
                assert!((lin.b[(i, c)] - b[i][c]).abs() < 1e-10 * b[i][c].abs().max(1.0));
            }
        }
    }

    #[test]
    fn lateral_block_is_the_lateral_part_of_the_full_linearization() {
        // About straight motion the 4×4 lateral block must reproduce the (Ω, i_δ) part of the
        // dynamic Jacobian (in i_δ = i1 − i2 coordinates) and the kinematics ẏ = V0 ψ, ψ̇ = Ω.
        let p = DriveParams::proposed();
        let v0 = 1.2;
        let lat = linearize_lateral(&p, v0);
        let (s, u) = straight_motion(&p, v0);
        let full = linearize_drive(&p, &s, u);
        assert!((lat.a[(0, 1)] - v0).abs() < 1e-12 && (lat.a[(1, 2)] - 1.0).abs() < 1e-12);
        // Ω̇ row: ∂/∂Ω and ∂/∂i_δ = (∂/∂i1 − ∂/∂i2)/2.
        assert!((lat.a[(2, 2)] - full.a[(1, 1)]).abs() < 1e-10);
        assert!((lat.a[(2, 3)] - 0.5 * (full.a[(1, 2)] - full.a[(1, 3)])).abs() < 1e-10);
        // i̇_δ row.
        let di_dom = full.a[(2, 1)] - full.a[(3, 1)];
        assert!((lat.a[(3, 2)] - di_dom).abs() < 1e-9 * di_dom.abs());
        assert!((lat.a[(3, 3)] + p.resistance / p.inductance).abs() < 1e-9 * p.resistance / p.inductance);
        assert!((lat.b[(3, 0)] - 1.0 / p.inductance).abs() < 1e-9 / p.inductance);
        // No y or ψ feedback into the dynamics.
        for i in 2..4 {
            assert_eq!(lat.a[(i, 0)], 0.0);
            assert!(lat.a[(i, 1)].abs() < 1e-12);
        }
    }

    #[test]
    fn straight_motion_is_an_equilibrium() {
        for p in [DriveParams::proposed(), DriveParams { viscous_friction: 0.01, ..DriveParams::proposed() }] {
            let (s, u) = straight_motion(&p, 1.3);
            let d = derivative(&p, &s, u);
            assert!(d.speed.abs() < 1e-12 && d.yaw_rate.abs() < 1e-12);
            assert!(d.current_right.abs() < 1e-9 && d.current_left.abs() < 1e-9);
            assert!((d.x - 1.3).abs() < 1e-15);
        }
    }
}
