//! The dimensionless drive model of §2.3–§2.4: scalings (2.34), the model (2.35), its
//! equilibria and their stability (2.36)–(2.45), the Lyapunov-like function (2.46)–(2.47), and
//! the lateral controllability/observability analysis with the ruler sensor (2.48)–(2.56).
//!
//! Formulas are the digest's corrected forms (digest §1.4–§1.5 and errata 14–16, 20–22):
//! * (2.42) has `−2τ²(α + ν)` in its λ² coefficient;
//! * (2.44) has `2ν − 2` in its α coefficient (the left side is `Δ3/τ`);
//! * (2.45), 2nd line, has `−2ντ²`;
//! * B4 of (2.51) is `(0, 0, 0, 1/τ)ᵀ`, so `det K = α/τ⁴` (2.53);
//! * the discriminant of (2.56) is `α²τ² − 2(α + 2ν)τ + 1`.
//!
//! Sign convention: `L_h` and `Ψ_h` carry the sign of `a` ([`DriveParams::com_offset`]); for
//! the robot of figure 2.1 (`a < 0`) forward motion has `ξ1 < 0` and `U_σ > 0` gives `α < 0`.
//! The scalings hold for the frictionless model; [`realize`] therefore sets the friction to 0.

use super::linearize::Linearization;
use crate::math::Real;
use crate::models::{DriveInput, DriveParams, DriveState};
use nalgebra::{Complex, DMatrix, RowVector4, SMatrix, Vector4};

/// The scales of (2.34), from a robot's physical parameters (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scales {
    /// `T_h = r² m R / (2 n² c²)` (s): `t = T_h t̃`.
    pub time: Real,
    /// `L_h = J / (a m1)` (m): `V = (L_h/T_h) ξ1`, and ruler distances `h0 = h L_h`.
    pub length: Real,
    /// `Ψ_h = √(J m) / (a m1)` (rad): `Ω = (Ψ_h/T_h) ξ2`.
    pub angle: Real,
    /// `I_σh = r m L_h / (n c T_h²)` (A): `i_σ = i1 + i2 = I_σh ξ3`.
    pub current_sigma: Real,
    /// `I_δh = r J Ψ_h / (l n c T_h²)` (A): `i_δ = i1 − i2 = I_δh ξ4`.
    pub current_delta: Real,
    /// `R I_σh = 4 J n³ c³ / (a m m1 r³ R)` (V): `U_σ = U1 + U2` per unit `u_σ`.
    pub voltage_sigma: Real,
    /// `R I_δh = 4 J √(J m) n³ c³ / (a m² m1 l r³ R)` (V): `U_δ = U1 − U2` per unit `u_δ`.
    pub voltage_delta: Real,
}

impl Scales {
    /// The scales (2.34) of the robot `p`.
    pub fn of(p: &DriveParams) -> Self {
        let (m, j) = (p.mass(), p.inertia());
        let (r, l, nc) = (p.wheel_radius, p.half_track, p.gear_ratio * p.motor_constant);
        let time = p.time_scale();
        let length = p.length_scale();
        let angle = p.angle_scale();
        let current_sigma = r * m * length / (nc * time * time);
        let current_delta = r * j * angle / (l * nc * time * time);
        Scales {
            time,
            length,
            angle,
            current_sigma,
            current_delta,
            voltage_sigma: p.resistance * current_sigma,
            voltage_delta: p.resistance * current_delta,
        }
    }

    /// `L_h / T_h` (m/s): the speed per unit `ξ1`.
    pub fn speed(&self) -> Real {
        self.length / self.time
    }

    /// `Ψ_h / T_h` (rad/s): the yaw rate per unit `ξ2`.
    pub fn yaw_rate(&self) -> Real {
        self.angle / self.time
    }

    /// The dimensionless state `ξ = (V T_h/L_h, Ω T_h/Ψ_h, i_σ/I_σh, i_δ/I_δh)` of a
    /// dimensional state (its dynamic part).
    pub fn xi_of(&self, s: &DriveState) -> [Real; 4] {
        [
            s.speed / self.speed(),
            s.yaw_rate / self.yaw_rate(),
            (s.current_right + s.current_left) / self.current_sigma,
            (s.current_right - s.current_left) / self.current_delta,
        ]
    }

    /// The dimensional state at the origin, heading 0, with the dynamic part given by `xi`:
    /// the inverse of [`Scales::xi_of`].
    pub fn state_of(&self, xi: &[Real; 4]) -> DriveState {
        let (i_sigma, i_delta) = (xi[2] * self.current_sigma, xi[3] * self.current_delta);
        DriveState {
            speed: xi[0] * self.speed(),
            yaw_rate: xi[1] * self.yaw_rate(),
            current_right: 0.5 * (i_sigma + i_delta),
            current_left: 0.5 * (i_sigma - i_delta),
            ..Default::default()
        }
    }

