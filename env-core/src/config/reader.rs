//! Typed, checked reading of a TOML table against [`KeySpec`]s, with detection of keys that
//! nothing read (typos).

use std::cell::RefCell;
use std::collections::BTreeSet;
use std::fmt;
use std::rc::Rc;

use super::error::show_value;
use super::param::{RandomizedParam, as_number};
use super::spec::{KeyKind, KeySpec, quoted_list};
use super::suggest::closest;
use super::{ConfigError, ParamDist, Result};

/// What the readers of one document have seen, shared by a root reader and all its children so
/// that the root's [`Reader::finish`] checks the whole document, including arrays of tables.
#[derive(Debug, Default)]
struct Tracking {
    /// Concrete paths (`ruler[1].distance`) whose whole value was read.
    consumed: BTreeSet<String>,
    /// Concrete paths of tables and arrays of tables that were descended into; their own
    /// keys still have to be read one by one.
    entered: BTreeSet<String>,
    /// Spec paths (`ruler[].distance`) asked for or declared: the vocabulary for suggestions.
    known: BTreeSet<String>,
}

#[derive(Clone, Copy)]
enum Mode {
    Consume,
    Enter,
}

/// Reads configuration values from a TOML table, checking each against its [`KeySpec`].
///
/// Every method takes the key's spec, whose `path` is the *full* dotted path (`robot.mass`,
/// `ruler[].distance`); a reader accepts the specs under its own position (a child reader for
/// `ruler[1]` maps `ruler[].distance` to `ruler[1].distance`). Absent keys give the spec's
/// default; values of the wrong type or out of range give [`ConfigError::InvalidValue`] with
/// the concrete path. Reading a key twice is fine.
///
/// Call [`finish`](Reader::finish) on the root reader once every section has been read: any
/// key that nothing read is reported as [`ConfigError::UnknownKey`] with a suggestion.
///
/// # Panics
/// The read methods panic on *programming* errors in a section (reading an `Int` spec with
/// [`real`](Reader::real), a spec that does not belong under this reader, ...), never because
/// of user input.
pub struct Reader {
    table: toml::Table,
    /// Concrete prefix of this reader's keys: `""`, `"robot."`, `"ruler[1]."`.
    prefix: String,
    /// The same prefix in spec form: `""`, `"robot."`, `"ruler[]."`.
    spec_prefix: String,
    track: Rc<RefCell<Tracking>>,
}

impl fmt::Debug for Reader {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Reader")
            .field("prefix", &self.prefix)
            .field("keys", &self.table.keys().collect::<Vec<_>>())
            .finish()
    }
}

impl From<toml::Table> for Reader {
    fn from(table: toml::Table) -> Self {
        Reader::new(table)
    }
}

impl Reader {
    /// A root reader over a whole document, owned or borrowed (a borrowed table is cloned:
    /// configuration documents are small, and owning them keeps `Reader` free of lifetimes).
    pub fn new(table: impl std::borrow::Borrow<toml::Table>) -> Self {
        Reader {
            // Spelled out: `RefCell::borrow` would otherwise shadow the trait in this file.
            table: std::borrow::Borrow::<toml::Table>::borrow(&table).clone(),
            prefix: String::new(),
            spec_prefix: String::new(),
            track: Rc::default(),
        }
    }

    /// The concrete dotted prefix of this reader's keys: `""` for the root, `"ruler[1]."` for
    /// the second element of `[[ruler]]`.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The concrete path `spec` resolves to under this reader (`ruler[1].distance`).
    pub fn path_of(&self, spec: &KeySpec) -> String {
        format!("{}{}", self.prefix, self.relative(spec.path))
    }

    /// A real number. Integers are accepted.
    pub fn real(&self, spec: &'static KeySpec) -> Result<f64> {
        let KeyKind::Real { default, .. } = spec.kind else { kind_bug(spec, "real") };
        match self.lookup(spec.path, Mode::Consume)? {
            None if default.is_nan() => Err(ConfigError::Missing { path: self.path_of(spec) }),
            None => Ok(default),
            Some((v, path)) => check_real(v, path, spec),
        }
    }

