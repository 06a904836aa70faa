"""Train a PPO policy on LineFollow-v0 with torchrl, on the native batch (wheelgym.torchrl).

    python examples/train_torchrl_ppo.py                      # default LineFollow-v0
    python examples/train_torchrl_ppo.py --total-frames 2000000 --num-envs 32 --minutes 10

A torchrl Collector drives `wheelgym.torchrl.make_env(...)` (batch_size [N], partial resets
where episodes end); PPO with ClipPPOLoss, GAE and a TanhNormal actor; observations scaled by
their declared bounds (ObservationNorm). Prints the collection and training throughput, and at
the end the mean return of the trained policy (deterministic), of a random policy and of the
paper's baseline controller (`venv.baseline_actions()` on a `wheelgym.make_vec(...)`), all
over one episode of each of N envs seeded alike. Saves the policy to OUT/torchrl_ppo_policy.pt
(see `load_policy`).

With the defaults (32 envs, 128 steps per env per batch, 4 epochs of minibatches of 1024,
Adam 3e-4 decaying linearly, gamma 0.995, lambda 0.95, clip 0.2, entropy 1e-3, rewards x100
for the loss, 64x64 tanh MLPs, state-independent std starting at 0.5) on the 2-core
development machine: ~18k frames/s overall (~30k/s while collecting); the policy passes the
baseline controller's 31.3 after ~1M frames (~1 min) and reaches 55.5 (56.6 m in 30 s at
~1.9 m/s, mean |deviation| 23 mm) after 3M frames (2 min 45 s). With gamma 0.99 (a 1-s
horizon) it only learns to race down the first straight and loses the line at the first
bend (return ~3).
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.envs import Compose, ObservationNorm, RewardSum, TransformedEnv
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.modules import MLP, ProbabilisticActor, TanhNormal, ValueOperator
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

try:  # torchrl >= 0.11 names the single-process collector `Collector`
    from torchrl.collectors import Collector
except ImportError:  # pragma: no cover - older torchrl
    from torchrl.collectors import SyncDataCollector as Collector

import wheelgym
import wheelgym.torchrl


# Where the batches step: in this process (default) or on an env server (--backend server).
BACKEND: dict[str, Any] = {}


def make_env(num_envs: int, seed: int, overrides: dict[str, Any] | None = None, config: Any = None) -> TransformedEnv:
    """The torchrl env with observations scaled to about [-1, 1] by their declared bounds,
    and the running episode return (``episode_reward``) for logging."""
    base = wheelgym.torchrl.make_env("LineFollow-v0", num_envs, config=config, overrides=overrides, seed=seed, **BACKEND)
    norm = ObservationNorm(**obs_norm_args(base), in_keys=["observation"], standard_normal=True)
    return TransformedEnv(base, Compose(norm, RewardSum()))


def obs_norm_args(base: wheelgym.torchrl.WheelgymTorchRLEnv) -> dict[str, torch.Tensor]:
    """(obs - loc) / scale maps each bounded entry's [low, high] to [-1, 1]; unbounded entries pass through."""
    low = torch.tensor([e[2] for e in base.native.observation_entries])
    high = torch.tensor([e[3] for e in base.native.observation_entries])
    finite = low.isfinite() & high.isfinite()
    loc = torch.where(finite, (low + high) / 2, torch.zeros_like(low))
    scale = torch.where(finite, (high - low) / 2, torch.ones_like(low))
    return {"loc": loc, "scale": scale}


def make_actor(
    obs_dim: int, act_dim: int, action_spec: Any, num_cells: tuple[int, ...] = (64, 64), init_std: float = 0.5
) -> ProbabilisticActor:
    """A TanhNormal policy over [-1, 1]^act_dim; its scale is a learned state-independent
    parameter (initial std ``init_std`` before the tanh)."""
    net = MLP(in_features=obs_dim, out_features=act_dim, num_cells=list(num_cells), activation_class=nn.Tanh)
    with torch.no_grad():
        net[-1].weight.mul_(0.01)
        net[-1].bias.zero_()
    module = nn.Sequential(net, _AddStateIndependentScale(act_dim, init_std))
    return ProbabilisticActor(
        TensorDictModule(module, in_keys=["observation"], out_keys=["loc", "scale"]),
        in_keys=["loc", "scale"],
        spec=action_spec,
        distribution_class=TanhNormal,
        distribution_kwargs={"low": -1.0, "high": 1.0, "tanh_loc": False},
        return_log_prob=True,
    )


