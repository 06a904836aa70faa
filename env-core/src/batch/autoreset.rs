//! Gymnasium's three autoreset modes.

use std::fmt;
use std::str::FromStr;

/// When a finished env starts its next episode (gymnasium ≥ 1.0 `AutoresetMode`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum AutoresetMode {
    /// The step after an episode ended resets that env, ignoring its action, and returns the
    /// first observation with reward 0 and both flags false (gymnasium's default).
    #[default]
    NextStep,
    /// The step that ends an episode resets the env at once: the returned observation is the
    /// new episode's first, and the final observation is written apart (SB3, torchrl).
    SameStep,
    /// Finished envs wait for an explicit reset with a mask; stepping one is an error.
    Disabled,
}

impl AutoresetMode {
    /// The gymnasium name: `next_step`, `same_step` or `disabled`.
    pub fn name(self) -> &'static str {
        match self {
            AutoresetMode::NextStep => "next_step",
            AutoresetMode::SameStep => "same_step",
            AutoresetMode::Disabled => "disabled",
        }
    }
}

impl fmt::Display for AutoresetMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for AutoresetMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.to_ascii_lowercase().as_str() {
            "next_step" => Ok(AutoresetMode::NextStep),
            "same_step" => Ok(AutoresetMode::SameStep),
            "disabled" => Ok(AutoresetMode::Disabled),
            other => Err(format!("unknown autoreset mode `{other}`: expected one of next_step, same_step, disabled")),
        }
    }
}