    /// A real number, or `None` when the key is absent (its spec's default is not used; make
    /// it `f64::NAN` so the docs show "unset").
    pub fn opt_real(&self, spec: &'static KeySpec) -> Result<Option<f64>> {
        let KeyKind::Real { .. } = spec.kind else { kind_bug(spec, "real") };
        match self.lookup(spec.path, Mode::Consume)? {
            None => Ok(None),
            Some((v, path)) => check_real(v, path, spec).map(Some),
        }
    }

    /// A randomizable real: a fixed number or a distribution, validated against the range.
    pub fn param(&self, spec: &'static KeySpec) -> Result<ParamDist> {
        let KeyKind::Real { default, randomizable, .. } = spec.kind else { kind_bug(spec, "param") };
        assert!(randomizable, "config bug: `{}` is read with param() but not declared randomizable", spec.path);
        match self.lookup(spec.path, Mode::Consume)? {
            None if default.is_nan() => Err(ConfigError::Missing { path: self.path_of(spec) }),
            None => Ok(ParamDist::Fixed(default)),
            Some((v, path)) => ParamDist::from_toml(v, &path, spec),
        }
    }

    /// [`param`](Reader::param) paired with its spec, ready to be sampled at each reset.
    pub fn randomized(&self, spec: &'static KeySpec) -> Result<RandomizedParam> {
        Ok(RandomizedParam { spec, dist: self.param(spec)? })
    }

    /// An integer in the spec's bounds. A float with an integral value (`1e4`) is accepted,
    /// because dictionaries coming from Python or JSON often carry those.
    pub fn int(&self, spec: &'static KeySpec) -> Result<i64> {
        let KeyKind::Int { default, min, max } = spec.kind else { kind_bug(spec, "int") };
        let Some((v, path)) = self.lookup(spec.path, Mode::Consume)? else {
            return Ok(default);
        };
        // 2^63 is exactly representable, so `< 2^63` is the exact upper limit of i64.
        let n = match v {
            toml::Value::Integer(i) => Some(*i),
            toml::Value::Float(x) if x.fract() == 0.0 && *x >= -(2f64.powi(63)) && *x < 2f64.powi(63) => {
                Some(*x as i64)
            }
            _ => None,
        };
        match n {
            Some(n) if (min..=max).contains(&n) => Ok(n),
            _ => Err(ConfigError::invalid(path, show_value(v), spec.expected())),
        }
    }

    /// `true` or `false`.
    pub fn bool(&self, spec: &'static KeySpec) -> Result<bool> {
        let KeyKind::Bool { default } = spec.kind else { kind_bug(spec, "bool") };
        match self.lookup(spec.path, Mode::Consume)? {
            None => Ok(default),
            Some((toml::Value::Boolean(b), _)) => Ok(*b),
            Some((v, path)) => Err(ConfigError::invalid(path, show_value(v), spec.expected())),
        }
    }

