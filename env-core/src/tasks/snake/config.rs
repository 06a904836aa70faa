//! The Snake scenario: every key, its meaning, unit, default and range, in one place (the
//! robot's keys are the diff-drive robot's, shared with LineFollow).

use crate::config::{ConfigError, KeySection, KeySpec, RandomizedParam, Range, Reader, physical_key};
use crate::control::RulerLaw;
use crate::field::{Beacon, Field, FieldError, Footprint, Gate, MAX_BEACONS, RouteItem, Side};
use crate::field::{figure_eight_route, gates_route, snake_route_into, snake_route_len};
use crate::math::{Real, Vec2};
use crate::planning::SplineShape;
use crate::robots::DiffDriveConfig;
use crate::robots::diff_drive::keys as robot;
use crate::sensors::LocatorSpec;
use crate::tasks::common::{Episode, control_period_key, time_limit_key};
use rand::{Rng, SeedableRng};

type Result<T> = std::result::Result<T, ConfigError>;

/// Key specs of Snake's own tables.
pub mod keys {
    use super::*;

    /// Layout kind.
    pub const LAYOUT_KIND: KeySpec =
        KeySpec::choice("layout.kind", "snake", &["snake", "gates", "figure_eight", "custom"]).doc(
            "The run scheme: `snake`, a row of beacons passed on alternate sides (§4); `gates`, gates between beacons given by position; `figure_eight`, loops around beacons 0 and 1; `custom`, any route in `[[layout.route]]`.",
        );
    physical_key!(
        BEACONS,
        "layout.beacons",
        6.0,
        Range::closed(2.0, 16.0),
        "",
        "k + 1 (4.5)",
        "`snake`: number of beacons in the row (a distribution draws a count per env at reset, rounded to the nearest integer)."
    );
    physical_key!(
        SPACING,
        "layout.spacing",
        1.5,
        Range::positive(),
        "m",
        "",
        "`snake`: distance between consecutive beacons along the row (a distribution is drawn for each gap)."
    );
    physical_key!(
        LATERAL_OFFSET,
        "layout.lateral_offset",
        0.0,
        Range::any(),
        "m",
        "",
        "`snake`: offset of each beacon across the row, to its left (a distribution is drawn for each beacon)."
    );
    physical_key!(FIRST_X, "layout.first_x", 2.5, Range::any(), "m", "M0", "`snake`: x of the first beacon.");
    physical_key!(FIRST_Y, "layout.first_y", 0.0, Range::any(), "m", "M0", "`snake`: y of the first beacon.");
    physical_key!(
        DIRECTION,
        "layout.direction",
        0.0,
        Range::any(),
        "rad",
        "",
        "`snake`: direction of the row, counter-clockwise from +x."
    );
    /// Side of beacon 1.
    pub const FIRST_SIDE: KeySpec = KeySpec::choice("layout.first_side", "left", &["left", "right"])
        .doc("`snake`: the side of the robot beacon 1 stays on (then alternating); `left` is the digest's (-1)^j.");
    /// Return trip.
    pub const RETURN_TRIP: KeySpec = KeySpec::bool("layout.return_trip", false).doc(
        "`snake`: loop around the last beacon (the end rule after (4.5)) and weave back, finishing through the first gate.",
    );
    /// Explicit x positions.
    pub const XS: KeySpec = KeySpec::real_array("layout.x", &[1.5, 3.0])
        .unit("m")
        .doc("`gates`, `figure_eight`, `custom`: the beacons' x coordinates, in index order.");
    /// Explicit y positions.
    pub const YS: KeySpec = KeySpec::real_array("layout.y", &[0.5, 0.5])
        .unit("m")
        .doc("`gates`, `figure_eight`, `custom`: the beacons' y coordinates.");
    /// Explicit gates.
    pub const GATES: KeySpec = KeySpec::real_array("layout.gates", &[0.0, 1.0])
        .doc("`gates`: the gates in order, as pairs of beacon indices [left, right, left, right, ...] (the robot passes with the first on its left).");
    /// Figure-eight laps.
    pub const LAPS: KeySpec = KeySpec::int("layout.laps", 2, 1, 20).doc("`figure_eight`: number of laps.");
    /// Custom route.
    pub const ROUTE: KeySpec = KeySpec::table("layout.route").doc(
        "`custom`: the route, as an array of tables `[[layout.route]]`, each a `gate` (left, right) or a `round` (beacon, side).",
    );
    /// Route item kind.
    pub const ROUTE_KIND: KeySpec =
        KeySpec::choice("layout.route[].kind", "gate", &["gate", "round"]).doc("`gate` or `round`.");
    /// Route gate left beacon.
    pub const ROUTE_LEFT: KeySpec =
        KeySpec::int("layout.route[].left", 0, 0, 15).doc("`gate`: the beacon on the robot's left.");
    /// Route gate right beacon.
    pub const ROUTE_RIGHT: KeySpec =
        KeySpec::int("layout.route[].right", 1, 0, 15).doc("`gate`: the beacon on the robot's right.");
    /// Route rounded beacon.
    pub const ROUTE_BEACON: KeySpec =
        KeySpec::int("layout.route[].beacon", 0, 0, 15).doc("`round`: the beacon rounded.");
    /// Route side.
    pub const ROUTE_SIDE: KeySpec = KeySpec::choice("layout.route[].side", "left", &["left", "right"])
        .doc("`round`: the side of the robot the beacon stays on.");
    physical_key!(RADIUS, "layout.radius", 0.05, Range::positive(), "m", "", "Radius of every beacon's disc.");
    /// Beacons switched off.
    pub const OFF: KeySpec = KeySpec::real_array("layout.off", &[])
        .doc("Indices of beacons switched off (the locator does not see them; contacts still count).");
    /// Field margin.
    pub const MARGIN: KeySpec = KeySpec::real("layout.margin", 2.0, Range::positive()).unit("m").doc(
        "The field is the box around the beacons and the start grown by this margin; leaving it ends the episode.",
    );
    /// All `[layout]` keys.
    pub const LAYOUT: &[&KeySpec] = &[
        &LAYOUT_KIND,
        &BEACONS,
        &SPACING,
        &LATERAL_OFFSET,
        &FIRST_X,
        &FIRST_Y,
        &DIRECTION,
        &FIRST_SIDE,
        &RETURN_TRIP,
        &XS,
        &YS,
        &GATES,
        &LAPS,
        &ROUTE,
        &ROUTE_KIND,
        &ROUTE_LEFT,
        &ROUTE_RIGHT,
        &ROUTE_BEACON,
        &ROUTE_SIDE,
        &RADIUS,
        &OFF,
        &MARGIN,
    ];

