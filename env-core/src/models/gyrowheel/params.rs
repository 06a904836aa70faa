//! Physical parameters of the gyrowheel (§5), the paper's coefficients of its linearizations
//! (5.3)–(5.5) and (5.7)–(5.9) computed from them, and the bodies' values the nonlinear model
//! uses.

use crate::math::Real;

/// Standard gravity (m/s²).
pub const GRAVITY: Real = 9.81;

/// Physical parameters of the single-wheel robot with a gyroscopic stabilizer (§5), SI units.
///
/// Symbols are the paper's ((5.3), (5.7), (5.10)); the defaults ([`GyroParams::proposed`]) are
/// the robot proposed in the digest (§4.2), since the paper gives no numbers. The housing and
/// the rotor sit on the wheel's axle, so their mass is part of `m1`; the pinion of the drive is
/// a body of its own (mass `m3` at `r2 + r3` below the wheel centre, on the platform).
#[allow(non_snake_case)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GyroParams {
    /// `r` (m): wheel radius.
    pub r: Real,
    /// `m1` (kg): mass at the wheel centre: the wheel, the housing and the rotor (without the
    /// pinion, `m3`).
    pub m1: Real,
    /// `A1` (kg m²): the wheel's inertia about a diameter.
    pub A1: Real,
    /// `C1` (kg m²): the wheel's inertia about its axle.
    pub C1: Real,
    /// `m2` (kg): platform mass.
    pub m2: Real,
    /// `a` (m): distance from the wheel centre down to the platform's centre of mass.
    pub a: Real,
    /// `A2` (kg m²): platform inertia about the direction of travel (hanging platform).
    pub A2: Real,
    /// `B2` (kg m²): platform inertia about the vertical.
    pub B2: Real,
    /// `C2` (kg m²): platform inertia about the axle.
    pub C2: Real,
    /// `A3` (kg m²): housing inertia about its precession axis (and the third axis).
    pub A3: Real,
    /// `C3` (kg m²): housing inertia about the rotor's spin axis.
    pub C3: Real,
    /// `A4` (kg m²): rotor inertia about a diameter.
    pub A4: Real,
    /// `C4` (kg m²): rotor inertia about its spin axis.
    pub C4: Real,
    /// Rotor spin Ω (rad/s), absolute, about its axis: `H = C4 Ω`. The rotor turns freely on
    /// its axis, so Ω is a first integral (Euler's third equation).
    pub rotor_speed: Real,
    /// `m3` (kg): pinion mass.
    pub m3: Real,
    /// `I_p` (kg m²): pinion inertia about its axis (the `C3` of (5.7)).
    pub Ip: Real,
    /// `r2` (m): radius of the gear on the wheel (the platform's bearing).
    pub r2: Real,
    /// `r3` (m): pinion radius; the gear ratio is `i1 = r2/r3`.
    pub r3: Real,
    /// `c_u` (N m/V): drive motor torque per volt, `c/R`.
    pub c_u: Real,
    /// `c_v` (N m s/rad): drive motor back-EMF damping, `c²/R`.
    pub c_v: Real,
    /// Battery voltage (V): the drive voltage saturates at ± this.
    pub battery_voltage: Real,
    /// Precession motor torque limit (N m): `u` saturates at ± this.
    pub max_torque: Real,
    /// Viscous friction of the precession bearing (N m s/rad): torque `−b β̇` on the housing.
    pub precession_friction: Real,
    /// `g` (m/s²).
    pub g: Real,
}

impl Default for GyroParams {
    fn default() -> Self {
        Self::proposed()
    }
}

/// The bodies' values of the derived equations (`generated.rs`), named as there.
#[allow(non_snake_case)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bodies {
    /// Wheel radius.
    pub r: Real,
    /// Platform centre of mass below the wheel centre.
    pub a: Real,
    /// Pinion axle below the wheel centre, `r2 + r3`.
    pub d3: Real,
    /// Mass at the wheel centre.
    pub m1: Real,
    /// Platform mass.
    pub m2: Real,
    /// Pinion mass.
    pub m3: Real,
    /// Wheel, diameter.
    pub A1: Real,
    /// Wheel, axle.
    pub C1: Real,
    /// Platform, travel direction.
    pub A2: Real,
    /// Platform, vertical.
    pub B2: Real,
    /// Platform, axle.
    pub C2: Real,
    /// Housing, transverse.
    pub A3: Real,
    /// Housing, spin axis.
    pub C3: Real,
    /// Rotor, transverse.
    pub A4: Real,
    /// Pinion, axis.
    pub Ip: Real,
    /// Gear ratio `r2/r3`.
    pub i1: Real,
    /// Rotor angular momentum `C4 Ω`.
    pub H: Real,
    /// Gravity.
    pub g: Real,
}

