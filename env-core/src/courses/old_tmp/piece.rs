//! One piece of a painted line — a segment, a circular arc or a Hermite cubic — and its
//! precomputed geometry ([`PieceGeom`]) with the per-piece queries a [`Course`](super::Course)
//! is built from.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use crate::math::{Real, Vec2, wrap_angle};

use super::numeric::{self, MAX_DEG};

/// Number of sub-intervals of the spline parameter in a Hermite piece's arc-length table.
///
/// 32 intervals with a 5-point Gauss–Legendre rule on each integrate the speed of any
/// reasonable (cusp-free) cubic to ~1e-13 relative while the table (33 reals) stays small
/// enough to live inline in the piece.
pub const HERMITE_TABLE_INTERVALS: usize = 32;

/// Angular slack (rad) and relative parametric slack with which a crossing exactly at a
/// piece end still counts, so a ruler passing through a joint is not lost to rounding.
const END_SLACK: Real = 1e-12;

/// A Hermite piece is rejected as having a cusp when its speed `|R'(t)|` somewhere drops
/// below this fraction of its size (`|P1 − P0| + |Q0| + |Q1|`): its heading is then
/// undefined or numerically meaningless.
const CUSP_TOLERANCE: Real = 1e-6;

/// The user-facing description of one piece of a course (metres and radians).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    /// A straight segment from `start` to `end` (m).
    Line {
        /// First point (m).
        start: Vec2,
        /// Last point (m).
        end: Vec2,
    },
    /// A circular arc: the points `center + radius·(cos φ, sin φ)` for `φ` running from
    /// `start_angle` to `start_angle + sweep`.
    Arc {
        /// Centre of the circle (m).
        center: Vec2,
        /// Radius (m), positive.
        radius: Real,
        /// Polar angle of the first point as seen from the centre (rad, CCW from `Ox`).
        start_angle: Real,
        /// Signed swept angle (rad): positive = counter-clockwise = a left turn,
        /// `0 < |sweep| <= 2π`.
        sweep: Real,
    },
    /// The cubic Hermite spline of Martynenko (4.3):
    /// `R(t) = (2t³−3t²+1)P0 + (−2t³+3t²)P1 + (t³−2t²+t)Q0 + (t³−t²)Q1`, `t ∈ [0, 1]`,
    /// so `R(0) = P0`, `R(1) = P1`, `R'(0) = Q0`, `R'(1) = Q1`.
    Hermite {
        /// First point `P0` (m).
        p0: Vec2,
        /// Last point `P1` (m).
        p1: Vec2,
        /// Parametric velocity at the start, `Q0 = dR/dt(0)` (m per unit `t`).
        q0: Vec2,
        /// Parametric velocity at the end, `Q1 = dR/dt(1)` (m per unit `t`).
        q1: Vec2,
    },
}

impl Piece {
    /// The first point (m).
    pub fn start(&self) -> Vec2 {
        match *self {
            Piece::Line { start, .. } => start,
            Piece::Arc { center, radius, start_angle, .. } => center + Vec2::from_angle(start_angle) * radius,
            Piece::Hermite { p0, .. } => p0,
        }
    }

    /// The last point (m).
    pub fn end(&self) -> Vec2 {
        match *self {
            Piece::Line { end, .. } => end,
            Piece::Arc { center, radius, start_angle, sweep } => {
                center + Vec2::from_angle(start_angle + sweep) * radius
            }
            Piece::Hermite { p1, .. } => p1,
        }
    }
}

