//! Getting a TOML table from text, a file, and dotted-key overrides.

use std::fmt;
use std::path::Path;

use super::error::show_value;
use super::{ConfigError, Result};

/// Parses TOML text; `source_name` (a file name, `"<string>"`...) prefixes syntax errors,
/// which carry toml's line, column and excerpt.
pub fn parse_toml(text: &str, source_name: &str) -> Result<toml::Table> {
    text.parse::<toml::Table>().map_err(|e| ConfigError::Parse {
        source_name: source_name.to_string(),
        message: e.to_string().trim_end().to_string(),
    })
}

/// Reads and parses a TOML file.
pub fn load_file(path: &Path) -> Result<toml::Table> {
    let name = path.display().to_string();
    let text =
        std::fs::read_to_string(path).map_err(|e| ConfigError::Io { path: name.clone(), message: e.to_string() })?;
    parse_toml(&text, &name)
}

/// Applies dotted-key overrides in order, replacing whole values.
///
/// Keys are dotted paths: `robot.platform_mass`, with array elements as `ruler[0].distance` or
/// `ruler.0.distance`. Missing intermediate tables are created; a value may be any TOML value,
/// including a table (`{ uniform = [1, 2] }`), which replaces what was there rather than being
/// merged into it. An array of tables may grow by one element per override: `ruler[0].distance`
/// when there is no `ruler` creates `[[ruler]]` with that key, and `ruler[1]...` when there is
/// one ruler adds a second (its other keys take their defaults). Walking through a value that
/// is not a table, or indexing further past an array's end, is a [`ConfigError::BadOverride`].
///
/// Either every override applies or, on error, `table` is left unchanged.
pub fn apply_overrides(table: &mut toml::Table, overrides: &[(String, toml::Value)]) -> Result<()> {
    let mut doc = toml::Value::Table(table.clone());
    for (key, value) in overrides {
        let segs = parse_key(key)?;
        set(&mut doc, &segs, "", value.clone())
            .map_err(|reason| ConfigError::BadOverride { key: key.clone(), reason })?;
    }
    let toml::Value::Table(done) = doc else {
        unreachable!("the root stays a table: its last segment is always a key")
    };
    *table = done;
    Ok(())
}

/// Parses a command-line override `key=value`: `robot.platform_mass=9.0`,
/// `task.terminate_on_line_lost=false`, `course.kind="oval"`,
/// `robot.platform_mass={uniform=[6,8]}`. The value is TOML; a bare word that is not valid TOML
/// (`course.kind=oval`) is taken as a string.
pub fn parse_override(s: &str) -> Result<(String, toml::Value)> {
    let bad = |key: &str, reason: String| ConfigError::BadOverride { key: key.to_string(), reason };
    let Some((key, value)) = s.split_once('=') else {
        return Err(bad(s.trim(), "expected `key=value`".into()));
    };
    let (key, value) = (key.trim(), value.trim());
    parse_key(key)?;
    if value.is_empty() {
        return Err(bad(key, "no value after `=`".into()));
    }
    match value.parse::<toml::Value>() {
        Ok(v) => Ok((key.to_string(), v)),
        Err(_) if is_bare_word(value) => Ok((key.to_string(), toml::Value::String(value.into()))),
        Err(e) => Err(bad(key, format!("`{value}` is not a valid TOML value ({})", e.message().trim_end()))),
    }
}

/// Text that was evidently meant as a string: anything not starting like a number, array,
/// inline table or quoted string (those are reported as malformed instead, since silently
/// turning `[1, 2` into a string would only move the error somewhere less clear).
fn is_bare_word(s: &str) -> bool {
    let first = s.chars().next().unwrap_or(' ');
    !(first.is_ascii_digit() || matches!(first, '[' | '{' | '"' | '\'' | '+' | '-'))
}

#[derive(Debug, Clone, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

impl fmt::Display for Seg {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Seg::Key(k) => write!(f, "{k}"),
            Seg::Index(i) => write!(f, "[{i}]"),
        }
    }
}

