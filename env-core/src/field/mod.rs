//! The beacon field of §4: beacons (discs at given positions, switched on or off), gates
//! (ordered pairs of beacons the robot must pass between), the route through them, the
//! layouts of the competition's run schemes, and the geometry the Snake task scores with:
//! gate passages and contacts of the robot's footprint with beacons.
//!
//! ## The route
//! A route is a sequence of [`RouteItem`]s, as the planner (4.5) reads it:
//! * [`RouteItem::Gate`]: pass between two beacons, the first on the robot's left — the
//!   first and last gates of the snake ((4.5): `P₀ = (M₀ + M₁)/2`, `Q₀ ⟂ M₁ − M₀`);
//! * [`RouteItem::Round`]: round a beacon keeping it on the given side — the inner beacons of
//!   the snake (`P_i = M_j ± p ℑ(M_{j+1} − M_{j−1})/‖·‖`, the side alternating, digest erratum
//!   26). A beacon whose neighbours on the route are one and the same beacon is a turning
//!   point: the route loops around it (the end rule after (4.5)).
//!
//! The gates the robot must pass, in order ([`Field::gates`]), are the route's gates and,
//! between two consecutive rounds of different beacons on opposite sides, the gap between
//! them (the robot crosses the line between the two beacons there).
//!
//! ## Passing and contacts
//! A gate `(left, right)` is passed when the axle midpoint A crosses the segment between the
//! two beacons' centres moving with `left` on its left, i.e. along `ℑ(right − left)`; gates
//! are passed in order, and passing a later gate misses the ones before it. A contact is the
//! robot's footprint (a rectangle about A) overlapping a beacon's disc.

mod geometry;
mod layout;

pub use geometry::{Footprint, segment_crosses_gate};
pub use layout::{MAX_BEACONS, figure_eight_route, gates_route, snake_route, snake_route_into, snake_route_len};

use crate::math::{Real, Vec2};

/// One beacon: a disc on the field, seen by the locator when on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Beacon {
    /// Its centre (m).
    pub position: Vec2,
    /// Its radius (m).
    pub radius: Real,
    /// Whether it is switched on (the locator sees only beacons that are on).
    pub on: bool,
}

/// A side of the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// The robot's left (`+y₁`).
    Left,
    /// The robot's right.
    Right,
}

impl Side {
    /// The other side.
    pub fn other(self) -> Side {
        match self {
            Side::Left => Side::Right,
            Side::Right => Side::Left,
        }
    }

    /// `+1` for a beacon kept on the robot's right (the path passes to its left, `+ℑ`), `−1`
    /// for one on the left: the side factor of (4.5).
    pub fn offset_sign(self) -> Real {
        match self {
            Side::Right => 1.0,
            Side::Left => -1.0,
        }
    }
}

/// A gate: two beacons the robot passes between, `left` on its left and `right` on its
/// right (so it moves along `ℑ(right − left)`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Gate {
    /// Index of the beacon on the robot's left.
    pub left: usize,
    /// Index of the beacon on the robot's right.
    pub right: usize,
}

/// One item of a route.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RouteItem {
    /// Pass through this gate, across its middle.
    Gate(Gate),
    /// Round this beacon keeping it on this side of the robot.
    Round {
        /// The beacon's index.
        beacon: usize,
        /// The side of the robot it stays on.
        side: Side,
    },
}

/// Why a field was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum FieldError {
    /// Fewer than two beacons.
    #[error("a field needs at least 2 beacons, got {0}")]
    TooFewBeacons(usize),
    /// More beacons than [`MAX_BEACONS`].
    #[error("a field has at most {MAX_BEACONS} beacons, got {0}")]
    TooManyBeacons(usize),
    /// A beacon's position or radius is not a finite positive value.
    #[error("beacon {0}: position must be finite and radius > 0")]
    BadBeacon(usize),
    /// Two beacons' discs overlap.
    #[error("beacons {0} and {1} overlap (their discs intersect)")]
    Overlap(usize, usize),
    /// A route item names a beacon that does not exist, or a gate of one beacon twice.
    #[error("route item {0} names a beacon that is not on the field, or one beacon twice")]
    BadRouteItem(usize),
    /// The route implies no gate to pass.
    #[error("the route passes no gate")]
    NoGate,
    /// A gate is too narrow for the robot.
    #[error(
        "gate {index} (beacons {left} and {right}) leaves {gap:.3} m between the beacons, less than the robot's width {width:.3} m"
    )]
    NarrowGate {
        /// Index of the gate in [`Field::gates`].
        index: usize,
        /// Its left beacon.
        left: usize,
        /// Its right beacon.
        right: usize,
        /// The free gap between the two discs (m).
        gap: Real,
        /// The robot's width (m).
        width: Real,
    },
}

