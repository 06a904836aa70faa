//! Scenario configuration: TOML files, overrides, checked reading and domain randomization.
//!
//! # File format
//!
//! A scenario is a TOML document of sections (`[robot]`, `[motor]`, `[[ruler]]`, `[task]`...).
//! Every key is described once by a `const` [`KeySpec`] (meaning, unit, default, range); the
//! same constants drive loading, error messages and the documentation tables produced by
//! [`markdown_table`]. An absent key takes its default.
//!
//! # Distributions
//!
//! A physical parameter whose spec is *randomizable* may be a fixed number or a distribution,
//! drawn per env at each reset:
//!
//! ```toml
//! [robot]
//! platform_mass = 7.0                          # fixed
//! wheel_radius  = { uniform = [0.045, 0.055] }  # U[low, high]
//! friction      = { log_uniform = [0.1, 1.0] }  # uniform in log space, low > 0
//! inertia       = { normal = [0.02, 0.002] }    # [mean, std], truncated to the key's range
//! payload       = { choice = [0.0, 0.5, 1.0] }  # equally likely values
//! ```
//!
//! Every value a distribution can produce must lie in the key's range (checked at load, see
//! [`ParamDist`]). A fixed value draws nothing from the rng, so a configuration without
//! randomization leaves every random stream untouched.
//!
//! # Overrides
//!
//! Dotted keys replace values after the file is loaded ([`apply_overrides`]), from the command
//! line as `key=value` ([`parse_override`]) or from a dictionary:
//! `robot.platform_mass=9.0`, `ruler[0].distance=0.12` (or `ruler.0.distance=0.12`),
//! `robot.platform_mass={uniform=[8, 10]}`, `course.kind=oval`. A value replaces what was there
//! as a whole (tables are not merged): to change one key, use its full dotted path.
//!
//! # Errors
//!
//! Every problem is refused at load with a [`ConfigError`] naming the dotted path, the value
//! given and what was expected, e.g. `robot.platform_mass: expected a number > 0 (kg), got -3`.
//! Keys that nothing read are reported by [`Reader::finish`] with a suggestion:
//! ``unknown key `robot.platfrom_mass` (did you mean `robot.platform_mass`?)``.
//!
//! # Example
//!
//! ```
//! use env_core::config::{self, ConfigError, KeySpec, Range, RandomizedParam, Reader};
//! use rand::SeedableRng;
//!
//! // A section declares its keys once...
//! const MASS: KeySpec = KeySpec::real("robot.mass", 7.0, Range::positive())
//!     .randomizable()
//!     .unit("kg")
//!     .symbol("m (eq. 1)")
//!     .doc("Mass of the platform.");
//! const WHEELS: KeySpec = KeySpec::int("robot.wheels", 2, 2, 4).doc("Number of wheels.");
//!
//! // ...and reads them.
//! struct Robot {
//!     mass: RandomizedParam,
//!     wheels: i64,
//! }
//! impl Robot {
//!     fn read(r: &Reader) -> config::Result<Robot> {
//!         Ok(Robot { mass: r.randomized(&MASS)?, wheels: r.int(&WHEELS)? })
//!     }
//! }
//!
//! let mut table = config::parse_toml("[robot]\nmass = { uniform = [6, 8] }\n", "demo.toml")?;
//! config::apply_overrides(&mut table, &[config::parse_override("robot.wheels=4")?])?;
//! let reader = Reader::new(table);
//! let robot = Robot::read(&reader)?;
//! reader.finish()?; // no unknown keys
//!
//! let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
//! let m = robot.mass.sample(&mut rng); // drawn per env at reset
//! assert!((6.0..=8.0).contains(&m));
//! assert_eq!(robot.wheels, 4);
//!
//! // Mistakes are refused with the path, the value and what was expected.
//! let bad = Reader::new(config::parse_toml("[robot]\nmass = -3\nwheel = 2\n", "bad.toml")?);
//! let err = Robot::read(&bad).err().unwrap();
//! assert_eq!(err.to_string(), "robot.mass: expected a number > 0 (kg), got -3");
//! let bad = Reader::new(config::parse_toml("[robot]\nwheel = 2\n", "bad.toml")?);
//! Robot::read(&bad)?;
//! assert_eq!(
//!     bad.finish().unwrap_err().to_string(),
//!     "unknown key `robot.wheel` (did you mean `robot.wheels`?)"
//! );
//!
//! // The docs come from the same constants.
//! assert!(config::markdown_table(&[&MASS, &WHEELS]).contains("| `robot.mass` |"));
//! # Ok::<(), ConfigError>(())
//! ```

