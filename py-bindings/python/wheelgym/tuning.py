"""Gain tuning on the batch: ``wheelgym.tune(...)`` (this module's :func:`tune`) and ``python -m
wheelgym tune``.

A search over an environment's paper controller (``venv.controller``: the ruler law, the Snake
pipeline, the gyrowheel's beta-loop), robust over the config's domain randomization:

* each candidate gain set is scored on ``envs_per_candidate`` randomized envs (M) for
  ``episodes`` episodes each, by an ``objective`` from the episode metrics (``"return"``, a
  metric name such as ``"mean_abs_deviation"``, or a function of the :class:`Evaluation`)
  aggregated over its episodes (``"mean"``, ``"worst"``, or a quantile);
* every candidate of a generation faces the same M scenarios (common random numbers:
  ``evaluate(scenarios=M)``), drawn afresh each generation (``resample=True``) so that the
  search does not fit M particular robots;
* a generation of ``population`` candidates is one batched ``evaluate`` of ``population x M``
  envs, stepped in Rust;
* optimizers behind one interface: CMA-ES (``cma``), Optuna's TPE (``optuna``), uniform
  ``random`` search and a ``grid``; ``budget`` counts candidates and is rounded up to whole
  generations;
* at the end the best candidates and the config's gains are validated on ``validation_envs``
  fresh common scenarios, and the best on validation is the result;
* progress with the best so far (tqdm), results saved as JSON and CSV with a convergence plot
  and tuned-vs-default trajectory plots (``TuneResult.save``);
* reproducible: the same arguments and ``seed`` give the same candidates and scores.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .control import ControllerInfo, Evaluation
from .errors import ConfigError

OPTIMIZERS = ("cma", "optuna", "random", "grid")
Objective = "str | Callable[[Evaluation], np.ndarray]"


@dataclass
class TuneResult:
    """What :func:`tune` found; see the module docs. Scores are in the objective's own sense
    (higher is better when ``maximize``)."""

    env_id: str
    controller: str
    optimizer: str
    objective: str
    maximize: bool
    aggregate: str
    seed: int
    tuned: list[str]
    bounds: dict[str, tuple[float, float]]
    best_gains: dict[str, float]
    best_score: float
    default_gains: dict[str, float]
    default_score: float
    start_gains: dict[str, float]
    validation: dict[str, Any]
    history: list[dict[str, Any]] = field(repr=False)
    generations: int = 0
    evaluations: int = 0
    env_steps: int = 0
    wall_time: float = 0.0
    settings: dict[str, Any] = field(default_factory=dict, repr=False)

    def best_so_far(self) -> np.ndarray:
        """The best score after each candidate, in the order they were evaluated."""
        s = np.array([h["score"] for h in self.history], dtype=float)
        return np.maximum.accumulate(s) if self.maximize else np.minimum.accumulate(s)

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["bounds"] = {k: list(v) for k, v in self.bounds.items()}
        return d

    def save(self, out: str | Path, plots: bool = True, trajectory_seed: int | None = None) -> dict[str, Path]:
        """Writes ``tune.json`` (settings, best, default, validation, history), ``tune.csv``
        (one row per candidate) and, with ``plots``, ``convergence.png`` and
        ``trajectories.png`` (one env run with the config's and the tuned gains) into ``out``;
        returns their paths."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"json": out / "tune.json", "csv": out / "tune.csv"}
        paths["json"].write_text(json.dumps(self.to_dict(), indent=2, default=_jsonable))
        with paths["csv"].open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["generation", "candidate", *self.tuned, "score"])
            for h in self.history:
                w.writerow([h["generation"], h["candidate"], *(h["gains"][n] for n in self.tuned), h["score"]])
        if plots:
            paths["convergence"] = self.plot_convergence(out / "convergence.png")
            paths["trajectories"] = plot_trajectories(
                self.env_id,
                {"config's gains": self.default_gains, "tuned": self.best_gains},
                out / "trajectories.png",
                config=self.settings.get("config"),
                overrides=self.settings.get("overrides"),
                seed=self.seed if trajectory_seed is None else trajectory_seed,
            )
        return paths

    def plot_convergence(self, path: str | Path) -> Path:
        """Every candidate's score (dots, by generation) and the best so far, against the
        candidates evaluated, beside the config's gains on validation."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        s = np.array([h["score"] for h in self.history], dtype=float)
        gen = np.array([h["generation"] for h in self.history])
        fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
        ax.scatter(np.arange(1, len(s) + 1), s, c=gen, cmap="viridis", s=10, alpha=0.6, label="candidates")
        ax.plot(np.arange(1, len(s) + 1), self.best_so_far(), "k-", lw=1.5, label="best so far")
        ax.axhline(self.validation["default"]["score"], color="tab:red", ls="--", lw=1, label="config's gains (validation)")
        ax.axhline(self.validation["tuned"]["score"], color="tab:green", ls="--", lw=1, label="tuned (validation)")
        ax.set_xlabel("candidates evaluated")
        ax.set_ylabel(f"{self.aggregate} {self.objective}" + ("" if self.maximize else " (lower is better)"))
        ax.set_title(f"{self.env_id}: {self.controller} by {self.optimizer}")
        ax.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
        return Path(path)


def _jsonable(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(type(x).__name__)


# ---------------------------------------------------------------------------------- objectives
def episode_scores(e: Evaluation, objective) -> np.ndarray:
    """``[N, E]`` scores of each episode: ``"return"``, ``"length"``, a metric name, or a
    function of the evaluation returning ``[N, E]`` (or ``[N]``) values."""
    if callable(objective):
        v = np.asarray(objective(e), dtype=float)
        if v.ndim == 1:
            v = np.repeat(v[:, None], e.episodes, axis=1)
        if v.shape != e.returns.shape:
            raise ConfigError(f"objective: expected [N, E] = {e.returns.shape} or [N] values, got {v.shape}")
        return v
    return e._values(objective)


def aggregate_scores(v: np.ndarray, how, maximize: bool) -> float:
    """One candidate's score from its episodes' ``v``: the ``"mean"``, the ``"worst"`` or a
    quantile ``q`` in (0, 1) of the bad tail (``q = 0.1``: the 10 % worst). NaN counts as the
    worst possible."""
    v = np.asarray(v, dtype=float).ravel()
    bad = -np.inf if maximize else np.inf
    v = np.where(np.isfinite(v), v, bad)
    if how == "mean":
        return float(v.mean())
    if how == "worst":
        return float(v.min() if maximize else v.max())
    q = float(how)
    return float(np.quantile(v, q if maximize else 1.0 - q))


def _check_aggregate(how) -> str:
    if how in ("mean", "worst"):
        return how
    try:
        q = float(how)
    except (TypeError, ValueError):
        q = math.nan
    if not 0.0 < q < 1.0:
        raise ConfigError(f"aggregate: expected 'mean', 'worst' or a quantile in (0, 1), got {how!r}")
    return str(q)


# ---------------------------------------------------------------------------------- optimizers
class _Optimizer:
    """Ask for candidates in the unit cube, tell their scores (higher is better)."""

    def ask(self, n: int) -> list[np.ndarray]:
        raise NotImplementedError

    def tell(self, xs: list[np.ndarray], scores: list[float]) -> None:
        pass

    def recommendation(self) -> np.ndarray | None:
        """The optimizer's own estimate of the optimum (CMA-ES: its mean), if any."""
        return None


