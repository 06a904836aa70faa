//! The two per-step course queries of a group of envs at once, on SIMD lanes.
//!
//! A batch steps its envs in groups of [`LANES`]; when they share one course, the hinted
//! nearest point ([`Course::nearest`]) and the first ruler's crossing
//! ([`Course::ruler_crossing`]) of the whole group run as one query per lane
//! ([`Course::probe_group`]). Each lane reads its hinted piece from a table of fixed-size
//! records (lines and arcs of at most a half turn in one layout), computes the line's and
//! the arc's answer, both without branches, and keeps the one its piece calls for.
//!
//! Only the scalar queries' *fast path* runs on lanes: the answer lies inside the hinted
//! piece and the precomputed half-planes and boxes rule out every window piece. A lane that
//! leaves it anywhere (a point past a piece's end or near a neighbour, a crossing near an
//! arc's end ray, no crossing on the hinted piece, a Hermite piece, a hint out of range) is
//! reported as not answered, and the caller asks the scalar query, which decides afresh.
//! Every lane performs the scalar fast path's operations in its order, with no fused
//! multiply-add, so an answered lane is bit for bit what the scalar query returns (tested
//! below against it on every level the CPU has).

// Off x86-64 only the one-lane instantiation exists.
#![cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]

use super::course::Course;
use super::numeric::atan_plus_lanes;
use super::piece::{END_SLACK, PieceGeom, SECTOR_MARGIN, arc_heading_lanes};
use crate::math::{Real, Vec2};
use crate::models::GroupPoses;
use crate::simd::{Lane, SimdLevel};

/// Envs per group query.
pub const LANES: usize = 8;

/// Shape fields of a record (see [`PieceGeom::lane_shape`]).
pub(super) const SHAPE_FIELDS: usize = 17;

// Record layout: the nearest-point query reads the first three blocks of eight reals, the
// ruler query the last three, each block read by one wide load per lane and transposed
// ([`Lane::transpose`]). `F0`… are the shape fields of `PieceGeom::lane_shape`.
const BLOCK: usize = 8;
/// Nearest point: kind, length, s0, s1, F0–F3 | F4, F5, F10–F15 | F16, the two window
/// pieces' separating half-planes (n.x, n.y, o).
const NEAR: usize = 0;
/// Ruler: kind, length, F0–F3, F6, F7 | F8, F9, the piece's padded box (min x, min y, max
/// x, max y), the first window piece's box x range | its y range, the second's box.
const RULER: usize = 3 * BLOCK;
/// Reals per record (six cache lines).
const REC: usize = 6 * BLOCK;
const _: () = assert!(SHAPE_FIELDS == 17 && super::HINT_WINDOW == 1);

/// The rows of the lanes beyond the register's width (never read).
static EMPTY: [Real; BLOCK] = [0.0; BLOCK];

/// Kind of a piece the lanes cannot answer for.
const KIND_SCALAR: Real = 2.0;

/// One record per piece: what the fast paths of both hinted queries read.
#[derive(Clone, Debug, Default)]
pub(super) struct LaneTable {
    records: Vec<Record>,
}

/// A piece's record, aligned to a cache line so that no block load straddles two.
#[derive(Clone, Debug)]
#[repr(C, align(64))]
struct Record([Real; REC]);

impl LaneTable {
    /// Removes every record (keeping the allocation).
    pub(super) fn clear(&mut self) {
        self.records.clear();
    }

    /// Makes room for `pieces` records in all.
    pub(super) fn reserve(&mut self, pieces: usize) {
        self.records.reserve(pieces.saturating_sub(self.records.len()));
    }

    /// Bytes of one piece's record.
    pub(super) const RECORD_BYTES: usize = std::mem::size_of::<Record>();

