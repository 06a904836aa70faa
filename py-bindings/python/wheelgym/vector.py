"""The native batch as a ``gymnasium.vector.VectorEnv``."""

from __future__ import annotations

import os
from typing import Any, Sequence

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _native
from ._common import NativeBatchMixin
from ._args import check_common
from ._spaces import DiscreteActions, single_spaces
from ._backend import open_batch
from .errors import ActionError, ConfigError, WheelgymError
from .render import check_render_envs, check_render_size

_F32 = np.dtype(np.float32)

_MODES = {"next_step": AutoresetMode.NEXT_STEP, "same_step": AutoresetMode.SAME_STEP, "disabled": AutoresetMode.DISABLED}


def _mode_name(mode: str | AutoresetMode) -> str:
    if isinstance(mode, AutoresetMode):
        return {v: k for k, v in _MODES.items()}[mode]
    if mode in _MODES:
        return mode
    raise ConfigError(f"autoreset_mode: expected one of {', '.join(_MODES)}, got {mode!r}")


def _readonly(a: np.ndarray) -> np.ndarray:
    """A read-only view: the batch overwrites these arrays in place at every step."""
    v = a.view()
    v.flags.writeable = False
    return v


class WheelgymVectorEnv(NativeBatchMixin, VectorEnv):
    """N envs of one wheelgym environment, stepped in parallel in Rust.

    In-process (``backend="inprocess"``), ``step`` writes the observations, rewards and flags
    in place into arrays allocated once; the returned arrays are read-only views of them,
    overwritten by the next step (as gymnasium's ``copy=False``). Through a server
    (``backend="server"``), the returned arrays are read-only views of that step's
    shared-memory sample, valid for as long as they are referenced (the VectorEnv keeps
    the latest). Pass ``copy=True`` for fresh arrays every step.

    Infos: on a step where episodes end, ``infos["episode"]`` holds, for those envs (mask
    ``infos["_episode"]``), the return ``r``, length ``l``, simulated time ``t``, the end
    reason and the environment's episode metrics. Under ``same_step`` they are in
    ``infos["final_info"]`` with ``infos["final_obs"]`` (an object array of the final
    observations, ``None`` elsewhere), as gymnasium's ``SyncVectorEnv`` does.

    Asynchronous stepping (EnvPool's manner): with ``batch_size < num_envs``, ``async_reset()``
    then a loop of ``recv()`` / ``send(actions, infos["env_id"])``. Through a server, the
    server steps one part while the caller computes the actions of another; in-process each
    ``send`` steps at once (the same code runs on both backends).
    """

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        env_id: str,
        num_envs: int = 1,
        *,
        config: str | os.PathLike[str] | dict[str, Any] | None = None,
        overrides: dict[str, Any] | None = None,
        seed: int = 0,
        autoreset_mode: str | AutoresetMode = "next_step",
        num_threads: int | None = None,
        render_mode: str | None = None,
        render_envs: Sequence[int] | int = 0,
        render_size: int = 480,
        copy: bool = False,
        backend: str = "inprocess",
        server: str | None = None,
        batch_size: int | None = None,
        timeout: float = 60.0,
        max_episode_steps: int | None = None,
    ) -> None:
        check_common(num_envs, seed, backend, server, render_mode)
        render_size = check_render_size(render_size)
        render_envs = check_render_envs(render_envs, int(num_envs), render_size)
        mode = _mode_name(autoreset_mode)
        self._local_server = None

        def build(overrides: dict[str, Any] | None) -> Any:
            b, local = open_batch(
                env_id, int(num_envs), config=config, overrides=overrides, seed=int(seed), autoreset_mode=mode,
                num_threads=num_threads, backend=backend, server=server, batch_size=batch_size, timeout=timeout,
            )
            self._local_server = local
            return b

        self._batch = build(overrides)
        if max_episode_steps is not None:
            # A step limit (as gymnasium's make passes) becomes the config's time limit.
            limit = int(max_episode_steps) * self._batch.control_period
            self._close_native()
            self._batch = build({**(overrides or {}), "task.time_limit": limit})
        b = self._batch
        self.env_id = env_id
        self.backend = backend
        self.num_envs = int(num_envs)
        self.batch_size = self.num_envs if batch_size is None else int(batch_size)
        self.single_observation_space, self.single_action_space = single_spaces(b)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.metadata = {
            "render_modes": ["rgb_array"],
            "render_fps": int(round(1.0 / b.control_period)),
            "autoreset_mode": _MODES[mode],
        }
        self.render_mode = render_mode
        self.render_envs = render_envs
        self.render_size = render_size
        self._copy = bool(copy)
        self._metric_names = b.metric_names
        self._reason_list = list(b.end_reason_names)
        self._metric_list = list(b.metric_names)
        n_choices = b.discrete_actions
        self._discrete = DiscreteActions(n_choices, self.num_envs) if n_choices is not None else None
        self._action_shape = (self.num_envs, 1 if self._discrete else self.single_action_space.shape[0])
        self._dt = b.control_period
        self._same_step = mode == "same_step"
        # The one-call step (it returns None for actions the general path must convert).
        self._step_vector = b.step_vector
        self._plain = not self._copy and not self._same_step
        self.closed = False

    @property
    def copy(self) -> bool:
        """Whether ``reset`` and ``step`` return copies (True) or the batch's own read-only
        arrays, overwritten by the next step (False, the default)."""
        return self._copy

    @copy.setter
    def copy(self, value: bool) -> None:
        self._copy = bool(value)
        self._plain = not self._copy and not self._same_step

    @property
    def server_name(self) -> str | None:
        """The name of the server the batch lives on (None in-process)."""
        return getattr(self._batch, "server", None)

    # ------------------------------------------------------------------ gymnasium API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        """Resets every env, or those of ``options["reset_mask"]``; with ``seed``, env ``i``
        is re-seeded to stream ``i`` of ``seed`` first."""
        self._check_open()
        mask = None
        if options:
            unknown = set(options) - {"reset_mask"}
            if unknown:
                raise ConfigError(f"reset options: unknown keys {sorted(unknown)}; only 'reset_mask' is understood")
            mask = options.get("reset_mask")
        if seed is not None:
            if isinstance(seed, (list, tuple, np.ndarray)):
                raise ConfigError("reset(seed=...): wheelgym seeds env i with stream i of one integer seed; pass an int")
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
                raise ConfigError(f"reset(seed=...): expected an integer >= 0, got {seed!r}")
            seed = int(seed)
        if mask is not None:
            mask = np.asarray(mask)
            if mask.shape != (self.num_envs,) or mask.dtype != np.bool_:
                raise ActionError(f"reset_mask: expected a bool array of shape ({self.num_envs},), got {mask.dtype} {mask.shape}")
        # (Not kept here: on the server backend a kept view would hold its reply's sample.)
        obs = self._batch.reset(seed, mask)
        return (obs.copy() if self.copy else obs), {}

    def step(self, actions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """Steps every env; see the class documentation for the infos."""
        # The usual actions (float32 [N, A], or int64 [N] of Discrete choices) in one native
        # call: the check, the step and the episode infos (at N = 1 each Python-level call
        # costs as much as the step).
        r = self._step_vector(actions)
        if r is not None and self._plain:
            return r
        return self._step_rest(actions, r)

    def _step_rest(self, actions: Any, r: tuple | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """``step`` beyond the one native call: other actions, ``copy=True``, same_step."""
        if r is not None:
            obs, rewards, terminated, truncated, infos = r
            if self._same_step and infos:
                infos = self._same_step_infos(infos)
            if self.copy:
                return obs.copy(), rewards.copy(), terminated.copy(), truncated.copy(), infos
            return obs, rewards, terminated, truncated, infos
        if self._discrete is not None:
            self._check_open()
            actions = self._discrete.rows(actions)  # its own C-contiguous buffer
        else:
            # (`is`: numpy's float32 descriptor is one object; an equal one goes the long way.)
            if type(actions) is not np.ndarray or actions.dtype is not _F32 or actions.shape != self._action_shape:
                actions = self._coerce(actions)
            if not actions.flags.c_contiguous:
                actions = np.ascontiguousarray(actions)
        obs, rewards, terminated, truncated, ended = self._batch.step(actions)
        infos: dict[str, Any] = self._episode_infos(self._batch.episode_outputs()) if ended else {}
        if self.copy:
            return obs.copy(), rewards.copy(), terminated.copy(), truncated.copy(), infos
        return obs, rewards, terminated, truncated, infos

    # ------------------------------------------------------------------ asynchronous (EnvPool-style)
    def async_reset(self, seed: int | None = None) -> None:
        """Starts resetting every env; the first observations come from ``recv()``, in
        chunks of ``batch_size`` envs (env ids ``0..batch_size``, then the next chunk, ...)."""
        self._check_async()
        for start in range(0, self.num_envs, self.batch_size):
            ids = np.arange(start, min(start + self.batch_size, self.num_envs), dtype=np.int64)
            self._batch.send_reset(ids, seed)

    def send(self, actions: np.ndarray, env_ids: np.ndarray | Sequence[int] | None = None) -> None:
        """Starts stepping the envs ``env_ids`` (all when None) with ``actions`` (float32
        ``[len(env_ids), A]``) and returns at once; ``recv()`` gives the outputs. While the
        server steps them, the caller computes actions for other envs. In-process the step
        is done when ``send`` returns (the same API, without the overlap)."""
        self._check_async()
        a = actions
        if self._discrete is not None:
            k = self.num_envs if env_ids is None else len(np.atleast_1d(np.asarray(env_ids)))
            a = self._discrete.rows(actions, k)
        elif type(a) is not np.ndarray or a.dtype is not _F32:
            a = self._coerce_any(actions)
        if not a.flags.c_contiguous:
            a = np.ascontiguousarray(a)
        self._batch.send(a, None if env_ids is None else np.asarray(env_ids))

    def recv(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, dict[str, Any]]:
        """The outputs of the oldest ``send`` (or ``async_reset`` chunk): ``(obs, rewards,
        terminations, truncations, infos)`` for the envs ``infos["env_id"]``, with the same
        episode infos as ``step`` (arrays over those envs)."""
        self._check_async()
        ids, obs, rewards, terminated, truncated, ended = self._batch.recv()
        infos: dict[str, Any] = self._episode_infos(self._batch.episode_outputs()) if ended else {}
        infos["env_id"] = ids
        if self.copy:
            return obs.copy(), rewards.copy(), terminated.copy(), truncated.copy(), infos
        return obs, rewards, terminated, truncated, infos

    def _check_async(self) -> None:
        self._check_open()

    def _coerce_any(self, actions: Any) -> np.ndarray:
        try:
            a = np.asarray(actions)
        except Exception as e:  # noqa: BLE001 - reported as an ActionError
            raise ActionError(f"actions: expected a float32 array, got {type(actions).__name__}") from e
        if a.dtype != np.float32:
            raise ActionError(f"actions: expected dtype float32, got {a.dtype} (convert with .astype(np.float32))")
        return a

    def _coerce(self, actions: Any) -> np.ndarray:
        self._check_open()
        a = actions
        if not isinstance(a, np.ndarray):
            try:
                a = np.asarray(a)
            except Exception as e:  # noqa: BLE001 - reported as an ActionError
                raise ActionError(f"actions: expected a float32 array of shape {self._action_shape}, got {type(actions).__name__}") from e
        if a.shape != self._action_shape:
            raise ActionError(f"actions: expected shape {self._action_shape}, got {a.shape}")
        if a.dtype != np.float32:
            raise ActionError(f"actions: expected dtype float32, got {a.dtype} (convert with .astype(np.float32))")
        return a

    def _episode_infos(self, out: dict[str, np.ndarray]) -> dict[str, Any]:
        info = _native.episode_infos(out, self._dt, self._reason_list, self._metric_list)
        if not self._same_step:
            return info
        return self._same_step_infos(info, out)

    def _same_step_infos(self, info: dict[str, Any], out: dict[str, np.ndarray] | None = None) -> dict[str, Any]:
        """Under same_step, gymnasium's ``final_obs``/``final_info`` around the episode infos."""
        ended = info["_episode"]
        final_obs = np.full(len(ended), None, dtype=object)
        fo = (self._batch.episode_outputs() if out is None else out)["final_obs"]
        for i in np.flatnonzero(ended):
            final_obs[i] = fo[i].copy()
        return {"final_obs": final_obs, "_final_obs": ended.copy(), "final_info": info, "_final_info": ended.copy()}

    def render(self) -> np.ndarray | None:
        """An rgb_array image of env ``render_envs[0]``, or of several envs tiled."""
        self._check_open()
        if self.render_mode is None:
            return None
        from .render import render, tile

        images = [render(self._batch, i, self.render_size) for i in self.render_envs]
        return images[0] if len(images) == 1 else tile(images)

    def close_extras(self, **kwargs: Any) -> None:
        """Releases the native batch (and stops the private server, if one was started)."""
        self._close_native()

    def _close_native(self) -> None:
        self._release_native()

    # ------------------------------------------------------------------ helpers
    def _check_open(self) -> None:
        if self.closed or self._batch.closed:
            from .errors import WheelgymError

            raise WheelgymError("the environment is closed")

    def __repr__(self) -> str:
        return f"WheelgymVectorEnv({self.env_id!r}, num_envs={self.num_envs}, autoreset_mode={_mode_name(self.metadata['autoreset_mode'])!r})"


def make_vec(env_id: str, num_envs: int = 1, **kwargs: Any) -> WheelgymVectorEnv:
    """A batch of ``num_envs`` envs of ``env_id`` (with or without the ``wheelgym/`` prefix).

    Keyword arguments: ``config`` (a TOML path, a dict, or None for the shipped default),
    ``overrides`` (dotted keys), ``seed``, ``autoreset_mode`` (``"next_step"``,
    ``"same_step"`` or ``"disabled"``), ``num_threads``, ``render_mode``, ``copy``,
    ``backend`` (``"inprocess"`` or ``"server"``), ``server`` (a server name; None starts
    a private server stopped at ``close()``), ``batch_size`` (envs per ``send``/``recv`` for
    asynchronous stepping) and ``timeout`` (seconds a server reply may take).
    """
    if env_id.startswith("wheelgym/"):
        env_id = env_id[len("wheelgym/") :]
    return WheelgymVectorEnv(env_id, num_envs, **kwargs)