class _Cma(_Optimizer):
    def __init__(self, x0: np.ndarray, population: int, seed: int, sigma0: float):
        import cma

        opts = {"bounds": [0.0, 1.0], "popsize": population, "seed": seed + 1, "verbose": -9}
        self.es = cma.CMAEvolutionStrategy(list(x0), sigma0, opts)

    def ask(self, n):
        return [np.asarray(x) for x in self.es.ask(n)]

    def tell(self, xs, scores):
        # cma minimizes; a non-finite score is the worst
        self.es.tell([list(x) for x in xs], [-s if np.isfinite(s) else 1e300 for s in scores])

    def recommendation(self):
        return np.clip(np.asarray(self.es.result.xfavorite), 0.0, 1.0)


class _Optuna(_Optimizer):
    def __init__(self, k: int, x0: np.ndarray, seed: int):
        import optuna

        optuna.logging.set_verbosity(optuna.logging.WARNING)
        self.optuna = optuna
        self.study = optuna.create_study(direction="maximize", sampler=optuna.samplers.TPESampler(seed=seed))
        self.k = k
        self.study.enqueue_trial({f"u{j}": float(x0[j]) for j in range(k)})
        self.pending: list = []

    def ask(self, n):
        self.pending = [self.study.ask() for _ in range(n)]
        return [np.array([t.suggest_float(f"u{j}", 0.0, 1.0) for j in range(self.k)]) for t in self.pending]

    def tell(self, xs, scores):
        for t, s in zip(self.pending, scores):
            self.study.tell(t, s if np.isfinite(s) else -1e300)
        self.pending = []