    physical_key!(START_X, "start.x", 0.0, Range::any(), "m", "X_s", "Where A starts, x.");
    physical_key!(START_Y, "start.y", 0.8, Range::any(), "m", "Y_s", "Where A starts, y.");
    physical_key!(START_HEADING, "start.heading", 0.0, Range::any(), "rad", "", "The starting heading.");
    /// All `[start]` keys.
    pub const START: &[&KeySpec] = &[&START_X, &START_Y, &START_HEADING];

    /// Footprint ahead.
    pub const FRONT: KeySpec = KeySpec::real("contact.front", 0.12, Range::non_negative())
        .unit("m")
        .doc("The robot's footprint for contacts: how far it reaches ahead of A.");
    /// Footprint behind.
    pub const BACK: KeySpec = KeySpec::real("contact.back", 0.25, Range::non_negative())
        .unit("m")
        .doc("How far the footprint reaches behind A.");
    /// Footprint half width.
    pub const HALF_WIDTH: KeySpec = KeySpec::real("contact.half_width", 0.2, Range::positive())
        .unit("m")
        .doc("Half the footprint's width (the wheels at plus or minus l, with their width).");
    /// All `[contact]` keys.
    pub const CONTACT: &[&KeySpec] = &[&FRONT, &BACK, &HALF_WIDTH];

    /// Readings per turn.
    pub const READINGS: KeySpec = KeySpec::int("locator.readings_per_turn", 200, 8, 100_000)
        .doc("Readings per mirror turn (the paper's locator: 200, 1.8 degrees apart); bearings are quantized to them.");
    /// Turn rate.
    pub const TURN_RATE: KeySpec =
        KeySpec::real("locator.turn_rate", 10.0, Range::positive()).unit("1/s").doc("Mirror turns per second.");
    physical_key!(
        LOC_SCALE,
        "locator.scale",
        1.0,
        Range::positive(),
        "",
        "k_alpha (4.1)",
        "Scale factor of the bearings."
    );
    physical_key!(LOC_BIAS, "locator.bias", 0.0, Range::any(), "rad", "Delta_alpha (4.1)", "Bias of the bearings.");
    physical_key!(
        LOC_NOISE,
        "locator.noise_std",
        0.005,
        Range::non_negative(),
        "rad",
        "",
        "Standard deviation of Gaussian noise on each reading."
    );
    /// Locator range.
    pub const LOC_RANGE: KeySpec = KeySpec::real("locator.range", 15.0, Range::positive())
        .unit("m")
        .doc("Beacons farther than this are not seen.");
    /// Observation slots.
    pub const SLOTS: KeySpec = KeySpec::int("locator.slots", 8, 1, 16)
        .doc("Blips of the last mirror turn in the `sensors` observation (bearing and validity each).");
    /// All `[locator]` keys.
    pub const LOCATOR: &[&KeySpec] = &[&READINGS, &TURN_RATE, &LOC_SCALE, &LOC_BIAS, &LOC_NOISE, &LOC_RANGE, &SLOTS];

    /// Estimator.
    pub const METHOD: KeySpec = KeySpec::choice("estimation.method", "paper", &["paper", "ekf"]).doc(
        "The on-board pose estimator: `paper`, dead reckoning (4.13) corrected by the least-squares fit of the bearing residuals of all beacons over a window, (4.16)-(4.19); `ekf`, an extended Kalman filter over the bearings.",
    );
    /// Straight run.
    pub const STRAIGHT_RUN: KeySpec = KeySpec::real("estimation.straight_run", 1.5, Range::non_negative())
        .unit("m")
        .doc("Length of the start's straight run along which the beacons' coordinates are estimated (section 4.1: 1-2 m).");
    /// Map source.
    pub const MAP: KeySpec = KeySpec::choice("estimation.map", "estimate", &["estimate", "known"]).doc(
        "`estimate`: the beacons' coordinates from the bearings; `known`: the true coordinates are given to the robot (an oracle, for studies).",
    );
    /// Map refinement.
    pub const REFINE: KeySpec = KeySpec::bool("estimation.refine_map", true)
        .doc("Keep refining the beacons' coordinates with every later sighting and replan the path as they move.");
    /// Correction window.
    pub const WINDOW: KeySpec = KeySpec::real("estimation.window", 1.0, Range::positive())
        .unit("s")
        .doc("`paper`: the window of bearing residuals each correction fits.");
    /// Prior std.
    pub const PRIOR_STD: KeySpec = KeySpec::real("estimation.prior_std", 0.1, Range::positive())
        .unit("m")
        .doc("The least uncertainty the robot assumes of each beacon's nominal position, added to what the layout's distributions imply (the prior of the estimates).");
    /// Association gate.
    pub const GATE: KeySpec = KeySpec::real("estimation.gate", 3.0, Range::positive()).doc(
        "A blip is attributed to the beacon whose predicted bearing is within this many standard deviations (of the reading and of the beacon's estimate), if no other beacon's is.",
    );
    /// All `[estimation]` keys.
    pub const ESTIMATION: &[&KeySpec] = &[&METHOD, &STRAIGHT_RUN, &MAP, &REFINE, &WINDOW, &PRIOR_STD, &GATE];

