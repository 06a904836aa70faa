//! Static descriptions of configuration keys: the single source of truth for names, meanings,
//! units, defaults and ranges.
//!
//! A section declares one `const` [`KeySpec`] per key; the [`Reader`](super::Reader) uses it to
//! read and check the value, and [`markdown_table`] renders the same constants into the
//! documentation, so the docs cannot drift from what the loader accepts.

use std::fmt::Write as _;

/// An interval of admissible real values, each end open or closed, possibly unbounded.
///
/// Infinite ends mean "no bound"; non-finite values (`inf`, `nan`) are never contained, because
/// no physical parameter of the simulator is meaningful at infinity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Range {
    /// Lower end (`f64::NEG_INFINITY` for none).
    pub min: f64,
    /// Upper end (`f64::INFINITY` for none).
    pub max: f64,
    /// Whether `min` itself is admissible.
    pub min_inclusive: bool,
    /// Whether `max` itself is admissible.
    pub max_inclusive: bool,
}

impl Range {
    /// Every finite number.
    pub const fn any() -> Self {
        Range { min: f64::NEG_INFINITY, max: f64::INFINITY, min_inclusive: false, max_inclusive: false }
    }

    /// `x > 0` (masses, lengths, time constants).
    pub const fn positive() -> Self {
        Self::greater_than(0.0)
    }

    /// `x >= 0` (gains, noise levels, delays).
    pub const fn non_negative() -> Self {
        Self::at_least(0.0)
    }

    /// `x >= min`.
    pub const fn at_least(min: f64) -> Self {
        Range { min, max: f64::INFINITY, min_inclusive: true, max_inclusive: false }
    }

    /// `x > min`.
    pub const fn greater_than(min: f64) -> Self {
        Range { min, max: f64::INFINITY, min_inclusive: false, max_inclusive: false }
    }

    /// `x <= max`.
    pub const fn at_most(max: f64) -> Self {
        Range { min: f64::NEG_INFINITY, max, min_inclusive: false, max_inclusive: true }
    }

    /// `x < max`.
    pub const fn less_than(max: f64) -> Self {
        Range { min: f64::NEG_INFINITY, max, min_inclusive: false, max_inclusive: false }
    }

    /// `[min, max]`.
    pub const fn closed(min: f64, max: f64) -> Self {
        Range { min, max, min_inclusive: true, max_inclusive: true }
    }

    /// `(min, max)`.
    pub const fn open(min: f64, max: f64) -> Self {
        Range { min, max, min_inclusive: false, max_inclusive: false }
    }

    /// `(min, max]`.
    pub const fn open_closed(min: f64, max: f64) -> Self {
        Range { min, max, min_inclusive: false, max_inclusive: true }
    }

    /// `[min, max)`.
    pub const fn closed_open(min: f64, max: f64) -> Self {
        Range { min, max, min_inclusive: true, max_inclusive: false }
    }

    /// Whether `x` is admissible (always `false` for `nan` and infinities).
    pub fn contains(&self, x: f64) -> bool {
        let above = if self.min_inclusive { x >= self.min } else { x > self.min };
        let below = if self.max_inclusive { x <= self.max } else { x < self.max };
        x.is_finite() && above && below
    }

    /// Whether the range has no lower and no upper bound.
    pub fn is_unbounded(&self) -> bool {
        self.min == f64::NEG_INFINITY && self.max == f64::INFINITY
    }

    /// A short human description: `"any"`, `"> 0"`, `">= 0"`, `"< 1"`, `"in [0, 1]"`,
    /// `"in (0, 1]"`...
    pub fn describe(&self) -> String {
        let has_min = self.min > f64::NEG_INFINITY;
        let has_max = self.max < f64::INFINITY;
        match (has_min, has_max) {
            (false, false) => "any".to_string(),
            (true, false) => {
                let op = if self.min_inclusive { ">=" } else { ">" };
                format!("{op} {}", fmt_num(self.min))
            }
            (false, true) => {
                let op = if self.max_inclusive { "<=" } else { "<" };
                format!("{op} {}", fmt_num(self.max))
            }
            (true, true) => format!(
                "in {}{}, {}{}",
                if self.min_inclusive { '[' } else { '(' },
                fmt_num(self.min),
                fmt_num(self.max),
                if self.max_inclusive { ']' } else { ')' },
            ),
        }
    }

