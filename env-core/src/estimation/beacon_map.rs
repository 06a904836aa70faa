//! Beacon coordinates from bearings (§4.1, "beacon coordinates"): each beacon's position as
//! the weighted least-squares intersection of the rays along which it was seen, from the
//! start's straight run (the paper's method: 1–2 m of straight run for ±0.1 m with ±3°
//! errors) and, if asked, refined by every later sighting.

use crate::math::{Real, Vec2, wrap_angle};

/// The normal equations of the rays of one beacon, with a prior position.
///
/// A ray from `p` at world bearing `θ` says the beacon `B` satisfies `n · (B − p) = 0` with
/// `n = (−sin θ, cos θ)`; its residual is the beacon's perpendicular distance from the ray,
/// about `ρ σ_θ` for a beacon at range `ρ`, so each ray is weighted by `1/(ρ σ_θ)²`. A prior
/// (the layout's nominal position, weight `1/σ_prior²` per axis) keeps the estimate defined
/// before the rays cross at a useful angle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RayFix {
    a: [Real; 3],
    b: [Real; 2],
    /// Rays added.
    pub rays: u32,
    /// The first ray's bearing and the spread of the bearings since (rad).
    first: Real,
    lo: Real,
    hi: Real,
    /// The last ray's world bearing (rad) and where it was taken from.
    pub last_bearing: Real,
    /// Where the last ray was taken from.
    pub last_from: Vec2,
}

impl RayFix {
    /// A fix with a prior at `prior` of standard deviation `sigma` (m) per axis; no prior
    /// when `sigma` is infinite.
    pub fn with_prior(prior: Vec2, sigma: Real) -> Self {
        let w = if sigma.is_finite() && sigma > 0.0 { 1.0 / (sigma * sigma) } else { 0.0 };
        RayFix { a: [w, 0.0, w], b: [w * prior.x, w * prior.y], ..Default::default() }
    }

    /// A fix with a prior at `prior` of covariance `[[cxx, cxy], [cxy, cyy]]` (m²), inflated to
    /// at least `floor` (m) of standard deviation in every direction.
    pub fn with_prior_cov(prior: Vec2, cov: [Real; 3], floor: Real) -> Self {
        let f2 = floor * floor;
        let (cxx, cxy, cyy) = (cov[0] + f2, cov[1], cov[2] + f2);
        let det = cxx * cyy - cxy * cxy;
        let a = [cyy / det, -cxy / det, cxx / det];
        RayFix { a, b: [a[0] * prior.x + a[1] * prior.y, a[1] * prior.x + a[2] * prior.y], ..Default::default() }
    }

    /// Adds a ray from `from` at world bearing `theta` (rad), of standard deviation
    /// `sigma_theta` (rad), for a beacon about `range` metres away.
    pub fn add(&mut self, from: Vec2, theta: Real, sigma_theta: Real, range: Real) {
        let (s, c) = theta.sin_cos();
        let n = Vec2::new(-s, c);
        let sd = range.max(0.3) * sigma_theta.max(1e-6);
        let w = 1.0 / (sd * sd);
        let d = n.dot(from);
        self.a[0] += w * n.x * n.x;
        self.a[1] += w * n.x * n.y;
        self.a[2] += w * n.y * n.y;
        self.b[0] += w * n.x * d;
        self.b[1] += w * n.y * d;
        if self.rays == 0 {
            (self.first, self.lo, self.hi) = (theta, 0.0, 0.0);
        } else {
            let rel = wrap_angle(theta - self.first);
            self.lo = self.lo.min(rel);
            self.hi = self.hi.max(rel);
        }
        self.rays += 1;
        self.last_bearing = theta;
        self.last_from = from;
    }

    /// Adds another fix's rays (not its prior: `other` should have none) to this one.
    pub fn absorb(&mut self, other: &RayFix) {
        for i in 0..3 {
            self.a[i] += other.a[i];
        }
        self.b[0] += other.b[0];
        self.b[1] += other.b[1];
        if self.rays == 0 {
            (self.first, self.lo, self.hi) = (other.first, other.lo, other.hi);
        } else if other.rays > 0 {
            let shift = wrap_angle(other.first - self.first);
            self.lo = self.lo.min(other.lo + shift);
            self.hi = self.hi.max(other.hi + shift);
        }
        self.rays += other.rays;
        if other.rays > 0 {
            (self.last_bearing, self.last_from) = (other.last_bearing, other.last_from);
        }
    }

    /// The spread of the rays' bearings (rad): how well they cross.
    pub fn spread(&self) -> Real {
        self.hi - self.lo
    }

    /// The variance (m²) of the estimate across the direction `u` (a unit vector): how much a
    /// bearing along `u` may err because of the beacon's position, times the range squared.
    pub fn variance_across(&self, u: Vec2) -> Option<Real> {
        let [a11, a12, a22] = self.a;
        let det = a11 * a22 - a12 * a12;
        if !(det > 1e-12 * (a11 + a22) * (a11 + a22)) {
            return None;
        }
        let n = u.perp();
        Some((a22 * n.x * n.x - 2.0 * a12 * n.x * n.y + a11 * n.y * n.y) / det)
    }

    /// The weighted least-squares position, when the normal equations are well posed.
    pub fn estimate(&self) -> Option<Vec2> {
        let [a11, a12, a22] = self.a;
        let det = a11 * a22 - a12 * a12;
        if !(det > 1e-12 * (a11 + a22) * (a11 + a22)) {
            return None;
        }
        Some(Vec2::new((a22 * self.b[0] - a12 * self.b[1]) / det, (a11 * self.b[1] - a12 * self.b[0]) / det))
    }
}

