"""What every front end on a native batch offers alike (VectorEnv, SB3 VecEnv, torchrl env):
the batch's properties and its named read-outs."""

from __future__ import annotations

import numpy as np

from . import _native
from .control import ControllerMixin


class NativeBatchMixin(ControllerMixin):
    """Properties and read-outs of ``self._batch`` (a :class:`wheelgym._native.Batch`), and
    the controllers of :mod:`wheelgym.control`; the class mixing it in provides
    ``_check_open()``."""

    _batch: _native.Batch

    def _check_open(self) -> None:  # pragma: no cover - always overridden
        raise NotImplementedError

    def _release_native(self) -> None:
        """Closes the native batch and stops the private server started for it, if any
        (idempotent; safe on a half-built object)."""
        self.__dict__["_obs"] = None  # drop views of server samples before the session goes
        batch = self.__dict__.get("_batch")
        if batch is not None:
            batch.close()
        local = self.__dict__.get("_local_server")
        if local is not None:
            local.stop()
            self.__dict__["_local_server"] = None

    @property
    def native(self) -> _native.Batch:
        """The underlying native batch."""
        return self._batch

    @property
    def num_threads(self) -> int:
        """Threads stepping the batch."""
        return self._batch.num_threads

    @property
    def max_episode_steps(self) -> int:
        """Steps after which an episode is truncated (the config's time limit)."""
        return self._batch.max_episode_steps

    @property
    def control_period(self) -> float:
        """Simulated seconds per step."""
        return self._batch.control_period

    @property
    def observation_names(self) -> list[str]:
        """Names of the observation entries, in order."""
        return [e[0] for e in self._batch.observation_entries]

    @property
    def action_names(self) -> list[str]:
        """Names of the action entries, in order."""
        return [e[0] for e in self._batch.action_entries]

    def _named(self, values: np.ndarray, names: list[str]) -> dict[str, np.ndarray]:
        return {name: values[:, k].copy() for k, name in enumerate(names)}

    def state(self) -> dict[str, np.ndarray]:
        """The physical state of every env, by name (SI units), one entry per env."""
        self._check_open()
        return self._named(self._batch.state(), self._batch.state_names)

    def params(self) -> dict[str, np.ndarray]:
        """The physical parameters each env drew at its last reset, by name, with the paper's
        derived quantities (``m``, ``J``, ``T_h``, ``tau``, ``nu``)."""
        self._check_open()
        return self._named(self._batch.params(), self._batch.param_names)

    def metrics(self) -> dict[str, np.ndarray]:
        """The running episodes' metrics, by name."""
        self._check_open()
        return self._named(self._batch.metrics(), self._batch.metric_names)

    def baseline_actions(self) -> np.ndarray:
        """The paper's baseline controller's actions for the current sensor readings, ``[N, A]``
        (for a ``Discrete(n)`` task, int64 choices ``[N]``), with the envs' own gains
        (:meth:`set_gains`)."""
        self._check_open()
        a = self._batch.baseline_actions()
        if self._batch.discrete_actions is not None:
            return a[:, 0].astype(np.int64)
        return a

    @property
    def equilibria(self) -> list[str]:
        """The named equilibria :meth:`linearize` accepts besides ``"current"``."""
        self._check_open()
        return list(self._batch.equilibria)

    def linearize(self, about: str = "current", speed: float | None = None, envs=None) -> list:
        """Every env's linear model of its own dynamics (:class:`wheelgym.linear.LinearModel`,
        one per env, or one per index of ``envs``): about ``"current"`` (its state, the last
        action held) or a named equilibrium of :attr:`equilibria` at forward ``speed`` (m/s,
        default 0). A bad name, a speed with ``"current"`` or an env index out of range is a
        ``ValueError``."""
        from .linear import LinearModel

        self._check_open()
        dt = self._batch.control_period
        ids = None if envs is None else [int(i) for i in np.atleast_1d(envs)]
        if ids is not None and any(i < 0 for i in ids):
            raise ValueError(f"linearize: env indices must be >= 0, got {ids}")
        return [LinearModel._from_native(m, dt) for m in self._batch.linearize(about, speed, ids)]