    /// The admissible value nearest to `x` (used when truncating a normal distribution gives
    /// up). An open end maps to the next representable number inside it.
    pub(crate) fn nearest_inside(&self, x: f64) -> f64 {
        if self.contains(x) {
            return x;
        }
        if x.is_nan() {
            return self.nearest_inside(0.0);
        }
        // An infinite end is never admissible itself, whatever its `*_inclusive` flag says.
        if x <= self.min {
            if self.min_inclusive && self.min.is_finite() { self.min } else { next_up(self.min) }
        } else if self.max_inclusive && self.max.is_finite() {
            // Not contained and above `min`, so at or beyond `max`.
            self.max
        } else {
            next_down(self.max)
        }
    }
}

// `f64::next_up` is newer than the crate's minimum Rust version, hence these two.
fn next_up(x: f64) -> f64 {
    if x.is_nan() || x == f64::INFINITY {
        x
    } else if x == 0.0 {
        f64::from_bits(1)
    } else if x > 0.0 {
        f64::from_bits(x.to_bits() + 1)
    } else {
        f64::from_bits(x.to_bits() - 1)
    }
}

fn next_down(x: f64) -> f64 {
    -next_up(-x)
}

/// Formats a number for messages and docs: integral values without a trailing `.0`, very large
/// or very small magnitudes in scientific notation.
pub(crate) fn fmt_num(x: f64) -> String {
    let a = x.abs();
    if x.is_finite() && a != 0.0 && !(1e-4..1e7).contains(&a) { format!("{x:e}") } else { format!("{x}") }
}

/// The type of a key, with its default and admissible values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KeyKind {
    /// A real number. If `randomizable`, the value may also be a distribution drawn per env
    /// at reset (see [`ParamDist`](super::ParamDist)). A `default` of `f64::NAN` marks an
    /// optional key read with [`Reader::opt_real`](super::Reader::opt_real).
    Real {
        /// Value used when the key is absent.
        default: f64,
        /// Admissible values (also the support every distribution must lie in).
        range: Range,
        /// Whether a distribution is accepted instead of a fixed number.
        randomizable: bool,
    },
    /// An integer in `min..=max`.
    Int {
        /// Value used when the key is absent.
        default: i64,
        /// Smallest admissible value.
        min: i64,
        /// Largest admissible value.
        max: i64,
    },
    /// `true` or `false`.
    Bool {
        /// Value used when the key is absent.
        default: bool,
    },
    /// One string out of a fixed list.
    Choice {
        /// Value used when the key is absent (must be one of `options`).
        default: &'static str,
        /// The admissible strings.
        options: &'static [&'static str],
    },
    /// A free string (a name, a file path...).
    Str {
        /// Value used when the key is absent.
        default: &'static str,
    },
    /// An array of finite real numbers.
    RealArray {
        /// Value used when the key is absent.
        default: &'static [f64],
    },
    /// An array of tables (`[[ruler]]`) or a sub-table, documented as a whole; its own keys
    /// have their own specs (`ruler[].distance`).
    Table,
}

/// The description of one configuration key.
///
/// Declare them as constants, with the struct literal or the `const` builder methods:
///
/// ```
/// use env_core::config::{KeySpec, Range};
/// pub const PLATFORM_MASS: KeySpec = KeySpec::real("robot.platform_mass", 7.0, Range::positive())
///     .randomizable()
///     .unit("kg")
///     .symbol("m_p (eq. 2)")
///     .doc("Mass of the platform without wheels.");
/// assert_eq!(PLATFORM_MASS.name(), "platform_mass");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KeySpec {
    /// Full dotted path; `[]` stands for "every element of this array of tables", e.g.
    /// `"ruler[].distance"`.
    pub path: &'static str,
    /// Type, default and admissible values.
    pub kind: KeyKind,
    /// Physical unit (SI, e.g. `"kg"`, `"m/s"`); `""` if dimensionless.
    pub unit: &'static str,
    /// Symbol in the reference paper and equation number, e.g. `"m_p (eq. 2)"`; may be `""`.
    pub symbol: &'static str,
    /// One or two sentences saying what the key means.
    pub doc: &'static str,
}

impl KeySpec {
    const fn with_kind(path: &'static str, kind: KeyKind) -> Self {
        KeySpec { path, kind, unit: "", symbol: "", doc: "" }
    }

