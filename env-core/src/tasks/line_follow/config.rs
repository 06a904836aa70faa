//! The LineFollow scenario: every key, its meaning, unit, default and range, in one place.
//!
//! The key specs below are the single source of truth for the defaults, the validation and the
//! documentation (`configs/README.md` is generated from them and checked by a test).

use crate::config::{ConfigError, KeySection, KeySpec, RandomizedParam, Range, Reader, physical_key};
use crate::control::RulerLaw;
use crate::courses::{Course, RandomCourseSpec, TurtleStep};
use crate::math::{Real, Vec2};
use crate::models::{DriveParams, DriveStepper};
use crate::robots::DiffDriveConfig;
use crate::robots::diff_drive::keys as robot;
use crate::sensors::RulerSpec;
use crate::tasks::common::{Episode, control_period_key, time_limit_key};
use rand::Rng;

type Result<T> = std::result::Result<T, ConfigError>;

/// Most rulers a LineFollow robot may carry.
pub const MAX_RULERS: usize = 4;

/// Key specs of LineFollow's own tables (the robot's are in
/// [`robots::diff_drive::keys`](crate::robots::diff_drive::keys)).
pub mod keys {
    use super::*;

    /// The array of ruler tables.
    pub const RULER: KeySpec = KeySpec::table("ruler").doc(
        "Optical rulers (section 2.4), as an array of tables `[[ruler]]`; at most 4. Observations list them in order. Default: one ruler with the defaults below.",
    );
    physical_key!(
        RULER_DISTANCE,
        "ruler[].distance",
        0.15,
        Range::any(),
        "m",
        "h (2.52)",
        "Distance of the ruler's centre ahead of the axle midpoint A along the robot's axis."
    );
    /// Half-length of a ruler.
    pub const RULER_HALF_LENGTH: KeySpec = KeySpec::real("ruler[].half_length", 0.08, Range::positive())
        .unit("m")
        .doc("Half-length of the ruler: the line is lost when it crosses the ruler's axis farther from the centre.");
    /// Photocell count of a ruler.
    pub const RULER_CELLS: KeySpec = KeySpec::int("ruler[].cells", 128, 0, 1_000_000).doc(
        "Number of photocells: the signal is quantized to the centre of the cell the line falls in; 0 for an ideal continuous sensor.",
    );
    physical_key!(
        RULER_NOISE,
        "ruler[].noise_std",
        0.0,
        Range::non_negative(),
        "m",
        "",
        "Standard deviation of Gaussian noise added to each reading."
    );
    physical_key!(RULER_SCALE, "ruler[].scale", 1.0, Range::any(), "", "", "Scale factor of the reading.");
    physical_key!(RULER_BIAS, "ruler[].bias", 0.0, Range::any(), "m", "", "Bias of the reading.");
    /// All `[[ruler]]` keys.
    pub const RULERS: &[&KeySpec] =
        &[&RULER, &RULER_DISTANCE, &RULER_HALF_LENGTH, &RULER_CELLS, &RULER_NOISE, &RULER_SCALE, &RULER_BIAS];

