"""Ray RLlib: wheelgym environments for RLlib's env runners (its new API stack).

>>> import wheelgym.rllib
>>> from ray.rllib.algorithms.ppo import PPOConfig
>>> name = wheelgym.rllib.register("LineFollow-v0")          # "wheelgym/LineFollow-v0"
>>> config = (
...     PPOConfig()
...     .environment(name, env_config={"num_threads": 1})
...     .env_runners(num_env_runners=2, num_envs_per_env_runner=64,
...                  gym_env_vectorize_mode="vector_entry_point")
...     .debugging(seed=0)
... )

With ``gym_env_vectorize_mode="vector_entry_point"`` each env runner steps one native batch of
``num_envs_per_env_runner`` envs (a :class:`wheelgym.WheelgymVectorEnv`, autoreset
``next_step``, which is what RLlib's ``SingleAgentEnvRunner`` expects, and ``copy=True``: the
runner keeps each step's observation rows in its episodes, which the batch's zero-copy views
would overwrite at the next step); with RLlib's default
``"sync"`` it wraps single :class:`wheelgym.WheelgymEnv` s in gymnasium's ``SyncVectorEnv``,
which works but steps one env at a time in Python.

``env_config`` takes the keyword arguments of :func:`wheelgym.make_vec`: ``config``,
``overrides``, ``seed``, ``num_threads`` (threads of each runner's batch; default 1, since
RLlib gives each runner one CPU), ``backend`` (``"inprocess"``, or ``"server"`` to step the
batch on an env server), ``server`` (the name of a server running on the runner's node; None
starts a private one per runner), ``timeout``, ``max_episode_steps``. Any other key, or a bad value, is a
:class:`wheelgym.ConfigError` naming it, raised in the runner as it builds its env; RLlib
then fails with an error of its own and the ``ConfigError`` in the runner's log, so check the
``env_config`` in the driver first with :func:`check_env_config`.

Seeds: set ``config.debugging(seed=s)``. RLlib then resets runner ``i``'s batch with seed
``s + i`` (env ``j`` of it on stream ``j`` of that seed), so the runners sample distinct,
reproducible episodes. Without it every runner starts from ``env_config["seed"]`` (default 0)
and samples the same episodes.

Registration goes through Ray Tune's registry (``ray.tune.register_env``), which Ray shares
with every node of the cluster: call :func:`register` after ``ray.init``, in the driver.
"""

from __future__ import annotations

import functools
from typing import Any

from .errors import ConfigError

__all__ = ["ENV_CONFIG_KEYS", "check_env_config", "make_env", "register"]

#: The ``env_config`` keys :func:`make_env` understands (``num_envs`` and the worker
#: attributes come from RLlib).
ENV_CONFIG_KEYS = ("config", "overrides", "seed", "num_threads", "backend", "server", "timeout", "max_episode_steps")


def make_env(env_id: str, env_config: dict[str, Any] | None = None) -> Any:
    """The env an RLlib env runner asked for: ``env_config`` (RLlib's ``EnvContext`` or a
    dict) with ``num_envs`` gives a :class:`wheelgym.WheelgymVectorEnv` of that many envs;
    without it, one :class:`wheelgym.WheelgymEnv`. See the module's doc for the keys."""
    from .env import WheelgymEnv
    from .vector import WheelgymVectorEnv

    cfg = dict(env_config or {})
    num_envs = cfg.pop("num_envs", None)
    unknown = sorted(set(cfg) - set(ENV_CONFIG_KEYS))
    if unknown:
        raise ConfigError(
            f"env_config: unknown key(s) {', '.join(map(repr, unknown))} for {env_id}; "
            f"expected some of {', '.join(ENV_CONFIG_KEYS)}"
        )
    if num_envs is None:
        # RLlib's "sync"/"async" modes build the vector themselves from single envs (and seed
        # them seed, seed + 1, ... at the first reset); a single env is in-process.
        for key in ("num_threads", "backend", "server", "timeout"):
            if key in cfg and not (key == "backend" and cfg[key] == "inprocess"):
                raise ConfigError(
                    f"env_config: {key!r} needs gym_env_vectorize_mode='vector_entry_point' "
                    "(a single env is always in-process)"
                )
            cfg.pop(key, None)
        return WheelgymEnv(env_id, **cfg)
    cfg.setdefault("num_threads", 1 if cfg.get("backend", "inprocess") == "inprocess" else None)
    # copy=True: RLlib's episodes keep the observation rows it is given.
    return WheelgymVectorEnv(env_id, int(num_envs), copy=True, **cfg)


def check_env_config(env_id: str, env_config: dict[str, Any] | None = None, num_envs: int = 1) -> None:
    """Builds (and closes) the env ``env_config`` describes, here: raises the
    :class:`wheelgym.ConfigError` an env runner would, for a key, a config file or an override
    that is wrong, before RLlib starts its runners."""
    bare = env_id[len("wheelgym/") :] if env_id.startswith("wheelgym/") else env_id
    env = make_env(bare, {**(env_config or {}), "num_envs": int(num_envs)})
    env.close()


def register(env_id: str, name: str | None = None) -> str:
    """Registers ``env_id`` (with or without the ``wheelgym/`` prefix) with Ray Tune's env
    registry under ``name`` (default ``"wheelgym/<env_id>"``) and returns the name, to pass to
    ``AlgorithmConfig.environment``. Needs ``ray`` (``pip install "wheelgym[rllib]"``)."""
    from . import env_ids

    try:
        from ray.tune.registry import register_env
    except ImportError as e:  # pragma: no cover - depends on the install
        raise ImportError('wheelgym.rllib needs Ray RLlib: pip install "wheelgym[rllib]"') from e
    bare = env_id[len("wheelgym/") :] if env_id.startswith("wheelgym/") else env_id
    if bare not in env_ids():
        raise ConfigError(f"env_id: unknown environment {env_id!r}; this build has {', '.join(env_ids())}")
    name = f"wheelgym/{bare}" if name is None else name
    register_env(name, functools.partial(make_env, bare))
    return name
