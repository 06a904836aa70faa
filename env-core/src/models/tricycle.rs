//! The tricycle with a caster ("piano") wheel of §2.1: a platform on two rear wheels on one
//! axle, and a fork turning freely about a vertical pivot B ahead of (or behind) the axle's
//! centre A, carrying the caster wheel at the trail `d5` behind the pivot. Free motion and
//! motion under the joint and wheel moments, in the paper's Maggi equations (2.8), the
//! dimensionless free-motion system (2.13)–(2.16) and its singular points.
//!
//! ## Coordinates and the model
//! `q = (x, y, ψ, β, φ3, φ4, φ5)`: A's position, the platform's heading, the fork's angle
//! relative to the platform, the spin angles of the right rear, left rear and caster wheels.
//! Rolling without slipping gives the five constraints (2.5) ([`constraint_matrix`]); the
//! pseudo-velocities are `π̇ = (V, Ω)`, A's speed along the platform and its yaw rate, with
//! `q̇ = H π̇` ([`h_matrix`], the corrected 7×2 `H` of the digest: the printed one lacks φ4's row
//! `(1/r, −l/r)`). The Maggi equations (2.8):
//!
//! `M(β) π̈ + ½ (π̇ᵀB⁽ⱽ⁾π̇, π̇ᵀB⁽ᴼ⁾π̇) = Q(β, M2 … M5)`,
//!
//! with the mass matrix of (2.8) ([`TricycleParams::mass_matrix`]), the quadratic terms in the
//! paper's equivalent form (2.11) ([`TricycleParams::quadratic_terms`], correct as printed),
//! and the moments' generalized forces with the corrected `M2` column `(sin β, −b cos β − d5)/d5`
//! (the paper prints `− d2`; [`TricycleParams::moment_forces`]). The matrices `B⁽ⱽ⁾` as printed
//! and `B⁽ᴼ⁾` as corrected in the digest ([`TricycleParams::b_v`], [`TricycleParams::b_omega`]:
//! its (1,2) entry's `a25` term and its (2,2) entry's `sin 2β`) give the same quadratic terms.
//! The fork's angle follows the kinematic equation (2.10), `β̇ = f3(V, Ω, β)`. The kinetic
//! energy `T = ½ π̇ᵀ M(β) π̇` is conserved in free motion for any parameters (tested).
//!
//! ## Free motion, dimensionless
//! With identical rear wheels (`a12 = 0`) and the mass condition (2.12) (`a25 = 0`), free motion
//! is (2.13) with the energy integral (2.14) `a11 V² + a22 Ω² = a0²`; the substitution (2.15)
//! `V = a0 cos α / √a11`, `Ω = a0 sin α / √a22` and the time `τ = t a0/√a22` give (2.16)
//! ([`reduced_rhs`]) with the parameters `p1 … p5` of [`TricycleCoefficients::p`] (the digest's
//! corrected `p4 = b/d5`, `p5 = √(a22/a11)/d5`, `γ1 = bγ`; the paper's p4 is garbled and p5
//! missing). Its singular points on the torus are the four where `sin α = sin β = 0`
//! ([`singular_points`]); for the paper's `p = (0.671, 0.664, 0.456, 6, 4.12)` two saddles, a
//! stable and an unstable node (the digest's §3.D, tested).

use crate::analysis::rk4;
use crate::math::Real;
use nalgebra::{Complex, Matrix2, SMatrix, Vector2};

/// Length of the tricycle's state: `q` (7) then `π̇ = (V, Ω)`.
pub const TRICYCLE_STATE_DIM: usize = 9;

/// Names of the state's entries, in order.
pub const TRICYCLE_STATE_NAMES: [&str; TRICYCLE_STATE_DIM] =
    ["x", "y", "heading", "fork_angle", "right_wheel_angle", "left_wheel_angle", "caster_angle", "speed", "yaw_rate"];

/// The tricycle's state: `(x, y, ψ, β, φ3, φ4, φ5, V, Ω)` (m, rad, m/s, rad/s).
pub type TricycleState = [Real; TRICYCLE_STATE_DIM];

