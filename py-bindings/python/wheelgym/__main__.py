"""``python -m wheelgym``: command-line tools.

* ``python -m wheelgym tune ENV [options]``: tune the paper controller's gains
  (:func:`wheelgym.tuning.tune`), print the tuned gains beside the config's with their
  validation scores, and save the results (JSON, CSV, plots) to ``--out``.
* ``python -m wheelgym map ENV --x NAME=LOW:HIGH:COUNT --y NAME=LOW:HIGH:COUNT``: a stability
  map (:func:`wheelgym.stability.stability_map`) saved as PNG and JSON.
* ``python -m wheelgym envs``: the environment ids and their controllers' gains.

``python -m wheelgym tune --help`` lists the options.
"""

from __future__ import annotations

import argparse
import sys

from .errors import WheelgymError


def _bound(text: str) -> tuple[str, tuple[float, float]]:
    try:
        name, rng = text.split("=", 1)
        lo, hi = rng.split(":", 1)
        return name.strip(), (float(lo), float(hi))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=LOW:HIGH, got {text!r}") from None


def _assign(text: str) -> tuple[str, str]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected KEY=VALUE, got {text!r}")
    k, v = text.split("=", 1)
    return k.strip(), v.strip()


def _value(v: str):
    """A config override's value: TOML-like scalars (numbers, booleans, quoted or bare strings)."""
    import json

    low = v.lower()
    if low in ("true", "false"):
        return low == "true"
    try:
        return int(v)
    except ValueError:
        pass
    try:
        return float(v)
    except ValueError:
        pass
    try:
        return json.loads(v)
    except ValueError:
        return v


