"""wheelgym batches as torchrl environments.

>>> import wheelgym.torchrl
>>> env = wheelgym.torchrl.make_env("LineFollow-v0", num_envs=16, seed=0)
>>> td = env.rollout(100, break_when_any_done=False)   # partial resets where episodes end
>>> td["next", "observation"].shape
torch.Size([16, 100, 4])

:class:`WheelgymTorchRLEnv` is a :class:`torchrl.envs.EnvBase` with ``batch_size=[N]`` built
directly on the native batch (autoreset disabled): torchrl drives the resets itself, through
``"_reset"`` masks, as it does for its own batched envs. Keys: ``"observation"`` (float32,
bounded by the declared per-entry limits), ``"action"`` (float32 in [-1, 1]), ``"reward"``
(float32 ``[N, 1]``), ``"done"``, ``"terminated"``, ``"truncated"`` (bool ``[N, 1]``;
``truncated`` is the time limit, ``done = terminated | truncated``).

Every tensor this env returns is a fresh copy: the native batch overwrites its output arrays
in place at every step, while torchrl's collectors and replay buffers keep tensordicts across
steps.

This module is ``wheelgym.torchrl``; inside it, ``import torchrl`` is the ``torchrl`` package
(imports are absolute), never this module.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from . import _native
from ._common import NativeBatchMixin
from ._spaces import DiscreteActions
from ._args import check_common
from ._backend import open_batch
from .errors import ActionError, ConfigError, WheelgymError

__all__ = ["WheelgymTorchRLEnv", "make_env"]

_U64_MAX = 2**64 - 1


def _bounded_or_unbounded(
    entries: list[tuple[str, str, float, float, str]], batch: int, device: torch.device
) -> Bounded | Unbounded:
    """A float32 spec of shape ``[batch, len(entries)]`` with the entries' bounds: Unbounded
    when every bound is infinite, else Bounded (infinite bounds stay infinite), as torchrl's
    own conversion of a gymnasium Box."""
    low = torch.tensor([e[2] for e in entries], dtype=torch.float32)
    high = torch.tensor([e[3] for e in entries], dtype=torch.float32)
    shape = (batch, len(entries))
    if bool(low.isinf().all()) and bool(high.isinf().all()):
        return Unbounded(shape=shape, dtype=torch.float32, device=device)
    return Bounded(
        low=low.expand(shape).clone(), high=high.expand(shape).clone(), shape=shape, dtype=torch.float32, device=device
    )


def _check_seed(seed: Any, what: str) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= int(seed) <= _U64_MAX:
        raise ConfigError(f"{what}: expected an integer in [0, 2**64), got {seed!r}")
    return int(seed)


class WheelgymTorchRLEnv(NativeBatchMixin, EnvBase):
    """N envs of one wheelgym environment as a torchrl ``EnvBase`` with ``batch_size=[N]``.

    Resets: ``reset()`` resets every env; a ``"_reset"`` entry (bool, shape ``[N]`` or
    ``[N, 1]``) resets only those envs, and the returned tensordict carries every env's
    observation (the current one for the envs not reset). An env whose episode ended must
    be reset before the next step (torchrl's rollouts and collectors do so); stepping it
    raises :class:`wheelgym.WheelgymError`.

    Seeding: env ``i`` of a batch seeded ``s`` draws from its own stream ``(s, i)``.
    ``set_seed(s)`` applies at each env's next reset (normally the next full ``reset()``),
    and returns the next seed as torchrl's envs do.

    Errors: NaN, infinite or out-of-range actions raise :class:`wheelgym.ActionError`
    before anything is stepped: the state and the last outputs are unchanged.

    Partial steps (a ``"_step"`` mask, from ``rollout(break_when_all_done=True)``) are not
    supported: the native batch steps every env.
    """

    def __init__(
        self,
        env_id: str,
        num_envs: int = 1,
        *,
        config: str | os.PathLike[str] | dict[str, Any] | None = None,
        overrides: dict[str, Any] | None = None,
        seed: int = 0,
        num_threads: int | None = None,
        device: torch.device | str | int = "cpu",
        backend: str = "inprocess",
        server: str | None = None,
        timeout: float = 60.0,
    ) -> None:
        check_common(num_envs, seed, backend, server)
        if env_id.startswith("wheelgym/"):
            env_id = env_id[len("wheelgym/") :]
        n = int(num_envs)
        batch, self._local_server = open_batch(
            env_id, n, config=config, overrides=overrides, seed=int(seed), autoreset_mode="disabled",
            num_threads=num_threads, backend=backend, server=server, timeout=timeout,
        )
        super().__init__(device=device, batch_size=torch.Size([n]))
        self._batch = batch
        self.env_id = env_id
        self.num_envs = n
        self._obs = np.zeros((n, len(batch.observation_entries)), dtype=np.float32)
        # Episode flags as torchrl sees them: set by a step, cleared by a reset of that env.
        self._terminated = np.zeros(n, dtype=np.bool_)
        self._truncated = np.zeros(n, dtype=np.bool_)
        # A seed given to set_seed, applied to each env at its next reset.
        self._pending_seed: int | None = None
        self._pending = np.zeros(n, dtype=np.bool_)
        self._make_specs()
        self.is_closed = False

    def _make_specs(self) -> None:
        n, dev, b = self.num_envs, self.device, self._batch
        self.observation_spec = Composite(
            observation=_bounded_or_unbounded(b.observation_entries, n, dev), shape=(n,), device=dev
        )
        if b.discrete_actions is not None:
            # A Discrete(n) task: one integer choice per env (torchrl's Categorical).
            self._discrete = DiscreteActions(b.discrete_actions, n)
            self.action_spec = Categorical(n=b.discrete_actions, shape=(n,), dtype=torch.int64, device=dev)
        else:
            self._discrete = None
            action = _bounded_or_unbounded(b.action_entries, n, dev)
            if not isinstance(action, Bounded):  # pragma: no cover - every task bounds its actions
                raise WheelgymError(f"{self.env_id}: unbounded action space")
            self.action_spec = action
        self.reward_spec = Unbounded(shape=(n, 1), dtype=torch.float32, device=dev)
        flag = Categorical(n=2, shape=(n, 1), dtype=torch.bool, device=dev)
        self.done_spec = Composite(done=flag.clone(), terminated=flag.clone(), truncated=flag.clone(), shape=(n,), device=dev)

    # ------------------------------------------------------------------ EnvBase
    def _tensor(self, a: np.ndarray) -> torch.Tensor:
        """A torch copy of ``a`` on the env's device (never a view of a native buffer)."""
        t = torch.from_numpy(np.array(a))  # one copy (the native arrays may be read-only views)
        if self.device is None or self.device.type == "cpu":
            return t
        return t.to(self.device)

    def _flags(self) -> dict[str, torch.Tensor]:
        term = self._tensor(self._terminated).unsqueeze(-1)
        trunc = self._tensor(self._truncated).unsqueeze(-1)
        return {"done": term | trunc, "terminated": term, "truncated": trunc}

    def _reset_mask(self, tensordict: TensorDictBase | None) -> np.ndarray | None:
        """The envs to reset as a bool array ``[N]``, or None for all."""
        if tensordict is None:
            return None
        r = tensordict.get("_reset", None)
        if r is None:
            return None
        if r.ndim == 0 or r.shape[0] != self.num_envs:
            n = self.num_envs
            raise ActionError(f"_reset: expected a bool tensor of shape [{n}] or [{n}, 1], got {tuple(r.shape)}")
        mask = r.reshape(self.num_envs, -1).any(-1).cpu().numpy()
        return None if mask.all() else mask

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs: Any) -> TensorDictBase:
        self._check_open()
        mask = self._reset_mask(tensordict)
        selected = np.ones(self.num_envs, dtype=np.bool_) if mask is None else mask
        if self._pending_seed is None:
            self._obs = self._batch.reset(None, mask)
        else:
            seeded = selected & self._pending
            unseeded = selected & ~self._pending
            if seeded.all():
                self._obs = self._batch.reset(self._pending_seed, None)
            else:
                if seeded.any():
                    self._obs = self._batch.reset(self._pending_seed, seeded)
                if unseeded.any():
                    self._obs = self._batch.reset(None, unseeded)
            self._pending &= ~selected
            if not self._pending.any():
                self._pending_seed = None
        self._terminated[selected] = False
        self._truncated[selected] = False
        return TensorDict(
            {"observation": self._tensor(self._obs), **self._flags()}, batch_size=self.batch_size, device=self.device
        )

    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        self._check_open()
        partial = tensordict.get("_step", None)
        if partial is not None and not bool(partial.all()):
            raise NotImplementedError(
                "wheelgym.torchrl: partial steps ('_step', from rollout(break_when_all_done=True)) are not supported: "
                "the native batch steps every env; use break_when_any_done=True, or False (done envs are reset)"
            )
        action = tensordict.get("action")
        if action.device.type != "cpu":
            action = action.cpu()
        action = action.detach()
        if self._discrete is not None:
            if action.dtype.is_floating_point or action.dtype == torch.bool:
                raise ActionError(f"action: expected an integer tensor (Discrete({self._discrete.n})), got {action.dtype}")
            obs, rewards, terminated, truncated, _ = self._batch.step(self._discrete.rows(action.numpy()))
            return self._step_outputs(obs, rewards, terminated, truncated)
        if action.dtype != torch.float32:
            action = action.to(torch.float32)
        if not action.is_contiguous():
            action = action.contiguous()
        # Zero-copy for a CPU float32 contiguous tensor: the array shares the tensor's memory.
        obs, rewards, terminated, truncated, _ = self._batch.step(action.numpy())
        return self._step_outputs(obs, rewards, terminated, truncated)

    def _step_outputs(self, obs, rewards, terminated, truncated) -> TensorDictBase:
        self._obs = obs
        np.copyto(self._terminated, terminated)
        np.copyto(self._truncated, truncated)
        return TensorDict(
            {
                "observation": self._tensor(obs),
                "reward": self._tensor(rewards).unsqueeze(-1),
                **self._flags(),
            },
            batch_size=self.batch_size,
            device=self.device,
        )

    def _set_seed(self, seed: int | None) -> None:
        if seed is None:
            return
        self._pending_seed = _check_seed(seed, "set_seed")
        self._pending[:] = True

    # ------------------------------------------------------------------ read-outs
    def baseline_actions(self) -> torch.Tensor:
        """The paper's baseline controller's actions for the current sensor readings, ``[N, A]``
        (a ``Discrete(n)`` task's: int64 choices ``[N]``)."""
        self._check_open()
        a = self._batch.baseline_actions()
        if self._discrete is not None:
            a = DiscreteActions.choices(a)
        return torch.from_numpy(a).to(self.device)

    def close(self, *, raise_if_closed: bool = True) -> None:
        """Releases the native batch."""
        self.is_closed = True
        self._release_native()

    def _check_open(self) -> None:
        if self._batch.closed:
            raise WheelgymError("the environment is closed")

    def __repr__(self) -> str:
        return f"WheelgymTorchRLEnv({self.env_id!r}, num_envs={self.num_envs}, device={self.device})"


def make_env(env_id: str, num_envs: int = 1, **kwargs: Any) -> WheelgymTorchRLEnv:
    """A torchrl env of ``num_envs`` envs of ``env_id`` (with or without the ``wheelgym/``
    prefix), ``batch_size=[num_envs]``; the keyword arguments are
    :class:`WheelgymTorchRLEnv`'s: ``config`` (a TOML path, a dict, or None for the shipped
    default), ``overrides`` (dotted keys), ``seed`` (env ``i`` gets stream ``i``),
    ``num_threads``, ``device``, ``backend`` (``"inprocess"`` or ``"server"``), ``server`` and
    ``timeout`` as for :func:`wheelgym.make_vec`.
    """
    return WheelgymTorchRLEnv(env_id, num_envs, **kwargs)