/// Why a [`Piece`] cannot be used.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PieceError {
    /// Some coordinate or parameter is NaN or infinite.
    #[error("a coordinate or parameter is not finite")]
    NonFinite,
    /// The piece has no positive, finite length (e.g. a line whose ends coincide).
    #[error("its length {length} m is not positive and finite")]
    BadLength {
        /// The offending length (m).
        length: Real,
    },
    /// An arc's radius is not positive.
    #[error("arc radius {radius} m must be positive")]
    BadRadius {
        /// The offending radius (m).
        radius: Real,
    },
    /// An arc's sweep is zero or more than a full turn.
    #[error("arc sweep {sweep} rad must be non-zero and at most 2π in magnitude")]
    BadSweep {
        /// The offending sweep (rad).
        sweep: Real,
    },
    /// A Hermite cubic whose velocity (nearly) vanishes somewhere: the heading is undefined
    /// at such a cusp.
    #[error(
        "the Hermite cubic has a cusp (its speed falls to {min_speed:e} m per unit t), so its heading is undefined"
    )]
    Cusp {
        /// The smallest speed `|R'(t)|` over `t ∈ [0, 1]`.
        min_speed: Real,
    },
}

/// The point of a piece nearest to a query point (local quantities).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PieceNearest {
    /// Arc length from the start of the piece to the nearest point (m), in `[0, length]`.
    pub s: Real,
    /// The nearest point (m).
    pub point: Vec2,
    /// Unit tangent (direction of travel) at the nearest point.
    pub tangent: Vec2,
    /// Squared distance from the query point to `point` (m²).
    pub distance_squared: Real,
}

/// One place where a piece crosses a query segment `{center + t·dir : |t| <= half_len}`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PieceCrossing {
    /// Segment parameter of the crossing (m if `dir` is a unit vector).
    pub t: Real,
    /// Arc length from the start of the piece to the crossing (m).
    pub s: Real,
}

/// All crossings of one piece with a query segment (at most three: a cubic), stored inline.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PieceCrossings {
    items: [PieceCrossing; 3],
    len: usize,
}

impl PieceCrossings {
    /// The crossings found, in no particular order.
    pub fn as_slice(&self) -> &[PieceCrossing] {
        &self.items[..self.len]
    }

    /// Number of crossings found.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Whether no crossing was found.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    fn push(&mut self, c: PieceCrossing) {
        if self.len < self.items.len() {
            self.items[self.len] = c;
            self.len += 1;
        }
    }
}

/// A [`Piece`] with everything the queries need precomputed: length, bounding box and, for a
/// Hermite cubic, its polynomial coefficients and an arc-length table.
///
/// All queries take the local arc length `s` (m from the piece's start), clamp it to
/// `[0, length]`, and never allocate.
#[derive(Clone, Debug)]
pub struct PieceGeom {
    piece: Piece,
    length: Real,
    bb_min: Vec2,
    bb_max: Vec2,
    /// The box inflated by a hair, so that rounding in evaluated points can never make the
    /// box-based lower bounds exceed a true distance (used for pruning).
    pad_min: Vec2,
    pad_max: Vec2,
    shape: Shape,
}

// Inline by design (no pointer chase in the per-step queries): the Hermite variant carries
// its arc-length table, making lines and arcs pay its size in memory, not in cache lines.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
enum Shape {
    Line {
        start: Vec2,
        /// Unit direction of travel.
        dir: Vec2,
        /// Its angle (rad).
        heading: Real,
    },
    Arc {
        center: Vec2,
        radius: Real,
        start_angle: Real,
        /// `+1` for a left (CCW) turn, `−1` for a right one.
        sign: Real,
        abs_sweep: Real,
        /// Unit vector from the centre to the first point.
        u0: Vec2,
        /// Heading at the start (rad, in (−π, π]).
        heading0: Real,
    },
    Hermite(HermiteGeom),
}

/// Power-basis form `R(t) = a t³ + b t² + c t + d` of a Hermite cubic plus the cumulative
/// arc length at `t = k / HERMITE_TABLE_INTERVALS`.
#[derive(Clone, Debug)]
struct HermiteGeom {
    a: Vec2,
    b: Vec2,
    c: Vec2,
    d: Vec2,
    cum: [Real; HERMITE_TABLE_INTERVALS + 1],
}

