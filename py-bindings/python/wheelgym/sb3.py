"""stable-baselines3 adapter: the native batch as a ``stable_baselines3`` ``VecEnv``.

>>> from stable_baselines3 import PPO
>>> from stable_baselines3.common.vec_env import VecNormalize
>>> import wheelgym.sb3
>>> venv = VecNormalize(wheelgym.sb3.make_vec_env("LineFollow-v0", num_envs=8, seed=0))
>>> model = PPO("MlpPolicy", venv, seed=0).learn(10_000)

:class:`WheelgymSB3VecEnv` steps all ``num_envs`` envs at once in Rust (no Python loop over
envs, no subprocesses) and gives exactly what SB3's ``DummyVecEnv`` over ``num_envs`` single
``wheelgym.make(...)`` envs gives (a test checks it step for step):

* ``step_wait()`` returns ``(obs, rewards, dones, infos)``: fresh arrays (float32 observations
  and rewards, bool ``dones = terminated | truncated``) and a list of one fresh dict per env.
  Every info has ``"TimeLimit.truncated"`` (``truncated and not terminated``); an env whose
  episode ended at this step is already reset (its row of ``obs`` is the new episode's first
  observation) and its info also has ``"terminal_observation"`` (the final observation),
  ``"end_reason"`` (``"line_lost"``, ``"time_limit"``, ...) and ``"episode"`` (return ``r``,
  length ``l``, simulated time ``t`` and the task's episode metrics, as
  :class:`wheelgym.WheelgymEnv` reports; ``VecMonitor`` replaces it with its own ``r``, ``l``
  and wall-clock ``t``).
* Actions: anything numpy can turn into a float array of shape ``(num_envs, action_dim)``
  (SB3 policies may give float64); they are converted to C-contiguous float32 here. NaN,
  infinite or out-of-range actions raise :class:`wheelgym.ActionError` and step nothing.
* Seeding follows SB3 (>= 2.0): ``venv.seed(s)`` (as ``PPO(..., seed=s)`` calls) takes effect at
  the next ``reset()``, which re-seeds env ``i`` with stream ``i`` of the batch seed ``s`` (SB3
  gives env ``i`` the seed ``s + i``; wheelgym's streams already differ per env, so ``s`` is the
  batch seed). Seeds set otherwise than by ``seed()`` (``_seeds`` not ``[s, s+1, ...]``) are
  refused with a :class:`wheelgym.ConfigError`. Reset options (``set_options``) are refused:
  wheelgym's reset takes none.

Per-env attributes (``get_attr``, ``set_attr``, ``env_method``; ``indices`` as in SB3):

* ``get_attr``: ``render_mode``, ``observation_space``, ``action_space`` (one env's spaces),
  ``metadata``, ``spec`` (a gymnasium ``EnvSpec`` that rebuilds the env with
  ``gymnasium.make``), ``env_id``, ``control_period``, ``max_episode_steps``,
  ``observation_names``, ``action_names``, ``render_size``, and any attribute stored with
  ``set_attr``. Anything else raises ``AttributeError`` (as ``DummyVecEnv`` would).
* ``set_attr``: ``render_mode`` (``None`` or ``"rgb_array"``) and ``render_size`` set how
  ``get_images`` draws that env. The attributes derived from the config (spaces, ``metadata``,
  ``spec``, ``env_id``, ``control_period``, ``max_episode_steps``, the names) are read-only
  (``AttributeError``: change the config instead). Any other name is stored per env, as
  ``DummyVecEnv``'s ``setattr`` on its envs would, and returned by ``get_attr``; it does not
  change the simulation.
* ``env_method``: ``state``, ``params``, ``metrics`` (dicts of floats, as
  :meth:`wheelgym.WheelgymEnv.state`), ``baseline_action`` (the baseline controller's action,
  float32 ``(action_dim,)``), ``render`` (an image or ``None``), ``scene`` (what is drawn, a
  dict: see :mod:`wheelgym.render`), ``get_wrapper_attr(name)`` (as ``get_attr``) and callables stored with
  ``set_attr``. Anything else raises ``AttributeError``.
* ``env_is_wrapped``: always ``False`` (there are no gymnasium wrappers inside).

Whole-batch read-outs as on :class:`wheelgym.WheelgymVectorEnv`: :meth:`~WheelgymSB3VecEnv.state`,
:meth:`~WheelgymSB3VecEnv.params`, :meth:`~WheelgymSB3VecEnv.metrics` (dicts of arrays, one
entry per env) and :meth:`~WheelgymSB3VecEnv.baseline_actions`; SB3's ``VecEnvWrapper``s
(``VecNormalize``, ``VecMonitor``) forward attribute access, so ``VecNormalize(venv).state()``
works too.
"""

