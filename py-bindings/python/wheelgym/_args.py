"""Checks of the constructor arguments every front end shares (VectorEnv, SB3, torchrl), so
that they refuse the same mistakes with the same messages."""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ConfigError

RENDER_MODES = (None, "rgb_array")


def check_common(num_envs: Any, seed: Any, backend: str, server: str | None, render_mode: str | None = None) -> None:
    """Raises ConfigError for a bad ``num_envs``, ``seed``, ``backend``/``server`` or
    ``render_mode``."""
    if backend not in ("inprocess", "server"):
        raise ConfigError(f"backend: expected 'inprocess' or 'server', got {backend!r}")
    if server is not None and backend != "server":
        raise ConfigError("server: only used with backend='server'")
    if server is not None and not isinstance(server, str):
        raise ConfigError(f"server: expected a server name (str) or None, got {server!r}")
    if not isinstance(num_envs, (int, np.integer)) or isinstance(num_envs, bool) or num_envs < 1:
        raise ConfigError(f"num_envs: expected an integer >= 1, got {num_envs!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**64:
        raise ConfigError(f"seed: expected an integer in [0, 2**64), got {seed!r}")
    if render_mode not in RENDER_MODES:
        raise ConfigError(f"render_mode: expected None or 'rgb_array', got {render_mode!r}")