def _aggregate(v: str):
    return v if v in ("mean", "worst") else float(v)


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="python -m wheelgym", description="wheelgym command-line tools")
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("repro", help="check the paper's analytic results against the simulator and redraw its figures",
                       description="Each analytic result of the paper: what it prints, the digest's corrected value "
                       "and what the simulator gives, pass/fail against a tolerance; a Markdown report with the "
                       "figures in --out. Exit status 1 if any check fails.")
    r.add_argument("--quick", action="store_true", help="the CI subset (under two minutes)")
    r.add_argument("--only", choices=["2.1", "2.3", "2.4", "3", "4", "5"], help="one section of the paper")
    r.add_argument("--out", default="out/repro", help="where the report and figures go (default out/repro)")
    r.add_argument("--no-plots", action="store_true", help="the table only")
    r.add_argument("--report", default="report.md", help="the report's file name in --out (default report.md)")
    r.add_argument("--figures-dir", default=".", help="the figures' folder, relative to --out (default: --out itself)")
    t = sub.add_parser(
        "tune",
        help="tune a controller's gains over randomized envs",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description="Tune the paper controller's gains of ENV (CMA-ES, Optuna, random or grid search), each "
        "candidate scored on --envs-per-candidate randomized envs in one batched closed-loop run; the best "
        "candidates and the config's gains are then validated on fresh envs.",
        epilog="The gains (python -m wheelgym envs lists them with their units):\n"
        "  LineFollow-v0  ruler_law       base_voltage, gain, damping\n"
        "  Snake-v0       snake_pipeline  base_voltage, gain, damping, ruler_distance\n"
        "  Gyrowheel-v0   beta_loop       k4, k5, yaw_integral, yaw_filter, speed_gain, pitch_gain, pitch_rate_gain\n"
        "Objectives are 'return', 'length' or an episode metric (each env's docs page lists them).\n\n"
        "Example:\n"
        "  python -m wheelgym tune LineFollow-v0 --config configs/line_follow_randomized.toml \\\n"
        "      --gains gain,damping --objective max_abs_deviation --minimize --budget 160 --out out/tune",
    )
    t.add_argument("env", help="environment id, e.g. LineFollow-v0")
    t.add_argument("--controller", default="baseline", help="the paper controller's name, or 'baseline' (default)")
    t.add_argument("--config", default=None, help="a scenario TOML file (default: the env's shipped default)")
    t.add_argument("--set", dest="overrides", action="append", type=_assign, default=[], metavar="KEY=VALUE",
                   help="override a config key (repeatable), e.g. --set task.time_limit=10")
    t.add_argument("--gains", default=None, help="comma-separated gains to tune (default: all)")
    t.add_argument("--bound", dest="bounds", action="append", type=_bound, default=[], metavar="NAME=LOW:HIGH",
                   help="search interval of a gain (repeatable; default: its documented search interval)")
    t.add_argument("--start", dest="start", action="append", type=_assign, default=[], metavar="NAME=VALUE",
                   help="starting value of a tuned gain (repeatable; default: the config's)")
    t.add_argument("--fix", dest="fixed", action="append", type=_assign, default=[], metavar="NAME=VALUE",
                   help="hold a gain at a value (repeatable)")
    t.add_argument("--objective", default="return", help="'return', 'length' or a metric name (default: return)")
    t.add_argument("--minimize", action="store_true", help="minimize the objective (e.g. mean_abs_deviation)")
    t.add_argument("--aggregate", default="mean", type=_aggregate,
                   help="over a candidate's episodes: mean (default), worst, or a quantile such as 0.1")
    t.add_argument("--optimizer", default="cma", choices=["cma", "optuna", "random", "grid"],
                   help="CMA-ES (default; two or more gains), Optuna's TPE, uniform random search, or a full grid "
                   "of floor(budget^(1/k)) points per gain")
    t.add_argument("--budget", type=int, default=128,
                   help="candidates to evaluate, rounded up to whole generations (default 128)")
    t.add_argument("--population", type=int, default=16, help="candidates per generation, one batched run (default 16)")
    t.add_argument("--envs-per-candidate", type=int, default=16,
                   help="randomized envs scoring each candidate, the same scenarios for every candidate of a "
                   "generation (default 16)")
    t.add_argument("--episodes", type=int, default=1, help="episodes per env (default 1)")
    t.add_argument("--validation-envs", type=int, default=None,
                   help="fresh envs validating the result against the config's gains (default 4x --envs-per-candidate)")
    t.add_argument("--no-resample", action="store_true",
                   help="the same scenarios in every generation (default: drawn afresh each generation)")
    t.add_argument("--sigma0", type=float, default=0.25,
                   help="CMA-ES initial step, as a share of each gain's interval (default 0.25)")
    t.add_argument("--seed", type=int, default=0,
                   help="seeds the optimizer and the scenarios: the same seed gives the same search (default 0)")
    t.add_argument("--threads", type=int, default=None, help="stepping threads (default: one per core)")
    t.add_argument("--out", default=None, help="directory for tune.json, tune.csv and the plots")
    t.add_argument("--no-plots", action="store_true", help="save JSON and CSV only")
    t.add_argument("--quiet", action="store_true", help="no progress bar")
    m = sub.add_parser(
        "map",
        help="a stability map over two gains, the speed or config keys",
        description="Sweep two axes (gains of the paper controller, 'speed', or config keys such as "
        "ruler[0].distance), simulate every grid point in closed loop beside the controller closed around the "
        "linearization and the paper's boundary; writes stability_map.png and stability_map.json.",
    )
    m.add_argument("env", help="environment id")
    m.add_argument("--x", required=True, type=_axis, metavar="NAME=LOW:HIGH:COUNT", help="the horizontal axis")
    m.add_argument("--y", required=True, type=_axis, metavar="NAME=LOW:HIGH:COUNT", help="the vertical axis")
    m.add_argument("--gain", dest="gains", action="append", type=_assign, default=[], metavar="NAME=VALUE",
                   help="another gain of the paper controller (repeatable; default: the config's)")
    m.add_argument("--speed", type=float, default=None, help="operating speed when no axis is 'speed' (m/s)")
    m.add_argument("--config", default=None, help="a scenario TOML file")
    m.add_argument("--set", dest="overrides", action="append", type=_assign, default=[], metavar="KEY=VALUE",
                   help="override a config key (repeatable)")
    m.add_argument("--envs-per-point", type=int, default=4, help="envs simulated per grid point (default 4)")
    m.add_argument("--seed", type=int, default=0, help="seed of the scenarios (default 0)")
    m.add_argument("--threads", type=int, default=None, help="stepping threads (default: one per core)")
    m.add_argument("--out", default="out/stability_map", help="directory for the PNG and JSON (default out/stability_map)")
    sub.add_parser("envs", help="list the environments and their controllers")
    return p