    /// The motor voltages for dimensionless inputs `(u_σ, u_δ)`: `U1,2 = (U_σ ± U_δ)/2`.
    pub fn input_of(&self, u_sigma: Real, u_delta: Real) -> DriveInput {
        let (us, ud) = (u_sigma * self.voltage_sigma, u_delta * self.voltage_delta);
        DriveInput { voltage_right: 0.5 * (us + ud), voltage_left: 0.5 * (us - ud) }
    }
}

/// The right-hand side of the dimensionless model (2.35):
/// `ξ1' = ξ2² + ξ3`, `ξ2' = −ξ1ξ2 + ξ4`, `τξ3' = −ξ1 − ξ3 + u_σ`, `τξ4' = −νξ2 − ξ4 + u_δ`.
/// Needs `τ > 0`; for `τ = 0` use [`rhs_reduced`].
pub fn rhs(xi: &[Real; 4], tau: Real, nu: Real, u_sigma: Real, u_delta: Real) -> [Real; 4] {
    [
        xi[1] * xi[1] + xi[2],
        -xi[0] * xi[1] + xi[3],
        (-xi[0] - xi[2] + u_sigma) / tau,
        (-nu * xi[1] - xi[3] + u_delta) / tau,
    ]
}

/// The reduced model (2.38), the limit `τ → 0` of (2.35) at `u_σ = α`, `u_δ = 0`:
/// `ξ1' = −ξ1 + ξ2² + α`, `ξ2' = −νξ2 − ξ1ξ2`.
pub fn rhs_reduced(xi: &[Real; 2], nu: Real, alpha: Real) -> [Real; 2] {
    [-xi[0] + xi[1] * xi[1] + alpha, -nu * xi[1] - xi[0] * xi[1]]
}

/// The analytic Jacobian of (2.35) at `xi` (it does not depend on the inputs).
pub fn jacobian(xi: &[Real; 4], tau: Real, nu: Real) -> SMatrix<Real, 4, 4> {
    SMatrix::<Real, 4, 4>::new(
        0.0,
        2.0 * xi[1],
        1.0,
        0.0,
        -xi[1],
        -xi[0],
        0.0,
        1.0,
        -1.0 / tau,
        0.0,
        -1.0 / tau,
        0.0,
        0.0,
        -nu / tau,
        0.0,
        -1.0 / tau,
    )
}

/// The straight-motion equilibrium (2.36) at `u_σ = α`, `u_δ = 0`: `ξ = (α, 0, 0, 0)`.
pub fn straight_equilibrium(alpha: Real) -> [Real; 4] {
    [alpha, 0.0, 0.0, 0.0]
}

/// The circling equilibria (2.37), which exist only when `α < −ν`:
/// `(−ν, ±√(−α−ν), α+ν, ∓ν√(−α−ν))`, the `ξ2 > 0` one first; `None` when `α ≥ −ν`.
pub fn circling_equilibria(nu: Real, alpha: Real) -> Option<[[Real; 4]; 2]> {
    if alpha + nu >= 0.0 {
        return None;
    }
    let w = (-alpha - nu).sqrt();
    Some([[-nu, w, alpha + nu, -nu * w], [-nu, -w, alpha + nu, nu * w]])
}

/// The circling equilibria (2.39) of the reduced model (2.38): `(−ν, ±√(−α−ν))`, `None`
/// when `α ≥ −ν`.
pub fn reduced_circling_equilibria(nu: Real, alpha: Real) -> Option<[[Real; 2]; 2]> {
    circling_equilibria(nu, alpha).map(|[p, q]| [[p[0], p[1]], [q[0], q[1]]])
}

/// The radius `R_A = V/Ω = √(J/m) ξ1*/ξ2*` (m) of the circle of the equilibrium `xi` (signed:
/// positive when turning left while moving forward). For (2.37) `ξ1* = −ν`.
pub fn circle_radius(p: &DriveParams, xi: &[Real; 4]) -> Real {
    (p.inertia() / p.mass()).sqrt() * xi[0] / xi[1]
}

/// The roots of `a λ² + b λ + c` (`a ≠ 0`), the one with the larger real part (then imaginary
/// part) first.
fn quadratic_roots(a: Real, b: Real, c: Real) -> [Complex<Real>; 2] {
    let disc = b * b - 4.0 * a * c;
    if disc >= 0.0 {
        // Numerically stable form.
        let q = -0.5 * (b + b.signum() * disc.sqrt());
        let (r1, r2) = if q == 0.0 { (0.0, 0.0) } else { (q / a, c / q) };
        let (hi, lo) = if r1 >= r2 { (r1, r2) } else { (r2, r1) };
        [Complex::new(hi, 0.0), Complex::new(lo, 0.0)]
    } else {
        let (re, im) = (-b / (2.0 * a), (-disc).sqrt() / (2.0 * a).abs());
        [Complex::new(re, im), Complex::new(re, -im)]
    }
}

/// Multiplies polynomials given highest power first.
fn poly_mul(p: &[Real], q: &[Real]) -> Vec<Real> {
    let mut out = vec![0.0; p.len() + q.len() - 1];
    for (i, a) in p.iter().enumerate() {
        for (j, b) in q.iter().enumerate() {
            out[i + j] += a * b;
        }
    }
    out
}

