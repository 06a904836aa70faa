"""Train stable-baselines3's PPO to balance and drive the Gyrowheel-v0.

    python examples/train_sb3_ppo_gyrowheel.py                    # four minutes
    python examples/train_sb3_ppo_gyrowheel.py --minutes 0        # until an episode stays up
    python examples/train_sb3_ppo_gyrowheel.py --set observation.mode=sensors reward.speed=1

The agent sets the precession torque and the drive voltage every 10 ms. By default it observes
the ``full`` mode (the robot's sensors, the true state and the tracking errors) and the speed
error weighs 4 in the reward (``reward.speed``, default 1): with the env's defaults PPO learns
to balance within 200k steps but not to drive (standing still costs only the squared speed
error, and a voltage step swings the platform under the gyroscope). Otherwise the reward is the
env's: 1 per second upright minus the squared speed and yaw-rate errors, the squared tilt and
the effort, a fall ending the episode with a penalty of 10. Observations and rewards are
normalized by SB3's VecNormalize. Every ``--eval-every`` steps the deterministic policy drives
one default episode; with ``--minutes 0`` training stops at the first evaluation that stays
upright for the whole 20 s.

Writes to ``--out`` (default ``out/``): the model (``sb3_ppo_gyrowheel.zip``), the VecNormalize
statistics and a plot of the agent's tilt, β, speed and yaw rate beside the baseline's on the
same seed (``sb3_ppo_gyrowheel.png``).

On the 2-core development machine (seed 0, four minutes, 2.4M env-steps): upright for whole
episodes from 400k steps (37 s); at the end, on the evaluation seed, return 15.94 against the
baseline's 16.53 under the same reward, speed error 0.199 m/s rms (baseline 0.192), yaw-rate
error 0.210 rad/s (baseline 0.142): it drives at the commanded speeds but runs straight,
ignoring the yaw commands, where the baseline turns.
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

ENV_ID = "Gyrowheel-v0"
OVERRIDES: dict = {"observation.mode": "full", "reward.speed": 4.0}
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
    policy_kwargs=dict(net_arch=dict(pi=[64, 64], vf=[64, 64]), log_std_init=-2.5),
)


def episode(policy, seed: int, stats: VecNormalize | None = None) -> dict:
    """One episode on a fresh default env, by ``policy(obs)`` on normalized observations (with
    the training statistics ``stats``) or by the baseline when ``policy`` is None: its info and
    its trace (time, tilt, β, speed, yaw rate, commanded speed and yaw rate)."""
    env = wheelgym.sb3.make_vec_env(ENV_ID, num_envs=1, seed=seed, overrides=OVERRIDES)
    venv = env
    if stats is not None:
        venv = VecNormalize(env, training=False, norm_reward=False, gamma=GAMMA)
        venv.obs_rms = stats.obs_rms.copy()
    obs = venv.reset()
    trace, t = [], 0.0
    while True:
        s = env.state()
        trace.append((t, s["tilt"][0], s["precession_angle"][0], s["speed"][0], s["heading_rate"][0]))
        action = env.baseline_actions() if policy is None else policy(obs)
        obs, _, dones, infos = venv.step(action)
        t += 0.01
        if dones[0]:
            venv.close()
            return dict(infos[0]["episode"], end_reason=infos[0]["end_reason"], trace=np.array(trace))


class Progress(BaseCallback):
    """Evaluates every ``every`` steps; stops at the first evaluation that stays up for the
    whole episode (if ``stop_when_up``) and when the time budget is spent."""

    def __init__(self, every: int, deadline: float | None, seed: int, stop_when_up: bool) -> None:
        super().__init__()
        self.every, self.deadline, self.seed, self.stop_when_up = every, deadline, seed, stop_when_up
        self.next_eval = every
        self.up_at: tuple[int, float] | None = None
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
            print(
                f"  {self.num_timesteps:>9} steps {time.perf_counter() - self.t0:6.1f} s  eval: return {ep['r']:7.2f}, "
                f"{ep['end_reason']}, upright {ep['time_upright']:.2f} s, speed error {ep['speed_error_rms']:.3f} m/s, "
                f"yaw-rate error {ep['yaw_rate_error_rms']:.3f} rad/s",
                flush=True,
            )
            if ep["end_reason"] == "time_limit":
                if self.up_at is None:
                    self.up_at = (self.num_timesteps, time.perf_counter() - self.t0)
                if self.stop_when_up:
                    return False
        return not out_of_time


def plot(path: Path, agent: dict, baseline: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(9, 8), sharex=True)
    labels = ["tilt (rad)", "precession β (rad)", "speed (m/s)", "yaw rate (rad/s)"]
    for ep, name, style in [(agent, "PPO agent", "-"), (baseline, "baseline", "--")]:
        tr = ep["trace"]
        for k, ax in enumerate(axes):
            ax.plot(tr[:, 0], tr[:, k + 1], ls=style, lw=1.2, label=f"{name} (return {ep['r']:.1f})")
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(f"Gyrowheel-v0: PPO ({OVERRIDES.get('observation.mode', 'sensors')} mode) and the baseline, same seed and commands")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--total-steps", type=int, default=5_000_000, help="cap on training env-steps (default 5e6)")
    p.add_argument("--minutes", type=float, default=4.0, help="wall-clock budget (default 4; 0: until an episode stays up)")
    p.add_argument("--num-envs", type=int, default=16, help="envs in the batch (default 16)")
    p.add_argument("--seed", type=int, default=0, help="seed of the envs, PPO and torch (default 0)")
    p.add_argument("--eval-every", type=int, default=100_000, help="env-steps between evaluations (default 1e5)")
    p.add_argument("--out", type=Path, default=Path("out"), help="output folder (default out/)")
    p.add_argument("--set", nargs="*", default=[], metavar="KEY=VALUE", help="config overrides, e.g. observation.mode=full")
    args = p.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    torch.set_num_threads(1)

    for kv in args.set:
        key, value = kv.split("=", 1)
        try:
            OVERRIDES[key] = float(value)
        except ValueError:
            OVERRIDES[key] = value
    venv = VecNormalize(
        wheelgym.sb3.make_vec_env(ENV_ID, num_envs=args.num_envs, seed=args.seed, overrides=OVERRIDES), gamma=GAMMA
    )
    model = PPO("MlpPolicy", venv, seed=args.seed, device="cpu", verbose=0, **PPO_KWARGS)
    if args.minutes <= 0:
        args.minutes = None
    until = f"for {args.minutes:g} min" if args.minutes is not None else "until an episode stays up"
    mode = OVERRIDES.get("observation.mode", "sensors")
    print(f"PPO on {ENV_ID} ({mode} mode), {args.num_envs} envs, seed {args.seed}: training {until}")
    start = time.perf_counter()
    deadline = None if args.minutes is None else start + 60.0 * args.minutes
    cb = Progress(args.eval_every, deadline, args.seed, stop_when_up=args.minutes is None)
    model.learn(args.total_steps, callback=cb)
    train_time = time.perf_counter() - start

    agent = episode(lambda o: model.predict(o, deterministic=True)[0], args.seed, venv)
    base = episode(None, args.seed)
    model.save(args.out / "sb3_ppo_gyrowheel.zip")
    venv.save(str(args.out / "sb3_ppo_gyrowheel_vecnormalize.pkl"))
    plot(args.out / "sb3_ppo_gyrowheel.png", agent, base)
    print(f"trained {model.num_timesteps} env-steps in {train_time:.1f} s ({cb.eval_time:.1f} s of it evaluating)")
    if cb.up_at is not None:
        print(f"first stayed up for a whole episode after {cb.up_at[0]} env-steps, {cb.up_at[1]:.1f} s")
    for name, ep in [("agent", agent), ("baseline", base)]:
        print(
            f"{name:<8} return {ep['r']:7.2f}  {ep['end_reason']:<15} upright {ep['time_upright']:5.2f} s  "
            f"speed error {ep['speed_error_rms']:.3f} m/s  yaw-rate error {ep['yaw_rate_error_rms']:.3f} rad/s"
        )
    print(f"wrote {args.out / 'sb3_ppo_gyrowheel.zip'}, {args.out / 'sb3_ppo_gyrowheel.png'}")
    venv.close()


if __name__ == "__main__":
    main()