/// A field: its beacons, the route through them and the gates it implies, and where the robot
/// starts.
#[derive(Clone, Debug, PartialEq)]
pub struct Field {
    beacons: Vec<Beacon>,
    route: Vec<RouteItem>,
    gates: Vec<Gate>,
    start: Vec2,
    start_heading: Real,
}

impl Field {
    /// A field of `beacons` with `route`, the robot starting at `start` heading
    /// `start_heading` (rad). Refuses fewer than 2 or more than [`MAX_BEACONS`] beacons,
    /// overlapping discs, route items naming missing beacons, and a route without a gate.
    pub fn new(
        beacons: Vec<Beacon>,
        route: Vec<RouteItem>,
        start: Vec2,
        start_heading: Real,
    ) -> Result<Field, FieldError> {
        check(&beacons, &route)?;
        let mut gates = Vec::new();
        for_each_implied_gate(&route, |g| gates.push(g));
        Ok(Field { beacons, route, gates, start, start_heading })
    }

    /// Replaces the field by one of `beacons` with `route` (the checks of [`Field::new`]; on
    /// an error the field is unchanged), in place: allocation-free after
    /// [`reserve`](Field::reserve) for as many beacons and route items.
    pub fn rebuild(
        &mut self,
        beacons: &[Beacon],
        route: &[RouteItem],
        start: Vec2,
        start_heading: Real,
    ) -> Result<(), FieldError> {
        check(beacons, route)?;
        self.beacons.clear();
        self.beacons.extend_from_slice(beacons);
        self.route.clear();
        self.route.extend_from_slice(route);
        self.gates.clear();
        let gates = &mut self.gates;
        for_each_implied_gate(route, |g| gates.push(g));
        (self.start, self.start_heading) = (start, start_heading);
        Ok(())
    }

    /// Makes room for fields of up to `beacons` beacons and `route_items` route items.
    pub fn reserve(&mut self, beacons: usize, route_items: usize) {
        self.beacons.reserve(beacons.saturating_sub(self.beacons.len()));
        self.route.reserve(route_items.saturating_sub(self.route.len()));
        // Each route item implies at most one gate.
        self.gates.reserve(route_items.saturating_sub(self.gates.len()));
    }

    /// The beacons.
    pub fn beacons(&self) -> &[Beacon] {
        &self.beacons
    }

    /// The route.
    pub fn route(&self) -> &[RouteItem] {
        &self.route
    }

    /// The gates to pass, in order: the route's gates and the gaps between consecutive rounds
    /// on opposite sides.
    pub fn gates(&self) -> &[Gate] {
        &self.gates
    }

    /// Where the robot starts (m) and its heading there (rad).
    pub fn start(&self) -> (Vec2, Real) {
        (self.start, self.start_heading)
    }

    /// The middle of gate `k` (m).
    pub fn gate_middle(&self, k: usize) -> Vec2 {
        let g = self.gates[k];
        (self.beacons[g.left].position + self.beacons[g.right].position) * 0.5
    }

    /// Switches beacon `i` on or off.
    pub fn set_on(&mut self, i: usize, on: bool) {
        self.beacons[i].on = on;
    }

    /// Checks that every gate leaves at least `width` metres between its two discs.
    pub fn check_gate_widths(&self, width: Real) -> Result<(), FieldError> {
        for (index, g) in self.gates.iter().enumerate() {
            let (a, b) = (&self.beacons[g.left], &self.beacons[g.right]);
            let gap = (a.position - b.position).norm() - a.radius - b.radius;
            if gap < width {
                return Err(FieldError::NarrowGate { index, left: g.left, right: g.right, gap, width });
            }
        }
        Ok(())
    }