class _Random(_Optimizer):
    def __init__(self, k: int, x0: np.ndarray, seed: int):
        self.rng = np.random.default_rng(seed)
        self.k, self.first = k, [x0]

    def ask(self, n):
        out = self.first + [self.rng.random(self.k) for _ in range(n - len(self.first))]
        self.first = []
        return out[:n]


class _Grid(_Optimizer):
    def __init__(self, points: np.ndarray):
        self.points, self.next = points, 0

    def ask(self, n):
        idx = [min(self.next + j, len(self.points) - 1) for j in range(n)]
        self.next += n
        return [self.points[i] for i in idx]


def grid_points(k: int, budget: int) -> np.ndarray:
    """A full grid over the unit cube with ``floor(budget ** (1/k))`` (at least 2) points per
    gain."""
    per = max(2, int(math.floor(budget ** (1.0 / k) + 1e-9)))
    axes = [np.linspace(0.0, 1.0, per)] * k
    return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, k)


# ---------------------------------------------------------------------------------- the search
def tune(
    env_id: str,
    *,
    controller: str = "baseline",
    gains: list[str] | None = None,
    bounds: dict[str, tuple[float, float]] | None = None,
    start: dict[str, float] | None = None,
    fixed: dict[str, float] | None = None,
    objective="return",
    maximize: bool = True,
    aggregate="mean",
    optimizer: str = "cma",
    budget: int = 128,
    population: int = 16,
    envs_per_candidate: int = 16,
    episodes: int = 1,
    validation_envs: int | None = None,
    resample: bool = True,
    sigma0: float = 0.25,
    config=None,
    overrides: dict[str, Any] | None = None,
    seed: int = 0,
    num_threads: int | None = None,
    progress: bool = True,
    out: str | Path | None = None,
    plots: bool = True,
) -> TuneResult:
    """Tunes the paper controller's gains of ``env_id``; see the module docs.

    ``gains``: the gains to tune (default: all of ``venv.controller.gain_names``), each within
    ``bounds[name]`` (default: the gain's documented search interval), starting from
    ``start`` (default: the config's gains); ``fixed`` sets others. ``objective`` is scored
    per episode and ``aggregate``-d over a candidate's ``envs_per_candidate x episodes``
    episodes. ``config`` / ``overrides`` choose the scenario (use a randomized one for robust
    gains). With ``out``, the results are saved there (:meth:`TuneResult.save`)."""
    from . import make_vec

    if optimizer not in OPTIMIZERS:
        raise ConfigError(f"optimizer: expected one of {', '.join(OPTIMIZERS)}, got {optimizer!r}")
    for name, v, low in [("budget", budget, 1), ("population", population, 1), ("envs_per_candidate", envs_per_candidate, 1),
                         ("episodes", episodes, 1)]:
        if int(v) < low:
            raise ConfigError(f"{name}: expected an integer >= {low}, got {v!r}")
    if not (isinstance(objective, str) or callable(objective)):
        raise ConfigError("objective: expected a metric name, 'return', 'length' or a function of the Evaluation")
    how = _check_aggregate(aggregate)
    population, m, episodes, budget = int(population), int(envs_per_candidate), int(episodes), int(budget)
    validation_envs = int(validation_envs) if validation_envs is not None else 4 * m
    started = time.perf_counter()

    venv = make_vec(env_id, population * m, config=config, overrides=overrides, seed=seed, num_threads=num_threads)
    try:
        info: ControllerInfo = venv.controller
        if controller not in ("baseline", info.name):
            raise ConfigError(
                f"tune: {env_id}'s tunable controller is {info.name!r} ('baseline'); state feedback is designed "
                "on venv.linearize() (e.g. control.lqr) and checked with venv.evaluate('state_feedback', K)"
            )
        if isinstance(objective, str) and objective not in ("return", "length", *venv.unwrapped._metric_names):
            raise ConfigError(
                f"objective: {objective!r} is not 'return', 'length' or a metric of {env_id} ({venv.unwrapped._metric_names})"
            )
        names = info.gain_names
        tuned = list(names) if gains is None else list(gains)
        bad = [g for g in tuned if g not in names] + [g for g in (bounds or {}) if g not in names]
        bad += [g for g in (start or {}) if g not in names] + [g for g in (fixed or {}) if g not in names]
        if bad:
            raise ConfigError(f"{info.name} has no gain {sorted(set(bad))}; its gains are {names}")
        if not tuned or len(set(tuned)) != len(tuned):
            raise ConfigError(f"gains: expected distinct names among {names}, got {tuned}")
        if fixed and set(fixed) & set(tuned):
            raise ConfigError(f"gains {sorted(set(fixed) & set(tuned))} are both tuned and fixed")
        spec = {g.name: g for g in info.gains}
        bnd = {}
        for g in tuned:
            lo, hi = (bounds or {}).get(g, spec[g].search)
            lo, hi = float(lo), float(hi)
            if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
                raise ConfigError(f"bounds[{g!r}]: expected finite low < high, got ({lo}, {hi})")
            if lo < spec[g].low or hi > spec[g].high:
                raise ConfigError(f"bounds[{g!r}] = ({lo}, {hi}) leaves the gain's range [{spec[g].low}, {spec[g].high}]")
            bnd[g] = (lo, hi)
        base = info.defaults.copy()
        for g, v in (fixed or {}).items():
            base[names.index(g)] = float(v)
        default_gains = dict(zip(names, info.defaults.tolist()))
        idx = [names.index(g) for g in tuned]
        lo = np.array([bnd[g][0] for g in tuned])
        hi = np.array([bnd[g][1] for g in tuned])
        x_start = base[idx].copy()
        for g, v in (start or {}).items():
            x_start[tuned.index(g)] = float(v)
        u0 = np.clip((x_start - lo) / (hi - lo), 0.0, 1.0)
        start_gains = dict(zip(names, base.tolist()))
        start_gains.update(dict(zip(tuned, (lo + u0 * (hi - lo)).tolist())))

        k = len(tuned)
        if optimizer == "cma":
            if k < 2:
                raise ConfigError("optimizer 'cma' needs at least two gains to tune; use 'optuna', 'random' or 'grid'")
            opt: _Optimizer = _Cma(u0, population, seed, sigma0)
        elif optimizer == "optuna":
            opt = _Optuna(k, u0, seed)
        elif optimizer == "random":
            opt = _Random(k, u0, seed)
        else:
            pts = grid_points(k, budget)
            opt = _Grid(pts)
            budget = len(pts)
        generations = max(1, math.ceil(budget / population))

        def full_gains(us: list[np.ndarray]) -> np.ndarray:
            g = np.tile(base, (len(us), 1))
            g[:, idx] = lo + np.clip(np.array(us), 0.0, 1.0) * (hi - lo)
            return g

        def score_candidates(e: Evaluation, count: int, per: int) -> list[float]:
            v = episode_scores(e, objective)
            return [aggregate_scores(v[c * per:(c + 1) * per], how, maximize) for c in range(count)]

        sign = 1.0 if maximize else -1.0
        seeds = np.random.default_rng(seed).integers(0, 2**63 - 1, size=generations + 1)
        history: list[dict[str, Any]] = []
        best_u, best_s = None, -np.inf
        env_steps = 0
        bar = _progress(generations, progress, f"tune {env_id}")
        for gen in range(generations):
            us = opt.ask(population)
            g = full_gains(us)
            e = venv.evaluate(controller, np.repeat(g, m, axis=0), episodes=episodes,
                              seed=int(seeds[gen if resample else 0]), scenarios=m)
            env_steps += e.env_steps
            scores = score_candidates(e, population, m)
            opt.tell(us, [sign * s for s in scores])
            for c, (u, s) in enumerate(zip(us, scores)):
                history.append({"generation": gen, "candidate": c,
                                "gains": dict(zip(tuned, g[c, idx].tolist())), "score": s})
                if np.isfinite(s) and sign * s > best_s:
                    best_s, best_u = sign * s, u
            if bar is not None:
                bar.set_postfix(best=f"{sign * best_s:.4g}", generation_best=f"{max(sign * s for s in scores) * sign:.4g}")
                bar.update(1)
        if bar is not None:
            bar.close()
    finally:
        venv.close()

    # Validation: the config's gains, the best seen and the optimizer's own recommendation on
    # the same fresh scenarios, in one batched call.
    finalists = [best_u if best_u is not None else u0]
    rec = opt.recommendation()
    if rec is not None:
        finalists.append(rec)
    cand = np.vstack([info.defaults[None, :], full_gains(finalists)])
    vv = validation_envs
    vvenv = make_vec(env_id, len(cand) * vv, config=config, overrides=overrides, seed=seed, num_threads=num_threads)
    try:
        ev = vvenv.evaluate(controller, np.repeat(cand, vv, axis=0), episodes=episodes, seed=int(seeds[-1]), scenarios=vv)
    finally:
        vvenv.close()
    env_steps += ev.env_steps
    vscores = score_candidates(ev, len(cand), vv)

    def summary(c: int) -> dict[str, float]:
        rows = slice(c * vv, (c + 1) * vv)
        sub = Evaluation(ev.returns[rows], ev.lengths[rows], ev.end_reasons[rows],
                         {k2: v[rows] for k2, v in ev.metrics.items()}, 0, 1.0, controller)
        return {"score": vscores[c], **sub.summary()}

    pick = 1 + int(np.argmax([sign * s for s in vscores[1:]]))
    best = dict(zip(names, cand[pick].tolist()))
    result = TuneResult(
        env_id=env_id,
        controller=info.name,
        optimizer=optimizer,
        objective=objective if isinstance(objective, str) else getattr(objective, "__name__", "custom"),
        maximize=maximize,
        aggregate=how,
        seed=seed,
        tuned=tuned,
        bounds=bnd,
        best_gains=best,
        best_score=vscores[pick],
        default_gains=default_gains,
        default_score=vscores[0],
        start_gains=start_gains,
        validation={
            "envs": vv,
            "default": summary(0),
            "tuned": summary(pick),
            "finalists": [{"gains": dict(zip(names, cand[c].tolist())), "score": vscores[c]} for c in range(1, len(cand))],
        },
        history=history,
        generations=generations,
        evaluations=len(history),
        env_steps=env_steps,
        wall_time=time.perf_counter() - started,
        settings={
            "config": None if config is None else (str(config) if not isinstance(config, dict) else config),
            "overrides": overrides,
            "population": population,
            "envs_per_candidate": m,
            "episodes": episodes,
            "budget": budget,
            "resample": resample,
            "sigma0": sigma0,
            "num_threads": num_threads,
        },
    )
    if out is not None:
        result.save(out, plots=plots)
    return result


