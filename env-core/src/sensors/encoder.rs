//! Incremental wheel encoders: pulse counts and the measured wheel speeds of (4.2).

use crate::math::{Real, clip, fast_floor};

/// Pulse angle and imperfections of the two wheel encoders.
///
/// Each encoder counts whole pulses of its wheel's rotation angle, `n = ⌊φ / Δφ⌋`. Over a
/// control period `T` the measured centre speed of a wheel is, after (4.2) corrected (digest
/// erratum 24), `V_S = k (Δn Δφ r / T) + Δ`: the quantized true speed `V_A ± lΩ` times a scale
/// factor `k` plus a bias `Δ`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EncoderSpec {
    /// `Δφ` (rad): wheel rotation per pulse; the paper's encoders have π/1024.
    pub pulse_angle: Real,
    /// Scale factor `k_r` of the right wheel's speed.
    pub scale_right: Real,
    /// Bias `Δ_r` of the right wheel's speed (m/s).
    pub bias_right: Real,
    /// Scale factor `k_l` of the left wheel's speed.
    pub scale_left: Real,
    /// Bias `Δ_l` of the left wheel's speed (m/s).
    pub bias_left: Real,
    /// Range of the speed read-out (m/s): readings are clipped to `±max_speed`.
    pub max_speed: Real,
}

impl Default for EncoderSpec {
    fn default() -> Self {
        EncoderSpec {
            pulse_angle: std::f64::consts::PI / 1024.0,
            scale_right: 1.0,
            bias_right: 0.0,
            scale_left: 1.0,
            bias_left: 0.0,
            max_speed: 5.0,
        }
    }
}

/// Pulse counters of the two wheels, the state an encoder keeps between readings.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EncoderCounts {
    /// Pulses counted on the right wheel since the counters were zeroed.
    pub right: i64,
    /// Pulses counted on the left wheel since the counters were zeroed.
    pub left: i64,
}

/// The measured wheel-centre speeds of one reading (m/s).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WheelSpeeds {
    /// `V_rS` (m/s), right wheel.
    pub right: Real,
    /// `V_lS` (m/s), left wheel.
    pub left: Real,
}

impl WheelSpeeds {
    /// The robot's speed `(V_rS + V_lS)/2` and yaw rate `(V_rS − V_lS)/(2l)` as dead reckoning
    /// (4.12) computes them.
    #[inline]
    pub fn speed_and_yaw_rate(&self, half_track: Real) -> (Real, Real) {
        (0.5 * (self.right + self.left), 0.5 * (self.right - self.left) / half_track)
    }
}

impl EncoderSpec {
    /// The pulse counts for wheel angles `(φ_right, φ_left)` (rad).
    #[inline]
    pub fn counts(&self, wheel_right: Real, wheel_left: Real) -> EncoderCounts {
        EncoderCounts {
            right: (wheel_right / self.pulse_angle).floor() as i64,
            left: (wheel_left / self.pulse_angle).floor() as i64,
        }
    }

    /// Measured speeds from the counts at the start and end of a period of `period` seconds,
    /// for wheels of radius `wheel_radius` (m).
    #[inline]
    pub fn speeds(&self, before: EncoderCounts, after: EncoderCounts, period: Real, wheel_radius: Real) -> WheelSpeeds {
        let per_pulse = self.pulse_angle * wheel_radius / period;
        let right = self.scale_right * (after.right - before.right) as Real * per_pulse + self.bias_right;
        let left = self.scale_left * (after.left - before.left) as Real * per_pulse + self.bias_left;
        WheelSpeeds {
            right: clip(right, -self.max_speed, self.max_speed),
            left: clip(left, -self.max_speed, self.max_speed),
        }
    }
}

/// A pair of wheel encoders in use: the spec, the pulse counters and the factors precomputed
/// for the robot's wheel radius and control period, so that a reading costs no division.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Encoders {
    spec: EncoderSpec,
    inv_pulse_angle: Real,
    speed_per_pulse: Real,
    /// Pulse counts (right, left) as exact floating-point integers: no integer conversion in
    /// the step.
    counts: (Real, Real),
}