/// Splits `a.b[1][2].c` into `a`, `b`, `[1]`, `[2]`, `c`.
fn parse_key(key: &str) -> Result<Vec<Seg>> {
    let bad = |reason: String| ConfigError::BadOverride { key: key.to_string(), reason };
    if key.is_empty() {
        return Err(bad("empty key".into()));
    }
    let mut segs = Vec::new();
    for part in key.split('.') {
        let (name, mut rest) = part.split_at(part.find('[').unwrap_or(part.len()));
        if name.is_empty() {
            return Err(bad(format!("empty key segment in `{key}`")));
        }
        segs.push(Seg::Key(name.to_string()));
        while !rest.is_empty() {
            let Some(close) = rest.find(']').filter(|_| rest.starts_with('[')) else {
                return Err(bad(format!("malformed array index in `{part}`")));
            };
            let index = &rest[1..close];
            let i = index.parse::<usize>().map_err(|_| bad(format!("`{index}` is not an array index")))?;
            segs.push(Seg::Index(i));
            rest = &rest[close + 1..];
        }
    }
    Ok(segs)
}

fn join(walked: &str, seg: &Seg) -> String {
    match seg {
        Seg::Key(k) if walked.is_empty() => k.clone(),
        Seg::Key(k) => format!("{walked}.{k}"),
        Seg::Index(i) => format!("{walked}[{i}]"),
    }
}

/// A numeric key segment (`ruler.0.distance`) doubles as an index when it meets an array.
fn as_index(seg: &Seg) -> Option<usize> {
    match seg {
        Seg::Index(i) => Some(*i),
        Seg::Key(k) => k.parse().ok(),
    }
}

fn type_name(v: &toml::Value) -> &'static str {
    match v {
        toml::Value::String(_) => "a string",
        toml::Value::Integer(_) => "an integer",
        toml::Value::Float(_) => "a number",
        toml::Value::Boolean(_) => "a boolean",
        toml::Value::Datetime(_) => "a date-time",
        toml::Value::Array(_) => "an array",
        toml::Value::Table(_) => "a table",
    }
}