def _progress(total: int, enabled: bool, desc: str):
    if not enabled:
        return None
    try:
        from tqdm.auto import tqdm
    except ImportError:  # progress is optional
        return None
    return tqdm(total=total, desc=desc, unit="gen")


# ---------------------------------------------------------------------------------- trajectories
#: The state entries plotted over time per environment (the first three that exist).
TRAJECTORY_STATES = ["tilt", "precession_angle", "speed", "yaw_rate", "heading_rate", "platform_angle"]


def run_trajectory(env_id: str, gains: dict[str, float], *, config=None, overrides=None, seed: int = 0) -> dict[str, np.ndarray]:
    """One episode of env 0 with the paper controller at ``gains``: its state by name over
    time (``"t"``), and the scene at its start (``"scene"``: the course, the beacons)."""
    from . import make_vec

    import json

    venv = make_vec(env_id, 1, config=config, overrides=overrides, seed=seed, num_threads=1)
    try:
        venv.set_gains(gains)
        venv.reset(seed=seed)
        scene = json.loads(venv.unwrapped._batch.scene_json(0))
        rows, t = [], []
        names = venv.unwrapped._batch.state_names
        for step in range(venv.max_episode_steps):
            _, _, term, trunc, _ = venv.step(venv.baseline_actions())
            if term[0] or trunc[0]:
                break
            rows.append(venv.unwrapped._batch.state()[0].copy())
            t.append((step + 1) * venv.control_period)
    finally:
        venv.close()
    a = np.array(rows) if rows else np.zeros((0, len(names)))
    out: dict[str, Any] = {n: a[:, j] for j, n in enumerate(names)}
    out["t"] = np.array(t)
    out["scene"] = scene
    return out


