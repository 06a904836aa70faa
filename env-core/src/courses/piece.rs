//! One piece of a painted line — a segment, a circular arc or a Hermite cubic — and its
//! precomputed geometry ([`PieceGeom`]) with the per-piece queries a [`Course`](super::Course)
//! is built from.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use crate::math::{Real, Vec2, wrap_angle};
use crate::simd::Lane;

use super::numeric::{self, MAX_DEG};

/// Number of sub-intervals of the spline parameter in a Hermite piece's arc-length table.
///
/// 32 intervals with a 5-point Gauss–Legendre rule on each integrate the speed of any
/// reasonable (cusp-free) cubic to ~1e-13 relative while the table (33 reals) stays small
/// enough to live inline in the piece.
pub const HERMITE_TABLE_INTERVALS: usize = 32;

/// Angular slack (rad) and relative parametric slack with which a crossing exactly at a
/// piece end still counts, so a ruler passing through a joint is not lost to rounding.
pub(super) const END_SLACK: Real = 1e-12;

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
    /// Heading of the piece at `point` (rad CCW from `Ox`, in (−π, π]): what
    /// [`PieceGeom::heading_at`]`(s)` gives, up to rounding, computed from quantities the search
    /// already has (a constant on a line, the polar angle on an arc, the derivative at the
    /// found spline parameter on a Hermite cubic).
    pub heading: Real,
    /// Signed curvature of the piece at `point` (1/m, positive when turning left): what
    /// [`PieceGeom::curvature_at`]`(s)` gives, up to rounding.
    pub curvature: Real,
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

/// A [`Piece`] with everything the queries need precomputed: length, bounding box and circle
/// and, for a Hermite cubic, its polynomial coefficients and an arc-length table (boxed, so
/// lines and arcs stay small).
///
/// All queries take the local arc length `s` (m from the piece's start), clamp it to
/// `[0, length]`, and never allocate.
#[derive(Clone, Debug)]
pub struct PieceGeom {
    shape: Shape,
    length: Real,
    /// The box inflated by a hair, so that rounding in evaluated points can never make the
    /// box-based lower bounds exceed a true distance (used for pruning).
    pad_min: Vec2,
    pad_max: Vec2,
    /// A circle holding the whole piece, its radius inflated like the padded box (pruning).
    circle_center: Vec2,
    circle_radius: Real,
    /// `heading_at(0)` and `curvature_at(0)`: a query whose nearest point is the joint
    /// ending the previous piece reports these (the later piece owns the joint).
    start_heading: Real,
    start_curvature: Real,
    bb_min: Vec2,
    bb_max: Vec2,
    /// The unpadded bounding-circle radius (m).
    circle_radius_tight: Real,
    piece: Piece,
}

/// Sine of the angular margin by which an arc's sector test must be clear before it is
/// trusted without computing the polar angle: far above rounding (1e-16) and
/// [`END_SLACK`], far below anything geometric.
pub(super) const SECTOR_MARGIN: Real = 1e-9;

/// Where a point lies relative to an arc's swept sector, decided from cross products.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Sector {
    /// Inside, by more than [`SECTOR_MARGIN`] from both bounding rays.
    Inside,
    /// Outside, by more than [`SECTOR_MARGIN`] from both bounding rays.
    Outside,
    /// Too close to a bounding ray (or the centre) to tell without the angle.
    Unsure,
}

/// An arc's heading `heading0 + sign·delta` wrapped into (−π, π] without the slow fmod: the
/// heading advances by at most 2π, so two conditional wraps each way suffice.
#[inline(always)]
fn arc_heading(heading0: Real, sign: Real, delta: Real) -> Real {
    // Nested, so the usual case costs two comparisons: after a wrap in one direction the
    // other's condition cannot hold (h − 2π is exact for h in (π, 4π], so it stays > −π).
    let mut h = heading0 + sign * delta;
    if h > PI {
        h -= TAU;
        if h > PI {
            h -= TAU;
        }
    } else if h <= -PI {
        h += TAU;
        if h <= -PI {
            h += TAU;
        }
    }
    h
}

/// [`arc_heading`] on SIMD lanes, the same operations and wraps by selects.
#[inline(always)]
pub(super) fn arc_heading_lanes<S: Lane>(heading0: S, sign: S, delta: S) -> S {
    let (pi, tau) = (S::splat(PI), S::splat(TAU));
    let h = heading0.add(sign.mul(delta));
    let over = h.gt(pi);
    let h1 = S::select(over, h.sub(tau), h);
    let h2 = S::select(S::and(over, h1.gt(pi)), h1.sub(tau), h1);
    // `h <= −π` excludes `h > π`, so the second branch reads `h` itself.
    let under = h.le(pi.neg());
    let h3 = S::select(under, h.add(tau), h2);
    S::select(S::and(under, h3.le(pi.neg())), h3.add(tau), h3)
}

#[derive(Clone, Debug)]
enum Shape {
    Line {
        start: Vec2,
        /// Unit direction of travel.
        dir: Vec2,
        /// Its angle (rad).
        heading: Real,
    },
    Arc(ArcGeom),
    Hermite(Box<HermiteGeom>),
}

