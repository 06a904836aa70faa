//! The electromechanical model of the two-wheeled robot, (2.19) and (2.25)–(2.28), written once
//! as the derivative of its state.

use super::DriveParams;
use crate::math::{Real, clip};

/// Number of entries of [`DriveState`] as an array.
pub const DRIVE_STATE_DIM: usize = 9;

/// State of the two-wheeled robot, SI units. Field order is the array order of
/// [`DriveState::to_array`].
///
/// Laid out as the array (`repr(C)`, nine reals), so that lane code can read and write the
/// first eight entries of a state as one row.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C)]
pub struct DriveState {
    /// `x` (m): position of the axle midpoint A along `Ox`.
    pub x: Real,
    /// `y` (m): position of A along `Oy`.
    pub y: Real,
    /// `ψ` (rad): heading, counter-clockwise from `Ox`, not wrapped.
    pub heading: Real,
    /// `φ3` (rad): rotation angle of the right wheel (driven by motor 1), from (2.19).
    pub wheel_angle_right: Real,
    /// `φ4` (rad): rotation angle of the left wheel (driven by motor 2), from (2.19).
    pub wheel_angle_left: Real,
    /// `V` (m/s): forward speed of A, `V = ẋ cos ψ + ẏ sin ψ`.
    pub speed: Real,
    /// `Ω` (rad/s): yaw rate, `Ω = ψ̇`.
    pub yaw_rate: Real,
    /// `i1` (A): current of motor 1, on the right wheel.
    pub current_right: Real,
    /// `i2` (A): current of motor 2, on the left wheel.
    pub current_left: Real,
}

/// Names of the [`DriveState`] entries in array order, as reported by `state()` read-outs.
pub const DRIVE_STATE_NAMES: [&str; DRIVE_STATE_DIM] = [
    "x",
    "y",
    "heading",
    "wheel_angle_right",
    "wheel_angle_left",
    "speed",
    "yaw_rate",
    "current_right",
    "current_left",
];

// Nine reals, no padding: the layout of `[Real; DRIVE_STATE_DIM]`.
const _: () = assert!(
    std::mem::size_of::<DriveState>() == DRIVE_STATE_DIM * std::mem::size_of::<Real>()
        && std::mem::align_of::<DriveState>() == std::mem::align_of::<Real>()
);

impl DriveState {
    /// The first eight entries (`x` … `current_right`, array order) as one row.
    #[inline(always)]
    pub(crate) fn head(&self) -> &[Real; 8] {
        // SAFETY: `repr(C)` with nine `Real` fields and no padding (asserted above) has the
        // layout of `[Real; 9]`, whose first eight entries are a `[Real; 8]`.
        unsafe { &*(self as *const DriveState).cast::<[Real; 8]>() }
    }

    /// [`head`](DriveState::head), mutably.
    #[inline(always)]
    pub(crate) fn head_mut(&mut self) -> &mut [Real; 8] {
        // SAFETY: as in `head`; the borrow of `self` is exclusive.
        unsafe { &mut *(self as *mut DriveState).cast::<[Real; 8]>() }
    }
    /// The state as an array in the order of [`DRIVE_STATE_NAMES`].
    pub fn to_array(&self) -> [Real; DRIVE_STATE_DIM] {
        [
            self.x,
            self.y,
            self.heading,
            self.wheel_angle_right,
            self.wheel_angle_left,
            self.speed,
            self.yaw_rate,
            self.current_right,
            self.current_left,
        ]
    }

    /// The state from an array in the order of [`DRIVE_STATE_NAMES`].
    pub fn from_array(a: [Real; DRIVE_STATE_DIM]) -> Self {
        DriveState {
            x: a[0],
            y: a[1],
            heading: a[2],
            wheel_angle_right: a[3],
            wheel_angle_left: a[4],
            speed: a[5],
            yaw_rate: a[6],
            current_right: a[7],
            current_left: a[8],
        }
    }
}

/// The two armature voltages (V). Motor 1 drives the right wheel, motor 2 the left.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DriveInput {
    /// `U1` (V), motor 1, right wheel.
    pub voltage_right: Real,
    /// `U2` (V), motor 2, left wheel.
    pub voltage_left: Real,
}

impl DriveInput {
    /// Both voltages clipped to ± the battery voltage: the drive's input saturation.
    #[inline]
    pub fn saturated(self, battery_voltage: Real) -> Self {
        DriveInput {
            voltage_right: clip(self.voltage_right, -battery_voltage, battery_voltage),
            voltage_left: clip(self.voltage_left, -battery_voltage, battery_voltage),
        }
    }
}

/// The currents of the reduced model (2.27): `i_{1,2} = U_{1,2}/R − nc/(rR) (V ± lΩ)`.
#[inline]
pub fn reduced_currents(p: &DriveParams, speed: Real, yaw_rate: Real, u: DriveInput) -> (Real, Real) {
    let k = p.force_constant();
    let l = p.half_track;
    (
        (u.voltage_right - k * (speed + l * yaw_rate)) / p.resistance,
        (u.voltage_left - k * (speed - l * yaw_rate)) / p.resistance,
    )
}

/// The time derivative of the state: kinematics (2.19)/(2.26) and dynamics (2.25), or (2.28)
/// for the reduced model, plus the optional axle friction of [`DriveParams::viscous_friction`].
///
/// The input is saturated at ± the battery voltage. For the reduced model the current entries
/// of the derivative are zero: the currents are algebraic (2.27) and set by
/// [`consistent_currents`]. This is the single source of truth the integrator, the
/// linearization and the reference integrations are checked against.
pub fn derivative(p: &DriveParams, s: &DriveState, u: DriveInput) -> DriveState {
    let u = u.saturated(p.battery_voltage);
    let (m, j) = (p.mass(), p.inertia());
    let (r, l, a, m1) = (p.wheel_radius, p.half_track, p.com_offset, p.platform_mass);
    let k = p.force_constant();
    let (v, om) = (s.speed, s.yaw_rate);
    let (i1, i2) = if p.reduced { reduced_currents(p, v, om, u) } else { (s.current_right, s.current_left) };
    let friction = 2.0 * p.viscous_friction / (r * r);
    let (sin, cos) = s.heading.sin_cos();
    let (di1, di2) = if p.reduced {
        (0.0, 0.0)
    } else {
        (
            (u.voltage_right - p.resistance * i1 - k * (v + l * om)) / p.inductance,
            (u.voltage_left - p.resistance * i2 - k * (v - l * om)) / p.inductance,
        )
    };
    DriveState {
        x: v * cos,
        y: v * sin,
        heading: om,
        wheel_angle_right: (v + l * om) / r,
        wheel_angle_left: (v - l * om) / r,
        speed: (m1 * a * om * om + k * (i1 + i2) - friction * v) / m,
        yaw_rate: (-m1 * a * v * om + k * l * (i1 - i2) - friction * l * l * om) / j,
        current_right: di1,
        current_left: di2,
    }
}

/// Sets the currents of a reduced-model state to their algebraic values (2.27) for input `u`;
/// leaves a full-model state unchanged.
pub fn consistent_currents(p: &DriveParams, s: &mut DriveState, u: DriveInput) {
    if p.reduced {
        let (i1, i2) = reduced_currents(p, s.speed, s.yaw_rate, u.saturated(p.battery_voltage));
        s.current_right = i1;
        s.current_left = i2;
    }
}
