//! A modern alternative to the paper's corrections: an extended Kalman filter of the pose
//! `(x, y, φ)`, predicted by dead reckoning (4.12)–(4.13) and updated by every bearing to a
//! beacon of the map, with the measurement row of (4.16).

use super::correction::bearing_row;
use crate::math::{Real, Vec2, wrap_angle};
use nalgebra::{Matrix2x3, Matrix3, Vector3};

/// The filter's state and covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseEkf {
    /// `(x, y, φ)` (m, m, rad).
    pub state: Vector3<Real>,
    /// Its covariance.
    pub cov: Matrix3<Real>,
}

impl PoseEkf {
    /// A filter at `(x, y, φ)` with standard deviations `sigma` of each.
    pub fn new(x: Real, y: Real, phi: Real, sigma: [Real; 3]) -> Self {
        PoseEkf {
            state: Vector3::new(x, y, phi),
            cov: Matrix3::from_diagonal(&Vector3::new(sigma[0].powi(2), sigma[1].powi(2), sigma[2].powi(2))),
        }
    }

    /// Predicts over a step with wheel-centre displacements `(d_right, d_left)` (m) of
    /// variances `(var_right, var_left)` (m²), half-track `l`.
    pub fn predict(&mut self, d_right: Real, d_left: Real, var_right: Real, var_left: Real, l: Real) {
        let phi = self.state[2];
        let (s, c) = phi.sin_cos();
        let ds = 0.5 * (d_right + d_left);
        self.state += Vector3::new(ds * c, ds * s, (d_right - d_left) / (2.0 * l));
        let f = Matrix3::new(1.0, 0.0, -ds * s, 0.0, 1.0, ds * c, 0.0, 0.0, 1.0);
        let g = Matrix2x3::new(0.5 * c, 0.5 * s, 0.5 / l, 0.5 * c, 0.5 * s, -0.5 / l).transpose();
        let q = nalgebra::Matrix2::new(var_right, 0.0, 0.0, var_left);
        self.cov = f * self.cov * f.transpose() + g * q * g.transpose();
    }

    /// Updates with a measured bearing `alpha` (rad, from the robot's axis) of the beacon at
    /// `beacon`, of variance `var` (rad²), unless its innovation exceeds `gate` standard
    /// deviations (then it is most likely another beacon's, and is skipped). Returns whether
    /// it was used.
    pub fn update_bearing(&mut self, beacon: Vec2, alpha: Real, var: Real, gate: Real) -> bool {
        let (x, y, phi) = (self.state[0], self.state[1], self.state[2]);
        let predicted = (beacon.y - y).atan2(beacon.x - x) - phi;
        let innovation = wrap_angle(alpha - predicted);
        let h = Vector3::from(bearing_row(x, y, beacon));
        let s = (h.transpose() * self.cov * h)[0] + var;
        if !(innovation * innovation <= gate * gate * s) {
            return false;
        }
        let k = self.cov * h / s;
        self.state += k * innovation;
        // Joseph form: stays symmetric and positive.
        let a = Matrix3::identity() - k * h.transpose();
        self.cov = a * self.cov * a.transpose() + k * k.transpose() * var;
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bearings_to_three_beacons_pull_a_wrong_pose_to_the_true_one() {
        // From one pose, three bearings fix the three coordinates (two would leave a circle).
        let beacons = [Vec2::new(3.0, 1.0), Vec2::new(1.0, -2.0), Vec2::new(-1.5, 1.0)];
        let truth = (0.5, 0.2, 0.3);
        let mut f = PoseEkf::new(0.6, 0.1, 0.33, [0.2, 0.2, 0.1]);
        for _ in 0..30 {
            for b in beacons {
                let alpha = (b.y - truth.1).atan2(b.x - truth.0) - truth.2;
                assert!(f.update_bearing(b, alpha, 1e-4, 5.0));
            }
        }
        assert!((f.state[0] - truth.0).abs() < 1e-3 && (f.state[1] - truth.1).abs() < 1e-3);
        assert!((f.state[2] - truth.2).abs() < 1e-3);
        // An outlier far outside the gate is refused.
        assert!(!f.update_bearing(beacons[0], 2.0, 1e-4, 5.0));
    }
}
