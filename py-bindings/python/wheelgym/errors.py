"""The exceptions wheelgym raises. Rust errors are mapped to these in one place
(``py-bindings/src/errors.rs``)."""

from __future__ import annotations

__all__ = ["WheelgymError", "ConfigError", "ActionError", "ServerError"]


class WheelgymError(Exception):
    """Base class of every wheelgym error."""


class ConfigError(WheelgymError, ValueError):
    """A bad scenario: unknown key, bad value (the message names the dotted key, the value
    given and what was expected), unknown environment id or invalid argument."""


class ActionError(WheelgymError, ValueError):
    """Actions of the wrong shape or dtype, NaN, infinite or outside the action space.
    Nothing was stepped: the environment's state is unchanged."""


class ServerError(WheelgymError, RuntimeError):
    """The env-server could not be reached, refused a request or died."""