    /// Appends piece `g`'s record: its arc-length range `[s0, s1)`, the padded boxes and the
    /// half-planes of its window pieces (in window order).
    pub(super) fn push(
        &mut self,
        g: &PieceGeom,
        (s0, s1): (Real, Real),
        boxes: &[(Vec2, Vec2); 2],
        planes: &[(Vec2, Real); 2],
    ) {
        let (kind, f) = g.lane_shape().unwrap_or((KIND_SCALAR, [0.0; SHAPE_FIELDS]));
        let len = g.length();
        let (lo, hi) = g.padded_box();
        let [(n0, o0), (n1, o1)] = *planes;
        let [(a0, b0), (a1, b1)] = *boxes;
        #[rustfmt::skip]
        let r = [
            // Nearest point.
            kind, len, s0, s1, f[0], f[1], f[2], f[3],
            f[4], f[5], f[10], f[11], f[12], f[13], f[14], f[15],
            f[16], n0.x, n0.y, o0, n1.x, n1.y, o1, 0.0,
            // Ruler.
            kind, len, f[0], f[1], f[2], f[3], f[6], f[7],
            f[8], f[9], lo.x, lo.y, hi.x, hi.y, a0.x, b0.x,
            a0.y, b0.y, a1.x, a1.y, b1.x, b1.y, 0.0, 0.0,
        ];
        self.records.push(Record(r));
    }
}

/// The inputs of a group query, per lane: its nearest-point hint and its first ruler's
/// crossing hint, and the first ruler's distance `h` ahead of A and half-length, per lane or
/// (`ruler_shared`) the same for all. The robots' poses come separately, as the drive's
/// group step leaves them ([`GroupPoses`]).
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct GroupProbe {
    pub near_hint: [usize; LANES],
    pub ruler_hint: [usize; LANES],
    pub ruler_shared: Option<(Real, Real)>,
    pub ruler_distance: [Real; LANES],
    pub ruler_half_length: [Real; LANES],
}

/// The answers of a group query. Lane `i` answered the nearest point when bit `i` of `near`
/// is set, the crossing when bit `i` of `cross` is; the other lanes' values are meaningless.
/// Neither hint moves on an answered lane.
#[derive(Clone, Copy, Debug)]
pub(crate) struct GroupAnswer {
    pub near: u32,
    pub cross: u32,
    /// [`Nearest`](super::Nearest)'s `s`, `lateral`, `heading` and `curvature`.
    pub s: [Real; LANES],
    pub lateral: [Real; LANES],
    pub heading: [Real; LANES],
    pub curvature: [Real; LANES],
    /// The crossing's `t` ([`Course::ruler_crossing`]).
    pub t: [Real; LANES],
}

impl GroupAnswer {
    /// No lane answered.
    pub(crate) const NONE: GroupAnswer = GroupAnswer {
        near: 0,
        cross: 0,
        s: [0.0; LANES],
        lateral: [0.0; LANES],
        heading: [0.0; LANES],
        curvature: [0.0; LANES],
        t: [0.0; LANES],
    };
}

impl Course {
    /// For each lane `i`, [`nearest`](Course::nearest) of `(x, y)` with hint `near_hint`, and
    /// the first ruler's [`ruler_crossing`](Course::ruler_crossing) (centre `h` ahead of A
    /// along the heading, direction the robot's left), where the scalar queries' fast path
    /// answers (see the [module documentation](self)), on the widest SIMD this CPU has.
    #[inline]
    pub(crate) fn probe_group(&self, poses: &GroupPoses, q: &GroupProbe, out: &mut GroupAnswer) {
        self.probe_group_at(SimdLevel::detect(), poses, q, out)
    }

    /// [`probe_group`](Course::probe_group) at a given SIMD level (the scalar level runs the
    /// one-lane form of the same code).
    ///
    /// # Panics
    /// If this CPU does not support `level`.
    pub(crate) fn probe_group_at(&self, level: SimdLevel, poses: &GroupPoses, q: &GroupProbe, out: &mut GroupAnswer) {
        assert!(level.is_supported(), "this CPU has no {} instructions", level.name());
        let t = self.lane_table();
        // Every value of every lane is written below; only the bits accumulate.
        (out.near, out.cross) = (0, 0);
        match level {
            SimdLevel::Scalar => probe::<f64>(t, poses, q, out),
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Sse2 => probe::<crate::simd::Sse2x2>(t, poses, q, out),
            // SAFETY: the level is supported (asserted above).
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx => unsafe { probe_avx(t, poses, q, out) },
            // SAFETY: the level is supported (asserted above).
            #[cfg(target_arch = "x86_64")]
            SimdLevel::Avx512 => unsafe { probe_avx512(t, poses, q, out) },
            #[cfg(not(target_arch = "x86_64"))]
            _ => unreachable!("unsupported levels were refused above"),
        }
    }
}

crate::simd::lane_kernels!(probe => probe_avx, probe_avx512(
    t: &LaneTable,
    poses: &GroupPoses,
    q: &GroupProbe,
    out: &mut GroupAnswer,
));

