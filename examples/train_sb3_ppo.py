"""Train stable-baselines3's PPO to follow the line of the default LineFollow-v0 oval.

    python examples/train_sb3_ppo.py                 # until it follows the oval (capped)
    python examples/train_sb3_ppo.py --minutes 1     # a one-minute budget

The agent sees what the baseline controller sees: the ruler signal and detected flag, and the
encoder wheel speeds; it sets the two motor voltages every 10 ms. Observations and rewards are
normalized by SB3's VecNormalize. Every ``--eval-every`` steps the deterministic policy drives
one full default episode (30 s); training stops as soon as it *follows the oval*: an episode of
the full 30 s without losing the line, more than 25 m along it. It also stops at
``--total-steps`` or when the ``--minutes`` budget is spent.

Writes to ``--out`` (default ``out/``): the model (``sb3_ppo_line_follow.zip``), the
VecNormalize statistics (``sb3_ppo_vecnormalize.pkl``), and the agent's trajectory over the
course beside the baseline controller's (``sb3_ppo_trajectory.png``). To drive with it again:

    venv = VecNormalize.load("out/sb3_ppo_vecnormalize.pkl", wheelgym.sb3.make_vec_env("LineFollow-v0"))
    venv.training, venv.norm_reward = False, False
    model = PPO.load("out/sb3_ppo_line_follow.zip", env=venv)

On the 2-core development machine the default run follows the oval after 40k-100k env-steps
(5-10 s; return ~25-30, the baseline's is 31.3); one minute (``--minutes 1``, ~900k steps)
reaches a return of ~58: the agent follows the line at ~2 m/s, twice the baseline's speed.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import torch
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.vec_env import VecNormalize

import wheelgym
import wheelgym.sb3
from wheelgym.render import scene_of

ENV_ID = "LineFollow-v0"
FOLLOW_DISTANCE = 25.0  # m along the line in one 30 s episode

# PPO settings that learn to follow the default oval (see the report in --help's epilog).
GAMMA = 0.995
PPO_KWARGS = dict(
    learning_rate=3e-4,
    n_steps=256,  # per env: 256 x num_envs steps per rollout
    batch_size=1024,
    n_epochs=10,
    gamma=GAMMA,
    gae_lambda=0.95,
    clip_range=0.2,
    ent_coef=0.0,
    vf_coef=0.5,
    max_grad_norm=0.5,
    policy_kwargs=dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-1.0),
)


def evaluate(model: PPO, train_env: VecNormalize, seed: int) -> dict:
    """One deterministic episode on a fresh default env, with the training statistics;
    returns its episode info and the trajectory of A."""
    env = wheelgym.sb3.make_vec_env(ENV_ID, num_envs=1, seed=seed)
    venv = VecNormalize(env, training=False, norm_reward=False, gamma=GAMMA)
    venv.obs_rms = train_env.obs_rms.copy()
    obs = venv.reset()
    xs, ys = [], []
    while True:
        s = env.state()
        xs.append(float(s["x"][0]))
        ys.append(float(s["y"][0]))
        action, _ = model.predict(obs, deterministic=True)
        obs, _, dones, infos = venv.step(action)
        if dones[0]:
            ep = dict(infos[0]["episode"], end_reason=infos[0]["end_reason"])
            # The painted line is the first shape of the env's scene.
            ep["course"] = np.array(scene_of(env.native, 0)["panels"][0]["shapes"][0]["points"])
            venv.close()
            ep["xy"] = np.array([xs, ys]).T
            return ep


def follows(ep: dict) -> bool:
    return ep["end_reason"] == "time_limit" and ep["distance"] > FOLLOW_DISTANCE


def baseline_episode(seed: int) -> dict:
    """The baseline controller (venv.baseline_actions()) over one default episode."""
    venv = wheelgym.make_vec(ENV_ID, num_envs=1, seed=seed)
    venv.reset(seed=seed)
    xs, ys = [], []
    while True:
        s = venv.state()
        xs.append(float(s["x"][0]))
        ys.append(float(s["y"][0]))
        _, _, term, trunc, info = venv.step(venv.baseline_actions())
        if term[0] or trunc[0]:
            ep = {k: v[0] for k, v in info["episode"].items()}
            ep["xy"] = np.array([xs, ys]).T
            venv.close()
            return ep


class Progress(BaseCallback):
    """Evaluates every ``every`` steps (and when the time budget is spent); stops at the first
    evaluation that follows the oval if ``stop_when_following``, and when the budget is spent."""

    def __init__(self, every: int, deadline: float | None, seed: int, stop_when_following: bool) -> None:
        super().__init__()
        self.every, self.deadline, self.seed = every, deadline, seed
        self.stop_when_following = stop_when_following
        self.next_eval = every
        self.last: dict | None = None
        self.last_at = -1
        self.followed_at: tuple[int, float] | None = None
        self.eval_time = 0.0
        self.t0 = time.perf_counter()

    def _on_step(self) -> bool:
        out_of_time = self.deadline is not None and time.perf_counter() >= self.deadline
        if self.num_timesteps >= self.next_eval or out_of_time:
            self.next_eval = self.num_timesteps + self.every
            t = time.perf_counter()
            ep = evaluate(self.model, self.training_env, self.seed)
            self.eval_time += time.perf_counter() - t
            self.last, self.last_at = ep, self.num_timesteps
            el = time.perf_counter() - self.t0
            print(
                f"  {self.num_timesteps:>9} steps {el:6.1f} s  eval: return {ep['r']:7.3f}, {ep['distance']:6.2f} m "
                f"in {ep['t']:5.2f} s, {ep['end_reason']}, mean |dev| {1000 * ep['mean_abs_deviation']:.1f} mm",
                flush=True,
            )
            if follows(ep):
                if self.followed_at is None:
                    self.followed_at = (self.num_timesteps, el)
                if self.stop_when_following:
                    return False
        return not out_of_time


def plot(path: Path, agent: dict, baseline: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    course = agent["course"]
    fig, axes = plt.subplots(1, 2, figsize=(12, 4.8), sharex=True, sharey=True)
    for ax, ep, name in [(axes[0], agent, "PPO agent"), (axes[1], baseline, "baseline (4.8)-(4.9)")]:
        ax.plot(course[:, 0], course[:, 1], color="0.75", lw=6, label="line", solid_capstyle="round")
        ax.plot(ep["xy"][:, 0], ep["xy"][:, 1], lw=1.2, label="axle midpoint A")
        ax.plot(*ep["xy"][0], "go", label="start")
        ax.set_title(f"{name}: return {ep['r']:.2f}, {ep['distance']:.1f} m in {ep['t']:.1f} s, {ep['end_reason']}")
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("y (m)")
    axes[0].legend(loc="center", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--total-steps", type=int, default=10_000_000, help="cap on training env-steps (default 1e7)")
    p.add_argument(
        "--minutes", type=float, default=None,
        help="train for this wall-clock budget (evaluating on the way) instead of stopping when the agent follows the oval",
    )
    p.add_argument("--num-envs", type=int, default=16, help="envs in the batch (default 16)")
    p.add_argument("--seed", type=int, default=0, help="seed of the envs, PPO and torch (default 0)")
    p.add_argument(
        "--eval-every", type=int, default=None,
        help="env-steps between evaluations (default 20000, or 100000 with --minutes)",
    )
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out/)")
    p.add_argument(
        "--backend", choices=["inprocess", "server"], default="inprocess",
        help="step the batch in this process, or on an env server over shared memory (default inprocess)",
    )
    p.add_argument(
        "--server", default=None,
        help="with --backend server: the name of a running server (default: start a private one)",
    )
    args = p.parse_args()
    if args.eval_every is None:
        args.eval_every = 20_000 if args.minutes is None else 100_000
    args.out.mkdir(parents=True, exist_ok=True)
    # A small MLP: one torch thread is fastest (more threads contend with each other).
    torch.set_num_threads(1)

    backend = {"backend": args.backend, "server": args.server} if args.backend == "server" else {}
    venv = VecNormalize(wheelgym.sb3.make_vec_env(ENV_ID, num_envs=args.num_envs, seed=args.seed, **backend), gamma=GAMMA)
    model = PPO("MlpPolicy", venv, seed=args.seed, device="cpu", verbose=0, **PPO_KWARGS)
    until = f"for {args.minutes:g} min" if args.minutes is not None else "until it follows the oval"
    where = "in-process" if args.backend == "inprocess" else f"on env server `{venv.venv.native.server}`"
    print(f"PPO on {ENV_ID}, {args.num_envs} envs {where}, seed {args.seed}: training {until} (at most {args.total_steps} steps)")
    start = time.perf_counter()
    deadline = None if args.minutes is None else start + 60.0 * args.minutes
    cb = Progress(args.eval_every, deadline, args.seed, stop_when_following=args.minutes is None)
    model.learn(args.total_steps, callback=cb)
    train_time = time.perf_counter() - start
    steps = model.num_timesteps

    agent = cb.last if cb.last is not None and cb.last_at == steps else evaluate(model, venv, args.seed)
    base = baseline_episode(args.seed)
    model.save(args.out / "sb3_ppo_line_follow.zip")
    venv.save(str(args.out / "sb3_ppo_vecnormalize.pkl"))
    plot(args.out / "sb3_ppo_trajectory.png", agent, base)

    # The simulator alone, for scale: the same batch size stepped with the baseline's actions.
    sim = wheelgym.make_vec(ENV_ID, num_envs=args.num_envs, seed=args.seed, **backend)
    sim.reset(seed=args.seed)
    t = time.perf_counter()
    for _ in range(2000):
        sim.step(sim.baseline_actions())
    sim_rate = 2000 * args.num_envs / (time.perf_counter() - t)
    sim.close()

    learn_time = train_time - cb.eval_time
    print(
        f"trained {steps} env-steps in {train_time:.1f} s ({cb.eval_time:.1f} s of it evaluating): "
        f"{steps / learn_time:,.0f} env-steps/s with PPO collecting and learning "
        f"(the simulator alone: {sim_rate:,.0f} env-steps/s)"
    )
    if cb.followed_at is not None:
        print(f"first followed the oval after {cb.followed_at[0]} env-steps, {cb.followed_at[1]:.1f} s")
    verdict = "follows the oval" if follows(agent) else "does not follow the oval"
    for name, ep in [("agent", agent), ("baseline", base)]:
        print(
            f"{name:<8} return {ep['r']:7.3f}  {ep['distance']:6.2f} m in {ep['t']:5.2f} s  {ep['end_reason']:<10} "
            f"mean |dev| {1000 * ep['mean_abs_deviation']:5.1f} mm" + (f"  ({verdict})" if name == "agent" else "")
        )
    print(f"wrote {args.out / 'sb3_ppo_line_follow.zip'}, {args.out / 'sb3_ppo_vecnormalize.pkl'}, {args.out / 'sb3_ppo_trajectory.png'}")
    venv.close()


if __name__ == "__main__":
    main()
