//! Gate passages and footprint contacts.

use crate::math::{Real, Vec2};

/// Whether the axle midpoint, moving from `a0` to `a1` over a step, crosses the gate from
/// `left` to `right` (beacon centres) in its direction, `ℑ(right − left)`: entering the
/// segment's positive side from its closed negative side, between the two centres.
#[inline]
pub fn segment_crosses_gate(a0: Vec2, a1: Vec2, left: Vec2, right: Vec2) -> bool {
    // A crossing point lies in both segments' boxes (to rounding): most gates, far from the
    // step, are ruled out by comparisons alone.
    let slack = BOX_SLACK;
    if a0.x.max(a1.x) < left.x.min(right.x) - slack
        || a0.x.min(a1.x) > left.x.max(right.x) + slack
        || a0.y.max(a1.y) < left.y.min(right.y) - slack
        || a0.y.min(a1.y) > left.y.max(right.y) + slack
    {
        return false;
    }
    let v = right - left;
    // cross(v, p − left) grows along ℑ v.
    let (s0, s1) = (v.cross(a0 - left), v.cross(a1 - left));
    if !(s0 <= 0.0 && s1 > 0.0) {
        return false;
    }
    let t = s0 / (s0 - s1);
    let q = a0 + (a1 - a0) * t;
    let u = (q - left).dot(v) / v.norm_squared();
    (0.0..=1.0).contains(&u)
}

/// How far (m) beyond the exact bound the quick rejections of [`segment_crosses_gate`] and
/// [`Footprint::may_touch`] look: far above the rounding of metre-sized coordinates, so that
/// they never rule out what the exact test would find.
const BOX_SLACK: Real = 1e-9;

/// The robot's footprint for contacts: a rectangle about the axle midpoint A, `front`
/// metres ahead of it, `back` behind, `half_width` to each side (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// Extent ahead of A (m).
    pub front: Real,
    /// Extent behind A (m), positive.
    pub back: Real,
    /// Half the width (m).
    pub half_width: Real,
}

impl Footprint {
    /// The width (m).
    pub fn width(&self) -> Real {
        2.0 * self.half_width
    }

    /// Whether the footprint of a robot at `a` with heading `(sin ψ, cos ψ)` overlaps the disc
    /// of radius `radius` about `centre`.
    #[inline]
    pub fn touches(&self, a: Vec2, sin_cos: (Real, Real), centre: Vec2, radius: Real) -> bool {
        let (s, c) = sin_cos;
        let d = centre - a;
        // The disc's centre in the body frame (x forward, y left), then its distance from the
        // rectangle.
        let (x, y) = (c * d.x + s * d.y, -s * d.x + c * d.y);
        let dx = (x - self.front).max(-self.back - x).max(0.0);
        let dy = (y.abs() - self.half_width).max(0.0);
        dx * dx + dy * dy < radius * radius
    }

    /// The distance (m) from A of the footprint's farthest corner.
    pub fn reach(&self) -> Real {
        let far = self.front.max(self.back);
        (far * far + self.half_width * self.half_width).sqrt()
    }

    /// False when the disc of `radius` about `centre` is surely clear of the footprint about
    /// `a`, whatever the heading: its centre is farther than [`reach`](Footprint::reach)` +
    /// radius` along an axis (`reach` given, computed once for many discs). Else
    /// [`touches`](Footprint::touches) decides.
    #[inline]
    pub fn may_touch(reach: Real, a: Vec2, centre: Vec2, radius: Real) -> bool {
        let d = centre - a;
        let limit = reach + radius + BOX_SLACK;
        d.x.abs() <= limit && d.y.abs() <= limit
    }