/// A circular arc with the unit vectors and constants its queries use.
#[derive(Clone, Debug)]
struct ArcGeom {
    center: Vec2,
    radius: Real,
    start_angle: Real,
    /// `+1` for a left (CCW) turn, `−1` for a right one.
    sign: Real,
    abs_sweep: Real,
    /// Unit vectors from the centre to the first and the last point (the latter exactly as
    /// `point_at(length)` computes it).
    u0: Vec2,
    u1: Vec2,
    /// `sign · u0` and `sign · u1`: cross products with them measure angles in the direction
    /// of travel.
    su0: Vec2,
    su1: Vec2,
    /// Unit vector from the centre to the arc's middle point and `sign ·` it.
    umid: Vec2,
    smid: Vec2,
    /// Half the sweep and its sine and cosine.
    half_sweep: Real,
    sin_half: Real,
    cos_half: Real,
    /// Heading at the start (rad, in (−π, π]) and at the end (`heading_at(length)`).
    heading0: Real,
    heading1: Real,
    /// `sign / radius`.
    curvature: Real,
}

impl ArcGeom {
    /// Where `v` (a point relative to the centre, `r = |v|`) lies against the sector and, if
    /// `Inside` and `WANT_ANGLE`, its polar angle from the first radius in the direction of
    /// travel (else 0). `Inside`/`Outside` are only claimed by a margin of `SECTOR_MARGIN`
    /// (as a sine) that dwarfs rounding, so they agree with what the angle itself would
    /// decide; near the bounding rays the answer is `Unsure` and the caller decides with
    /// [`exact_angle`](ArcGeom::exact_angle).
    ///
    /// An arc of at most a half turn is the intersection of the half-planes to the left of
    /// its first radius and to the right of its last one; when the angle is wanted it is
    /// tested against its middle radius instead: the point is inside iff its angle `φ` from
    /// it has `|φ| < α/2`, i.e. `r sin(α/2 − |φ|) > 0`, and then `umid · v > 0`, so the angle
    /// is `α/2 + atan(smid × v / umid · v)`. A longer arc is the union of the two half-planes.
    #[inline(always)]
    fn locate<const WANT_ANGLE: bool>(&self, v: Vec2, r: Real) -> (Sector, Real) {
        let tau = SECTOR_MARGIN * r;
        if self.abs_sweep <= PI && !WANT_ANGLE {
            // The intersection of the half-planes left of the first radius and right of the
            // last one (two independent products: the shortest chain when no angle follows).
            let c = self.su0.cross(v);
            let e = v.cross(self.su1);
            if c > tau && e > tau {
                (Sector::Inside, 0.0)
            } else if c < -tau || e < -tau {
                (Sector::Outside, 0.0)
            } else {
                (Sector::Unsure, 0.0)
            }
        } else if self.abs_sweep <= PI {
            let cm = self.smid.cross(v);
            let dm = self.umid.dot(v);
            let g = dm * self.sin_half - cm.abs() * self.cos_half;
            if g > tau {
                (Sector::Inside, if WANT_ANGLE { numeric::atan_plus(cm, dm, self.half_sweep) } else { 0.0 })
            } else if g < -tau {
                (Sector::Outside, 0.0)
            } else {
                (Sector::Unsure, 0.0)
            }
        } else {
            let c = self.su0.cross(v);
            let e = v.cross(self.su1);
            if c > tau || e > tau {
                (Sector::Inside, if WANT_ANGLE { numeric::polar_angle(c, self.u0.dot(v)) } else { 0.0 })
            } else if c < -tau && e < -tau {
                (Sector::Outside, 0.0)
            } else {
                (Sector::Unsure, 0.0)
            }
        }
    }

    /// The polar angle of `v` from the first radius in the direction of travel, in
    /// `[0, 2π)`, with the library `atan2`: the reference the fast paths agree with, used
    /// where a decision hangs on it (near the bounding rays).
    #[inline]
    fn exact_angle(&self, v: Vec2) -> Real {
        let rel = self.su0.cross(v).atan2(self.u0.dot(v));
        if rel < 0.0 { rel + TAU } else { rel }
    }
}

