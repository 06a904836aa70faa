//! Path planning for the Snake (§4.1, "path planning"): the Hermite spline (4.3)–(4.5) through
//! a route of beacons, as a course of Hermite pieces the virtual ruler follows.
//!
//! Each route item gives one or two *waypoints* `(P_i, Q_i)`, a point and a parametric tangent
//! of modulus `q`:
//! * a gate: its middle, the tangent across it (`P₀ = (M₀ + M₁)/2`, `Q₀ = q ℑ(M₁ − M₀)/‖·‖`);
//! * a rounded beacon `M_j`: `P_i = M_j + s p ℑ(g)/‖g‖`, `Q_i = q g/‖g‖` with the generating
//!   vector `g = M_next − M_prev` of its neighbours on the route and the side factor `s = +1`
//!   for a beacon kept on the right, `−1` on the left (the alternation the printed (4.5)
//!   lacks, digest erratum 26);
//! * a beacon where the route turns back (its neighbours on the same side of it): the end
//!   rule after (4.5), two waypoints with `g = M_j − M_prev` and then `g = M_prev − M_j`,
//!   which loop around it.
//!
//! Consecutive waypoints are joined by the Hermite pieces (4.3) (`R(0) = P_i`, `R(1) = P_{i+1}`,
//! `R'(0) = Q_i`, `R'(1) = Q_{i+1}`). The curve is C¹ only: its curvature jumps at the joints
//! (digest erratum 27; [`joint_curvature_jumps`]).

use crate::courses::{Course, Piece};
use crate::field::RouteItem;
use crate::math::{Real, Vec2};

/// The spline's two shape parameters of (4.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SplineShape {
    /// `p` (m): how far the path passes from a rounded beacon's centre.
    pub offset: Real,
    /// `q` (m): the modulus of the parametric tangents.
    pub tangent: Real,
}

/// One waypoint: a point `P` and the parametric tangent `Q` there.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waypoint {
    /// `P` (m).
    pub point: Vec2,
    /// `Q` (m per unit of the spline parameter).
    pub tangent: Vec2,
}

/// The anchor of route item `item` as the neighbour of a round of beacon `of`: a beacon's
/// position; for a gate, its other beacon when it holds `of` (so that the snake's first and
/// last rounded beacons take their generating vectors from the beacons `M_{j±1}` of (4.5)),
/// else its middle.
fn anchor(positions: &[Vec2], item: &RouteItem, of: usize) -> Vec2 {
    match *item {
        RouteItem::Gate(g) if g.left == of => positions[g.right],
        RouteItem::Gate(g) if g.right == of => positions[g.left],
        RouteItem::Gate(g) => (positions[g.left] + positions[g.right]) * 0.5,
        RouteItem::Round { beacon, .. } => positions[beacon],
    }
}

/// Which rounds of `route` turn back (the end rule), judged on the beacon positions
/// `positions` (the layout's nominal ones, so that replanning keeps the path's structure):
/// those whose neighbours on the route lie on the same side of it.
pub fn turning_points(positions: &[Vec2], route: &[RouteItem], out: &mut Vec<bool>) {
    out.clear();
    for (k, item) in route.iter().enumerate() {
        let turning = match *item {
            RouteItem::Round { beacon, .. } if k > 0 && k + 1 < route.len() => {
                let m = positions[beacon];
                (m - anchor(positions, &route[k - 1], beacon)).dot(anchor(positions, &route[k + 1], beacon) - m) < 0.0
            }
            _ => false,
        };
        out.push(turning);
    }
}

/// The waypoints (4.5) of `route` through beacons at `positions`, with `turning` from
/// [`turning_points`], into `out` (cleared; no allocation when it has the capacity).
pub fn route_waypoints(
    positions: &[Vec2],
    route: &[RouteItem],
    turning: &[bool],
    shape: SplineShape,
    out: &mut Vec<Waypoint>,
) {
    out.clear();
    let (p, q) = (shape.offset, shape.tangent);
    for (k, item) in route.iter().enumerate() {
        match *item {
            RouteItem::Gate(g) => {
                let (l, r) = (positions[g.left], positions[g.right]);
                out.push(Waypoint { point: (l + r) * 0.5, tangent: (r - l).normalized().perp() * q });
            }
            RouteItem::Round { beacon, side } => {
                let m = positions[beacon];
                let prev = match k {
                    0 => m - (anchor(positions, &route[k + 1], beacon) - m),
                    _ => anchor(positions, &route[k - 1], beacon),
                };
                let next = if k + 1 < route.len() { anchor(positions, &route[k + 1], beacon) } else { m + (m - prev) };
                let s = side.offset_sign();
                let around = |g: Vec2| {
                    let u = g.normalized();
                    Waypoint { point: m + u.perp() * (s * p), tangent: u * q }
                };
                if turning[k] {
                    out.push(around(m - prev));
                    out.push(around(prev - m));
                } else {
                    out.push(around(next - prev));
                }
            }
        }
    }
}

/// The most waypoints a route can give.
pub fn max_waypoints(route: &[RouteItem]) -> usize {
    2 * route.len()
}

