//! Random open courses of lines and arcs, for training on tracks the controller has not seen.

use std::f64::consts::{FRAC_PI_2, PI, TAU};

use rand::Rng;

use crate::math::{Real, Vec2};

use super::{Course, Piece};

/// How [`Course::random`] draws a course. All lengths in metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RandomCourseSpec {
    /// Total length of the course (m). Default 30 m.
    pub length: Real,
    /// Largest allowed |curvature| (1/m): every arc has radius ≥ `1 / max_curvature`.
    /// `0` gives only straights. Default 1.0 1/m (radius ≥ 1 m).
    pub max_curvature: Real,
    /// Shortest piece (m). Default 0.5 m.
    pub min_piece_length: Real,
    /// Longest piece (m). Default 3 m.
    pub max_piece_length: Real,
    /// Probability that a piece is straight rather than an arc, in `[0, 1]`. Default 0.3.
    pub straight_fraction: Real,
}

impl RandomCourseSpec {
    /// The spec as [`Course::random`] uses it: invalid values replaced by the defaults, the
    /// length in `[1e-3, 1e4]` m, piece lengths ordered and at least `length / 1e4` (so a
    /// course has at most 10⁴ pieces), the straight fraction in `[0, 1]`.
    pub fn sanitized(&self) -> RandomCourseSpec {
        let d = RandomCourseSpec::default();
        let pos = |v: Real, default: Real| if v.is_finite() && v > 0.0 { v } else { default };
        let length = pos(self.length, d.length).clamp(1e-3, 1e4);
        let max_curvature = if self.max_curvature.is_finite() && self.max_curvature >= 0.0 {
            self.max_curvature
        } else {
            d.max_curvature
        };
        let mut lmin = pos(self.min_piece_length, d.min_piece_length);
        let mut lmax = pos(self.max_piece_length, d.max_piece_length);
        if lmin > lmax {
            std::mem::swap(&mut lmin, &mut lmax);
        }
        let lmin = lmin.max((length / 1e4).max(1e-3));
        RandomCourseSpec {
            length,
            max_curvature,
            min_piece_length: lmin,
            max_piece_length: lmax.max(lmin),
            straight_fraction: if self.straight_fraction.is_nan() {
                d.straight_fraction
            } else {
                self.straight_fraction.clamp(0.0, 1.0)
            },
        }
    }

    /// The most pieces a course of this spec can have.
    pub fn max_pieces(&self) -> usize {
        let s = self.sanitized();
        (s.length / s.min_piece_length).ceil() as usize + 1
    }
}

impl Default for RandomCourseSpec {
    fn default() -> Self {
        RandomCourseSpec {
            length: 30.0,
            max_curvature: 1.0,
            min_piece_length: 0.5,
            max_piece_length: 3.0,
            straight_fraction: 0.3,
        }
    }
}

/// Distance (m) by which [`Course::random`] keeps separate parts of a course apart.
pub const RANDOM_CLEARANCE: Real = 0.5;

/// Arc-length separation below which two points of a random course are "the same part" and
/// exempt from the clearance: `π/2 · clearance`, the shortest arc along which a curve turning
/// at most π can come back to within `clearance` of itself (chord ≥ 2/π · arc).
const SAME_PART: Real = FRAC_PI_2 * RANDOM_CLEARANCE;

/// Spacing (m) of the points on a candidate piece at which clearance is checked; the check
/// demands `clearance + spacing/2` at the samples so it holds for the whole piece.
const CHECK_SPACING: Real = 0.05;

/// Candidates tried for one piece before the previous piece is taken back (backtracking).
const ATTEMPTS_PER_PIECE: usize = 12;

/// Candidates tried for a whole course before clearance checking is given up.
const ATTEMPT_BUDGET: usize = 5000;

/// Arcs with a radius beyond this (m) are drawn as straights: their curvature (< 1e-4 1/m) is
/// irrelevant and their far-away centres would cost precision.
const MAX_ARC_RADIUS: Real = 1e4;