/// The characteristic polynomial (2.40) of (2.35) at the straight motion (2.36),
/// `(τλ² + λ + 1)[τλ² + (1 + ατ)λ + ν + α]`, expanded, highest power first.
pub fn straight_char_poly(tau: Real, nu: Real, alpha: Real) -> [Real; 5] {
    let c = poly_mul(&[tau, 1.0, 1.0], &[tau, 1.0 + alpha * tau, nu + alpha]);
    [c[0], c[1], c[2], c[3], c[4]]
}

/// The roots of (2.40) from its two quadratic factors: the longitudinal pair of
/// `τλ² + λ + 1` then the lateral pair of `τλ² + (1 + ατ)λ + ν + α`. Needs `τ > 0`.
pub fn straight_eigenvalues(tau: Real, nu: Real, alpha: Real) -> [Complex<Real>; 4] {
    let [a, b] = quadratic_roots(tau, 1.0, 1.0);
    let [c, d] = quadratic_roots(tau, 1.0 + alpha * tau, nu + alpha);
    [a, b, c, d]
}

/// The stability conditions (2.41) of the straight motion: `α > −1/τ` and `α > −ν`
/// (the paper's text calls them "(1.24)"). For `τ = 0` only `α > −ν` remains.
pub fn straight_stable(tau: Real, nu: Real, alpha: Real) -> bool {
    (tau <= 0.0 || alpha * tau > -1.0) && alpha > -nu
}

/// The characteristic polynomial of (2.35) at the circling equilibria (2.37), corrected (2.42)
/// (digest erratum 14; the form of (2.43)), highest power first:
/// `τ²λ⁴ + τ(2 − ντ)λ³ + [1 + τ(1 − ν) − 2τ²(α + ν)]λ² + (1 − 4ατ − 5ντ)λ − 2α − 2ν`.
pub fn circling_char_poly(tau: Real, nu: Real, alpha: Real) -> [Real; 5] {
    [
        tau * tau,
        tau * (2.0 - nu * tau),
        1.0 + tau * (1.0 - nu) - 2.0 * tau * tau * (alpha + nu),
        1.0 - 4.0 * alpha * tau - 5.0 * nu * tau,
        -2.0 * alpha - 2.0 * nu,
    ]
}

/// The Hurwitz minor `Δ3 = a1 a2 a3 − a0 a3² − a1² a4` of the quartic
/// `a0λ⁴ + a1λ³ + a2λ² + a3λ + a4` (coefficients highest power first). With `a0 > 0` all roots
/// are in the open left half-plane iff all `a_i > 0` and `Δ3 > 0`.
pub fn hurwitz_delta3(c: &[Real; 5]) -> Real {
    c[1] * c[2] * c[3] - c[0] * c[3] * c[3] - c[1] * c[1] * c[4]
}

/// The left side of the corrected (2.44) (digest erratum 15), which equals `Δ3/τ` of
/// [`circling_char_poly`]:
/// `−8ντ⁴α² + 2τ²[−9ν²τ² − (ν−1)ντ + 2ν − 2]α + 2 + τ − 5ντ(1+τ) + 8ν²τ² − ν²τ³(3ν−2) − 10ν³τ⁴`.
pub fn circling_delta3_over_tau(tau: Real, nu: Real, alpha: Real) -> Real {
    let (t2, t3, t4) = (tau * tau, tau.powi(3), tau.powi(4));
    -8.0 * nu * t4 * alpha * alpha
        + 2.0 * t2 * (-9.0 * nu * nu * t2 - (nu - 1.0) * nu * tau + 2.0 * nu - 2.0) * alpha
        + 2.0
        + tau
        - 5.0 * nu * tau * (1.0 + tau)
        + 8.0 * nu * nu * t2
        - nu * nu * t3 * (3.0 * nu - 2.0)
        - 10.0 * nu.powi(3) * t4
}

/// The Hurwitz conditions of the circling equilibria (2.37), corrected (2.43)–(2.45).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CirclingConditions {
    /// First line of (2.45), `a1 > 0`: `ν < 2/τ`.
    pub nu_below_two_over_tau: bool,
    /// Second line of (2.45), corrected, `a2 > 0`: `α < (1 + τ − ντ − 2ντ²)/(2τ²)`.
    pub a2_positive: bool,
    /// Third line of (2.45), `a3 > 0`: `α < (1 − 5ντ)/(4τ)`.
    pub a3_positive: bool,
    /// Last line of (2.45), `a4 > 0`: `α < −ν` (the equilibria exist).
    pub alpha_below_minus_nu: bool,
    /// The corrected (2.44), `Δ3/τ > 0`.
    pub delta3_positive: bool,
}

impl CirclingConditions {
    /// Whether all conditions hold, i.e. the circling equilibria are asymptotically stable.
    pub fn all(&self) -> bool {
        self.nu_below_two_over_tau
            && self.a2_positive
            && self.a3_positive
            && self.alpha_below_minus_nu
            && self.delta3_positive
    }
}