    /// The box holding the beacons and the start, grown by `margin` on every side (m): the
    /// field's area.
    pub fn area(&self, margin: Real) -> (Vec2, Vec2) {
        let (mut lo, mut hi) = (self.start, self.start);
        for b in &self.beacons {
            let r = Vec2::new(b.radius, b.radius);
            let (a, c) = (b.position - r, b.position + r);
            lo = Vec2::new(lo.x.min(a.x), lo.y.min(a.y));
            hi = Vec2::new(hi.x.max(c.x), hi.y.max(c.y));
        }
        let m = Vec2::new(margin, margin);
        (lo - m, hi + m)
    }

    /// The length (m) of the polyline from `from` through the middles of gates `next..` in
    /// order: how far the robot still has to go, for progress shaping.
    pub fn distance_to_go(&self, from: Vec2, next: usize) -> Real {
        if next >= self.gates.len() {
            return 0.0;
        }
        let mut d = (self.gate_middle(next) - from).norm();
        for k in next + 1..self.gates.len() {
            d += (self.gate_middle(k) - self.gate_middle(k - 1)).norm();
        }
        d
    }
}

/// The checks of [`Field::new`].
fn check(beacons: &[Beacon], route: &[RouteItem]) -> Result<(), FieldError> {
    let n = beacons.len();
    if n < 2 {
        return Err(FieldError::TooFewBeacons(n));
    }
    if n > MAX_BEACONS {
        return Err(FieldError::TooManyBeacons(n));
    }
    for (i, b) in beacons.iter().enumerate() {
        if !(b.position.x.is_finite() && b.position.y.is_finite() && b.radius.is_finite() && b.radius > 0.0) {
            return Err(FieldError::BadBeacon(i));
        }
        for (j, c) in beacons.iter().enumerate().take(i) {
            if (b.position - c.position).norm() < b.radius + c.radius {
                return Err(FieldError::Overlap(j, i));
            }
        }
    }
    for (k, item) in route.iter().enumerate() {
        let ok = match *item {
            RouteItem::Gate(g) => g.left < n && g.right < n && g.left != g.right,
            RouteItem::Round { beacon, .. } => beacon < n,
        };
        if !ok {
            return Err(FieldError::BadRouteItem(k));
        }
    }
    let mut gates = 0;
    for_each_implied_gate(route, |_| gates += 1);
    if gates == 0 {
        return Err(FieldError::NoGate);
    }
    Ok(())
}