/// Tracks of unidentified beacons during the start's straight run: each blip's ray goes to
/// the track whose predicted bearing is nearest (within a gate) or starts a new track.
#[derive(Clone, Copy, Debug)]
pub struct BeaconMapper<const N: usize> {
    tracks: [RayFix; N],
    len: usize,
}

impl<const N: usize> Default for BeaconMapper<N> {
    fn default() -> Self {
        BeaconMapper { tracks: [RayFix::default(); N], len: 0 }
    }
}

impl<const N: usize> BeaconMapper<N> {
    /// Forgets every track.
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// The tracks.
    pub fn tracks(&self) -> &[RayFix] {
        &self.tracks[..self.len]
    }

    /// Adds a ray from `from` at world bearing `theta` (rad, of standard deviation
    /// `sigma_theta`) to the track it belongs to: the one whose bearing from `from` (by its
    /// estimate, or its last ray) is within `gate` (rad) and nearest; else a new track.
    pub fn observe(&mut self, from: Vec2, theta: Real, sigma_theta: Real, gate: Real) {
        let predicted = |t: &RayFix| match t.estimate().filter(|_| t.spread() > 4.0 * sigma_theta) {
            Some(b) => (b - from).angle(),
            None => t.last_bearing,
        };
        let best = self.tracks[..self.len]
            .iter()
            .enumerate()
            .map(|(k, t)| (k, wrap_angle(theta - predicted(t)).abs()))
            .filter(|&(_, d)| d <= gate)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let k = match best {
            Some((k, _)) => k,
            None if self.len < N => {
                self.tracks[self.len] = RayFix::default();
                self.len += 1;
                self.len - 1
            }
            None => return,
        };
        let range = self.tracks[k].estimate().map_or(3.0, |b| (b - from).norm());
        self.tracks[k].add(from, theta, sigma_theta, range);
    }
}

/// Assigns estimated beacons to the layout's nominal positions, nearest pairs first, each
/// pair within `max_distance` (m); `out[j]` is the estimate assigned to nominal beacon `j`.
pub fn assign_to_layout(nominal: &[Vec2], estimates: &[Vec2], max_distance: Real, out: &mut [Option<Vec2>]) {
    out.iter_mut().for_each(|o| *o = None);
    let mut taken = [false; 64];
    loop {
        let mut best: Option<(Real, usize, usize)> = None;
        for (j, n) in nominal.iter().enumerate() {
            if out[j].is_some() {
                continue;
            }
            for (k, e) in estimates.iter().enumerate().take(64) {
                let d = (*e - *n).norm();
                if !taken[k] && d <= max_distance && best.is_none_or(|b| d < b.0) {
                    best = Some((d, j, k));
                }
            }
        }
        match best {
            Some((_, j, k)) => {
                out[j] = Some(estimates[k]);
                taken[k] = true;
            }
            None => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_rays_cross_at_the_beacon() {
        let b = Vec2::new(3.0, 1.2);
        let mut fix = RayFix::default();
        for k in 0..20 {
            let p = Vec2::new(0.1 * k as Real, 0.0);
            fix.add(p, (b - p).angle(), 0.01, 3.0);
        }
        let e = fix.estimate().unwrap();
        assert!((e - b).norm() < 1e-9, "{e:?}");
        assert!(fix.spread() > 0.2);
    }

    #[test]
    fn a_prior_holds_the_estimate_where_the_rays_do_not_cross() {
        let b = Vec2::new(3.0, 0.0);
        let mut fix = RayFix::with_prior(Vec2::new(2.8, 0.1), 0.3);
        for k in 0..10 {
            let p = Vec2::new(0.01 * k as Real, 0.0);
            fix.add(p, (b - p).angle(), 0.01, 3.0);
        }
        // The rays fix the lateral position; the prior the range.
        let e = fix.estimate().unwrap();
        assert!(e.y.abs() < 0.02 && (e.x - 2.8).abs() < 0.05, "{e:?}");
    }

    #[test]
    fn the_mapper_keeps_beacons_apart_and_the_layout_assignment_pairs_nearest_first() {
        let beacons = [Vec2::new(3.0, 1.0), Vec2::new(4.5, 1.0), Vec2::new(2.0, -1.5)];
        let mut m = BeaconMapper::<8>::default();
        for k in 0..60 {
            let p = Vec2::new(0.025 * k as Real, 0.0);
            for b in beacons {
                m.observe(p, (b - p).angle(), 0.01, 0.1);
            }
        }
        assert_eq!(m.tracks().len(), 3);
        let est: Vec<Vec2> = m.tracks().iter().map(|t| t.estimate().unwrap()).collect();
        for (e, b) in est.iter().zip(beacons) {
            assert!((*e - b).norm() < 1e-6, "{e:?} vs {b:?}");
        }
        let nominal = [Vec2::new(2.1, -1.4), Vec2::new(3.1, 0.9), Vec2::new(4.4, 1.1), Vec2::new(9.0, 9.0)];
        let mut out = [None; 4];
        assign_to_layout(&nominal, &est, 0.5, &mut out);
        assert_eq!(out[0], Some(est[2]));
        assert_eq!(out[1], Some(est[0]));
        assert_eq!(out[2], Some(est[1]));
        assert_eq!(out[3], None);
    }
}
