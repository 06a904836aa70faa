//! The one error type of configuration loading.
//!
//! Every message names the dotted key path the user has to fix, the value that was given and what
//! was expected, because a scenario file is typically edited by someone who has not read the
//! section's source code.

/// Everything that can go wrong while reading, overriding or validating a configuration.
///
/// Messages are written for the person who edits the scenario file, for example
/// `robot.platform_mass: expected a number > 0 (kg), got -3` or
/// ``unknown key `robot.platfrom_mass` (did you mean `robot.platform_mass`?)``.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The text is not valid TOML.
    #[error("{source_name}: {message}")]
    Parse {
        /// Where the text came from (a file name, `"<overrides>"`, ...).
        source_name: String,
        /// toml's description of the problem, including line and column.
        message: String,
    },

    /// A configuration file could not be read.
    #[error("cannot read `{path}`: {message}")]
    Io {
        /// The file system path that was tried.
        path: String,
        /// The operating system's explanation.
        message: String,
    },

    /// A key is present but nothing reads it (usually a typo).
    #[error("unknown key `{path}`{}", did_you_mean(suggestion))]
    UnknownKey {
        /// Full dotted path of the offending key, e.g. `ruler[1].distnce`.
        path: String,
        /// Full dotted path of the closest known key, if one is close enough.
        suggestion: Option<String>,
    },

    /// A key has a value of the wrong type or outside its range.
    #[error("{path}: expected {expected}, got {value}")]
    InvalidValue {
        /// Full dotted path of the key.
        path: String,
        /// The value as given, in TOML syntax.
        value: String,
        /// What would have been accepted, e.g. `a number > 0 (kg)`.
        expected: String,
    },

    /// A key without a usable default is absent.
    #[error("missing required key `{path}`")]
    Missing {
        /// Full dotted path of the key.
        path: String,
    },

    /// An override (`key=value` or a dotted-key dictionary entry) cannot be applied.
    #[error("bad override `{key}`: {reason}")]
    BadOverride {
        /// The override key exactly as given.
        key: String,
        /// Why it cannot be applied.
        reason: String,
    },
}

impl ConfigError {
    /// The dotted key path the error is about, if it is about one key.
    ///
    /// `Parse` and `Io` are about a whole document and return `None`; for `BadOverride` this is
    /// the override key as given.
    pub fn path(&self) -> Option<&str> {
        match self {
            ConfigError::Parse { .. } | ConfigError::Io { .. } => None,
            ConfigError::UnknownKey { path, .. }
            | ConfigError::InvalidValue { path, .. }
            | ConfigError::Missing { path } => Some(path),
            ConfigError::BadOverride { key, .. } => Some(key),
        }
    }

    /// Shorthand for an [`ConfigError::InvalidValue`], for checks a section does itself
    /// (e.g. one key must be smaller than another).
    pub fn invalid(path: impl Into<String>, value: impl Into<String>, expected: impl Into<String>) -> Self {
        ConfigError::InvalidValue { path: path.into(), value: value.into(), expected: expected.into() }
    }
}

fn did_you_mean(suggestion: &Option<String>) -> String {
    match suggestion {
        Some(s) => format!(" (did you mean `{s}`?)"),
        None => String::new(),
    }
}

/// Renders a TOML value for an error message: in TOML syntax (so strings keep their quotes and
/// `-3` stays `-3`), shortened so that a huge inline table cannot flood the terminal.
pub(crate) fn show_value(value: &toml::Value) -> String {
    const MAX: usize = 80;
    let text = match value {
        toml::Value::Table(t) => {
            // A table's Display is the multi-line document form; the inline form reads better.
            let inner: Vec<String> = t.iter().map(|(k, v)| format!("{k} = {}", show_value(v))).collect();
            if inner.is_empty() { "{}".to_string() } else { format!("{{ {} }}", inner.join(", ")) }
        }
        other => other.to_string(),
    };
    if text.chars().count() > MAX {
        let cut: String = text.chars().take(MAX - 3).collect();
        format!("{cut}...")
    } else {
        text
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_reads_well() {
        let e = ConfigError::invalid("robot.platform_mass", "-3", "a number > 0 (kg)");
        assert_eq!(e.to_string(), "robot.platform_mass: expected a number > 0 (kg), got -3");
        let e = ConfigError::UnknownKey {
            path: "robot.platfrom_mass".into(),
            suggestion: Some("robot.platform_mass".into()),
        };
        assert_eq!(e.to_string(), "unknown key `robot.platfrom_mass` (did you mean `robot.platform_mass`?)");
        let e = ConfigError::UnknownKey { path: "zzz".into(), suggestion: None };
        assert_eq!(e.to_string(), "unknown key `zzz`");
        let e = ConfigError::Missing { path: "ruler".into() };
        assert_eq!(e.to_string(), "missing required key `ruler`");
        assert_eq!(e.path(), Some("ruler"));
        let e = ConfigError::BadOverride { key: "a.b".into(), reason: "why".into() };
        assert_eq!(e.to_string(), "bad override `a.b`: why");
        assert_eq!(e.path(), Some("a.b"));
        let e = ConfigError::Io { path: "x.toml".into(), message: "No such file".into() };
        assert_eq!(e.to_string(), "cannot read `x.toml`: No such file");
        assert_eq!(e.path(), None);
    }

    #[test]
    fn values_are_shown_in_toml_syntax() {
        assert_eq!(show_value(&toml::Value::Integer(-3)), "-3");
        assert_eq!(show_value(&toml::Value::Float(7.5)), "7.5");
        assert_eq!(show_value(&toml::Value::String("oval".into())), "\"oval\"");
        let t: toml::Table = "x = { uniform = [1, 2] }".parse().unwrap();
        assert_eq!(show_value(&t["x"]), "{ uniform = [1, 2] }");
        let long = toml::Value::String("a".repeat(200));
        assert!(show_value(&long).ends_with("...") && show_value(&long).len() == 80);
    }
}