/// Evaluates the corrected Hurwitz conditions (2.44)–(2.45) of the circling equilibria at
/// `(τ, ν, α)`, `τ > 0`.
pub fn circling_conditions(tau: Real, nu: Real, alpha: Real) -> CirclingConditions {
    CirclingConditions {
        nu_below_two_over_tau: nu < 2.0 / tau,
        a2_positive: alpha < (1.0 + tau - nu * tau - 2.0 * nu * tau * tau) / (2.0 * tau * tau),
        a3_positive: alpha < (1.0 - 5.0 * nu * tau) / (4.0 * tau),
        alpha_below_minus_nu: alpha < -nu,
        delta3_positive: circling_delta3_over_tau(tau, nu, alpha) > 0.0,
    }
}

/// The Lyapunov-like function (2.46), `V = ξ1² + ξ2² + τξ3² + (τ/ν)ξ4²`.
pub fn lyapunov(xi: &[Real; 4], tau: Real, nu: Real) -> Real {
    xi[0] * xi[0] + xi[1] * xi[1] + tau * xi[2] * xi[2] + tau / nu * xi[3] * xi[3]
}

/// Its derivative (2.47) along (2.35) with `u_σ = α`:
/// `V' = −2(ξ3² + ξ4²/ν) + 2αξ3 + 2u_δξ4/ν` (the last term, for `u_δ ≠ 0`, is the digest's).
/// It does not depend on `ξ1`, `ξ2` or `τ`, and it is at most [`lyapunov_derivative_max`].
pub fn lyapunov_derivative(xi: &[Real; 4], nu: Real, alpha: Real, u_delta: Real) -> Real {
    -2.0 * (xi[2] * xi[2] + xi[3] * xi[3] / nu) + 2.0 * alpha * xi[2] + 2.0 * u_delta * xi[3] / nu
}

/// The maximum of (2.47) over ℝ⁴ at `u_δ = 0`, `α²/2`, reached on the whole hyperplane
/// `ξ3 = α/2, ξ4 = 0` (digest §1.4: so `V' < 0` far from the origin does not follow).
pub fn lyapunov_derivative_max(alpha: Real) -> Real {
    0.5 * alpha * alpha
}

/// The lateral matrix A4 of (2.51) for `z = (ς1, ς2, η1, η2)`, from (2.49)–(2.50):
/// `ς1' = ας2`, `ς2' = η1`, `η1' = −αη1 + η2`, `τη2' = −νη1 − η2 + u1`.
pub fn lateral_a4(tau: Real, nu: Real, alpha: Real) -> SMatrix<Real, 4, 4> {
    SMatrix::<Real, 4, 4>::new(
        0.0,
        alpha,
        0.0,
        0.0,
        0.0,
        0.0,
        1.0,
        0.0,
        0.0,
        0.0,
        -alpha,
        1.0,
        0.0,
        0.0,
        -nu / tau,
        -1.0 / tau,
    )
}

/// The control vector of (2.51), corrected (digest erratum 20): `B4 = (0, 0, 0, 1/τ)ᵀ`.
pub fn lateral_b4(tau: Real) -> Vector4<Real> {
    Vector4::new(0.0, 0.0, 0.0, 1.0 / tau)
}

/// The ruler output row of (2.52), `p = (1, h, 0, 0) z`, with `h = h0/L_h` the dimensionless
/// ruler distance (see [`dimensional_ruler_position`]).
pub fn ruler_output(h: Real) -> RowVector4<Real> {
    RowVector4::new(1.0, h, 0.0, 0.0)
}

/// The controllability matrix `K = [B, AB, …, A^{N−1}B]` (N × NM).
pub fn controllability_matrix<const N: usize, const M: usize>(
    a: &SMatrix<Real, N, N>,
    b: &SMatrix<Real, N, M>,
) -> DMatrix<Real> {
    let mut k = DMatrix::zeros(N, N * M);
    let mut blk = *b;
    for i in 0..N {
        k.view_mut((0, i * M), (N, M)).copy_from(&blk);
        blk = a * blk;
    }
    k
}

/// The observability matrix `N = [C; CA; …; CA^{N−1}]` (NP × N).
pub fn observability_matrix<const N: usize, const P: usize>(
    a: &SMatrix<Real, N, N>,
    c: &SMatrix<Real, P, N>,
) -> DMatrix<Real> {
    let mut n = DMatrix::zeros(N * P, N);
    let mut blk = *c;
    for i in 0..N {
        n.view_mut((i * P, 0), (P, N)).copy_from(&blk);
        blk *= a;
    }
    n
}

/// `det K` of (2.53) for the corrected `B4 = (0,0,0,1/τ)ᵀ`: `α/τ⁴` (the printed `α` belongs to
/// `B4 = (0,0,0,1)ᵀ`). The lateral motion is controllable iff `α ≠ 0`.
pub fn controllability_det(tau: Real, alpha: Real) -> Real {
    alpha / tau.powi(4)
}

