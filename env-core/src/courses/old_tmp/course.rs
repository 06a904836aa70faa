//! A course: a chain of pieces, open or closed, parameterised by arc length, with the
//! hinted nearest-point and ruler-crossing queries the simulator calls every step.

use crate::math::{Real, Vec2, wrap_angle};

use super::CourseError;
use super::piece::{Piece, PieceGeom, PieceNearest};

/// Largest allowed distance (m) between the end of one piece and the start of the next (and,
/// on a closed course, between the end of the last piece and the start of the first).
///
/// Arc length runs across such a gap without counting it, so it must be far below anything
/// the sensors resolve.
pub const JOINT_TOLERANCE: Real = 1e-6;

/// Heading jumps (rad) at joints smaller than this are rounding, not corners, and are not
/// reported by [`Course::corners`].
pub const CORNER_TOLERANCE: Real = 1e-9;

/// Number of pieces on each side of the hinted piece that the hinted queries
/// ([`Course::nearest`], [`Course::crossing`]) always search.
pub const HINT_WINDOW: usize = 1;

/// A painted line: a chain of [`Piece`]s joined end to start, open or closed.
///
/// Positions along it are given by the arc length `s` (m) from the start of the first piece.
/// On a closed course `s` is taken modulo [`length`](Course::length); on an open one it is
/// clamped to `[0, length]`. At a joint, `s` belongs to the later piece.
#[derive(Clone, Debug)]
pub struct Course {
    pieces: Vec<Piece>,
    geoms: Vec<PieceGeom>,
    /// `starts[i]` is the arc length at the start of piece `i`; `starts[n]` is the length.
    starts: Vec<Real>,
    closed: bool,
    corners: Vec<(Real, Real)>,
    /// `joint_tangent[i]`: unit direction used for the side of a point whose nearest point is
    /// the start of piece `i` (`i = n`: the end of the last piece) — the bisector of the two
    /// tangents at a joint, so a point off the outside of a sharp corner is on the outside.
    joint_tangent: Vec<Vec2>,
    bounding_box: (Vec2, Vec2),
}

/// The point of a course nearest to a query point.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Nearest {
    /// Course arc length of the nearest point (m), in `[0, length)` on a closed course and
    /// `[0, length]` on an open one.
    pub s: Real,
    /// The nearest point (m).
    pub point: Vec2,
    /// Signed distance (m) of the query point from the line: positive when it lies to the
    /// LEFT of the direction of travel. Its magnitude is the distance to `point`. When `point`
    /// is a corner the side is taken across the bisector of the two tangents (so points off
    /// the outside of the corner are on the outside); past an open end it is the side of the
    /// end tangent's line.
    pub lateral: Real,
    /// Index of the piece holding `point`.
    pub piece: usize,
}

/// Where the painted line crosses a query segment (the optical ruler).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Crossing {
    /// Segment parameter of the crossing: the crossing is at `center + t·dir` (m for a unit
    /// `dir`). With `dir` the robot's left normal, `t > 0` means the line is to the left.
    pub t: Real,
    /// Course arc length at the crossing (m).
    pub s: Real,
    /// Index of the crossed piece.
    pub piece: usize,
}