    /// Spline offset.
    pub const OFFSET: KeySpec = KeySpec::real("planning.offset", 0.5, Range::positive())
        .unit("m")
        .symbol("p (4.5)")
        .doc("How far the path passes from a rounded beacon's centre.");
    /// Spline tangent.
    pub const TANGENT: KeySpec = KeySpec::real("planning.tangent", 1.5, Range::positive())
        .unit("m")
        .symbol("q (4.5)")
        .doc("Modulus of the spline's tangents at its points.");
    /// Run-out.
    pub const RUN_OUT: KeySpec =
        KeySpec::real("planning.run_out", 2.0, Range::positive()).unit("m").doc("The straight after the last gate.");
    /// Replan threshold.
    pub const REPLAN: KeySpec = KeySpec::real("planning.replan_distance", 0.02, Range::positive())
        .unit("m")
        .doc("The path is replanned when a beacon's estimate moved farther than this since the last plan.");
    /// All `[planning]` keys.
    pub const PLANNING: &[&KeySpec] = &[&OFFSET, &TANGENT, &RUN_OUT, &REPLAN];

    /// Virtual ruler distance.
    pub const RULER_DISTANCE: KeySpec = KeySpec::real("navigation.ruler_distance", 0.15, Range::positive())
        .unit("m")
        .symbol("h_B (4.6)")
        .doc("Distance of the virtual ruler's centre ahead of A.");
    /// Virtual ruler half length.
    pub const RULER_HALF_LENGTH: KeySpec = KeySpec::real("navigation.ruler_half_length", 0.08, Range::positive())
        .unit("m")
        .doc("Half-length of the virtual ruler: the path is lost beyond it (LineFollow's ruler, so that a LineFollow policy reads the same signal).");
    /// Base voltage.
    pub const BASE_VOLTAGE: KeySpec = KeySpec::real("navigation.base_voltage", 10.0, Range::any())
        .unit("V")
        .symbol("U0 (4.9)")
        .doc("Baseline: common voltage of both motors.");
    /// Gain.
    pub const GAIN: KeySpec = KeySpec::real("navigation.gain", 150.0, Range::non_negative())
        .unit("V/m")
        .symbol("k1 (4.9)")
        .doc("Baseline: steering gain on the virtual ruler's signal.");
    /// Damping.
    pub const DAMPING: KeySpec = KeySpec::real("navigation.damping", 1.0, Range::non_negative())
        .unit("V s/rad")
        .symbol("k2 (4.9)")
        .doc("Baseline: damping gain on the yaw rate from the encoders.");
    /// All `[navigation]` keys.
    pub const NAVIGATION: &[&KeySpec] = &[&RULER_DISTANCE, &RULER_HALF_LENGTH, &BASE_VOLTAGE, &GAIN, &DAMPING];

    /// Control period.
    pub const CONTROL_PERIOD: KeySpec = control_period_key(0.01);
    /// Time limit.
    pub const TIME_LIMIT: KeySpec = time_limit_key(40.0);
    /// All `[task]` keys.
    pub const TASK: &[&KeySpec] =
        &[&CONTROL_PERIOD, &TIME_LIMIT, &robot::SUBSTEPS, &robot::INTEGRATOR, &robot::REFERENCE_STEP];

    /// Observation mode.
    pub const OBS_MODE: KeySpec =
        KeySpec::choice("observation.mode", "sensors", &["sensors", "navigation", "privileged", "full"]).doc(
            "`sensors`: the locator's blips and the encoders; `navigation`: the on-board virtual ruler and the encoders (LineFollow's layout); `privileged`: the true pose, the next gate and the path errors; `full`: all three.",
        );
    /// Include currents.
    pub const OBS_CURRENTS: KeySpec = KeySpec::bool("observation.include_currents", false)
        .doc("Append the measured motor currents (right, left) to the `sensors` and `navigation` entries.");
    /// Include the previous action.
    pub const OBS_PREV_ACTION: KeySpec = KeySpec::bool("observation.include_previous_action", false)
        .doc("Append the previous action (zeros after a reset).");
    /// Current sensor range.
    pub const OBS_CURRENT_RANGE: KeySpec = KeySpec::real("observation.current_range", 30.0, Range::positive())
        .unit("A")
        .doc("Range of the current sensors: measured currents are clipped to plus or minus this.");
    /// All `[observation]` keys.
    pub const OBSERVATION: &[&KeySpec] = &[&OBS_MODE, &OBS_CURRENTS, &OBS_PREV_ACTION, &OBS_CURRENT_RANGE];