def _axis(text: str):
    import numpy as np

    try:
        name, rng = text.split("=", 1)
        lo, hi, count = rng.split(":")
        return name.strip(), np.linspace(float(lo), float(hi), int(count))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected NAME=LOW:HIGH:COUNT, got {text!r}") from None


def _map(a: argparse.Namespace) -> int:
    from .stability import stability_map

    m = stability_map(
        a.env,
        x=a.x,
        y=a.y,
        gains={k: float(v) for k, v in a.gains} or None,
        speed=a.speed,
        config=a.config,
        overrides={k: _value(v) for k, v in a.overrides} or None,
        envs_per_point=a.envs_per_point,
        seed=a.seed,
        num_threads=a.threads,
        out=a.out,
    )
    kept = (m.simulated == 1.0).mean()
    print(f"{m.env_id}: {m.y_values.size} x {m.x_values.size} points, {kept:.0%} stable in simulation; "
          f"agreement with the sampled linear loop {m.agreement():.1%}")
    for label in m.theory:
        print(f"  theory: {label}")
    print(f"wrote {a.out}/stability_map.png and .json")
    return 0


def _tune(a: argparse.Namespace) -> int:
    from .tuning import tune

    r = tune(
        a.env,
        controller=a.controller,
        gains=None if a.gains is None else [g.strip() for g in a.gains.split(",") if g.strip()],
        bounds=dict(a.bounds) or None,
        start={k: float(v) for k, v in a.start} or None,
        fixed={k: float(v) for k, v in a.fixed} or None,
        objective=a.objective,
        maximize=not a.minimize,
        aggregate=a.aggregate,
        optimizer=a.optimizer,
        budget=a.budget,
        population=a.population,
        envs_per_candidate=a.envs_per_candidate,
        episodes=a.episodes,
        validation_envs=a.validation_envs,
        resample=not a.no_resample,
        sigma0=a.sigma0,
        config=a.config,
        overrides={k: _value(v) for k, v in a.overrides} or None,
        seed=a.seed,
        num_threads=a.threads,
        progress=not a.quiet,
        out=a.out,
        plots=not a.no_plots,
    )
    print(f"{r.env_id}: {r.controller} tuned by {r.optimizer}, {r.evaluations} candidates in {r.generations} "
          f"generations, {r.env_steps:,} env-steps in {r.wall_time:.1f} s")
    print(f"{'gain':<18} {'config':>12} {'tuned':>12}")
    for name in r.best_gains:
        mark = "" if name in r.tuned else "  (fixed)"
        print(f"{name:<18} {r.default_gains[name]:>12.5g} {r.best_gains[name]:>12.5g}{mark}")
    sense = "" if r.maximize else ", lower is better"
    print(f"validation on {r.validation['envs']} fresh envs ({r.aggregate} {r.objective}{sense}): "
          f"config {r.default_score:.5g}, tuned {r.best_score:.5g}")
    if a.out:
        print(f"results in {a.out}")
    return 0


def _envs() -> int:
    from . import env_ids, make_vec

    for env_id in env_ids():
        venv = make_vec(env_id, 1)
        c = venv.controller
        venv.close()
        gains = ", ".join(f"{g.name}={g.default:g} {g.unit}".strip() for g in c.gains)
        fb = " + state_feedback" if c.feedback is not None else ""
        print(f"{env_id}: {c.name}{fb} ({gains})")
    return 0


def main(argv: list[str] | None = None) -> int:
    a = parser().parse_args(argv)
    try:
        if a.command == "repro":
            from .repro import run

            return run(quick=a.quick, only=a.only, out=a.out, plots=not a.no_plots, report=a.report,
                       figures_dir=a.figures_dir)
        if a.command == "tune":
            return _tune(a)
        if a.command == "map":
            return _map(a)
        return _envs()
    except WheelgymError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