    /// A real key (fixed; call [`randomizable`](Self::randomizable) to accept distributions).
    pub const fn real(path: &'static str, default: f64, range: Range) -> Self {
        Self::with_kind(path, KeyKind::Real { default, range, randomizable: false })
    }

    /// An integer key in `min..=max`.
    pub const fn int(path: &'static str, default: i64, min: i64, max: i64) -> Self {
        Self::with_kind(path, KeyKind::Int { default, min, max })
    }

    /// A boolean key.
    pub const fn bool(path: &'static str, default: bool) -> Self {
        Self::with_kind(path, KeyKind::Bool { default })
    }

    /// A key taking one of `options`.
    pub const fn choice(path: &'static str, default: &'static str, options: &'static [&'static str]) -> Self {
        Self::with_kind(path, KeyKind::Choice { default, options })
    }

    /// A free string key.
    pub const fn string(path: &'static str, default: &'static str) -> Self {
        Self::with_kind(path, KeyKind::Str { default })
    }

    /// An array-of-reals key.
    pub const fn real_array(path: &'static str, default: &'static [f64]) -> Self {
        Self::with_kind(path, KeyKind::RealArray { default })
    }

    /// An array of tables (or a sub-table) documented as a whole.
    pub const fn table(path: &'static str) -> Self {
        Self::with_kind(path, KeyKind::Table)
    }

    /// Marks a real key as accepting a distribution. Using it on another kind fails to compile
    /// when the spec is a `const`.
    pub const fn randomizable(mut self) -> Self {
        match self.kind {
            KeyKind::Real { default, range, .. } => {
                self.kind = KeyKind::Real { default, range, randomizable: true };
                self
            }
            _ => panic!("only Real keys can be randomizable"),
        }
    }

    /// Sets the unit.
    pub const fn unit(mut self, unit: &'static str) -> Self {
        self.unit = unit;
        self
    }

    /// Sets the paper symbol (and equation number).
    pub const fn symbol(mut self, symbol: &'static str) -> Self {
        self.symbol = symbol;
        self
    }

    /// Sets the documentation sentence.
    pub const fn doc(mut self, doc: &'static str) -> Self {
        self.doc = doc;
        self
    }

    /// The last path segment (`"distance"` for `"ruler[].distance"`).
    pub fn name(&self) -> &'static str {
        self.path.rsplit('.').next().unwrap_or(self.path)
    }

    /// The default of a `Real` key (`NaN` for an optional one).
    ///
    /// # Panics
    /// If the key is not `Real` (a bug in the section, not a user error).
    pub fn default_real(&self) -> f64 {
        match self.kind {
            KeyKind::Real { default, .. } => default,
            _ => self.kind_bug("Real"),
        }
    }

    /// The default of an `Int` key.
    ///
    /// # Panics
    /// If the key is not `Int`.
    pub fn default_int(&self) -> i64 {
        match self.kind {
            KeyKind::Int { default, .. } => default,
            _ => self.kind_bug("Int"),
        }
    }

    /// The default of a `Bool` key.
    ///
    /// # Panics
    /// If the key is not `Bool`.
    pub fn default_bool(&self) -> bool {
        match self.kind {
            KeyKind::Bool { default } => default,
            _ => self.kind_bug("Bool"),
        }
    }

    /// The default of a `Choice` or `Str` key.
    ///
    /// # Panics
    /// If the key is neither.
    pub fn default_str(&self) -> &'static str {
        match self.kind {
            KeyKind::Choice { default, .. } | KeyKind::Str { default } => default,
            _ => self.kind_bug("Choice or Str"),
        }
    }

    fn kind_bug(&self, wanted: &str) -> ! {
        panic!("config bug: `{}` is declared as {:?}, not {wanted}", self.path, self.kind)
    }

    /// The admissible range of a real key.
    pub fn range(&self) -> Option<Range> {
        match self.kind {
            KeyKind::Real { range, .. } => Some(range),
            _ => None,
        }
    }

    /// Whether the key accepts a distribution.
    pub fn is_randomizable(&self) -> bool {
        matches!(self.kind, KeyKind::Real { randomizable: true, .. })
    }

    /// What a valid value looks like, for error messages: `"a number > 0 (kg)"`,
    /// `"one of \"line\", \"oval\""`...
    pub fn expected(&self) -> String {
        let unit = if self.unit.is_empty() { String::new() } else { format!(" ({})", self.unit) };
        match self.kind {
            KeyKind::Real { range, .. } => {
                if range.is_unbounded() {
                    format!("a finite number{unit}")
                } else {
                    format!("a number {}{unit}", range.describe())
                }
            }
            KeyKind::Int { min, max, .. } => {
                let r = describe_int(min, max);
                if r == "any" { format!("an integer{unit}") } else { format!("an integer {r}{unit}") }
            }
            KeyKind::Bool { .. } => "true or false".to_string(),
            KeyKind::Choice { options, .. } => format!("one of {}", quoted_list(options)),
            KeyKind::Str { .. } => "a string".to_string(),
            KeyKind::RealArray { .. } => format!("an array of finite numbers{unit}"),
            KeyKind::Table => format!("an array of tables (`[[{}]]`)", self.name()),
        }
    }

    /// The default rendered as TOML-ish text (`"unset"` for optional reals, `"—"` for tables).
    pub fn default_display(&self) -> String {
        match self.kind {
            KeyKind::Real { default, .. } if default.is_nan() => "unset".to_string(),
            KeyKind::Real { default, .. } => fmt_num(default),
            KeyKind::Int { default, .. } => default.to_string(),
            KeyKind::Bool { default } => default.to_string(),
            KeyKind::Choice { default, .. } | KeyKind::Str { default } => format!("{default:?}"),
            KeyKind::RealArray { default } => {
                let items: Vec<String> = default.iter().map(|&x| fmt_num(x)).collect();
                format!("[{}]", items.join(", "))
            }
            KeyKind::Table => "—".to_string(),
        }
    }

    /// The admissible values rendered for the docs (`"> 0"`, `"`line`, `oval`"`, `"—"`).
    pub fn range_display(&self) -> String {
        match self.kind {
            KeyKind::Real { range, .. } => range.describe(),
            KeyKind::Int { min, max, .. } => describe_int(min, max),
            KeyKind::Choice { options, .. } => options.iter().map(|o| format!("`{o}`")).collect::<Vec<_>>().join(", "),
            _ => "—".to_string(),
        }
    }
}

