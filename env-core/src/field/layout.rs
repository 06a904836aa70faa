//! The routes of the competition's run schemes (§4 and §4.3): the snake, plain gates, the
//! figure-eight; any other route can be written item by item.

use super::{Gate, RouteItem, Side};

/// Most beacons on one field.
pub const MAX_BEACONS: usize = 16;

/// The snake of §4 over beacons `0..n` in a row (in order): through the gap between beacons 0
/// and 1, round beacons `1..n−1` on alternate sides, beacon 1 on `first_side` (the digest's
/// `(−1)^j` puts it on the left), through the gap between the last two. With
/// `return_trip`, the route loops around the last beacon (the end rule after (4.5)) and
/// weaves back, ending through the first gap in its first direction.
pub fn snake_route(n: usize, first_side: Side, return_trip: bool) -> Vec<RouteItem> {
    let mut route = Vec::with_capacity(snake_route_len(n, return_trip));
    snake_route_into(n, first_side, return_trip, &mut route);
    route
}

/// The number of items of [`snake_route`]`(n, _, return_trip)`.
pub fn snake_route_len(n: usize, return_trip: bool) -> usize {
    match (n < 3, return_trip) {
        (true, _) => 1,
        (false, false) => n,
        (false, true) => 2 * n - 1,
    }
}

/// [`snake_route`] into `route` (cleared first; allocation-free within its capacity).
pub fn snake_route_into(n: usize, first_side: Side, return_trip: bool, route: &mut Vec<RouteItem>) {
    let first_gate = match first_side {
        Side::Right => Gate { left: 0, right: 1 },
        Side::Left => Gate { left: 1, right: 0 },
    };
    route.clear();
    route.push(RouteItem::Gate(first_gate));
    if n < 3 {
        return;
    }
    let side = |j: usize| if j % 2 == 1 { first_side } else { first_side.other() };
    let round = |j: usize| RouteItem::Round { beacon: j, side: side(j) };
    if !return_trip {
        route.extend((1..n - 1).map(round));
        // The gap after the last rounded beacon, crossed as a round of beacon n−1 would imply.
        let (last, end) = (n - 2, n - 1);
        route.push(RouteItem::Gate(if side(last) == Side::Right {
            Gate { left: end, right: last }
        } else {
            Gate { left: last, right: end }
        }));
    } else {
        route.extend((1..n).map(round));
        route.extend((1..n - 1).rev().map(round));
        route.push(RouteItem::Gate(first_gate));
    }
}

/// Through `gates` in order, across their middles.
pub fn gates_route(gates: &[Gate]) -> Vec<RouteItem> {
    gates.iter().map(|&g| RouteItem::Gate(g)).collect()
}

/// `laps` figure-eights around beacons 0 and 1: through the gap between them (beacon 0 on the
/// left), clockwise around beacon 1, back through the gap, counter-clockwise around beacon 0,
/// and so on, ending through the gap: `2 laps + 1` passages of the same gate.
pub fn figure_eight_route(laps: usize) -> Vec<RouteItem> {
    let gate = RouteItem::Gate(Gate { left: 0, right: 1 });
    let mut route = vec![gate];
    for _ in 0..laps.max(1) {
        route.push(RouteItem::Round { beacon: 1, side: Side::Right });
        route.push(RouteItem::Round { beacon: 0, side: Side::Left });
    }
    route.push(gate);
    route
}