impl Course {
    /// Builds a course from pieces laid end to start.
    ///
    /// Checks that every piece is valid (finite, positive length; see
    /// [`PieceError`](super::PieceError)), that each piece starts within
    /// [`JOINT_TOLERANCE`] of where the previous one ends and, if `closed`, that the last
    /// piece ends within it of the first one's start. Heading discontinuities are allowed and
    /// listed by [`corners`](Course::corners).
    pub fn new(pieces: Vec<Piece>, closed: bool) -> Result<Course, CourseError> {
        if pieces.is_empty() {
            return Err(CourseError::Empty);
        }
        let geoms = pieces
            .iter()
            .enumerate()
            .map(|(index, p)| PieceGeom::new(*p).map_err(|reason| CourseError::InvalidPiece { index, reason }))
            .collect::<Result<Vec<_>, _>>()?;
        let n = geoms.len();
        for index in 1..n {
            let gap = (geoms[index].start() - geoms[index - 1].end()).norm();
            if gap.is_nan() || gap > JOINT_TOLERANCE {
                return Err(CourseError::Gap { index, gap });
            }
        }
        if closed {
            let gap = (geoms[0].start() - geoms[n - 1].end()).norm();
            if gap.is_nan() || gap > JOINT_TOLERANCE {
                return Err(CourseError::NotClosed { gap });
            }
        }
        let mut starts = Vec::with_capacity(n + 1);
        let mut acc = 0.0;
        starts.push(acc);
        for g in &geoms {
            acc += g.length();
            starts.push(acc);
        }
        if !acc.is_finite() {
            return Err(CourseError::LengthOverflow);
        }
        let jump =
            |prev: &PieceGeom, next: &PieceGeom| wrap_angle(next.heading_at(0.0) - prev.heading_at(prev.length()));
        let mut corners = Vec::new();
        if closed {
            let j = jump(&geoms[n - 1], &geoms[0]);
            if j.abs() > CORNER_TOLERANCE {
                corners.push((0.0, j));
            }
        }
        for i in 1..n {
            let j = jump(&geoms[i - 1], &geoms[i]);
            if j.abs() > CORNER_TOLERANCE {
                corners.push((starts[i], j));
            }
        }
        let bisector = |a: Vec2, b: Vec2| {
            let m = a + b;
            // Opposite tangents (a cusp) have no bisector: fall back to the incoming one.
            if m.norm_squared() > 1e-12 { m.normalized() } else { a }
        };
        let first = geoms[0].tangent_at(0.0);
        let last = geoms[n - 1].tangent_at(geoms[n - 1].length());
        let mut joint_tangent = Vec::with_capacity(n + 1);
        joint_tangent.push(if closed { bisector(last, first) } else { first });
        for i in 1..n {
            joint_tangent.push(bisector(geoms[i - 1].tangent_at(geoms[i - 1].length()), geoms[i].tangent_at(0.0)));
        }
        joint_tangent.push(if closed { joint_tangent[0] } else { last });
        let mut lo = geoms[0].bounding_box().0;
        let mut hi = geoms[0].bounding_box().1;
        for g in &geoms {
            let (a, b) = g.bounding_box();
            lo = Vec2::new(lo.x.min(a.x), lo.y.min(a.y));
            hi = Vec2::new(hi.x.max(b.x), hi.y.max(b.y));
        }
        Ok(Course { pieces, geoms, starts, closed, corners, joint_tangent, bounding_box: (lo, hi) })
    }

    /// Total arc length (m).
    pub fn length(&self) -> Real {
        self.starts[self.geoms.len()]
    }

    /// Whether the course is a loop (its end joins its start and `s` wraps).
    pub fn is_closed(&self) -> bool {
        self.closed
    }

    /// The pieces, in order of travel.
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// The pieces with their precomputed geometry, in order of travel.
    pub fn piece_geoms(&self) -> &[PieceGeom] {
        &self.geoms
    }

    /// Arc length (m) at the start of each piece, followed by the total length
    /// (`pieces().len() + 1` entries).
    pub fn piece_starts(&self) -> &[Real] {
        &self.starts
    }

    /// Heading discontinuities as `(s, jump)`: arc length of the joint (m) and the heading
    /// change across it (rad, in (−π, π], positive = turning left), sorted by `s`. A closed
    /// course's closing joint is reported at `s = 0`. Empty for a G1-continuous course.
    pub fn corners(&self) -> &[(Real, Real)] {
        &self.corners
    }

    /// Starting point (m) and heading (rad) of the course.
    pub fn start_pose(&self) -> (Vec2, Real) {
        self.pose_at(0.0)
    }

    /// Axis-aligned bounding box `(min, max)` of the whole line (m).
    pub fn bounding_box(&self) -> (Vec2, Vec2) {
        self.bounding_box
    }

    /// `s` wrapped (closed course) or clamped (open course) to the course.
    #[inline]
    pub fn normalize_s(&self, s: Real) -> Real {
        let len = self.length();
        if self.closed {
            if (0.0..len).contains(&s) {
                return s; // the common case, without the slow fmod
            }
            let r = s.rem_euclid(len);
            // rem_euclid of a tiny negative number can round up to `len` itself.
            if r >= len { 0.0 } else { r }
        } else {
            s.clamp(0.0, len)
        }
    }

    /// Index of the piece containing arc length `s` (the later one at a joint); a good initial
    /// hint for [`nearest`](Course::nearest) and [`crossing`](Course::crossing).
    #[inline]
    pub fn piece_at(&self, s: Real) -> usize {
        self.locate(s).0
    }

    #[inline]
    fn locate(&self, s: Real) -> (usize, Real) {
        let s = self.normalize_s(s);
        let n = self.geoms.len();
        let i = self.starts[1..n].partition_point(|&x| x <= s);
        (i, s - self.starts[i])
    }

    /// The point at arc length `s` (m).
    pub fn point_at(&self, s: Real) -> Vec2 {
        let (i, ls) = self.locate(s);
        self.geoms[i].point_at(ls)
    }

