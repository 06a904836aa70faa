//! The gyrowheel (§5) linearized: the numerical linearization of the nonlinear model
//! ([`derivative`]) at the steady motion (5.2), split
//! into the paper's lateral (5.5) and longitudinal (5.9) systems, and those systems in closed
//! form from the paper's coefficients (the digest's corrected forms, §1.8).
//!
//! Variables: the paper's. Lateral `z = (ψ̇, θ, θ̇, β̇, β)` of (5.5), θ the tilt λ of the model
//! (θ − π/2 in the paper's Euler angle), with the precession torque `u`; longitudinal
//! `X = (σ, v, σ̇)` of (5.9), `σ = φ + α` the platform's swing and `v = ẋ` with the paper's
//! `x = −φ r`, so `v = −r φ̇` is the *backward* speed in the model's terms, with the paper's
//! input `u = −U` (the model's voltage drives forward for `U > 0`, its (5.8) reads
//! `r φ̇ = c_u r U/(c_v i1)`).

use super::{Linearization, jacobians};
use crate::math::Real;
use crate::models::gyrowheel::{GYRO_STATE_DIM, GyroInput, GyroParams, GyroState, derivative, ix, steady_state};
use nalgebra::{SMatrix, SVector};

/// The full 12-state Jacobians of the nonlinear model at `state` under `input` (the inputs in
/// the order voltage, torque).
pub fn linearize_full(p: &GyroParams, state: &GyroState, input: &GyroInput) -> Linearization<GYRO_STATE_DIM, 2> {
    let bodies = p.bodies();
    let f = |x: &[Real; GYRO_STATE_DIM], u: &[Real; 2]| {
        derivative(p, &bodies, x, &GyroInput { voltage: u[0], torque: u[1] })
    };
    jacobians(f, state, &[input.voltage, input.torque])
}

/// The lateral states' indices in the full state: ψ̇, λ, λ̇, β̇, β.
pub const LATERAL: [usize; 5] = [ix::W_PSI, ix::LAM, ix::W_LAM, ix::W_BETA, ix::BETA];

/// The lateral system (5.5) of the nonlinear model, linearized numerically at the steady
/// motion (5.2) with wheel spin `omega` (rad/s): `z = (ψ̇, λ, λ̇, β̇, β)`, input the
/// precession torque `u` (N m).
pub fn linearize_lateral(p: &GyroParams, omega: Real) -> Linearization<5, 1> {
    // (5.2) is a motion without control forces: the drive's voltage cancels its back-EMF.
    let input = GyroInput { voltage: steady_voltage(p, omega), torque: 0.0 };
    let full = linearize_full(p, &steady_state(omega, 0.0), &input);
    let mut a = SMatrix::<Real, 5, 5>::zeros();
    let mut b = SMatrix::<Real, 5, 1>::zeros();
    for (i, &r) in LATERAL.iter().enumerate() {
        for (j, &c) in LATERAL.iter().enumerate() {
            a[(i, j)] = full.a[(r, c)];
        }
        b[(i, 0)] = full.b[(r, 1)];
    }
    Linearization { a, b }
}

/// The β-loop in the nonlinear model: integrates [`derivative`] by RK4 (step [`TILT_STEP`])
/// with continuous feedback `u = −(k4 β̇ + k5 β)` and the drive holding the speed, from (5.2)
/// at wheel spin `omega` with a lateral push (a tilt rate `push`, rad/s, so that the first
/// integral is that of the unperturbed motion), over `t_end` seconds, calling `visit(t, tilt)`
/// after each step until it returns false. `false` if the state stopped being finite.
pub fn tilt_run(
    p: &GyroParams,
    omega: Real,
    (k4, k5): (Real, Real),
    push: Real,
    t_end: Real,
    mut visit: impl FnMut(Real, Real) -> bool,
) -> bool {
    let bodies = p.bodies();
    let voltage = steady_voltage(p, omega);
    let f = |s: &GyroState| {
        let torque = -(k4 * s[ix::W_BETA] + k5 * s[ix::BETA]);
        derivative(p, &bodies, s, &GyroInput { voltage, torque })
    };
    let mut s = steady_state(omega, 0.0);
    s[ix::W_LAM] = push;
    let n = (t_end / TILT_STEP).round() as usize;
    for i in 0..n {
        s = super::rk4(f, s, TILT_STEP, 1);
        if !s.iter().all(|v| v.is_finite()) {
            return false;
        }
        if !visit((i + 1) as Real * TILT_STEP, s[ix::LAM]) {
            break;
        }
    }
    true
}

/// The state the nonlinear model settles in at the constant drive voltage `voltage`,
/// balanced by the β-loop `u = −(k4 β̇ + k5 β)`, after `t_end` seconds from rest (RK4 at
/// 1 ms): for the corrected (5.8), `r φ̇ → c_u r U/(c_v i1)`, upright, the platform hanging.
pub fn settle_driven(p: &GyroParams, voltage: Real, (k4, k5): (Real, Real), t_end: Real) -> GyroState {
    let bodies = p.bodies();
    let f = |s: &GyroState| {
        let torque = -(k4 * s[ix::W_BETA] + k5 * s[ix::BETA]);
        derivative(p, &bodies, s, &GyroInput { voltage, torque })
    };
    let h = 1e-3;
    super::rk4(f, steady_state(0.0, 0.0), h, (t_end / h).round() as usize)
}