    /// One of the spec's options, returned as the spec's own `&'static str` so callers can
    /// `match` on it.
    pub fn choice(&self, spec: &'static KeySpec) -> Result<&'static str> {
        let KeyKind::Choice { default, options } = spec.kind else { kind_bug(spec, "choice") };
        let Some((v, path)) = self.lookup(spec.path, Mode::Consume)? else {
            return Ok(default);
        };
        if let toml::Value::String(s) = v {
            if let Some(o) = options.iter().find(|o| **o == s.as_str()) {
                return Ok(o);
            }
            if let Some(near) = closest(s, options.iter().copied()) {
                let expected = format!("one of {} (did you mean {near:?}?)", quoted_list(options));
                return Err(ConfigError::invalid(path, show_value(v), expected));
            }
        }
        Err(ConfigError::invalid(path, show_value(v), spec.expected()))
    }

    /// A string.
    pub fn string(&self, spec: &'static KeySpec) -> Result<String> {
        let KeyKind::Str { default } = spec.kind else { kind_bug(spec, "string") };
        match self.lookup(spec.path, Mode::Consume)? {
            None => Ok(default.to_string()),
            Some((toml::Value::String(s), _)) => Ok(s.clone()),
            Some((v, path)) => Err(ConfigError::invalid(path, show_value(v), spec.expected())),
        }
    }

    /// An array of finite reals (integers accepted). A bad element is reported with its index,
    /// e.g. `wheels.radii[2]`.
    pub fn real_array(&self, spec: &'static KeySpec) -> Result<Vec<f64>> {
        let KeyKind::RealArray { default } = spec.kind else { kind_bug(spec, "real_array") };
        match self.lookup(spec.path, Mode::Consume)? {
            None => Ok(default.to_vec()),
            Some((toml::Value::Array(items), path)) => items
                .iter()
                .enumerate()
                .map(|(i, item)| match as_number(item) {
                    Some(x) if x.is_finite() => Ok(x),
                    _ => {
                        let unit = if spec.unit.is_empty() { String::new() } else { format!(" ({})", spec.unit) };
                        Err(ConfigError::invalid(
                            format!("{path}[{i}]"),
                            show_value(item),
                            format!("a finite number{unit}"),
                        ))
                    }
                })
                .collect(),
            Some((v, path)) => Err(ConfigError::invalid(path, show_value(v), spec.expected())),
        }
    }

    /// The elements of an array of tables (`[[ruler]]`), one child reader each, whose keys
    /// resolve to `ruler[0].…`, `ruler[1].…`. Absent means no elements.
    pub fn tables(&self, spec: &'static KeySpec) -> Result<Vec<Reader>> {
        let KeyKind::Table = spec.kind else { kind_bug(spec, "tables") };
        match self.lookup(spec.path, Mode::Enter)? {
            None => Ok(Vec::new()),
            Some((toml::Value::Array(items), path)) => items
                .iter()
                .enumerate()
                .map(|(i, item)| match item {
                    toml::Value::Table(t) => Ok(Reader {
                        table: t.clone(),
                        prefix: format!("{path}[{i}]."),
                        spec_prefix: format!("{}[].", spec.path),
                        track: Rc::clone(&self.track),
                    }),
                    other => Err(ConfigError::invalid(format!("{path}[{i}]"), show_value(other), "a table")),
                })
                .collect(),
            Some((v, path)) => Err(ConfigError::invalid(path, show_value(v), spec.expected())),
        }
    }

    /// A reader for the sub-table `name` (relative to this reader, may be dotted). An absent
    /// sub-table reads as empty, so every key takes its default.
    pub fn sub(&self, name: &str) -> Result<Reader> {
        let spec_path = format!("{}{name}", self.spec_prefix);
        self.track.borrow_mut().known.insert(spec_path.clone());
        let table = match self.walk(name, Mode::Enter)? {
            None => toml::Table::new(),
            Some((toml::Value::Table(t), _)) => t.clone(),
            Some((v, path)) => return Err(ConfigError::invalid(path, show_value(v), "a table")),
        };
        Ok(Reader {
            table,
            prefix: format!("{}{name}.", self.prefix),
            spec_prefix: spec_path + ".",
            track: Rc::clone(&self.track),
        })
    }

    /// The raw value of a key, for shapes no typed method covers; counts as read.
    pub fn raw(&self, spec: &'static KeySpec) -> Result<Option<toml::Value>> {
        Ok(self.lookup(spec.path, Mode::Consume)?.map(|(v, _)| v.clone()))
    }

    /// Whether the key `key` (dotted, relative to this reader) is present. Does not count as
    /// reading it.
    pub fn has(&self, key: &str) -> bool {
        self.peek(key).is_some()
    }

    /// Whether `spec`'s key is present. Does not count as reading it.
    pub fn is_set(&self, spec: &'static KeySpec) -> bool {
        self.peek(self.relative(spec.path)).is_some()
    }

    /// Fails with [`ConfigError::Missing`] if `spec`'s key is absent (for keys with no
    /// sensible default, e.g. at least one `[[ruler]]`).
    pub fn require(&self, spec: &'static KeySpec) -> Result<()> {
        self.track.borrow_mut().known.insert(spec.path.to_string());
        if self.is_set(spec) { Ok(()) } else { Err(ConfigError::Missing { path: self.path_of(spec) }) }
    }

    /// Registers keys that are valid here but not read in this configuration (e.g. the keys of
    /// another course kind), so that typos of them still get a suggestion.
    pub fn declare(&self, specs: &[&'static KeySpec]) {
        let mut track = self.track.borrow_mut();
        track.known.extend(specs.iter().map(|s| s.path.to_string()));
    }

    /// An [`ConfigError::InvalidValue`] for `spec` at its concrete path, for checks a section
    /// makes itself (e.g. `wheel_radius` must be below `platform_radius`).
    pub fn invalid(&self, spec: &KeySpec, value: impl fmt::Display, expected: impl Into<String>) -> ConfigError {
        ConfigError::invalid(self.path_of(spec), value.to_string(), expected)
    }

    /// Checks that every key under this reader was read by this reader or one of its
    /// children; the first one that was not is an [`ConfigError::UnknownKey`], with a
    /// suggestion among the keys known at the same level.
    pub fn finish(self) -> Result<()> {
        let track = self.track.borrow();
        check_all_read(&self.table, &self.prefix, &track)
    }

    // The spec's path relative to this reader.
    fn relative<'s>(&self, spec_path: &'s str) -> &'s str {
        let rel = spec_path
            .strip_prefix(self.spec_prefix.as_str())
            .unwrap_or_else(|| panic!("config bug: spec `{spec_path}` read from the reader of `{}`", self.prefix));
        assert!(
            !rel.contains("[]"),
            "config bug: `{spec_path}` is inside an array of tables; read it from a child \
             reader given by Reader::tables"
        );
        rel
    }