/// Calls `f` with each gate a route makes the robot pass, in order (at most one per item).
fn for_each_implied_gate(route: &[RouteItem], mut f: impl FnMut(Gate)) {
    let mut last_round: Option<(usize, Side)> = None;
    for item in route {
        match *item {
            RouteItem::Gate(g) => {
                f(g);
                last_round = None;
            }
            RouteItem::Round { beacon, side } => {
                if let Some((b0, s0)) = last_round
                    && b0 != beacon
                    && s0 != side
                {
                    let (left, right) = if side == Side::Left { (beacon, b0) } else { (b0, beacon) };
                    f(Gate { left, right });
                }
                last_round = Some((beacon, side));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(n: usize, spacing: Real) -> Vec<Beacon> {
        (0..n).map(|i| Beacon { position: Vec2::new(spacing * i as Real, 0.0), radius: 0.05, on: true }).collect()
    }

    #[test]
    fn a_snake_passes_every_gap_of_the_row_once() {
        let f = Field::new(row(6, 1.5), snake_route(6, Side::Right, false), Vec2::new(-2.0, -1.0), 0.0).unwrap();
        assert_eq!(f.gates().len(), 5);
        // The first gate is crossed upward (+y) with beacon 0 on the left; then they alternate.
        assert_eq!(f.gates()[0], Gate { left: 0, right: 1 });
        assert_eq!(f.gates()[1], Gate { left: 2, right: 1 });
        assert_eq!(f.gates()[2], Gate { left: 2, right: 3 });
        assert_eq!(f.gates()[4], Gate { left: 4, right: 5 });
        for k in 0..5 {
            let g = f.gates()[k];
            assert_eq!(g.left.max(g.right), k + 1, "gate {k} is the gap after beacon {k}");
        }
    }

    #[test]
    fn a_return_trip_loops_around_the_end_beacon_and_passes_each_gap_back() {
        let f = Field::new(row(5, 1.5), snake_route(5, Side::Right, true), Vec2::new(-2.0, -1.0), 0.0).unwrap();
        let g = f.gates();
        assert_eq!(g.len(), 8);
        // The way back crosses each gap in the same direction as the way there (the two paths
        // cross in the middle of each gap), then the first gap again in its first direction.
        for k in 1..4 {
            assert_eq!(g[k], g[7 - k], "gate {k} and {}", 7 - k);
        }
        assert_eq!(g[7], g[0]);
    }

    #[test]
    fn a_figure_eight_crosses_between_its_two_beacons_the_same_way_each_lap() {
        let f =
            Field::new(row(2, 2.0), figure_eight_route(2), Vec2::new(1.0, -2.0), std::f64::consts::FRAC_PI_2).unwrap();
        assert!(f.gates().len() >= 4);
        assert!(f.gates().iter().all(|g| *g == Gate { left: 0, right: 1 }), "{:?}", f.gates());
    }

    /// A rebuilt field is the new one of the same beacons and route; a refused rebuild
    /// changes nothing; within the reserved room it allocates nothing (its vectors keep their
    /// buffers).
    #[test]
    fn a_rebuilt_field_equals_a_new_one_and_a_refused_rebuild_changes_nothing() {
        let mut f = Field::new(row(3, 1.0), snake_route(3, Side::Left, false), Vec2::ZERO, 0.0).unwrap();
        f.reserve(MAX_BEACONS, snake_route_len(MAX_BEACONS, true));
        let buffers = (f.beacons.as_ptr(), f.route.as_ptr(), f.gates.as_ptr());
        let (beacons, route) = (row(7, 1.2), snake_route(7, Side::Right, true));
        f.rebuild(&beacons, &route, Vec2::new(-1.0, 0.5), 0.3).unwrap();
        assert_eq!(f, Field::new(beacons, route, Vec2::new(-1.0, 0.5), 0.3).unwrap());
        assert_eq!(buffers, (f.beacons.as_ptr(), f.route.as_ptr(), f.gates.as_ptr()));
        let before = f.clone();
        assert_eq!(
            f.rebuild(&row(3, 0.08), &snake_route(3, Side::Right, false), Vec2::ZERO, 0.0),
            Err(FieldError::Overlap(0, 1))
        );
        assert_eq!(f, before);
    }

    #[test]
    fn snake_route_len_counts_the_items() {
        for n in 2..=MAX_BEACONS {
            for back in [false, true] {
                assert_eq!(
                    snake_route(n, Side::Left, back).len(),
                    snake_route_len(n, back),
                    "n = {n}, return trip {back}"
                );
            }
        }
    }

    #[test]
    fn bad_fields_are_refused() {
        let one = vec![row(1, 1.0)[0]];
        assert_eq!(Field::new(one, vec![], Vec2::ZERO, 0.0), Err(FieldError::TooFewBeacons(1)));
        assert_eq!(
            Field::new(row(3, 0.08), snake_route(3, Side::Right, false), Vec2::ZERO, 0.0),
            Err(FieldError::Overlap(0, 1))
        );
        let r = vec![RouteItem::Round { beacon: 0, side: Side::Left }];
        assert_eq!(Field::new(row(3, 1.0), r, Vec2::ZERO, 0.0), Err(FieldError::NoGate));
        let r = vec![RouteItem::Gate(Gate { left: 0, right: 7 })];
        assert_eq!(Field::new(row(3, 1.0), r, Vec2::ZERO, 0.0), Err(FieldError::BadRouteItem(0)));
        let f = Field::new(row(3, 0.4), snake_route(3, Side::Right, false), Vec2::ZERO, 0.0).unwrap();
        let e = f.check_gate_widths(0.38).unwrap_err();
        assert!(matches!(e, FieldError::NarrowGate { index: 0, .. }), "{e}");
        assert!(e.to_string().contains("0.300 m"), "{e}");
    }
}