/// A placed piece, kept with what the clearance test needs.
#[derive(Clone, Debug)]
struct Placed {
    piece: Piece,
    /// Course arc length at its start (m).
    s0: Real,
    len: Real,
    /// Conservative bounding box.
    lo: Vec2,
    hi: Vec2,
    /// Pose at the start, for backtracking.
    start: Vec2,
    heading: Real,
    /// What every clearance test of the piece would recompute, computed once when it is
    /// placed (the same operations, so the same values): a line's unit direction, an arc's
    /// first radius direction `(cos, sin)` of its start angle.
    dir: Vec2,
    /// [`point_on`] at 0 and at `len`: the first and the last point.
    first: Vec2,
    last: Vec2,
}

impl Course {
    /// A random open course drawn by `rng` according to `spec` (deterministic for a given rng
    /// state).
    ///
    /// Guarantees:
    /// - starts at the origin heading `+x`; made of [`Piece::Line`]s and [`Piece::Arc`]s laid
    ///   tangent to each other (G1: [`corners`](Course::corners) is empty);
    /// - every arc has radius ≥ `1 / max_curvature` and turns by at most π; arcs have
    ///   |curvature| drawn uniformly in `[0.2, 1] · max_curvature`, pieces are straight with
    ///   probability `straight_fraction`; an arc turns left with probability
    ///   `clamp(0.5 − θ/4π, 0.05, 0.95)` where `θ` is the net heading change so far, which
    ///   keeps the course from spiralling into itself;
    /// - total length `= length` (to rounding): piece lengths are drawn uniformly in
    ///   `[min_piece_length, max_piece_length]`, and the last one or two are shortened to land
    ///   exactly on `length` (no piece is ever longer than `max_piece_length` or shorter than
    ///   half of `min(min_piece_length, length)`);
    /// - clearance: any two points more than `π/2 · 0.5 + 0.025 ≈ 0.81 m` apart along the
    ///   course are at least [`RANDOM_CLEARANCE`] = 0.5 m apart in the plane. Candidates that
    ///   violate it are redrawn (up to 12 per piece, then earlier pieces are taken back and
    ///   redrawn too);
    ///   only if 5000 candidates in total do not suffice — which needs a spec that can hardly
    ///   fit, e.g. curvature so high that every turn loops back — are the remaining pieces
    ///   placed without the check.
    ///
    /// Out-of-range spec values are sanitised instead of panicking: non-finite or non-positive
    /// fields fall back to the [`Default`] values, `length` is clamped to `[1e-3, 1e4]` m, the
    /// piece-length bounds are swapped if reversed and raised to at least
    /// `max(1 mm, length / 10⁴)`, `straight_fraction` is clamped to `[0, 1]`, and curvatures
    /// below `1e-4` 1/m give straights. Costs O(pieces²) clearance tests at construction; no
    /// cost at query time.
    pub fn random(spec: &RandomCourseSpec, rng: &mut impl Rng) -> Course {
        let mut scratch = RandomCourseScratch::default();
        draw_pieces(spec, rng, &mut scratch);
        match Course::new(scratch.pieces, false) {
            Ok(c) => c,
            // The sanitised spec only produces finite, positive-length, tangent pieces with
            // coordinates ≤ ~1e4 m, whose joints round to ~1e-12 m ≪ JOINT_TOLERANCE.
            Err(e) => unreachable!("random course construction produced an invalid chain: {e}"),
        }
    }

    /// Replaces this course by a random one drawn as [`Course::random`] draws it (the same
    /// course for the same rng state), in place: after [`Course::reserve`] for
    /// [`RandomCourseSpec::max_pieces`] pieces and with a `scratch` made for the spec, this
    /// allocates nothing (what an autoreset inside a step needs).
    pub fn redraw_random(&mut self, spec: &RandomCourseSpec, rng: &mut impl Rng, scratch: &mut RandomCourseScratch) {
        draw_pieces(spec, rng, scratch);
        if let Err(e) = self.rebuild(&scratch.pieces, false) {
            unreachable!("random course construction produced an invalid chain: {e}")
        }
    }
}

