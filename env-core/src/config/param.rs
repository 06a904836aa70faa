//! Physical parameters that are either a fixed number or a distribution drawn per env at reset
//! (domain randomization).

use std::fmt;

use rand::Rng;
use rand_distr::StandardNormal;

use super::error::show_value;
use super::spec::{KeySpec, Range, fmt_num};
use super::suggest::closest;
use super::{ConfigError, Result};

/// How many times a normal draw outside the key's range is redrawn before being clamped.
/// Bounded so that a badly placed mean (e.g. on the range's edge with a huge `std`) cannot
/// stall a reset; 64 misses in a row only happen when over ~99 % of the mass is outside.
pub const NORMAL_MAX_TRIES: usize = 64;

/// The four distribution names accepted in a TOML table, in the order they are documented.
const DIST_NAMES: [&str; 4] = ["uniform", "log_uniform", "normal", "choice"];

/// The value of a randomizable parameter: a fixed number or a distribution.
///
/// In TOML: `x = 7.0`, `x = { uniform = [6.5, 7.5] }`, `x = { log_uniform = [1e-3, 1e-1] }`,
/// `x = { normal = [7.0, 0.2] }` or `x = { choice = [6.0, 7.0, 8.0] }`.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamDist {
    /// Always this value; sampling draws nothing from the rng.
    Fixed(f64),
    /// Uniform on `[low, high]`.
    Uniform {
        /// Lower bound.
        low: f64,
        /// Upper bound (`>= low`).
        high: f64,
    },
    /// `exp(U(ln low, ln high))`: uniform in orders of magnitude (friction, noise levels).
    LogUniform {
        /// Lower bound (`> 0`).
        low: f64,
        /// Upper bound (`>= low`).
        high: f64,
    },
    /// Normal, truncated to the key's range by redrawing (at most [`NORMAL_MAX_TRIES`] times,
    /// then clamped into the range).
    Normal {
        /// Mean (must lie in the key's range).
        mean: f64,
        /// Standard deviation (`>= 0`).
        std: f64,
    },
    /// One of the listed values, each equally likely.
    Choice(Vec<f64>),
}

impl ParamDist {
    /// Parses a TOML value (number or one-entry distribution table) and validates it against
    /// `spec`'s range; `path` is the concrete dotted path used in errors.
    pub fn from_toml(value: &toml::Value, path: &str, spec: &KeySpec) -> Result<Self> {
        let dist = match value {
            toml::Value::Integer(i) => ParamDist::Fixed(*i as f64),
            toml::Value::Float(x) => ParamDist::Fixed(*x),
            toml::Value::Table(t) => {
                let mut keys = t.keys();
                let (Some(name), None) = (keys.next(), keys.next()) else {
                    return Err(ConfigError::invalid(
                        path,
                        show_value(value),
                        "a distribution table with exactly one of `uniform`, `log_uniform`, \
                         `normal` or `choice`",
                    ));
                };
                let args = &t[name];
                let numbers = |n: Option<usize>, form: &str| -> Result<Vec<f64>> {
                    let bad = || ConfigError::invalid(path, show_value(value), form);
                    let toml::Value::Array(items) = args else {
                        return Err(bad());
                    };
                    if n.is_some_and(|n| items.len() != n) || items.is_empty() {
                        return Err(bad());
                    }
                    items.iter().map(|v| as_number(v).ok_or_else(bad)).collect()
                };
                match name.as_str() {
                    "uniform" => {
                        let v = numbers(Some(2), "`uniform = [low, high]` (two numbers)")?;
                        ParamDist::Uniform { low: v[0], high: v[1] }
                    }
                    "log_uniform" => {
                        let v = numbers(Some(2), "`log_uniform = [low, high]` (two numbers)")?;
                        ParamDist::LogUniform { low: v[0], high: v[1] }
                    }
                    "normal" => {
                        let v = numbers(Some(2), "`normal = [mean, std]` (two numbers)")?;
                        ParamDist::Normal { mean: v[0], std: v[1] }
                    }
                    "choice" => ParamDist::Choice(numbers(None, "`choice = [v1, v2, ...]` (at least one number)")?),
                    other => {
                        return Err(ConfigError::UnknownKey {
                            path: format!("{path}.{other}"),
                            suggestion: closest(other, DIST_NAMES).map(|s| format!("{path}.{s}")),
                        });
                    }
                }
            }
            _ => {
                return Err(ConfigError::invalid(path, show_value(value), expected_param(spec)));
            }
        };
        // Report the value as the user wrote it (`-3.0` stays `-3.0`), not as re-rendered.
        dist.check(spec).map_err(|expected| ConfigError::invalid(path, show_value(value), expected))?;
        Ok(dist)
    }