    /// Heading of the line (rad CCW from `Ox`, in (−π, π]) at arc length `s`.
    pub fn heading_at(&self, s: Real) -> Real {
        let (i, ls) = self.locate(s);
        self.geoms[i].heading_at(ls)
    }

    /// Signed curvature (1/m, positive = turning left) at arc length `s`.
    pub fn curvature_at(&self, s: Real) -> Real {
        let (i, ls) = self.locate(s);
        self.geoms[i].curvature_at(ls)
    }

    /// Point (m) and heading (rad) at arc length `s`.
    pub fn pose_at(&self, s: Real) -> (Vec2, Real) {
        let (i, ls) = self.locate(s);
        let g = &self.geoms[i];
        (g.point_at(ls), g.heading_at(ls))
    }

    #[inline]
    fn wrap_end(&self, s: Real) -> Real {
        if self.closed && s >= self.length() { s - self.length() } else { s }
    }

    fn finish_nearest(&self, p: Vec2, piece: usize, c: &PieceNearest) -> Nearest {
        let d = c.distance_squared.sqrt();
        let tangent = if c.s <= 0.0 {
            self.joint_tangent[piece]
        } else if c.s >= self.geoms[piece].length() {
            self.joint_tangent[piece + 1]
        } else {
            c.tangent
        };
        let lateral = if tangent.cross(p - c.point) < 0.0 { -d } else { d };
        Nearest { s: self.wrap_end(self.starts[piece] + c.s), point: c.point, lateral, piece }
    }

    /// The exhaustive nearest point: every piece is examined (those whose bounding box is
    /// farther than the best so far are skipped, which cannot change the answer).
    ///
    /// Among equidistant points the lowest piece index, then the smallest arc length within
    /// that piece, wins.
    pub fn nearest_global(&self, p: Vec2) -> Nearest {
        let mut best_i = 0;
        let mut best = self.geoms[0].nearest(p);
        for (i, g) in self.geoms.iter().enumerate().skip(1) {
            if g.box_distance_squared(p) > best.distance_squared {
                continue;
            }
            let c = g.nearest(p);
            if c.distance_squared < best.distance_squared {
                best = c;
                best_i = i;
            }
        }
        self.finish_nearest(p, best_i, &best)
    }

    /// The nearest point, searching only around the hinted piece, and moving the hint to the
    /// piece found.
    ///
    /// Contract:
    /// - It searches the pieces within [`HINT_WINDOW`] of `*hint` (wrapping on a closed course),
    ///   and keeps walking outward while the best point found is the far end of the outermost
    ///   piece searched (so the hint follows a query point that moves several pieces at
    ///   once along the course, as long as the distance keeps decreasing that way).
    /// - Whenever the piece holding [`nearest_global`](Course::nearest_global)'s answer is among
    ///   the pieces searched, in particular whenever it is within `HINT_WINDOW` of `*hint`, the
    ///   result is identical (same tie-breaking) to `nearest_global`.
    /// - Consequently a query point moving continuously along the course by up to one full piece
    ///   per call is always tracked exactly. A point that jumps elsewhere gets a local minimum
    ///   of the distance; call `nearest_global` (or reset the hint with
    ///   [`piece_at`](Course::piece_at)) after teleporting.
    /// - An out-of-range hint is reduced modulo the piece count. No allocation.
    pub fn nearest(&self, p: Vec2, hint: &mut usize) -> Nearest {
        let n = self.geoms.len();
        let h = *hint % n;
        let mut best_i = h;
        let mut best = self.geoms[h].nearest(p);
        let visit = |i: usize, best_i: &mut usize, best: &mut PieceNearest| {
            let g = &self.geoms[i];
            if g.box_distance_squared(p) > best.distance_squared {
                return;
            }
            let c = g.nearest(p);
            if c.distance_squared < best.distance_squared
                || (c.distance_squared == best.distance_squared && i < *best_i)
            {
                *best = c;
                *best_i = i;
            }
        };
        // Visited offsets from h: lo..=hi.
        let (mut lo, mut hi) = (0isize, 0isize);
        let can_hi =
            |lo: isize, hi: isize| ((hi - lo + 1) as usize) < n && (self.closed || h as isize + hi + 1 < n as isize);
        let can_lo = |lo: isize, hi: isize| ((hi - lo + 1) as usize) < n && (self.closed || h as isize + lo > 0);
        let index = |off: isize| (h as isize + off).rem_euclid(n as isize) as usize;
        for _ in 0..HINT_WINDOW {
            if can_hi(lo, hi) {
                hi += 1;
                visit(index(hi), &mut best_i, &mut best);
            }
            if can_lo(lo, hi) {
                lo -= 1;
                visit(index(lo), &mut best_i, &mut best);
            }
        }
        loop {
            if best_i == index(hi) && best.s >= self.geoms[best_i].length() && can_hi(lo, hi) {
                hi += 1;
                visit(index(hi), &mut best_i, &mut best);
            } else if best_i == index(lo) && best.s <= 0.0 && can_lo(lo, hi) {
                lo -= 1;
                visit(index(lo), &mut best_i, &mut best);
            } else {
                break;
            }
        }
        *hint = best_i;
        self.finish_nearest(p, best_i, &best)
    }