/// The working memory of a random course's draw, kept between draws by
/// [`Course::redraw_random`].
#[derive(Clone, Debug, Default)]
pub struct RandomCourseScratch {
    placed: Vec<Placed>,
    pieces: Vec<Piece>,
    /// The placed pieces near a candidate, by index ([`is_clear`]).
    near: Vec<u32>,
}

impl RandomCourseScratch {
    /// Bytes the scratch takes on the heap per piece of room.
    pub const BYTES_PER_PIECE: usize =
        std::mem::size_of::<Placed>() + std::mem::size_of::<Piece>() + std::mem::size_of::<u32>();

    /// Scratch with room for any course of `spec`.
    pub fn for_spec(spec: &RandomCourseSpec) -> Self {
        let n = spec.max_pieces();
        RandomCourseScratch {
            placed: Vec::with_capacity(n),
            pieces: Vec::with_capacity(n),
            near: Vec::with_capacity(n),
        }
    }
}

/// Draws the pieces of a random course into `scratch.pieces` (see [`Course::random`]).
fn draw_pieces(spec: &RandomCourseSpec, rng: &mut impl Rng, scratch: &mut RandomCourseScratch) {
    {
        let RandomCourseSpec {
            length,
            max_curvature: max_k,
            min_piece_length: lmin,
            max_piece_length: lmax,
            straight_fraction: p_straight,
        } = spec.sanitized();

        let placed = &mut scratch.placed;
        let near = &mut scratch.near;
        placed.clear();
        let mut p = Vec2::ZERO;
        let mut th: Real = 0.0;
        let mut s = 0.0;
        let mut attempts = 0;
        let mut fails_here = 0;
        let mut furthest = 0;
        let mut stalls = 0;
        loop {
            let remaining = length - s;
            // Draw everything up front so the rng stream does not depend on branches.
            let (u_len, u_kind, u_k, u_sign): (Real, Real, Real, Real) =
                (rng.random(), rng.random(), rng.random(), rng.random());
            let (len, last) = piece_length(u_len, remaining, lmin, lmax);
            let mut piece = Piece::Line { start: p, end: p + Vec2::from_angle(th) * len };
            let mut turn = 0.0;
            if u_kind >= p_straight && max_k > 0.0 {
                let k = (max_k * (0.2 + 0.8 * u_k)).min(PI / len);
                let radius = 1.0 / k;
                // Biased against the net turning so far: a walk that keeps turning one way
                // spirals into its own loops, where no clearance-respecting piece fits.
                let p_left = (0.5 - th / (4.0 * PI)).clamp(0.05, 0.95);
                let sweep = if u_sign < p_left { len * k } else { -len * k };
                if radius <= MAX_ARC_RADIUS && sweep.abs() >= 1e-9 {
                    let sign = sweep.signum();
                    piece = Piece::Arc {
                        center: p + Vec2::from_angle(th).perp() * (radius * sign),
                        radius,
                        start_angle: th - sign * FRAC_PI_2,
                        sweep,
                    };
                    turn = sweep;
                }
            }
            attempts += 1;
            let cand = placed_piece(piece, s, len, p, th);
            if attempts > ATTEMPT_BUDGET || is_clear(&cand, placed, near) {
                p = piece.end();
                th += turn;
                s += len;
                placed.push(cand);
                fails_here = 0;
                if placed.len() > furthest {
                    furthest = placed.len();
                    stalls = 0;
                }
                if last {
                    break;
                }
            } else {
                fails_here += 1;
                if fails_here >= ATTEMPTS_PER_PIECE {
                    // This pose is probably boxed in: take pieces back, more of them the longer
                    // no progress is made past the furthest point reached.
                    stalls += 1;
                    for _ in 0..1 + stalls / 4 {
                        if let Some(prev) = placed.pop() {
                            p = prev.start;
                            th = prev.heading;
                            s = prev.s0;
                        }
                    }
                    fails_here = 0;
                }
            }
        }
        scratch.pieces.clear();
        scratch.pieces.extend(placed.iter().map(|pl| pl.piece));
    }
}

