//! A course: a chain of pieces, open or closed, parameterised by arc length, with the
//! hinted nearest-point and ruler-crossing queries the simulator calls every step.

use crate::math::{Real, Vec2, wrap_angle};

use super::CourseError;
use super::lanes::LaneTable;
use super::piece::{HermiteBox, Piece, PieceGeom, PieceNearest};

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
#[repr(C)]
pub struct Course {
    /// Unique to this geometry (every construction and rebuild draws a new one): what a
    /// [`RulerCache`](super::RulerCache) checks its copy against. First, with the tables every
    /// query reads (`repr(C)`: a cached query touches one line of the course).
    generation: u64,
    geoms: Vec<PieceGeom>,
    /// Per piece, what the hinted queries need besides its geometry.
    slots: Vec<Slot>,
    pieces: Vec<Piece>,
    /// `starts[i]` is the arc length at the start of piece `i`; `starts[n]` is the length.
    starts: Vec<Real>,
    closed: bool,
    corners: Vec<(Real, Real)>,
    /// `joint_tangent[i]`: unit direction used for the side of a point whose nearest point is
    /// the start of piece `i` (`i = n`: the end of the last piece) — the bisector of the two
    /// tangents at a joint, so a point off the outside of a sharp corner is on the outside.
    joint_tangent: Vec<Vec2>,
    bounding_box: (Vec2, Vec2),
    /// The same per piece as fixed-size records, for the group queries on SIMD lanes.
    lanes: LaneTable,
    /// End points and tangents of every piece, kept to be reused by [`Course::rebuild`].
    ends: Vec<PieceEnds>,
    /// A spare geometry set that [`Course::rebuild`] fills, checks and swaps in.
    spare: Vec<PieceGeom>,
    /// Hermite table boxes not in use, for rebuilds.
    pool: Vec<HermiteBox>,
}

/// The source of [`Course`] generations.
static GENERATIONS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);

/// Per-piece data of the hinted queries' fast paths, kept together (one bounds check, no
/// pointer chase to the window pieces in the usual case).
#[derive(Clone, Debug)]
struct Slot {
    /// `starts[i]` and `starts[i + 1]`.
    s0: Real,
    s1: Real,
    /// The pieces searched besides a hint `i`, in the order they are visited.
    window: Window,
    /// Per window piece `j` (in the same order), a half-plane `{x : n·x >= o}` holding it, as
    /// `(n, o)` with `n` a unit vector: `o − n·p` is a lower bound on the distance from `p`
    /// to piece `j`, at the cost of a dot product. Chosen to separate it from piece `i` as
    /// well as a few natural directions allow; `(0, +∞)` for an absent window piece.
    planes: [(Vec2, Real); 2 * HINT_WINDOW],
    /// The padded bounding boxes `(min, max)` of the window pieces, in the same order; an
    /// empty box (`min = +∞`, `max = −∞`) for an absent one.
    boxes: [(Vec2, Vec2); 2 * HINT_WINDOW],
}

impl Slot {
    /// Whether every window piece is certainly farther from `p` than `d` by the half-planes
    /// (with a relative margin far above rounding, so a tie is never declared farther).
    #[inline(always)]
    fn planes_farther(&self, p: Vec2, d: Real) -> bool {
        self.planes.iter().all(|&(n, o)| o - n.dot(p) > d * (1.0 + 1e-12))
    }
}

/// The pieces within [`HINT_WINDOW`] of a hint, in visiting order (`+1, −1, +2, −2, …`,
/// wrapping on a closed course, never a piece twice nor the hint itself).
#[derive(Clone, Debug)]
struct Window {
    len: usize,
    items: [usize; 2 * HINT_WINDOW],
}

impl Window {
    fn new(h: usize, n: usize, closed: bool) -> Window {
        let mut w = Window { len: 0, items: [0; 2 * HINT_WINDOW] };
        // Visited offsets from h: lo..=hi.
        let (mut lo, mut hi) = (0isize, 0isize);
        for _ in 0..HINT_WINDOW {
            if ((hi - lo + 1) as usize) < n && (closed || h as isize + hi + 1 < n as isize) {
                hi += 1;
                w.items[w.len] = wrap_index(h as isize + hi, n);
                w.len += 1;
            }
            if ((hi - lo + 1) as usize) < n && (closed || h as isize + lo > 0) {
                lo -= 1;
                w.items[w.len] = wrap_index(h as isize + lo, n);
                w.len += 1;
            }
        }
        w
    }