    /// Progress weight.
    pub const REWARD_PROGRESS: KeySpec = KeySpec::real("reward.progress", 1.0, Range::non_negative()).unit("1/m").doc(
        "Reward per metre by which the distance still to go (through the middles of the gates not yet passed) shrinks.",
    );
    /// Gate bonus.
    pub const REWARD_GATE: KeySpec =
        KeySpec::real("reward.gate", 1.0, Range::non_negative()).doc("Reward for each gate passed.");
    /// Finish bonus.
    pub const REWARD_FINISH: KeySpec =
        KeySpec::real("reward.finish", 5.0, Range::non_negative()).doc("Reward for passing the last gate.");
    /// Penalty weight.
    pub const REWARD_PENALTY: KeySpec = KeySpec::real("reward.penalty", 0.5, Range::non_negative())
        .unit("1/s")
        .doc("Cost per second of penalty time (contacts, missed gates).");
    /// Time weight.
    pub const REWARD_TIME: KeySpec =
        KeySpec::real("reward.time", 0.1, Range::non_negative()).unit("1/s").doc("Cost per second of the run.");
    /// Energy weight.
    pub const REWARD_ENERGY: KeySpec = KeySpec::real("reward.energy", 0.001, Range::non_negative())
        .unit("1/J")
        .doc("Cost per joule drawn from the battery.");
    /// All `[reward]` keys.
    pub const REWARD: &[&KeySpec] =
        &[&REWARD_PROGRESS, &REWARD_GATE, &REWARD_FINISH, &REWARD_PENALTY, &REWARD_TIME, &REWARD_ENERGY];

    /// Contact penalty.
    pub const CONTACT_PENALTY: KeySpec = KeySpec::real("rules.contact_penalty", 5.0, Range::non_negative())
        .unit("s")
        .doc("Penalty time for each contact with a beacon (the competition's rule of section 4).");
    /// Missed gate penalty.
    pub const MISSED_PENALTY: KeySpec = KeySpec::real("rules.missed_gate_penalty", 10.0, Range::non_negative())
        .unit("s")
        .doc("Penalty time for each gate not passed (skipped) before the finish.");
    /// All `[rules]` keys.
    pub const RULES: &[&KeySpec] = &[&CONTACT_PENALTY, &MISSED_PENALTY];

    /// The documentation sections.
    pub const SECTIONS: [KeySection; 13] = [
        robot::SECTIONS[0],
        robot::SECTIONS[1],
        KeySection {
            title: "`[layout]`",
            what: "The beacon field and the route through it (section 4).",
            keys: LAYOUT,
        },
        KeySection { title: "`[start]`", what: "Where the robot starts.", keys: START },
        KeySection { title: "`[contact]`", what: "The robot's footprint for beacon contacts.", keys: CONTACT },
        KeySection { title: "`[locator]`", what: "The rotating-mirror beacon locator (4.1).", keys: LOCATOR },
        KeySection { title: "`[estimation]`", what: "The on-board estimation of section 4.2.", keys: ESTIMATION },
        KeySection { title: "`[planning]`", what: "The Hermite spline (4.3)-(4.5).", keys: PLANNING },
        KeySection {
            title: "`[navigation]`",
            what: "The virtual ruler (4.6)-(4.7) and the baseline ruler law (4.8)-(4.9), corrected.",
            keys: NAVIGATION,
        },
        KeySection { title: "`[task]`", what: "Episode timing and integration.", keys: TASK },
        KeySection { title: "`[observation]`", what: "What the agent observes.", keys: OBSERVATION },
        KeySection { title: "`[reward]`", what: "Reward weights.", keys: REWARD },
        KeySection { title: "`[rules]`", what: "The competition's penalty times.", keys: RULES },
    ];
}

use keys::*;

/// Where the beacons are.
#[derive(Clone, Debug)]
pub enum LayoutConfig {
    /// A row of beacons, each value possibly drawn per env.
    Snake {
        /// Number of beacons.
        beacons: RandomizedParam,
        /// Gap lengths (drawn per gap).
        spacing: RandomizedParam,
        /// Offsets across the row (drawn per beacon).
        lateral_offset: RandomizedParam,
        /// The first beacon, x and y.
        first: [RandomizedParam; 2],
        /// The row's direction.
        direction: RandomizedParam,
        /// Side of beacon 1.
        first_side: Side,
        /// Weave back after looping around the last beacon.
        return_trip: bool,
    },
    /// Beacons at given positions and a route through them.
    Positions {
        /// Beacon positions.
        positions: Vec<Vec2>,
        /// The route.
        route: Vec<RouteItem>,
    },
}

/// The locator, with its randomizable imperfections.
#[derive(Clone, Debug)]
pub struct LocatorConfig {
    /// Readings per turn.
    pub readings_per_turn: u32,
    /// Turns per second.
    pub turn_rate: Real,
    /// `k_α`.
    pub scale: RandomizedParam,
    /// `Δ_α` (rad).
    pub bias: RandomizedParam,
    /// Noise (rad).
    pub noise_std: RandomizedParam,
    /// Range (m).
    pub range: Real,
    /// Observation slots.
    pub slots: usize,
}