/// The tricycle's bodies: 1 the platform, 2 the fork, 3 and 4 the right and left rear wheels,
/// 5 the caster wheel (the paper's indices). SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TricycleParams {
    /// `a = AC1`: the platform's centre of mass ahead of A, along the platform (m; signed).
    pub com_offset: Real,
    /// `b = AB`: the fork's pivot ahead of A, along the platform (m; signed, negative behind).
    pub pivot_offset: Real,
    /// `d2 = BC2`: the fork's centre of mass behind the pivot (m).
    pub fork_com: Real,
    /// `d5 = BC5`: the caster's trail, its axle behind the pivot (m; > 0).
    pub trail: Real,
    /// `l`: half the rear track (m).
    pub half_track: Real,
    /// `r`: the rear wheels' radius (m).
    pub wheel_radius: Real,
    /// `r5`: the caster wheel's radius (m).
    pub caster_radius: Real,
    /// `m1 … m5` (kg).
    pub mass: [Real; 5],
    /// `ρ1 … ρ5`: radii of gyration about the vertical through each body's centre of mass (m).
    pub gyration: [Real; 5],
    /// `ρy3, ρy4, ρy5`: the wheels' radii of gyration about their axles (m).
    pub axle_gyration: [Real; 3],
}

/// The moments of (2.8): `M2` in the fork's pivot (on the fork, from the platform), `M3 … M5`
/// on the wheels' axles (N m).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TricycleMoments {
    /// `M2`, the pivot's moment.
    pub pivot: Real,
    /// `M3`, the right rear wheel's.
    pub right: Real,
    /// `M4`, the left rear wheel's.
    pub left: Real,
    /// `M5`, the caster wheel's.
    pub caster: Real,
}

/// The constant coefficients of (2.8), (2.11) and (2.12).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TricycleCoefficients {
    /// `a11` (kg).
    pub a11: Real,
    /// `a12` (kg m), zero for identical rear wheels.
    pub a12: Real,
    /// `a22` (kg m²).
    pub a22: Real,
    /// `a25` (kg); (2.12) is `a25 = 0`.
    pub a25: Real,
    /// `γ` of (2.11) (kg).
    pub gamma: Real,
    /// `γ1 = b γ` (kg m).
    pub gamma1: Real,
    /// `γ2 = a m1 + b (1 − d2/d5) m2` (kg m).
    pub gamma2: Real,
    /// `b` and `d5`, for [`TricycleCoefficients::p`].
    pub b: Real,
    /// `d5`.
    pub d5: Real,
}

impl TricycleCoefficients {
    /// The dimensionless parameters `p1 … p5` of (2.16), corrected (module docs). They hold
    /// the identity `p2 p5 = p3 p4`.
    pub fn p(&self) -> [Real; 5] {
        let s = (self.a11 * self.a22).sqrt();
        [
            (self.gamma1 + self.gamma2) / s,
            self.b * self.gamma1 / (self.d5 * s),
            self.gamma1 / (self.a11 * self.d5),
            self.b / self.d5,
            (self.a22 / self.a11).sqrt() / self.d5,
        ]
    }
}

impl TricycleParams {
    /// The coefficients of (2.8), (2.11) and (2.12).
    pub fn coefficients(&self) -> TricycleCoefficients {
        let (a, b, d2, d5, l) = (self.com_offset, self.pivot_offset, self.fork_com, self.trail, self.half_track);
        let [m1, m2, m3, m4, m5] = self.mass;
        let [rho1, rho2, rho3, rho4, rho5] = self.gyration;
        let [ry3, ry4, ry5] = self.axle_gyration;
        let (r, r5) = (self.wheel_radius, self.caster_radius);
        let k3 = 1.0 + ry3 * ry3 / (r * r);
        let k4 = 1.0 + ry4 * ry4 / (r * r);
        let k5 = 1.0 + ry5 * ry5 / (r5 * r5);
        let (q2, q5) = (d2 / d5, rho5 * rho5 / (d5 * d5));
        let g2 = rho2 * rho2 / (d5 * d5);
        let gamma = m2 * (q2 * q2 - q2 + g2) + m5 * q5;
        TricycleCoefficients {
            a11: m1 + m2 + m3 * k3 + m4 * k4 + m5 * k5,
            a12: m3 * l * k3 - m4 * l * k4,
            a22: m1 * (a * a + rho1 * rho1)
                + m2 * b * b * ((d2 - d5) * (d2 - d5) + rho2 * rho2) / (d5 * d5)
                + m3 * (rho3 * rho3 + l * l * k3)
                + m4 * (rho4 * rho4 + l * l * k4)
                + m5 * b * b * q5,
            a25: m2 * (q2 * q2 - 2.0 * q2 + g2) - m5 * (1.0 - q5 + ry5 * ry5 / (r5 * r5)),
            gamma,
            gamma1: b * gamma,
            gamma2: a * m1 + b * (1.0 - q2) * m2,
            b,
            d5,
        }
    }

