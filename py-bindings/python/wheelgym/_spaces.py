"""Gymnasium spaces from the native batch's declared entries, and the conversion of discrete
actions (integers) to the native float32 rows."""

from __future__ import annotations

import numpy as np
from gymnasium import spaces

from . import _native
from .errors import ActionError


def box(entries: list[tuple[str, str, float, float, str]]) -> spaces.Box:
    """A float32 Box with the entries' bounds (infinite bounds stay infinite)."""
    low = np.array([e[2] for e in entries], dtype=np.float32)
    high = np.array([e[3] for e in entries], dtype=np.float32)
    return spaces.Box(low=low, high=high, dtype=np.float32)


def single_spaces(batch: _native.Batch) -> tuple[spaces.Box, spaces.Space]:
    """(observation space, action space) of one env: the action space a ``Box``, or
    ``Discrete(n)`` when the task's action is one choice in ``0..n``."""
    n = batch.discrete_actions
    act = spaces.Discrete(n) if n is not None else box(batch.action_entries)
    return box(batch.observation_entries), act


_INT64 = np.dtype(np.int64)


class DiscreteActions:
    """Checks integer actions of a ``Discrete(n)`` task and writes them as the native float32
    column ``[K, 1]``, into a buffer allocated once."""

    def __init__(self, n: int, num_envs: int):
        self.n = int(n)
        self._buf = np.zeros((num_envs, 1), dtype=np.float32)
        self._shape = (num_envs,)

    def rows(self, actions, k: int | None = None, what: str = "actions") -> np.ndarray:
        """``actions`` (integers, shape ``[K]`` or ``[K, 1]``) as float32 ``[K, 1]``, or an
        ``ActionError`` naming the env, the value and what was expected."""
        # The common case first, in one native call: every env's int64 choice (at N = 1 the
        # general path's numpy checks cost more than the step).
        if k is None and type(actions) is np.ndarray and actions.dtype is _INT64 and actions.shape == self._shape:
            env = _native.discrete_rows(actions, self.n, self._buf)
            if env < 0:
                return self._buf
            raise ActionError(
                f"action for env {env}: expected an integer in [0, {self.n - 1}] (Discrete({self.n})), got {actions[env]}")
        k = len(self._buf) if k is None else k
        try:
            a = np.asarray(actions)
        except Exception as e:  # noqa: BLE001 - reported as an ActionError
            raise ActionError(f"{what}: expected an integer array of shape ({k},), got {type(actions).__name__}") from e
        if a.shape == (k, 1):
            a = a[:, 0]
        if a.shape != (k,):
            raise ActionError(f"{what}: expected shape ({k},) (one Discrete({self.n}) choice per env), got {a.shape}")
        if a.dtype.kind not in "iu":
            raise ActionError(
                f"{what}: expected an integer dtype (Discrete({self.n}) actions), got {a.dtype} (convert with .astype(np.int64))"
            )
        out = self._buf[:k]
        if a.dtype == np.int64 or a.dtype == np.int32:
            # One pass in Rust: the check and the conversion, no temporaries.
            env = _native.discrete_rows(a, self.n, out)
        else:
            bad = (a < 0) | (a >= self.n)
            env = int(np.flatnonzero(bad)[0]) if bad.any() else -1
            if env < 0:
                out[:, 0] = a
        if env >= 0:
            raise ActionError(f"action for env {env}: expected an integer in [0, {self.n - 1}] (Discrete({self.n})), got {a[env]}")
        return out

    def one(self, action) -> np.ndarray:
        """One env's action (an int, a numpy integer or a 0-d or 1-element integer array)."""
        a = np.asarray(action)
        if a.shape in ((), (1,)):
            a = a.reshape(1)
        return self.rows(a, 1, what="action")

    @staticmethod
    def choices(native_rows: np.ndarray) -> np.ndarray:
        """The native float32 ``[N, 1]`` rows (the baseline's) as int64 choices ``[N]``."""
        return native_rows[:, 0].astype(np.int64)
