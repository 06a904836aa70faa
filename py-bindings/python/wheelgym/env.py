"""One wheelgym environment as a ``gymnasium.Env`` (``gymnasium.make("wheelgym/...")``)."""

from __future__ import annotations

import os
from typing import Any

import gymnasium as gym
import numpy as np

from . import _native
from ._args import check_common
from ._spaces import DiscreteActions, single_spaces
from .errors import ActionError, ConfigError
from .render import check_render_size


class WheelgymEnv(gym.Env):
    """A single env on the same Rust core as the batch (a native batch of one, autoreset
    disabled). Observations are fresh arrays; infos at an episode end carry the end reason
    and the episode's metrics."""

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(
        self,
        env_id: str,
        *,
        config: str | os.PathLike[str] | dict[str, Any] | None = None,
        overrides: dict[str, Any] | None = None,
        seed: int | None = None,
        render_mode: str | None = None,
        render_size: int = 480,
        max_episode_steps: int | None = None,
    ) -> None:
        check_common(1, 0 if seed is None else seed, "inprocess", None, render_mode)
        render_size = check_render_size(render_size)
        if env_id.startswith("wheelgym/"):
            env_id = env_id[len("wheelgym/") :]
        self._initial_seed = 0 if seed is None else int(seed)

        def build(o: dict[str, Any] | None) -> _native.Batch:
            return _native.Batch(env_id, 1, config=config, overrides=o, seed=self._initial_seed, autoreset_mode="disabled", num_threads=1)

        self._batch = build(overrides)
        if max_episode_steps is not None:
            limit = int(max_episode_steps) * self._batch.control_period
            self._batch.close()
            self._batch = build({**(overrides or {}), "task.time_limit": limit})
        self.env_id = env_id
        self.observation_space, self.action_space = single_spaces(self._batch)
        self.metadata = {"render_modes": ["rgb_array"], "render_fps": int(round(1.0 / self._batch.control_period))}
        self.render_mode = render_mode
        self.render_size = render_size
        b = self._batch.buffers()
        self._obs, self._rewards = b["obs"], b["rewards"]
        self._terminated, self._truncated = b["terminated"], b["truncated"]
        self._end_reason, self._final_metrics = b["end_reason"], b["final_metrics"]
        self._episode_return, self._episode_length = b["episode_return"], b["episode_length"]
        self._reasons = self._batch.end_reason_names
        self._metric_names = self._batch.metric_names
        self._dt = self._batch.control_period
        n_choices = self._batch.discrete_actions
        self._discrete = DiscreteActions(n_choices, 1) if n_choices is not None else None
        self._action = np.zeros((1, 1 if self._discrete else self.action_space.shape[0]), dtype=np.float32)

    @property
    def native(self) -> _native.Batch:
        """The underlying native batch (of one env)."""
        return self._batch

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Starts an episode; ``seed`` re-seeds the env's random stream first."""
        super().reset(seed=seed)
        if options:
            raise ConfigError(f"reset options: none are understood, got {sorted(options)}")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0):
            raise ConfigError(f"reset(seed=...): expected an integer >= 0, got {seed!r}")
        self._batch.reset(None if seed is None else int(seed), None)
        return self._obs[0].copy(), {}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Applies ``action`` for one control period."""
        if self._discrete is not None:
            self._batch.step(self._discrete.one(action))
            return self._outputs()
        a = np.asarray(action)
        if a.shape != self.action_space.shape:
            raise ActionError(f"action: expected shape {self.action_space.shape}, got {a.shape}")
        if a.dtype != np.float32:
            raise ActionError(f"action: expected dtype float32, got {a.dtype} (convert with .astype(np.float32))")
        self._action[0] = a
        self._batch.step(self._action)
        return self._outputs()

    def _outputs(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        info: dict[str, Any] = {}
        if self._end_reason[0]:
            info = {
                "end_reason": self._reasons[int(self._end_reason[0])],
                "episode": {
                    "r": float(self._episode_return[0]),
                    "l": int(self._episode_length[0]),
                    "t": float(self._episode_length[0]) * self._dt,
                    **{name: float(self._final_metrics[0, k]) for k, name in enumerate(self._metric_names)},
                },
            }
        return self._obs[0].copy(), float(self._rewards[0]), bool(self._terminated[0]), bool(self._truncated[0]), info

    def render(self) -> np.ndarray | None:
        """An rgb_array image of the env's scene (for LineFollow: the course, the robot and its
        rulers)."""
        if self.render_mode is None:
            return None
        from .render import render

        return render(self._batch, 0, self.render_size)

    def close(self) -> None:
        """Releases the native env."""
        self._batch.close()

    def state(self) -> dict[str, float]:
        """The physical state by name, SI units."""
        values = self._batch.state()[0]
        return {name: float(values[k]) for k, name in enumerate(self._batch.state_names)}

    def params(self) -> dict[str, float]:
        """The physical parameters in use by name."""
        values = self._batch.params()[0]
        return {name: float(values[k]) for k, name in enumerate(self._batch.param_names)}

    def baseline_action(self) -> np.ndarray:
        """The paper's baseline controller's action for the current sensor readings."""
        return self._batch.baseline_actions()[0]