    /// The fork's radius of gyration `ρ2` for which (2.12) holds (`a25 = 0`, the free motion of
    /// (2.13)), the rest unchanged; `None` when no real `ρ2` does (the caster too heavy for the
    /// fork) or the fork is massless with a massive caster.
    pub fn balanced_fork_gyration(&self) -> Option<Real> {
        let (d2, d5) = (self.fork_com, self.trail);
        let (m2, m5) = (self.mass[1], self.mass[4]);
        let (rho5, ry5, r5) = (self.gyration[4], self.axle_gyration[2], self.caster_radius);
        let need = m5 * (1.0 - rho5 * rho5 / (d5 * d5) + ry5 * ry5 / (r5 * r5));
        if m2 <= 0.0 {
            return (need == 0.0).then_some(self.gyration[1]);
        }
        let q2 = d2 / d5;
        let g2 = need / m2 - q2 * q2 + 2.0 * q2;
        (g2 >= 0.0).then(|| d5 * g2.sqrt())
    }

    /// The mass matrix of (2.8) at fork angle `β`.
    pub fn mass_matrix(&self, beta: Real) -> Matrix2<Real> {
        let c = self.coefficients();
        let (s, co) = beta.sin_cos();
        let off = c.a12 - c.a25 * c.b * s * co;
        Matrix2::new(c.a11 + c.a25 * s * s, off, off, c.a22 - c.b * c.b * c.a25 * s * s)
    }

    /// The kinetic energy (2.7), `½ π̇ᵀ M(β) π̇` (J).
    pub fn kinetic_energy(&self, beta: Real, v: Real, omega: Real) -> Real {
        let p = Vector2::new(v, omega);
        0.5 * p.dot(&(self.mass_matrix(beta) * p))
    }

    /// The quadratic terms `½ (π̇ᵀB⁽ⱽ⁾π̇, π̇ᵀB⁽ᴼ⁾π̇)` of (2.8), in the form (2.11).
    pub fn quadratic_terms(&self, beta: Real, v: Real, omega: Real) -> [Real; 2] {
        let c = self.coefficients();
        let (s, co) = beta.sin_cos();
        let f3 = fork_rate(c.b, c.d5, beta, v, omega);
        let w = v * s - c.b * omega * co;
        [
            (c.b * c.gamma * omega + c.a25 * co * w) * f3 - c.gamma2 * omega * omega,
            -c.b * (c.gamma * v - c.a25 * s * w) * f3 + c.gamma2 * v * omega,
        ]
    }

    /// `B⁽ⱽ⁾` of (2.9), as printed.
    pub fn b_v(&self, beta: Real) -> Matrix2<Real> {
        let c = self.coefficients();
        let (s, co) = beta.sin_cos();
        let s2 = (2.0 * beta).sin();
        let off = -c.a25 / (2.0 * c.d5) * (2.0 * c.b * co + c.d5) * s2 + c.b / c.d5 * c.gamma * s;
        Matrix2::new(c.a25 / c.d5 * s2 * s, off, off, self.b22(beta))
    }