/// A Hermite piece's precomputed tables in their box, kept in a course's pool between
/// rebuilds.
#[derive(Clone, Debug)]
pub(crate) struct HermiteBox(Box<HermiteGeom>);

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
        // Each interval's `integrate_speed(k / N, (k + 1) / N)`, all at once, then summed.
        let mut seg = [0.0; HERMITE_TABLE_INTERVALS];
        numeric::gauss_legendre_5_uniform(|t| h.speed(t), &mut seg);
        for (k, s) in seg.iter().enumerate() {
            h.cum[k + 1] = h.cum[k] + s;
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

    /// Signed curvature at parameter `t`: `κ = (R' × R'') / |R'|³`; the cusp check at
    /// construction keeps `|R'| > 0`.
    #[inline]
    fn curvature(&self, t: Real) -> Real {
        let v = self.vel(t);
        let sp2 = v.norm_squared();
        if sp2 > 0.0 { v.cross(self.acc(t)) / (sp2 * sp2.sqrt()) } else { 0.0 }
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
        Self::make(piece, &mut Vec::new())
    }

    /// Replaces this geometry by `piece`'s. A Hermite piece's precomputed tables live in a
    /// box: this geometry's goes back to `pool` and a new Hermite piece takes one from it, so
    /// that replanning a path from a pool that holds enough boxes allocates nothing.
    pub(crate) fn assign(&mut self, piece: Piece, pool: &mut Vec<HermiteBox>) -> Result<(), PieceError> {
        let placeholder = Shape::Line { start: Vec2::ZERO, dir: Vec2::ZERO, heading: 0.0 };
        if let Shape::Hermite(b) = std::mem::replace(&mut self.shape, placeholder) {
            pool.push(HermiteBox(b));
        }
        *self = Self::make(piece, pool)?;
        Ok(())
    }

    /// Makes this geometry a copy of `other`'s (the same piece, so the same to the bit as
    /// computing it anew), moving Hermite table boxes to and from `pool` as
    /// [`assign`](PieceGeom::assign) does: a rebuild copies the pieces a replan left alone.
    pub(crate) fn copy_from(&mut self, other: &PieceGeom, pool: &mut Vec<HermiteBox>) {
        let placeholder = Shape::Line { start: Vec2::ZERO, dir: Vec2::ZERO, heading: 0.0 };
        let mine = std::mem::replace(&mut self.shape, placeholder);
        let shape = match (&other.shape, mine) {
            (Shape::Hermite(h), Shape::Hermite(mut b)) => {
                *b = (**h).clone();
                Shape::Hermite(b)
            }
            (Shape::Hermite(h), _) => match pool.pop() {
                Some(HermiteBox(mut b)) => {
                    *b = (**h).clone();
                    Shape::Hermite(b)
                }
                None => Shape::Hermite(h.clone()),
            },
            (theirs, mine) => {
                if let Shape::Hermite(b) = mine {
                    pool.push(HermiteBox(b));
                }
                theirs.clone()
            }
        };
        let PieceGeom {
            shape: _,
            length,
            pad_min,
            pad_max,
            circle_center,
            circle_radius,
            start_heading,
            start_curvature,
            bb_min,
            bb_max,
            circle_radius_tight,
            piece,
        } = *other;
        *self = PieceGeom {
            shape,
            length,
            pad_min,
            pad_max,
            circle_center,
            circle_radius,
            start_heading,
            start_curvature,
            bb_min,
            bb_max,
            circle_radius_tight,
            piece,
        };
    }

    /// A new geometry, taking a Hermite table box from `pool` if it needs one.
    pub(crate) fn new_from_pool(piece: Piece, pool: &mut Vec<HermiteBox>) -> Result<PieceGeom, PieceError> {
        Self::make(piece, pool)
    }

    /// Returns this geometry's Hermite table box, if any, to `pool`.
    pub(crate) fn release(self, pool: &mut Vec<HermiteBox>) {
        if let Shape::Hermite(b) = self.shape {
            pool.push(HermiteBox(b));
        }
    }

    /// A spare Hermite table box, for pools.
    pub(crate) fn spare_hermite_box() -> HermiteBox {
        HermiteBox(Box::new(HermiteGeom::new(
            Vec2::ZERO,
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 0.0),
            Vec2::new(1.0, 0.0),
        )))
    }

    fn make(piece: Piece, pool: &mut Vec<HermiteBox>) -> Result<PieceGeom, PieceError> {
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
                let sign = sweep.signum();
                let heading0 = wrap_angle(start_angle + sign * FRAC_PI_2);
                let u0 = Vec2::from_angle(start_angle);
                let u1 = Vec2::from_angle(start_angle + sign * length / radius);
                let umid = Vec2::from_angle(start_angle + sweep * 0.5);
                let half_sweep = sweep.abs() * 0.5;
                let shape = Shape::Arc(ArcGeom {
                    center,
                    radius,
                    start_angle,
                    sign,
                    abs_sweep: sweep.abs(),
                    u0,
                    u1,
                    su0: u0 * sign,
                    su1: u1 * sign,
                    umid,
                    smid: umid * sign,
                    half_sweep,
                    sin_half: half_sweep.sin(),
                    cos_half: half_sweep.cos(),
                    heading0,
                    heading1: arc_heading(heading0, sign, length / radius),
                    curvature: sign / radius,
                });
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
                let boxed = match pool.pop() {
                    Some(HermiteBox(mut b)) => {
                        *b = h;
                        b
                    }
                    None => Box::new(h),
                };
                (length, Shape::Hermite(boxed))
            }
        };
        let z = Vec2::ZERO;
        let mut g = PieceGeom {
            shape,
            length,
            pad_min: z,
            pad_max: z,
            circle_center: z,
            circle_radius: 0.0,
            start_heading: 0.0,
            start_curvature: 0.0,
            bb_min: z,
            bb_max: z,
            circle_radius_tight: 0.0,
            piece,
        };
        let (lo, hi) = g.compute_bounding_box();
        let pad = 1e-9 * (1.0 + (hi - lo).norm() + lo.x.abs().max(lo.y.abs()).max(hi.x.abs()).max(hi.y.abs()));
        g.bb_min = lo;
        g.bb_max = hi;
        g.pad_min = lo - Vec2::new(pad, pad);
        g.pad_max = hi + Vec2::new(pad, pad);
        let (center, radius) = g.compute_bounding_circle();
        g.circle_center = center;
        g.circle_radius_tight = radius;
        g.circle_radius = radius * (1.0 + 1e-12) + 2.0 * pad;
        g.start_heading = g.heading_at(0.0);
        g.start_curvature = g.curvature_at(0.0);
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

    /// A circle `(center, radius)` (m) holding the whole piece: for a line its diametral
    /// circle, for an arc of at most a half turn the circle on its chord, for a longer arc its
    /// own circle, for a Hermite cubic the circle around its bounding box. Not inflated; the
    /// queries prune with a slightly inflated copy so rounding can never skip a piece that
    /// matters.
    pub fn bounding_circle(&self) -> (Vec2, Real) {
        (self.circle_center, self.circle_radius_tight)
    }

    /// A lower bound on `n·x` over the points `x` of the piece, for a unit vector `n`, a hair
    /// below the true minimum (the box padding) so rounding cannot make it exceed it: the
    /// piece lies in the half-plane `n·x >= min_dot(n)`. `ends` are the piece's first and
    /// last points (passed in, as the caller evaluates many directions).
    pub(crate) fn min_dot(&self, n: Vec2, ends: [Vec2; 2]) -> Real {
        let pad = 2.0 * (self.bb_min.x - self.pad_min.x);
        let at_ends = n.dot(ends[0]).min(n.dot(ends[1]));
        let m = match &self.shape {
            Shape::Line { .. } => at_ends,
            Shape::Arc(a) => {
                // The circle's extreme point in direction −n counts unless it is clearly
                // off the arc.
                if a.locate::<false>(-n, 1.0).0 == Sector::Outside {
                    at_ends
                } else {
                    at_ends.min(n.dot(a.center) - a.radius)
                }
            }
            Shape::Hermite(_) => [
                self.pad_min,
                self.pad_max,
                Vec2::new(self.pad_min.x, self.pad_max.y),
                Vec2::new(self.pad_max.x, self.pad_min.y),
            ]
            .iter()
            .map(|c| n.dot(*c))
            .fold(Real::INFINITY, Real::min),
        };
        m - pad
    }

    /// `heading_at(0.0)`, precomputed (rad).
    #[inline]
    pub(crate) fn start_heading(&self) -> Real {
        self.start_heading
    }

    /// `curvature_at(0.0)`, precomputed (1/m).
    #[inline]
    pub(crate) fn start_curvature(&self) -> Real {
        self.start_curvature
    }

    /// Whether every point of the piece is certainly farther than `sqrt(d2)` from `p` (with a
    /// margin covering rounding, so a piece that could tie is never reported as farther).
    #[inline]
    pub(crate) fn circle_farther_than(&self, p: Vec2, d2: Real) -> bool {
        let reach = self.circle_radius + d2.sqrt();
        (p - self.circle_center).norm_squared() > reach * reach * (1.0 + 4e-12)
    }

    /// Whether no point within `reach` of `p` can be on the piece (with the same margin).
    #[inline]
    pub(crate) fn circle_out_of_reach(&self, p: Vec2, reach: Real) -> bool {
        let reach = self.circle_radius + reach;
        (p - self.circle_center).norm_squared() > reach * reach * (1.0 + 4e-12)
    }

    /// The point at local arc length `s` (m).
    pub fn point_at(&self, s: Real) -> Vec2 {
        let s = s.clamp(0.0, self.length);
        match &self.shape {
            Shape::Line { start, dir, .. } => *start + *dir * s,
            Shape::Arc(a) => a.center + Vec2::from_angle(a.start_angle + a.sign * s / a.radius) * a.radius,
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
            Shape::Arc(a) => Vec2::from_angle(a.start_angle + a.sign * s / a.radius).perp() * a.sign,
            Shape::Hermite(h) => h.vel(h.param_at(s)).normalized(),
        }
    }

    /// Heading (tangent angle, rad CCW from `Ox`, in (−π, π]) at local arc length `s`.
    pub fn heading_at(&self, s: Real) -> Real {
        match &self.shape {
            Shape::Line { heading, .. } => *heading,
            // No trigonometry: the heading advances linearly.
            Shape::Arc(a) => arc_heading(a.heading0, a.sign, s.clamp(0.0, self.length) / a.radius),
            Shape::Hermite(h) => h.vel(h.param_at(s.clamp(0.0, self.length))).angle(),
        }
    }

    /// Signed curvature (1/m, positive when turning left) at local arc length `s`.
    pub fn curvature_at(&self, s: Real) -> Real {
        match &self.shape {
            Shape::Line { .. } => 0.0,
            Shape::Arc(a) => a.curvature,
            Shape::Hermite(h) => h.curvature(h.param_at(s.clamp(0.0, self.length))),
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

    /// The slightly inflated bounding box `(min, max)` the pruning tests use.
    #[inline]
    pub(crate) fn padded_box(&self) -> (Vec2, Vec2) {
        (self.pad_min, self.pad_max)
    }

    /// Whether this piece's (slightly inflated) bounding box overlaps the box `[lo, hi]`.
    #[inline]
    pub(crate) fn box_overlaps(&self, lo: Vec2, hi: Vec2) -> bool {
        lo.x <= self.pad_max.x && hi.x >= self.pad_min.x && lo.y <= self.pad_max.y && hi.y >= self.pad_min.y
    }

    /// The shape as the lane queries read it ([`super::lanes`]): `Some((kind, fields))` for a
    /// line (kind 0: start, direction, heading) or an arc of at most a half turn (kind 1:
    /// centre, radius, sign, start heading, curvature, `su0`, `su1`, `smid`, `umid`, the
    /// half sweep's sine and cosine, the half sweep); `None` for the shapes the lanes leave
    /// to the scalar queries.
    pub(super) fn lane_shape(&self) -> Option<(Real, [Real; super::lanes::SHAPE_FIELDS])> {
        let mut f = [0.0; super::lanes::SHAPE_FIELDS];
        match &self.shape {
            Shape::Line { start, dir, heading } => {
                f[..5].copy_from_slice(&[start.x, start.y, dir.x, dir.y, *heading]);
                Some((0.0, f))
            }
            Shape::Arc(a) if a.abs_sweep <= PI => {
                f.copy_from_slice(&[
                    a.center.x,
                    a.center.y,
                    a.radius,
                    a.sign,
                    a.heading0,
                    a.curvature,
                    a.su0.x,
                    a.su0.y,
                    a.su1.x,
                    a.su1.y,
                    a.smid.x,
                    a.smid.y,
                    a.umid.x,
                    a.umid.y,
                    a.sin_half,
                    a.cos_half,
                    a.half_sweep,
                ]);
                Some((1.0, f))
            }
            _ => None,
        }
    }

    /// The point of the piece nearest to `p`. Ties (equidistant points) go to the smaller
    /// `s`, so the answer is a deterministic function of `p`.
    pub fn nearest(&self, p: Vec2) -> PieceNearest {
        self.nearest_inline(p)
    }

    /// [`nearest`](PieceGeom::nearest), inlined into the course's hinted query.
    #[inline(always)]
    pub(crate) fn nearest_inline(&self, p: Vec2) -> PieceNearest {
        match &self.shape {
            Shape::Line { start, dir, heading } => {
                let s = (p - *start).dot(*dir).clamp(0.0, self.length);
                let point = *start + *dir * s;
                PieceNearest {
                    s,
                    point,
                    tangent: *dir,
                    distance_squared: (p - point).norm_squared(),
                    heading: *heading,
                    curvature: 0.0,
                }
            }
            Shape::Arc(a) => {
                let v = p - a.center;
                let r = v.norm_squared().sqrt();
                // The polar angle from the start gives `s` for a point inside the sector, the
                // usual case for the hinted piece; near the bounding rays the library angle
                // decides, exactly as the plain rule `r > 0 && angle <= sweep` would.
                let rel = match a.locate::<true>(v, r) {
                    (Sector::Inside, rel) => rel,
                    (Sector::Outside, _) => Real::NAN,
                    (Sector::Unsure, _) => {
                        let rel = a.exact_angle(v);
                        if r > 0.0 && rel <= a.abs_sweep { rel } else { Real::NAN }
                    }
                };
                if rel >= 0.0 {
                    let u = v * (1.0 / r);
                    let point = a.center + u * a.radius;
                    return PieceNearest {
                        s: (a.radius * rel).min(self.length),
                        point,
                        tangent: u.perp() * a.sign,
                        distance_squared: (p - point).norm_squared(),
                        heading: arc_heading(a.heading0, a.sign, rel),
                        curvature: a.curvature,
                    };
                }
                // Outside the swept sector (or at the centre): one of the end points.
                let pa = a.center + a.u0 * a.radius;
                let pb = a.center + a.u1 * a.radius;
                let (da, db) = ((p - pa).norm_squared(), (p - pb).norm_squared());
                if db < da {
                    PieceNearest {
                        s: self.length,
                        point: pb,
                        tangent: a.u1.perp() * a.sign,
                        distance_squared: db,
                        heading: a.heading1,
                        curvature: a.curvature,
                    }
                } else {
                    PieceNearest {
                        s: 0.0,
                        point: pa,
                        tangent: a.u0.perp() * a.sign,
                        distance_squared: da,
                        heading: a.heading0,
                        curvature: a.curvature,
                    }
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
                let vel = h.vel(best_t);
                PieceNearest {
                    s: h.arc_length_at_param(best_t),
                    point,
                    tangent: vel.normalized(),
                    distance_squared: (p - point).norm_squared(),
                    heading: vel.angle(),
                    curvature: h.curvature(best_t),
                }
            }
        }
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
        self.for_each_crossing::<true>(center, dir, half_len, dd, dd.sqrt(), |t, s| out.push(PieceCrossing { t, s }));
        out
    }

    /// The crossings of [`crossings`](PieceGeom::crossings), handed to `emit(t, s)` in the
    /// same order, for a valid query (`half_len >= 0`, `dd = |dir|² > 0`, `norm_dir = √dd`,
    /// checked by the caller). With `WANT_S = false` the arc length is not computed (`s` is
    /// 0), which spares an arc the polar angle of the crossing and a Hermite cubic its
    /// arc-length quadrature; the crossings found and their `t` are the same either way.
    #[inline(always)]
    pub(crate) fn for_each_crossing<const WANT_S: bool>(
        &self,
        center: Vec2,
        dir: Vec2,
        half_len: Real,
        dd: Real,
        norm_dir: Real,
        mut emit: impl FnMut(Real, Real),
    ) {
        match &self.shape {
            Shape::Line { start, dir: e, .. } => {
                line_crossing(*start, *e, self.length, center, dir, half_len, norm_dir, |t, s| {
                    emit(t, if WANT_S { s.clamp(0.0, self.length) } else { 0.0 })
                })
            }
            Shape::Arc(a) => {
                // |center + t·dir − cc|² = r²: dd t² + 2 b t + k = 0.
                let m = center - a.center;
                let b = dir.dot(m);
                let k = m.norm_squared() - a.radius * a.radius;
                let disc = b * b - dd * k;
                if disc.is_nan() || disc < 0.0 {
                    return;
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
                    // On the circle, so |v| is the radius up to rounding.
                    let v = m + dir * t;
                    match a.locate::<WANT_S>(v, a.radius) {
                        (Sector::Outside, _) => {}
                        (Sector::Inside, rel) => emit(t, if WANT_S { (a.radius * rel).min(self.length) } else { 0.0 }),
                        (Sector::Unsure, _) => {
                            // Close to an end: the angle decides, with END_SLACK either way.
                            let mut rel = a.exact_angle(v);
                            if rel >= TAU - END_SLACK {
                                rel = 0.0;
                            }
                            if rel <= a.abs_sweep + END_SLACK {
                                emit(t, if WANT_S { (a.radius * rel).min(self.length) } else { 0.0 });
                            }
                        }
                    }
                }
            }
            Shape::Hermite(h) => hermite_crossing([h.a, h.b, h.c, h.d], center, dir, half_len, dd, |t, u| {
                emit(t, if WANT_S { h.arc_length_at_param(u) } else { 0.0 })
            }),
        }
    }

    /// The shape as [`CrossingShape`] copies it.
    pub(crate) fn crossing_shape(&self) -> CrossingShape {
        match &self.shape {
            Shape::Line { start, dir, .. } => CrossingShape::Line { start: *start, dir: *dir, length: self.length },
            Shape::Hermite(h) => CrossingShape::Hermite([h.a, h.b, h.c, h.d]),
            Shape::Arc(_) => CrossingShape::Other,
        }
    }

    /// The padded box `(min, max)` of [`box_overlaps`](PieceGeom::box_overlaps).
    pub(crate) fn pad_box(&self) -> (Vec2, Vec2) {
        (self.pad_min, self.pad_max)
    }
}

/// A line's or a Hermite piece's shape as the ruler crossing reads it, copied out of a course
/// (for [`super::cache::RulerCache`]): its crossings are computed by the very functions
/// [`PieceGeom::for_each_crossing`] calls, so they are the same to the bit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum CrossingShape {
    /// A line from `start` along the unit `dir`, `length` long.
    Line { start: Vec2, dir: Vec2, length: Real },
    /// A Hermite cubic `((a u + b) u + c) u + d`, coefficients `[a, b, c, d]`.
    Hermite([Vec2; 4]),
    /// Any other shape (not copied).
    Other,
}

impl CrossingShape {
    /// The crossings' `t` as [`PieceGeom::for_each_crossing`] finds them (`Other` has none).
    #[inline(always)]
    pub(crate) fn for_each_crossing(
        &self,
        center: Vec2,
        dir: Vec2,
        half_len: Real,
        dd: Real,
        norm_dir: Real,
        mut emit: impl FnMut(Real),
    ) {
        match *self {
            CrossingShape::Line { start, dir: e, length } => {
                line_crossing(start, e, length, center, dir, half_len, norm_dir, |t, _| emit(t))
            }
            CrossingShape::Hermite(abcd) => hermite_crossing(abcd, center, dir, half_len, dd, |t, _| emit(t)),
            CrossingShape::Other => {}
        }
    }
}

/// The crossing of the segment `center + t·dir`, `|t| ≤ half_len`, with the line from `start`
/// along the unit `e`, `length` long: `emit(t, s)` with `s` the arc length along the line
/// (within the end slack).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn line_crossing(
    start: Vec2,
    e: Vec2,
    length: Real,
    center: Vec2,
    dir: Vec2,
    half_len: Real,
    norm_dir: Real,
    mut emit: impl FnMut(Real, Real),
) {
    // start + s·e = center + t·dir, a 2×2 linear system solved by Cramer's rule.
    let denom = e.cross(dir);
    if denom.abs() <= 1e-12 * norm_dir {
        return; // parallel: no transversal crossing
    }
    let w = center - start;
    let s = w.cross(dir) / denom;
    let t = w.cross(e) / denom;
    let slack = END_SLACK * (1.0 + length);
    if t.abs() <= half_len && s >= -slack && s <= length + slack {
        emit(t, s);
    }
}