    #[inline]
    fn as_slice(&self) -> &[usize] {
        &self.items[..self.len]
    }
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
    /// Heading of the line at the nearest point (rad CCW from `Ox`, in (−π, π]): what
    /// [`Course::heading_at`]`(s)` returns, up to rounding (a few 1e-16 rad on lines and
    /// arcs), without its piece lookup. At a joint it is, like `heading_at`, the heading of
    /// the later piece (so on the outside of a corner the outgoing direction).
    pub heading: Real,
    /// Signed curvature of the line at the nearest point (1/m, positive = turning left): what
    /// [`Course::curvature_at`]`(s)` returns, up to rounding, the later piece's at a joint.
    pub curvature: Real,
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
        let mut course = Course {
            pieces: Vec::with_capacity(pieces.len()),
            geoms: Vec::with_capacity(pieces.len()),
            starts: Vec::new(),
            closed,
            corners: Vec::new(),
            joint_tangent: Vec::new(),
            bounding_box: (Vec2::ZERO, Vec2::ZERO),
            slots: Vec::new(),
            lanes: LaneTable::default(),
            ends: Vec::new(),
            spare: Vec::new(),
            pool: Vec::new(),
            generation: 0,
        };
        course.rebuild(&pieces, closed)?;
        Ok(course)
    }

    /// Makes room for allocation-free [`rebuild`](Course::rebuild)s from up to `pieces`
    /// pieces of which up to `hermites` are Hermite cubics: every table for that many pieces
    /// and, for the Hermite pieces' precomputed geometry, enough boxes for the course and its
    /// spare set.
    pub fn reserve(&mut self, pieces: usize, hermites: usize) {
        let grow = |len: usize, want: usize| want.saturating_sub(len);
        self.pieces.reserve(grow(self.pieces.len(), pieces));
        self.geoms.reserve(grow(self.geoms.len(), pieces));
        self.spare.reserve(grow(self.spare.len(), pieces));
        self.starts.reserve(grow(self.starts.len(), pieces + 1));
        self.corners.reserve(grow(self.corners.len(), pieces + 1));
        self.joint_tangent.reserve(grow(self.joint_tangent.len(), pieces + 1));
        self.slots.reserve(grow(self.slots.len(), pieces));
        self.ends.reserve(grow(self.ends.len(), pieces));
        self.lanes.reserve(pieces);
        let boxes = 2 * hermites;
        self.pool.reserve(grow(self.pool.len(), boxes));
        while self.pool.len() < boxes {
            self.pool.push(PieceGeom::spare_hermite_box());
        }
    }

    /// Rebuilds the course in place from `pieces`, with the checks of [`Course::new`]; on an
    /// error the course is unchanged. After [`Course::reserve`] for at least as many pieces
    /// (and Hermite pieces) allocation-free: what a planner that replans a path in place needs,
    /// e.g. the Snake's spline (4.4) when the beacon estimates change, or a new random course
    /// drawn at an autoreset.
    pub fn rebuild(&mut self, pieces: &[Piece], closed: bool) -> Result<(), CourseError> {
        if pieces.is_empty() {
            return Err(CourseError::Empty);
        }
        let n = pieces.len();
        // The new geometry goes into the spare set, which replaces the current one only when
        // every check passed.
        let mut geoms = std::mem::take(&mut self.spare);
        let pool = &mut self.pool;
        while geoms.len() > n {
            geoms.pop().expect("longer than n").release(pool);
        }
        let current = &self.geoms;
        let checked = (|| {
            for (index, p) in pieces.iter().enumerate() {
                // A piece the current course has at the same index is copied, not recomputed
                // (a replan moves a few of a path's pieces).
                let same = current.get(index).filter(|g| g.piece() == p);
                let made = match (same, index < geoms.len()) {
                    (Some(g), true) => {
                        geoms[index].copy_from(g, pool);
                        Ok(())
                    }
                    (Some(g), false) => {
                        let mut copy =
                            PieceGeom::new_from_pool(Piece::Line { start: Vec2::ZERO, end: Vec2::new(1.0, 0.0) }, pool)
                                .expect("a unit line");
                        copy.copy_from(g, pool);
                        geoms.push(copy);
                        Ok(())
                    }
                    (None, true) => geoms[index].assign(*p, pool),
                    (None, false) => PieceGeom::new_from_pool(*p, pool).map(|g| geoms.push(g)),
                };
                made.map_err(|reason| CourseError::InvalidPiece { index, reason })?;
            }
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
            let length: Real = geoms.iter().map(|g| g.length()).sum();
            if !length.is_finite() {
                return Err(CourseError::LengthOverflow);
            }
            Ok(())
        })();
        if let Err(e) = checked {
            self.spare = geoms;
            return Err(e);
        }
        std::mem::swap(&mut self.geoms, &mut geoms);
        self.spare = geoms;
        self.closed = closed;
        self.generation = GENERATIONS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        self.pieces.clear();
        self.pieces.extend_from_slice(pieces);
        let geoms = &self.geoms;
        self.starts.clear();
        let mut acc = 0.0;
        self.starts.push(acc);
        for g in geoms {
            acc += g.length();
            self.starts.push(acc);
        }
        let starts = &self.starts;
        let jump =
            |prev: &PieceGeom, next: &PieceGeom| wrap_angle(next.heading_at(0.0) - prev.heading_at(prev.length()));
        self.corners.clear();
        if closed {
            let j = jump(&geoms[n - 1], &geoms[0]);
            if j.abs() > CORNER_TOLERANCE {
                self.corners.push((0.0, j));
            }
        }
        for i in 1..n {
            let j = jump(&geoms[i - 1], &geoms[i]);
            if j.abs() > CORNER_TOLERANCE {
                self.corners.push((starts[i], j));
            }
        }
        let bisector = |a: Vec2, b: Vec2| {
            let m = a + b;
            // Opposite tangents (a cusp) have no bisector: fall back to the incoming one.
            if m.norm_squared() > 1e-12 { m.normalized() } else { a }
        };
        let first = geoms[0].tangent_at(0.0);
        let last = geoms[n - 1].tangent_at(geoms[n - 1].length());
        let joint_tangent = &mut self.joint_tangent;
        joint_tangent.clear();
        joint_tangent.push(if closed { bisector(last, first) } else { first });
        for i in 1..n {
            joint_tangent.push(bisector(geoms[i - 1].tangent_at(geoms[i - 1].length()), geoms[i].tangent_at(0.0)));
        }
        joint_tangent.push(if closed { joint_tangent[0] } else { last });
        let mut lo = geoms[0].bounding_box().0;
        let mut hi = geoms[0].bounding_box().1;
        for g in geoms {
            let (a, b) = g.bounding_box();
            lo = Vec2::new(lo.x.min(a.x), lo.y.min(a.y));
            hi = Vec2::new(hi.x.max(b.x), hi.y.max(b.y));
        }
        self.bounding_box = (lo, hi);
        // End points and end tangents of every piece, for the separating half-planes.
        self.ends.clear();
        self.ends.extend(geoms.iter().map(|g| PieceEnds {
            points: [g.start(), g.end()],
            tangents: [g.tangent_at(0.0), g.tangent_at(g.length())],
        }));
        let ends = &self.ends;
        self.slots.clear();
        self.slots.extend((0..n).map(|i| {
            let window = Window::new(i, n, closed);
            let mut planes = [(Vec2::ZERO, Real::INFINITY); 2 * HINT_WINDOW];
            let inf = Vec2::new(Real::INFINITY, Real::INFINITY);
            let mut boxes = [(inf, -inf); 2 * HINT_WINDOW];
            for (k, &j) in window.as_slice().iter().enumerate() {
                planes[k] = separating_plane((&geoms[i], &ends[i]), (&geoms[j], &ends[j]));
                boxes[k] = geoms[j].padded_box();
            }
            Slot { s0: starts[i], s1: starts[i + 1], window, planes, boxes }
        }));
        self.lanes.clear();
        for (g, slot) in geoms.iter().zip(&self.slots) {
            self.lanes.push(g, (slot.s0, slot.s1), &slot.boxes, &slot.planes);
        }
        Ok(())
    }

    /// The records of the group queries ([`super::lanes`]).
    #[inline]
    pub(super) fn lane_table(&self) -> &LaneTable {
        &self.lanes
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

    /// Bytes a course takes on the heap per piece (its geometry and the spare set of rebuilds,
    /// the query tables and the
    /// SIMD records), for estimating the memory of courses not yet drawn.
    pub const BYTES_PER_PIECE: usize = std::mem::size_of::<Piece>()
        + 2 * std::mem::size_of::<PieceGeom>()
        + std::mem::size_of::<Real>()
        + std::mem::size_of::<(Real, Real)>()
        + std::mem::size_of::<Vec2>()
        + std::mem::size_of::<Slot>()
        + super::lanes::LaneTable::RECORD_BYTES;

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

    #[inline(always)]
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
        let s = self.starts[piece] + c.s;
        // A point whose arc length reaches the next piece's start belongs to that piece (as
        // in `heading_at` / `curvature_at`), unless it is the end of an open course.
        let n = self.geoms.len();
        let (heading, curvature) = if s >= self.starts[piece + 1] && (self.closed || piece + 1 < n) {
            let next = &self.geoms[if piece + 1 == n { 0 } else { piece + 1 }];
            (next.start_heading(), next.start_curvature())
        } else {
            (c.heading, c.curvature)
        };
        Nearest { s: self.wrap_end(s), point: c.point, lateral, piece, heading, curvature }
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
    // Inlined: the per-step query returns seven words, which a call hands back through memory.
    #[inline]
    pub fn nearest(&self, p: Vec2, hint: &mut usize) -> Nearest {
        let n = self.geoms.len();
        let h = if *hint < n { *hint } else { *hint % n };
        let g = &self.geoms[h];
        let slot = &self.slots[h];
        let c = g.nearest_inline(p);
        // The typical case: the nearest point is inside the hinted piece and no piece of the
        // window can come as close (their padded boxes or bounding circles are farther, ties
        // included), so the full search below would visit nothing else and walk nowhere.
        let d = c.distance_squared.sqrt();
        if c.s > 0.0
            && c.s < g.length()
            && (slot.planes_farther(p, d) || self.window_is_farther(slot, p, c.distance_squared))
        {
            if *hint != h {
                *hint = h;
            }
            let s = slot.s0 + c.s;
            if s < slot.s1 {
                // `finish_nearest` for a point inside the piece, short of the next one.
                let lateral = if c.tangent.cross(p - c.point) < 0.0 { -d } else { d };
                return Nearest { s, point: c.point, lateral, piece: h, heading: c.heading, curvature: c.curvature };
            }
            return self.finish_nearest(p, h, &c);
        }
        if let Some(near) = self.nearest_at_joint(p, h, &c) {
            if *hint != near.piece {
                *hint = near.piece;
            }
            return near;
        }
        self.nearest_search(p, h, c, hint)
    }

    /// The nearest point when the hinted piece's is one of its end points, the joint with a
    /// neighbour: a robot standing or turning on the spot at a joint (every episode of a course
    /// that starts at a piece's start begins there, and stays there under zero or zero-mean
    /// actions). Both pieces are asked, and if every other window piece is certainly farther
    /// (padded box or bounding circle, ties not farther) the answer is the nearer of the two,
    /// the lower index on a tie: what [`nearest_search`](Course::nearest_search) finds
    /// then, whose outward walk cannot start from a piece's joint end (it starts only from the
    /// outermost piece's far end). `None` where the window search must decide.
    #[inline]
    fn nearest_at_joint(&self, p: Vec2, h: usize, c: &PieceNearest) -> Option<Nearest> {
        let n = self.geoms.len();
        if n < 3 {
            // Two pieces meet at both ends: which joint is unclear.
            return None;
        }
        let g = &self.geoms[h];
        // The neighbour across the joint, and whether it comes before the hinted piece (then
        // the joint is its end, else its start).
        let (nb, before) = if c.s <= 0.0 && (h > 0 || self.closed) {
            (if h == 0 { n - 1 } else { h - 1 }, true)
        } else if c.s >= g.length() && (h + 1 < n || self.closed) {
            (if h + 1 == n { 0 } else { h + 1 }, false)
        } else {
            return None;
        };
        let cn = self.geoms[nb].nearest_inline(p);
        // The neighbour's point at the joint or inside it, not at its other end (where the
        // window search's outward walk would go on).
        let len = self.geoms[nb].length();
        let at_joint = if before { cn.s >= len } else { cn.s <= 0.0 };
        let inside = cn.s > 0.0 && cn.s < len;
        if !(at_joint || inside) {
            return None;
        }
        let (best_i, best) =
            if cn.distance_squared < c.distance_squared || (cn.distance_squared == c.distance_squared && nb < h) {
                (nb, cn)
            } else {
                (h, *c)
            };
        let d2 = best.distance_squared;
        let others_farther = self.slots[h].window.as_slice().iter().filter(|&&j| j != nb).all(|&j| {
            let g = &self.geoms[j];
            g.box_distance_squared(p) > d2 || g.circle_farther_than(p, d2)
        });
        others_farther.then(|| self.finish_nearest(p, best_i, &best))
    }

    /// Whether every window piece is certainly farther from `p` than `sqrt(d2)` by its padded
    /// box or bounding circle (ties are not farther).
    #[inline(always)]
    fn window_is_farther(&self, slot: &Slot, p: Vec2, d2: Real) -> bool {
        slot.window.as_slice().iter().all(|&j| {
            let g = &self.geoms[j];
            g.box_distance_squared(p) > d2 || g.circle_farther_than(p, d2)
        })
    }

    /// The window search and outward walk of [`nearest`](Course::nearest), given the hinted
    /// piece `h` and its nearest point `first`.
    #[inline(never)]
    fn nearest_search(&self, p: Vec2, h: usize, first: PieceNearest, hint: &mut usize) -> Nearest {
        let geoms = &self.geoms[..];
        let n = geoms.len();
        let mut best_i = h;
        let mut best = first;
        // A neighbour is examined only if both its padded box and its padded bounding circle
        // come within the best distance so far (ties included), so skipping never changes
        // the answer.
        let visit = |i: usize, best_i: &mut usize, best: &mut PieceNearest| {
            let g = &geoms[i];
            if g.box_distance_squared(p) > best.distance_squared || g.circle_farther_than(p, best.distance_squared) {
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
        for &i in self.slots[h].window.as_slice() {
            visit(i, &mut best_i, &mut best);
        }
        // Visited offsets from h: lo..=hi (fewer than n of them, so h + offset is within
        // one wrap of the range); the window covered `lo..=hi` around h.
        let (mut lo, mut hi) = (0isize, 0isize);
        let can_hi =
            |lo: isize, hi: isize| ((hi - lo + 1) as usize) < n && (self.closed || h as isize + hi + 1 < n as isize);
        let can_lo = |lo: isize, hi: isize| ((hi - lo + 1) as usize) < n && (self.closed || h as isize + lo > 0);
        for _ in 0..HINT_WINDOW {
            if can_hi(lo, hi) {
                hi += 1;
            }
            if can_lo(lo, hi) {
                lo -= 1;
            }
        }
        let index = |off: isize| wrap_index(h as isize + off, n);
        loop {
            if best_i == index(hi) && best.s >= geoms[best_i].length() && can_hi(lo, hi) {
                hi += 1;
                visit(index(hi), &mut best_i, &mut best);
            } else if best_i == index(lo) && best.s <= 0.0 && can_lo(lo, hi) {
                lo -= 1;
                visit(index(lo), &mut best_i, &mut best);
            } else {
                break;
            }
        }
        if *hint != best_i {
            *hint = best_i;
        }
        self.finish_nearest(p, best_i, &best)
    }

    /// The exhaustive ruler crossing: where the line crosses the segment
    /// `{center + t·dir : |t| <= half_len}`, choosing among all crossings the one with the
    /// smallest `|t|` (Martynenko's "minimal root" of (4.7)); ties go to the lowest piece
    /// index. `None` if the line does not cross the segment (a collinear overlap with a line
    /// piece does not count as a crossing). `dir` is normally a unit vector, then `t` is in m.
    pub fn crossing_global(&self, center: Vec2, dir: Vec2, half_len: Real) -> Option<Crossing> {
        let q = RulerQuery::new(center, dir, half_len)?;
        self.crossing_all::<true>(&q).map(|b| Crossing { t: b.t, s: b.s, piece: b.piece })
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
    ///
    /// A ruler needing only `t` should call [`ruler_crossing`](Course::ruler_crossing), which
    /// skips computing `s`.
    pub fn crossing(&self, center: Vec2, dir: Vec2, half_len: Real, hint: &mut usize) -> Option<Crossing> {
        let q = RulerQuery::new(center, dir, half_len)?;
        self.crossing_hinted::<true>(&q, hint).map(|b| Crossing { t: b.t, s: b.s, piece: b.piece })
    }

    /// [`crossing`](Course::crossing) without the arc length: `(t, piece)` of exactly the
    /// crossing `crossing` finds (same search, same culling, same tie-breaking, the same `t`
    /// bit for bit, the hint moved the same way), or `None` exactly when it finds none.
    ///
    /// The per-step ruler query: on an arc it decides whether a root of the circle equation
    /// lies within the sweep from a cross and a dot product, without the polar angle that
    /// `s` needs (only within 1e-9 rad of an end of the arc does the angle decide, as in
    /// `crossing`), and a Hermite piece skips its arc-length quadrature.
    #[inline]
    pub fn ruler_crossing(&self, center: Vec2, dir: Vec2, half_len: Real, hint: &mut usize) -> Option<(Real, usize)> {
        let q = RulerQuery::new(center, dir, half_len)?;
        self.crossing_hinted::<false>(&q, hint).map(|b| (b.t, b.piece))
    }

    /// [`ruler_crossing`](Course::ruler_crossing), the same to the bit, answered from `cache`
    /// when it can be: when the hinted piece is the one the cache holds a copy of, is crossed,
    /// and no window piece's box overlaps the ruler's (what `ruler_crossing` does then reads
    /// only that piece). Otherwise the course answers, and the cache is refilled for the hint
    /// it leaves. A robot that follows a path of a per-env course (the Snake's virtual ruler)
    /// reads its own few cache lines instead of the course's tables.
    pub fn ruler_crossing_cached(
        &self,
        center: Vec2,
        dir: Vec2,
        half_len: Real,
        hint: &mut usize,
        cache: &mut super::RulerCache,
    ) -> Option<(Real, usize)> {
        let q = RulerQuery::new(center, dir, half_len)?;
        if cache.generation == self.generation && cache.piece == *hint {
            let mut best: Option<Real> = None;
            let (lo, hi) = cache.pad;
            if q.lo.x <= hi.x && q.hi.x >= lo.x && q.lo.y <= hi.y && q.hi.y >= lo.y {
                cache.shape.for_each_crossing(q.center, q.dir, q.half_len, q.dd, q.norm_dir, |t| {
                    if best.is_none_or(|b| t.abs() < b.abs()) {
                        best = Some(t);
                    }
                });
            }
            let overlaps = |&(bmin, bmax): &(Vec2, Vec2)| {
                q.lo.x <= bmax.x && q.hi.x >= bmin.x && q.lo.y <= bmax.y && q.hi.y >= bmin.y
            };
            if let Some(t) = best
                && !cache.window.iter().any(overlaps)
            {
                return Some((t, *hint));
            }
        }
        let found = self.crossing_hinted::<false>(&q, hint).map(|b| (b.t, b.piece));
        cache.fill(self, *hint);
        found
    }

    /// A [`RulerCache`](super::RulerCache) of piece `i` (`i < len`): its generation, padded
    /// box, window boxes and crossing shape.
    pub(super) fn ruler_cache_of(&self, i: usize) -> super::RulerCache {
        let g = &self.geoms[i];
        super::RulerCache {
            generation: self.generation,
            piece: i,
            pad: g.pad_box(),
            window: self.slots[i].boxes,
            shape: g.crossing_shape(),
        }
    }

    #[inline]
    fn crossing_hinted<const WANT_S: bool>(&self, q: &RulerQuery, hint: &mut usize) -> Option<Hit> {
        let n = self.geoms.len();
        let h = if *hint < n { *hint } else { *hint % n };
        let (g, slot) = (&self.geoms[h], &self.slots[h]);
        let mut best: Option<Hit> = None;
        // The hinted piece, inline (`visit_crossings` with nothing found yet).
        if g.box_overlaps(q.lo, q.hi) {
            g.for_each_crossing::<WANT_S>(q.center, q.dir, q.half_len, q.dd, q.norm_dir, |t, s| {
                // Within one piece a tie keeps the first crossing found.
                if best.is_none_or(|b| t.abs() < b.t.abs()) {
                    let s = if WANT_S { self.wrap_end(slot.s0 + s) } else { 0.0 };
                    best = Some(Hit { t, s, piece: h });
                }
            });
        }
        // The window pieces, usually out of the ruler's box: only those that are not pay for
        // the full (out-of-line) visit (which repeats the box test, harmlessly). Absent ones
        // have empty boxes. The visits take and return the best so far by value, so that in
        // the usual case it stays in registers.
        let overlaps =
            |&(bmin, bmax): &(Vec2, Vec2)| q.lo.x <= bmax.x && q.hi.x >= bmin.x && q.lo.y <= bmax.y && q.hi.y >= bmin.y;
        if slot.boxes.iter().any(overlaps) {
            best = self.visit_window_crossings::<WANT_S>(slot, q, best);
        }
        if best.is_none() {
            best = self.crossing_all::<WANT_S>(q);
        }
        if let Some(c) = &best
            && c.piece != *hint
        {
            *hint = c.piece;
        }
        best
    }

    /// The window pieces' part of [`crossing_hinted`](Course::crossing_hinted): every window
    /// piece whose box overlaps the ruler's, in window order.
    #[inline(never)]
    fn visit_window_crossings<const WANT_S: bool>(
        &self,
        slot: &Slot,
        q: &RulerQuery,
        mut best: Option<Hit>,
    ) -> Option<Hit> {
        for (k, &(bmin, bmax)) in slot.boxes.iter().enumerate() {
            if q.lo.x <= bmax.x && q.hi.x >= bmin.x && q.lo.y <= bmax.y && q.hi.y >= bmin.y {
                self.visit_crossings::<WANT_S>(slot.window.items[k], q, &mut best);
            }
        }
        best
    }

    #[cold]
    fn crossing_all<const WANT_S: bool>(&self, q: &RulerQuery) -> Option<Hit> {
        let mut best: Option<Hit> = None;
        for i in 0..self.geoms.len() {
            self.visit_crossings::<WANT_S>(i, q, &mut best);
        }
        best
    }

    #[inline(always)]
    fn visit_crossings<const WANT_S: bool>(&self, i: usize, q: &RulerQuery, best: &mut Option<Hit>) {
        let g = &self.geoms[i];
        if !g.box_overlaps(q.lo, q.hi) {
            return;
        }
        // A crossing at parameter t is |t|·|dir| from `center`, so a piece whose box or circle
        // is farther than the best crossing so far (or than the ruler's reach) cannot beat it
        // (ties are still examined).
        let reach = match best {
            Some(b) => {
                if g.box_distance_squared(q.center) > b.t * b.t * q.dd {
                    return;
                }
                b.t.abs() * q.norm_dir
            }
            None => q.half_len * q.norm_dir,
        };
        if g.circle_out_of_reach(q.center, reach) {
            return;
        }
        g.for_each_crossing::<WANT_S>(q.center, q.dir, q.half_len, q.dd, q.norm_dir, |t, s| {
            let better = match best {
                None => true,
                Some(b) => t.abs() < b.t.abs() || (t.abs() == b.t.abs() && i < b.piece),
            };
            if better {
                let s = if WANT_S { self.wrap_end(self.starts[i] + s) } else { 0.0 };
                *best = Some(Hit { t, s, piece: i });
            }
        });
    }
}

/// A crossing found so far (`s` is 0 when not asked for).
#[derive(Clone, Copy, Debug)]
struct Hit {
    t: Real,
    s: Real,
    piece: usize,
}

/// A valid ruler query `{center + t·dir : |t| <= half_len}` with what every piece test needs.
struct RulerQuery {
    center: Vec2,
    dir: Vec2,
    half_len: Real,
    /// `|dir|²` and `|dir|`.
    dd: Real,
    norm_dir: Real,
    /// Bounding box of the segment.
    lo: Vec2,
    hi: Vec2,
}

impl RulerQuery {
    /// `None` when no piece can report a crossing: a zero or NaN `dir`, a negative or NaN
    /// `half_len`.
    #[inline]
    fn new(center: Vec2, dir: Vec2, half_len: Real) -> Option<RulerQuery> {
        let dd = dir.norm_squared();
        if half_len.is_nan() || half_len < 0.0 || dd.is_nan() || dd <= 0.0 {
            return None;
        }
        let ext = Vec2::new(dir.x.abs() * half_len, dir.y.abs() * half_len);
        Some(RulerQuery { center, dir, half_len, dd, norm_dir: dd.sqrt(), lo: center - ext, hi: center + ext })
    }
}

/// First and last points and unit tangents of a piece (construction only).
#[derive(Clone, Debug)]
struct PieceEnds {
    points: [Vec2; 2],
    tangents: [Vec2; 2],
}

/// A half-plane `(n, o)`, `{x : n·x >= o}`, holding piece `other`, chosen among a few
/// candidate directions (the end tangents of both pieces, the line between their bounding
/// circles' centres, both ways) to maximise the gap `o − max n·x over own`.
fn separating_plane(
    (own, own_ends): (&PieceGeom, &PieceEnds),
    (other, other_ends): (&PieceGeom, &PieceEnds),
) -> (Vec2, Real) {
    let dirs = [
        own_ends.tangents[0],
        own_ends.tangents[1],
        other_ends.tangents[0],
        other_ends.tangents[1],
        (other.bounding_circle().0 - own.bounding_circle().0).normalized(),
    ];
    let mut best = (Vec2::ZERO, Real::NEG_INFINITY);
    let mut best_gap = Real::NEG_INFINITY;
    for n in dirs.iter().flat_map(|&d| [d, -d]) {
        if !(n.norm_squared() > 0.5) {
            continue; // a zero (or NaN) direction
        }
        let o = other.min_dot(n, other_ends.points);
        let gap = o + own.min_dot(-n, own_ends.points);
        if gap > best_gap {
            best_gap = gap;
            best = (n, o);
        }
    }
    best
}

/// `i` reduced modulo `n`; one conditional step in the usual case `−n <= i < 2n`.
#[inline]
fn wrap_index(i: isize, n: usize) -> usize {
    let n = n as isize;
    if (0..n).contains(&i) {
        i as usize
    } else if (0..n).contains(&(i + n)) {
        (i + n) as usize
    } else if (0..n).contains(&(i - n)) {
        (i - n) as usize
    } else {
        i.rem_euclid(n) as usize
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::courses::TurtleStep;
    use crate::math::wrap_angle;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::PI;

    /// A closed G1 course made of two straights and two Hermite U-turns.
    pub(crate) fn hermite_course() -> Course {
        Course::from_turtle(
            Vec2::ZERO,
            0.0,
            &[
                TurtleStep::Line { length: 2.0 },
                TurtleStep::Hermite { to: Vec2::new(2.0, 2.0), heading: PI, q0: 2.5, q1: 2.5 },
                TurtleStep::Line { length: 2.0 },
                TurtleStep::Hermite { to: Vec2::ZERO, heading: 0.0, q0: 4.0, q1: 1.5 },
            ],
            true,
        )
        .unwrap()
    }

    /// Every shipped course plus the Hermite course, with a name for messages.
    pub(crate) fn all_courses() -> Vec<(&'static str, Course)> {
        vec![
            ("straight", Course::straight(5.0)),
            ("circle", Course::circle(1.5)),
            ("quarter_circles", Course::quarter_circles(2.0)),
            ("oval", Course::oval(4.0, 1.5)),
            ("hermite", hermite_course()),
            ("random", Course::random(&Default::default(), &mut ChaCha8Rng::seed_from_u64(7))),
        ]
    }

    /// Dense samples `(s, point)` of a course, spacing ≤ `ds`.
    pub(crate) fn sample(course: &Course, ds: Real) -> Vec<(Real, Vec2)> {
        let n = (course.length() / ds).ceil() as usize;
        (0..=n)
            .map(|k| {
                let s = course.length() * k as Real / n as Real;
                (s, course.point_at(s))
            })
            .collect()
    }

    #[test]
    fn nearest_matches_dense_sampling() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        for (name, course) in all_courses() {
            let samples = sample(&course, 2e-3);
            let (lo, hi) = course.bounding_box();
            for _ in 0..100 {
                let p = Vec2::new(rng.random_range(lo.x - 1.0..hi.x + 1.0), rng.random_range(lo.y - 1.0..hi.y + 1.0));
                let got = course.nearest_global(p);
                let brute = samples.iter().map(|(_, q)| (p - *q).norm()).fold(Real::INFINITY, Real::min);
                let d = got.lateral.abs();
                // No sample may be closer than the answer, and the answer is not farther than
                // the sampling resolution allows.
                assert!(d <= brute + 1e-12, "{name}: {p:?}: got {d}, a sample is at {brute}");
                assert!(brute - d <= 2e-3, "{name}: {p:?}: got {d}, samples {brute}");
                // The reported point is on the course at the reported s, at the reported
                // distance, on the reported side.
                assert!((course.point_at(got.s) - got.point).norm() < 1e-9, "{name}: s/point mismatch");
                assert!(((p - got.point).norm() - d).abs() < 1e-12);
                let side = Vec2::from_angle(course.heading_at(got.s)).cross(p - got.point);
                if side.abs() > 1e-9 {
                    assert_eq!(side > 0.0, got.lateral > 0.0, "{name}: lateral sign");
                }
            }
        }
    }

    /// A robot-like pass along the course: the sensor point wiggles across the line while
    /// advancing by `step` per call; hinted queries must equal the exhaustive ones.
    fn sweep_matches_global(course: &Course, step: Real, laps: Real, wiggle: Real) {
        let mut hint_n = 0usize;
        let mut hint_c = 0usize;
        let mut s = 0.0;
        let mut crossings_seen = 0;
        let mut k = 0;
        while s < laps * course.length() {
            let (q, heading) = course.pose_at(s);
            let offset = wiggle * (0.37 * k as Real).sin();
            let robot_heading = heading + 0.3 * (0.23 * k as Real).sin();
            let p = q + Vec2::from_angle(heading).perp() * offset;
            let hinted = course.nearest(p, &mut hint_n);
            let global = course.nearest_global(p);
            assert_eq!(hinted, global, "nearest at s = {s}");
            assert_eq!(hint_n, global.piece);
            // A ruler through p, across the robot's axis.
            let left = Vec2::from_angle(robot_heading).perp();
            let hc = course.crossing(p, left, 0.1, &mut hint_c);
            let gc = course.crossing_global(p, left, 0.1);
            assert_eq!(hc, gc, "crossing at s = {s}");
            if gc.is_some() {
                crossings_seen += 1;
            }
            s += step;
            k += 1;
        }
        assert!(crossings_seen > k / 2, "the ruler should mostly see the line ({crossings_seen}/{k})");
    }

    #[test]
    fn hinted_queries_follow_a_robot_sweep() {
        for course in [Course::oval(4.0, 1.5), Course::quarter_circles(2.0), hermite_course()] {
            sweep_matches_global(&course, 0.01, 2.0, 0.08);
        }
    }

    #[test]
    fn tiny_courses_hinted_equals_global() {
        let full = Piece::Arc { center: Vec2::new(0.0, 1.0), radius: 1.0, start_angle: -PI / 2.0, sweep: 2.0 * PI };
        let halves = vec![
            Piece::Arc { center: Vec2::new(0.0, 1.0), radius: 1.0, start_angle: -PI / 2.0, sweep: PI },
            Piece::Arc { center: Vec2::new(0.0, 1.0), radius: 1.0, start_angle: PI / 2.0, sweep: PI },
        ];
        for course in
            [Course::new(vec![full], true).unwrap(), Course::new(halves, true).unwrap(), Course::straight(1.0)]
        {
            sweep_matches_global(&course, 0.013, 1.5, 0.05);
        }
    }

    /// At and around every joint (the shortcut of `nearest_at_joint`), with the hint on either
    /// piece: the answer and the hint are the window search's, bit for bit, and the global
    /// one's; points on the joint, a rounding off it, and up to centimetres off in every
    /// direction.
    #[test]
    fn nearest_at_a_joint_is_the_window_search() {
        let mut shortcuts = 0;
        for (name, course) in all_courses() {
            let n = course.piece_geoms().len();
            for j in 0..n {
                let joint = course.point_at(course.starts[j]);
                for &r in &[0.0, 1e-15, 1e-12, 1e-9, 1e-6, 1e-3, 2e-2] {
                    for k in 0..16 {
                        let p = joint + Vec2::from_angle(k as Real * PI / 8.0) * r;
                        // The pieces meeting there (an open course's start has one).
                        let pieces = if j > 0 || course.is_closed() { vec![j, (j + n - 1) % n] } else { vec![j] };
                        for h in pieces {
                            let mut hint = h;
                            let got = course.nearest(p, &mut hint);
                            let (mut hint_ref, g) = (h, &course.geoms[h]);
                            let want = course.nearest_search(p, h, g.nearest_inline(p), &mut hint_ref);
                            assert_eq!(got, want, "{name}: joint {j}, hint {h}, p {p:?}");
                            assert_eq!(hint, hint_ref, "{name}: joint {j}, hint {h}, p {p:?}");
                            assert_eq!(got, course.nearest_global(p), "{name}: joint {j}, hint {h}, p {p:?}");
                            let c = g.nearest_inline(p);
                            shortcuts += usize::from(course.nearest_at_joint(p, h, &c).is_some());
                        }
                    }
                }
            }
        }
        // The shortcut answers most of these points (it is not a dead branch).
        assert!(shortcuts > 1000, "{shortcuts}");
    }

    #[test]
    fn hint_keeps_up_at_one_piece_per_call() {
        let course = Course::oval(4.0, 1.5);
        // Step by the shortest piece length (a full piece) per call, off the line.
        let shortest = course.piece_geoms().iter().map(|g| g.length()).fold(Real::INFINITY, Real::min);
        let mut hint = 0usize;
        let mut s = 0.1;
        for _ in 0..40 {
            let (q, h) = course.pose_at(s);
            let p = q + Vec2::from_angle(h).perp() * 0.3;
            assert_eq!(course.nearest(p, &mut hint), course.nearest_global(p));
            s += shortest;
        }
        // Even a jump over several pieces in one call is followed along the course.
        let random = Course::random(&Default::default(), &mut ChaCha8Rng::seed_from_u64(3));
        let mut hint = 0usize;
        let mut s = 0.0;
        while s < random.length() {
            let p = random.point_at(s);
            let got = random.nearest(p, &mut hint);
            assert!((got.s - s).abs() < 1e-9, "s {s} got {}", got.s);
            s += 1.7;
        }
    }

    #[test]
    fn crossing_signs_follow_the_paper() {
        let course = Course::straight(10.0);
        let mut hint = 0;
        // Robot on the line heading along it; ruler 0.1 m ahead, across the axis.
        let heading: Real = 0.0;
        let robot = Vec2::new(3.0, 0.0);
        let ahead = robot + Vec2::from_angle(heading) * 0.1;
        let left = Vec2::from_angle(heading).perp();
        let c = course.crossing(ahead, left, 0.05, &mut hint).unwrap();
        assert!(c.t.abs() < 1e-15);
        assert!((c.s - 3.1).abs() < 1e-12);
        // Robot 2 cm to the right of the line: the line is to its left, t = +0.02.
        let robot = Vec2::new(3.0, -0.02);
        let c = course.crossing(robot + Vec2::new(0.1, 0.0), left, 0.05, &mut hint).unwrap();
        assert!((c.t - 0.02).abs() < 1e-15);
        // Rotated robot on a circle: the line passes through the ruler's centre.
        let circle = Course::circle(1.0);
        let (p, h) = circle.pose_at(2.0);
        let c = circle.crossing(p, Vec2::from_angle(h).perp(), 0.05, &mut hint).unwrap();
        assert!(c.t.abs() < 1e-12 && (c.s - 2.0).abs() < 1e-12);
        // Out of reach: None from both.
        let far = Vec2::new(3.0, 0.5);
        assert!(course.crossing(far, left, 0.05, &mut hint).is_none());
        assert!(course.crossing_global(far, left, 0.05).is_none());
    }

    #[test]
    fn crossing_picks_the_minimal_root() {
        // A ruler across both straights of a narrow oval (y = 0 and y = 0.2): the nearer
        // branch wins.
        let course = Course::oval(4.0, 0.1);
        let up = Vec2::new(0.0, 1.0);
        let c = course.crossing_global(Vec2::new(2.0, 0.05), up, 1.0).unwrap();
        assert!((c.t + 0.05).abs() < 1e-12 && c.piece == 0);
        let c = course.crossing_global(Vec2::new(2.0, 0.16), up, 1.0).unwrap();
        assert!((c.t - 0.04).abs() < 1e-12 && c.piece == 2);
        // The hinted query sees only its window: from piece 0 the far branch (piece 2) is
        // outside it, from piece 2 the answer is the global one.
        let mut hint = 0;
        let c = course.crossing(Vec2::new(2.0, 0.16), up, 1.0, &mut hint).unwrap();
        assert!((c.t + 0.16).abs() < 1e-12 && c.piece == 0 && hint == 0);
        let mut hint = 2;
        assert_eq!(
            course.crossing(Vec2::new(2.0, 0.16), up, 1.0, &mut hint),
            course.crossing_global(Vec2::new(2.0, 0.16), up, 1.0)
        );
        // An empty window falls back to the whole course and moves the hint.
        let mut hint = 0;
        let c = course.crossing(Vec2::new(2.0, 0.21), up, 0.05, &mut hint).unwrap();
        assert!((c.t + 0.01).abs() < 1e-12 && c.piece == 2 && hint == 2);
        // Through a joint exactly.
        let c = course.crossing(Vec2::new(4.0, 0.0), up, 0.01, &mut hint).unwrap();
        assert!(c.t.abs() < 1e-12 && (c.s - 4.0).abs() < 1e-12);
    }

    #[test]
    fn new_rejects_bad_chains() {
        let a = Piece::Line { start: Vec2::ZERO, end: Vec2::new(1.0, 0.0) };
        let b = Piece::Line { start: Vec2::new(1.0, 1e-3), end: Vec2::new(2.0, 0.0) };
        match Course::new(vec![a, b], false) {
            Err(CourseError::Gap { index: 1, gap }) => assert!((gap - 1e-3).abs() < 1e-12),
            other => panic!("{other:?}"),
        }
        assert!(matches!(Course::new(vec![a], true), Err(CourseError::NotClosed { .. })));
        assert!(matches!(Course::new(vec![], false), Err(CourseError::Empty)));
        let z = Piece::Line { start: Vec2::new(1.0, 0.0), end: Vec2::new(1.0, 0.0) };
        assert!(matches!(Course::new(vec![a, z], false), Err(CourseError::InvalidPiece { index: 1, .. })));
        // The messages say what and where.
        let msg = Course::new(vec![a, b], false).unwrap_err().to_string();
        assert!(msg.contains("piece 1") && msg.contains("m"), "{msg}");
    }

    #[test]
    fn corners_are_reported() {
        // An L: a 90° left corner at s = 1.
        let a = Piece::Line { start: Vec2::ZERO, end: Vec2::new(1.0, 0.0) };
        let b = Piece::Line { start: Vec2::new(1.0, 0.0), end: Vec2::new(1.0, 1.0) };
        let c = Course::new(vec![a, b], false).unwrap();
        assert_eq!(c.corners().len(), 1);
        let (s, j) = c.corners()[0];
        assert!((s - 1.0).abs() < 1e-15 && (j - PI / 2.0).abs() < 1e-12);
        // A triangle: three corners, the closing one at s = 0.
        let p = [Vec2::ZERO, Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
        let tri = (0..3).map(|i| Piece::Line { start: p[i], end: p[(i + 1) % 3] }).collect();
        let tri = Course::new(tri, true).unwrap();
        assert_eq!(tri.corners().len(), 3);
        assert_eq!(tri.corners()[0].0, 0.0);
        // A point off the outside of a sharp (135°) left corner is to the right.
        let a = Piece::Line { start: Vec2::ZERO, end: Vec2::new(1.0, 0.0) };
        let b = Piece::Line { start: Vec2::new(1.0, 0.0), end: Vec2::new(0.0, 1.0) };
        let sharp = Course::new(vec![a, b], false).unwrap();
        for q in [Vec2::new(1.5, 0.1), Vec2::new(1.1, -0.3), Vec2::new(1.3, 0.0)] {
            let near = sharp.nearest_global(q);
            assert!(near.lateral < 0.0 && (near.point - Vec2::new(1.0, 0.0)).norm() < 1e-15, "{q:?}");
        }
        for (_, name) in [(0, "oval"), (1, "hermite")] {
            let c = if name == "oval" { Course::oval(1.0, 1.0) } else { hermite_course() };
            assert!(c.corners().is_empty(), "{name} is G1");
        }
    }

    #[test]
    fn s_wraps_on_closed_and_clamps_on_open() {
        let oval = Course::oval(2.0, 1.0);
        let l = oval.length();
        assert!((oval.point_at(0.3 + 2.0 * l) - oval.point_at(0.3)).norm() < 1e-12);
        assert!((oval.point_at(-0.3) - oval.point_at(l - 0.3)).norm() < 1e-12);
        assert_eq!(oval.normalize_s(l), 0.0);
        let line = Course::straight(2.0);
        assert_eq!(line.point_at(5.0), Vec2::new(2.0, 0.0));
        assert_eq!(line.point_at(-1.0), Vec2::ZERO);
        // NaN in gives NaN out, no panic.
        assert!(oval.point_at(Real::NAN).x.is_nan());
        let mut hint = usize::MAX;
        assert!(oval.nearest(Vec2::new(Real::NAN, 0.0), &mut hint).lateral.is_nan());
        assert!(oval.crossing(Vec2::new(Real::NAN, 0.0), Vec2::new(0.0, 1.0), 0.1, &mut hint).is_none());
    }

    #[test]
    fn nearest_carries_heading_and_curvature_at_s() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for (name, course) in all_courses() {
            let (lo, hi) = course.bounding_box();
            let mut hint = 0;
            for k in 0..2000 {
                let p = if k % 2 == 0 {
                    Vec2::new(rng.random_range(lo.x - 1.0..hi.x + 1.0), rng.random_range(lo.y - 1.0..hi.y + 1.0))
                } else {
                    let (q, h) = course.pose_at(rng.random_range(0.0..course.length()));
                    q + Vec2::from_angle(h).perp() * rng.random_range(-0.2..0.2)
                };
                for near in [course.nearest_global(p), course.nearest(p, &mut hint)] {
                    let (h, kappa) = (course.heading_at(near.s), course.curvature_at(near.s));
                    assert!(
                        wrap_angle(near.heading - h).abs() < 1e-12,
                        "{name} {p:?}: heading {} vs {h}",
                        near.heading
                    );
                    assert!((near.curvature - kappa).abs() < 1e-9 * (1.0 + kappa.abs()), "{name} {p:?}: curvature");
                    assert!(near.heading > -PI && near.heading <= PI);
                }
            }
        }
        // At a corner the later piece's heading, as `heading_at` gives it.
        let a = Piece::Line { start: Vec2::ZERO, end: Vec2::new(1.0, 0.0) };
        let b = Piece::Line { start: Vec2::new(1.0, 0.0), end: Vec2::new(1.0, 1.0) };
        let l = Course::new(vec![a, b], false).unwrap();
        let near = l.nearest_global(Vec2::new(1.5, -0.5));
        assert_eq!((near.point, near.heading), (Vec2::new(1.0, 0.0), l.heading_at(near.s)));
        assert!((near.heading - PI / 2.0).abs() < 1e-15);
    }

    #[test]
    fn ruler_crossing_is_crossing_without_s() {
        let mut rng = ChaCha8Rng::seed_from_u64(6);
        for (name, course) in all_courses() {
            let (lo, hi) = course.bounding_box();
            let n = course.pieces().len();
            for k in 0..3000 {
                let center = if k % 2 == 0 {
                    Vec2::new(rng.random_range(lo.x - 0.2..hi.x + 0.2), rng.random_range(lo.y - 0.2..hi.y + 0.2))
                } else {
                    let g = &course.piece_geoms()[rng.random_range(0..n)];
                    if k % 4 == 1 { g.start() } else { g.point_at(rng.random_range(0.0..g.length())) }
                };
                let dir = Vec2::from_angle(rng.random_range(-PI..PI));
                let half = [0.05, 0.5, 3.0][k % 3];
                let start = rng.random_range(0..n + 2);
                let (mut h1, mut h2) = (start, start);
                let full = course.crossing(center, dir, half, &mut h1);
                let fast = course.ruler_crossing(center, dir, half, &mut h2);
                assert_eq!(fast, full.map(|c| (c.t, c.piece)), "{name} {center:?} {dir:?} {half}");
                assert_eq!(h1, h2);
            }
        }
        // Invalid queries: no crossing, hint untouched.
        let oval = Course::oval(4.0, 1.5);
        let mut hint = 7;
        assert!(oval.ruler_crossing(Vec2::new(1.0, 0.0), Vec2::ZERO, 0.1, &mut hint).is_none());
        assert!(oval.ruler_crossing(Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0), Real::NAN, &mut hint).is_none());
        assert!(oval.ruler_crossing(Vec2::new(Real::NAN, 0.0), Vec2::new(0.0, 1.0), 0.1, &mut hint).is_none());
        assert_eq!(hint, 7);
    }

    #[test]
    fn hinted_queries_equal_global_far_from_the_line() {
        // Larger offsets than a robot sees, so that neighbours are often not culled and the
        // fast paths hand over to the full window search.
        let random = Course::random(&Default::default(), &mut ChaCha8Rng::seed_from_u64(11));
        let mut rng = ChaCha8Rng::seed_from_u64(12);
        for course in [Course::oval(4.0, 1.5), Course::circle(1.0), hermite_course(), random] {
            let n = course.pieces().len();
            let in_window = |h: usize, i: usize| {
                let d = h.abs_diff(i);
                d <= HINT_WINDOW || (course.is_closed() && n - d <= HINT_WINDOW)
            };
            let (mut hn, mut hc) = (0, 0);
            let mut s = 0.0;
            while s < course.length() {
                let (q, h) = course.pose_at(s);
                let p = q + Vec2::from_angle(h).perp() * rng.random_range(-0.9..0.9);
                let global = course.nearest_global(p);
                let before = hn;
                let hinted = course.nearest(p, &mut hn);
                if in_window(before, global.piece) {
                    assert_eq!(hinted, global, "nearest at s = {s}");
                }
                let dir = Vec2::from_angle(rng.random_range(-PI..PI));
                let half = rng.random_range(0.05..1.0);
                let global = course.crossing_global(p, dir, half);
                let before = hc;
                let hinted = course.crossing(p, dir, half, &mut hc);
                match global {
                    Some(g) if in_window(before, g.piece) => assert_eq!(hinted, global, "crossing at s = {s}"),
                    None => assert!(hinted.is_none()),
                    _ => {}
                }
                s += 0.01;
            }
        }
    }

    #[test]
    fn bounding_circles_hold_their_pieces() {
        for (name, course) in all_courses() {
            for g in course.piece_geoms() {
                let (c, r) = g.bounding_circle();
                for k in 0..=200 {
                    let q = g.point_at(g.length() * k as Real / 200.0);
                    assert!((q - c).norm() <= r * (1.0 + 1e-12) + 1e-12, "{name}: {:?}", g.piece());
                }
            }
        }
    }
}

#[cfg(test)]
mod rebuild_tests {
    use super::*;

    fn hermite(p0: Vec2, p1: Vec2, q: Real) -> Piece {
        Piece::Hermite { p0, p1, q0: Vec2::new(q, 0.0), q1: Vec2::new(q, 0.0) }
    }

    /// A rebuilt course answers every query exactly as a new one of the same pieces; a bad
    /// rebuild leaves it as it was.
    #[test]
    fn a_rebuilt_course_equals_a_new_one_and_a_failed_rebuild_changes_nothing() {
        let a = [
            Piece::Line { start: Vec2::ZERO, end: Vec2::new(1.0, 0.0) },
            hermite(Vec2::new(1.0, 0.0), Vec2::new(2.5, 0.4), 1.5),
            hermite(Vec2::new(2.5, 0.4), Vec2::new(4.0, -0.3), 1.5),
        ];
        let b = [
            Piece::Line { start: Vec2::ZERO, end: Vec2::new(1.0, 0.0) },
            hermite(Vec2::new(1.0, 0.0), Vec2::new(2.4, -0.5), 1.2),
            hermite(Vec2::new(2.4, -0.5), Vec2::new(3.9, 0.2), 1.7),
        ];
        let mut c = Course::new(a.to_vec(), false).unwrap();
        c.reserve(4, 3);
        // A different structure in between: more pieces, Hermite ones where lines were.
        let other = [
            hermite(Vec2::ZERO, Vec2::new(1.0, 0.2), 1.0),
            hermite(Vec2::new(1.0, 0.2), Vec2::new(2.0, 0.0), 1.0),
            Piece::Line { start: Vec2::new(2.0, 0.0), end: Vec2::new(3.0, 0.0) },
            hermite(Vec2::new(3.0, 0.0), Vec2::new(4.0, 0.5), 1.0),
        ];
        c.rebuild(&other, false).unwrap();
        c.rebuild(&b, false).unwrap();
        let fresh = Course::new(b.to_vec(), false).unwrap();
        let probe = |c: &Course| -> Vec<u64> {
            let mut v = vec![c.length().to_bits()];
            let mut hint = 0;
            for k in 0..200 {
                let p = Vec2::new(0.02 * k as Real, 0.3 * (0.1 * k as Real).sin());
                let n = c.nearest(p, &mut hint);
                v.extend([n.s, n.lateral, n.heading, n.curvature].map(f64::to_bits));
                let mut h2 = 0;
                if let Some((t, _)) = c.ruler_crossing(p, Vec2::new(0.0, 1.0), 0.5, &mut h2) {
                    v.push(t.to_bits());
                }
            }
            v
        };
        assert_eq!(probe(&c), probe(&fresh));
        let before = probe(&c);
        let gap = [
            Piece::Line { start: Vec2::ZERO, end: Vec2::new(1.0, 0.0) },
            hermite(Vec2::new(1.5, 0.0), Vec2::new(2.0, 0.0), 1.0),
        ];
        assert!(matches!(c.rebuild(&gap, false), Err(CourseError::Gap { index: 1, .. })));
        assert_eq!(probe(&c), before);
    }
}