/// The next piece's length given `remaining` course length, and whether it is the last.
fn piece_length(u: Real, remaining: Real, lmin: Real, lmax: Real) -> (Real, bool) {
    let l = lmin + (lmax - lmin) * u;
    if remaining - l >= lmin {
        (l, false)
    } else if remaining <= lmax {
        (remaining, true)
    } else if remaining - lmin >= lmin {
        // Leave exactly one minimum-length piece (then ≤ lmax since remaining − l < lmin).
        (remaining - lmin, false)
    } else {
        // remaining ∈ (lmax, 2·lmin): no split into allowed lengths exists; halve it.
        (0.5 * remaining, false)
    }
}

fn placed_piece(piece: Piece, s0: Real, len: Real, start: Vec2, heading: Real) -> Placed {
    let (lo, hi) = match piece {
        Piece::Line { start, end } => {
            (Vec2::new(start.x.min(end.x), start.y.min(end.y)), Vec2::new(start.x.max(end.x), start.y.max(end.y)))
        }
        // The whole circle's box: conservative, cheap.
        Piece::Arc { center, radius, .. } => (center - Vec2::new(radius, radius), center + Vec2::new(radius, radius)),
        Piece::Hermite { .. } => {
            (Vec2::new(-Real::INFINITY, -Real::INFINITY), Vec2::new(Real::INFINITY, Real::INFINITY))
        }
    };
    let dir = match piece {
        Piece::Line { start, end } => (end - start).normalized(),
        Piece::Arc { start_angle, .. } => Vec2::from_angle(start_angle),
        Piece::Hermite { .. } => Vec2::ZERO,
    };
    Placed { piece, s0, len, lo, hi, start, heading, dir, first: point_on(&piece, 0.0), last: point_on(&piece, len) }
}

/// Whether `cand` keeps [`RANDOM_CLEARANCE`] from every part of `placed` that is more than
/// [`SAME_PART`] behind it along the course (see [`Course::random`] for the argument).
fn is_clear(cand: &Placed, placed: &[Placed], near: &mut Vec<u32>) -> bool {
    let n = (cand.len / CHECK_SPACING).ceil().max(1.0) as usize;
    let need = RANDOM_CLEARANCE + 0.5 * CHECK_SPACING;
    // The pieces whose boxes come within `need` of the candidate's box (with a margin far
    // above rounding: the sample points lie in that box to ~1e-12 m). The others pass every
    // sample point's box test below, so leaving them out changes no decision; the order is
    // kept, so the loop still stops at the first piece of "the same part".
    let reach = need + 1e-9;
    near.clear();
    near.extend(placed.iter().enumerate().filter_map(|(i, pl)| {
        let apart = pl.lo.x - cand.hi.x > reach
            || cand.lo.x - pl.hi.x > reach
            || pl.lo.y - cand.hi.y > reach
            || cand.lo.y - pl.hi.y > reach;
        (!apart).then_some(i as u32)
    }));
    for k in 0..=n {
        let ls = cand.len * k as Real / n as Real;
        let q = placed_point(cand, ls);
        let limit = cand.s0 + ls - SAME_PART;
        for &i in near.iter() {
            let pl = &placed[i as usize];
            if pl.s0 >= limit {
                break; // sorted by s0: the rest are all "the same part"
            }
            let dx = (pl.lo.x - q.x).max(q.x - pl.hi.x).max(0.0);
            let dy = (pl.lo.y - q.y).max(q.y - pl.hi.y).max(0.0);
            if dx * dx + dy * dy >= need * need {
                continue;
            }
            if !certainly_clear(pl, q, need) && distance_to_prefix(pl, q, (limit - pl.s0).min(pl.len)) < need {
                return false;
            }
        }
    }
    true
}