impl LocatorConfig {
    /// Draws the locator's spec.
    pub fn sample(&self, rng: &mut impl Rng) -> LocatorSpec {
        LocatorSpec {
            readings_per_turn: self.readings_per_turn,
            turn_rate: self.turn_rate,
            scale: self.scale.sample(rng),
            bias: self.bias.sample(rng),
            noise_std: self.noise_std.sample(rng),
            range: self.range,
        }
    }

    /// The spec with every randomized value at its representative value: what the on-board
    /// computer assumes.
    pub fn nominal(&self) -> LocatorSpec {
        LocatorSpec {
            readings_per_turn: self.readings_per_turn,
            turn_rate: self.turn_rate,
            scale: self.scale.mean_or_value(),
            bias: self.bias.mean_or_value(),
            noise_std: self.noise_std.mean_or_value(),
            range: self.range,
        }
    }
}

/// Which pose estimator the on-board computer runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Method {
    /// Dead reckoning with the windowed least-squares correction (4.16)–(4.19).
    Paper,
    /// An EKF over bearings.
    Ekf,
}

/// The on-board estimation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimationConfig {
    /// The estimator.
    pub method: Method,
    /// Straight run (m).
    pub straight_run: Real,
    /// The robot knows the true beacon positions.
    pub known_map: bool,
    /// Refine the map and replan.
    pub refine_map: bool,
    /// Correction window (s).
    pub window: Real,
    /// Prior std (m).
    pub prior_std: Real,
    /// Association gate (rad).
    pub gate: Real,
}

/// Which entries the observation holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SnakeObservation {
    /// Locator and encoders.
    Sensors,
    /// Virtual ruler and encoders.
    Navigation,
    /// Ground truth.
    Privileged,
    /// All three.
    Full,
}

/// Reward weights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SnakeReward {
    /// Per metre of distance to go removed.
    pub progress: Real,
    /// Per gate passed.
    pub gate: Real,
    /// At the finish.
    pub finish: Real,
    /// Per second of penalty.
    pub penalty: Real,
    /// Per second of run.
    pub time: Real,
    /// Per joule.
    pub energy: Real,
}

/// The whole Snake scenario.
#[derive(Clone, Debug)]
pub struct SnakeConfig {
    /// The robot (shared with LineFollow's keys).
    pub robot: DiffDriveConfig,
    /// Where the beacons are.
    pub layout: LayoutConfig,
    /// Beacon radius (m).
    pub beacon_radius: RandomizedParam,
    /// Beacons switched off.
    pub off: Vec<usize>,
    /// Field margin (m).
    pub margin: Real,
    /// Start pose: x, y, heading.
    pub start: [RandomizedParam; 3],
    /// The footprint.
    pub footprint: Footprint,
    /// The locator.
    pub locator: LocatorConfig,
    /// The on-board estimation.
    pub estimation: EstimationConfig,
    /// The spline.
    pub spline: SplineShape,
    /// Run-out (m).
    pub run_out: Real,
    /// Replan threshold (m).
    pub replan_distance: Real,
    /// Virtual ruler `h_B` (m).
    pub ruler_distance: Real,
    /// Virtual ruler half-length (m).
    pub ruler_half_length: Real,
    /// The baseline ruler law.
    pub law: RulerLaw,
    /// Timing.
    pub episode: Episode,
    /// Observation mode.
    pub observation: SnakeObservation,
    /// Append currents.
    pub include_currents: bool,
    /// Append the previous action.
    pub include_previous_action: bool,
    /// Current sensor range (A).
    pub current_range: Real,
    /// Reward weights.
    pub reward: SnakeReward,
    /// Penalty per contact (s).
    pub contact_penalty: Real,
    /// Penalty per missed gate (s).
    pub missed_gate_penalty: Real,
}

/// A drawn layout: its field and the positions the robot believes (the nominal layout).
#[derive(Clone, Debug)]
pub struct DrawnLayout {
    /// The field as it is.
    pub field: Field,
    /// The beacons' nominal positions, what the on-board computer starts from.
    pub nominal: Vec<Vec2>,
    /// How far each drawn beacon may be from its nominal position: the covariance
    /// `[cxx, cxy, cyy]` (m²) the layout's distributions imply.
    pub nominal_cov: Vec<[Real; 3]>,
    /// The working memory of redraws.
    beacons: Vec<Beacon>,
    route: Vec<RouteItem>,
}

impl SnakeConfig {
    /// The most beacons any env of this scenario can have.
    pub fn max_beacons(&self) -> usize {
        match &self.layout {
            LayoutConfig::Snake { beacons, .. } => beacons.spec.range().map_or(MAX_BEACONS, |r| {
                let (_, hi) = beacons.dist.bounds(&r);
                (hi.round() as usize).min(MAX_BEACONS)
            }),
            LayoutConfig::Positions { positions, .. } => positions.len(),
        }
    }

    /// Whether every env has the same layout (nothing of it is drawn).
    pub fn layout_is_fixed(&self) -> bool {
        self.beacon_radius.is_fixed()
            && match &self.layout {
                LayoutConfig::Snake { beacons, spacing, lateral_offset, first, direction, .. } => {
                    beacons.is_fixed()
                        && spacing.is_fixed()
                        && lateral_offset.is_fixed()
                        && first.iter().all(|p| p.is_fixed())
                        && direction.is_fixed()
                }
                LayoutConfig::Positions { .. } => true,
            }
    }

    /// The most route items any env of this scenario can have.
    pub fn max_route_items(&self) -> usize {
        match &self.layout {
            LayoutConfig::Snake { return_trip, .. } => snake_route_len(self.max_beacons(), *return_trip),
            LayoutConfig::Positions { route, .. } => route.len(),
        }
    }

