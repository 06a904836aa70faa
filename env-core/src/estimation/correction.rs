//! Pose corrections from beacon bearings: the linearized measurement (4.16), its form (4.19)
//! in the coordinates (4.17) of the error equations, and the least-squares correction over a
//! window of readings of several beacons — the paper's multi-beacon correction (§4.2: the
//! residuals of all beacons at several instants, so that (4.18) is determined).

use super::dead_reckoning::fundamental_matrix;
use crate::math::{Real, Vec2};
use nalgebra::{Matrix3, Vector3};

/// The row `h` of (4.16): the model bearing of `beacon` from the model pose `(x, y)` minus the
/// true one is `h · (Δx, Δy, Δφ)` to first order, for errors `Δ = model − true`.
pub fn bearing_row(x: Real, y: Real, beacon: Vec2) -> [Real; 3] {
    let (dx, dy) = (x - beacon.x, y - beacon.y);
    let rho2 = dx * dx + dy * dy;
    [-dy / rho2, dx / rho2, -1.0]
}

/// The row of (4.19): the same residual in the coordinates `z` of (4.17), `Δ = Φ z`, for a
/// window that started at `(x0, y0)`.
pub fn z_row(x: Real, y: Real, x0: Real, y0: Real, beacon: Vec2) -> [Real; 3] {
    let h = bearing_row(x, y, beacon);
    let f = fundamental_matrix(x, y, x0, y0);
    [0, 1, 2].map(|j| h[0] * f[0][j] + h[1] * f[1][j] + h[2] * f[2][j])
}

/// The least-squares correction over a window of bearing residuals: the normal equations of
/// (4.19) in `z`, accumulated reading by reading. Allocation-free.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WindowCorrection {
    /// Where the window started (m).
    pub start: Vec2,
    ata: Matrix3<Real>,
    atb: Vector3<Real>,
    /// Residuals added.
    pub count: u32,
}

impl WindowCorrection {
    /// An empty window starting at `start`.
    pub fn new(start: Vec2) -> Self {
        WindowCorrection { start, ata: Matrix3::zeros(), atb: Vector3::zeros(), count: 0 }
    }

    /// Adds one residual: the model bearing minus the measured one (rad, wrapped), of `beacon`
    /// from the model position `(x, y)`.
    pub fn add(&mut self, x: Real, y: Real, beacon: Vec2, residual: Real) {
        self.add_weighted(x, y, beacon, residual, 1.0);
    }

    /// [`add`](WindowCorrection::add) with a weight (the inverse of the residual's variance,
    /// relative to the others').
    pub fn add_weighted(&mut self, x: Real, y: Real, beacon: Vec2, residual: Real, weight: Real) {
        let r = Vector3::from(z_row(x, y, self.start.x, self.start.y, beacon));
        self.ata += r * r.transpose() * weight;
        self.atb += r * (residual * weight);
        self.count += 1;
    }

    /// The Frobenius norm of the normal matrix (the scale against which
    /// [`min_eigenvalue`](Self::min_eigenvalue) is small).
    pub fn normal_norm(&self) -> Real {
        self.ata.norm()
    }

    /// The smallest eigenvalue of the normal matrix: 0 when some direction of `z` is not
    /// observed (one beacon, digest §1.7).
    pub fn min_eigenvalue(&self) -> Real {
        self.ata.symmetric_eigenvalues().min()
    }

    /// The least-squares `z`, when every direction is observed with eigenvalue at least
    /// `min_eigenvalue`.
    pub fn solve(&self, min_eigenvalue: Real) -> Option<[Real; 3]> {
        if self.count < 3 || !(self.min_eigenvalue() >= min_eigenvalue) {
            return None;
        }
        let z = self.ata.cholesky()?.solve(&self.atb);
        Some([z[0], z[1], z[2]])
    }

    /// The regularized least-squares `z`: the window's equations (weighted by the inverse
    /// variances given to [`add_weighted`](WindowCorrection::add_weighted)) with a prior
    /// `z ~ N(0, diag(prior_var))` on the error at the window's start, so that a window that
    /// sees one beacon (or none) corrects only what it observes (the rest stays at 0).
    pub fn solve_regularized(&self, prior_var: [Real; 3]) -> [Real; 3] {
        let d = Matrix3::from_diagonal(&Vector3::new(1.0 / prior_var[0], 1.0 / prior_var[1], 1.0 / prior_var[2]));
        match (self.ata + d).cholesky() {
            Some(c) => {
                let z = c.solve(&self.atb);
                [z[0], z[1], z[2]]
            }
            None => [0.0; 3],
        }
    }