    fn lookup(&self, spec_path: &str, mode: Mode) -> Result<Option<(&toml::Value, String)>> {
        let rel = self.relative(spec_path);
        self.track.borrow_mut().known.insert(spec_path.to_string());
        self.walk(rel, mode)
    }

    /// Follows the dotted `rel` from this reader's table, marking intermediate tables as
    /// entered and the final key as `mode` says.
    fn walk(&self, rel: &str, mode: Mode) -> Result<Option<(&toml::Value, String)>> {
        let mut track = self.track.borrow_mut();
        let mut table = &self.table;
        let mut path = self.prefix.clone();
        let mut segs = rel.split('.').peekable();
        while let Some(seg) = segs.next() {
            path.push_str(seg);
            let Some(value) = table.get(seg) else {
                return Ok(None);
            };
            match (segs.peek(), value) {
                (None, _) => {
                    match mode {
                        Mode::Consume => track.consumed.insert(path.clone()),
                        Mode::Enter => track.entered.insert(path.clone()),
                    };
                    return Ok(Some((value, path)));
                }
                (Some(_), toml::Value::Table(t)) => {
                    track.entered.insert(path.clone());
                    path.push('.');
                    table = t;
                }
                (Some(next), other) => {
                    return Err(ConfigError::invalid(
                        path,
                        show_value(other),
                        format!("a table (containing `{next}`)"),
                    ));
                }
            }
        }
        Ok(None)
    }

    fn peek(&self, rel: &str) -> Option<&toml::Value> {
        let mut table = &self.table;
        let mut segs = rel.split('.').peekable();
        while let Some(seg) = segs.next() {
            let value = table.get(seg)?;
            if segs.peek().is_none() {
                return Some(value);
            }
            table = value.as_table()?;
        }
        None
    }
}

fn kind_bug(spec: &KeySpec, method: &str) -> ! {
    panic!("config bug: `{}` is declared as {:?} but read with Reader::{method}", spec.path, spec.kind)
}

fn check_real(v: &toml::Value, path: String, spec: &KeySpec) -> Result<f64> {
    let range = spec.range().expect("checked by the caller");
    match as_number(v) {
        Some(x) if range.contains(x) => Ok(x),
        None if v.is_table() && spec.is_randomizable() => Err(ConfigError::invalid(
            path,
            show_value(v),
            format!("{} (a fixed value; this key is not randomized here)", spec.expected()),
        )),
        _ => Err(ConfigError::invalid(path, show_value(v), spec.expected())),
    }
}