impl Bodies {
    /// The values in the order of the generated lane functions' `p` (the derivation script's
    /// `PARAMS`).
    pub fn lanes(&self) -> [Real; 18] {
        [
            self.r, self.a, self.d3, self.m1, self.m2, self.m3, self.A1, self.C1, self.A2, self.B2, self.C2, self.A3,
            self.C3, self.A4, self.Ip, self.i1, self.H, self.g,
        ]
    }
}

/// The coefficients of the lateral equations (5.3) at wheel spin ω, from the parameters.
///
/// The paper's formulas, with the pinion's terms added (`m3` at depth `d3 = r2 + r3`, spinning
/// at `−i1 ω` relative to the hanging platform); with `m3 = I_p = 0` they are exactly the
/// paper's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LateralCoefficients {
    /// `a11 = A1 + B2 + A3 + A4` (kg m²).
    pub a11: Real,
    /// `a22 = A1 + A2 + m1 r² + m2 (r − a)² + m3 (r − d3)²` (kg m²).
    pub a22: Real,
    /// `a3 = A3 + A4` (kg m²).
    pub a3: Real,
    /// `g12 = (C1 − i1 I_p) ω` (N m s).
    pub g12: Real,
    /// `g21 = g12 + (m1 r² + m2 r (r − a) + m3 r (r − d3)) ω` (N m s).
    pub g21: Real,
    /// `c2 = g (m1 r + m2 (r − a) + m3 (r − d3))` (N m).
    pub c2: Real,
    /// `H` (N m s).
    pub h: Real,
}

/// The coefficients of the longitudinal equations (5.7) and their linearization (5.9).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LongitudinalCoefficients {
    /// `a11 = m1 + m2 + m3 + C1/r² + I_p i1²/r²` (kg).
    pub a11: Real,
    /// `a12 = I_p i1 (i1 + 1)/r` (kg m).
    pub a12: Real,
    /// `a_c12 = m2 a + m3 (r2 + r3)` (kg m).
    pub ac12: Real,
    /// `a22 = m2 a² + m3 (r2 + r3)² + C2 + C3 + I_p (1 + i1)²` (kg m²): the housing turns with
    /// the platform about the axle, so its `C3` adds to the platform's `C2`; the rotor's axial
    /// rate is a first integral and adds nothing.
    pub a22: Real,
    /// `b1` of (5.9).
    pub b1: Real,
    /// `b2` of (5.9).
    pub b2: Real,
    /// `k1` of (5.9), with the pinion's weight: `a_c12 g ā12/Δ` (the digest's note on (5.7)).
    pub k1: Real,
    /// `k2` of (5.9), with the pinion's weight: `a_c12 g a11/Δ`.
    pub k2: Real,
    /// `Δ = a11 a22 − ā12²`.
    pub delta: Real,
    /// `ā12 = a12 + a_c12`.
    pub a12_bar: Real,
}

impl GyroParams {
    /// The robot proposed in the digest (§4.2): a 0.5 m wheel, a 4 kg platform 12 cm below the
    /// centre, a 3 kg rotor at 6000 rpm (H = 9.42 N m s), a 4:1 drive.
    pub fn proposed() -> Self {
        GyroParams {
            r: 0.25,
            m1: 9.85,
            A1: 0.18,
            C1: 0.35,
            m2: 4.0,
            a: 0.12,
            A2: 0.05,
            B2: 0.05,
            C2: 0.05,
            A3: 0.010,
            C3: 0.012,
            A4: 0.0075,
            C4: 0.015,
            rotor_speed: 6000.0 * std::f64::consts::TAU / 60.0,
            m3: 0.15,
            Ip: 2e-5,
            r2: 0.06,
            r3: 0.015,
            c_u: 0.05,
            c_v: 0.0025,
            battery_voltage: 24.0,
            max_torque: 20.0,
            precession_friction: 0.0,
            g: GRAVITY,
        }
    }