    /// The error `Δ = Φ z` at the model position `(x, y)`, to subtract from the model pose.
    pub fn error_at(&self, z: [Real; 3], x: Real, y: Real) -> [Real; 3] {
        let f = fundamental_matrix(x, y, self.start.x, self.start.y);
        [0, 1, 2].map(|i| f[i][0] * z[0] + f[i][1] * z[1] + f[i][2] * z[2])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The row (4.16) is the gradient of the bearing `atan2(y_B − y, x_B − x) − φ`.
    #[test]
    fn the_bearing_row_is_the_gradient_of_the_bearing() {
        let b = Vec2::new(2.0, 1.0);
        let alpha = |x: Real, y: Real, phi: Real| (b.y - y).atan2(b.x - x) - phi;
        let (x, y, phi) = (0.3, -0.4, 0.2);
        let h = bearing_row(x, y, b);
        let e = 1e-6;
        let g = [
            (alpha(x + e, y, phi) - alpha(x - e, y, phi)) / (2.0 * e),
            (alpha(x, y + e, phi) - alpha(x, y - e, phi)) / (2.0 * e),
            (alpha(x, y, phi + e) - alpha(x, y, phi - e)) / (2.0 * e),
        ];
        for i in 0..3 {
            assert!((h[i] - g[i]).abs() < 1e-8, "{i}: {} vs {}", h[i], g[i]);
        }
    }

    /// One beacon never makes the pose fully observable: `z* = (y_B − y0, x0 − x_B, 1)`
    /// (a rigid rotation of the whole solution about the beacon) makes (4.19) vanish for every
    /// trajectory (digest §1.7); two beacons make the window's normal matrix full rank.
    #[test]
    fn one_beacon_leaves_the_rotation_about_it_unobservable_and_two_do_not() {
        let (b1, b2) = (Vec2::new(3.0, 1.0), Vec2::new(1.0, -2.5));
        let (x0, y0) = (0.2, -0.1);
        let z_star = [b1.y - y0, x0 - b1.x, 1.0];
        let mut one = WindowCorrection::new(Vec2::new(x0, y0));
        let mut two = WindowCorrection::new(Vec2::new(x0, y0));
        for k in 0..50 {
            let t = k as Real * 0.1;
            let (x, y) = (x0 + 0.8 * t + 0.3 * (1.3 * t).sin(), y0 + 0.5 * t * t.cos());
            let row = z_row(x, y, x0, y0, b1);
            let dot: Real = (0..3).map(|i| row[i] * z_star[i]).sum();
            assert!(dot.abs() < 1e-12, "t = {t}: {dot}");
            one.add(x, y, b1, 0.0);
            two.add(x, y, b1, 0.0);
            two.add(x, y, b2, 0.0);
        }
        assert!(one.min_eigenvalue().abs() < 1e-9 * one.ata.norm(), "{}", one.min_eigenvalue());
        assert!(one.solve(1e-6).is_none());
        assert!(two.min_eigenvalue() > 1e-3, "{}", two.min_eigenvalue());
    }

    /// Noise-free residuals of a model whose errors follow (4.14) with exact wheel speeds
    /// (`Δ = Φ z` with `z` constant) give the error back to first order.
    #[test]
    fn the_window_correction_recovers_the_pose_error() {
        let beacons = [Vec2::new(3.0, 1.0), Vec2::new(1.0, -2.5), Vec2::new(-2.0, 0.5)];
        let z0 = [0.02, -0.015, 0.01];
        let start = Vec2::new(0.0, 0.0);
        let mut w = WindowCorrection::new(start);
        let mut last = [0.0; 3];
        for k in 0..30 {
            let t = k as Real * 0.02;
            let (x, y, phi) = (t, 0.2 * t, 0.1 + 0.3 * t);
            let f = fundamental_matrix(x, y, start.x, start.y);
            let e: [Real; 3] = [0, 1, 2].map(|i| (0..3).map(|j| f[i][j] * z0[j]).sum());
            let (tx, ty, tphi) = (x - e[0], y - e[1], phi - e[2]);
            for b in beacons {
                let model = (b.y - y).atan2(b.x - x) - phi;
                let truth = (b.y - ty).atan2(b.x - tx) - tphi;
                w.add(x, y, b, model - truth);
            }
            last = e;
        }
        let z = w.solve(1e-6).unwrap();
        let e = w.error_at(z, 0.58, 0.2 * 0.58);
        for i in 0..3 {
            assert!((e[i] - last[i]).abs() < 5e-4, "{i}: {e:?} vs {last:?}");
        }
    }
}