impl HermiteGeom {
    fn new(p0: Vec2, p1: Vec2, q0: Vec2, q1: Vec2) -> Self {
        // Collecting the basis polynomials of (4.3) by powers of t.
        let a = (p0 - p1) * 2.0 + q0 + q1;
        let b = (p1 - p0) * 3.0 - q0 * 2.0 - q1;
        let mut h = HermiteGeom { a, b, c: q0, d: p0, cum: [0.0; HERMITE_TABLE_INTERVALS + 1] };
        for k in 0..HERMITE_TABLE_INTERVALS {
            let t0 = k as Real / HERMITE_TABLE_INTERVALS as Real;
            let t1 = (k + 1) as Real / HERMITE_TABLE_INTERVALS as Real;
            h.cum[k + 1] = h.cum[k] + h.integrate_speed(t0, t1);
        }
        h
    }

    #[inline]
    fn pos(&self, t: Real) -> Vec2 {
        ((self.a * t + self.b) * t + self.c) * t + self.d
    }

    #[inline]
    fn vel(&self, t: Real) -> Vec2 {
        (self.a * (3.0 * t) + self.b * 2.0) * t + self.c
    }

    #[inline]
    fn acc(&self, t: Real) -> Vec2 {
        self.a * (6.0 * t) + self.b * 2.0
    }

    #[inline]
    fn speed(&self, t: Real) -> Real {
        // sqrt(norm²) rather than hypot: several times faster and no overflow risk at
        // course scales.
        self.vel(t).norm_squared().sqrt()
    }

    #[inline]
    fn integrate_speed(&self, t0: Real, t1: Real) -> Real {
        numeric::gauss_legendre_5(t0, t1, |t| self.speed(t))
    }

    fn length(&self) -> Real {
        self.cum[HERMITE_TABLE_INTERVALS]
    }

    /// Table interval holding parameter `t`.
    #[inline]
    fn interval_of_param(t: Real) -> usize {
        // `as usize` saturates (NaN → 0), and the `min` keeps t = 1 in the last interval.
        ((t * HERMITE_TABLE_INTERVALS as Real) as usize).min(HERMITE_TABLE_INTERVALS - 1)
    }

    /// Arc length from `t = 0` to `t` (m).
    fn arc_length_at_param(&self, t: Real) -> Real {
        if t <= 0.0 {
            return 0.0;
        }
        if t >= 1.0 {
            return self.length();
        }
        let k = Self::interval_of_param(t);
        let t0 = k as Real / HERMITE_TABLE_INTERVALS as Real;
        self.cum[k] + self.integrate_speed(t0, t)
    }

    /// The spline parameter at arc length `s` (table lookup, then Newton on
    /// `S(t) − s`, whose derivative is the speed, kept inside the table interval).
    fn param_at(&self, s: Real) -> Real {
        let len = self.length();
        if s <= 0.0 {
            return 0.0;
        }
        if s >= len {
            return 1.0;
        }
        let k = self.cum[1..HERMITE_TABLE_INTERVALS].partition_point(|&c| c <= s);
        let t0 = k as Real / HERMITE_TABLE_INTERVALS as Real;
        let t1 = (k + 1) as Real / HERMITE_TABLE_INTERVALS as Real;
        let seg = self.cum[k + 1] - self.cum[k];
        let mut t = if seg > 0.0 { t0 + (t1 - t0) * ((s - self.cum[k]) / seg) } else { t0 };
        for _ in 0..8 {
            let f = self.cum[k] + self.integrate_speed(t0, t) - s;
            let sp = self.speed(t);
            if sp.is_nan() || sp <= 0.0 {
                break;
            }
            t = (t - f / sp).clamp(t0, t1);
            // Newton converges quadratically with a constant ~ |R''| / |R'|² (of order 1/m
            // for a cusp-free piece): once the arc-length error is below 1e-9 m this last
            // step brings it to rounding, so it need not be re-evaluated.
            if f.abs() <= 1e-9 {
                break;
            }
        }
        t
    }

