//! Physical parameters of the differential-drive robot with two DC motors (§2.2).

use crate::math::Real;

/// Physical parameters of the two-wheeled robot of §2.2, SI units throughout.
///
/// Symbols are the paper's (2.20)–(2.25); the defaults ([`DriveParams::proposed`]) are the small
/// lab robot proposed in the digest (§4.1), since the paper gives no numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveParams {
    /// `m1` (kg): platform mass (chassis, battery, electronics), without the drive wheels.
    pub platform_mass: Real,
    /// `J1` (kg m²): platform inertia about the vertical through its own centre of mass.
    pub platform_inertia: Real,
    /// `a` (m): signed `x1`-coordinate of the platform centre of mass; positive ahead of the
    /// drive axle. The paper's figure 2.1 robot, with the caster behind, has `a < 0`.
    pub com_offset: Real,
    /// `m_k` (kg): mass of one drive wheel together with its motor rotor and gear.
    pub wheel_mass: Real,
    /// `J_ky` (kg m²): inertia of one drive wheel about its axle.
    pub wheel_inertia_axle: Real,
    /// `J_kz` (kg m²): inertia of one drive wheel about the vertical through its centre.
    pub wheel_inertia_vertical: Real,
    /// `J_ry` (kg m²): motor rotor inertia about its own axis (reflected to the wheel as `n² J_ry`).
    pub rotor_inertia: Real,
    /// `l` (m): half the track, from the axle midpoint A to each wheel's contact point.
    pub half_track: Real,
    /// `r` (m): drive wheel radius.
    pub wheel_radius: Real,
    /// `n`: gear ratio, motor turns per wheel turn.
    pub gear_ratio: Real,
    /// `c` (N m/A = V s/rad): motor torque constant, equal to the back-EMF constant.
    pub motor_constant: Real,
    /// `R` (Ω): armature resistance of each motor.
    pub resistance: Real,
    /// `L` (H): armature inductance of each motor. Ignored when [`DriveParams::reduced`] is set.
    pub inductance: Real,
    /// Battery voltage (V): each motor voltage saturates at ± this value.
    pub battery_voltage: Real,
    /// Viscous friction at each wheel axle (N m s/rad): torque `−b φ̇` on each wheel. The paper
    /// has none (0); it adds the generalized forces `Q_V = −2bV/r²`, `Q_Ω = −2bl²Ω/r²`.
    pub viscous_friction: Real,
    /// Use the reduced model (2.27)–(2.28), the limit `L → 0`, in which the currents are
    /// algebraic functions of the voltages and speeds instead of states.
    pub reduced: bool,
}

impl Default for DriveParams {
    fn default() -> Self {
        Self::proposed()
    }
}

/// Number of physical parameters in [`DriveParams::to_array`].
pub const DRIVE_PARAM_DIM: usize = 15;

/// Names of the physical parameters in the order of [`DriveParams::to_array`].
pub const DRIVE_PARAM_NAMES: [&str; DRIVE_PARAM_DIM] = [
    "platform_mass",
    "platform_inertia",
    "com_offset",
    "wheel_mass",
    "wheel_inertia_axle",
    "wheel_inertia_vertical",
    "rotor_inertia",
    "half_track",
    "wheel_radius",
    "gear_ratio",
    "motor_constant",
    "resistance",
    "inductance",
    "battery_voltage",
    "viscous_friction",
];

impl DriveParams {
    /// The physical parameters in the order of [`DRIVE_PARAM_NAMES`] (without the model
    /// choice).
    pub fn to_array(&self) -> [Real; DRIVE_PARAM_DIM] {
        [
            self.platform_mass,
            self.platform_inertia,
            self.com_offset,
            self.wheel_mass,
            self.wheel_inertia_axle,
            self.wheel_inertia_vertical,
            self.rotor_inertia,
            self.half_track,
            self.wheel_radius,
            self.gear_ratio,
            self.motor_constant,
            self.resistance,
            self.inductance,
            self.battery_voltage,
            self.viscous_friction,
        ]
    }