/// The step of [`tilt_run`] (s).
pub const TILT_STEP: Real = 5e-4;

/// The largest |tilt| (rad) of a [`tilt_run`] over its first and its last `window` seconds;
/// the second is infinite once the tilt passes 0.5 rad (the wheel has fallen), and `None` if
/// the state stopped being finite.
pub fn tilt_envelope(
    p: &GyroParams,
    omega: Real,
    k4: Real,
    k5: Real,
    push: Real,
    t_end: Real,
    window: Real,
) -> Option<(Real, Real)> {
    let (mut first, mut last): (Real, Real) = (0.0, 0.0);
    let finite = tilt_run(p, omega, (k4, k5), push, t_end, |t, tilt| {
        let tilt = tilt.abs();
        if t <= window {
            first = first.max(tilt);
        }
        if t >= t_end - window {
            last = last.max(tilt);
        }
        if tilt > 0.5 {
            last = Real::INFINITY;
            return false;
        }
        true
    });
    finite.then_some((first, last))
}

/// The drive voltage (V) of the steady motion (5.2) at wheel spin `omega`: no drive torque,
/// `c_u U = c_v i1 ω`.
pub fn steady_voltage(p: &GyroParams, omega: Real) -> Real {
    p.c_v * p.i1() * omega / p.c_u
}

/// The longitudinal system (5.9) of the nonlinear model, linearized numerically about the
/// steady motion at drive voltage `voltage` (the model's `U`): `X = (σ, v, σ̇)` and the input
/// `u = −U` in the paper's signs (module docs).
pub fn linearize_longitudinal(p: &GyroParams, voltage: Real) -> Linearization<3, 1> {
    let omega = p.steady_speed(voltage) / p.r;
    let full = linearize_full(p, &steady_state(omega, 0.0), &GyroInput { voltage, torque: 0.0 });
    // X = T s over the longitudinal part of the state (φ, α, φ̇, α̇): σ = φ + α, v = r φ̇,
    // σ̇ = φ̇ + α̇; Ẋ = T A T⁺ X, where T⁺ maps X back to (φ, α, φ̇, α̇) with φ = 0 (the
    // model does not depend on φ and α apart from σ).
    let rows = [[ix::PHI, ix::ALPHA], [ix::W_PHI, ix::W_PHI], [ix::W_PHI, ix::W_ALPHA]];
    let scale = [1.0, -p.r, 1.0];
    // A column of X: how the state moves when X_j moves by one.
    let col = |j: usize| -> SVector<Real, GYRO_STATE_DIM> {
        let mut d = SVector::<Real, GYRO_STATE_DIM>::zeros();
        match j {
            0 => d[ix::ALPHA] = 1.0,
            1 => {
                d[ix::W_PHI] = -1.0 / p.r;
                d[ix::W_ALPHA] = 1.0 / p.r;
            }
            _ => d[ix::W_ALPHA] = 1.0,
        }
        d
    };
    let row = |i: usize, v: &SVector<Real, GYRO_STATE_DIM>| -> Real {
        if i == 1 { scale[1] * v[rows[1][0]] } else { v[rows[i][0]] + v[rows[i][1]] }
    };
    let mut a = SMatrix::<Real, 3, 3>::zeros();
    let mut b = SMatrix::<Real, 3, 1>::zeros();
    for j in 0..3 {
        let image = full.a * col(j);
        for i in 0..3 {
            a[(i, j)] = row(i, &image);
        }
    }
    let bu = -full.b.column(0).into_owned();
    for i in 0..3 {
        b[(i, 0)] = row(i, &bu);
    }
    Linearization { a, b }
}

/// The corrected (5.5) from the coefficients at wheel spin `omega` (the digest §1.8 with the
/// reconstructed fourth row).
pub fn lateral_closed_form(p: &GyroParams, omega: Real) -> Linearization<5, 1> {
    let c = p.lateral(omega);
    let (h, a11, a22, a3) = (c.h, c.a11, c.a22, c.a3);
    #[rustfmt::skip]
    let a = SMatrix::<Real, 5, 5>::from_row_slice(&[
        0.0, 0.0, (h + c.g12) / a11, h / a11, 0.0,
        0.0, 0.0, 1.0, 0.0, 0.0,
        -c.g21 / a22, c.c2 / a22, 0.0, 0.0, 0.0,
        c.g21 / a22 - h / a3, -c.c2 / a22, 0.0, 0.0, 0.0,
        0.0, 0.0, 0.0, 1.0, 0.0,
    ]);
    let b = SMatrix::<Real, 5, 1>::from_column_slice(&[0.0, 0.0, -1.0 / a22, 1.0 / a22 + 1.0 / a3, 0.0]);
    Linearization { a, b }
}

/// (5.9) from the coefficients, with the pinion's weight (the digest's note on (5.7)).
pub fn longitudinal_closed_form(p: &GyroParams) -> Linearization<3, 1> {
    let c = p.longitudinal();
    let r = p.r;
    #[rustfmt::skip]
    let a = SMatrix::<Real, 3, 3>::from_row_slice(&[
        0.0, 0.0, 1.0,
        c.k1, -c.b1 / r, -c.b1,
        -c.k2, -c.b2 / r, -c.b2,
    ]);
    let s = p.c_u / (p.c_v * p.i1());
    let b = SMatrix::<Real, 3, 1>::from_column_slice(&[0.0, s * c.b1, s * c.b2]);
    Linearization { a, b }
}
