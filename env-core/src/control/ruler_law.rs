//! The paper's line-following law (4.8)–(4.9), with the digest's sign correction.

use crate::math::Real;
use crate::models::DriveInput;
use crate::tasks::GainEntry;

/// Proportional ruler law with yaw-rate damping, (4.8)–(4.9) corrected (digest erratum 29):
///
/// `U1 = U0 + k1 Δ − k2 φ̇`, `U2 = U0 − k1 Δ + k2 φ̇`
///
/// with motor 1 on the right wheel as in (2.25), `Δ` the ruler signal of (4.6) (positive when
/// the line is to the robot's left) and `φ̇` the yaw rate measured by the encoders (4.12). As
/// printed, with `−k1 Δ` on motor 1, the law steers away from the line.
///
/// The linearized closed loop (`L → 0`, digest §1.7) is
/// `J s³ + (m1 a V0 + k_Ω + 2 k2 g) s² + 2 k1 g h s + 2 k1 g V0` with `k_Ω = 2n²c²l²/(r²R)` and
/// `g = ncl/(rR)`: stable iff `h > J V0 / (m1 a V0 + k_Ω + 2 k2 g)`, whatever `k1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RulerLaw {
    /// `U0` (V): common voltage of both motors, which sets the cruising speed `V0 ≈ r U0/(nc)`.
    pub base_voltage: Real,
    /// `k1` (V/m): steering gain on the ruler signal.
    pub gain: Real,
    /// `k2` (V s/rad): damping gain on the measured yaw rate.
    pub damping: Real,
}

impl Default for RulerLaw {
    /// Gains that follow the shipped oval (1 m turn radius) at about 1 m/s with the default
    /// robot and ruler.
    fn default() -> Self {
        RulerLaw { base_voltage: 12.0, gain: 150.0, damping: 1.0 }
    }
}

impl RulerLaw {
    /// The voltages for ruler signal `delta` (m) and measured yaw rate `yaw_rate` (rad/s), not
    /// yet saturated.
    #[inline]
    pub fn voltages(&self, delta: Real, yaw_rate: Real) -> DriveInput {
        let steer = self.gain * delta - self.damping * yaw_rate;
        DriveInput { voltage_right: self.base_voltage + steer, voltage_left: self.base_voltage - steer }
    }
}

impl RulerLaw {
    /// The law's gains as a controller's gain entries (`base_voltage`, `gain`, `damping`: the
    /// `[baseline]` keys' names), defaults from `self`.
    pub fn gain_entries(&self) -> Vec<GainEntry> {
        vec![
            GainEntry {
                name: "base_voltage",
                unit: "V",
                default: self.base_voltage,
                low: Real::NEG_INFINITY,
                high: Real::INFINITY,
                search: (2.0, 22.0),
                doc: "U0 of (4.8)-(4.9): both motors' common voltage, which sets the cruising speed r U0/(n c)",
            },
            GainEntry {
                name: "gain",
                unit: "V/m",
                default: self.gain,
                low: 0.0,
                high: Real::INFINITY,
                search: (0.0, 600.0),
                doc: "k1 of (4.8)-(4.9): steering gain on the ruler signal",
            },
            GainEntry {
                name: "damping",
                unit: "V s/rad",
                default: self.damping,
                low: 0.0,
                high: Real::INFINITY,
                search: (0.0, 10.0),
                doc: "k2 of (4.8)-(4.9): damping gain on the yaw rate the encoders measure",
            },
        ]
    }

    /// The law of gains `g` in the order of [`RulerLaw::gain_entries`].
    pub fn from_gains(g: &[Real]) -> Self {
        RulerLaw { base_voltage: g[0], gain: g[1], damping: g[2] }
    }

    /// Writes the gains in the order of [`RulerLaw::gain_entries`].
    pub fn write_gains(&self, out: &mut [Real]) {
        out[..3].copy_from_slice(&[self.base_voltage, self.gain, self.damping]);
    }
}