#[inline(always)]
fn probe<S: Lane>(t: &LaneTable, poses: &GroupPoses, q: &GroupProbe, out: &mut GroupAnswer) {
    let mut k = 0;
    while k < LANES {
        probe_lanes::<S>(t, poses, q, out, k);
        k += S::W;
    }
}

/// Lanes `k..k + S::W` of a group query.
#[inline(always)]
fn probe_lanes<S: Lane>(t: &LaneTable, poses: &GroupPoses, q: &GroupProbe, out: &mut GroupAnswer, k: usize) {
    let n = t.records.len();
    // A register from one value per lane, through a local array that the compiler keeps in
    // registers (a wide load of just-stored scalars would stall on the stores).
    macro_rules! lanes {
        ($i:ident => $e:expr) => {{
            let mut a = [0.0; LANES];
            for $i in 0..S::W {
                a[$i] = $e;
            }
            S::load(&a)
        }};
    }
    // The hinted records, one row per block and lane; a hint out of range reads record 0 and
    // leaves its lane unanswered.
    let mut hints_ok = 0u32;
    let first = &t.records[0].0;
    let mut near: [&[Real; REC]; LANES] = [first; LANES];
    let mut ruler: [&[Real; REC]; LANES] = [first; LANES];
    for i in 0..S::W {
        let (hn, hr) = (q.near_hint[k + i], q.ruler_hint[k + i]);
        if hn < n && hr < n {
            hints_ok |= 1 << i;
            near[i] = &t.records[hn].0;
            ruler[i] = &t.records[hr].0;
        }
    }
    macro_rules! block {
        ($recs:ident, $b:expr) => {{
            let mut rows: [&[Real; BLOCK]; LANES] = [&EMPTY; LANES];
            for i in 0..S::W {
                rows[i] = $recs[i][$b..$b + BLOCK].try_into().expect("a block");
            }
            S::transpose(&rows)
        }};
    }
    let zero = S::splat(0.0);
    let (x, y) = (S::load_packed(&poses[0][k..]), S::load_packed(&poses[1][k..]));
    let (sin, cos) = (S::load_packed(&poses[2][k..]), S::load_packed(&poses[3][k..]));

    // ---- Nearest point: `Course::nearest`'s fast path on the hinted piece.
    let [kind, length, s0, s1, f0, f1, f2, f3] = block!(near, NEAR);
    let [f4, f5, smx, smy, umx, umy, sin_half, cos_half] = block!(near, NEAR + BLOCK);
    let [half_sweep, n0x, n0y, o0, n1x, n1y, o1, _] = block!(near, NEAR + 2 * BLOCK);
    let is_line = kind.lt(S::splat(0.5));
    let is_arc = S::and(kind.gt(S::splat(0.5)), kind.lt(S::splat(1.5)));
    // Line: `s = (p − start)·dir`, inside the piece only unclamped.
    let ls = x.sub(f0).mul(f2).add(y.sub(f1).mul(f3));
    let (lpx, lpy) = (f0.add(f2.mul(ls)), f1.add(f3.mul(ls)));
    // Arc (inside its sector): the polar angle from the start by `atan_plus`.
    let (radius, sign, heading0, curvature) = (f2, f3, f4, f5);
    let (vx, vy) = (x.sub(f0), y.sub(f1));
    let r = vx.mul(vx).add(vy.mul(vy)).sqrt();
    let tau = r.scale(SECTOR_MARGIN);
    let cm = smx.mul(vy).sub(smy.mul(vx));
    let dm = umx.mul(vx).add(umy.mul(vy));
    let g = dm.mul(sin_half).sub(cm.abs().mul(cos_half));
    let rel = atan_plus_lanes(cm, dm, half_sweep);
    let inside = S::and(g.gt(tau), rel.ge(zero));
    let inv_r = S::splat(1.0).div(r);
    let (ux, uy) = (vx.mul(inv_r), vy.mul(inv_r));
    let (apx, apy) = (f0.add(ux.mul(radius)), f1.add(uy.mul(radius)));
    let arc_s = radius.mul(rel);
    let arc_s = S::select(arc_s.le(length), arc_s, length);
    let (atx, aty) = (uy.neg().mul(sign), ux.mul(sign));
    let arc_heading = arc_heading_lanes(heading0, sign, rel);
    // The piece's kind picks.
    let cs = S::select(is_line, ls, arc_s);
    let (px, py) = (S::select(is_line, lpx, apx), S::select(is_line, lpy, apy));
    let (tx, ty) = (S::select(is_line, f2, atx), S::select(is_line, f3, aty));
    let heading = S::select(is_line, f4, arc_heading);
    let curvature = S::select(is_line, zero, curvature);
    let (ex, ey) = (x.sub(px), y.sub(py));
    let d = ex.mul(ex).add(ey.mul(ey)).sqrt();
    let mut ok = S::and(S::or(is_line, S::and(is_arc, inside)), S::and(cs.gt(zero), cs.lt(length)));
    let margin = d.scale(1.0 + 1e-12);
    for (nx, ny, o) in [(n0x, n0y, o0), (n1x, n1y, o1)] {
        ok = S::and(ok, o.sub(nx.mul(x).add(ny.mul(y))).gt(margin));
    }
    let s = s0.add(cs);
    ok = S::and(ok, s.lt(s1));
    let lateral = S::select(tx.mul(ey).sub(ty.mul(ex)).lt(zero), d.neg(), d);
    out.near |= (S::bits(ok) & hints_ok) << k;
    s.store(&mut out.s[k..]);
    lateral.store(&mut out.lateral[k..]);
    heading.store(&mut out.heading[k..]);
    curvature.store(&mut out.curvature[k..]);

    // ---- Ruler crossing: `Course::ruler_crossing`'s fast path on the hinted piece.
    let [kind, length, f0, f1, f2, f3, su0x, su0y] = block!(ruler, RULER);
    let [su1x, su1y, bminx, bminy, bmaxx, bmaxy, w0minx, w0maxx] = block!(ruler, RULER + BLOCK);
    let [w0miny, w0maxy, w1minx, w1miny, w1maxx, w1maxy, _, _] = block!(ruler, RULER + 2 * BLOCK);
    let (h, half) = match q.ruler_shared {
        Some((h, half)) => (S::splat(h), S::splat(half)),
        None => (lanes!(i => q.ruler_distance[k + i]), lanes!(i => q.ruler_half_length[k + i])),
    };
    // `RulerSpec::centre` and the robot's left axis.
    let (qx, qy) = (x.add(cos.mul(h)), y.add(sin.mul(h)));
    let (dx, dy) = (sin.neg(), cos);
    let dd = dx.mul(dx).add(dy.mul(dy));
    let valid = S::and(half.ge(zero), dd.gt(zero));
    let (extx, exty) = (dx.abs().mul(half), dy.abs().mul(half));
    let (lox, loy, hix, hiy) = (qx.sub(extx), qy.sub(exty), qx.add(extx), qy.add(exty));
    let norm_dir = dd.sqrt();
    macro_rules! overlaps {
        ($minx:expr, $miny:expr, $maxx:expr, $maxy:expr) => {
            S::and(S::and(lox.le($maxx), hix.ge($minx)), S::and(loy.le($maxy), hiy.ge($miny)))
        };
    }
    let own = overlaps!(bminx, bminy, bmaxx, bmaxy);
    let window = S::or(overlaps!(w0minx, w0miny, w0maxx, w0maxy), overlaps!(w1minx, w1miny, w1maxx, w1maxy));
    let is_line = kind.lt(S::splat(0.5));
    let is_arc = S::and(kind.gt(S::splat(0.5)), kind.lt(S::splat(1.5)));
    // Line: Cramer's rule for start + s·e = centre + t·dir.
    let denom = f2.mul(dy).sub(f3.mul(dx));
    let parallel = denom.abs().le(norm_dir.scale(1e-12));
    let (wx, wy) = (qx.sub(f0), qy.sub(f1));
    let ls = wx.mul(dy).sub(wy.mul(dx)).div(denom);
    let lt = wx.mul(f3).sub(wy.mul(f2)).div(denom);
    let slack = S::splat(END_SLACK).mul(S::splat(1.0).add(length));
    let line_hit = S::andnot(parallel, S::and(lt.abs().le(half), S::and(ls.ge(slack.neg()), ls.le(length.add(slack)))));
    // Arc: the stable pair of roots of dd t² + 2 b t + k = 0, each inside the sweep or not.
    let radius = f2;
    let (mx, my) = (qx.sub(f0), qy.sub(f1));
    let b = dx.mul(mx).add(dy.mul(my));
    let kk = mx.mul(mx).add(my.mul(my)).sub(radius.mul(radius));
    let disc = b.mul(b).sub(dd.mul(kk));
    let disc_ok = disc.ge(zero);
    let qr = b.add(disc.sqrt().copysign(b)).neg();
    let two_roots = S::or(qr.lt(zero), qr.gt(zero));
    let t1 = S::select(two_roots, qr.div(dd), zero);
    let t2 = kk.div(qr);
    let arc_tau = radius.scale(SECTOR_MARGIN);
    // (found, unsure) of a root: within the ruler and inside the sweep, or too close to an
    // end ray to tell without the angle.
    macro_rules! root {
        ($t:expr) => {{
            let t = $t;
            let within = t.abs().le(half);
            let (vx, vy) = (mx.add(dx.mul(t)), my.add(dy.mul(t)));
            let c = su0x.mul(vy).sub(su0y.mul(vx));
            let e = vx.mul(su1y).sub(vy.mul(su1x));
            let inside = S::and(c.gt(arc_tau), e.gt(arc_tau));
            let outside = S::or(c.lt(arc_tau.neg()), e.lt(arc_tau.neg()));
            (S::and(within, inside), S::andnot(S::or(inside, outside), within))
        }};
    }
    let (found1, unsure1) = root!(t1);
    let (found2, unsure2) = root!(t2);
    let (found2, unsure2) = (S::and(two_roots, found2), S::and(two_roots, unsure2));
    // Within a piece the first root found wins a tie.
    let second = S::and(found2, S::or(S::andnot(found1, found2), t2.abs().lt(t1.abs())));
    let arc_t = S::select(second, t2, t1);
    let arc_hit = S::and(disc_ok, S::andnot(S::or(unsure1, unsure2), S::or(found1, found2)));
    let hit = S::or(S::and(is_line, line_hit), S::and(is_arc, arc_hit));
    let ok = S::and(S::and(valid, own), S::andnot(window, hit));
    out.cross |= (S::bits(ok) & hints_ok) << k;
    S::select(is_line, lt, arc_t).store(&mut out.t[k..]);
}

