//! The gyrowheel of §5: a wheel rolling without slipping on a horizontal plane, a platform
//! hanging in it (driven against the wheel by the drive motor), a gyroscope housing on the
//! platform precessing about a horizontal axis under the torque of the precession motor, and a
//! rotor spinning in the housing. The paper's 10th-order nonlinear Chaplygin system, of which
//! it prints only the linearizations (5.3)–(5.5) and (5.7)–(5.9).
//!
//! ## The equations
//! Derived by Kane's method in `env-core/derive/gyrowheel.py` (sympy.physics.mechanics, the
//! rolling constraint in the velocities; read its docstring for the frames and bodies) and
//! generated into `generated.rs`: `M(λ, σ, β) u̇ = F(λ, σ, β, u) + Q` with the generalized speeds
//! `u = (ψ̇, λ̇, φ̇, α̇, β̇)`, and the contact point moving with `ẋ = r φ̇ cos ψ`, `ẏ = r φ̇ sin ψ`.
//! [`derivative`] is the whole state's derivative: the motors' generalized forces `Q`, the mass
//! matrix solved by an LDLᵀ factorization (it is symmetric positive definite).
//!
//! State ([`GYRO_STATE_NAMES`]): `x, y` (the contact point), `ψ` heading, `λ` tilt (the
//! paper's θ − π/2, positive leaning left), `φ` wheel angle, `α` platform angle relative to the
//! wheel, `β` precession angle, then the five rates. The platform's swing from hanging is
//! `σ = φ + α` (the paper's σ of (5.7)).
//!
//! ## Motors
//! * Drive (5.7): the motor on the platform turns the pinion, which meshes with the gear on the
//!   wheel; its shaft turns at `i1 α̇` relative to the platform and its torque is
//!   `c_u U − c_v ω_d1`, `ω_d1 = −i1 α̇` (a positive voltage turns the wheel forward relative to
//!   the platform), so the generalized force on α is `Q_α = −i1 (c_u U + c_v i1 α̇)`, with the
//!   voltage `U` saturated at ± `battery_voltage`. In steady rolling `Q_α = 0`: the corrected
//!   (5.8), `r φ̇ = c_u r U/(c_v i1)`.
//! * Precession: the torque `u` about the housing's axis, saturated at ± `max_torque`, minus the
//!   bearing friction: `Q_β = u − b β̇`.
//! * The rotor spins freely at the constant absolute rate Ω, `H = C4 Ω` (see [`GyroParams`]).
//!
//! ## The paper's sign conventions
//! The paper's lateral variables of (5.5) are `(ψ̇, θ, θ̇, β̇, β)` with this model's ψ, tilt λ
//! as θ and β, wheel spin `ω = φ̇`, and the paper's `u` the precession torque: the numerical
//! linearization at (5.2) equals the corrected (5.5) entry by entry (tests/integration/
//! paper_gyrowheel.rs).

#[rustfmt::skip]
mod generated;
mod lanes;
mod params;
mod stepper;

pub use generated::{energy, forward_speed};
pub use lanes::{GROUP, GroupRobot, step_group};
pub use params::{Bodies, GRAVITY, GyroParams, LateralCoefficients, LongitudinalCoefficients};
pub use stepper::{GyroIntegrator, GyroStepper};

use crate::math::Real;

/// Length of the gyrowheel's state.
pub const GYRO_STATE_DIM: usize = 12;

/// Names of the state's entries, in order.
pub const GYRO_STATE_NAMES: [&str; GYRO_STATE_DIM] = [
    "x",
    "y",
    "heading",
    "tilt",
    "wheel_angle",
    "platform_angle",
    "precession_angle",
    "heading_rate",
    "tilt_rate",
    "wheel_rate",
    "platform_rate",
    "precession_rate",
];

/// Index of each state entry.
pub mod ix {
    /// Contact point x (m).
    pub const X: usize = 0;
    /// Contact point y (m).
    pub const Y: usize = 1;
    /// Heading ψ (rad).
    pub const PSI: usize = 2;
    /// Tilt λ (rad), positive leaning left.
    pub const LAM: usize = 3;
    /// Wheel angle φ (rad).
    pub const PHI: usize = 4;
    /// Platform angle α relative to the wheel (rad).
    pub const ALPHA: usize = 5;
    /// Precession angle β (rad).
    pub const BETA: usize = 6;
    /// First rate: ψ̇; the rates follow in the order of the angles.
    pub const RATES: usize = 7;
    /// ψ̇ (rad/s).
    pub const W_PSI: usize = 7;
    /// λ̇ (rad/s).
    pub const W_LAM: usize = 8;
    /// φ̇ (rad/s).
    pub const W_PHI: usize = 9;
    /// α̇ (rad/s).
    pub const W_ALPHA: usize = 10;
    /// β̇ (rad/s).
    pub const W_BETA: usize = 11;
}