    /// The exhaustive ruler crossing: where the line crosses the segment
    /// `{center + t·dir : |t| <= half_len}`, choosing among all crossings the one with the
    /// smallest `|t|` (Martynenko's "minimal root" of (4.7)); ties go to the lowest piece
    /// index. `None` if the line does not cross the segment (a collinear overlap with a line
    /// piece does not count as a crossing). `dir` is normally a unit vector, then `t` is in m.
    pub fn crossing_global(&self, center: Vec2, dir: Vec2, half_len: Real) -> Option<Crossing> {
        let (lo, hi) = segment_box(center, dir, half_len);
        let mut best: Option<Crossing> = None;
        for i in 0..self.geoms.len() {
            self.visit_crossings(i, center, dir, half_len, lo, hi, &mut best);
        }
        best
    }

    /// The ruler crossing (see [`crossing_global`](Course::crossing_global)), searching the
    /// pieces within [`HINT_WINDOW`] of `*hint` (wrapping on a closed course) and moving the
    /// hint to the piece crossed.
    ///
    /// Contract: whenever `crossing_global`'s answer lies on a piece in that window the result
    /// is identical to it; the ruler (centimetres) is assumed short compared with the pieces.
    /// If the window holds no crossing at all, the whole course is searched (bounding boxes
    /// make that cheap), so `None` always means the line truly misses the ruler. An
    /// out-of-range hint is reduced modulo the piece count. No allocation.
    pub fn crossing(&self, center: Vec2, dir: Vec2, half_len: Real, hint: &mut usize) -> Option<Crossing> {
        let n = self.geoms.len();
        let h = *hint % n;
        let (lo, hi) = segment_box(center, dir, half_len);
        let mut best: Option<Crossing> = None;
        self.visit_crossings(h, center, dir, half_len, lo, hi, &mut best);
        let mut visited = 1;
        for k in 1..=HINT_WINDOW {
            for i in [h as isize + k as isize, h as isize - k as isize] {
                if visited >= n {
                    break;
                }
                let i = if self.closed {
                    i.rem_euclid(n as isize) as usize
                } else if (0..n as isize).contains(&i) {
                    i as usize
                } else {
                    continue;
                };
                visited += 1;
                self.visit_crossings(i, center, dir, half_len, lo, hi, &mut best);
            }
        }
        if best.is_none() {
            best = self.crossing_global(center, dir, half_len);
        }
        if let Some(c) = &best {
            *hint = c.piece;
        }
        best
    }

    #[allow(clippy::too_many_arguments)]
    #[inline]
    fn visit_crossings(
        &self,
        i: usize,
        center: Vec2,
        dir: Vec2,
        half_len: Real,
        lo: Vec2,
        hi: Vec2,
        best: &mut Option<Crossing>,
    ) {
        let g = &self.geoms[i];
        if !g.box_overlaps(lo, hi) {
            return;
        }
        // A crossing at parameter t is |t|·|dir| from `center`, so a piece whose box is
        // farther than the best crossing so far cannot beat it (ties are still examined).
        if let Some(b) = best {
            if g.box_distance_squared(center) > b.t * b.t * dir.norm_squared() {
                return;
            }
        }
        for c in g.crossings(center, dir, half_len).as_slice() {
            let better = match best {
                None => true,
                Some(b) => c.t.abs() < b.t.abs() || (c.t.abs() == b.t.abs() && i < b.piece),
            };
            if better {
                *best = Some(Crossing { t: c.t, s: self.wrap_end(self.starts[i] + c.s), piece: i });
            }
        }
    }
}

/// Bounding box of the segment `{center + t·dir : |t| <= half_len}`.
#[inline]
fn segment_box(center: Vec2, dir: Vec2, half_len: Real) -> (Vec2, Vec2) {
    let ext = Vec2::new(dir.x.abs() * half_len, dir.y.abs() * half_len);
    (center - ext, center + ext)
}

