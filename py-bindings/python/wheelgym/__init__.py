"""wheelgym: batched environments for wheeled robots, stepped in Rust.

>>> import gymnasium as gym, wheelgym
>>> venv = wheelgym.make_vec("LineFollow-v0", num_envs=16, seed=0)
>>> obs, info = venv.reset(seed=0)
>>> obs.shape
(16, 4)

Environments (``wheelgym.env_ids()``) are registered with gymnasium as ``wheelgym/<id>``:
``gym.make("wheelgym/LineFollow-v0")`` gives one env, ``gym.make_vec("wheelgym/LineFollow-v0",
num_envs=N)`` the native batch. Adapters: :mod:`wheelgym.sb3`, :mod:`wheelgym.torchrl` and
:mod:`wheelgym.rllib`.
Control engineers: ``venv.linearize`` (:mod:`wheelgym.linear`), ``venv.evaluate`` and per-env
gains (:mod:`wheelgym.control`), ``wheelgym.tune`` and ``python -m wheelgym tune``
(:mod:`wheelgym.tuning`). The tricycle with a caster wheel of §2.1, a model for free-motion
studies: :mod:`wheelgym.tricycle`. Program motion of §3 and its voltages: :mod:`wheelgym.program`.
"""

from __future__ import annotations

from .errors import ActionError, ConfigError, ServerError, WheelgymError  # noqa: I001  (before _native, which imports them)
from . import _native
from .env import WheelgymEnv
from .vector import WheelgymVectorEnv, make_vec
from .stability import StabilityMap, stability_map
from .tuning import TuneResult, tune

__version__ = _native.__version__

__all__ = [
    "ActionError",
    "ConfigError",
    "ServerError",
    "StabilityMap",
    "TuneResult",
    "WheelgymEnv",
    "WheelgymError",
    "WheelgymVectorEnv",
    "config_reference",
    "env_ids",
    "make",
    "make_vec",
    "simd_level",
    "stability_map",
    "tune",
]


def env_ids() -> list[str]:
    """The ids of the environments this build provides."""
    return list(_native.env_ids())


def config_reference(env_id: str) -> str:
    """Markdown reference of every config key of ``env_id``: meaning, unit, default, range."""
    return _native.config_reference(env_id)


def simd_level() -> str:
    """The SIMD instructions the batches step robots with on this CPU: ``"avx512"``, ``"avx"``,
    ``"sse2"`` or ``"scalar"`` (eight, four, two or one robot at a time), detected at import and
    capped by the environment variable ``WHEELGYM_SIMD``. Results are bit-identical at every
    level; only the speed differs."""
    return _native.simd_level()


def make(env_id: str, **kwargs) -> WheelgymEnv:
    """One env of ``env_id`` (without gymnasium's wrappers); see :class:`WheelgymEnv`."""
    return WheelgymEnv(env_id, **kwargs)


def __getattr__(name: str):
    """``wheelgym.sb3``, ``wheelgym.torchrl`` and ``wheelgym.rllib`` are imported on first use,
    so that a plain ``import wheelgym`` needs neither stable-baselines3, torch nor Ray."""
    if name in ("sb3", "torchrl", "rllib", "tricycle", "program"):
        import importlib

        return importlib.import_module(f"{__name__}.{name}")
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _register() -> None:
    import gymnasium as gym

    for env_id in _native.env_ids():
        name = f"wheelgym/{env_id}"
        if name in gym.registry:
            continue
        gym.register(
            id=name,
            entry_point="wheelgym.env:WheelgymEnv",
            vector_entry_point="wheelgym.vector:make_vec",
            kwargs={"env_id": env_id},
            disable_env_checker=False,
        )


_register()