/// The whole path into `out` (cleared): a lead-in line from `start` along `heading` (rad) of
/// `lead_in` metres, a Hermite piece from its end (tangent `q` along it) to the first waypoint,
/// the Hermite pieces through the waypoints, and a run-out line of `run_out` metres along the
/// last waypoint's tangent.
pub fn path_pieces(
    start: Vec2,
    heading: Real,
    lead_in: Real,
    waypoints: &[Waypoint],
    shape: SplineShape,
    run_out: Real,
    out: &mut Vec<Piece>,
) {
    out.clear();
    let dir = Vec2::from_angle(heading);
    let lead_end = start + dir * lead_in;
    out.push(Piece::Line { start, end: lead_end });
    let mut from = Waypoint { point: lead_end, tangent: dir * shape.tangent };
    for w in waypoints {
        out.push(Piece::Hermite { p0: from.point, p1: w.point, q0: from.tangent, q1: w.tangent });
        from = *w;
    }
    out.push(Piece::Line { start: from.point, end: from.point + from.tangent.normalized() * run_out });
}

/// The curvature just after minus just before each joint between consecutive Hermite pieces
/// of `course` (1/m): the C¹ spline's jumps (digest erratum 27: 0.0888 and 0.0857 1/m in the
/// 6-beacon example of §3.F).
pub fn joint_curvature_jumps(course: &Course) -> Vec<Real> {
    let starts = course.piece_starts();
    let geoms = course.piece_geoms();
    let hermite = |i: usize| matches!(course.pieces()[i], Piece::Hermite { .. });
    (1..geoms.len())
        .filter(|&i| hermite(i) && hermite(i - 1))
        .map(|i| geoms[i].curvature_at(0.0) - geoms[i - 1].curvature_at(starts[i] - starts[i - 1]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::field::{Side, snake_route};

    fn example() -> Vec<Vec2> {
        [(0.0, 0.0), (1.2, 0.1), (3.0, -0.1), (4.1, 0.2), (6.0, 0.0), (7.0, 0.1)].map(|(x, y)| Vec2::new(x, y)).to_vec()
    }

    /// The digest's 6-beacon example (§3.F): the snake with the side factor `(−1)^j` (beacon 1
    /// on the left), `p = 0.5`, `q = 1.5`: the curvature jumps by +0.0888 and +0.0857 1/m at the
    /// joints between the rounded beacons' pieces (the "C²" claim after (4.5) is false).
    #[test]
    fn the_spline_of_the_digest_example_jumps_in_curvature_at_its_joints() {
        let m = example();
        let route = snake_route(6, Side::Left, false);
        let shape = SplineShape { offset: 0.5, tangent: 1.5 };
        let mut turning = vec![];
        turning_points(&m, &route, &mut turning);
        assert!(turning.iter().all(|t| !t));
        let mut w = vec![];
        route_waypoints(&m, &route, &turning, shape, &mut w);
        assert_eq!(w.len(), 6);
        // The first waypoint is the first gate's middle, crossed with beacon 1 on the left.
        assert_eq!(w[0].point, (m[0] + m[1]) * 0.5);
        assert!(w[0].tangent.y < 0.0 && (w[0].tangent.norm() - 1.5).abs() < 1e-12);
        let pieces: Vec<Piece> = w
            .windows(2)
            .map(|p| Piece::Hermite { p0: p[0].point, p1: p[1].point, q0: p[0].tangent, q1: p[1].tangent })
            .collect();
        let c = Course::new(pieces, false).unwrap();
        let jumps = joint_curvature_jumps(&c);
        assert_eq!(jumps.len(), 4);
        assert!((jumps[1] - 0.0888).abs() < 5e-5 && (jumps[2] - 0.0857).abs() < 5e-5, "{jumps:?}");
    }

    /// The path passes each rounded beacon at the offset `p` on its side, heading along the
    /// generating vector, and loops around a turning point.
    #[test]
    fn waypoints_pass_beacons_on_their_sides_and_loop_at_the_end() {
        let m: Vec<Vec2> = (0..4).map(|j| Vec2::new(1.5 * j as Real, 0.0)).collect();
        let route = snake_route(4, Side::Right, true);
        let shape = SplineShape { offset: 0.5, tangent: 1.5 };
        let mut turning = vec![];
        turning_points(&m, &route, &mut turning);
        let mut w = vec![];
        route_waypoints(&m, &route, &turning, shape, &mut w);
        // Gate, rounds 1, 2, the end beacon 3 (two waypoints), rounds 2, 1, gate.
        assert_eq!(turning.iter().filter(|t| **t).count(), 1);
        assert_eq!(w.len(), 8);
        let y: Vec<Real> = w.iter().map(|p| p.point.y).collect();
        assert_eq!([y[1], y[2], y[3], y[4], y[5], y[6]], [0.5, -0.5, 0.5, -0.5, 0.5, -0.5]);
        assert!(w[3].tangent.x > 0.0 && w[4].tangent.x < 0.0, "the loop turns back around beacon 3");
        let mut pieces = vec![];
        path_pieces(Vec2::new(-2.0, -1.0), 0.0, 1.0, &w, shape, 2.0, &mut pieces);
        assert_eq!(pieces.len(), w.len() + 2);
        Course::new(pieces, false).unwrap();
    }
}