    /// Checks that every value the distribution can produce lies in `spec`'s range, that the
    /// parameters are finite and ordered. Useful for distributions built in code.
    pub fn validate(&self, path: &str, spec: &KeySpec) -> Result<()> {
        self.check(spec).map_err(|expected| ConfigError::invalid(path, self.to_string(), expected))
    }

    /// [`validate`](Self::validate) without the path: `Err` is the "expected" text.
    fn check(&self, spec: &KeySpec) -> std::result::Result<(), String> {
        let range = spec.range().unwrap_or(Range::any());
        let unit = if spec.unit.is_empty() { String::new() } else { format!(" ({})", spec.unit) };
        let support = || format!("a distribution whose values are all {}{unit}", range.describe());
        match self {
            ParamDist::Fixed(x) => {
                if !range.contains(*x) {
                    return Err(spec.expected());
                }
            }
            ParamDist::Uniform { low, high } | ParamDist::LogUniform { low, high } => {
                let name = if matches!(self, ParamDist::Uniform { .. }) { "uniform" } else { "log_uniform" };
                if !(low.is_finite() && high.is_finite()) || low > high {
                    return Err(format!("`{name} = [low, high]` with finite low <= high"));
                }
                if name == "log_uniform" && *low <= 0.0 {
                    return Err("`log_uniform = [low, high]` with 0 < low <= high".into());
                }
                // The range is an interval, so both ends inside means the whole support is.
                if !(range.contains(*low) && range.contains(*high)) {
                    return Err(support());
                }
            }
            ParamDist::Normal { mean, std } => {
                if !(std.is_finite() && *std >= 0.0) {
                    return Err("`normal = [mean, std]` with a finite std >= 0".into());
                }
                if !range.contains(*mean) {
                    return Err(format!("a normal distribution whose mean is {}{unit}", range.describe()));
                }
            }
            ParamDist::Choice(values) => {
                if values.is_empty() {
                    return Err("`choice = [v1, v2, ...]` with at least one number".into());
                }
                if !values.iter().all(|v| range.contains(*v)) {
                    return Err(support());
                }
            }
        }
        Ok(())
    }