    /// Parameters from an array in the order of [`DRIVE_PARAM_NAMES`].
    pub fn from_array(v: [Real; DRIVE_PARAM_DIM], reduced: bool) -> Self {
        DriveParams {
            platform_mass: v[0],
            platform_inertia: v[1],
            com_offset: v[2],
            wheel_mass: v[3],
            wheel_inertia_axle: v[4],
            wheel_inertia_vertical: v[5],
            rotor_inertia: v[6],
            half_track: v[7],
            wheel_radius: v[8],
            gear_ratio: v[9],
            motor_constant: v[10],
            resistance: v[11],
            inductance: v[12],
            battery_voltage: v[13],
            viscous_friction: v[14],
            reduced,
        }
    }

    /// The small lab robot proposed in the digest, §4.1: 7 kg platform, centre of mass 8 cm
    /// behind the axle, 150 mm wheels on a 34 cm track, 24 V motors with a 19:1 gearbox.
    pub fn proposed() -> Self {
        let wheel_only_mass = 0.3;
        let r = 0.075;
        DriveParams {
            platform_mass: 7.0,
            platform_inertia: 0.1372, // m1 ρ1² with ρ1 = 0.14 m
            com_offset: -0.08,
            wheel_mass: 0.4,
            wheel_inertia_axle: 0.5 * wheel_only_mass * r * r,
            wheel_inertia_vertical: 0.25 * wheel_only_mass * r * r,
            rotor_inertia: 1.2e-6,
            half_track: 0.17,
            wheel_radius: r,
            gear_ratio: 19.0,
            motor_constant: 0.045,
            resistance: 1.9,
            inductance: 0.6e-3,
            battery_voltage: 24.0,
            viscous_friction: 0.0,
            reduced: false,
        }
    }

    /// The digest's variant B (§4.1): gear ratio 12 and the centre of mass 25 cm behind the
    /// axle, so that straight motion loses stability (α = −ν) at `U_σ ≈ 13 V`.
    pub fn variant_b() -> Self {
        DriveParams { gear_ratio: 12.0, com_offset: -0.25, ..Self::proposed() }
    }

    /// `J_y = J_ky + n² J_ry` (kg m²): reduced axle inertia of one wheel with its rotor.
    pub fn axle_inertia(&self) -> Real {
        self.wheel_inertia_axle + self.gear_ratio * self.gear_ratio * self.rotor_inertia
    }

    /// `m = m1 + 2 m_k + 2 J_y / r²` (kg), the reduced mass of (2.25).
    pub fn mass(&self) -> Real {
        let r = self.wheel_radius;
        self.platform_mass + 2.0 * self.wheel_mass + 2.0 * self.axle_inertia() / (r * r)
    }

    /// `J = J1 + 2 J_kz + (m − m1) l² + m1 a²` (kg m²), the reduced yaw inertia of (2.25).
    pub fn inertia(&self) -> Real {
        let l = self.half_track;
        let a = self.com_offset;
        self.platform_inertia
            + 2.0 * self.wheel_inertia_vertical
            + (self.mass() - self.platform_mass) * l * l
            + self.platform_mass * a * a
    }

    /// `nc/r` (N/A): the force on the robot per ampere of `i_σ`, and the back-EMF per m/s.
    pub fn force_constant(&self) -> Real {
        self.gear_ratio * self.motor_constant / self.wheel_radius
    }

    /// `T_h = r² m R / (2 n² c²)` (s), the time scale of (2.34): the mechanical time constant
    /// of straight motion.
    pub fn time_scale(&self) -> Real {
        let k = self.force_constant();
        self.mass() * self.resistance / (2.0 * k * k)
    }

    /// `L_h = J / (a m1)` (m), the length scale of (2.34); it carries the sign of `a`.
    pub fn length_scale(&self) -> Real {
        self.inertia() / (self.com_offset * self.platform_mass)
    }

