"""Train stable-baselines3's PPO to drive the default Snake-v0 to the finish.

    python examples/train_sb3_ppo_snake.py                # until an episode finishes (capped)
    python examples/train_sb3_ppo_snake.py --minutes 2    # a two-minute budget

The agent drives in the ``navigation`` observation mode: it sees what LineFollow's agents see,
the virtual ruler's signal and detected flag on the path the on-board computer planned through
the beacons it mapped (§4: the locator, dead reckoning and the spline run on board), and the
encoder wheel speeds; it sets the two motor voltages every 10 ms. The reward is the env's:
progress through the gates, a bonus per gate and at the finish, minus penalty time for
contacts and missed gates, time and energy. Observations and rewards are normalized by SB3's
VecNormalize. Every ``--eval-every`` steps the deterministic policy drives one default
episode; training stops as soon as it *reaches the finish* (the episode terminates
``finished``), at ``--total-steps``, or when the ``--minutes`` budget is spent.

Writes to ``--out`` (default ``out/``): the model (``sb3_ppo_snake.zip``), the VecNormalize
statistics (``sb3_ppo_snake_vecnormalize.pkl``) and the agent's path beside the baseline's
(``sb3_ppo_snake.png``).

On the 2-core development machine (seed 0) the default run reaches the finish at the first
evaluation, after 50k env-steps (7 s), slowly (25.2 s) but through every gate without a
contact; a one-minute budget (``--minutes 1``, ~570k steps) finishes in 6.97 s, faster than the
baseline's 13.07 s, still cleanly (return 18.4 against the baseline's 18.0).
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

ENV_ID = "Snake-v0"
OVERRIDES = {"observation.mode": "navigation"}
GAMMA = 0.995
PPO_KWARGS = dict(
    learning_rate=3e-4,
    n_steps=256,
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


def episode(policy, seed: int, stats: VecNormalize | None = None) -> dict:
    """One episode on a fresh default env: by ``policy(obs)`` on normalized observations (with
    the training statistics ``stats``), or by the baseline when ``policy`` is None. Returns the
    episode info, the path of A and the scene at the end."""
    env = wheelgym.sb3.make_vec_env(ENV_ID, num_envs=1, seed=seed, overrides=OVERRIDES)
    venv = env
    if stats is not None:
        venv = VecNormalize(env, training=False, norm_reward=False, gamma=GAMMA)
        venv.obs_rms = stats.obs_rms.copy()
    obs = venv.reset()
    xy = []
    while True:
        s = env.state()
        xy.append((float(s["x"][0]), float(s["y"][0])))
        scene = scene_of(env.native, 0)
        action = env.baseline_actions() if policy is None else policy(obs)
        obs, _, dones, infos = venv.step(action)
        if dones[0]:
            ep = dict(infos[0]["episode"], end_reason=infos[0]["end_reason"], xy=np.array(xy), scene=scene)
            venv.close()
            return ep


class Progress(BaseCallback):
    """Evaluates every ``every`` steps; stops at the first evaluation that finishes (if
    ``stop_at_finish``) and when the time budget is spent."""

    def __init__(self, every: int, deadline: float | None, seed: int, stop_at_finish: bool) -> None:
        super().__init__()
        self.every, self.deadline, self.seed, self.stop_at_finish = every, deadline, seed, stop_at_finish
        self.next_eval = every
        self.last: dict | None = None
        self.finished_at: tuple[int, float] | None = None
        self.eval_time = 0.0
        self.t0 = time.perf_counter()

    def _on_step(self) -> bool:
        out_of_time = self.deadline is not None and time.perf_counter() >= self.deadline
        if self.num_timesteps >= self.next_eval or out_of_time:
            self.next_eval = self.num_timesteps + self.every
            t = time.perf_counter()
            model = self.model
            ep = episode(lambda o: model.predict(o, deterministic=True)[0], self.seed, self.training_env)
            self.eval_time += time.perf_counter() - t
            self.last = ep
            print(
                f"  {self.num_timesteps:>9} steps {time.perf_counter() - self.t0:6.1f} s  eval: return {ep['r']:7.2f}, "
                f"{ep['end_reason']}, gates {int(ep['gates_passed'])} passed / {int(ep['gates_missed'])} missed, "
                f"{int(ep['beacon_contacts'])} contacts, {ep['t']:.2f} s",
                flush=True,
            )
            if ep["end_reason"] == "finished":
                if self.finished_at is None:
                    self.finished_at = (self.num_timesteps, time.perf_counter() - self.t0)
                if self.stop_at_finish:
                    return False
        return not out_of_time


def plot(path: Path, agent: dict, baseline: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    fig, axes = plt.subplots(2, 1, figsize=(10, 7), sharex=True, sharey=True)
    for ax, ep, name in [(axes[0], agent, "PPO agent (navigation mode)"), (axes[1], baseline, "baseline")]:
        for sh in ep["scene"]["panels"][0]["shapes"]:
            if sh["kind"] == "circle":
                ax.add_patch(Circle(sh["centre"], sh["radius"], color="goldenrod", zorder=3))
        ax.plot(ep["xy"][:, 0], ep["xy"][:, 1], lw=1.3, label="axle midpoint A")
        ax.set_title(
            f"{name}: return {ep['r']:.1f}, {ep['end_reason']} in {ep['t']:.1f} s, "
            f"{int(ep['gates_passed'])} gates, {int(ep['beacon_contacts'])} contacts"
        )
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_ylabel("y (m)")
    axes[1].set_xlabel("x (m)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--total-steps", type=int, default=5_000_000, help="cap on training env-steps (default 5e6)")
    p.add_argument("--minutes", type=float, default=None, help="train for this wall-clock budget instead")
    p.add_argument("--num-envs", type=int, default=16, help="envs in the batch (default 16)")
    p.add_argument("--seed", type=int, default=0, help="seed of the envs, PPO and torch (default 0)")
    p.add_argument("--eval-every", type=int, default=50_000, help="env-steps between evaluations (default 50000)")
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out/)")
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)

    venv = VecNormalize(
        wheelgym.sb3.make_vec_env(ENV_ID, num_envs=args.num_envs, seed=args.seed, overrides=OVERRIDES), gamma=GAMMA
    )
    model = PPO("MlpPolicy", venv, seed=args.seed, device="cpu", verbose=0, **PPO_KWARGS)
    until = f"for {args.minutes:g} min" if args.minutes is not None else "until an episode reaches the finish"
    print(f"PPO on {ENV_ID} (navigation mode), {args.num_envs} envs, seed {args.seed}: training {until}")
    start = time.perf_counter()
    deadline = None if args.minutes is None else start + 60.0 * args.minutes
    cb = Progress(args.eval_every, deadline, args.seed, stop_at_finish=args.minutes is None)
    model.learn(args.total_steps, callback=cb)
    train_time = time.perf_counter() - start

    agent = episode(lambda o: model.predict(o, deterministic=True)[0], args.seed, venv)
    base = episode(None, args.seed)
    model.save(args.out / "sb3_ppo_snake.zip")
    venv.save(str(args.out / "sb3_ppo_snake_vecnormalize.pkl"))
    plot(args.out / "sb3_ppo_snake.png", agent, base)
    print(f"trained {model.num_timesteps} env-steps in {train_time:.1f} s ({cb.eval_time:.1f} s of it evaluating)")
    if cb.finished_at is not None:
        print(f"first reached the finish after {cb.finished_at[0]} env-steps, {cb.finished_at[1]:.1f} s")
    for name, ep in [("agent", agent), ("baseline", base)]:
        print(
            f"{name:<8} return {ep['r']:7.2f}  {ep['end_reason']:<10} in {ep['t']:5.2f} s  gates {int(ep['gates_passed'])} "
            f"passed / {int(ep['gates_missed'])} missed  {int(ep['beacon_contacts'])} contacts"
        )
    print(f"wrote {args.out / 'sb3_ppo_snake.zip'}, {args.out / 'sb3_ppo_snake_vecnormalize.pkl'}, {args.out / 'sb3_ppo_snake.png'}")
    venv.close()


if __name__ == "__main__":
    main()