    /// Draws one value. Deterministic given the rng state; `Fixed` draws nothing, so a
    /// configuration without randomization leaves every rng stream untouched. `range` is the
    /// key's range, used to truncate `Normal`.
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R, range: &Range) -> f64 {
        match self {
            ParamDist::Fixed(x) => *x,
            // Written out instead of rand's `Uniform` so the stream consumption (one u64 per
            // draw) and the formula cannot change with a rand upgrade; the convex combination
            // cannot overflow even for bounds near f64::MAX.
            ParamDist::Uniform { low, high } => lerp(*low, *high, rng.random::<f64>()),
            ParamDist::LogUniform { low, high } => {
                lerp(low.ln(), high.ln(), rng.random::<f64>()).exp().clamp(*low, *high)
            }
            ParamDist::Normal { mean, std } => {
                let mut x = *mean;
                for _ in 0..NORMAL_MAX_TRIES {
                    let z: f64 = rng.sample(StandardNormal);
                    x = mean + std * z;
                    if range.contains(x) {
                        return x;
                    }
                }
                range.nearest_inside(x)
            }
            ParamDist::Choice(values) => values[rng.random_range(0..values.len())],
        }
    }

    /// Whether this is a fixed value.
    pub fn is_fixed(&self) -> bool {
        matches!(self, ParamDist::Fixed(_))
    }

    /// A representative value for docs and analysis: the value itself, or the distribution's
    /// mean (for `Normal` the untruncated mean).
    pub fn mean_or_value(&self) -> f64 {
        match self {
            ParamDist::Fixed(x) => *x,
            ParamDist::Uniform { low, high } => 0.5 * (low + high),
            ParamDist::LogUniform { low, high } => {
                if low == high {
                    *low
                } else {
                    (high - low) / (high.ln() - low.ln())
                }
            }
            ParamDist::Normal { mean, .. } => *mean,
            ParamDist::Choice(values) => values.iter().sum::<f64>() / values.len() as f64,
        }
    }

    /// The distribution's standard deviation (for `Normal` the untruncated one; 0 for a fixed
    /// value): how uncertain a value drawn from it is, for priors.
    pub fn std(&self) -> f64 {
        match self {
            ParamDist::Fixed(_) => 0.0,
            ParamDist::Uniform { low, high } => (high - low) / 12f64.sqrt(),
            ParamDist::LogUniform { low, high } => {
                if low == high {
                    return 0.0;
                }
                // E[x] = (b − a)/ln(b/a), E[x²] = (b² − a²)/(2 ln(b/a)).
                let l = high.ln() - low.ln();
                let m = (high - low) / l;
                ((high * high - low * low) / (2.0 * l) - m * m).max(0.0).sqrt()
            }
            ParamDist::Normal { std, .. } => *std,
            ParamDist::Choice(values) => {
                let m = values.iter().sum::<f64>() / values.len() as f64;
                (values.iter().map(|v| (v - m) * (v - m)).sum::<f64>() / values.len() as f64).sqrt()
            }
        }
    }

    /// Smallest and largest value a draw can take (for `Normal`, the key's range ends).
    pub fn bounds(&self, range: &Range) -> (f64, f64) {
        match self {
            ParamDist::Fixed(x) => (*x, *x),
            ParamDist::Uniform { low, high } | ParamDist::LogUniform { low, high } => (*low, *high),
            ParamDist::Normal { std, mean } if *std == 0.0 => (*mean, *mean),
            ParamDist::Normal { .. } => (range.min, range.max),
            ParamDist::Choice(values) => {
                values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| (lo.min(v), hi.max(v)))
            }
        }
    }

    /// The TOML form, as it would be written in a scenario file.
    pub fn to_toml(&self) -> toml::Value {
        let pair = |name: &str, a: f64, b: f64| {
            let mut t = toml::Table::new();
            t.insert(name.to_string(), toml::Value::Array(vec![toml::Value::Float(a), toml::Value::Float(b)]));
            toml::Value::Table(t)
        };
        match self {
            ParamDist::Fixed(x) => toml::Value::Float(*x),
            ParamDist::Uniform { low, high } => pair("uniform", *low, *high),
            ParamDist::LogUniform { low, high } => pair("log_uniform", *low, *high),
            ParamDist::Normal { mean, std } => pair("normal", *mean, *std),
            ParamDist::Choice(values) => {
                let mut t = toml::Table::new();
                t.insert(
                    "choice".to_string(),
                    toml::Value::Array(values.iter().map(|&v| toml::Value::Float(v)).collect()),
                );
                toml::Value::Table(t)
            }
        }
    }
}

/// TOML-like rendering: `7`, `{ uniform = [6.5, 7.5] }`.
impl fmt::Display for ParamDist {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let list = |v: &[f64]| v.iter().map(|&x| fmt_num(x)).collect::<Vec<_>>().join(", ");
        match self {
            ParamDist::Fixed(x) => write!(f, "{}", fmt_num(*x)),
            ParamDist::Uniform { low, high } => {
                write!(f, "{{ uniform = [{}] }}", list(&[*low, *high]))
            }
            ParamDist::LogUniform { low, high } => {
                write!(f, "{{ log_uniform = [{}] }}", list(&[*low, *high]))
            }
            ParamDist::Normal { mean, std } => {
                write!(f, "{{ normal = [{}] }}", list(&[*mean, *std]))
            }
            ParamDist::Choice(values) => write!(f, "{{ choice = [{}] }}", list(values)),
        }
    }
}

fn lerp(a: f64, b: f64, u: f64) -> f64 {
    (a * (1.0 - u) + b * u).clamp(a, b)
}

pub(crate) fn as_number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(x) => Some(*x),
        _ => None,
    }
}

/// The "expected" text for a randomizable key.
pub(crate) fn expected_param(spec: &KeySpec) -> String {
    format!(
        "{} or a distribution: {{ uniform = [low, high] }}, {{ log_uniform = [low, high] }}, \
         {{ normal = [mean, std] }} or {{ choice = [v1, v2, ...] }}",
        spec.expected()
    )
}