/// Point at local arc length `s` of a line or arc.
fn point_on(piece: &Piece, s: Real) -> Vec2 {
    match *piece {
        Piece::Line { start, end } => start + (end - start).normalized() * s,
        Piece::Arc { center, radius, start_angle, sweep } => {
            center + Vec2::from_angle(start_angle + sweep.signum() * s / radius) * radius
        }
        Piece::Hermite { p0, .. } => p0,
    }
}

/// Whether `q` is certainly at least `need` from all of a placed line or arc (so from any
/// prefix of it): its distance from the whole line or circle the piece lies on, a lower
/// bound found without a library call, clears `need` by far more than rounding (1e-9 m;
/// coordinates are below 1e4 m). Where this says yes, [`distance_to_prefix`] is never below
/// `need`, so skipping it changes no decision.
#[inline]
fn certainly_clear(pl: &Placed, q: Vec2, need: Real) -> bool {
    const MARGIN: Real = 1e-9;
    match pl.piece {
        Piece::Line { start, .. } => (q - start).cross(pl.dir).abs() >= need + MARGIN,
        Piece::Arc { center, radius, .. } => {
            let d2 = (q - center).norm_squared();
            let outer = radius + need + MARGIN;
            let inner = radius - need - MARGIN;
            d2 >= outer * outer || (inner > 0.0 && d2 <= inner * inner)
        }
        Piece::Hermite { .. } => false,
    }
}

/// [`point_on`] of a placed piece, from its cached direction (the same value).
fn placed_point(pl: &Placed, s: Real) -> Vec2 {
    match pl.piece {
        Piece::Line { start, .. } => start + pl.dir * s,
        _ => point_on(&pl.piece, s),
    }
}