#[cfg(test)]
// Lane `i` indexes several arrays at once.
#[allow(clippy::needless_range_loop)]
mod tests {
    use super::*;
    use crate::courses::{Piece, RandomCourseSpec};
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::{FRAC_PI_2, TAU};

    /// Every answered lane equals the scalar queries bit for bit, and the fast path answers
    /// most lanes of a robot near the line; on every level this CPU has.
    fn check(course: &Course, seed: u64, min_answered: f64) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let (mut answered, mut total) = (0usize, 0usize);
        let n = course.pieces().len();
        for round in 0..400 {
            let mut q = GroupProbe::default();
            let mut poses = [[0.0; LANES]; 4];
            for i in 0..LANES {
                let s = rng.random_range(0.0..course.length());
                let (point, heading) = course.pose_at(s);
                // Mostly near the line, sometimes far off it or heading across it.
                let off = if round % 10 == 0 { rng.random_range(-2.0..2.0) } else { rng.random_range(-0.05..0.05) };
                let a = point + Vec2::from_angle(heading).perp() * off;
                let psi =
                    heading + if round % 7 == 0 { rng.random_range(-3.0..3.0) } else { rng.random_range(-0.3..0.3) };
                (poses[0][i], poses[1][i]) = (a.x, a.y);
                (poses[2][i], poses[3][i]) = psi.sin_cos();
                let hint = course.piece_at(s);
                // Some hints off by one piece, some out of range.
                let jitter = |r: &mut ChaCha8Rng| match r.random_range(0..10) {
                    0 => (hint + 1) % n,
                    1 => hint + n,
                    _ => hint,
                };
                q.near_hint[i] = jitter(&mut rng);
                q.ruler_hint[i] = jitter(&mut rng);
                q.ruler_distance[i] = if round % 5 == 0 { -0.1 } else { 0.15 };
                q.ruler_half_length[i] = if round % 13 == 0 { 0.5 } else { 0.08 };
            }
            // Every other round the first lane's ruler for all.
            if round % 2 == 1 {
                q.ruler_shared = Some((q.ruler_distance[0], q.ruler_half_length[0]));
                q.ruler_distance = [q.ruler_distance[0]; LANES];
                q.ruler_half_length = [q.ruler_half_length[0]; LANES];
            }
            for level in SimdLevel::ALL.into_iter().filter(|l| l.is_supported()) {
                let mut out = GroupAnswer::NONE;
                course.probe_group_at(level, &poses, &q, &mut out);
                for i in 0..LANES {
                    let a = Vec2::new(poses[0][i], poses[1][i]);
                    let mut hint = q.near_hint[i];
                    let near = course.nearest(a, &mut hint);
                    if out.near >> i & 1 == 1 {
                        let got = [out.s[i], out.lateral[i], out.heading[i], out.curvature[i]];
                        let want = [near.s, near.lateral, near.heading, near.curvature];
                        assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "{level:?} nearest {got:?} {want:?}");
                        assert_eq!(hint, q.near_hint[i], "an answered lane's hint stays");
                    }
                    let centre = a + Vec2::new(poses[3][i], poses[2][i]) * q.ruler_distance[i];
                    let dir = Vec2::new(-poses[2][i], poses[3][i]);
                    let mut hint = q.ruler_hint[i];
                    let cross = course.ruler_crossing(centre, dir, q.ruler_half_length[i], &mut hint);
                    if out.cross >> i & 1 == 1 {
                        let (t, piece) = cross.expect("an answered lane has a crossing");
                        assert_eq!(out.t[i].to_bits(), t.to_bits(), "{level:?} crossing {} {t}", out.t[i]);
                        assert_eq!((piece, hint), (q.ruler_hint[i], q.ruler_hint[i]));
                    }
                    answered += (out.near >> i & 1) as usize + (out.cross >> i & 1) as usize;
                    total += 2;
                }
            }
        }
        let share = answered as f64 / total as f64;
        assert!(share >= min_answered, "only {share:.2} of the queries answered on lanes");
    }

    #[test]
    fn lanes_equal_the_scalar_queries_on_lines_and_arcs() {
        // Near the line with good hints (about half of the probes) the lanes answer.
        check(&Course::oval(2.0, 1.0), 1, 0.4);
        check(&Course::quarter_circles(1.0), 2, 0.4);
        check(&Course::straight(10.0), 3, 0.4);
        let zigzag = Course::new(
            vec![
                Piece::Line { start: Vec2::new(0.0, 0.0), end: Vec2::new(1.0, 0.5) },
                Piece::Line { start: Vec2::new(1.0, 0.5), end: Vec2::new(2.0, 0.0) },
                Piece::Line { start: Vec2::new(2.0, 0.0), end: Vec2::new(3.0, 0.5) },
            ],
            false,
        )
        .unwrap();
        check(&zigzag, 4, 0.3);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for seed in 0..4 {
            check(&Course::random(&RandomCourseSpec::default(), &mut rng), 10 + seed, 0.0);
        }
    }

    /// An arc of more than a half turn and Hermite pieces are left to the scalar queries.
    #[test]
    fn other_shapes_are_never_answered() {
        let full = Piece::Arc { center: Vec2::new(0.0, 1.0), radius: 1.0, start_angle: -FRAC_PI_2, sweep: TAU };
        let hermite = Piece::Hermite {
            p0: Vec2::new(0.0, 0.0),
            p1: Vec2::new(4.0, 0.0),
            q0: Vec2::new(4.0, 1.0),
            q1: Vec2::new(4.0, -1.0),
        };
        for course in [Course::new(vec![full], true).unwrap(), Course::new(vec![hermite], false).unwrap()] {
            let mut q = GroupProbe::default();
            let mut poses = [[0.0; LANES]; 4];
            for i in 0..LANES {
                let (p, psi) = course.pose_at(0.1 + 0.3 * i as Real);
                (poses[0][i], poses[1][i]) = (p.x, p.y);
                (poses[2][i], poses[3][i]) = psi.sin_cos();
                (q.ruler_distance[i], q.ruler_half_length[i]) = (0.15, 0.08);
            }
            // The scalar queries do find these.
            let mut hint = 0;
            let (a, heading) = (Vec2::new(poses[0][0], poses[1][0]), Vec2::new(poses[3][0], poses[2][0]));
            assert!(course.ruler_crossing(a + heading * 0.15, heading.perp(), 0.08, &mut hint).is_some());
            for level in SimdLevel::ALL.into_iter().filter(|l| l.is_supported()) {
                let mut out = GroupAnswer::NONE;
                course.probe_group_at(level, &poses, &q, &mut out);
                assert_eq!((out.near, out.cross), (0, 0), "{level:?}");
            }
        }
    }
}