    /// The rotor's angular momentum `H = C4 Ω` (N m s).
    pub fn h(&self) -> Real {
        self.C4 * self.rotor_speed
    }

    /// The gear ratio `i1 = r2/r3`.
    pub fn i1(&self) -> Real {
        self.r2 / self.r3
    }

    /// The values the derived equations use.
    pub fn bodies(&self) -> Bodies {
        Bodies {
            r: self.r,
            a: self.a,
            d3: self.r2 + self.r3,
            m1: self.m1,
            m2: self.m2,
            m3: self.m3,
            A1: self.A1,
            C1: self.C1,
            A2: self.A2,
            B2: self.B2,
            C2: self.C2,
            A3: self.A3,
            C3: self.C3,
            A4: self.A4,
            Ip: self.Ip,
            i1: self.i1(),
            H: self.h(),
            g: self.g,
        }
    }

    /// The coefficients of (5.3) at wheel spin `omega` (rad/s, positive rolling forward).
    pub fn lateral(&self, omega: Real) -> LateralCoefficients {
        let (r, d3) = (self.r, self.r2 + self.r3);
        let g12 = (self.C1 - self.i1() * self.Ip) * omega;
        LateralCoefficients {
            a11: self.A1 + self.B2 + self.A3 + self.A4,
            a22: self.A1 + self.A2 + self.m1 * r * r + self.m2 * (r - self.a).powi(2) + self.m3 * (r - d3).powi(2),
            a3: self.A3 + self.A4,
            g12,
            g21: g12 + (self.m1 * r * r + self.m2 * r * (r - self.a) + self.m3 * r * (r - d3)) * omega,
            c2: self.g * (self.m1 * r + self.m2 * (r - self.a) + self.m3 * (r - d3)),
            h: self.h(),
        }
    }

    /// The coefficients of (5.7) and (5.9).
    pub fn longitudinal(&self) -> LongitudinalCoefficients {
        let (r, i1, d3) = (self.r, self.i1(), self.r2 + self.r3);
        let a11 = self.m1 + self.m2 + self.m3 + self.C1 / (r * r) + self.Ip * i1 * i1 / (r * r);
        let a12 = self.Ip * i1 * (i1 + 1.0) / r;
        let ac12 = self.m2 * self.a + self.m3 * d3;
        let a22 = self.m2 * self.a * self.a + self.m3 * d3 * d3 + self.C2 + self.C3 + self.Ip * (1.0 + i1).powi(2);
        let a12_bar = a12 + ac12;
        let delta = a11 * a22 - a12_bar * a12_bar;
        let cv = self.c_v * i1 * i1;
        LongitudinalCoefficients {
            a11,
            a12,
            ac12,
            a22,
            b1: cv * (a22 - a12_bar * r) / (delta * r),
            b2: cv * (a11 * r - a12_bar) / (delta * r),
            k1: ac12 * self.g * a12_bar / delta,
            k2: ac12 * self.g * a11 / delta,
            delta,
            a12_bar,
        }
    }

    /// The corrected steady speed (5.8) at drive voltage `u` (V): `ẋ = c_u r u/(c_v i1)`.
    pub fn steady_speed(&self, u: Real) -> Real {
        self.c_u * self.r * u / (self.c_v * self.i1())
    }
}

impl LateralCoefficients {
    /// `(H + g12)(H + g21) − a11 c2`: positive is the first condition of (5.6).
    pub fn gyro_margin(&self) -> Real {
        (self.h + self.g12) * (self.h + self.g21) - self.a11 * self.c2
    }

    /// The corrected lower bound of (5.6) on `k5` for `u = −(k4 β̇ + k5 β)`:
    /// `c2 H²/((H + g12)(H + g21) − a11 c2)` (the printed bound lacks `− a11 c2`).
    pub fn k5_bound(&self) -> Real {
        self.c2 * self.h * self.h / self.gyro_margin()
    }

    /// The bound as printed in (5.6), `c2 H²/((H + g12)(H + g21))` (too small).
    pub fn k5_bound_printed(&self) -> Real {
        self.c2 * self.h * self.h / ((self.h + self.g12) * (self.h + self.g21))
    }
}