/// The gyrowheel's state (see the module docs for the entries).
pub type GyroState = [Real; GYRO_STATE_DIM];

/// The motors' inputs over a step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GyroInput {
    /// Drive motor voltage `U` (V), saturated at ± `battery_voltage`.
    pub voltage: Real,
    /// Precession torque `u` (N m), saturated at ± `max_torque`.
    pub torque: Real,
}

/// Sines and cosines of the angles the equations depend on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trig {
    /// sin λ.
    pub s_lam: Real,
    /// cos λ.
    pub c_lam: Real,
    /// sin σ, σ = φ + α.
    pub s_sigma: Real,
    /// cos σ.
    pub c_sigma: Real,
    /// sin β.
    pub s_beta: Real,
    /// cos β.
    pub c_beta: Real,
}

impl Trig {
    /// In the order of the generated lane functions' `k`.
    pub fn lanes(&self) -> [Real; 6] {
        [self.s_lam, self.c_lam, self.s_sigma, self.c_sigma, self.s_beta, self.c_beta]
    }

    /// Of the state `s` (the same polynomial sines and cosines as the derivative's).
    #[inline]
    pub fn of(s: &GyroState) -> Trig {
        let (s_lam, c_lam) = crate::math::sin_cos_lanes::<Real>(s[ix::LAM]);
        let (s_sigma, c_sigma) = crate::math::sin_cos_lanes::<Real>(s[ix::PHI] + s[ix::ALPHA]);
        let (s_beta, c_beta) = crate::math::sin_cos_lanes::<Real>(s[ix::BETA]);
        Trig { s_lam, c_lam, s_sigma, c_sigma, s_beta, c_beta }
    }
}

/// The generalized speeds of a state.
#[inline]
pub fn speeds(s: &GyroState) -> [Real; 5] {
    [s[7], s[8], s[9], s[10], s[11]]
}

/// The mass matrix `M(λ, σ, β)` of `M u̇ = F + Q` (symmetric, positive definite).
pub fn mass_matrix(p: &Bodies, k: &Trig) -> [[Real; 5]; 5] {
    generated::mass_matrix_lanes::<Real>(&p.lanes(), &k.lanes())
}

/// The forcing `F(λ, σ, β, u)` of `M u̇ = F + Q`: gravity, the gyroscopic and velocity terms.
pub fn forcing(p: &Bodies, k: &Trig, w: &[Real; 5]) -> [Real; 5] {
    generated::forcing_lanes::<Real>(&p.lanes(), &k.lanes(), w)
}

/// The derivative of the state under `input`: the gyrowheel's equations of motion, written
/// once (the integrators, the linearizations and the tests all use this; the SIMD kernel is
/// the same code on lanes, see `lanes.rs`). `bodies` must be `p.bodies()`.
#[inline]
pub fn derivative(p: &GyroParams, bodies: &Bodies, s: &GyroState, input: &GyroInput) -> GyroState {
    let model = lanes::LaneModel {
        bodies: bodies.lanes(),
        motors: [p.c_u, p.c_v, p.battery_voltage, p.max_torque, p.precession_friction],
    };
    lanes::derivative::<Real>(&model, s, &[input.voltage, input.torque])
}

/// The energy of a state (J): kinetic plus potential (see [`energy`]).
pub fn total_energy(bodies: &Bodies, s: &GyroState) -> Real {
    energy(bodies, &Trig::of(s), &speeds(s))
}

/// The steady motion (5.2) at wheel spin `omega` (rad/s): rolling straight along `heading`
/// from `(x, y)`, upright, the platform hanging (α̇ = −ω), the housing at β = 0.
pub fn steady_state(omega: Real, heading: Real) -> GyroState {
    let mut s = [0.0; GYRO_STATE_DIM];
    s[ix::PSI] = heading;
    s[ix::W_PHI] = omega;
    s[ix::W_ALPHA] = -omega;
    s
}