    /// `B⁽ᴼ⁾` of (2.9), as corrected in the digest (module docs).
    pub fn b_omega(&self, beta: Real) -> Matrix2<Real> {
        let c = self.coefficients();
        let (b, d2, d5) = (c.b, self.fork_com, c.d5);
        let (m2, m5) = (self.mass[1], self.mass[4]);
        let k5 = self.caster_k5();
        let (s, co) = beta.sin_cos();
        let k = 1.0 + b / d5 * co;
        let b11 = -2.0 * b / d5 * s * (m2 * d2 / d5 + m5 * k5 + c.a25 * co * co);
        let b12 = self.b_omega_common(&c, beta) + c.a25 * b * co * (co + b / d5 * (2.0 * beta).cos());
        let b22 = c.a25 * b * b * k * (2.0 * beta).sin();
        Matrix2::new(b11, b12, b12, b22)
    }

    /// `B⁽ᴼ⁾` as the paper prints it (its (1,2) entry `−b22/2`, its (2,2) entry with `sin β`):
    /// right only when `a25 = 0`. Kept for the erratum's test.
    pub fn b_omega_as_printed(&self, beta: Real) -> Matrix2<Real> {
        let c = self.coefficients();
        let mut m = self.b_omega(beta);
        let half = -0.5 * self.b22(beta);
        m[(0, 1)] = half;
        m[(1, 0)] = half;
        m[(1, 1)] = c.a25 * c.b * c.b * (1.0 + c.b * beta.cos() / c.d5) * beta.sin();
        m
    }

    fn b22(&self, beta: Real) -> Real {
        let c = self.coefficients();
        let (s, co) = beta.sin_cos();
        let k = 1.0 + c.b / c.d5 * co;
        -2.0 * (self.b_omega_common(&c, beta) + c.a25 * c.b * k * s * s)
    }

    /// `1 + ρ5²/r5²`: the caster wheel's rolling inertia factor.
    fn caster_k5(&self) -> Real {
        1.0 + self.axle_gyration[2].powi(2) / self.caster_radius.powi(2)
    }

    /// The terms `B⁽ᴼ⁾`'s (1,2) entry shares with `b22`:
    /// `m1 a + m2 b (1 + b d2 cos β/d5²) + m5 b (1 + b cos β/d5) k5`.
    fn b_omega_common(&self, c: &TricycleCoefficients, beta: Real) -> Real {
        let (b, d2, d5) = (c.b, self.fork_com, c.d5);
        let (m1, m2, m5) = (self.mass[0], self.mass[1], self.mass[4]);
        let co = beta.sin_cos().1; // as the callers' sin_cos, to the bit
        let k = 1.0 + b / d5 * co;
        m1 * self.com_offset + m2 * b * (1.0 + b * d2 / (d5 * d5) * co) + m5 * b * k * self.caster_k5()
    }

    /// The moments' generalized forces, the right side of (2.8) (with the corrected `M2`
    /// column): `Hᵀ (0, 0, 0, M2, M3, M4, M5)ᵀ`.
    pub fn moment_forces(&self, beta: Real, m: &TricycleMoments) -> [Real; 2] {
        let (b, d5, l, r, r5) = (self.pivot_offset, self.trail, self.half_track, self.wheel_radius, self.caster_radius);
        let (s, c) = beta.sin_cos();
        [
            s / d5 * m.pivot + (m.right + m.left) / r + c / r5 * m.caster,
            (-b * c - d5) / d5 * m.pivot + l / r * (m.right - m.left) + b * s / r5 * m.caster,
        ]
    }

    /// `π̈ = (V̇, Ω̇)` from (2.8).
    pub fn pseudo_acceleration(&self, beta: Real, v: Real, omega: Real, m: &TricycleMoments) -> [Real; 2] {
        let q = self.quadratic_terms(beta, v, omega);
        let f = self.moment_forces(beta, m);
        let rhs = Vector2::new(f[0] - q[0], f[1] - q[1]);
        let acc = self.mass_matrix(beta).lu().solve(&rhs).unwrap_or_else(|| Vector2::new(Real::NAN, Real::NAN));
        [acc[0], acc[1]]
    }

    /// The derivative of the whole state: `q̇ = H π̇` and `π̈` from (2.8).
    pub fn derivative(&self, s: &TricycleState, m: &TricycleMoments) -> TricycleState {
        let (psi, beta, v, omega) = (s[2], s[3], s[7], s[8]);
        let h = h_matrix(self, psi, beta);
        let qd = h * Vector2::new(v, omega);
        let acc = self.pseudo_acceleration(beta, v, omega, m);
        let mut d = [0.0; TRICYCLE_STATE_DIM];
        d[..7].copy_from_slice(qd.as_slice());
        d[7] = acc[0];
        d[8] = acc[1];
        d
    }

