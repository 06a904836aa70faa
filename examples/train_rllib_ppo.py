"""Train RLlib's PPO (its new API stack) on a wheelgym environment, one native batch per env runner.

    pip install "wheelgym[rllib]"        # or: bash .ci/setup-rllib (a .venv-rllib beside .venv)
    python examples/train_rllib_ppo.py                        # LineFollow-v0, 2 runners, a local Ray
    python examples/train_rllib_ppo.py --backend server       # each runner steps on an env server
    python examples/train_rllib_ppo.py --scaling              # env-steps/s with 1, 2 runners
    python examples/train_rllib_ppo.py --address auto         # on a running Ray cluster

Each of the ``--runners`` env runners (Ray actors, one CPU each) steps one
:class:`wheelgym.WheelgymVectorEnv` of ``--envs-per-runner`` envs: RLlib builds it through our
vector entry point (``gym_env_vectorize_mode="vector_entry_point"``, see :mod:`wheelgym.rllib`).
With ``--backend server`` the batch lives on an env server instead: a private one per runner,
or the server named ``--server`` (which must then run on every node:
``python -m wheelgym.server serve --name NAME``). Observations are normalized by RLlib's
``MeanStdFilter`` connector (its statistics merged across the runners); the learner runs in
this process. Every ``--eval-every`` iterations the deterministic policy drives one episode on
this process's env runner; training stops when that return reaches the baseline controller's
(``venv.baseline_actions()``, the paper's controller), or at ``--iterations`` or ``--minutes``.

On a cluster: start Ray on every node (``ray start --head`` on one, ``ray start
--address=HEAD:6379`` on the others), install wheelgym on each, then run this script on the
head with ``--address auto`` (or from anywhere with ``--address ray://HEAD:10001``). The
runners spread over the cluster's CPUs; nothing else changes.

Writes ``--out``/rllib_ppo_<env>.json: the settings, each iteration's figures, the final
evaluation beside the baseline, and the throughput (env-steps/s per runner and in total, while
sampling and over whole iterations).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

import wheelgym


def baseline_return(env_id: str, seed: int, env_config: dict[str, Any]) -> float | None:
    """The return of one episode of env 0 under the baseline controller (None if the env has none)."""
    kw = {k: v for k, v in env_config.items() if k in ("config", "overrides")}
    venv = wheelgym.make_vec(env_id, num_envs=1, seed=seed, **kw)
    try:
        venv.reset(seed=seed)
        try:
            action = venv.baseline_actions()
        except (AttributeError, wheelgym.WheelgymError):
            return None
        while True:
            _, _, term, trunc, info = venv.step(action)
            if term[0] or trunc[0]:
                return float(info["episode"]["r"][0])
            action = venv.baseline_actions()
    finally:
        venv.close()


def build(args: argparse.Namespace, runners: int, env_config: dict[str, Any]):
    """The PPO algorithm of these settings with ``runners`` env runners."""
    import ray
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.connectors.env_to_module import MeanStdFilter

    import wheelgym.rllib

    name = wheelgym.rllib.register(args.env)
    # A bad env_config fails here, with the ConfigError, rather than in every runner.
    wheelgym.rllib.check_env_config(name, env_config)
    cpus = float(ray.cluster_resources().get("CPU", 1.0))
    config = (
        PPOConfig()
        .environment(name, env_config=env_config)
        .env_runners(
            num_env_runners=runners,
            num_envs_per_env_runner=args.envs_per_runner,
            gym_env_vectorize_mode="vector_entry_point",
            rollout_fragment_length=args.fragment,
            # A runner per CPU; more runners than CPUs share them.
            num_cpus_per_env_runner=min(1.0, cpus / max(runners, 1)),
            env_to_module_connector=lambda env=None, spaces=None, device=None: MeanStdFilter(),
            # This process's env runner gets an env too: it runs the evaluation episodes.
            create_env_on_local_worker=True,
        )
        .training(
            train_batch_size_per_learner=args.fragment * args.envs_per_runner * max(runners, 1),
            minibatch_size=args.minibatch,
            num_epochs=args.epochs,
            gamma=args.gamma,
            lr=args.lr,
        )
        .rl_module(model_config={"fcnet_hiddens": [64, 64]})
        .evaluation(
            evaluation_num_env_runners=0,
            evaluation_duration=1,
            evaluation_duration_unit="episodes",
            evaluation_config={"explore": False},
        )
        .debugging(seed=args.seed)
    )
    return config.build_algo()


def _timed_sample(runner: Any, num_timesteps: int, native: bool) -> tuple[int, float]:
    """Runs in an env runner: (env-steps, seconds) of one ``sample()`` of the policy, or with
    ``native`` of the runner's batch alone under random actions (no policy, no RLlib)."""
    if native:
        env = runner.env.unwrapped
        actions = np.stack([env.action_space.sample() for _ in range(16)])
        steps = max(1, num_timesteps // env.num_envs)
        t = time.perf_counter()
        for i in range(steps):
            env.step(actions[i % 16])
        return steps * env.num_envs, time.perf_counter() - t
    t = time.perf_counter()
    episodes = runner.sample(num_timesteps=num_timesteps, explore=True)
    return sum(len(e) for e in episodes), time.perf_counter() - t


def sampling(algo: Any, runners: int, envs_per_runner: int, fragment: int, native: bool = False) -> dict[str, float]:
    """Env-steps/s of the remote env runners sampling ``fragment`` steps per env at once, on
    the wall clock: in total (measured here) and per runner (each runner's own time, the mean)."""
    n = fragment * envs_per_runner
    t = time.perf_counter()
    out = algo.env_runner_group.foreach_env_runner(
        lambda r: _timed_sample(r, n, native), local_env_runner=False)
    wall = time.perf_counter() - t
    total = sum(s for s, _ in out)
    return {"total": total / wall, "per_runner": float(np.mean([s / dt for s, dt in out])), "runners": len(out)}


def train(args: argparse.Namespace, env_config: dict[str, Any]) -> dict[str, Any]:
    base = baseline_return(args.env, args.seed, env_config)
    print(f"{args.env}: baseline controller's return {base if base is None else round(base, 3)}", flush=True)
    algo = build(args, args.runners, env_config)
    deadline = None if args.minutes is None else time.perf_counter() + 60.0 * args.minutes
    history, evaluation, reached = [], None, None
    t0 = time.perf_counter()
    try:
        for it in range(1, args.iterations + 1):
            t = time.perf_counter()
            result = algo.train()
            dt = time.perf_counter() - t
            er = result["env_runners"]
            ret = er.get("episode_return_mean")
            steps = int(er["num_env_steps_sampled_lifetime"])
            row = {"iteration": it, "env_steps": steps, "wall_s": time.perf_counter() - t0,
                   "iteration_env_steps_per_s": float(er["num_env_steps_sampled"]) / dt,
                   "train_return": None if ret is None or not np.isfinite(ret) else float(ret)}
            out_of_time = deadline is not None and time.perf_counter() >= deadline
            if it % args.eval_every == 0 or it == args.iterations or out_of_time:
                ev = algo.evaluate()["env_runners"]
                evaluation = {"return": float(ev["episode_return_mean"]), "length": float(ev["episode_len_mean"]),
                              "iteration": it, "env_steps": steps}
                row["eval_return"] = evaluation["return"]
            history.append(row)
            tr = row["train_return"]
            print(f"  it {it:3d} {steps:>9} env-steps {row['wall_s']:6.1f} s  "
                  f"{row['iteration_env_steps_per_s']:>7.0f} env-steps/s  "
                  f"train return {'-' if tr is None else f'{tr:.3f}'}"
                  + (f"  eval return {row['eval_return']:.3f}" if "eval_return" in row else ""), flush=True)
            if "eval_return" in row and base is not None and row["eval_return"] >= base and reached is None:
                reached = {"iteration": it, "env_steps": steps, "wall_s": row["wall_s"]}
                if not args.keep_training:
                    break
            if out_of_time:
                break
        thr = sampling(algo, args.runners, args.envs_per_runner, args.fragment)
    finally:
        algo.stop()
    return {
        "baseline_return": base,
        "evaluation": evaluation,
        "reached_baseline": reached,
        "history": history,
        "throughput": {"sampling_total": thr["total"], "sampling_per_runner": thr["per_runner"],
                       "iteration_total": float(np.median([r["iteration_env_steps_per_s"] for r in history[1:] or history]))},
    }


def scaling(args: argparse.Namespace, env_config: dict[str, Any], repeats: int = 3) -> list[dict[str, Any]]:
    """Env-steps/s with 1 .. --runners env runners, each setting after one warm-up training
    iteration: the remote runners sampling with the policy (in total and per runner), their
    native batches alone under random actions, and whole training iterations (sampling and
    learning, --iterations of them); medians of ``repeats`` (or --iterations) measurements."""
    rows = []
    for runners in range(1, args.runners + 1):
        algo = build(args, runners, env_config)
        try:
            algo.train()
            samp = [sampling(algo, runners, args.envs_per_runner, args.fragment) for _ in range(repeats)]
            nat = [sampling(algo, runners, args.envs_per_runner, 64 * args.fragment, native=True) for _ in range(repeats)]
            its = []
            for _ in range(max(1, args.iterations)):
                t = time.perf_counter()
                r = algo.train()
                its.append(float(r["env_runners"]["num_env_steps_sampled"]) / (time.perf_counter() - t))
        finally:
            algo.stop()
        row = {
            "runners": runners, "envs_per_runner": args.envs_per_runner, "backend": args.backend,
            "sampling_total": float(np.median([x["total"] for x in samp])),
            "sampling_per_runner": float(np.median([x["per_runner"] for x in samp])),
            "native_total": float(np.median([x["total"] for x in nat])),
            "native_per_runner": float(np.median([x["per_runner"] for x in nat])),
            "iteration_total": float(np.median(its)),
        }
        rows.append(row)
        print(f"  {runners} runner(s) x {args.envs_per_runner} envs ({args.backend}): sampling "
              f"{row['sampling_total']:.0f} env-steps/s ({row['sampling_per_runner']:.0f} per runner); "
              f"training iterations {row['iteration_total']:.0f}; the batches alone "
              f"{row['native_total']:.0f} ({row['native_per_runner']:.0f} per runner)", flush=True)
    return rows


def machine() -> dict[str, Any]:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    return {"cpu": model, "cores": os.cpu_count(), "simd": wheelgym.simd_level()}


def main(argv: list[str] | None = None) -> dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="LineFollow-v0", help="a wheelgym env id (default LineFollow-v0)")
    p.add_argument("--runners", type=int, default=2, help="env runners (Ray actors); --scaling: the most tried")
    p.add_argument("--envs-per-runner", type=int, default=16, help="envs in each runner's native batch")
    p.add_argument("--backend", choices=("inprocess", "server"), default="inprocess")
    p.add_argument("--server", default=None, help="with --backend server: a server name running on every node")
    p.add_argument("--config", default=None, help="a scenario TOML for the env (default: the shipped one)")
    p.add_argument("--address", default=None, help="a Ray cluster to join (auto, HOST:PORT or ray://HOST:10001); "
                   "default: start a local one")
    p.add_argument("--iterations", type=int, default=100, help="training iterations at most (--scaling: per setting)")
    p.add_argument("--minutes", type=float, default=None, help="wall-time budget")
    p.add_argument("--eval-every", type=int, default=5)
    p.add_argument("--keep-training", action="store_true", help="do not stop at the baseline's return")
    p.add_argument("--scaling", action="store_true", help="measure env-steps/s with 1 .. --runners runners")
    p.add_argument("--fragment", type=int, default=128, help="env-steps per env per runner per iteration")
    p.add_argument("--minibatch", type=int, default=1024)
    p.add_argument("--epochs", type=int, default=10)
    p.add_argument("--gamma", type=float, default=0.995)
    p.add_argument("--lr", type=float, default=3e-4)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("out"))
    args = p.parse_args(argv)
    if args.runners < 1 or args.envs_per_runner < 1 or args.iterations < 1 or args.eval_every < 1:
        p.error("--runners, --envs-per-runner, --iterations and --eval-every must be >= 1")

    import ray

    env_config: dict[str, Any] = {"seed": args.seed}
    if args.config:
        env_config["config"] = args.config
    if args.backend == "server":
        env_config["backend"] = "server"
        if args.server:
            env_config["server"] = args.server
    started = not ray.is_initialized()
    if started:
        if args.address:
            ray.init(address=args.address, logging_level="ERROR")
        else:
            ray.init(include_dashboard=False, logging_level="ERROR")
    try:
        report: dict[str, Any] = {
            "env": args.env, "runners": args.runners, "envs_per_runner": args.envs_per_runner,
            "backend": args.backend, "seed": args.seed, "machine": machine(),
            "cluster_cpus": float(ray.cluster_resources().get("CPU", 0.0)),
            "versions": {"ray": ray.__version__, "wheelgym": wheelgym.__version__},
        }
        if args.scaling:
            report["scaling"] = scaling(args, env_config)
        else:
            report.update(train(args, env_config))
            ev, base = report["evaluation"], report["baseline_return"]
            print(f"evaluation return {ev['return']:.3f} after {ev['env_steps']} env-steps "
                  f"(baseline {base if base is None else round(base, 3)}); "
                  f"sampling {report['throughput']['sampling_total']:.0f} env-steps/s in total, "
                  f"{report['throughput']['sampling_per_runner']:.0f} per runner", flush=True)
    finally:
        if started:
            ray.shutdown()
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"rllib_ppo_{args.env}{'_scaling' if args.scaling else ''}.json"
    path.write_text(json.dumps(report, indent=2))
    print(f"wrote {path}")
    return report


if __name__ == "__main__":
    main()