fn check_all_read(table: &toml::Table, prefix: &str, track: &Tracking) -> Result<()> {
    for (key, value) in table {
        let path = format!("{prefix}{key}");
        if track.consumed.contains(&path) {
            continue;
        }
        if track.entered.contains(&path) {
            match value {
                toml::Value::Table(t) => {
                    check_all_read(t, &format!("{path}."), track)?;
                    continue;
                }
                toml::Value::Array(items) => {
                    for (i, item) in items.iter().enumerate() {
                        if let toml::Value::Table(t) = item {
                            check_all_read(t, &format!("{path}[{i}]."), track)?;
                        }
                    }
                    continue;
                }
                _ => {}
            }
        }
        return Err(ConfigError::UnknownKey { suggestion: suggest(&path, track), path });
    }
    Ok(())
}

/// The closest known key at the same level as the concrete `path`, as a concrete path.
fn suggest(path: &str, track: &Tracking) -> Option<String> {
    let (parent, word) = match path.rfind('.') {
        Some(i) => (&path[..=i], &path[i + 1..]),
        None => ("", path),
    };
    let level = spec_form(parent);
    let candidates: BTreeSet<&str> = track
        .known
        .iter()
        .filter_map(|k| k.strip_prefix(level.as_str()))
        .filter_map(|rest| rest.split('.').next())
        .map(|seg| seg.strip_suffix("[]").unwrap_or(seg))
        .filter(|seg| !seg.is_empty())
        .collect();
    closest(word, candidates).map(|s| format!("{parent}{s}"))
}