    /// Course kind.
    pub const COURSE_KIND: KeySpec = KeySpec::choice(
        "course.kind",
        "oval",
        &["oval", "straight", "circle", "quarter_circles", "random", "turtle"],
    )
    .doc("The painted line: a shipped shape, a random curvature-bounded course drawn per env at reset, or `turtle` pieces from `course.steps`.");
    /// Straight course length.
    pub const COURSE_LENGTH: KeySpec = KeySpec::real("course.length", 20.0, Range::positive())
        .unit("m")
        .doc("Length of the `straight` course (along +x from the origin) and of the `random` course.");
    /// Radius of the circle-based courses.
    pub const COURSE_RADIUS: KeySpec = KeySpec::real("course.radius", 1.0, Range::positive())
        .unit("m")
        .symbol("R (3.4)")
        .doc("Radius of the `circle`, of both `quarter_circles` (3.4) and of the `oval`'s turns.");
    /// Oval straight length.
    pub const COURSE_STRAIGHT: KeySpec = KeySpec::real("course.straight_length", 3.0, Range::positive())
        .unit("m")
        .doc("Length of each straight of the `oval` (a closed stadium: straight, left semicircle, straight, left semicircle).");
    /// Random course curvature bound.
    pub const COURSE_MAX_CURVATURE: KeySpec = KeySpec::real("course.max_curvature", 1.0, Range::positive())
        .unit("1/m")
        .doc("`random` course: bound on the curvature of every arc.");
    /// Random course piece lengths.
    pub const COURSE_MIN_PIECE: KeySpec = KeySpec::real("course.min_piece_length", 0.5, Range::positive())
        .unit("m")
        .doc("`random` course: shortest piece.");
    /// Random course piece lengths.
    pub const COURSE_MAX_PIECE: KeySpec = KeySpec::real("course.max_piece_length", 3.0, Range::positive())
        .unit("m")
        .doc("`random` course: longest piece.");
    /// Random course straight fraction.
    pub const COURSE_STRAIGHT_FRACTION: KeySpec =
        KeySpec::real("course.straight_fraction", 0.3, Range::closed(0.0, 1.0))
            .doc("`random` course: probability that a piece is straight.");
    /// Turtle start point.
    pub const COURSE_START: KeySpec =
        KeySpec::real_array("course.start", &[0.0, 0.0]).unit("m").doc("`turtle` course: start point [x, y].");
    /// Turtle start heading.
    pub const COURSE_START_HEADING: KeySpec = KeySpec::real("course.start_heading", 0.0, Range::any())
        .unit("rad")
        .doc("`turtle` course: heading at the start, counter-clockwise from +x.");
    /// Turtle closed flag.
    pub const COURSE_CLOSED: KeySpec = KeySpec::bool("course.closed", false)
        .doc("`turtle` course: whether the line is a closed loop (its end must meet its start).");
    /// Turtle steps.
    pub const COURSE_STEPS: KeySpec = KeySpec::table("course.steps").doc(
        "`turtle` course: array of tables `[[course.steps]]`, each a `line` (length), an `arc` (radius, angle) or a `hermite` piece (4.3) (to, heading, q0, q1) continuing from the current pose.",
    );
    /// Turtle step kind.
    pub const STEP_KIND: KeySpec =
        KeySpec::choice("course.steps[].kind", "line", &["line", "arc", "hermite"]).doc("Kind of the piece.");
    /// Turtle line length.
    pub const STEP_LENGTH: KeySpec =
        KeySpec::real("course.steps[].length", 1.0, Range::positive()).unit("m").doc("`line`: its length.");
    /// Turtle arc radius.
    pub const STEP_RADIUS: KeySpec =
        KeySpec::real("course.steps[].radius", 1.0, Range::positive()).unit("m").doc("`arc`: its radius.");
    /// Turtle arc angle.
    pub const STEP_ANGLE: KeySpec = KeySpec::real("course.steps[].angle", std::f64::consts::FRAC_PI_2, Range::any())
        .unit("rad")
        .doc("`arc`: the angle turned, positive to the left.");
    /// Turtle Hermite end point.
    pub const STEP_TO: KeySpec =
        KeySpec::real_array("course.steps[].to", &[1.0, 0.0]).unit("m").doc("`hermite`: end point P1 = [x, y].");
    /// Turtle Hermite end heading.
    pub const STEP_HEADING: KeySpec = KeySpec::real("course.steps[].heading", 0.0, Range::any())
        .unit("rad")
        .doc("`hermite`: heading at the end point.");
    /// Turtle Hermite start tangent.
    pub const STEP_Q0: KeySpec = KeySpec::real("course.steps[].q0", 1.0, Range::positive())
        .unit("m")
        .symbol("|Q0| (4.3)")
        .doc("`hermite`: magnitude of the start tangent Q0.");
    /// Turtle Hermite end tangent.
    pub const STEP_Q1: KeySpec = KeySpec::real("course.steps[].q1", 1.0, Range::positive())
        .unit("m")
        .symbol("|Q1| (4.3)")
        .doc("`hermite`: magnitude of the end tangent Q1.");
    /// All `[course]` keys.
    pub const COURSE: &[&KeySpec] = &[
        &COURSE_KIND,
        &COURSE_LENGTH,
        &COURSE_RADIUS,
        &COURSE_STRAIGHT,
        &COURSE_MAX_CURVATURE,
        &COURSE_MIN_PIECE,
        &COURSE_MAX_PIECE,
        &COURSE_STRAIGHT_FRACTION,
        &COURSE_START,
        &COURSE_START_HEADING,
        &COURSE_CLOSED,
        &COURSE_STEPS,
        &STEP_KIND,
        &STEP_LENGTH,
        &STEP_RADIUS,
        &STEP_ANGLE,
        &STEP_TO,
        &STEP_HEADING,
        &STEP_Q0,
        &STEP_Q1,
    ];

