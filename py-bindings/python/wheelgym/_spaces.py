"""Gymnasium spaces from the native batch's declared entries."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from . import _native


def box(entries: list[tuple[str, str, float, float, str]]) -> spaces.Box:
    """A float32 Box with the entries' bounds (infinite bounds stay infinite)."""
    low = np.array([e[2] for e in entries], dtype=np.float32)
    high = np.array([e[3] for e in entries], dtype=np.float32)
    return spaces.Box(low=low, high=high, dtype=np.float32)


def single_spaces(batch: _native.Batch) -> tuple[spaces.Box, spaces.Box]:
    """(observation space, action space) of one env."""
    return box(batch.observation_entries), box(batch.action_entries)