/// `ruler[1].x` -> `ruler[].x`: a concrete path in the form specs use.
fn spec_form(concrete: &str) -> String {
    let mut out = String::with_capacity(concrete.len());
    let mut chars = concrete.chars().peekable();
    while let Some(c) = chars.next() {
        out.push(c);
        if c == '[' {
            while chars.peek().is_some_and(|d| d.is_ascii_digit()) {
                chars.next();
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{Range, parse_toml};

    const MASS: KeySpec =
        KeySpec::real("robot.platform_mass", 7.0, Range::positive()).randomizable().unit("kg").doc("Platform mass.");
    const RADIUS: KeySpec = KeySpec::real("robot.wheel_radius", 0.05, Range::positive()).unit("m").doc("Wheel radius.");
    const OFFSET: KeySpec = KeySpec::real("robot.com_offset", f64::NAN, Range::any())
        .unit("m")
        .doc("Optional offset of the centre of mass.");
    const GAIN: KeySpec = KeySpec::real("motor.gain", 0.5, Range::closed_open(0.0, 1.0)).doc("Gain.");
    const RULER: KeySpec = KeySpec::table("ruler").doc("Line sensors.");
    const DISTANCE: KeySpec = KeySpec::real("ruler[].distance", 0.1, Range::positive())
        .randomizable()
        .unit("m")
        .doc("Distance ahead of the axle.");
    const SENSORS: KeySpec = KeySpec::int("ruler[].sensors", 8, 1, 64).doc("Sensor count.");
    const KIND: KeySpec = KeySpec::choice("course.kind", "line", &["line", "oval", "figure8"]).doc("Course shape.");
    const RADIUS_OVAL: KeySpec = KeySpec::real("course.radius", 1.0, Range::positive()).doc("Oval radius.");
    const NAME: KeySpec = KeySpec::string("task.name", "follow").doc("Task name.");
    const LOST: KeySpec = KeySpec::bool("task.terminate_on_line_lost", true).doc("Terminate.");
    const HORIZON: KeySpec = KeySpec::int("task.horizon", 1000, 1, i64::MAX).doc("Steps.");
    const WEIGHTS: KeySpec = KeySpec::real_array("task.weights", &[1.0, 0.5]).doc("Reward weights.");

    fn reader(src: &str) -> Reader {
        Reader::new(parse_toml(src, "test.toml").unwrap())
    }

    fn read_all(r: &Reader) -> Result<()> {
        r.param(&MASS)?;
        r.real(&RADIUS)?;
        r.opt_real(&OFFSET)?;
        r.real(&GAIN)?;
        for ruler in r.tables(&RULER)? {
            ruler.param(&DISTANCE)?;
            ruler.int(&SENSORS)?;
        }
        if r.choice(&KIND)? == "oval" {
            r.real(&RADIUS_OVAL)?;
        } else {
            r.declare(&[&RADIUS_OVAL]);
        }
        r.string(&NAME)?;
        r.bool(&LOST)?;
        r.int(&HORIZON)?;
        r.real_array(&WEIGHTS)?;
        Ok(())
    }

    fn first_error(src: &str) -> String {
        let r = reader(src);
        match read_all(&r) {
            Err(e) => e.to_string(),
            Ok(()) => r.finish().unwrap_err().to_string(),
        }
    }

    #[test]
    fn defaults_when_absent() {
        let r = reader("");
        assert_eq!(r.param(&MASS).unwrap(), ParamDist::Fixed(7.0));
        assert_eq!(r.real(&RADIUS).unwrap(), 0.05);
        assert_eq!(r.opt_real(&OFFSET).unwrap(), None);
        assert!(r.tables(&RULER).unwrap().is_empty());
        assert_eq!(r.choice(&KIND).unwrap(), "line");
        assert_eq!(r.string(&NAME).unwrap(), "follow");
        assert!(r.bool(&LOST).unwrap());
        assert_eq!(r.int(&HORIZON).unwrap(), 1000);
        assert_eq!(r.real_array(&WEIGHTS).unwrap(), vec![1.0, 0.5]);
        let p = r.randomized(&MASS).unwrap();
        assert!(p.is_fixed() && p.mean_or_value() == 7.0);
        r.finish().unwrap();
    }

    #[test]
    fn reads_a_full_document() {
        let r = reader(
            r#"
            [robot]
            platform_mass = { uniform = [6.5, 7.5] }
            wheel_radius = 1      # an integer where a real is expected
            com_offset = -0.01

            [[ruler]]
            distance = 0.12

            [[ruler]]
            distance = { normal = [0.2, 0.01] }
            sensors = 16

            [course]
            kind = "oval"
            radius = 2.5

            [task]
            name = "race"
            terminate_on_line_lost = false
            horizon = 2e3
            weights = [1, 2.5]
            "#,
        );
        assert_eq!(r.param(&MASS).unwrap(), ParamDist::Uniform { low: 6.5, high: 7.5 });
        assert_eq!(r.real(&RADIUS).unwrap(), 1.0);
        assert_eq!(r.opt_real(&OFFSET).unwrap(), Some(-0.01));
        let rulers = r.tables(&RULER).unwrap();
        assert_eq!(rulers.len(), 2);
        assert_eq!(rulers[1].prefix(), "ruler[1].");
        assert_eq!(rulers[1].path_of(&DISTANCE), "ruler[1].distance");
        assert_eq!(rulers[0].param(&DISTANCE).unwrap(), ParamDist::Fixed(0.12));
        assert_eq!(rulers[0].int(&SENSORS).unwrap(), 8);
        assert!(!rulers[1].param(&DISTANCE).unwrap().is_fixed());
        assert_eq!(rulers[1].int(&SENSORS).unwrap(), 16);
        assert_eq!(r.choice(&KIND).unwrap(), "oval");
        assert_eq!(r.real(&RADIUS_OVAL).unwrap(), 2.5);
        assert_eq!(r.string(&NAME).unwrap(), "race");
        assert!(!r.bool(&LOST).unwrap());
        assert_eq!(r.int(&HORIZON).unwrap(), 2000);
        assert_eq!(r.real_array(&WEIGHTS).unwrap(), vec![1.0, 2.5]);
        // Reading twice is allowed.
        assert_eq!(r.real(&RADIUS).unwrap(), 1.0);
        assert!(r.has("robot.wheel_radius") && !r.has("robot.nothing"));
        assert!(r.is_set(&MASS) && !r.is_set(&GAIN));
        drop(rulers);
        r.finish().unwrap();
    }

    #[test]
    fn reader_from_borrowed_table() {
        let t = parse_toml("robot.wheel_radius = 0.2", "t").unwrap();
        let r = Reader::new(&t);
        assert_eq!(r.real(&RADIUS).unwrap(), 0.2);
        r.finish().unwrap();
        let r: Reader = t.into();
        assert_eq!(r.real(&RADIUS).unwrap(), 0.2);
    }

    #[test]
    fn sub_readers_share_tracking() {
        let r = reader("[robot]\nwheel_radius = 0.1\nplatform_mas = 3\n");
        let robot = r.sub("robot").unwrap();
        assert_eq!(robot.prefix(), "robot.");
        assert_eq!(robot.real(&RADIUS).unwrap(), 0.1);
        assert_eq!(robot.param(&MASS).unwrap(), ParamDist::Fixed(7.0));
        let e = r.finish().unwrap_err();
        assert_eq!(
            e,
            ConfigError::UnknownKey {
                path: "robot.platform_mas".into(),
                suggestion: Some("robot.platform_mass".into())
            }
        );
        let r = reader("robot = 3");
        assert_eq!(r.sub("robot").unwrap_err().to_string(), "robot: expected a table, got 3");
        let empty = reader("").sub("motor").unwrap();
        assert_eq!(empty.real(&GAIN).unwrap(), 0.5);
    }

    #[test]
    fn invalid_values_name_the_path() {
        let cases = [
            ("robot.platform_mass = -3", "robot.platform_mass: expected a number > 0 (kg), got -3"),
            ("robot.wheel_radius = \"5cm\"", "robot.wheel_radius: expected a number > 0 (m), got \"5cm\""),
            (
                "robot.wheel_radius = { uniform = [0.04, 0.06] }",
                "robot.wheel_radius: expected a number > 0 (m), got { uniform = [0.04, 0.06] }",
            ),
            ("robot.wheel_radius = nan", "robot.wheel_radius: expected a number > 0 (m), got nan"),
            ("robot.com_offset = inf", "robot.com_offset: expected a finite number (m), got inf"),
            ("motor.gain = 1.0", "motor.gain: expected a number in [0, 1), got 1.0"),
            ("motor.gain = -0.0001", "motor.gain: expected a number in [0, 1), got -0.0001"),
            ("robot = 5", "robot: expected a table (containing `platform_mass`), got 5"),
            ("[[ruler]]\ndistance = 0\n", "ruler[0].distance: expected a number > 0 (m), got 0"),
            ("[[ruler]]\n[[ruler]]\nsensors = 65\n", "ruler[1].sensors: expected an integer in [1, 64], got 65"),
            ("[[ruler]]\nsensors = 2.5\n", "ruler[0].sensors: expected an integer in [1, 64], got 2.5"),
            ("[ruler]\ndistance = 0.1\n", "ruler: expected an array of tables (`[[ruler]]`), got { distance = 0.1 }"),
            ("ruler = [1, 2]", "ruler[0]: expected a table, got 1"),
            (
                "course.kind = \"ovl\"",
                "course.kind: expected one of \"line\", \"oval\", \"figure8\" \
                 (did you mean \"oval\"?), got \"ovl\"",
            ),
            ("course.kind = 3", "course.kind: expected one of \"line\", \"oval\", \"figure8\", got 3"),
            ("task.name = 1", "task.name: expected a string, got 1"),
            ("task.terminate_on_line_lost = \"no\"", "task.terminate_on_line_lost: expected true or false, got \"no\""),
            ("task.horizon = 0", "task.horizon: expected an integer >= 1, got 0"),
            ("task.weights = [1, \"x\"]", "task.weights[1]: expected a finite number, got \"x\""),
            ("task.weights = 1", "task.weights: expected an array of finite numbers, got 1"),
        ];
        for (src, msg) in cases {
            assert_eq!(first_error(src), msg, "for {src:?}");
        }
        let e = reader("robot.platform_mass = -3").param(&MASS).unwrap_err();
        assert_eq!(e.path(), Some("robot.platform_mass"));
    }

    #[test]
    fn range_edges_at_read_time() {
        let gain = |v: &str| reader(&format!("motor.gain = {v}")).real(&GAIN);
        assert_eq!(gain("0").unwrap(), 0.0);
        assert_eq!(gain("0.999").unwrap(), 0.999);
        assert!(gain("1").is_err());
        let mass = |v: &str| reader(&format!("robot.platform_mass = {v}")).param(&MASS);
        assert!(mass("0").is_err());
        assert!(mass("1e-12").is_ok());
    }

    #[test]
    fn unknown_keys_get_suggestions() {
        let cases = [
            ("robot.platfrom_mass = 3", "unknown key `robot.platfrom_mass` (did you mean `robot.platform_mass`?)"),
            ("robot.Wheel_Radius = 3", "unknown key `robot.Wheel_Radius` (did you mean `robot.wheel_radius`?)"),
            ("[robott]\nwheel_radius = 3", "unknown key `robott` (did you mean `robot`?)"),
            ("[[rulers]]\ndistance = 3", "unknown key `rulers` (did you mean `ruler`?)"),
            ("[[ruler]]\n[[ruler]]\ndistnce = 3", "unknown key `ruler[1].distnce` (did you mean `ruler[1].distance`?)"),
            // Declared but not read (the course is a line): still suggested.
            ("course.raduis = 3", "unknown key `course.raduis` (did you mean `course.radius`?)"),
            ("something_else = 1", "unknown key `something_else`"),
            (
                "robot.platform_mass = { unifrom = [1, 2] }",
                "unknown key `robot.platform_mass.unifrom` \
                 (did you mean `robot.platform_mass.uniform`?)",
            ),
        ];
        for (src, msg) in cases {
            assert_eq!(first_error(src), msg, "for {src:?}");
        }
        // A key valid for another course kind is unknown here, but not "misspelt".
        assert_eq!(first_error("course.radius = 3"), "unknown key `course.radius`");
    }

    #[test]
    fn missing_and_optional() {
        let r = reader("");
        assert_eq!(r.require(&RULER).unwrap_err(), ConfigError::Missing { path: "ruler".into() });
        assert_eq!(r.real(&OFFSET).unwrap_err().to_string(), "missing required key `robot.com_offset`");
        let r = reader("[[ruler]]\n");
        r.require(&RULER).unwrap();
        let rulers = r.tables(&RULER).unwrap();
        assert_eq!(rulers[0].require(&DISTANCE).unwrap_err().to_string(), "missing required key `ruler[0].distance`");
    }

    #[test]
    fn custom_checks_and_raw() {
        let r = reader("[[ruler]]\ndistance = 0.3\n[extra]\npoints = [[0, 1], [2, 3]]\n");
        let rulers = r.tables(&RULER).unwrap();
        let e = rulers[0].invalid(&DISTANCE, 0.3, "a number < robot.wheel_radius");
        assert_eq!(e.to_string(), "ruler[0].distance: expected a number < robot.wheel_radius, got 0.3");
        const POINTS: KeySpec = KeySpec::table("extra.points").doc("Polyline.");
        let raw = r.raw(&POINTS).unwrap().unwrap();
        assert_eq!(raw.as_array().unwrap().len(), 2);
        rulers[0].real(&DISTANCE).unwrap();
        r.finish().unwrap();
    }

    #[test]
    #[should_panic(expected = "declared as Int")]
    fn reading_with_the_wrong_method_is_a_bug() {
        let _ = reader("").real(&HORIZON);
    }

    #[test]
    #[should_panic(expected = "read it from a child reader")]
    fn array_element_specs_need_a_child_reader() {
        let _ = reader("").real(&DISTANCE);
    }

    #[test]
    fn spec_form_strips_indices() {
        assert_eq!(spec_form("ruler[12].distance"), "ruler[].distance");
        assert_eq!(spec_form("a[0].b[3]."), "a[].b[].");
        assert_eq!(spec_form("plain.key"), "plain.key");
    }
}