    /// Control period.
    pub const CONTROL_PERIOD: KeySpec = control_period_key(0.01);
    /// Time limit.
    pub const TIME_LIMIT: KeySpec = time_limit_key(30.0);
    /// Termination on line loss.
    pub const TERMINATE_ON_LINE_LOST: KeySpec = KeySpec::bool("task.terminate_on_line_lost", true)
        .doc("Terminate the episode when no ruler sees the line; switch off for free-motion studies.");
    /// All `[task]` keys.
    pub const TASK: &[&KeySpec] = &[
        &CONTROL_PERIOD,
        &TIME_LIMIT,
        &TERMINATE_ON_LINE_LOST,
        &robot::SUBSTEPS,
        &robot::INTEGRATOR,
        &robot::REFERENCE_STEP,
    ];

    /// Observation mode.
    pub const OBS_MODE: KeySpec = KeySpec::choice("observation.mode", "sensors", &["sensors", "privileged", "full"]).doc(
        "`sensors`: rulers and encoders, what the robot measures. `privileged`: the full physical state and the course-relative errors. `full`: both.",
    );
    /// Include currents.
    pub const OBS_CURRENTS: KeySpec = KeySpec::bool("observation.include_currents", false)
        .doc("Append the measured motor currents (right, left) to the sensor observation.");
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
    pub const REWARD_PROGRESS: KeySpec = KeySpec::real("reward.progress", 1.0, Range::non_negative())
        .unit("1/m")
        .doc("Reward per metre of progress of A along the line.");
    /// Deviation weight.
    pub const REWARD_DEVIATION: KeySpec = KeySpec::real("reward.deviation", 50.0, Range::non_negative())
        .unit("1/(m^2 s)")
        .doc("Cost per second per square metre of lateral deviation of A from the line.");
    /// Energy weight.
    pub const REWARD_ENERGY: KeySpec = KeySpec::real("reward.energy", 0.001, Range::non_negative())
        .unit("1/J")
        .doc("Cost per joule of electrical energy drawn from the battery (negative when the motors regenerate).");
    /// All `[reward]` keys.
    pub const REWARD: &[&KeySpec] = &[&REWARD_PROGRESS, &REWARD_DEVIATION, &REWARD_ENERGY];

    physical_key!(
        START_ARC,
        "start.arc_length",
        0.0,
        Range::non_negative(),
        "m",
        "",
        "Arc length along the course where A starts (wrapped on closed courses)."
    );
    physical_key!(
        START_LATERAL,
        "start.lateral_offset",
        0.0,
        Range::any(),
        "m",
        "",
        "Starting offset of A from the line, positive to the left."
    );
    physical_key!(
        START_HEADING,
        "start.heading_error",
        0.0,
        Range::any(),
        "rad",
        "",
        "Starting heading relative to the line's direction."
    );
    physical_key!(
        START_SPEED,
        "start.speed",
        0.0,
        Range::any(),
        "m/s",
        "V(0)",
        "Starting forward speed (yaw rate and currents start at zero)."
    );
    /// All `[start]` keys.
    pub const START: &[&KeySpec] = &[&START_ARC, &START_LATERAL, &START_HEADING, &START_SPEED];

    /// Baseline U0.
    pub const BASE_VOLTAGE: KeySpec = KeySpec::real("baseline.base_voltage", 12.0, Range::any())
        .unit("V")
        .symbol("U0 (4.8)")
        .doc("Baseline ruler law: common voltage of both motors (sets the cruising speed r U0/(n c)).");
    /// Baseline k1.
    pub const GAIN: KeySpec = KeySpec::real("baseline.gain", 150.0, Range::non_negative())
        .unit("V/m")
        .symbol("k1 (4.9)")
        .doc("Baseline ruler law: steering gain on the ruler signal.");
    /// Baseline k2.
    pub const DAMPING: KeySpec = KeySpec::real("baseline.damping", 1.0, Range::non_negative())
        .unit("V s/rad")
        .symbol("k2 (4.9)")
        .doc("Baseline ruler law: damping gain on the yaw rate measured by the encoders.");
    /// All `[baseline]` keys.
    pub const BASELINE: &[&KeySpec] = &[&BASE_VOLTAGE, &GAIN, &DAMPING];