/// `det N` of (2.55) for the ruler output (2.52):
/// `α[(ν + α)h² − α(1 + ατ)h + α²τ]/τ`.
pub fn observability_det(tau: Real, nu: Real, alpha: Real, h: Real) -> Real {
    alpha * ((nu + alpha) * h * h - alpha * (1.0 + alpha * tau) * h + alpha * alpha * tau) / tau
}

/// The critical (unobservable) ruler positions, corrected (2.56) (digest erratum 21):
/// `h1,2 = α/(2(ν+α)) (1 + ατ ∓ √(α²τ² − 2(α+2ν)τ + 1))`, the zeros of (2.55), as `(h1, h2)`.
/// `None` when the discriminant is negative (every ruler position observes the lateral
/// motion), or when `α = 0` (never observable) or `α + ν = 0` (the quadratic degenerates).
pub fn critical_ruler_positions(tau: Real, nu: Real, alpha: Real) -> Option<(Real, Real)> {
    let disc = alpha * alpha * tau * tau - 2.0 * (alpha + 2.0 * nu) * tau + 1.0;
    if disc < 0.0 || alpha == 0.0 || alpha + nu == 0.0 {
        return None;
    }
    let k = alpha / (2.0 * (nu + alpha));
    let s = disc.sqrt();
    Some((k * (1.0 + alpha * tau - s), k * (1.0 + alpha * tau + s)))
}

/// The single critical ruler position of the reduced (`τ = 0`, third-order) lateral model,
/// `h = α/(α + ν)` (digest §1.5).
pub fn reduced_critical_ruler_position(nu: Real, alpha: Real) -> Real {
    alpha / (alpha + nu)
}

/// The dimensional ruler distance `h0 = h L_h` (m) ahead of the axle for the dimensionless `h`
/// of (2.52) (digest erratum 22: with `a < 0`, `L_h < 0`, so `h0 > 0` has `h < 0`).
pub fn dimensional_ruler_position(p: &DriveParams, h: Real) -> Real {
    h * p.length_scale()
}

/// The dimensionless `h = h0 / L_h` of a ruler `h0` (m) ahead of the axle.
pub fn dimensionless_ruler_position(p: &DriveParams, h0: Real) -> Real {
    h0 / p.length_scale()
}

/// Maps the dimensional lateral linearization of [`linearize_lateral`] (states
/// `(y, ψ, Ω, i_δ)`, input `U_δ`, time in s) onto the paper's (2.51): states
/// `z = (ς1, ς2, η1, η2) = (y/(L_hΨ_h), ψ/Ψ_h, Ω T_h/Ψ_h, i_δ/I_δh)`, input `u1 = U_δ/(R I_δh)`,
/// time `t̃ = t/T_h`. For the frictionless model the result is (A4, B4) at
/// `α = V0 T_h / L_h`.
///
/// [`linearize_lateral`]: super::linearize_lateral
pub fn lateral_to_dimensionless(p: &DriveParams, lin: &Linearization<4, 1>) -> Linearization<4, 1> {
    let s = Scales::of(p);
    let d = Vector4::new(1.0 / (s.length * s.angle), 1.0 / s.angle, s.time / s.angle, 1.0 / s.current_delta);
    let sm = SMatrix::<Real, 4, 4>::from_diagonal(&d);
    let sinv = SMatrix::<Real, 4, 4>::from_diagonal(&d.map(|x| 1.0 / x));
    Linearization { a: sm * lin.a * sinv * s.time, b: sm * lin.b * (s.time * s.voltage_delta) }
}

/// Maps the dimensional linearization of [`linearize_drive`] (states `(V, Ω, i1, i2)`, inputs
/// `(U1, U2)`) onto (2.35): states `ξ`, inputs `(u_σ, u_δ)`, time `t̃ = t/T_h`. For the
/// frictionless model the result is [`jacobian`] at the same point, with `B = diag(1/τ)` in the
/// current rows.
///
/// [`linearize_drive`]: super::linearize_drive
pub fn drive_to_dimensionless(p: &DriveParams, lin: &Linearization<4, 2>) -> Linearization<4, 2> {
    let s = Scales::of(p);
    // ξ = S x with x = (V, Ω, i1, i2).
    let sm = SMatrix::<Real, 4, 4>::new(
        1.0 / s.speed(),
        0.0,
        0.0,
        0.0,
        0.0,
        1.0 / s.yaw_rate(),
        0.0,
        0.0,
        0.0,
        0.0,
        1.0 / s.current_sigma,
        1.0 / s.current_sigma,
        0.0,
        0.0,
        1.0 / s.current_delta,
        -1.0 / s.current_delta,
    );
    let sinv = sm.try_inverse().expect("the scalings are invertible");
    // (U1, U2) = G (u_σ, u_δ).
    let g = SMatrix::<Real, 2, 2>::new(
        0.5 * s.voltage_sigma,
        0.5 * s.voltage_delta,
        0.5 * s.voltage_sigma,
        -0.5 * s.voltage_delta,
    );
    Linearization { a: sm * lin.a * sinv * s.time, b: sm * lin.b * g * s.time }
}