    /// The smallest speed over `t ∈ [0, 1]`: at an end or where `d|R'|²/dt = 0`, a cubic.
    fn min_speed(&self) -> Real {
        let (a, b, c) = (self.a, self.b, self.c);
        // d/dt |3a t² + 2b t + c|² / 2 = (3a t² + 2b t + c)·(6a t + 2b)
        let cubic = [2.0 * b.dot(c), 4.0 * b.dot(b) + 6.0 * a.dot(c), 18.0 * a.dot(b), 18.0 * a.dot(a)];
        let mut roots = [0.0; MAX_DEG];
        let n = numeric::roots_in(&cubic, 0.0, 1.0, &mut roots);
        roots[..n].iter().fold(self.speed(0.0).min(self.speed(1.0)), |m, &t| m.min(self.speed(t)))
    }
}

impl PieceGeom {
    /// Validates `piece` and precomputes its geometry.
    pub fn new(piece: Piece) -> Result<PieceGeom, PieceError> {
        let finite = |v: Vec2| v.x.is_finite() && v.y.is_finite();
        let (length, shape) = match piece {
            Piece::Line { start, end } => {
                if !(finite(start) && finite(end)) {
                    return Err(PieceError::NonFinite);
                }
                let length = (end - start).norm();
                check_length(length)?;
                let dir = (end - start) * (1.0 / length);
                (length, Shape::Line { start, dir, heading: dir.angle() })
            }
            Piece::Arc { center, radius, start_angle, sweep } => {
                if !(finite(center) && radius.is_finite() && start_angle.is_finite() && sweep.is_finite()) {
                    return Err(PieceError::NonFinite);
                }
                if radius <= 0.0 {
                    return Err(PieceError::BadRadius { radius });
                }
                if sweep == 0.0 || sweep.abs() > TAU * (1.0 + 1e-12) {
                    return Err(PieceError::BadSweep { sweep });
                }
                let length = radius * sweep.abs();
                check_length(length)?;
                let shape = Shape::Arc {
                    center,
                    radius,
                    start_angle,
                    sign: sweep.signum(),
                    abs_sweep: sweep.abs(),
                    u0: Vec2::from_angle(start_angle),
                    heading0: wrap_angle(start_angle + sweep.signum() * FRAC_PI_2),
                };
                (length, shape)
            }
            Piece::Hermite { p0, p1, q0, q1 } => {
                if !(finite(p0) && finite(p1) && finite(q0) && finite(q1)) {
                    return Err(PieceError::NonFinite);
                }
                let h = HermiteGeom::new(p0, p1, q0, q1);
                let scale = (p1 - p0).norm() + q0.norm() + q1.norm();
                let min_speed = h.min_speed();
                if min_speed.is_nan() || min_speed <= CUSP_TOLERANCE * scale {
                    return Err(PieceError::Cusp { min_speed });
                }
                let length = h.length();
                check_length(length)?;
                (length, Shape::Hermite(h))
            }
        };
        let z = Vec2::ZERO;
        let mut g = PieceGeom { piece, length, bb_min: z, bb_max: z, pad_min: z, pad_max: z, shape };
        let (lo, hi) = g.compute_bounding_box();
        let pad = 1e-9 * (1.0 + (hi - lo).norm() + lo.x.abs().max(lo.y.abs()).max(hi.x.abs()).max(hi.y.abs()));
        g.bb_min = lo;
        g.bb_max = hi;
        g.pad_min = lo - Vec2::new(pad, pad);
        g.pad_max = hi + Vec2::new(pad, pad);
        Ok(g)
    }

    /// The piece this geometry was built from.
    pub fn piece(&self) -> &Piece {
        &self.piece
    }

    /// Arc length of the piece (m).
    pub fn length(&self) -> Real {
        self.length
    }

    /// The first point (m).
    pub fn start(&self) -> Vec2 {
        self.point_at(0.0)
    }

    /// The last point (m).
    pub fn end(&self) -> Vec2 {
        self.point_at(self.length)
    }

    /// Axis-aligned bounding box `(min, max)` of the piece (m), tight up to rounding.
    pub fn bounding_box(&self) -> (Vec2, Vec2) {
        (self.bb_min, self.bb_max)
    }