fn describe_int(min: i64, max: i64) -> String {
    match (min == i64::MIN, max == i64::MAX) {
        (true, true) => "any".to_string(),
        (false, true) => format!(">= {min}"),
        (true, false) => format!("<= {max}"),
        (false, false) => format!("in [{min}, {max}]"),
    }
}

pub(crate) fn quoted_list(options: &[&str]) -> String {
    options.iter().map(|o| format!("{o:?}")).collect::<Vec<_>>().join(", ")
}

/// A documented group of keys: a table (or a few) of a scenario, as the reference shows it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KeySection {
    /// The heading, e.g. ``"`[robot]`, `[motor]`"``.
    pub title: &'static str,
    /// One sentence on what the keys configure.
    pub what: &'static str,
    /// The keys, in documentation order.
    pub keys: &'static [&'static KeySpec],
}

/// The Markdown reference of `sections`, each under a heading of level `depth`.
pub fn sections_markdown(sections: &[KeySection], depth: usize) -> String {
    let hashes = "#".repeat(depth);
    let mut out = String::new();
    for s in sections {
        let _ = write!(out, "\n{hashes} {}\n\n{}\n\n", s.title, s.what);
        out.push_str(&markdown_table(s.keys));
    }
    out
}

/// A Markdown table (key, meaning, unit, default, range, randomizable) of `keys`, in the given
/// order, for the user documentation.
///
/// The paper symbol, when there is one, is appended to the meaning in parentheses.
pub fn markdown_table(keys: &[&KeySpec]) -> String {
    let mut out = String::from(
        "| Key | Meaning | Unit | Default | Range | Randomizable |\n\
         |---|---|---|---|---|---|\n",
    );
    for k in keys {
        let mut meaning = cell(k.doc);
        if !k.symbol.is_empty() {
            if !meaning.is_empty() {
                meaning.push(' ');
            }
            let _ = write!(meaning, "({})", cell(k.symbol));
        }
        let randomizable = match k.kind {
            KeyKind::Real { randomizable, .. } => {
                if randomizable {
                    "yes"
                } else {
                    "no"
                }
            }
            _ => "—",
        };
        let _ = writeln!(
            out,
            "| `{}` | {} | {} | {} | {} | {} |",
            k.path,
            meaning,
            cell(k.unit),
            cell(&k.default_display()),
            cell(&k.range_display()),
            randomizable
        );
    }
    out
}