/// A randomizable parameter together with its spec, so it can be sampled without passing the
/// range around: `let mass = cfg.platform_mass.sample(&mut env_rng);` at each reset.
#[derive(Debug, Clone, PartialEq)]
pub struct RandomizedParam {
    /// The key this parameter was read from (gives the range used for truncation).
    pub spec: &'static KeySpec,
    /// Its value or distribution (already validated against `spec`).
    pub dist: ParamDist,
}

impl RandomizedParam {
    /// Pairs `dist` with `spec` after validating it (errors use `spec.path`).
    pub fn new(spec: &'static KeySpec, dist: ParamDist) -> Result<Self> {
        dist.validate(spec.path, spec)?;
        Ok(RandomizedParam { spec, dist })
    }

    /// The spec's default, fixed.
    ///
    /// # Panics
    /// If `spec` is not a `Real` key.
    pub fn default_of(spec: &'static KeySpec) -> Self {
        match spec.kind {
            super::KeyKind::Real { default, .. } => RandomizedParam { spec, dist: ParamDist::Fixed(default) },
            _ => panic!("config bug: `{}` is not a Real key", spec.path),
        }
    }

    /// Draws one value (nothing is drawn if fixed). See [`ParamDist::sample`].
    pub fn sample<R: Rng + ?Sized>(&self, rng: &mut R) -> f64 {
        self.dist.sample(rng, &self.range())
    }

    /// The key's range.
    pub fn range(&self) -> Range {
        self.spec.range().unwrap_or(Range::any())
    }

    /// Whether the value is fixed.
    pub fn is_fixed(&self) -> bool {
        self.dist.is_fixed()
    }

    /// See [`ParamDist::mean_or_value`].
    pub fn mean_or_value(&self) -> f64 {
        self.dist.mean_or_value()
    }

    /// See [`ParamDist::std`].
    pub fn std(&self) -> f64 {
        self.dist.std()
    }
}

/// How far past its default (in magnitude) a robot's physical parameter may go: the models are
/// robots of the paper's scale, and a value a million times out (a typo, an exponent too
/// many) steps to infinities.
pub const PARAM_SCALE_MAX: f64 = 1e6;
/// The scale of a parameter whose default is 0 (frictions, biases).
pub const PARAM_SCALE_FLOOR: f64 = 1e-3;

/// The largest magnitude a draw of `d` takes (a normal's mean plus eight deviations).
fn param_extent(d: &ParamDist) -> f64 {
    match d {
        ParamDist::Normal { mean, std } => mean.abs() + 8.0 * std,
        other => {
            let (lo, hi) = other.bounds(&Range::any());
            lo.abs().max(hi.abs())
        }
    }
}