mod error;
mod load;
mod param;
mod reader;
mod spec;
mod suggest;

pub use error::ConfigError;
pub use load::{apply_overrides, load_file, parse_override, parse_toml};
pub use param::{NORMAL_MAX_TRIES, PARAM_SCALE_FLOOR, PARAM_SCALE_MAX, ParamDist, RandomizedParam, check_in_scale};
pub use reader::Reader;
pub use spec::{KeyKind, KeySection, KeySpec, Range, lint_specs, markdown_table, sections_markdown};

/// `physical_key!(NAME, "path", default, range, "unit", "symbol", "doc")`: a `pub const`
/// randomizable real key (a physical parameter) whose doc comment is its doc string.
macro_rules! physical_key {
    ($name:ident, $path:literal, $default:expr, $range:expr, $unit:literal, $sym:literal, $doc:literal) => {
        #[doc = $doc]
        pub const $name: $crate::config::KeySpec =
            $crate::config::KeySpec::real($path, $default, $range).randomizable().unit($unit).symbol($sym).doc($doc);
    };
}
pub(crate) use physical_key;

/// Result of configuration operations.
pub type Result<T> = std::result::Result<T, ConfigError>;

#[cfg(test)]
mod tests {
    //! The module-level example, as a unit test (doctests are not part of the `--lib` run).
    use super::*;
    use rand::SeedableRng;

    const MASS: KeySpec = KeySpec::real("robot.mass", 7.0, Range::positive())
        .randomizable()
        .unit("kg")
        .symbol("m (eq. 1)")
        .doc("Mass of the platform.");
    const WHEELS: KeySpec = KeySpec::int("robot.wheels", 2, 2, 4).doc("Number of wheels.");

    struct Robot {
        mass: RandomizedParam,
        wheels: i64,
    }
    impl Robot {
        fn read(r: &Reader) -> Result<Robot> {
            Ok(Robot { mass: r.randomized(&MASS)?, wheels: r.int(&WHEELS)? })
        }
    }

    #[test]
    fn module_example() -> Result<()> {
        let mut table = parse_toml("[robot]\nmass = { uniform = [6, 8] }\n", "demo.toml")?;
        apply_overrides(&mut table, &[parse_override("robot.wheels=4")?])?;
        let reader = Reader::new(table);
        let robot = Robot::read(&reader)?;
        reader.finish()?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
        let m = robot.mass.sample(&mut rng);
        assert!((6.0..=8.0).contains(&m));
        assert_eq!(robot.wheels, 4);

        let bad = Reader::new(parse_toml("[robot]\nmass = -3\nwheel = 2\n", "bad.toml")?);
        let err = Robot::read(&bad).err().unwrap();
        assert_eq!(err.to_string(), "robot.mass: expected a number > 0 (kg), got -3");
        let bad = Reader::new(parse_toml("[robot]\nwheel = 2\n", "bad.toml")?);
        Robot::read(&bad)?;
        assert_eq!(bad.finish().unwrap_err().to_string(), "unknown key `robot.wheel` (did you mean `robot.wheels`?)");
        assert!(markdown_table(&[&MASS, &WHEELS]).contains("| `robot.mass` |"));
        Ok(())
    }

    #[test]
    fn specs_of_the_example_are_consistent() {
        assert!(lint_specs(&[&MASS, &WHEELS]).is_empty());
    }
}