    /// Draws a layout (with `nominal_only`, the nominal one, drawing nothing), with room for
    /// any later draw of this scenario by [`draw_layout_into`](SnakeConfig::draw_layout_into).
    pub fn draw_layout(&self, rng: &mut impl Rng, nominal_only: bool) -> std::result::Result<DrawnLayout, FieldError> {
        let (n, items) = (self.max_beacons(), self.max_route_items());
        let mut beacons = Vec::with_capacity(n);
        let mut route = Vec::with_capacity(items);
        let mut nominal = Vec::with_capacity(n);
        let mut nominal_cov = Vec::with_capacity(n);
        let start = self.draw_parts(rng, nominal_only, &mut beacons, &mut route, &mut nominal, &mut nominal_cov);
        let mut field = Field::new(beacons.clone(), route.clone(), start.0, start.1)?;
        field.reserve(n, items);
        Ok(DrawnLayout { field, nominal, nominal_cov, beacons, route })
    }

    /// Draws a layout into `out` (made by [`draw_layout`](SnakeConfig::draw_layout) for this
    /// scenario) as `draw_layout` would draw it from the same rng state, allocation-free. On an
    /// error (a drawn field that is no field, e.g. overlapping beacons) `out.field` is
    /// unchanged, its nominal positions are not.
    pub fn draw_layout_into(
        &self,
        rng: &mut impl Rng,
        nominal_only: bool,
        out: &mut DrawnLayout,
    ) -> std::result::Result<(), FieldError> {
        let DrawnLayout { field, nominal, nominal_cov, beacons, route } = out;
        let start = self.draw_parts(rng, nominal_only, beacons, route, nominal, nominal_cov);
        field.rebuild(beacons, route, start.0, start.1)
    }

    /// The draw of [`draw_layout`](SnakeConfig::draw_layout): the beacons, the route, the
    /// nominal positions and their covariances into the vectors (cleared first); returns the
    /// start pose.
    fn draw_parts(
        &self,
        rng: &mut impl Rng,
        nominal_only: bool,
        beacons: &mut Vec<Beacon>,
        route: &mut Vec<RouteItem>,
        nominal: &mut Vec<Vec2>,
        nominal_cov: &mut Vec<[Real; 3]>,
    ) -> (Vec2, Real) {
        let value = |p: &RandomizedParam, rng: &mut dyn rand::RngCore| {
            if nominal_only { p.mean_or_value() } else { p.sample(rng) }
        };
        beacons.clear();
        nominal.clear();
        nominal_cov.clear();
        let mut positions = [Vec2::ZERO; MAX_BEACONS];
        let n = match &self.layout {
            LayoutConfig::Snake {
                beacons: count,
                spacing,
                lateral_offset,
                first,
                direction,
                first_side,
                return_trip,
            } => {
                let n = (value(count, rng).round() as usize).clamp(2, MAX_BEACONS);
                let dir = value(direction, rng);
                let origin = Vec2::new(value(&first[0], rng), value(&first[1], rng));
                let (along, across) = (Vec2::from_angle(dir), Vec2::from_angle(dir).perp());
                let mut s = 0.0;
                let nominal_dir =
                    (Vec2::from_angle(direction.mean_or_value()), Vec2::from_angle(direction.mean_or_value()).perp());
                let nominal_origin = Vec2::new(first[0].mean_or_value(), first[1].mean_or_value());
                for (j, position) in positions.iter_mut().enumerate().take(n) {
                    if j > 0 {
                        s += value(spacing, rng);
                    }
                    let off = value(lateral_offset, rng);
                    *position = origin + along * s + across * off;
                    let sn = j as Real * spacing.mean_or_value();
                    nominal.push(nominal_origin + nominal_dir.0 * sn + nominal_dir.1 * lateral_offset.mean_or_value());
                }
                // Beacon j lies `j` gaps along the row and off it by its own offset: the
                // variances along and across, plus the first beacon's and, for the row's
                // direction, its angle times the distance along.
                let (sa, so, sd) = (spacing.std(), lateral_offset.std(), direction.std());
                let (sx, sy) = (first[0].std(), first[1].std());
                nominal_cov.extend((0..n).map(|j| {
                    let dist = j as Real * spacing.mean_or_value();
                    let along = j as Real * sa * sa;
                    let across = so * so + (sd * dist).powi(2);
                    let (u, v) = nominal_dir;
                    [
                        along * u.x * u.x + across * v.x * v.x + sx * sx,
                        along * u.x * u.y + across * v.x * v.y,
                        along * u.y * u.y + across * v.y * v.y + sy * sy,
                    ]
                }));
                snake_route_into(n, *first_side, *return_trip, route);
                n
            }
            LayoutConfig::Positions { positions: fixed, route: fixed_route } => {
                let n = fixed.len().min(MAX_BEACONS);
                positions[..n].copy_from_slice(&fixed[..n]);
                nominal.extend_from_slice(&fixed[..n]);
                nominal_cov.extend(std::iter::repeat_n([0.0; 3], n));
                route.clear();
                route.extend_from_slice(fixed_route);
                n
            }
        };
        let radius = value(&self.beacon_radius, rng);
        beacons.extend(positions[..n].iter().enumerate().map(|(i, &position)| Beacon {
            position,
            radius,
            on: !self.off.contains(&i),
        }));
        (Vec2::new(self.start[0].mean_or_value(), self.start[1].mean_or_value()), self.start[2].mean_or_value())
    }
}