/// A robot realizing the dimensionless parameters `(τ, ν)` of (2.34), built from `base`:
///
/// * the platform inertia is set to `J1 = m l²/ν − 2J_kz − (m − m1)l² − m1a²`, so that the
///   reduced inertia is `J = m l²/ν` (`m` does not depend on `J1`);
/// * the inductance is set to `L = τ R T_h` (`T_h` depends on neither `J1` nor `L`); `τ = 0`
///   selects the reduced model (2.27)–(2.28) instead;
/// * the axle friction is set to 0, since (2.35) has none.
///
/// Everything else (`a`, `m1`, wheels, motors, battery) is kept, so `T_h` is the base's and
/// `α` per volt scales like `1/J`. For `ν` above [`max_physical_nu`] of `base` the platform
/// inertia comes out negative: the equations (2.25) only involve `J > 0`, so the realization
/// is still a valid model for analysis, but not a buildable robot
/// ([`DriveParams::validate`] rejects it). The `α` of a run is set by the sum voltage, see
/// [`sum_voltage_for_alpha`]; it may need more than the base's battery voltage, so raise
/// `battery_voltage` as needed (the derivative saturates the voltages there).
///
/// # Panics
/// If `ν ≤ 0` or `τ < 0`.
pub fn realize(base: &DriveParams, tau: Real, nu: Real) -> DriveParams {
    assert!(nu > 0.0 && tau >= 0.0, "realize needs ν > 0 and τ ≥ 0, got τ = {tau}, ν = {nu}");
    let mut p = DriveParams { viscous_friction: 0.0, ..*base };
    let m = p.mass();
    let l = p.half_track;
    let rest = p.inertia() - p.platform_inertia;
    p.platform_inertia = m * l * l / nu - rest;
    if tau == 0.0 {
        p.reduced = true;
    } else {
        p.reduced = false;
        p.inductance = tau * p.resistance * p.time_scale();
    }
    p
}

/// The largest `ν` that [`realize`] can reach from `base` with a non-negative platform
/// inertia: `m l² / (2J_kz + (m − m1)l² + m1a²)`.
pub fn max_physical_nu(base: &DriveParams) -> Real {
    let l = base.half_track;
    base.mass() * l * l / (base.inertia() - base.platform_inertia)
}

/// The sum voltage `U_σ = U1 + U2` (V) that gives the dimensionless `α = u_σ` of (2.34):
/// `α / alpha_per_volt`. Straight motion then runs at `V = α L_h/T_h`, and `α = −ν`
/// (the loss of stability of (2.41)) is reached at `sum_voltage_for_alpha(p, −p.nu())`.
pub fn sum_voltage_for_alpha(p: &DriveParams, alpha: Real) -> Real {
    alpha / p.alpha_per_volt()
}

#[cfg(test)]
mod tests {
    use super::super::linearize::{jacobians, linearize_drive, linearize_lateral, straight_motion};
    use super::*;
    use crate::models::derivative;

    const SETS: [(Real, Real, Real); 6] = [
        (0.69, 1.51, -1.5),
        (0.53, 2.2, -1.98),
        (0.2, 11.2, -5.3),
        (0.7, 3.5, -5.3),
        (0.5, 8.0, -16.3),
        (0.1, 1.0, 1.0),
    ];

    fn sorted(v: impl IntoIterator<Item = Complex<Real>>) -> Vec<Complex<Real>> {
        let mut v: Vec<_> = v.into_iter().collect();
        super::super::sort_eigenvalues(&mut v);
        v
    }

    fn poly_eval(c: &[Real], z: Complex<Real>) -> Complex<Real> {
        c.iter().fold(Complex::new(0.0, 0.0), |acc, &k| acc * z + k)
    }

    #[test]
    fn scalings_2_34_turn_2_33_into_2_35() {
        // The dimensional derivative mapped through the scalings equals (2.35) at random points.
        let p = DriveParams { battery_voltage: Real::INFINITY, ..DriveParams::variant_b() };
        let s = Scales::of(&p);
        let (tau, nu) = (p.tau(), p.nu());
        for (k, xi) in [[-0.3, 0.2, 0.05, -0.1], [1.2, -0.7, 0.4, 0.9], [-2.0, 1.5, -1.0, 3.0]].iter().enumerate() {
            let (us, ud) = (-0.4 + 0.3 * k as Real, 0.2 - 0.1 * k as Real);
            let d = derivative(&p, &s.state_of(xi), s.input_of(us, ud));
            let dxi = s.xi_of(&d);
            let f = rhs(xi, tau, nu, us, ud);
            for i in 0..4 {
                let got = dxi[i] * s.time;
                assert!((got - f[i]).abs() < 1e-11 * f[i].abs().max(1.0), "ξ{}' = {got} vs {}", i + 1, f[i]);
            }
        }
    }