    /// The corners of the footprint in the body frame (front left first, counter-clockwise).
    pub fn corners(&self) -> [[Real; 2]; 4] {
        let (f, b, w) = (self.front, -self.back, self.half_width);
        [[f, w], [b, w], [b, -w], [f, -w]]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gate_is_crossed_only_forward_and_between_its_beacons() {
        let (l, r) = (Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0));
        // Direction ℑ(r − l) = +y.
        assert!(segment_crosses_gate(Vec2::new(0.5, -0.1), Vec2::new(0.5, 0.1), l, r));
        assert!(!segment_crosses_gate(Vec2::new(0.5, 0.1), Vec2::new(0.5, -0.1), l, r), "backwards");
        assert!(!segment_crosses_gate(Vec2::new(1.2, -0.1), Vec2::new(1.2, 0.1), l, r), "outside");
        assert!(!segment_crosses_gate(Vec2::new(0.5, -0.3), Vec2::new(0.5, -0.1), l, r), "short of it");
        // Arriving exactly on the line counts once: at the next step, when leaving it.
        assert!(!segment_crosses_gate(Vec2::new(0.5, -0.1), Vec2::new(0.5, 0.0), l, r));
        assert!(segment_crosses_gate(Vec2::new(0.5, 0.0), Vec2::new(0.5, 0.1), l, r));
    }

    #[test]
    fn the_quick_rejections_never_rule_out_a_crossing_or_a_contact() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let fp = Footprint { front: 0.12, back: 0.25, half_width: 0.2 };
        let reach = fp.reach();
        let (mut touching, mut crossing) = (0, 0);
        for _ in 0..200_000 {
            let p = |rng: &mut rand_chacha::ChaCha8Rng, s: Real| {
                Vec2::new(rng.random_range(-s..s), rng.random_range(-s..s))
            };
            let (a, c, r) = (p(&mut rng, 1.0), p(&mut rng, 1.0), rng.random_range(0.0..0.2));
            let psi: Real = rng.random_range(-3.2..3.2);
            if fp.touches(a, psi.sin_cos(), c, r) {
                touching += 1;
                assert!(Footprint::may_touch(reach, a, c, r), "{a:?} {c:?} {r} {psi}");
            }
            let (a0, l, rt) = (p(&mut rng, 1.0), p(&mut rng, 1.0), p(&mut rng, 1.0));
            let a1 = a0 + p(&mut rng, 0.3);
            // The exact test, without the box rejection.
            let v = rt - l;
            let (s0, s1) = (v.cross(a0 - l), v.cross(a1 - l));
            let exact = s0 <= 0.0 && s1 > 0.0 && {
                let q = a0 + (a1 - a0) * (s0 / (s0 - s1));
                (0.0..=1.0).contains(&((q - l).dot(v) / v.norm_squared()))
            };
            assert_eq!(segment_crosses_gate(a0, a1, l, rt), exact, "{a0:?} {a1:?} {l:?} {rt:?}");
            crossing += usize::from(exact);
        }
        assert!(touching > 1000 && crossing > 1000, "{touching} {crossing}");
        // A corner at exactly the reach: the disc just off it is ruled out only beyond it.
        assert!((reach - 0.25f64.hypot(0.2)).abs() < 1e-15);
    }

    #[test]
    fn contacts_follow_the_rotated_rectangle() {
        let fp = Footprint { front: 0.1, back: 0.25, half_width: 0.2 };
        let (a, ahead) = (Vec2::new(1.0, 2.0), (0.0, 1.0)); // heading +x
        assert!(fp.touches(a, ahead, Vec2::new(1.14, 2.0), 0.05), "5 cm disc 4 cm ahead of the front");
        assert!(!fp.touches(a, ahead, Vec2::new(1.16, 2.0), 0.05));
        assert!(fp.touches(a, ahead, Vec2::new(0.72, 2.0), 0.05), "behind");
        assert!(!fp.touches(a, ahead, Vec2::new(1.0, 2.26), 0.05), "beside");
        // Heading +y: the front is at +y now.
        let up = (1.0, 0.0);
        assert!(fp.touches(a, up, Vec2::new(1.0, 2.14), 0.05));
        assert!(!fp.touches(a, up, Vec2::new(1.26, 2.0), 0.05), "the side is 0.2 from A");
        assert!(fp.touches(a, up, Vec2::new(1.24, 2.0), 0.05));
        // A corner: the disc's distance to the corner (0.1, 0.2) decides.
        let c = Vec2::new(1.0 + 0.1 + 0.03, 2.0 + 0.2 + 0.03);
        assert!(fp.touches(a, ahead, c, 0.045) && !fp.touches(a, ahead, c, 0.04));
    }
}