    /// One classical RK4 step of `dt` under constant moments.
    pub fn rk4_step(&self, s: &TricycleState, dt: Real, m: &TricycleMoments) -> TricycleState {
        rk4(|x| self.derivative(x, m), *s, dt, 1)
    }
}

/// `f3` of (2.10): the fork's rate `β̇ = V sin β / d5 − (1 + b cos β / d5) Ω`.
pub fn fork_rate(b: Real, d5: Real, beta: Real, v: Real, omega: Real) -> Real {
    let (s, c) = beta.sin_cos();
    s / d5 * v - (1.0 + b / d5 * c) * omega
}

/// The Jacobian `B` (5×7) of the constraints (2.5) in `q̇`.
pub fn constraint_matrix(p: &TricycleParams, psi: Real, beta: Real) -> SMatrix<Real, 5, 7> {
    let (b, d5, l, r, r5) = (p.pivot_offset, p.trail, p.half_track, p.wheel_radius, p.caster_radius);
    let (sp, cp) = psi.sin_cos();
    let (spb, cpb) = (psi + beta).sin_cos();
    let (sb, cb) = beta.sin_cos();
    SMatrix::<Real, 5, 7>::from_row_slice(&[
        -sp,
        cp,
        0.0,
        0.0,
        0.0,
        0.0,
        0.0, //
        cp,
        sp,
        l,
        0.0,
        -r,
        0.0,
        0.0, //
        cp,
        sp,
        -l,
        0.0,
        0.0,
        -r,
        0.0, //
        -spb,
        cpb,
        d5 + b * cb,
        d5,
        0.0,
        0.0,
        0.0, //
        cpb,
        spb,
        b * sb,
        0.0,
        0.0,
        0.0,
        -r5,
    ])
}

/// The corrected `H` (7×2) of (2.6): `q̇ = H π̇`, `B H = 0`.
pub fn h_matrix(p: &TricycleParams, psi: Real, beta: Real) -> SMatrix<Real, 7, 2> {
    let (b, d5, l, r, r5) = (p.pivot_offset, p.trail, p.half_track, p.wheel_radius, p.caster_radius);
    let (sp, cp) = psi.sin_cos();
    let (sb, cb) = beta.sin_cos();
    SMatrix::<Real, 7, 2>::from_row_slice(&[
        cp,
        0.0,
        sp,
        0.0,
        0.0,
        1.0,
        sb / d5,
        -1.0 - b / d5 * cb,
        1.0 / r,
        l / r,
        1.0 / r,
        -l / r,
        cb / r5,
        b / r5 * sb,
    ])
}

/// The right side of (2.16): `(α', β')` in the dimensionless time `τ = t a0/√a22`.
pub fn reduced_rhs(p: &[Real; 5], alpha: Real, beta: Real) -> [Real; 2] {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    [-p[0] * sa - p[1] * sa * cb + p[2] * ca * sb, -sa - p[3] * sa * cb + p[4] * ca * sb]
}

/// One classical RK4 step of (2.16) of `dtau` from `z = (α, β)`.
pub fn reduced_rk4_step(p: &[Real; 5], z: [Real; 2], dtau: Real) -> [Real; 2] {
    rk4(|z| reduced_rhs(p, z[0], z[1]), z, dtau, 1)
}

/// The Jacobian of (2.16) in `(α, β)`.
pub fn reduced_jacobian(p: &[Real; 5], alpha: Real, beta: Real) -> Matrix2<Real> {
    let (sa, ca) = alpha.sin_cos();
    let (sb, cb) = beta.sin_cos();
    Matrix2::new(
        -p[0] * ca - p[1] * ca * cb - p[2] * sa * sb,
        p[1] * sa * sb + p[2] * ca * cb,
        -ca - p[3] * ca * cb - p[4] * sa * sb,
        p[3] * sa * sb + p[4] * ca * cb,
    )
}