class _AddStateIndependentScale(nn.Module):
    def __init__(self, act_dim: int, init_std: float) -> None:
        super().__init__()
        self.log_std = nn.Parameter(torch.full((act_dim,), math.log(init_std)))

    def forward(self, loc: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return loc, self.log_std.clamp(-5.0, 1.0).exp().expand_as(loc)


def _policy_std(actor: nn.Module) -> float:
    """The mean std (before the tanh) of the actor's Gaussian."""
    return float(next(p for n, p in actor.named_parameters() if n.endswith("log_std")).detach().exp().mean())


def make_critic(obs_dim: int, num_cells: tuple[int, ...] = (64, 64)) -> ValueOperator:
    net = MLP(in_features=obs_dim, out_features=1, num_cells=list(num_cells), activation_class=nn.Tanh)
    return ValueOperator(net, in_keys=["observation"])


# ---------------------------------------------------------------------------- evaluation
def _first_episode_returns(rewards: torch.Tensor, done: torch.Tensor) -> np.ndarray:
    """Per env (rows), the sum of rewards up to and including its first done."""
    done = done.reshape(done.shape[0], -1).bool()
    rewards = rewards.reshape(rewards.shape[0], -1)
    before = torch.cumsum(done.int(), dim=1) - done.int() == 0  # steps up to the first done
    return (rewards * before).sum(1).double().numpy()


def evaluate_policy(
    policy: Callable | None, num_envs: int, seed: int, overrides: dict[str, Any] | None = None, config: Any = None
) -> np.ndarray:
    """Returns of one episode of each of ``num_envs`` envs under ``policy`` (deterministic:
    the tanh of the mean), or under uniform random actions when ``policy`` is None."""
    env = make_env(num_envs, seed, overrides, config)
    steps = env.base_env.max_episode_steps
    with torch.no_grad(), set_exploration_type(ExplorationType.DETERMINISTIC):
        td = env.rollout(steps, policy, break_when_any_done=False)
    env.close()
    return _first_episode_returns(td["next", "reward"], td["next", "done"])


def evaluate_baseline(num_envs: int, seed: int, overrides: dict[str, Any] | None = None, config: Any = None) -> np.ndarray:
    """Returns of one episode of each env under the paper's baseline controller."""
    venv = wheelgym.make_vec("LineFollow-v0", num_envs, config=config, overrides=overrides, seed=seed, autoreset_mode="disabled")
    venv.reset()
    returns = np.zeros(num_envs)
    running = np.ones(num_envs, dtype=bool)
    while running.any():
        _, r, term, trunc, _ = venv.step(venv.baseline_actions())
        returns += np.where(running, r, 0.0)
        ended = term | trunc
        running &= ~ended
        if ended.any():
            venv.reset(options={"reset_mask": ended.copy()})
    venv.close()
    return returns


# ---------------------------------------------------------------------------- training
def train(
    total_frames: int = 1_000_000,
    num_envs: int = 32,
    seed: int = 0,
    *,
    out: str | Path | None = "out",
    minutes: float | None = None,
    overrides: dict[str, Any] | None = None,
    config: Any = None,
    train_overrides: dict[str, Any] | None = None,
    steps_per_env: int = 128,
    epochs: int = 4,
    minibatch_size: int = 1024,
    lr: float = 3e-4,
    gamma: float = 0.995,
    lmbda: float = 0.95,
    entropy_coeff: float = 1e-3,
    num_cells: tuple[int, ...] = (64, 64),
    init_std: float = 0.5,
    reward_scale: float = 100.0,
    eval_envs: int = 16,
    torch_threads: int | None = 1,
    log: Callable[[str], None] | None = print,
) -> dict[str, Any]:
    """Trains PPO and evaluates it; returns the figures (and the actor under ``"actor"``).

    ``overrides`` (and ``config``) define the task, for training and evaluation;
    ``train_overrides`` apply on top of them during training only (e.g. random starting
    points along the course). ``reward_scale`` multiplies the rewards seen by the loss
    (LineFollow's per-step rewards are about 0.01); reported returns are unscaled."""
    log = log or (lambda s: None)
    threads = torch.get_num_threads()
    if torch_threads is not None:
        torch.set_num_threads(torch_threads)  # small networks: one thread, the other core steps the envs
    try:
        torch.manual_seed(seed)
        np.random.seed(seed)
        env = make_env(num_envs, seed, {**(overrides or {}), **(train_overrides or {})} or None, config)
        obs_dim = env.observation_spec["observation"].shape[-1]
        act_dim = env.action_spec.shape[-1]
        actor = make_actor(obs_dim, act_dim, env.action_spec, num_cells, init_std)
        critic = make_critic(obs_dim, num_cells)
        with torch.no_grad():  # initialize lazy shapes
            td = env.reset()
            actor(td)
            critic(td)
        frames_per_batch = num_envs * steps_per_env
        total_frames = max(frames_per_batch, total_frames // frames_per_batch * frames_per_batch)
        extra = {}
        if "auto_register_policy_transforms" in inspect.signature(Collector.__init__).parameters:
            extra["auto_register_policy_transforms"] = False  # the policy is feed-forward: nothing to add
        collector = Collector(env, actor, frames_per_batch=frames_per_batch, total_frames=total_frames, **extra)
        advantage = GAE(gamma=gamma, lmbda=lmbda, value_network=critic, average_gae=False)
        loss_module = ClipPPOLoss(
            actor,
            critic,
            clip_epsilon=0.2,
            entropy_coeff=entropy_coeff,
            critic_coeff=0.5,
            loss_critic_type="l2",
            normalize_advantage=True,
        )
        optim = torch.optim.Adam(loss_module.parameters(), lr=lr)
        n_updates = total_frames // frames_per_batch
        sched = torch.optim.lr_scheduler.LambdaLR(optim, lambda k: max(0.1, 1.0 - k / n_updates))

        start = time.perf_counter()
        collect_time = 0.0
        frames = 0
        finished_returns: list[float] = []
        t_collect = time.perf_counter()
        for it, data in enumerate(collector):
            collect_time += time.perf_counter() - t_collect
            frames += data.numel()
            ended = data["next", "done"].squeeze(-1)
            finished_returns += data["next", "episode_reward"].squeeze(-1)[ended].tolist()
            data["next", "reward"] = data["next", "reward"] * reward_scale
            with torch.no_grad():
                advantage(data)
            flat = data.reshape(-1)
            for _ in range(epochs):
                perm = torch.randperm(flat.numel())
                for k in range(0, flat.numel(), minibatch_size):
                    batch = flat[perm[k : k + minibatch_size]]
                    losses = loss_module(batch)
                    loss = losses["loss_objective"] + losses["loss_critic"] + losses["loss_entropy"]
                    optim.zero_grad()
                    loss.backward()
                    nn.utils.clip_grad_norm_(loss_module.parameters(), 0.5)
                    optim.step()
            sched.step()
            collector.update_policy_weights_()
            elapsed = time.perf_counter() - start
            if it % 10 == 0 or frames >= total_frames:
                recent = np.mean(finished_returns[-64:]) if finished_returns else float("nan")
                log(
                    f"frames {frames:>9d}  episodes {len(finished_returns):>6d}  return(last 64) {recent:8.3f}  "
                    f"std {_policy_std(actor):.3f}  "
                    f"{frames / elapsed:8.0f} frames/s overall, {frames / max(collect_time, 1e-9):8.0f} collecting"
                )
            if minutes is not None and elapsed > minutes * 60:
                log(f"time budget of {minutes} min reached")
                break
            t_collect = time.perf_counter()
        collector.shutdown()
        env.close()
        elapsed = time.perf_counter() - start

        eval_seed = seed + 10_000
        trained = evaluate_policy(actor, eval_envs, eval_seed, overrides, config)
        rand = evaluate_policy(None, eval_envs, eval_seed, overrides, config)
        base = evaluate_baseline(eval_envs, eval_seed, overrides, config)
        result = {
            "frames": frames,
            "seconds": elapsed,
            "frames_per_second": frames / elapsed,
            "collect_frames_per_second": frames / max(collect_time, 1e-9),
            "return_trained": float(trained.mean()),
            "return_random": float(rand.mean()),
            "return_baseline": float(base.mean()),
            "actor": actor,
        }
        log(
            f"trained {frames} frames in {elapsed:.1f} s ({result['frames_per_second']:.0f} frames/s overall, "
            f"{result['collect_frames_per_second']:.0f} frames/s collecting)"
        )
        log(
            f"mean return over {eval_envs} episodes: trained policy {result['return_trained']:.3f}, "
            f"random policy {result['return_random']:.3f}, baseline controller {result['return_baseline']:.3f}"
        )
        if out is not None:
            path = Path(out)
            path.mkdir(parents=True, exist_ok=True)
            path = path / "torchrl_ppo_policy.pt"
            torch.save(
                {
                    "actor_state_dict": actor.state_dict(),
                    "obs_dim": obs_dim,
                    "act_dim": act_dim,
                    "num_cells": tuple(num_cells),
                    "env_id": "LineFollow-v0",
                    "overrides": overrides,
                    "config": str(config) if isinstance(config, (str, Path)) else config,
                    "results": {k: v for k, v in result.items() if k != "actor"},
                },
                path,
            )
            result["path"] = str(path)
            log(f"policy saved to {path}")
        return result
    finally:
        torch.set_num_threads(threads)


def load_policy(path: str | Path, num_envs: int = 1, seed: int = 0) -> tuple[ProbabilisticActor, TransformedEnv]:
    """The saved actor and a matching env (with its observation scaling)."""
    saved = torch.load(path, weights_only=False)
    env = make_env(num_envs, seed, saved["overrides"], saved.get("config"))
    actor = make_actor(saved["obs_dim"], saved["act_dim"], env.action_spec, saved["num_cells"])
    actor.load_state_dict(saved["actor_state_dict"])
    return actor, env


def _parse_set(item: str) -> tuple[str, Any]:
    key, sep, raw = item.partition("=")
    if not sep:
        raise argparse.ArgumentTypeError(f"--set: expected KEY=VALUE, got {item!r}")
    try:
        value = json.loads(raw)
    except json.JSONDecodeError:
        value = raw
    return key.strip(), value


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--total-frames", type=int, default=3_000_000)
    p.add_argument("--num-envs", type=int, default=32)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="out", help="directory for the saved policy")
    p.add_argument("--minutes", type=float, default=None, help="wall-clock budget for training (then evaluates and saves)")
    p.add_argument("--config", default=None, help="scenario TOML (default: the shipped LineFollow-v0 default)")
    p.add_argument("--set", dest="overrides", action="append", type=_parse_set, default=[], metavar="KEY=VALUE",
                   help="config override, repeatable; VALUE is JSON (e.g. --set task.time_limit=5 or "
                        "--set task.terminate_on_line_lost=false)")
    p.add_argument("--train-set", dest="train_overrides", action="append", type=_parse_set, default=[], metavar="KEY=VALUE",
                   help="config override for training only, repeatable (e.g. "
                        "--train-set 'start.arc_length={\"uniform\": [0, 10]}': start anywhere on the course)")
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--gamma", type=float, default=0.995, help="discount; 0.99 (a 1-s horizon) learns only the straight")
    p.add_argument("--entropy-coeff", type=float, default=1e-3)
    p.add_argument("--steps-per-env", type=int, default=128)
    p.add_argument("--epochs", type=int, default=4)
    p.add_argument("--init-std", type=float, default=0.5)
    p.add_argument("--eval-envs", type=int, default=16)
    p.add_argument("--backend", choices=["inprocess", "server"], default="inprocess",
                   help="step the batches in this process, or on an env server over shared memory")
    p.add_argument("--server", default=None, help="with --backend server: a running server's name (default: a private one per env)")
    a = p.parse_args()
    if a.backend == "server":
        BACKEND.update(backend="server", server=a.server)
    train(
        a.total_frames,
        a.num_envs,
        a.seed,
        out=a.out,
        minutes=a.minutes,
        config=a.config,
        overrides=dict(a.overrides) or None,
        train_overrides=dict(a.train_overrides) or None,
        lr=a.lr,
        gamma=a.gamma,
        entropy_coeff=a.entropy_coeff,
        steps_per_env=a.steps_per_env,
        epochs=a.epochs,
        init_std=a.init_std,
        eval_envs=a.eval_envs,
    )


if __name__ == "__main__":
    main()