    /// The point at local arc length `s` (m).
    pub fn point_at(&self, s: Real) -> Vec2 {
        let s = s.clamp(0.0, self.length);
        match &self.shape {
            Shape::Line { start, dir, .. } => *start + *dir * s,
            Shape::Arc { center, radius, start_angle, sign, .. } => {
                *center + Vec2::from_angle(start_angle + sign * s / radius) * *radius
            }
            Shape::Hermite(h) => match self.piece {
                // Exactly P1 (the power form rounds), so consecutive pieces join exactly.
                Piece::Hermite { p1, .. } if s >= self.length => p1,
                _ => h.pos(h.param_at(s)),
            },
        }
    }

    /// Unit tangent (direction of travel) at local arc length `s`.
    pub fn tangent_at(&self, s: Real) -> Vec2 {
        let s = s.clamp(0.0, self.length);
        match &self.shape {
            Shape::Line { dir, .. } => *dir,
            Shape::Arc { radius, start_angle, sign, .. } => {
                Vec2::from_angle(start_angle + sign * s / radius).perp() * *sign
            }
            Shape::Hermite(h) => h.vel(h.param_at(s)).normalized(),
        }
    }

    /// Heading (tangent angle, rad CCW from `Ox`, in (−π, π]) at local arc length `s`.
    pub fn heading_at(&self, s: Real) -> Real {
        match &self.shape {
            Shape::Line { heading, .. } => *heading,
            Shape::Arc { radius, sign, heading0, .. } => {
                // No trigonometry: the heading advances linearly, by at most 2π, so two
                // conditional wraps replace the (slow) fmod of `wrap_angle`.
                let mut h = heading0 + sign * (s.clamp(0.0, self.length) / radius);
                if h > PI {
                    h -= TAU;
                }
                if h > PI {
                    h -= TAU;
                }
                if h <= -PI {
                    h += TAU;
                }
                if h <= -PI {
                    h += TAU;
                }
                h
            }
            Shape::Hermite(h) => h.vel(h.param_at(s.clamp(0.0, self.length))).angle(),
        }
    }

    /// Signed curvature (1/m, positive when turning left) at local arc length `s`.
    pub fn curvature_at(&self, s: Real) -> Real {
        match &self.shape {
            Shape::Line { .. } => 0.0,
            Shape::Arc { radius, sign, .. } => sign / radius,
            Shape::Hermite(h) => {
                let t = h.param_at(s.clamp(0.0, self.length));
                let v = h.vel(t);
                let sp2 = v.norm_squared();
                // κ = (R' × R'') / |R'|³; the cusp check at construction keeps sp2 > 0.
                if sp2 > 0.0 { v.cross(h.acc(t)) / (sp2 * sp2.sqrt()) } else { 0.0 }
            }
        }
    }

    /// Squared distance (m²) from `p` to this piece's bounding box: a lower bound on the
    /// squared distance to the piece, used to skip pieces cheaply.
    #[inline]
    pub(crate) fn box_distance_squared(&self, p: Vec2) -> Real {
        let dx = (self.pad_min.x - p.x).max(p.x - self.pad_max.x).max(0.0);
        let dy = (self.pad_min.y - p.y).max(p.y - self.pad_max.y).max(0.0);
        dx * dx + dy * dy
    }

    /// Whether this piece's (slightly inflated) bounding box overlaps the box `[lo, hi]`.
    #[inline]
    pub(crate) fn box_overlaps(&self, lo: Vec2, hi: Vec2) -> bool {
        lo.x <= self.pad_max.x && hi.x >= self.pad_min.x && lo.y <= self.pad_max.y && hi.y >= self.pad_min.y
    }