/// Sets `value` at `segs` below `cur` (reached through `walked`); errors are the reason.
fn set(cur: &mut toml::Value, segs: &[Seg], walked: &str, value: toml::Value) -> std::result::Result<(), String> {
    let (seg, rest) = segs.split_first().expect("parse_key never yields an empty key");
    let here = join(walked, seg);
    match cur {
        toml::Value::Table(t) => {
            let name = match seg {
                Seg::Key(k) => k,
                Seg::Index(i) => {
                    return Err(format!("`{walked}` is a table, not an array, so it has no [{i}]"));
                }
            };
            if rest.is_empty() {
                t.insert(name.clone(), value);
                return Ok(());
            }
            if !t.contains_key(name) {
                // Tables are created on the way, and an absent array of tables may start with
                // its element 0 (the other keys of the element take their defaults).
                let created = match as_index(&rest[0]) {
                    Some(0) if rest.len() > 1 => toml::Value::Array(Vec::new()),
                    Some(i) => {
                        return Err(format!(
                            "`{here}` is not set, so it has no element {i}; an override can add element 0"
                        ));
                    }
                    None => toml::Value::Table(toml::Table::new()),
                };
                t.insert(name.clone(), created);
            }
            set(t.get_mut(name).expect("just ensured"), rest, &here, value)
        }
        toml::Value::Array(items) => {
            let Some(i) = as_index(seg) else {
                return Err(format!("`{walked}` is an array; select an element, e.g. `{walked}[0].{seg}`"));
            };
            let len = items.len();
            if i == len && !rest.is_empty() && items.iter().all(|v| v.is_table()) {
                // The next element of an array of tables.
                items.push(toml::Value::Table(toml::Table::new()));
            }
            let Some(item) = items.get_mut(i) else {
                return Err(format!(
                    "`{walked}` has {len} element{}, so index {i} is past its end; an override can add element {len}",
                    if len == 1 { "" } else { "s" }
                ));
            };
            let here = format!("{walked}[{i}]");
            if rest.is_empty() {
                *item = value;
                Ok(())
            } else {
                set(item, rest, &here, value)
            }
        }
        other => Err(format!(
            "`{walked}` is {} ({}), not a table, so it has no key `{seg}`",
            type_name(other),
            show_value(other)
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(src: &str) -> toml::Table {
        parse_toml(src, "test.toml").unwrap()
    }

    fn ov(pairs: &[&str]) -> Vec<(String, toml::Value)> {
        pairs.iter().map(|s| parse_override(s).unwrap()).collect()
    }

    #[test]
    fn syntax_errors_carry_position() {
        let e = parse_toml("[robot]\nplatform_mass = = 3\n", "scenario.toml").unwrap_err();
        let ConfigError::Parse { source_name, message } = &e else { panic!("{e:?}") };
        assert_eq!(source_name, "scenario.toml");
        assert!(message.contains("line 2, column"), "{message}");
        assert!(e.to_string().starts_with("scenario.toml: TOML parse error at line 2"));
        assert_eq!(e.path(), None);
    }

    #[test]
    fn missing_file_is_io_error() {
        let e = load_file(Path::new("/nonexistent/wheelgym/scenario.toml")).unwrap_err();
        assert!(matches!(&e, ConfigError::Io { path, .. } if path == "/nonexistent/wheelgym/scenario.toml"));
        assert!(e.to_string().starts_with("cannot read `/nonexistent/wheelgym/scenario.toml`: "));
    }

    #[test]
    fn load_file_reads_toml() {
        let dir = std::env::temp_dir().join(format!("wheelgym-config-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("s.toml");
        std::fs::write(&p, "[robot]\nplatform_mass = 9\n").unwrap();
        let t = load_file(&p).unwrap();
        assert_eq!(t["robot"]["platform_mass"].as_integer(), Some(9));
        std::fs::write(&p, "robot = [\n").unwrap();
        let e = load_file(&p).unwrap_err();
        assert!(matches!(&e, ConfigError::Parse { source_name, .. } if source_name.ends_with("s.toml")));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn parse_override_values() {
        let (k, v) = parse_override("robot.platform_mass=9.0").unwrap();
        assert_eq!((k.as_str(), v), ("robot.platform_mass", toml::Value::Float(9.0)));
        let (_, v) = parse_override("task.terminate_on_line_lost = false").unwrap();
        assert_eq!(v, toml::Value::Boolean(false));
        let (_, v) = parse_override("course.kind=\"oval\"").unwrap();
        assert_eq!(v, toml::Value::String("oval".into()));
        let (_, v) = parse_override("course.kind=oval").unwrap();
        assert_eq!(v, toml::Value::String("oval".into()));
        let (_, v) = parse_override("task.horizon=500").unwrap();
        assert_eq!(v, toml::Value::Integer(500));
        let (_, v) = parse_override("robot.platform_mass={uniform=[6, 8]}").unwrap();
        assert_eq!(v.to_string(), table("x = { uniform = [6, 8] }")["x"].to_string());
        let (_, v) = parse_override("task.weights=[1, 2.5]").unwrap();
        assert_eq!(v.as_array().unwrap().len(), 2);
        let (_, v) = parse_override("course.file=courses/oval.toml").unwrap();
        assert_eq!(v, toml::Value::String("courses/oval.toml".into()));
    }

    #[test]
    fn parse_override_errors() {
        let msg = |s: &str| parse_override(s).unwrap_err().to_string();
        assert_eq!(msg("robot.platform_mass"), "bad override `robot.platform_mass`: expected `key=value`");
        assert_eq!(msg("robot.platform_mass="), "bad override `robot.platform_mass`: no value after `=`");
        assert_eq!(msg("=3"), "bad override ``: empty key");
        assert_eq!(msg("robot..mass=3"), "bad override `robot..mass`: empty key segment in `robot..mass`");
        assert_eq!(msg("ruler[x].distance=3"), "bad override `ruler[x].distance`: `x` is not an array index");
        assert_eq!(msg("ruler[0.distance=3"), "bad override `ruler[0.distance`: malformed array index in `ruler[0`");
        assert!(
            msg("task.weights=[1, 2").starts_with("bad override `task.weights`: `[1, 2` is not a valid TOML value")
        );
        assert!(
            msg("robot.platform_mass=9.0.1")
                .starts_with("bad override `robot.platform_mass`: `9.0.1` is not a valid TOML value")
        );
    }

    #[test]
    fn overrides_create_nested_tables() {
        let mut t = table("[robot]\nplatform_mass = 7.0\n");
        apply_overrides(&mut t, &ov(&["robot.platform_mass=9", "motor.pid.kp=2.5", "seed=3"])).unwrap();
        assert_eq!(t["robot"]["platform_mass"].as_integer(), Some(9));
        assert_eq!(t["motor"]["pid"]["kp"].as_float(), Some(2.5));
        assert_eq!(t["seed"].as_integer(), Some(3));
    }

    #[test]
    fn overrides_replace_with_tables() {
        let mut t = table("[robot]\nplatform_mass = { normal = [7, 1] }\n");
        let mut dist = toml::Table::new();
        dist.insert("uniform".into(), toml::Value::Array(vec![toml::Value::Integer(1), toml::Value::Integer(2)]));
        apply_overrides(&mut t, &[("robot.platform_mass".into(), toml::Value::Table(dist))]).unwrap();
        // Replaced, not merged: `normal` is gone.
        assert_eq!(show_value(&t["robot"]["platform_mass"]), "{ uniform = [1, 2] }");
    }

    #[test]
    fn overrides_index_arrays_both_ways() {
        let src = "[[ruler]]\ndistance = 0.1\n[[ruler]]\ndistance = 0.2\n";
        let mut t = table(src);
        apply_overrides(&mut t, &ov(&["ruler[0].distance=0.5", "ruler.1.distance=0.6", "ruler[1].sensors=4"])).unwrap();
        let rulers = t["ruler"].as_array().unwrap();
        assert_eq!(rulers[0]["distance"].as_float(), Some(0.5));
        assert_eq!(rulers[1]["distance"].as_float(), Some(0.6));
        assert_eq!(rulers[1]["sensors"].as_integer(), Some(4));
        let mut t = table("task.weights = [1, 2, 3]\nm = [[1, 2], [3, 4]]\n");
        apply_overrides(&mut t, &ov(&["task.weights[2]=9", "m[1][0]=7", "m.0.1=8"])).unwrap();
        assert_eq!(t["task"]["weights"][2].as_integer(), Some(9));
        assert_eq!(t["m"][1][0].as_integer(), Some(7));
        assert_eq!(t["m"][0][1].as_integer(), Some(8));
    }

    #[test]
    fn bad_overrides_say_why() {
        let src = "[robot]\nplatform_mass = 7.0\n[[ruler]]\ndistance = 0.1\n";
        let cases = [
            (
                "robot.platform_mass.x=1",
                "bad override `robot.platform_mass.x`: `robot.platform_mass` is a number (7.0), \
                 not a table, so it has no key `x`",
            ),
            (
                "ruler[2].distance=0.3",
                "bad override `ruler[2].distance`: `ruler` has 1 element, so index 2 is past its end; \
                 an override can add element 1",
            ),
            (
                "ruler.3.distance=0.3",
                "bad override `ruler.3.distance`: `ruler` has 1 element, so index 3 is past its end; \
                 an override can add element 1",
            ),
            (
                "ruler.distance=0.3",
                "bad override `ruler.distance`: `ruler` is an array; select an element, \
                 e.g. `ruler[0].distance`",
            ),
            (
                "robot[0].platform_mass=1",
                "bad override `robot[0].platform_mass`: `robot` is a table, not an array, so it has no [0]",
            ),
            (
                "wheels[1].radius=1",
                "bad override `wheels[1].radius`: `wheels` is not set, so it has no element 1; \
                 an override can add element 0",
            ),
        ];
        for (s, msg) in cases {
            let mut t = table(src);
            let before = t.clone();
            let e = apply_overrides(&mut t, &ov(&["robot.wheel_radius=0.1", s])).unwrap_err();
            assert_eq!(e.to_string(), msg);
            assert!(matches!(e, ConfigError::BadOverride { .. }));
            // All or nothing: the first, valid override was not applied either.
            assert_eq!(t, before);
        }
    }

    #[test]
    fn overrides_grow_arrays_of_tables_by_one() {
        let mut t = table("[robot]\nplatform_mass = 7.0\n");
        apply_overrides(&mut t, &ov(&["ruler[0].noise_std=0.002", "ruler[1].distance=0.05"])).unwrap();
        let rulers = t["ruler"].as_array().unwrap();
        assert_eq!(rulers.len(), 2);
        assert_eq!(rulers[0]["noise_std"].as_float(), Some(0.002));
        assert_eq!(rulers[1]["distance"].as_float(), Some(0.05));
    }
}