    /// `Ψ_h = √(J m) / (a m1)` (rad), the angle scale of (2.34); it carries the sign of `a`.
    pub fn angle_scale(&self) -> Real {
        (self.inertia() * self.mass()).sqrt() / (self.com_offset * self.platform_mass)
    }

    /// `τ = L / (R T_h)`, the dimensionless electrical time constant of (2.34)–(2.35)
    /// (0 for the reduced model).
    pub fn tau(&self) -> Real {
        if self.reduced { 0.0 } else { self.inductance / (self.resistance * self.time_scale()) }
    }

    /// `ν = m l² / J` of (2.34)–(2.35).
    pub fn nu(&self) -> Real {
        self.mass() * self.half_track * self.half_track / self.inertia()
    }

    /// The dimensionless sum voltage of (2.34) per volt of `U_σ = U1 + U2`, i.e.
    /// `u_σ / U_σ = a m m1 r³ R / (4 J n³ c³)`; with constant voltages, `α = u_σ`.
    pub fn alpha_per_volt(&self) -> Real {
        let (r, n, c) = (self.wheel_radius, self.gear_ratio, self.motor_constant);
        self.com_offset * self.mass() * self.platform_mass * r.powi(3) * self.resistance
            / (4.0 * self.inertia() * (n * c).powi(3))
    }

    /// Steady straight speed (m/s) for equal voltages `U1 = U2 = u` without friction, (2.36):
    /// `V = r U / (n c)`.
    pub fn straight_speed(&self, u: Real) -> Real {
        let k = self.force_constant();
        let b = self.viscous_friction;
        let r = self.wheel_radius;
        // With friction the steady state balances k i_σ = 2bV/r² and R i_σ = 2U − 2kV.
        u * k / (k * k + b * self.resistance / (r * r))
    }

    /// The electrical time constant `L/R` (s) (0 for the reduced model).
    pub fn electrical_time_constant(&self) -> Real {
        if self.reduced { 0.0 } else { self.inductance / self.resistance }
    }

    /// The straight-line critical speed `V* = 2 n² c² l² / (|a| m1 r² R)` (m/s) above which
    /// straight motion with the centre of mass behind the axle is unstable (digest §4.1);
    /// infinite when `a ≥ 0`.
    pub fn critical_speed(&self) -> Real {
        if self.com_offset >= 0.0 {
            return Real::INFINITY;
        }
        let k = self.force_constant();
        let l = self.half_track;
        2.0 * k * k * l * l / (-self.com_offset * self.platform_mass * self.resistance)
    }

    /// Checks that the parameters describe a physical robot, naming the first that does not.
    pub fn validate(&self) -> Result<(), String> {
        let positive = [
            ("platform_mass", self.platform_mass),
            ("half_track", self.half_track),
            ("wheel_radius", self.wheel_radius),
            ("gear_ratio", self.gear_ratio),
            ("motor_constant", self.motor_constant),
            ("resistance", self.resistance),
            ("battery_voltage", self.battery_voltage),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be a finite number > 0, got {v}"));
            }
        }
        let non_negative = [
            ("platform_inertia", self.platform_inertia),
            ("wheel_mass", self.wheel_mass),
            ("wheel_inertia_axle", self.wheel_inertia_axle),
            ("wheel_inertia_vertical", self.wheel_inertia_vertical),
            ("rotor_inertia", self.rotor_inertia),
            ("viscous_friction", self.viscous_friction),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be a finite number >= 0, got {v}"));
            }
        }
        if !self.com_offset.is_finite() {
            return Err(format!("com_offset must be finite, got {}", self.com_offset));
        }
        if !(self.reduced || self.inductance.is_finite() && self.inductance > 0.0) {
            return Err(format!(
                "inductance must be a finite number > 0 for the full model (use the reduced model for L = 0), got {}",
                self.inductance
            ));
        }
        if !(self.inertia() > 0.0) {
            return Err("the reduced yaw inertia J of (2.25) must be > 0".into());
        }
        Ok(())
    }
}