/// The type of a singular point of a planar system, from its Jacobian's eigenvalues.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PointKind {
    /// Real eigenvalues of opposite signs.
    Saddle,
    /// Real negative eigenvalues.
    StableNode,
    /// Real positive eigenvalues.
    UnstableNode,
    /// Complex eigenvalues with a negative real part.
    StableFocus,
    /// Complex eigenvalues with a positive real part.
    UnstableFocus,
    /// Purely imaginary eigenvalues (a centre of the linearization).
    Center,
    /// A zero eigenvalue: the linearization does not decide.
    Degenerate,
}

impl PointKind {
    /// Its name: `saddle`, `stable node`, `unstable node`, `stable focus`, `unstable focus`,
    /// `center` or `degenerate`.
    pub fn name(self) -> &'static str {
        match self {
            PointKind::Saddle => "saddle",
            PointKind::StableNode => "stable node",
            PointKind::UnstableNode => "unstable node",
            PointKind::StableFocus => "stable focus",
            PointKind::UnstableFocus => "unstable focus",
            PointKind::Center => "center",
            PointKind::Degenerate => "degenerate",
        }
    }

    /// The type of a point whose Jacobian is `j`.
    pub fn of(j: &Matrix2<Real>) -> (PointKind, [Complex<Real>; 2]) {
        let tr = j.trace();
        let det = j.determinant();
        let disc = tr * tr - 4.0 * det;
        let scale = tr.abs().max(det.abs().sqrt()).max(Real::MIN_POSITIVE);
        let eig = if disc >= 0.0 {
            let q = disc.sqrt();
            [Complex::new(0.5 * (tr - q), 0.0), Complex::new(0.5 * (tr + q), 0.0)]
        } else {
            let q = (-disc).sqrt();
            [Complex::new(0.5 * tr, -0.5 * q), Complex::new(0.5 * tr, 0.5 * q)]
        };
        let tiny = 1e-12 * scale;
        let kind = if det.abs() <= tiny * scale {
            PointKind::Degenerate
        } else if det < 0.0 {
            PointKind::Saddle
        } else if disc >= 0.0 {
            if tr < 0.0 { PointKind::StableNode } else { PointKind::UnstableNode }
        } else if tr.abs() <= tiny {
            PointKind::Center
        } else if tr < 0.0 {
            PointKind::StableFocus
        } else {
            PointKind::UnstableFocus
        };
        (kind, eig)
    }
}

/// A singular point of (2.16).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SingularPoint {
    /// The paper's name, `P1 … P4`.
    pub name: &'static str,
    /// `(α, β)` (rad).
    pub at: [Real; 2],
    /// The Jacobian of (2.16) there.
    pub jacobian: Matrix2<Real>,
    /// Its eigenvalues, in increasing real (then imaginary) part.
    pub eigenvalues: [Complex<Real>; 2],
    /// Its type.
    pub kind: PointKind,
}

/// The four singular points of (2.16) on the torus, `sin α = sin β = 0`: P1 (0, 0), P2 (0, π),
/// P3 (π, π), P4 (π, 0). (With `p2 p5 = p3 p4`, which the physical parameters always satisfy,
/// there are no others; the digest's multistart search confirms it for the paper's `p`.)
pub fn singular_points(p: &[Real; 5]) -> [SingularPoint; 4] {
    use std::f64::consts::PI;
    let at = [("P1", [0.0, 0.0]), ("P2", [0.0, PI]), ("P3", [PI, PI]), ("P4", [PI, 0.0])];
    at.map(|(name, [a, b])| {
        let jacobian = reduced_jacobian(p, a, b);
        let (kind, eigenvalues) = PointKind::of(&jacobian);
        SingularPoint { name, at: [a, b], jacobian, eigenvalues, kind }
    })
}