// A table cell cannot contain a raw `|` or a line break.
fn cell(s: &str) -> String {
    s.replace('|', "\\|").replace(['\n', '\r'], " ")
}

/// Consistency checks over a section's specs, meant for a unit test of every section:
/// each key documented, defaults admissible, paths unique. Returns one line per problem.
pub fn lint_specs(keys: &[&KeySpec]) -> Vec<String> {
    let mut problems = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    for k in keys {
        let p = k.path;
        if p.is_empty() || p.split('.').any(|s| s.is_empty() || s == "[]") {
            problems.push(format!("`{p}`: malformed path"));
        }
        if !seen.insert(p) {
            problems.push(format!("`{p}`: declared twice"));
        }
        if k.doc.trim().is_empty() {
            problems.push(format!("`{p}`: no doc"));
        }
        match k.kind {
            KeyKind::Real { default, range, .. } => {
                if range.min > range.max || range.min.is_nan() || range.max.is_nan() {
                    problems.push(format!("`{p}`: empty range"));
                }
                if !default.is_nan() && !range.contains(default) {
                    problems.push(format!("`{p}`: default {} not {}", fmt_num(default), range.describe()));
                }
            }
            KeyKind::Int { default, min, max } => {
                if !(min..=max).contains(&default) {
                    problems.push(format!("`{p}`: default {default} not {}", describe_int(min, max)));
                }
            }
            KeyKind::Choice { default, options } => {
                if !options.contains(&default) {
                    problems.push(format!("`{p}`: default {default:?} not one of {}", quoted_list(options)));
                }
            }
            KeyKind::RealArray { default } => {
                if default.iter().any(|x| !x.is_finite()) {
                    problems.push(format!("`{p}`: non-finite default element"));
                }
            }
            KeyKind::Bool { .. } | KeyKind::Str { .. } | KeyKind::Table => {}
        }
    }
    problems
}

#[cfg(test)]
mod tests {
    use super::*;

    const MASS: KeySpec = KeySpec::real("robot.platform_mass", 7.0, Range::positive())
        .randomizable()
        .unit("kg")
        .symbol("m_p (eq. 2)")
        .doc("Mass of the platform.");
    const KIND: KeySpec = KeySpec::choice("course.kind", "line", &["line", "oval"]).doc("Shape | of the course.");
    const DIST: KeySpec = KeySpec {
        path: "ruler[].distance",
        kind: KeyKind::Real { default: 0.1, range: Range::closed(0.0, 1.0), randomizable: false },
        unit: "m",
        symbol: "",
        doc: "Distance of the ruler\nahead of the axle.",
    };
    const STEPS: KeySpec = KeySpec::int("task.horizon", 1000, 1, i64::MAX).doc("Episode length.");
    const RULER: KeySpec = KeySpec::table("ruler").doc("Line sensors.");

    #[test]
    fn range_edges() {
        assert!(!Range::positive().contains(0.0));
        assert!(Range::positive().contains(1e-300));
        assert!(Range::non_negative().contains(0.0));
        assert!(!Range::non_negative().contains(-1e-300));
        let c = Range::closed(0.0, 1.0);
        assert!(c.contains(0.0) && c.contains(1.0) && !c.contains(1.0000001));
        let oc = Range::open_closed(0.0, 1.0);
        assert!(!oc.contains(0.0) && oc.contains(1.0));
        let co = Range::closed_open(0.0, 1.0);
        assert!(co.contains(0.0) && !co.contains(1.0));
        let o = Range::open(0.0, 1.0);
        assert!(!o.contains(0.0) && !o.contains(1.0) && o.contains(0.5));
        assert!(Range::at_most(2.0).contains(2.0) && !Range::less_than(2.0).contains(2.0));
        assert!(Range::at_least(-1.0).contains(-1.0) && !Range::greater_than(-1.0).contains(-1.0));
        for r in [Range::any(), Range::closed(f64::NEG_INFINITY, f64::INFINITY)] {
            assert!(r.contains(-1e300) && r.contains(1e300));
            assert!(!r.contains(f64::NAN) && !r.contains(f64::INFINITY));
        }
    }