    /// The sections of the reference documentation, in order.
    pub const SECTIONS: [KeySection; 9] = [
        robot::SECTIONS[0],
        KeySection { title: "`[[ruler]]`", what: "Optical rulers (§2.4); one table per ruler.", keys: RULERS },
        robot::SECTIONS[1],
        KeySection { title: "`[course]`", what: "The painted line.", keys: COURSE },
        KeySection { title: "`[task]`", what: "Episode timing and integration.", keys: TASK },
        KeySection { title: "`[observation]`", what: "What the agent observes.", keys: OBSERVATION },
        KeySection {
            title: "`[reward]`",
            what: "Reward weights: r = progress·Δs − deviation·d²·T − energy·E.",
            keys: REWARD,
        },
        KeySection { title: "`[start]`", what: "Starting state, relative to the course.", keys: START },
        KeySection {
            title: "`[baseline]`",
            what: "Gains of the baseline ruler law (4.8)–(4.9), corrected.",
            keys: BASELINE,
        },
    ];
}

use keys::*;

/// One ruler, with its randomizable imperfections.
#[derive(Clone, Debug, PartialEq)]
pub struct RulerConfig {
    /// `h` (m), possibly randomized.
    pub distance: RandomizedParam,
    /// Half-length (m).
    pub half_length: Real,
    /// Photocells (0: continuous).
    pub cells: u32,
    /// Noise standard deviation (m), possibly randomized.
    pub noise_std: RandomizedParam,
    /// Scale factor, possibly randomized.
    pub scale: RandomizedParam,
    /// Bias (m), possibly randomized.
    pub bias: RandomizedParam,
}

impl RulerConfig {
    /// Draws one ruler.
    pub fn sample(&self, rng: &mut impl Rng) -> RulerSpec {
        RulerSpec {
            distance: self.distance.sample(rng),
            half_length: self.half_length,
            cells: self.cells,
            noise_std: self.noise_std.sample(rng),
            scale: self.scale.sample(rng),
            bias: self.bias.sample(rng),
        }
    }

    /// The ruler with every randomized value at its representative value (see
    /// [`RandomizedParam::mean_or_value`]): exactly what [`sample`](RulerConfig::sample)
    /// draws when nothing is randomized.
    pub fn nominal(&self) -> RulerSpec {
        RulerSpec {
            distance: self.distance.mean_or_value(),
            half_length: self.half_length,
            cells: self.cells,
            noise_std: self.noise_std.mean_or_value(),
            scale: self.scale.mean_or_value(),
            bias: self.bias.mean_or_value(),
        }
    }
}

/// Where the painted line comes from.
#[derive(Clone, Debug)]
pub enum CourseConfig {
    /// One course shared by every env.
    Fixed(std::sync::Arc<Course>),
    /// A random course drawn per env at each reset.
    Random(RandomCourseSpec),
}

/// What the observation holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObservationMode {
    /// Rulers and encoders.
    Sensors,
    /// The physical state and course-relative errors.
    Privileged,
    /// Both.
    Full,
}

/// Reward weights: `r = w_p Δs − w_d d² T − w_e E` per step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardWeights {
    /// `w_p` (1/m).
    pub progress: Real,
    /// `w_d` (1/(m² s)).
    pub deviation: Real,
    /// `w_e` (1/J).
    pub energy: Real,
}

/// The whole LineFollow scenario.
#[derive(Clone, Debug)]
pub struct LineFollowConfig {
    /// The robot: drive parameters, encoders, integrator (shared with Snake).
    pub robot: DiffDriveConfig,
    /// The rulers (1 to [`MAX_RULERS`]).
    pub rulers: Vec<RulerConfig>,
    /// The painted line.
    pub course: CourseConfig,
    /// Control period and time limit.
    pub episode: Episode,
    /// Terminate when no ruler sees the line.
    pub terminate_on_line_lost: bool,
    /// Observation contents.
    pub observation: ObservationMode,
    /// Append the measured currents.
    pub include_currents: bool,
    /// Append the previous action.
    pub include_previous_action: bool,
    /// Current sensor range (A).
    pub current_range: Real,
    /// Reward weights.
    pub reward: RewardWeights,
    /// Start distribution: arc length, lateral offset, heading error, speed.
    pub start: [RandomizedParam; 4],
    /// The baseline ruler law's gains.
    pub baseline: RulerLaw,
}

impl Default for LineFollowConfig {
    /// The shipped default scenario (`configs/line_follow.toml`).
    fn default() -> Self {
        Self::from_table(&toml::Table::new()).expect("the key specs' defaults form a valid config")
    }
}