/// The free motion's dimensionless state of (2.15): `(a0, α)` from `(V, Ω)`, with the energy
/// `a0² = a11 V² + a22 Ω²` (valid when `a12 = a25 = 0`).
pub fn to_reduced(c: &TricycleCoefficients, v: Real, omega: Real) -> (Real, Real) {
    let (x, y) = (c.a11.sqrt() * v, c.a22.sqrt() * omega);
    ((x * x + y * y).sqrt(), y.atan2(x))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng, rngs::StdRng};

    /// A robot with every body massive and unequal rear wheels (a12 ≠ 0, a25 ≠ 0).
    fn general() -> TricycleParams {
        TricycleParams {
            com_offset: -0.08,
            pivot_offset: -0.3,
            fork_com: 0.02,
            trail: 0.05,
            half_track: 0.17,
            wheel_radius: 0.075,
            caster_radius: 0.035,
            mass: [7.0, 0.3, 0.4, 0.45, 0.2],
            gyration: [0.14, 0.03, 0.03, 0.032, 0.015],
            axle_gyration: [0.053, 0.05, 0.025],
        }
    }

    /// The same with identical rear wheels and (2.12) satisfied through ρ2.
    fn balanced() -> TricycleParams {
        let mut p = general();
        p.mass[3] = p.mass[2];
        p.gyration[3] = p.gyration[2];
        p.axle_gyration[1] = p.axle_gyration[0];
        p.gyration[1] = p.balanced_fork_gyration().expect("a real fork gyration");
        p
    }

    #[test]
    fn the_singular_points_are_the_digests_3d() {
        // The digest's §3.D for the paper's p (Jacobians to 3 decimals, eigenvalues to 5).
        let p = [0.671, 0.664, 0.456, 6.0, 4.12];
        let want = [
            ([[-1.335, 0.456], [-7.0, 4.12]], [-0.66839, 3.45339], PointKind::Saddle),
            ([[-0.007, -0.456], [5.0, -4.12]], [-3.45963, -0.66737], PointKind::StableNode),
            ([[0.007, 0.456], [-5.0, 4.12]], [0.66737, 3.45963], PointKind::UnstableNode),
            ([[1.335, -0.456], [7.0, -4.12]], [-3.45339, 0.66839], PointKind::Saddle),
        ];
        for (pt, (j, ev, kind)) in singular_points(&p).iter().zip(want) {
            for (r, row) in j.iter().enumerate() {
                for (c, want) in row.iter().enumerate() {
                    assert!((pt.jacobian[(r, c)] - want).abs() < 5e-4, "{} J[{r}{c}]", pt.name);
                }
            }
            for (got, want) in pt.eigenvalues.iter().zip(ev) {
                assert!(got.im == 0.0 && (got.re - want).abs() < 5e-6, "{}: {got} vs {want}", pt.name);
            }
            assert_eq!(pt.kind, kind, "{}", pt.name);
            let f = reduced_rhs(&p, pt.at[0], pt.at[1]);
            assert!(f[0].abs() < 1e-15 && f[1].abs() < 1e-15);
        }
    }

    #[test]
    fn the_corrected_h_spans_the_constraints() {
        let p = general();
        let mut rng = StdRng::seed_from_u64(3);
        for _ in 0..100 {
            let (psi, beta) = (rng.random_range(-3.2..3.2), rng.random_range(-3.2..3.2));
            let bh = constraint_matrix(&p, psi, beta) * h_matrix(&p, psi, beta);
            assert!(bh.amax() < 1e-14, "B H = {bh}");
        }
    }

    #[test]
    fn the_quadratic_terms_are_2_11_with_the_corrected_b_omega_only() {
        let p = general();
        let mut rng = StdRng::seed_from_u64(5);
        let mut printed_off = 0.0_f64;
        for _ in 0..100 {
            let (beta, v, w) = (rng.random_range(-3.2..3.2), rng.random_range(-2.0..2.0), rng.random_range(-3.0..3.0));
            let pi = Vector2::new(v, w);
            let q = p.quadratic_terms(beta, v, w);
            let qv = 0.5 * pi.dot(&(p.b_v(beta) * pi));
            let qw = 0.5 * pi.dot(&(p.b_omega(beta) * pi));
            assert!((qv - q[0]).abs() < 1e-12 * (1.0 + q[0].abs()), "{qv} vs {}", q[0]);
            assert!((qw - q[1]).abs() < 1e-12 * (1.0 + q[1].abs()), "{qw} vs {}", q[1]);
            printed_off = printed_off.max((0.5 * pi.dot(&(p.b_omega_as_printed(beta) * pi)) - q[1]).abs());
        }
        assert!(p.coefficients().a25.abs() > 1e-3 && printed_off > 1e-4, "the printed B(Ω) differs when a25 ≠ 0");
    }

    #[test]
    fn the_moments_act_through_h_transposed() {
        // Virtual power: Q = Hᵀ (0, 0, 0, M2, M3, M4, M5), which is (2.8)'s right side with
        // the corrected M2 column.
        let p = general();
        let m = TricycleMoments { pivot: 0.3, right: -1.1, left: 0.7, caster: 0.05 };
        for beta in [-2.0, -0.4, 0.0, 0.9, 2.7] {
            let h = h_matrix(&p, 0.3, beta);
            let tau = SMatrix::<Real, 7, 1>::from_column_slice(&[0.0, 0.0, 0.0, m.pivot, m.right, m.left, m.caster]);
            let q = h.transpose() * tau;
            let f = p.moment_forces(beta, &m);
            assert!((q[0] - f[0]).abs() < 1e-12 && (q[1] - f[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn free_motion_conserves_the_kinetic_energy() {
        // Any parameters (here a12, a25 ≠ 0): T = ½ π̇ᵀ M π̇ is a first integral of (2.8).
        let p = general();
        let mut s: TricycleState = [0.0, 0.0, 0.2, 0.8, 0.0, 0.0, 0.0, 0.6, 1.5];
        let t0 = p.kinetic_energy(s[3], s[7], s[8]);
        let free = TricycleMoments::default();
        let mut drift = 0.0_f64;
        for _ in 0..20_000 {
            s = p.rk4_step(&s, 2.5e-4, &free);
            drift = drift.max((p.kinetic_energy(s[3], s[7], s[8]) / t0 - 1.0).abs());
        }
        assert!(drift < 1e-9, "relative energy drift {drift:e}");
        // and the wheels roll: φ3, φ4 grow with the distance A travels.
        assert!(s[4].abs() > 1.0 && s[5].is_finite());
    }

    #[test]
    fn the_reduction_2_16_follows_the_full_model() {
        // With identical rear wheels and (2.12), (2.8) is (2.13); mapped by (2.15) it follows
        // (2.16) in the dimensionless time τ = t a0/√a22.
        let p = balanced();
        let c = p.coefficients();
        assert!(c.a12.abs() < 1e-15 && c.a25.abs() < 1e-12, "{c:?}");
        let pp = c.p();
        assert!((pp[1] * pp[4] - pp[2] * pp[3]).abs() < 1e-12 * (pp[1] * pp[4]).abs());
        let mut s: TricycleState = [0.0, 0.0, 0.0, 2.5, 0.0, 0.0, 0.0, 0.4, -0.9];
        let (a0, alpha0) = to_reduced(&c, s[7], s[8]);
        let scale = a0 / c.a22.sqrt();
        let (dt, steps) = (1e-4, 40_000);
        let mut z = [alpha0, s[3]];
        let free = TricycleMoments::default();
        let h = dt * scale;
        for k in 1..=steps {
            s = p.rk4_step(&s, dt, &free);
            z = reduced_rk4_step(&pp, z, h);
            if k % 4000 == 0 {
                let (a, alpha) = to_reduced(&c, s[7], s[8]);
                assert!((a / a0 - 1.0).abs() < 1e-10, "energy (2.14)");
                let wrap =
                    |x: Real| (x + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI) - std::f64::consts::PI;
                assert!(wrap(alpha - z[0]).abs() < 1e-8, "α at step {k}: {alpha} vs {}", z[0]);
                assert!(wrap(s[3] - z[1]).abs() < 1e-8, "β at step {k}: {} vs {}", s[3], z[1]);
            }
        }
    }

    #[test]
    fn a_caster_too_heavy_for_its_fork_cannot_be_balanced() {
        let mut p = general();
        p.mass[1] = 1e-3;
        p.fork_com = 0.0;
        p.mass[4] = 5.0;
        // ρ5 > d5 makes m5 (1 − ρ5²/d5² + ρy5²/r5²) negative: no real ρ2 satisfies (2.12).
        p.gyration[4] = 0.2;
        assert_eq!(p.balanced_fork_gyration(), None);
    }
}