impl Encoders {
    /// Encoders per `spec` on wheels of radius `wheel_radius` (m), read every `period` (s),
    /// with the counters zeroed at wheel angles `(wheel_right, wheel_left)`.
    pub fn new(spec: EncoderSpec, wheel_radius: Real, period: Real, wheel_right: Real, wheel_left: Real) -> Self {
        let mut e = Encoders {
            spec,
            inv_pulse_angle: 1.0 / spec.pulse_angle,
            speed_per_pulse: spec.pulse_angle * wheel_radius / period,
            counts: (0.0, 0.0),
        };
        e.counts = e.count(wheel_right, wheel_left);
        e
    }

    /// The spec.
    pub fn spec(&self) -> &EncoderSpec {
        &self.spec
    }

    /// The pulse counts at the last reading.
    pub fn counts(&self) -> EncoderCounts {
        EncoderCounts { right: self.counts.0 as i64, left: self.counts.1 as i64 }
    }

    #[inline]
    fn count(&self, wheel_right: Real, wheel_left: Real) -> (Real, Real) {
        (fast_floor(wheel_right * self.inv_pulse_angle), fast_floor(wheel_left * self.inv_pulse_angle))
    }

    /// Counts the pulses up to wheel angles `(wheel_right, wheel_left)` (rad) and returns the
    /// speeds measured over the period since the last reading, (4.2).
    #[inline]
    pub fn read(&mut self, wheel_right: Real, wheel_left: Real) -> WheelSpeeds {
        let now = self.count(wheel_right, wheel_left);
        let s = &self.spec;
        let right = s.scale_right * (now.0 - self.counts.0) * self.speed_per_pulse + s.bias_right;
        let left = s.scale_left * (now.1 - self.counts.1) * self.speed_per_pulse + s.bias_left;
        self.counts = now;
        WheelSpeeds { right: clip(right, -s.max_speed, s.max_speed), left: clip(left, -s.max_speed, s.max_speed) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constant_rotation_gives_the_wheel_speed_within_one_pulse() {
        let e = EncoderSpec::default();
        let (r, period) = (0.075, 0.01);
        let omega = 13.0; // rad/s
        let mut before = e.counts(0.0, 0.0);
        for k in 1..100 {
            let phi = omega * period * k as Real;
            let after = e.counts(phi, -phi);
            let v = e.speeds(before, after, period, r);
            let resolution = e.pulse_angle * r / period;
            assert!((v.right - omega * r).abs() <= resolution + 1e-12);
            assert!((v.left + omega * r).abs() <= resolution + 1e-12);
            before = after;
        }
    }

    #[test]
    fn encoders_agree_with_the_spec_functions() {
        let e = EncoderSpec { scale_right: 1.05, bias_left: 0.01, ..Default::default() };
        let (r, period) = (0.075, 0.01);
        let mut enc = Encoders::new(e, r, period, 0.3, -0.2);
        let mut before = e.counts(0.3, -0.2);
        for k in 1..200 {
            let (a, b) = (0.3 + 0.137 * k as Real, -0.2 + 0.05 * k as Real);
            let after = e.counts(a, b);
            let expected = e.speeds(before, after, period, r);
            let got = enc.read(a, b);
            assert!((got.right - expected.right).abs() < 1e-12 && (got.left - expected.left).abs() < 1e-12);
            before = after;
        }
    }

    #[test]
    fn scale_and_bias_enter_as_in_4_2() {
        let e =
            EncoderSpec { scale_right: 1.1, bias_right: 0.02, scale_left: 0.9, bias_left: -0.01, ..Default::default() };
        let (r, period) = (0.1, 0.01);
        let n = 40;
        let phi = n as Real * e.pulse_angle + 1e-9;
        let v = e.speeds(EncoderCounts::default(), e.counts(phi, phi), period, r);
        let true_speed = n as Real * e.pulse_angle * r / period;
        assert!((v.right - (1.1 * true_speed + 0.02)).abs() < 1e-12);
        assert!((v.left - (0.9 * true_speed - 0.01)).abs() < 1e-12);
        let (speed, yaw) = v.speed_and_yaw_rate(0.17);
        assert!((speed - 0.5 * (v.right + v.left)).abs() < 1e-15);
        assert!((yaw - (v.right - v.left) / 0.34).abs() < 1e-12);
    }
}