/// Distance from `q` to the first `smax` metres of a placed line or arc.
fn distance_to_prefix(pl: &Placed, q: Vec2, smax: Real) -> Real {
    match pl.piece {
        Piece::Line { start, .. } => {
            let dir = pl.dir;
            let u = (q - start).dot(dir).clamp(0.0, smax);
            (q - (start + dir * u)).norm()
        }
        Piece::Arc { center, radius, sweep, .. } => {
            let sign = sweep.signum();
            let u0 = pl.dir;
            let v = q - center;
            let mut rel = (sign * u0.cross(v)).atan2(u0.dot(v));
            if rel < 0.0 {
                rel += TAU;
            }
            if rel <= smax / radius {
                (v.norm() - radius).abs()
            } else {
                let a = (q - pl.first).norm();
                // The whole piece (every part but the latest): its cached last point.
                let end = if smax == pl.len { pl.last } else { point_on(&pl.piece, smax) };
                let b = (q - end).norm();
                a.min(b)
            }
        }
        Piece::Hermite { p0, .. } => (q - p0).norm(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    /// Smallest distance between two points of the course more than `sep` apart along it,
    /// from samples every `ds`.
    fn min_separation(course: &Course, ds: Real, sep: Real) -> Real {
        let n = (course.length() / ds).ceil() as usize;
        let pts: Vec<(Real, Vec2)> = (0..=n)
            .map(|k| {
                let s = course.length() * k as Real / n as Real;
                (s, course.point_at(s))
            })
            .collect();
        let mut best = Real::INFINITY;
        for (i, (si, pi)) in pts.iter().enumerate() {
            for (sj, pj) in &pts[..i] {
                if si - sj > sep {
                    best = best.min((*pi - *pj).norm_squared());
                }
            }
        }
        best.sqrt()
    }

    #[test]
    fn random_courses_respect_the_spec_over_200_seeds() {
        let spec = RandomCourseSpec::default();
        for seed in 0..200u64 {
            let c = Course::random(&spec, &mut ChaCha8Rng::seed_from_u64(seed));
            assert!(!c.is_closed());
            assert!((c.length() - spec.length).abs() < 1e-9, "seed {seed}: length {}", c.length());
            let (p0, h0) = c.start_pose();
            assert!(p0.norm() < 1e-15 && h0.abs() < 1e-15, "seed {seed}: start {p0:?} {h0}");
            assert!(c.corners().is_empty(), "seed {seed}: not G1: {:?}", c.corners());
            for g in c.piece_geoms() {
                assert!(g.length() <= spec.max_piece_length + 1e-12, "seed {seed}: piece too long");
                assert!(g.length() >= 0.5 * spec.min_piece_length - 1e-12, "seed {seed}: piece too short");
                assert!(g.curvature_at(0.0).abs() <= spec.max_curvature * (1.0 + 1e-12), "seed {seed}: curvature");
                match *g.piece() {
                    Piece::Arc { radius, sweep, .. } => {
                        assert!(radius >= 1.0 / spec.max_curvature * (1.0 - 1e-12));
                        assert!(sweep.abs() <= PI + 1e-12);
                    }
                    Piece::Line { .. } => {}
                    Piece::Hermite { .. } => panic!("random courses have no Hermite pieces"),
                }
            }
            // All but the last two pieces are within the drawn range.
            let n = c.piece_geoms().len();
            for g in &c.piece_geoms()[..n.saturating_sub(2)] {
                assert!(g.length() >= spec.min_piece_length - 1e-12);
            }
        }
    }

    #[test]
    fn random_courses_keep_their_clearance() {
        let spec = RandomCourseSpec::default();
        for seed in 0..40u64 {
            let c = Course::random(&spec, &mut ChaCha8Rng::seed_from_u64(seed));
            let sep = SAME_PART + CHECK_SPACING;
            let d = min_separation(&c, 0.05, sep + 0.05);
            assert!(d >= RANDOM_CLEARANCE - 1e-9, "seed {seed}: parts {d} m apart");
        }
    }

    #[test]
    fn random_is_deterministic_and_varied() {
        let a = Course::random(&RandomCourseSpec::default(), &mut ChaCha8Rng::seed_from_u64(5));
        let b = Course::random(&RandomCourseSpec::default(), &mut ChaCha8Rng::seed_from_u64(5));
        let c = Course::random(&RandomCourseSpec::default(), &mut ChaCha8Rng::seed_from_u64(6));
        assert_eq!(a.pieces(), b.pieces());
        assert_ne!(a.pieces(), c.pieces());
    }

    #[test]
    fn random_sanitises_odd_specs() {
        let odd = [
            RandomCourseSpec { length: Real::NAN, ..Default::default() },
            RandomCourseSpec { length: -3.0, max_curvature: Real::INFINITY, ..Default::default() },
            RandomCourseSpec { length: 0.2, ..Default::default() },
            RandomCourseSpec { min_piece_length: 4.0, max_piece_length: 1.0, ..Default::default() },
            RandomCourseSpec { min_piece_length: 1.0, max_piece_length: 1.5, length: 10.3, ..Default::default() },
            RandomCourseSpec { max_curvature: 0.0, ..Default::default() },
            RandomCourseSpec { max_curvature: 1e-9, ..Default::default() },
            RandomCourseSpec { max_curvature: 50.0, straight_fraction: -1.0, ..Default::default() },
            RandomCourseSpec {
                straight_fraction: 2.0,
                length: 1e9,
                min_piece_length: 200.0,
                max_piece_length: 300.0,
                ..Default::default()
            },
            RandomCourseSpec { min_piece_length: 0.0, max_piece_length: 1e-9, length: 3.0, ..Default::default() },
        ];
        for (i, spec) in odd.iter().enumerate() {
            let c = Course::random(spec, &mut ChaCha8Rng::seed_from_u64(i as u64));
            assert!(c.length().is_finite() && c.length() > 0.0, "spec {i}");
            assert!(c.corners().is_empty(), "spec {i}");
        }
        let straight = Course::random(
            &RandomCourseSpec { max_curvature: 0.0, length: 10.0, ..Default::default() },
            &mut ChaCha8Rng::seed_from_u64(1),
        );
        assert!((straight.point_at(10.0) - Vec2::new(10.0, 0.0)).norm() < 1e-9);
    }
}