fn side(name: &str) -> Side {
    if name == "right" { Side::Right } else { Side::Left }
}

impl crate::registry::TaskConfig for SnakeConfig {
    fn from_table(table: &toml::Table) -> Result<Self> {
        let r = Reader::new(table);
        let p = |s: &'static KeySpec| -> Result<RandomizedParam> { Ok(RandomizedParam { spec: s, dist: r.param(s)? }) };
        let robot = DiffDriveConfig::read(&r)?;
        let kind = r.choice(&LAYOUT_KIND)?;
        let snake_keys: [&'static KeySpec; 8] =
            [&BEACONS, &SPACING, &LATERAL_OFFSET, &FIRST_X, &FIRST_Y, &DIRECTION, &FIRST_SIDE, &RETURN_TRIP];
        let used: &[&'static KeySpec] = match kind {
            "snake" => &snake_keys,
            "gates" => &[&XS, &YS, &GATES],
            "figure_eight" => &[&XS, &YS, &LAPS],
            _ => &[&XS, &YS, &ROUTE],
        };
        let others: [&'static KeySpec; 5] = [&XS, &YS, &GATES, &LAPS, &ROUTE];
        for spec in snake_keys.into_iter().chain(others) {
            if r.is_set(spec) && !used.iter().any(|u| u.path == spec.path) {
                return Err(ConfigError::InvalidValue {
                    path: spec.path.into(),
                    value: "(set)".into(),
                    expected: format!("no such key for layout.kind = \"{kind}\""),
                });
            }
        }
        let layout = if kind == "snake" {
            LayoutConfig::Snake {
                beacons: p(&BEACONS)?,
                spacing: p(&SPACING)?,
                lateral_offset: p(&LATERAL_OFFSET)?,
                first: [p(&FIRST_X)?, p(&FIRST_Y)?],
                direction: p(&DIRECTION)?,
                first_side: side(r.choice(&FIRST_SIDE)?),
                return_trip: r.bool(&RETURN_TRIP)?,
            }
        } else {
            let (xs, ys) = (r.real_array(&XS)?, r.real_array(&YS)?);
            if xs.len() != ys.len() {
                return Err(r.invalid(
                    &YS,
                    format!("{} values", ys.len()),
                    format!("as many as layout.x ({})", xs.len()),
                ));
            }
            if xs.len() > MAX_BEACONS {
                return Err(r.invalid(&XS, format!("{} beacons", xs.len()), format!("at most {MAX_BEACONS} beacons")));
            }
            let positions: Vec<Vec2> = xs.iter().zip(&ys).map(|(x, y)| Vec2::new(*x, *y)).collect();
            let index = |v: Real, spec: &'static KeySpec| -> Result<usize> {
                if v.fract() == 0.0 && v >= 0.0 && (v as usize) < positions.len() {
                    Ok(v as usize)
                } else {
                    Err(r.invalid(spec, v, format!("a beacon index in 0..{}", positions.len())))
                }
            };
            let route = match kind {
                "gates" => {
                    let g = r.real_array(&GATES)?;
                    if g.len() % 2 != 0 || g.is_empty() {
                        return Err(r.invalid(&GATES, format!("{} values", g.len()), "pairs of beacon indices"));
                    }
                    let gates: Vec<Gate> = g
                        .chunks(2)
                        .map(|c| Ok(Gate { left: index(c[0], &GATES)?, right: index(c[1], &GATES)? }))
                        .collect::<Result<_>>()?;
                    gates_route(&gates)
                }
                "figure_eight" => figure_eight_route(r.int(&LAPS)? as usize),
                _ => {
                    let mut route = Vec::new();
                    for t in r.tables(&ROUTE)? {
                        route.push(if t.choice(&ROUTE_KIND)? == "gate" {
                            RouteItem::Gate(Gate {
                                left: index(t.int(&ROUTE_LEFT)? as Real, &ROUTE_LEFT)?,
                                right: index(t.int(&ROUTE_RIGHT)? as Real, &ROUTE_RIGHT)?,
                            })
                        } else {
                            RouteItem::Round {
                                beacon: index(t.int(&ROUTE_BEACON)? as Real, &ROUTE_BEACON)?,
                                side: side(t.choice(&ROUTE_SIDE)?),
                            }
                        });
                        t.finish()?;
                    }
                    route
                }
            };
            LayoutConfig::Positions { positions, route }
        };
        let off =
            r.real_array(&OFF)?
                .into_iter()
                .map(|v| {
                    if v.fract() == 0.0 && v >= 0.0 {
                        Ok(v as usize)
                    } else {
                        Err(r.invalid(&OFF, v, "beacon indices"))
                    }
                })
                .collect::<Result<Vec<usize>>>()?;
        let method = if r.choice(&METHOD)? == "ekf" { Method::Ekf } else { Method::Paper };
        let cfg = SnakeConfig {
            robot,
            layout,
            beacon_radius: p(&RADIUS)?,
            off,
            margin: r.real(&MARGIN)?,
            start: [p(&START_X)?, p(&START_Y)?, p(&START_HEADING)?],
            footprint: Footprint { front: r.real(&FRONT)?, back: r.real(&BACK)?, half_width: r.real(&HALF_WIDTH)? },
            locator: LocatorConfig {
                readings_per_turn: r.int(&READINGS)? as u32,
                turn_rate: r.real(&TURN_RATE)?,
                scale: p(&LOC_SCALE)?,
                bias: p(&LOC_BIAS)?,
                noise_std: p(&LOC_NOISE)?,
                range: r.real(&LOC_RANGE)?,
                slots: r.int(&SLOTS)? as usize,
            },
            estimation: EstimationConfig {
                method,
                straight_run: r.real(&STRAIGHT_RUN)?,
                known_map: r.choice(&MAP)? == "known",
                refine_map: r.bool(&REFINE)?,
                window: r.real(&WINDOW)?,
                prior_std: r.real(&PRIOR_STD)?,
                gate: r.real(&GATE)?,
            },
            spline: SplineShape { offset: r.real(&OFFSET)?, tangent: r.real(&TANGENT)? },
            run_out: r.real(&RUN_OUT)?,
            replan_distance: r.real(&REPLAN)?,
            ruler_distance: r.real(&RULER_DISTANCE)?,
            ruler_half_length: r.real(&RULER_HALF_LENGTH)?,
            law: RulerLaw { base_voltage: r.real(&BASE_VOLTAGE)?, gain: r.real(&GAIN)?, damping: r.real(&DAMPING)? },
            episode: Episode::read(&r, &CONTROL_PERIOD, &TIME_LIMIT)?,
            observation: match r.choice(&OBS_MODE)? {
                "navigation" => SnakeObservation::Navigation,
                "privileged" => SnakeObservation::Privileged,
                "full" => SnakeObservation::Full,
                _ => SnakeObservation::Sensors,
            },
            include_currents: r.bool(&OBS_CURRENTS)?,
            include_previous_action: r.bool(&OBS_PREV_ACTION)?,
            current_range: r.real(&OBS_CURRENT_RANGE)?,
            reward: SnakeReward {
                progress: r.real(&REWARD_PROGRESS)?,
                gate: r.real(&REWARD_GATE)?,
                finish: r.real(&REWARD_FINISH)?,
                penalty: r.real(&REWARD_PENALTY)?,
                time: r.real(&REWARD_TIME)?,
                energy: r.real(&REWARD_ENERGY)?,
            },
            contact_penalty: r.real(&CONTACT_PENALTY)?,
            missed_gate_penalty: r.real(&MISSED_PENALTY)?,
        };
        r.finish()?;
        cfg.check_layout()?;
        Ok(cfg)
    }

    fn sections() -> &'static [KeySection] {
        &SECTIONS
    }
}