    /// The point of the piece nearest to `p`. Ties (equidistant points) go to the smaller
    /// `s`, so the answer is a deterministic function of `p`.
    pub fn nearest(&self, p: Vec2) -> PieceNearest {
        match &self.shape {
            Shape::Line { start, dir, .. } => {
                let s = (p - *start).dot(*dir).clamp(0.0, self.length);
                let point = *start + *dir * s;
                PieceNearest { s, point, tangent: *dir, distance_squared: (p - point).norm_squared() }
            }
            Shape::Arc { center, radius, sign, abs_sweep, u0, .. } => {
                let v = p - *center;
                let r = v.norm_squared().sqrt();
                let mut rel = (sign * u0.cross(v)).atan2(u0.dot(v));
                if rel < 0.0 {
                    rel += TAU;
                }
                if r > 0.0 && rel <= *abs_sweep {
                    let u = v * (1.0 / r);
                    let point = *center + u * *radius;
                    let s = (radius * rel).min(self.length);
                    PieceNearest { s, point, tangent: u.perp() * *sign, distance_squared: (p - point).norm_squared() }
                } else {
                    // Outside the swept sector (or at the centre): one of the end points.
                    let a = self.end_nearest(p, 0.0);
                    let b = self.end_nearest(p, self.length);
                    if b.distance_squared < a.distance_squared { b } else { a }
                }
            }
            Shape::Hermite(h) => {
                // Critical points of |R(t) − p|²: roots of (R(t) − p)·R'(t), a quintic.
                let (a, b, c) = (h.a, h.b, h.c);
                let e = h.d - p;
                let quintic = [
                    c.dot(e),
                    c.dot(c) + 2.0 * b.dot(e),
                    3.0 * b.dot(c) + 3.0 * a.dot(e),
                    4.0 * a.dot(c) + 2.0 * b.dot(b),
                    5.0 * a.dot(b),
                    3.0 * a.dot(a),
                ];
                let mut roots = [0.0; MAX_DEG];
                let n = numeric::roots_in(&quintic, 0.0, 1.0, &mut roots);
                let mut best_t = 0.0;
                let mut best_d2 = (h.d - p).norm_squared();
                for &t in roots[..n].iter().chain(std::iter::once(&1.0)) {
                    let d2 = (h.pos(t) - p).norm_squared();
                    if d2 < best_d2 {
                        best_d2 = d2;
                        best_t = t;
                    }
                }
                let point = h.pos(best_t);
                PieceNearest {
                    s: h.arc_length_at_param(best_t),
                    point,
                    tangent: h.vel(best_t).normalized(),
                    distance_squared: (p - point).norm_squared(),
                }
            }
        }
    }

    fn end_nearest(&self, p: Vec2, s: Real) -> PieceNearest {
        let point = self.point_at(s);
        PieceNearest { s, point, tangent: self.tangent_at(s), distance_squared: (p - point).norm_squared() }
    }

    /// Where the piece crosses the segment `{center + t·dir : |t| <= half_len}` (`dir` need not
    /// be unit; `t` is in units of `|dir|`). A segment collinear with a line piece, a zero
    /// `dir` or a negative/NaN `half_len` give no crossing; a tangential touch gives at most
    /// the touching point; never NaN.
    pub fn crossings(&self, center: Vec2, dir: Vec2, half_len: Real) -> PieceCrossings {
        let mut out = PieceCrossings::default();
        let dd = dir.norm_squared();
        if half_len.is_nan() || half_len < 0.0 || dd.is_nan() || dd <= 0.0 {
            return out;
        }
        match &self.shape {
            Shape::Line { start, dir: e, .. } => {
                // start + s·e = center + t·dir, a 2×2 linear system solved by Cramer's rule.
                let denom = e.cross(dir);
                if denom.abs() <= 1e-12 * dd.sqrt() {
                    return out; // parallel: no transversal crossing
                }
                let w = center - *start;
                let s = w.cross(dir) / denom;
                let t = w.cross(*e) / denom;
                let slack = END_SLACK * (1.0 + self.length);
                if t.abs() <= half_len && s >= -slack && s <= self.length + slack {
                    out.push(PieceCrossing { t, s: s.clamp(0.0, self.length) });
                }
            }
            Shape::Arc { center: cc, radius, sign, abs_sweep, u0, .. } => {
                // |center + t·dir − cc|² = r²: dd t² + 2 b t + k = 0.
                let m = center - *cc;
                let b = dir.dot(m);
                let k = m.norm_squared() - radius * radius;
                let disc = b * b - dd * k;
                if disc.is_nan() || disc < 0.0 {
                    return out;
                }
                // Numerically stable pair of roots (no cancellation in either).
                let q = -(b + disc.sqrt().copysign(b));
                let mut roots = [0.0; 2];
                let nr = if q != 0.0 {
                    roots = [q / dd, k / q];
                    2
                } else {
                    1 // b = 0 and disc = 0: the double root t = 0
                };
                for &t in &roots[..nr] {
                    if t.is_nan() || t.abs() > half_len {
                        continue;
                    }
                    let v = m + dir * t;
                    let mut rel = (sign * u0.cross(v)).atan2(u0.dot(v));
                    if rel < 0.0 {
                        rel += TAU;
                    }
                    if rel >= TAU - END_SLACK {
                        rel = 0.0;
                    }
                    if rel <= abs_sweep + END_SLACK {
                        out.push(PieceCrossing { t, s: (radius * rel).min(self.length) });
                    }
                }
            }
            Shape::Hermite(h) => {
                // Martynenko's (4.10): dir × (R(u) − center) = 0, a cubic in the spline
                // parameter u.
                let cubic = [dir.cross(h.d - center), dir.cross(h.c), dir.cross(h.b), dir.cross(h.a)];
                let mut roots = [0.0; MAX_DEG];
                let n = numeric::roots_in(&cubic, -END_SLACK, 1.0 + END_SLACK, &mut roots);
                for &u in &roots[..n] {
                    let u = u.clamp(0.0, 1.0);
                    let t = dir.dot(h.pos(u) - center) / dd;
                    if t.abs() <= half_len {
                        out.push(PieceCrossing { t, s: h.arc_length_at_param(u) });
                    }
                }
            }
        }
        out
    }