fn vec2(v: &[f64], path: &str) -> Result<Vec2> {
    match v {
        [x, y] => Ok(Vec2::new(*x, *y)),
        _ => Err(ConfigError::InvalidValue {
            path: path.into(),
            value: format!("{v:?}"),
            expected: "a pair [x, y]".into(),
        }),
    }
}

impl LineFollowConfig {
    /// The integrator for a parameter set, as the scenario asks.
    pub fn stepper(&self, params: DriveParams) -> DriveStepper {
        self.robot.stepper(params, self.episode.control_period)
    }

    /// Reads a scenario from a TOML table (already merged with overrides), with every key
    /// checked: unknown keys and bad values are refused with their dotted path.
    pub fn from_table(table: &toml::Table) -> Result<Self> {
        let r = Reader::new(table);
        let p = |s: &'static KeySpec| -> Result<RandomizedParam> { Ok(RandomizedParam { spec: s, dist: r.param(s)? }) };
        let robot = DiffDriveConfig::read(&r)?;
        let mut rulers = Vec::new();
        if r.has("ruler") {
            for t in r.tables(&RULER)? {
                let p = |s: &'static KeySpec| -> Result<RandomizedParam> {
                    Ok(RandomizedParam { spec: s, dist: t.param(s)? })
                };
                rulers.push(RulerConfig {
                    distance: p(&RULER_DISTANCE)?,
                    half_length: t.real(&RULER_HALF_LENGTH)?,
                    cells: t.int(&RULER_CELLS)? as u32,
                    noise_std: p(&RULER_NOISE)?,
                    scale: p(&RULER_SCALE)?,
                    bias: p(&RULER_BIAS)?,
                });
                t.finish()?;
            }
            if rulers.is_empty() || rulers.len() > MAX_RULERS {
                return Err(ConfigError::InvalidValue {
                    path: "ruler".into(),
                    value: format!("{} rulers", rulers.len()),
                    expected: format!("between 1 and {MAX_RULERS} [[ruler]] tables"),
                });
            }
        } else {
            let d = |s: &'static KeySpec| RandomizedParam::default_of(s);
            rulers.push(RulerConfig {
                distance: d(&RULER_DISTANCE),
                half_length: RULER_HALF_LENGTH.default_real(),
                cells: RULER_CELLS.default_int() as u32,
                noise_std: d(&RULER_NOISE),
                scale: d(&RULER_SCALE),
                bias: d(&RULER_BIAS),
            });
        }

        let course = read_course(&r)?;
        let episode = Episode::read(&r, &CONTROL_PERIOD, &TIME_LIMIT)?;
        let cfg = LineFollowConfig {
            robot,
            rulers,
            course,
            episode,
            terminate_on_line_lost: r.bool(&TERMINATE_ON_LINE_LOST)?,
            observation: match r.choice(&OBS_MODE)? {
                "privileged" => ObservationMode::Privileged,
                "full" => ObservationMode::Full,
                _ => ObservationMode::Sensors,
            },
            include_currents: r.bool(&OBS_CURRENTS)?,
            include_previous_action: r.bool(&OBS_PREV_ACTION)?,
            current_range: r.real(&OBS_CURRENT_RANGE)?,
            reward: RewardWeights {
                progress: r.real(&REWARD_PROGRESS)?,
                deviation: r.real(&REWARD_DEVIATION)?,
                energy: r.real(&REWARD_ENERGY)?,
            },
            start: [p(&START_ARC)?, p(&START_LATERAL)?, p(&START_HEADING)?, p(&START_SPEED)?],
            baseline: RulerLaw {
                base_voltage: r.real(&BASE_VOLTAGE)?,
                gain: r.real(&GAIN)?,
                damping: r.real(&DAMPING)?,
            },
        };
        r.finish()?;
        Ok(cfg)
    }

    /// Reads a scenario from TOML text.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Self> {
        Self::from_table(&crate::config::parse_toml(text, source_name)?)
    }

    /// Reads a scenario file, applying dotted-key `overrides` first.
    pub fn from_file(path: &std::path::Path, overrides: &[(String, toml::Value)]) -> Result<Self> {
        let mut t = crate::config::load_file(path)?;
        crate::config::apply_overrides(&mut t, overrides)?;
        Self::from_table(&t)
    }
}