/// Refuses, naming the key, a physical parameter (or a distribution's reach) more than
/// [`PARAM_SCALE_MAX`] times its default's scale in magnitude.
pub fn check_in_scale(r: &super::Reader, params: &[RandomizedParam]) -> Result<()> {
    for p in params {
        let scale = PARAM_SCALE_MAX * p.spec.default_real().abs().max(PARAM_SCALE_FLOOR);
        if param_extent(&p.dist) > scale {
            return Err(r.invalid(
                p.spec,
                p.dist.to_toml(),
                format!(
                    "values within {PARAM_SCALE_MAX:e} times the default's scale (|x| <= {scale:e} {}): \
                     a robot further out of scale steps to infinities",
                    p.spec.unit
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngCore, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    static MASS: KeySpec =
        KeySpec::real("robot.platform_mass", 7.0, Range::positive()).randomizable().unit("kg").doc("Mass.");
    static FRICTION: KeySpec =
        KeySpec::real("robot.friction", 0.5, Range::closed(0.0, 1.0)).randomizable().doc("Friction coefficient.");

    fn parse(src: &str, spec: &KeySpec) -> Result<ParamDist> {
        let t: toml::Table = format!("x = {src}").parse().unwrap();
        ParamDist::from_toml(&t["x"], spec.path, spec)
    }

    fn err_string(src: &str, spec: &KeySpec) -> String {
        parse(src, spec).unwrap_err().to_string()
    }

    #[test]
    fn parses_every_form() {
        assert_eq!(parse("7", &MASS).unwrap(), ParamDist::Fixed(7.0));
        assert_eq!(parse("7.5", &MASS).unwrap(), ParamDist::Fixed(7.5));
        assert_eq!(parse("{ uniform = [6.5, 7] }", &MASS).unwrap(), ParamDist::Uniform { low: 6.5, high: 7.0 });
        assert_eq!(
            parse("{ log_uniform = [0.1, 10] }", &MASS).unwrap(),
            ParamDist::LogUniform { low: 0.1, high: 10.0 }
        );
        assert_eq!(parse("{ normal = [7, 0.5] }", &MASS).unwrap(), ParamDist::Normal { mean: 7.0, std: 0.5 });
        assert_eq!(parse("{ choice = [6, 7, 8] }", &MASS).unwrap(), ParamDist::Choice(vec![6.0, 7.0, 8.0]));
    }

    #[test]
    fn rejects_bad_distributions_with_path() {
        assert_eq!(err_string("-3", &MASS), "robot.platform_mass: expected a number > 0 (kg), got -3");
        assert_eq!(
            err_string("{ uniform = [-1, 2] }", &MASS),
            "robot.platform_mass: expected a distribution whose values are all > 0 (kg), \
             got { uniform = [-1, 2] }"
        );
        assert_eq!(
            err_string("{ uniform = [2, 1] }", &MASS),
            "robot.platform_mass: expected `uniform = [low, high]` with finite low <= high, \
             got { uniform = [2, 1] }"
        );
        assert_eq!(
            err_string("{ uniform = [1] }", &MASS),
            "robot.platform_mass: expected `uniform = [low, high]` (two numbers), \
             got { uniform = [1] }"
        );
        assert_eq!(
            err_string("{ uniform = [1, \"2\"] }", &MASS),
            "robot.platform_mass: expected `uniform = [low, high]` (two numbers), \
             got { uniform = [1, \"2\"] }"
        );
        assert_eq!(
            err_string("{ log_uniform = [0, 1] }", &FRICTION),
            "robot.friction: expected `log_uniform = [low, high]` with 0 < low <= high, \
             got { log_uniform = [0, 1] }"
        );
        assert_eq!(
            err_string("{ normal = [0.5, -0.1] }", &FRICTION),
            "robot.friction: expected `normal = [mean, std]` with a finite std >= 0, \
             got { normal = [0.5, -0.1] }"
        );
        assert_eq!(
            err_string("{ normal = [1.5, 0.1] }", &FRICTION),
            "robot.friction: expected a normal distribution whose mean is in [0, 1], \
             got { normal = [1.5, 0.1] }"
        );
        assert_eq!(
            err_string("{ choice = [0.2, 1.2] }", &FRICTION),
            "robot.friction: expected a distribution whose values are all in [0, 1], \
             got { choice = [0.2, 1.2] }"
        );
        assert_eq!(
            err_string("{ choice = [] }", &FRICTION),
            "robot.friction: expected `choice = [v1, v2, ...]` (at least one number), \
             got { choice = [] }"
        );
        assert_eq!(
            err_string("{ uniform = [0.1, nan] }", &FRICTION),
            "robot.friction: expected `uniform = [low, high]` with finite low <= high, \
             got { uniform = [0.1, nan] }"
        );
        assert!(
            err_string("{ uniform = [0.1, 0.2], normal = [0.5, 0.1] }", &FRICTION)
                .starts_with("robot.friction: expected a distribution table with exactly one of")
        );
        assert!(err_string("\"heavy\"", &MASS).starts_with(
            "robot.platform_mass: expected a number > 0 (kg) or a distribution: \
                 { uniform = [low, high] }"
        ));
        let e = parse("{ unifrom = [6, 7] }", &MASS).unwrap_err();
        assert_eq!(
            e,
            ConfigError::UnknownKey {
                path: "robot.platform_mass.unifrom".into(),
                suggestion: Some("robot.platform_mass.uniform".into()),
            }
        );
    }

    #[test]
    fn edges_of_the_range_follow_inclusiveness() {
        // [0, 1] is closed: both ends are fine as uniform bounds and choices.
        assert!(parse("{ uniform = [0, 1] }", &FRICTION).is_ok());
        assert!(parse("{ choice = [0, 1] }", &FRICTION).is_ok());
        // (0, inf): zero is excluded.
        assert!(parse("{ uniform = [0, 1] }", &MASS).is_err());
        assert!(parse("{ normal = [0, 1] }", &MASS).is_err());
        assert!(parse("{ uniform = [1e-9, 1] }", &MASS).is_ok());
    }

    #[test]
    fn fixed_draws_nothing() {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let fresh = rng.clone();
        for _ in 0..10 {
            assert_eq!(ParamDist::Fixed(3.0).sample(&mut rng, &Range::any()), 3.0);
        }
        assert_eq!(rng, fresh);
        assert_eq!(rng.next_u64(), fresh.clone().next_u64());
        let p = RandomizedParam::default_of(&MASS);
        assert!(p.is_fixed());
        assert_eq!(p.sample(&mut rng), 7.0);
    }

    #[test]
    fn sampling_is_deterministic_and_in_bounds() {
        let dists = [
            ParamDist::Uniform { low: 6.5, high: 7.5 },
            ParamDist::LogUniform { low: 0.01, high: 100.0 },
            ParamDist::Normal { mean: 0.1, std: 1.0 },
            ParamDist::Choice(vec![1.0, 2.0, 4.0]),
        ];
        let range = Range::positive();
        for d in &dists {
            let draw = |seed| {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                (0..2000).map(|_| d.sample(&mut rng, &range)).collect::<Vec<_>>()
            };
            let a = draw(7);
            assert_eq!(a, draw(7), "{d} not deterministic");
            assert_ne!(a, draw(8), "{d} ignores the seed");
            let (lo, hi) = d.bounds(&range);
            for &x in &a {
                assert!(x >= lo && x <= hi && range.contains(x), "{d}: {x}");
            }
            let mean = a.iter().sum::<f64>() / a.len() as f64;
            if !matches!(d, ParamDist::Normal { .. }) {
                // Normal is truncated here, so its sample mean is not the nominal one.
                let rel = (mean - d.mean_or_value()).abs() / d.mean_or_value();
                assert!(rel < 0.15, "{d}: sample mean {mean}");
            }
        }
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let choices = &dists[3];
        let seen: std::collections::BTreeSet<u64> = (0..200).map(|_| choices.sample(&mut rng, &range) as u64).collect();
        assert_eq!(seen.into_iter().collect::<Vec<_>>(), vec![1, 2, 4]);
    }

    #[test]
    fn normal_truncation_falls_back_to_clamping() {
        // Mean on the edge of an open range with a tiny range width: almost every draw misses.
        let range = Range::open(0.0, 1e-12);
        let d = ParamDist::Normal { mean: 5e-13, std: 1e3 };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for _ in 0..20 {
            let x = d.sample(&mut rng, &range);
            assert!(range.contains(x), "{x}");
        }
        let zero_std = ParamDist::Normal { mean: 2.0, std: 0.0 };
        assert_eq!(zero_std.sample(&mut rng, &Range::positive()), 2.0);
    }

    #[test]
    fn representative_values_and_round_trip() {
        assert_eq!(ParamDist::Fixed(2.0).mean_or_value(), 2.0);
        assert_eq!(ParamDist::Uniform { low: 1.0, high: 3.0 }.mean_or_value(), 2.0);
        let lu = ParamDist::LogUniform { low: 1.0, high: std::f64::consts::E };
        assert!((lu.mean_or_value() - (std::f64::consts::E - 1.0)).abs() < 1e-12);
        assert_eq!(ParamDist::Choice(vec![1.0, 2.0, 6.0]).mean_or_value(), 3.0);
        for src in [
            "7.5",
            "{ uniform = [6.5, 7.5] }",
            "{ log_uniform = [0.5, 8] }",
            "{ normal = [7, 0.5] }",
            "{ choice = [6, 7] }",
        ] {
            let d = parse(src, &MASS).unwrap();
            assert_eq!(ParamDist::from_toml(&d.to_toml(), "x", &MASS).unwrap(), d);
            assert_eq!(d.to_string(), src);
        }
        assert!(RandomizedParam::new(&MASS, ParamDist::Fixed(-1.0)).is_err());
        let p = RandomizedParam::new(&MASS, ParamDist::Fixed(8.0)).unwrap();
        assert_eq!(p.mean_or_value(), 8.0);
        assert_eq!(p.range(), Range::positive());
    }
}