    #[test]
    fn equilibria_2_36_2_37_are_zeros_of_2_35() {
        for (tau, nu, alpha) in SETS {
            let f = rhs(&straight_equilibrium(alpha), tau, nu, alpha, 0.0);
            assert!(f.iter().all(|v| v.abs() < 1e-14));
            match circling_equilibria(nu, alpha) {
                Some(eqs) => {
                    assert!(alpha < -nu);
                    for e in eqs {
                        let f = rhs(&e, tau, nu, alpha, 0.0);
                        assert!(f.iter().all(|v| v.abs() < 1e-12), "{f:?}");
                    }
                }
                None => assert!(alpha >= -nu),
            }
        }
        let [e, _] = reduced_circling_equilibria(3.5, -5.3).unwrap();
        let f = rhs_reduced(&e, 3.5, -5.3);
        assert!(f[0].abs() < 1e-14 && f[1].abs() < 1e-14);
    }

    #[test]
    fn analytic_jacobian_matches_numerical() {
        let (tau, nu) = (0.3, 2.0);
        let xi = [0.4, -1.2, 0.7, 2.1];
        let num = jacobians(|x: &[Real; 4], u: &[Real; 2]| rhs(x, tau, nu, u[0], u[1]), &xi, &[-1.0, 0.5]);
        let a = jacobian(&xi, tau, nu);
        assert!((num.a - a).abs().max() < 1e-10);
        assert!((num.b[(2, 0)] - 1.0 / tau).abs() < 1e-10 && (num.b[(3, 1)] - 1.0 / tau).abs() < 1e-10);
    }

    #[test]
    fn roots_of_2_40_are_the_eigenvalues_at_2_36() {
        for (tau, nu, alpha) in SETS {
            let num = sorted(jacobian(&straight_equilibrium(alpha), tau, nu).complex_eigenvalues().iter().copied());
            let closed = sorted(straight_eigenvalues(tau, nu, alpha));
            for (a, b) in num.iter().zip(&closed) {
                assert!((a - b).norm() < 1e-9 * b.norm().max(1.0), "{a} vs {b}");
            }
            let c = straight_char_poly(tau, nu, alpha);
            for z in closed {
                assert!(poly_eval(&c, z).norm() < 1e-9 * (1.0 + z.norm().powi(4)));
            }
            let stable = num.iter().all(|z| z.re < 0.0);
            assert_eq!(stable, straight_stable(tau, nu, alpha), "(2.41) at {tau}, {nu}, {alpha}");
        }
    }

    #[test]
    fn corrected_2_42_is_the_characteristic_polynomial_at_2_37() {
        for (tau, nu, alpha) in [(0.7, 3.5, -5.3), (0.5, 8.0, -16.3), (0.1, 1.0, -3.0), (0.05, 0.4, -0.6)] {
            let c = circling_char_poly(tau, nu, alpha);
            for e in circling_equilibria(nu, alpha).unwrap() {
                let ev = jacobian(&e, tau, nu).complex_eigenvalues();
                for z in ev.iter() {
                    // det(λI − A) = (2.42)/τ².
                    let r = poly_eval(&c, *z) / (tau * tau);
                    assert!(r.norm() < 1e-8 * (1.0 + z.norm().powi(4)), "{tau} {nu} {alpha}: {z} gives {r}");
                }
            }
            // The corrected (2.44) is Δ3/τ.
            let d3 = hurwitz_delta3(&c);
            assert!((circling_delta3_over_tau(tau, nu, alpha) - d3 / tau).abs() < 1e-10 * (d3 / tau).abs().max(1.0));
        }
    }

    #[test]
    fn corrected_hurwitz_conditions_agree_with_eigenvalues() {
        // A deterministic sweep of α < −ν (digest §1.4 did this with 200 000 random samples).
        let mut checked = 0;
        for i in 0..15 {
            for j in 0..15 {
                for k in 0..12 {
                    let tau = 0.01 + 0.07 * i as Real;
                    let nu = 0.1 + 0.6 * j as Real;
                    let alpha = -nu - 0.05 - 1.3 * k as Real;
                    let c = circling_conditions(tau, nu, alpha);
                    let e = circling_equilibria(nu, alpha).unwrap()[0];
                    let ev = jacobian(&e, tau, nu).complex_eigenvalues();
                    let abscissa = ev.iter().map(|z| z.re).fold(Real::NEG_INFINITY, Real::max);
                    if abscissa.abs() < 1e-6 {
                        continue;
                    }
                    assert_eq!(c.all(), abscissa < 0.0, "τ = {tau}, ν = {nu}, α = {alpha}: {c:?}, abscissa {abscissa}");
                    checked += 1;
                }
            }
        }
        assert!(checked > 2500);
        // The digest's counterexample to "only the 1st and last lines of (2.45) plus (2.44)".
        let c = circling_conditions(0.2295, 7.7826, -8.3146);
        assert!(c.delta3_positive && c.nu_below_two_over_tau && c.alpha_below_minus_nu);
        assert!(!c.all());
    }