    fn compute_bounding_box(&self) -> (Vec2, Vec2) {
        let mut lo = self.start();
        let mut hi = lo;
        let mut add = |q: Vec2| {
            lo = Vec2::new(lo.x.min(q.x), lo.y.min(q.y));
            hi = Vec2::new(hi.x.max(q.x), hi.y.max(q.y));
        };
        add(self.end());
        match &self.shape {
            Shape::Line { .. } => {}
            Shape::Arc { center, radius, start_angle, sign, abs_sweep, .. } => {
                // Axis extremes are at polar angles k·π/2 inside the swept range.
                let from = if *sign > 0.0 { *start_angle } else { start_angle - abs_sweep };
                let to = from + abs_sweep;
                let mut k = (from / FRAC_PI_2).ceil();
                while k * FRAC_PI_2 <= to {
                    add(*center + Vec2::from_angle(k * FRAC_PI_2) * *radius);
                    k += 1.0;
                }
            }
            Shape::Hermite(h) => {
                // Per-axis extremes where a component of R' vanishes (quadratics).
                let mut roots = [0.0; MAX_DEG];
                for (c1, c2, c3) in [(h.c.x, h.b.x, h.a.x), (h.c.y, h.b.y, h.a.y)] {
                    let n = numeric::roots_in(&[c1, 2.0 * c2, 3.0 * c3], 0.0, 1.0, &mut roots);
                    for &t in &roots[..n] {
                        add(h.pos(t));
                    }
                }
            }
        }
        (lo, hi)
    }

    /// Hermite internals for tests: position and velocity at spline parameter `t`.
    #[cfg(test)]
    pub(crate) fn hermite_eval(&self, t: Real) -> Option<(Vec2, Vec2)> {
        match &self.shape {
            Shape::Hermite(h) => Some((h.pos(t), h.vel(t))),
            _ => None,
        }
    }

    /// Hermite internals for tests: arc length at spline parameter `t`.
    #[cfg(test)]
    pub(crate) fn hermite_arc_length_at_param(&self, t: Real) -> Option<Real> {
        match &self.shape {
            Shape::Hermite(h) => Some(h.arc_length_at_param(t)),
            _ => None,
        }
    }
}

fn check_length(length: Real) -> Result<(), PieceError> {
    if length > 0.0 && length.is_finite() { Ok(()) } else { Err(PieceError::BadLength { length }) }
}