from __future__ import annotations

import copy as _copy
import os
import warnings
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

try:
    from stable_baselines3.common.vec_env import VecEnv
    from stable_baselines3.common.vec_env.base_vec_env import VecEnvIndices
except ImportError as e:  # pragma: no cover - exercised only without SB3
    raise ImportError("wheelgym.sb3 needs stable-baselines3: pip install stable-baselines3 (or wheelgym[sb3])") from e

from . import _native
from ._common import NativeBatchMixin
from ._args import RENDER_MODES as _RENDER_MODES
from ._args import check_common
from ._backend import open_batch
from ._spaces import DiscreteActions, single_spaces
from .errors import ActionError, ConfigError, WheelgymError
from .render import check_render_size, scene_of

__all__ = ["WheelgymSB3VecEnv", "make_vec_env"]

# Per-env attributes derived from the config: readable with get_attr, not settable.
_READ_ONLY = frozenset(
    {
        "observation_space",
        "action_space",
        "metadata",
        "spec",
        "env_id",
        "control_period",
        "max_episode_steps",
        "observation_names",
        "action_names",
    }
)
_ENV_METHODS = ("state", "params", "metrics", "baseline_action", "render", "scene", "get_wrapper_attr")


class WheelgymSB3VecEnv(NativeBatchMixin, VecEnv):
    """``num_envs`` envs of one wheelgym environment as a stable-baselines3 ``VecEnv``,
    stepped together in Rust; see the module documentation for the semantics."""

    def __init__(
        self,
        env_id: str,
        num_envs: int = 1,
        *,
        config: str | os.PathLike[str] | dict[str, Any] | None = None,
        overrides: dict[str, Any] | None = None,
        seed: int = 0,
        num_threads: int | None = None,
        render_mode: str | None = None,
        render_size: int = 480,
        backend: str = "inprocess",
        server: str | None = None,
        timeout: float = 60.0,
    ) -> None:
        # The same checks, with the same messages, as wheelgym.WheelgymVectorEnv.
        check_common(num_envs, seed, backend, server, render_mode)
        render_size = check_render_size(render_size)
        if env_id.startswith("wheelgym/"):
            env_id = env_id[len("wheelgym/") :]
        n = int(num_envs)
        self._batch, self._local_server = open_batch(
            env_id, n, config=config, overrides=overrides, seed=int(seed), autoreset_mode="same_step",
            num_threads=num_threads, backend=backend, server=server, timeout=timeout,
        )
        b = self._batch
        self.env_id = env_id
        self._config = _copy.deepcopy(config)
        self._overrides = _copy.deepcopy(overrides)
        obs_space, act_space = single_spaces(b)
        self._env_metadata = {"render_modes": ["rgb_array"], "render_fps": int(round(1.0 / b.control_period))}
        # Per-env attributes: the render settings, and whatever set_attr stores.
        self._render_modes: list[str | None] = [render_mode] * n
        self._render_sizes: list[int] = [int(render_size)] * n
        self._user_attrs: list[dict[str, Any]] = [{} for _ in range(n)]

        self._reason_names: list[str] = list(b.end_reason_names)
        self._metric_names: list[str] = list(b.metric_names)
        self._dt = b.control_period
        n_choices = b.discrete_actions
        self._discrete = DiscreteActions(n_choices, n) if n_choices is not None else None
        self._action_shape = (n, 1) if self._discrete else (n, act_space.shape[0])
        self._actions: np.ndarray | None = None
        self.closed = False

        # VecEnv.__init__ reads get_attr("render_mode"), so everything above comes first.
        super().__init__(n, obs_space, act_space)
        # As DummyVecEnv: the VecEnv's metadata is its envs'.
        self.metadata = dict(self._env_metadata)

    # ------------------------------------------------------------------ VecEnv API
    def reset(self) -> np.ndarray:
        """Resets every env (with the seed of a preceding ``seed()``, if any); returns a copy
        of the first observations."""
        self._check_open()
        seed = self._pending_seed()
        if any(self._options):
            raise ConfigError(
                f"reset options: none are understood by wheelgym, got {self._options!r}; clear them with set_options(None)"
            )
        obs = self._batch.reset(seed, None)
        self._actions = None
        self._reset_seeds()
        self._reset_options()
        self.reset_infos = [{} for _ in range(self.num_envs)]
        return obs.copy()

    def step_async(self, actions: np.ndarray) -> None:
        """Takes the actions for the next ``step_wait`` (converted to C-contiguous float32; a
        ``Discrete(n)`` task takes integer choices ``[N]``)."""
        self._check_open()
        if self._discrete is not None:
            self._actions = self._discrete.rows(actions).copy()
            return
        try:
            a = np.ascontiguousarray(actions, dtype=np.float32)
        except (TypeError, ValueError) as e:
            raise ActionError(
                f"actions: expected a float array of shape {self._action_shape}, got {type(actions).__name__}: {e}"
            ) from e
        if a.shape != self._action_shape:
            raise ActionError(f"actions: expected shape {self._action_shape}, got {a.shape}")
        self._actions = a

    def step_wait(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, Any]]]:
        """Steps every env with the actions of ``step_async``; see the module documentation."""
        self._check_open()
        if self._actions is None:
            raise WheelgymError("step_wait() without a preceding step_async()")
        actions, self._actions = self._actions, None
        # Raises ActionError (nothing stepped) for bad actions.
        obs, rewards, terminated, truncated, any_ended = self._batch.step(actions)
        dones = terminated | truncated
        infos: list[dict[str, Any]] = [{"TimeLimit.truncated": False} for _ in range(self.num_envs)]
        if not any_ended:
            return obs.copy(), rewards.copy(), dones, infos
        out = self._batch.episode_outputs()
        end_reason, final_obs = out["end_reason"], out["final_obs"]
        ep_return, ep_length, final_metrics = out["episode_return"], out["episode_length"], out["final_metrics"]
        for i in np.flatnonzero(end_reason):
            info = infos[i]
            te, tr = bool(terminated[i]), bool(truncated[i])
            info["TimeLimit.truncated"] = tr and not te
            info["terminal_observation"] = final_obs[i].copy()
            info["end_reason"] = self._reason_names[int(end_reason[i])]
            episode: dict[str, Any] = {
                "r": float(ep_return[i]),
                "l": int(ep_length[i]),
                "t": float(ep_length[i]) * self._dt,
            }
            for k, name in enumerate(self._metric_names):
                episode[name] = float(final_metrics[i, k])
            info["episode"] = episode
        return obs.copy(), rewards.copy(), dones, infos

    def close(self) -> None:
        """Releases the native batch (and stops a private server). Idempotent."""
        self._release_native()
        self.closed = True

    def get_images(self) -> Sequence[np.ndarray | None]:
        """One ``rgb_array`` image per env (``None`` for envs whose ``render_mode`` was set to
        ``None``), as ``DummyVecEnv``."""
        self._check_open()
        if self.render_mode != "rgb_array":
            warnings.warn(
                f"The render mode is {self.render_mode}, but this method assumes it is `rgb_array` to obtain images."
            )
            return [None for _ in range(self.num_envs)]
        return [self._render(i) for i in range(self.num_envs)]

    def render(self, mode: str | None = None) -> np.ndarray | None:
        """The envs' images tiled into one (SB3's ``VecEnv.render``); needs
        ``render_mode="rgb_array"``."""
        return super().render(mode=mode)

    def _render(self, i: int) -> np.ndarray | None:
        if self._render_modes[i] != "rgb_array":
            return None
        from .render import render

        return render(self._batch, i, self._render_sizes[i])

    # ------------------------------------------------------------------ per-env attributes
    def get_attr(self, attr_name: str, indices: VecEnvIndices = None) -> list[Any]:
        """Per-env attributes; see the module documentation for which exist."""
        return [self._get_one(attr_name, i) for i in self._indices(indices)]

    def set_attr(self, attr_name: str, value: Any, indices: VecEnvIndices = None) -> None:
        """Sets a per-env attribute; see the module documentation."""
        idx = self._indices(indices)
        if attr_name in _READ_ONLY:
            raise AttributeError(f"{attr_name!r} is derived from the config and cannot be set; change the config instead")
        if attr_name == "render_mode":
            if value not in _RENDER_MODES:
                raise ConfigError(f"render_mode: expected None or 'rgb_array', got {value!r}")
            for i in idx:
                self._render_modes[i] = value
        elif attr_name == "render_size":
            size = check_render_size(value)
            for i in idx:
                self._render_sizes[i] = size
        else:
            for i in idx:
                self._user_attrs[i][attr_name] = value

    def env_method(self, method_name: str, *method_args: Any, indices: VecEnvIndices = None, **method_kwargs: Any) -> list[Any]:
        """Calls a per-env method; see the module documentation for which exist."""
        idx = self._indices(indices)
        if any(method_name in self._user_attrs[i] for i in idx):
            return [self._get_one(method_name, i)(*method_args, **method_kwargs) for i in idx]
        if method_name not in _ENV_METHODS:
            raise AttributeError(f"wheelgym envs have no method {method_name!r}; they have {', '.join(_ENV_METHODS)}")
        self._check_open()
        b = self._batch
        if method_name in ("state", "params", "metrics"):
            _no_args(method_name, method_args, method_kwargs)
            values = getattr(b, method_name)()
            names = {"state": b.state_names, "params": b.param_names, "metrics": b.metric_names}[method_name]
            return [{name: float(values[i, k]) for k, name in enumerate(names)} for i in idx]
        if method_name == "baseline_action":
            _no_args(method_name, method_args, method_kwargs)
            actions = b.baseline_actions()
            return [actions[i].copy() for i in idx]
        if method_name == "render":
            _no_args(method_name, method_args, method_kwargs)
            return [self._render(i) for i in idx]
        if method_name == "scene":
            _no_args(method_name, method_args, method_kwargs)
            return [scene_of(b, i) for i in idx]
        # get_wrapper_attr
        return [self._get_one(*method_args, index=i, **method_kwargs) for i in idx]

    def env_is_wrapped(self, wrapper_class: type, indices: VecEnvIndices = None) -> list[bool]:
        """Always ``False``: the envs are native, not gymnasium envs with wrappers."""
        return [False for _ in self._indices(indices)]

    def _get_one(self, name: str, index: int) -> Any:
        user = self._user_attrs[index]
        if name in user:
            return user[name]
        if name == "render_mode":
            return self._render_modes[index]
        if name == "render_size":
            return self._render_sizes[index]
        if name == "observation_space":
            return _copy.deepcopy(self.observation_space)
        if name == "action_space":
            return _copy.deepcopy(self.action_space)
        if name == "metadata":
            return dict(self._env_metadata)
        if name == "spec":
            return self._spec()
        if name in ("env_id", "control_period", "max_episode_steps", "observation_names", "action_names"):
            return getattr(self, name)
        raise AttributeError(f"wheelgym envs have no attribute {name!r}")

    def _spec(self) -> Any:
        import gymnasium as gym

        kwargs: dict[str, Any] = {"env_id": self.env_id}
        if self._config is not None:
            kwargs["config"] = _copy.deepcopy(self._config)
        if self._overrides is not None:
            kwargs["overrides"] = _copy.deepcopy(self._overrides)
        return gym.envs.registration.EnvSpec(
            id=f"wheelgym/{self.env_id}",
            entry_point="wheelgym.env:WheelgymEnv",
            max_episode_steps=None,
            disable_env_checker=False,
            kwargs=kwargs,
        )

    def _indices(self, indices: VecEnvIndices) -> list[int]:
        n = self.num_envs
        if indices is None:
            return list(range(n))
        if isinstance(indices, (int, np.integer)) and not isinstance(indices, bool):
            items: Iterable[Any] = [indices]
        else:
            items = indices
        out = []
        for i in items:
            if isinstance(i, bool) or not isinstance(i, (int, np.integer)):
                raise TypeError(f"indices: expected integers, got {i!r}")
            if not -n <= i < n:
                raise IndexError(f"env index {int(i)} out of range for {n} envs")
            out.append(int(i) % n)
        return out

    def _pending_seed(self) -> int | None:
        seeds = self._seeds
        if all(s is None for s in seeds):
            return None
        s0 = seeds[0]
        if (
            s0 is None
            or isinstance(s0, bool)
            or not isinstance(s0, (int, np.integer))
            or s0 < 0
            or any(s is None or s != s0 + i for i, s in enumerate(seeds))
        ):
            raise ConfigError(
                "seed: wheelgym seeds env i with stream i of one integer seed >= 0; set it with venv.seed(s) "
                f"(pending seeds [s, s+1, ...]), got {list(seeds)!r}"
            )
        return int(s0)

    def _check_open(self) -> None:
        if self.closed or self._batch.closed:
            raise WheelgymError("the environment is closed")

    def __repr__(self) -> str:
        return f"WheelgymSB3VecEnv({self.env_id!r}, num_envs={self.num_envs})"


def _no_args(name: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> None:
    if args or kwargs:
        raise TypeError(f"{name}() takes no arguments")


def make_vec_env(env_id: str, num_envs: int = 1, **kwargs: Any) -> WheelgymSB3VecEnv:
    """``num_envs`` envs of ``env_id`` (with or without the ``wheelgym/`` prefix) as a
    stable-baselines3 ``VecEnv``, env ``i`` seeded with stream ``i`` of ``seed``.

    The keyword arguments are :class:`WheelgymSB3VecEnv`'s: ``config`` (a TOML path, a dict,
    or None for the shipped default), ``overrides`` (dotted keys), ``seed``, ``num_threads``,
    ``backend``, ``server`` and ``timeout`` as for :func:`wheelgym.make_vec`; ``render_mode``
    is ``None`` or ``"rgb_array"`` (images ``render_size`` pixels square).
    """
    return WheelgymSB3VecEnv(env_id, num_envs, **kwargs)
