//! Dead reckoning: the model equations (4.12), their Euler update (4.13) (corrected), and the
//! error equations (4.14) with their fundamental matrix (4.15).

use crate::math::{Real, Vec2};

/// The on-board pose estimate by dead reckoning from the wheel encoders.
///
/// The corrected Euler update (4.13) (digest erratum 32): with `n_k` pulses of the right wheel
/// and `m_k` of the left over a step, each pulse `Δφ r` of wheel-centre travel,
///
/// `x += (Δφ r / 2)(m_k + n_k) cos φ`, `y += (Δφ r / 2)(m_k + n_k) sin φ`,
/// `φ += (Δφ r / 2l)(n_k − m_k)`
///
/// — as printed, `(m_k − n_k)` turns the estimate the wrong way. [`advance`] takes the two
/// wheel-centre displacements (`Δφ r n_k` and `Δφ r m_k`, or the measured speeds of (4.2) times
/// the step, which includes their scale and bias errors).
///
/// [`advance`]: DeadReckoning::advance
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct DeadReckoning {
    /// Estimated `x` of A (m).
    pub x: Real,
    /// Estimated `y` of A (m).
    pub y: Real,
    /// Estimated heading `φ` (rad, not wrapped).
    pub phi: Real,
    /// The half-track `l` the on-board computer assumes (m).
    pub half_track: Real,
}

impl DeadReckoning {
    /// An estimate starting at `(x, y, φ)`, for a robot of half-track `half_track` (m).
    pub fn new(x: Real, y: Real, phi: Real, half_track: Real) -> Self {
        DeadReckoning { x, y, phi, half_track }
    }

    /// One step of (4.13) with the right and left wheel-centre displacements (m).
    #[inline]
    pub fn advance(&mut self, d_right: Real, d_left: Real) {
        self.advance_with(d_right, d_left, self.phi.sin_cos());
    }

    /// [`advance`](DeadReckoning::advance) given `(sin φ, cos φ)` of the current heading (a
    /// caller that has them saves the evaluation).
    #[inline]
    pub fn advance_with(&mut self, d_right: Real, d_left: Real, (s, c): (Real, Real)) {
        let ds = 0.5 * (d_right + d_left);
        self.x += ds * c;
        self.y += ds * s;
        self.phi += (d_right - d_left) / (2.0 * self.half_track);
    }

    /// One step of (4.13) from pulse counts: `n` of the right wheel, `m` of the left, each
    /// pulse `pulse_angle` (rad) of a wheel of radius `wheel_radius` (m).
    pub fn advance_pulses(&mut self, n: i64, m: i64, pulse_angle: Real, wheel_radius: Real) {
        let k = pulse_angle * wheel_radius;
        self.advance(k * n as Real, k * m as Real);
    }
}

/// The fundamental matrix (4.15) of the error equations (4.14) along a trajectory that left
/// `(x0, y0)` and is at `(x, y)`: `Φ = [[1, 0, −(y − y0)], [0, 1, x − x0], [0, 0, 1]]`.
pub fn fundamental_matrix(x: Real, y: Real, x0: Real, y0: Real) -> [[Real; 3]; 3] {
    [[1.0, 0.0, -(y - y0)], [0.0, 1.0, x - x0], [0.0, 0.0, 1.0]]
}

/// The rates (4.14) of the errors `(Δx, Δy, Δφ)` of the model (4.12) driven by the measured
/// speeds `(V_rS, V_lS)` at heading `φ`, when the speeds err by `(ΔV_rS, ΔV_lS)`.
pub fn error_rates(
    v_right: Real,
    v_left: Real,
    phi: Real,
    delta_phi: Real,
    dv_right: Real,
    dv_left: Real,
    half_track: Real,
) -> [Real; 3] {
    let (s, c) = phi.sin_cos();
    let v = 0.5 * (v_right + v_left);
    let dv = 0.5 * (dv_right + dv_left);
    [-v * s * delta_phi + dv * c, v * c * delta_phi + dv * s, (dv_right - dv_left) / (2.0 * half_track)]
}