fn read_course(r: &Reader) -> Result<CourseConfig> {
    let kind = r.choice(&COURSE_KIND)?;
    // A key of another course kind is a mistake worth naming, not an "unknown key".
    let used: &[&KeySpec] = match kind {
        "straight" => &[&COURSE_LENGTH],
        "circle" | "quarter_circles" => &[&COURSE_RADIUS],
        "oval" => &[&COURSE_STRAIGHT, &COURSE_RADIUS],
        "random" => {
            &[&COURSE_LENGTH, &COURSE_MAX_CURVATURE, &COURSE_MIN_PIECE, &COURSE_MAX_PIECE, &COURSE_STRAIGHT_FRACTION]
        }
        _ => &[&COURSE_START, &COURSE_START_HEADING, &COURSE_CLOSED, &COURSE_STEPS],
    };
    for spec in &COURSE[1..12] {
        if r.is_set(spec) && !used.iter().any(|u| u.path == spec.path) {
            let uses: Vec<&str> = used.iter().map(|u| u.path).collect();
            return Err(ConfigError::InvalidValue {
                path: spec.path.into(),
                value: "(set)".into(),
                expected: format!("no such key for course.kind = \"{kind}\", which uses {}", uses.join(", ")),
            });
        }
    }
    let bad = |e: crate::courses::CourseError, path: &str| ConfigError::InvalidValue {
        path: path.into(),
        value: "(the course)".into(),
        expected: format!("a valid course: {e}"),
    };
    let shared = |c: Course| Ok(CourseConfig::Fixed(std::sync::Arc::new(c)));
    match kind {
        // The fallible constructors: a valid value can still make no course (a radius near
        // f64's limits, whose pieces' ends no longer meet to rounding).
        "straight" => {
            Course::try_straight(r.real(&COURSE_LENGTH)?).map_err(|e| bad(e, COURSE_LENGTH.path)).and_then(shared)
        }
        "circle" => {
            Course::try_circle(r.real(&COURSE_RADIUS)?).map_err(|e| bad(e, COURSE_RADIUS.path)).and_then(shared)
        }
        "quarter_circles" => Course::try_quarter_circles(r.real(&COURSE_RADIUS)?)
            .map_err(|e| bad(e, COURSE_RADIUS.path))
            .and_then(shared),
        "oval" => Course::try_oval(r.real(&COURSE_STRAIGHT)?, r.real(&COURSE_RADIUS)?)
            .map_err(|e| bad(e, "course"))
            .and_then(shared),
        "random" => {
            let spec = RandomCourseSpec {
                length: r.real(&COURSE_LENGTH)?,
                max_curvature: r.real(&COURSE_MAX_CURVATURE)?,
                min_piece_length: r.real(&COURSE_MIN_PIECE)?,
                max_piece_length: r.real(&COURSE_MAX_PIECE)?,
                straight_fraction: r.real(&COURSE_STRAIGHT_FRACTION)?,
            };
            if spec.min_piece_length > spec.max_piece_length {
                return Err(ConfigError::InvalidValue {
                    path: COURSE_MIN_PIECE.path.into(),
                    value: spec.min_piece_length.to_string(),
                    expected: format!("at most course.max_piece_length ({})", spec.max_piece_length),
                });
            }
            Ok(CourseConfig::Random(spec))
        }
        _ => {
            let start = vec2(&r.real_array(&COURSE_START)?, COURSE_START.path)?;
            let heading = r.real(&COURSE_START_HEADING)?;
            let closed = r.bool(&COURSE_CLOSED)?;
            let mut steps = Vec::new();
            for t in r.tables(&COURSE_STEPS)? {
                steps.push(match t.choice(&STEP_KIND)? {
                    "line" => TurtleStep::Line { length: t.real(&STEP_LENGTH)? },
                    "arc" => TurtleStep::Arc { radius: t.real(&STEP_RADIUS)?, angle: t.real(&STEP_ANGLE)? },
                    _ => TurtleStep::Hermite {
                        to: vec2(&t.real_array(&STEP_TO)?, "course.steps[].to")?,
                        heading: t.real(&STEP_HEADING)?,
                        q0: t.real(&STEP_Q0)?,
                        q1: t.real(&STEP_Q1)?,
                    },
                });
                t.finish()?;
            }
            if steps.is_empty() {
                return Err(ConfigError::Missing { path: "course.steps".into() });
            }
            let course = Course::from_turtle(start, heading, &steps, closed).map_err(|e| bad(e, "course.steps"))?;
            shared(course)
        }
    }
}

impl crate::registry::TaskConfig for LineFollowConfig {
    fn from_table(table: &toml::Table) -> Result<Self> {
        LineFollowConfig::from_table(table)
    }

    fn sections() -> &'static [KeySection] {
        &SECTIONS
    }
}