impl SnakeConfig {
    /// Refuses layouts that are no field, or whose gates are too narrow for the robot, in the
    /// worst case of their distributions; and a nominal path the spline cannot draw.
    fn check_layout(&self) -> Result<()> {
        let bad = |path: &str, value: String, expected: String| ConfigError::InvalidValue {
            path: path.into(),
            value,
            expected,
        };
        let width = self.footprint.width();
        let radius_max = self.beacon_radius.dist.bounds(&self.beacon_radius.range()).1;
        if let LayoutConfig::Snake { beacons, spacing, .. } = &self.layout {
            let (lo, _) = beacons.dist.bounds(&beacons.range());
            if lo.round() < 2.0 {
                return Err(bad(BEACONS.path, format!("{lo}"), "at least 2 beacons".into()));
            }
            let (gap_min, _) = spacing.dist.bounds(&spacing.range());
            if gap_min - 2.0 * radius_max < width {
                return Err(bad(
                    SPACING.path,
                    format!("{gap_min}"),
                    format!(
                        "gaps of at least the robot's width {width} m plus the beacons' diameter {} m (a gate narrower than the robot)",
                        2.0 * radius_max
                    ),
                ));
            }
        }
        if let Some(&i) = self.off.iter().find(|&&i| i >= self.max_beacons()) {
            return Err(bad(OFF.path, format!("{i}"), format!("beacon indices below {}", self.max_beacons())));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let drawn = self.draw_layout(&mut rng, true).map_err(|e| {
            let path = match (&self.layout, &e) {
                (LayoutConfig::Snake { .. }, FieldError::Overlap(..)) => SPACING.path,
                (LayoutConfig::Snake { .. }, _) => BEACONS.path,
                (_, FieldError::BadRouteItem(_) | FieldError::NoGate) => match self.layout_kind_key() {
                    Some(k) => k,
                    None => XS.path,
                },
                _ => XS.path,
            };
            bad(path, "(the layout)".into(), format!("a valid field: {e}"))
        })?;
        drawn.field.check_gate_widths(width).map_err(|e| {
            let path = if matches!(self.layout, LayoutConfig::Snake { .. }) { SPACING.path } else { XS.path };
            bad(path, "(the layout)".into(), format!("gates the robot fits through: {e}"))
        })?;
        Ok(())
    }

    fn layout_kind_key(&self) -> Option<&'static str> {
        match &self.layout {
            LayoutConfig::Positions { route, .. } if route.iter().all(|r| matches!(r, RouteItem::Gate(_))) => {
                Some(GATES.path)
            }
            LayoutConfig::Positions { .. } => Some(ROUTE.path),
            LayoutConfig::Snake { .. } => None,
        }
    }
}

impl Default for SnakeConfig {
    /// Every key at its default (`configs/snake.toml`).
    fn default() -> Self {
        <SnakeConfig as crate::registry::TaskConfig>::from_table(&toml::Table::new()).expect("the defaults are valid")
    }
}