/// The rates (4.18) of the coordinates `z` (4.17) of the errors, `Δ = Φ z`, along a trajectory
/// that left `origin` and is at `position` heading `φ`, for speed errors `(ΔV_rS, ΔV_lS)`.
pub fn z_rates(position: Vec2, phi: Real, origin: Vec2, (dv_right, dv_left): (Real, Real), l: Real) -> [Real; 3] {
    let (x, y, x0, y0) = (position.x, position.y, origin.x, origin.y);
    let (s, c) = phi.sin_cos();
    [
        ((y - y0 + l * c) * dv_right - (y - y0 - l * c) * dv_left) / (2.0 * l),
        (-(x - x0 - l * s) * dv_right + (x - x0 + l * s) * dv_left) / (2.0 * l),
        (dv_right - dv_left) / (2.0 * l),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The corrected (4.13): more right-wheel pulses turn the estimate left (φ grows), as the
    /// model (4.12) says (`φ̇ = (V_rS − V_lS)/2l`); the printed `m_k − n_k` turns it right.
    #[test]
    fn more_right_pulses_turn_left_as_in_4_12() {
        let (pulse, r, l) = (std::f64::consts::PI / 1024.0, 0.075, 0.17);
        let mut dr = DeadReckoning::new(0.0, 0.0, 0.0, l);
        dr.advance_pulses(12, 8, pulse, r);
        assert!(dr.phi > 0.0);
        assert!((dr.phi - pulse * r / (2.0 * l) * 4.0).abs() < 1e-15);
        assert!((dr.x - pulse * r / 2.0 * 20.0).abs() < 1e-15 && dr.y == 0.0);
        // Many small steps on a circle: the estimate follows (4.12) to second order.
        let (v, w, dt) = (1.0, 0.8, 1e-4);
        let (vr, vl) = (v + w * l, v - w * l);
        let mut dr = DeadReckoning::new(0.0, 0.0, 0.0, l);
        for _ in 0..10_000 {
            dr.advance(vr * dt, vl * dt);
        }
        let t = 1.0;
        let (x, y) = ((w * t).sin() / w * v, (1.0 - (w * t).cos()) / w * v);
        assert!((dr.x - x).abs() < 1e-4 && (dr.y - y).abs() < 1e-4 && (dr.phi - w * t).abs() < 1e-12);
    }

    /// (4.15) is the fundamental matrix of (4.14): Φ̇ = AΦ with Φ(0) = I, checked by finite
    /// differences along a curved trajectory; and (4.18) with Δ = Φz reproduces (4.14).
    #[test]
    fn the_fundamental_matrix_solves_the_error_equations() {
        let l = 0.17;
        let traj = |t: Real| {
            let (v, w) = (0.9 + 0.2 * t, 0.6 * (2.0 * t).sin());
            let phi = 0.3 * t * t - 0.6 * (2.0 * t).cos() / 2.0;
            (v, w, phi)
        };
        // Integrate the trajectory and the errors with a fine Euler scheme, with constant
        // sensor errors.
        let (dvr, dvl) = (0.003, -0.002);
        let (dt, steps) = (1e-5, 200_000);
        let (mut x, mut y) = (0.0, 0.0);
        let mut e = [0.01, -0.02, 0.005];
        let mut z = e; // Φ(0) = I
        for k in 0..steps {
            let t = k as Real * dt;
            let (v, _, phi) = traj(t);
            let (vr, vl) = (v, v);
            let rates = error_rates(vr, vl, phi, e[2], dvr, dvl, l);
            let zr = z_rates(Vec2::new(x, y), phi, Vec2::ZERO, (dvr, dvl), l);
            for i in 0..3 {
                e[i] += dt * rates[i];
                z[i] += dt * zr[i];
            }
            x += dt * v * phi.cos();
            y += dt * v * phi.sin();
        }
        let f = fundamental_matrix(x, y, 0.0, 0.0);
        let from_z: Vec<Real> = (0..3).map(|i| (0..3).map(|j| f[i][j] * z[j]).sum()).collect();
        for i in 0..3 {
            assert!((from_z[i] - e[i]).abs() < 1e-6, "component {i}: {} vs {}", from_z[i], e[i]);
        }
    }
}