    #[test]
    fn range_describe() {
        assert_eq!(Range::any().describe(), "any");
        assert_eq!(Range::positive().describe(), "> 0");
        assert_eq!(Range::non_negative().describe(), ">= 0");
        assert_eq!(Range::less_than(1.5).describe(), "< 1.5");
        assert_eq!(Range::at_most(-2.0).describe(), "<= -2");
        assert_eq!(Range::closed(0.0, 1.0).describe(), "in [0, 1]");
        assert_eq!(Range::open_closed(0.0, 1.0).describe(), "in (0, 1]");
        assert_eq!(Range::closed_open(0.0, 1.0).describe(), "in [0, 1)");
        assert_eq!(Range::open(1e-9, 1e9).describe(), "in (1e-9, 1e9)");
    }

    #[test]
    fn nearest_inside_respects_open_ends() {
        let r = Range::open(0.0, 1.0);
        let lo = r.nearest_inside(-5.0);
        assert!(lo > 0.0 && r.contains(lo));
        let hi = r.nearest_inside(5.0);
        assert!(hi < 1.0 && r.contains(hi));
        assert_eq!(Range::closed(0.0, 1.0).nearest_inside(-5.0), 0.0);
        assert_eq!(Range::closed(0.0, 1.0).nearest_inside(0.25), 0.25);
        assert!(Range::open(-1.0, 0.0).nearest_inside(3.0) < 0.0);
    }

    #[test]
    fn builders_and_helpers() {
        assert!(MASS.is_randomizable());
        assert!(!DIST.is_randomizable());
        assert_eq!(MASS.name(), "platform_mass");
        assert_eq!(DIST.name(), "distance");
        assert_eq!(RULER.name(), "ruler");
        assert_eq!(MASS.range(), Some(Range::positive()));
        assert_eq!(MASS.default_real(), 7.0);
        assert_eq!(STEPS.default_int(), 1000);
        assert_eq!(KIND.default_str(), "line");
        assert!(KeySpec::bool("b", true).default_bool());
        assert_eq!(KIND.range(), None);
        assert_eq!(MASS.expected(), "a number > 0 (kg)");
        assert_eq!(KIND.expected(), "one of \"line\", \"oval\"");
        assert_eq!(STEPS.expected(), "an integer >= 1");
        assert_eq!(KeySpec::real("x", 0.0, Range::any()).expected(), "a finite number");
        assert_eq!(KeySpec::real_array("a", &[1.0, 2.5]).default_display(), "[1, 2.5]");
        assert_eq!(KeySpec::real("x", f64::NAN, Range::any()).default_display(), "unset");
    }

    #[test]
    fn markdown_output() {
        let md = markdown_table(&[&MASS, &KIND, &DIST, &STEPS, &RULER]);
        let expected = "\
| Key | Meaning | Unit | Default | Range | Randomizable |
|---|---|---|---|---|---|
| `robot.platform_mass` | Mass of the platform. (m_p (eq. 2)) | kg | 7 | > 0 | yes |
| `course.kind` | Shape \\| of the course. |  | \"line\" | `line`, `oval` | — |
| `ruler[].distance` | Distance of the ruler ahead of the axle. | m | 0.1 | in [0, 1] | no |
| `task.horizon` | Episode length. |  | 1000 | >= 1 | — |
| `ruler` | Line sensors. |  | — | — | — |
";
        assert_eq!(md, expected);
    }

    #[test]
    fn lint_finds_problems() {
        assert!(lint_specs(&[&MASS, &KIND, &DIST, &STEPS, &RULER]).is_empty());
        let bad_default = KeySpec::real("a.b", -1.0, Range::positive()).doc("x");
        let bad_choice = KeySpec::choice("a.c", "z", &["x", "y"]).doc("x");
        let undocumented = KeySpec::bool("a.d", true);
        let bad_int = KeySpec::int("a.e", 0, 1, 5).doc("x");
        let p = lint_specs(&[&bad_default, &bad_choice, &undocumented, &bad_int, &MASS, &MASS]);
        assert_eq!(
            p,
            vec![
                "`a.b`: default -1 not > 0",
                "`a.c`: default \"z\" not one of \"x\", \"y\"",
                "`a.d`: no doc",
                "`a.e`: default 0 not in [1, 5]",
                "`robot.platform_mass`: declared twice",
            ]
        );
    }
}
