//! A per-robot copy of the piece a ruler crosses, for [`Course::ruler_crossing_cached`]: the
//! fast path of the hinted ruler query on a course of its own per robot (the Snake's planned
//! path), bit-identical to [`Course::ruler_crossing`].
//!
//! Why: a batch of thousands of robots each with its own course reads, per step, the hinted
//! piece's geometry, its window's boxes and (for a Hermite piece) its coefficients from three
//! heap blocks per robot, which at a few thousand robots are out of every cache. The copy
//! keeps what that usual case reads (about 200 bytes) inside the robot's own state.

use super::HINT_WINDOW;
use super::course::Course;
use super::piece::CrossingShape;
use crate::math::Vec2;

/// A copy of one piece of a course as the ruler query reads it (see the module docs). Empty
/// until the first query fills it; a rebuilt or another course never matches it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RulerCache {
    pub(super) generation: u64,
    pub(super) piece: usize,
    pub(super) pad: (Vec2, Vec2),
    pub(super) window: [(Vec2, Vec2); 2 * HINT_WINDOW],
    pub(super) shape: CrossingShape,
}

impl Default for RulerCache {
    fn default() -> Self {
        let none = (Vec2::ZERO, Vec2::ZERO);
        RulerCache {
            generation: 0,
            piece: usize::MAX,
            pad: none,
            window: [none; 2 * HINT_WINDOW],
            shape: CrossingShape::Other,
        }
    }
}

impl RulerCache {
    /// Copies piece `hint` of `course` (or empties the cache if there is no such piece).
    pub(super) fn fill(&mut self, course: &Course, hint: usize) {
        if hint >= course.pieces().len() {
            *self = RulerCache::default();
            return;
        }
        *self = course.ruler_cache_of(hint);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::courses::Piece;
    use crate::math::Real;
    use rand::{Rng, SeedableRng};

    /// A path of the Snake's kind: a lead-in line, Hermite pieces through waypoints on
    /// alternate sides, a run-out line.
    fn path(rng: &mut impl Rng) -> Vec<Piece> {
        let mut pieces = vec![Piece::Line { start: Vec2::ZERO, end: Vec2::new(1.0, 0.0) }];
        let (mut p, mut q) = (Vec2::new(1.0, 0.0), Vec2::new(1.2, 0.0));
        for k in 0..8 {
            let side = if k % 2 == 0 { 1.0 } else { -1.0 };
            let p1 = Vec2::new(p.x + rng.random_range(0.6..1.0), side * rng.random_range(0.1..0.4));
            let q1 = Vec2::new(rng.random_range(0.8..1.4), rng.random_range(-0.3..0.3));
            pieces.push(Piece::Hermite { p0: p, p1, q0: q, q1 });
            (p, q) = (p1, q1);
        }
        pieces.push(Piece::Line { start: p, end: p + q.normalized() });
        pieces
    }

    /// The cached query answers as the course does, to the bit, and leaves the same hint:
    /// along a path and off it, across rebuilds of the course (which the cache must notice)
    /// and after a clone.
    #[test]
    fn the_cached_crossing_is_the_courses_to_the_bit() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut course = Course::new(path(&mut rng), false).unwrap();
        course.reserve(12, 10);
        let mut cache = RulerCache::default();
        let (mut hint_plain, mut hint_cached) = (0, 0);
        let (mut fast, mut total) = (0, 0);
        for round in 0..6 {
            if round > 0 {
                // A replan: most of the path moves a little.
                course.rebuild(&path(&mut rng), false).unwrap();
            }
            let probe = course.clone();
            let c = if round == 5 { &probe } else { &course };
            for k in 0..4000 {
                let s = c.length() * k as Real / 4000.0;
                let (p, heading) = c.pose_at(s);
                let off: Real = rng.random_range(-0.2..0.2);
                let turn: Real = rng.random_range(-0.6..0.6);
                let a = p + Vec2::from_angle(heading).perp() * off - Vec2::from_angle(heading) * 0.15;
                let (sn, cs) = (heading + turn).sin_cos();
                let (centre, dir) = (a + Vec2::new(cs, sn) * 0.15, Vec2::new(-sn, cs));
                let plain = c.ruler_crossing(centre, dir, 0.08, &mut hint_plain);
                let before = (cache.generation, cache.piece);
                let cached = c.ruler_crossing_cached(centre, dir, 0.08, &mut hint_cached, &mut cache);
                let bits = |r: Option<(Real, usize)>| r.map(|(t, i)| (t.to_bits(), i));
                assert_eq!(bits(plain), bits(cached), "round {round} step {k}");
                assert_eq!(hint_plain, hint_cached, "round {round} step {k}");
                total += 1;
                fast += (before == (cache.generation, cache.piece)) as usize;
            }
        }
        assert!(fast > total / 2, "the cache kept its copy over only {fast} of {total} queries");
    }
}