    #[test]
    fn lyapunov_derivative_2_47_is_the_derivative_along_2_35() {
        let (tau, nu, alpha) = (0.4, 1.7, -2.2);
        for (xi, ud) in [([0.3, -1.1, 0.8, 2.0], 0.0), ([-2.0, 0.5, -0.3, -1.4], 0.7), ([1.0, 1.0, -1.0, 0.2], -1.3)] {
            let f = rhs(&xi, tau, nu, alpha, ud);
            let grad = [2.0 * xi[0], 2.0 * xi[1], 2.0 * tau * xi[2], 2.0 * tau / nu * xi[3]];
            let chain: Real = (0..4).map(|i| grad[i] * f[i]).sum();
            let closed = lyapunov_derivative(&xi, nu, alpha, ud);
            assert!((chain - closed).abs() < 1e-12 * chain.abs().max(1.0), "{chain} vs {closed}");
            assert!(closed <= lyapunov_derivative_max(alpha) + 2.0 * ud * xi[3] / nu + 1e-12);
        }
        let top = lyapunov_derivative(&[5.0, -7.0, alpha / 2.0, 0.0], nu, alpha, 0.0);
        assert!((top - lyapunov_derivative_max(alpha)).abs() < 1e-12);
    }

    #[test]
    fn controllability_and_observability_closed_forms() {
        for (tau, nu, alpha) in [(0.1, 1.0, 1.0), (0.3, 0.5, 0.7), (0.05, 0.75, -0.05), (0.2, 2.0, -1.0)] {
            let a = lateral_a4(tau, nu, alpha);
            let k = controllability_matrix(&a, &lateral_b4(tau));
            let want = controllability_det(tau, alpha);
            assert!((k.determinant() - want).abs() < 1e-9 * want.abs(), "{} vs {want}", k.determinant());
            // The printed K of (2.53) with B = e4 has det α.
            let k1 = controllability_matrix(&a, &Vector4::new(0.0, 0.0, 0.0, 1.0));
            assert!((k1.determinant() - alpha).abs() < 1e-9 * alpha.abs());
            for h in [-0.7, -0.1, 0.0, 0.25, 1.3] {
                let n = observability_matrix(&a, &ruler_output(h));
                let want = observability_det(tau, nu, alpha, h);
                assert!(
                    (n.determinant() - want).abs() < 1e-9 * want.abs().max(1e-3),
                    "h = {h}: {} vs {want}",
                    n.determinant()
                );
            }
            match critical_ruler_positions(tau, nu, alpha) {
                Some((h1, h2)) => {
                    for h in [h1, h2] {
                        assert!(observability_det(tau, nu, alpha, h).abs() < 1e-12);
                    }
                }
                None => assert_eq!((tau, nu, alpha), (0.2, 2.0, -1.0)),
            }
        }
    }

    #[test]
    fn controllability_matrix_layout_multi_input() {
        let a = SMatrix::<Real, 2, 2>::new(1.0, 2.0, 3.0, 4.0);
        let b = SMatrix::<Real, 2, 2>::new(1.0, 0.0, 0.0, 1.0);
        let k = controllability_matrix(&a, &b);
        assert_eq!(k.shape(), (2, 4));
        assert_eq!(k.columns(2, 2), a);
        let n = observability_matrix(&a, &b);
        assert_eq!(n.shape(), (4, 2));
        assert_eq!(n.rows(2, 2), a);
    }

    #[test]
    fn realize_hits_tau_and_nu() {
        let base = DriveParams::proposed();
        for (tau, nu, _) in SETS {
            let p = realize(&base, tau, nu);
            assert!((p.tau() / tau - 1.0).abs() < 1e-12 && (p.nu() / nu - 1.0).abs() < 1e-12);
            assert_eq!(p.time_scale(), base.time_scale());
            assert_eq!(p.validate().is_ok(), nu <= max_physical_nu(&base));
        }
        let p = realize(&base, 0.0, 0.8);
        assert!(p.reduced && p.tau() == 0.0);
        let u = sum_voltage_for_alpha(&base, -0.162342);
        assert!((u - 24.0).abs() < 1e-3, "{u}");
    }

    #[test]
    fn dimensional_linearizations_map_onto_2_35_and_2_51() {
        let base = DriveParams { battery_voltage: Real::INFINITY, ..DriveParams::proposed() };
        let (tau, nu, alpha) = (0.3, 0.9, -0.6);
        let p = realize(&base, tau, nu);
        let s = Scales::of(&p);
        let v0 = alpha * s.speed();
        let (st, u) = straight_motion(&p, v0);
        let lin = drive_to_dimensionless(&p, &linearize_drive(&p, &st, u));
        assert!((lin.a - jacobian(&straight_equilibrium(alpha), tau, nu)).abs().max() < 1e-9);
        let b_want = SMatrix::<Real, 4, 2>::new(0.0, 0.0, 0.0, 0.0, 1.0 / tau, 0.0, 0.0, 1.0 / tau);
        assert!((lin.b - b_want).abs().max() < 1e-9);
        let lat = lateral_to_dimensionless(&p, &linearize_lateral(&p, v0));
        assert!((lat.a - lateral_a4(tau, nu, alpha)).abs().max() < 1e-9, "{}", lat.a);
        assert!((lat.b - lateral_b4(tau)).abs().max() < 1e-9);
    }
}