/// The crossings of the segment `center + t·dir`, `|t| ≤ half_len`, with the Hermite cubic of
/// coefficients `[a, b, c, d]`: `emit(t, u)` with `u` the spline parameter.
#[inline(always)]
fn hermite_crossing(
    [a, b, c, d]: [Vec2; 4],
    center: Vec2,
    dir: Vec2,
    half_len: Real,
    dd: Real,
    mut emit: impl FnMut(Real, Real),
) {
    // Martynenko's (4.10): dir × (R(u) − center) = 0, a cubic in the spline parameter u.
    let cubic = [dir.cross(d - center), dir.cross(c), dir.cross(b), dir.cross(a)];
    let mut roots = [0.0; MAX_DEG];
    let n = numeric::roots_in(&cubic, -END_SLACK, 1.0 + END_SLACK, &mut roots);
    for &u in &roots[..n] {
        let u = u.clamp(0.0, 1.0);
        let t = dir.dot(((a * u + b) * u + c) * u + d - center) / dd;
        if t.abs() <= half_len {
            emit(t, u);
        }
    }
}

impl PieceGeom {
    /// The bounding circle `(center, radius)` described at
    /// [`bounding_circle`](PieceGeom::bounding_circle), computed from the finished box.
    fn compute_bounding_circle(&self) -> (Vec2, Real) {
        let (p0, p1) = (self.start(), self.end());
        match &self.shape {
            Shape::Line { .. } => {
                let m = (p0 + p1) * 0.5;
                (m, (p0 - m).norm().max((p1 - m).norm()))
            }
            // An arc of at most a half turn lies within the circle on its chord: seen from
            // the chord's midpoint its farthest points are the ends.
            Shape::Arc(a) if a.abs_sweep <= PI => {
                let m = (p0 + p1) * 0.5;
                (m, (p0 - m).norm().max((p1 - m).norm()))
            }
            Shape::Arc(a) => (a.center, a.radius),
            Shape::Hermite(_) => {
                let m = (self.bb_min + self.bb_max) * 0.5;
                (m, (self.bb_max - m).norm().max((self.bb_min - m).norm()))
            }
        }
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
            Shape::Arc(ArcGeom { center, radius, start_angle, sign, abs_sweep, .. }) => {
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

#[cfg(test)]
mod tests {
    use super::*;

    /// A gentle S-shaped Hermite piece used by several tests.
    pub(crate) fn s_curve() -> Piece {
        Piece::Hermite {
            p0: Vec2::new(0.0, 0.0),
            p1: Vec2::new(3.0, 1.0),
            q0: Vec2::new(3.0, 1.5),
            q1: Vec2::new(2.5, -1.0),
        }
    }

    #[test]
    fn hermite_end_conditions() {
        let Piece::Hermite { p0, p1, q0, q1 } = s_curve() else { unreachable!() };
        let g = PieceGeom::new(s_curve()).unwrap();
        let (r0, v0) = g.hermite_eval(0.0).unwrap();
        let (r1, v1) = g.hermite_eval(1.0).unwrap();
        for (got, want) in [(r0, p0), (r1, p1), (v0, q0), (v1, q1)] {
            assert!((got - want).norm() < 1e-14, "{got:?} vs {want:?}");
        }
        // The paper's basis form, evaluated directly at an interior t.
        let t: Real = 0.37;
        let basis = p0 * (2.0 * t.powi(3) - 3.0 * t * t + 1.0)
            + p1 * (-2.0 * t.powi(3) + 3.0 * t * t)
            + q0 * (t.powi(3) - 2.0 * t * t + t)
            + q1 * (t.powi(3) - t * t);
        assert!((g.hermite_eval(t).unwrap().0 - basis).norm() < 1e-14);
        assert!((g.start() - p0).norm() < 1e-14 && (g.end() - p1).norm() < 1e-14);
    }

    #[test]
    fn hermite_arc_length_matches_fine_polyline() {
        let g = PieceGeom::new(s_curve()).unwrap();
        let n = 100_000;
        let mut prev = g.hermite_eval(0.0).unwrap().0;
        let mut total = 0.0;
        let mut half = 0.0; // polyline length up to t = 0.5 (n even)
        for k in 1..=n {
            let q = g.hermite_eval(k as Real / n as Real).unwrap().0;
            total += (q - prev).norm();
            prev = q;
            if k == n / 2 {
                half = total;
            }
        }
        let rel = (g.length() - total).abs() / total;
        assert!(rel < 1e-9, "table {} vs polyline {total}: rel {rel:e}", g.length());
        let s_half = g.hermite_arc_length_at_param(0.5).unwrap();
        assert!((s_half - half).abs() / half < 1e-9);
        // s → t inversion round-trips.
        for k in 0..=50 {
            let s = g.length() * k as Real / 50.0;
            let p = g.point_at(s);
            let back = g.nearest(p);
            assert!((back.s - s).abs() < 1e-9, "s {s} back {}", back.s);
        }
    }

    #[test]
    fn invalid_pieces_are_rejected() {
        let z = Vec2::ZERO;
        assert!(matches!(PieceGeom::new(Piece::Line { start: z, end: z }), Err(PieceError::BadLength { .. })));
        assert!(matches!(
            PieceGeom::new(Piece::Line { start: z, end: Vec2::new(Real::NAN, 0.0) }),
            Err(PieceError::NonFinite)
        ));
        assert!(matches!(
            PieceGeom::new(Piece::Arc { center: z, radius: -1.0, start_angle: 0.0, sweep: 1.0 }),
            Err(PieceError::BadRadius { .. })
        ));
        assert!(matches!(
            PieceGeom::new(Piece::Arc { center: z, radius: 1.0, start_angle: 0.0, sweep: 7.0 }),
            Err(PieceError::BadSweep { .. })
        ));
        // Zero end velocity: a cusp at t = 1.
        assert!(matches!(
            PieceGeom::new(Piece::Hermite { p0: z, p1: Vec2::new(1.0, 0.0), q0: Vec2::new(1.0, 0.0), q1: z }),
            Err(PieceError::Cusp { .. })
        ));
    }

    #[test]
    fn arc_basics() {
        // Right-turning quarter from (0, 1) around the origin to (1, 0).
        let g =
            PieceGeom::new(Piece::Arc { center: Vec2::ZERO, radius: 1.0, start_angle: FRAC_PI_2, sweep: -FRAC_PI_2 })
                .unwrap();
        assert!((g.length() - FRAC_PI_2).abs() < 1e-15);
        assert!((g.end() - Vec2::new(1.0, 0.0)).norm() < 1e-15);
        assert!((g.heading_at(0.0) - 0.0).abs() < 1e-15);
        assert!((g.curvature_at(0.3) + 1.0).abs() < 1e-15);
        let (lo, hi) = g.bounding_box();
        assert!((lo - Vec2::ZERO).norm() < 1e-15 && (hi - Vec2::new(1.0, 1.0)).norm() < 1e-15);
        // Query at the centre: every point is nearest, the start wins.
        assert_eq!(g.nearest(Vec2::ZERO).s, 0.0);
    }

    #[test]
    fn hermite_crossing_agrees_with_bisection() {
        let g = PieceGeom::new(s_curve()).unwrap();
        let mut checked = 0;
        for k in 0..40 {
            let x = 0.1 + 2.8 * k as Real / 39.0;
            // A vertical ruler at x through the curve's height range, tilted a little.
            let center = Vec2::new(x, 0.6);
            let dir = Vec2::from_angle(FRAC_PI_2 + 0.2 * (k as Real * 0.7).sin());
            let found = g.crossings(center, dir, 2.0);
            // Independent check: bisection on f(u) = dir × (R(u) − center) over a fine scan.
            let f = |u: Real| dir.cross(g.hermite_eval(u).unwrap().0 - center);
            let mut expected = Vec::new();
            let m = 2000;
            for j in 0..m {
                let (mut lo, mut hi) = (j as Real / m as Real, (j + 1) as Real / m as Real);
                if f(lo) == 0.0 || (f(lo) < 0.0) != (f(hi) < 0.0) {
                    for _ in 0..200 {
                        let mid = 0.5 * (lo + hi);
                        if (f(lo) < 0.0) == (f(mid) < 0.0) && f(lo) != 0.0 { lo = mid } else { hi = mid }
                    }
                    let u = 0.5 * (lo + hi);
                    let t = dir.dot(g.hermite_eval(u).unwrap().0 - center);
                    if t.abs() <= 2.0 {
                        expected.push((t, g.hermite_arc_length_at_param(u).unwrap()));
                    }
                }
            }
            assert_eq!(found.len(), expected.len(), "x = {x}");
            for (want_t, want_s) in expected {
                let hit = found.as_slice().iter().any(|c| (c.t - want_t).abs() < 1e-9 && (c.s - want_s).abs() < 1e-9);
                assert!(hit, "x = {x}: missing crossing t = {want_t}");
                checked += 1;
            }
        }
        assert!(checked >= 40);
    }

    #[test]
    fn crossing_edge_cases_do_not_panic_or_nan() {
        let line = PieceGeom::new(Piece::Line { start: Vec2::ZERO, end: Vec2::new(1.0, 0.0) }).unwrap();
        // Collinear ruler, zero direction, NaN half length.
        assert!(line.crossings(Vec2::new(0.5, 0.0), Vec2::new(1.0, 0.0), 1.0).is_empty());
        assert!(line.crossings(Vec2::new(0.5, 0.0), Vec2::ZERO, 1.0).is_empty());
        assert!(line.crossings(Vec2::new(0.5, 0.0), Vec2::new(0.0, 1.0), Real::NAN).is_empty());
        // Ruler ending exactly on the line, and crossing exactly at the line's end point.
        let c = line.crossings(Vec2::new(0.5, 0.1), Vec2::new(0.0, 1.0), 0.1);
        assert_eq!(c.len(), 1);
        assert!((c.as_slice()[0].t + 0.1).abs() < 1e-15);
        let c = line.crossings(Vec2::new(1.0, 0.05), Vec2::new(0.0, 1.0), 0.1);
        assert_eq!(c.len(), 1);
        assert_eq!(c.as_slice()[0].s, 1.0);
        // Tangent to a circle: at most the touching point, finite.
        let arc = PieceGeom::new(Piece::Arc { center: Vec2::ZERO, radius: 1.0, start_angle: 0.0, sweep: TAU }).unwrap();
        let c = arc.crossings(Vec2::new(0.0, 1.0), Vec2::new(1.0, 0.0), 0.5);
        assert!(c.len() <= 2);
        for x in c.as_slice() {
            assert!(x.t.is_finite() && x.s.is_finite() && x.t.abs() < 1e-7);
        }
        // Tangent to a Hermite (a parabola-like bump) at its apex.
        let bump = PieceGeom::new(Piece::Hermite {
            p0: Vec2::ZERO,
            p1: Vec2::new(2.0, 0.0),
            q0: Vec2::new(2.0, 2.0),
            q1: Vec2::new(2.0, -2.0),
        })
        .unwrap();
        let apex = bump.hermite_eval(0.5).unwrap().0;
        let c = bump.crossings(apex, Vec2::new(1.0, 0.0), 0.5);
        for x in c.as_slice() {
            assert!(x.t.is_finite() && x.s.is_finite());
        }
        let c = bump.crossings(Vec2::new(1.0, 3.0), Vec2::new(1.0, 0.0), 10.0);
        assert!(c.is_empty());
    }
}