def _draw_field(ax, scene: dict) -> None:
    """The world-frame lines and discs of a scene's first panel (the course, the beacons), in
    grey, under the paths."""
    panels = scene.get("panels") or []
    if not panels:
        return
    for sh in panels[0].get("shapes", []):
        if sh.get("kind") == "polyline":
            pts = np.array(sh["points"], dtype=float)
            if sh.get("closed"):
                pts = np.vstack([pts, pts[:1]])
            ax.plot(pts[:, 0], pts[:, 1], color="0.75", lw=2.5, zorder=0)
        elif sh.get("kind") == "circle":
            c = sh["centre"]
            ax.add_patch(matplotlib_circle(c, sh["radius"]))


def matplotlib_circle(c, r):
    from matplotlib.patches import Circle

    return Circle((c[0], c[1]), r, color="0.7", zorder=0)


def plot_trajectories(env_id: str, runs: dict[str, dict[str, float]], path: str | Path, *, config=None, overrides=None,
                      seed: int = 0) -> Path:
    """The robot's path (x, y) and up to three state entries over time, one line per gain set
    of ``runs`` (label -> gains), on the same scenario (env 0 of ``seed``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    data = {label: run_trajectory(env_id, g, config=config, overrides=overrides, seed=seed) for label, g in runs.items()}
    first = next(iter(data.values()))
    series = [s for s in TRAJECTORY_STATES if s in first][:3]
    fig, axes = plt.subplots(1, 1 + len(series), figsize=(4.2 * (1 + len(series)), 3.8), dpi=110)
    axes = np.atleast_1d(axes)
    _draw_field(axes[0], first["scene"])
    for j, (label, d) in enumerate(data.items()):
        ls = "-" if j == 0 else "--"
        axes[0].plot(d["x"], d["y"], lw=1.2, ls=ls, label=label)
        for ax, s in zip(axes[1:], series):
            ax.plot(d["t"], d[s], lw=1.0, ls=ls, label=label)
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].set_xlabel("x (m)")
    axes[0].set_ylabel("y (m)")
    axes[0].set_title(f"{env_id}: path")
    axes[0].legend(fontsize=8)
    for ax, s in zip(axes[1:], series):
        ax.set_xlabel("t (s)")
        ax.set_title(s)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)
