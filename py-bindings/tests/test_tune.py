"""``wheelgym.tune`` and ``python -m wheelgym tune`` (issue 13, item 3): robust gain searches
over randomized envs, each generation one batched closed-loop run."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

import wheelgym
from wheelgym.__main__ import main
from wheelgym.errors import ConfigError
from wheelgym.tuning import aggregate_scores, grid_points

pytest.importorskip("cma")
pytest.importorskip("optuna")

GYRO = {"config": "configs/gyrowheel_randomized.toml", "overrides": {"task.time_limit": 3.0}}


def test_a_short_seeded_cma_run_from_bad_gains_finds_a_stable_beta_loop():
    """From k5 = 8 N m/rad, below the corrected (5.6) bound (32.2 at rest for the proposed
    robot), where every randomized gyrowheel falls, three CMA-ES generations find a beta-loop
    that keeps every validation env upright, with k5 above the bound."""
    bad = {"k4": 0.5, "k5": 8.0}
    venv = wheelgym.make_vec("Gyrowheel-v0", 16, seed=0, **GYRO)
    fell = venv.evaluate(gains=bad, seed=1, scenarios=16)
    assert (fell.end_reasons == "fell").mean() > 0.9, fell.summary()
    venv.close()
    r = wheelgym.tune("Gyrowheel-v0", gains=["k4", "k5"], start=bad, budget=24, population=8, envs_per_candidate=4,
                      seed=3, progress=False, **GYRO)
    assert r.start_gains["k5"] == 8.0 and r.generations == 3 and r.evaluations == 24
    assert r.validation["tuned"]["ended_time_limit"] == 1.0, r.validation
    assert r.best_gains["k5"] > 32.2, r.best_gains
    best = r.best_so_far()
    assert (np.diff(best) >= 0).all() and best[-1] > r.history[0]["score"]


def test_the_same_seed_gives_the_same_search():
    kw = dict(gains=["k4", "k5"], budget=16, population=8, envs_per_candidate=2, progress=False, **GYRO)
    a = wheelgym.tune("Gyrowheel-v0", seed=5, **kw)
    b = wheelgym.tune("Gyrowheel-v0", seed=5, **kw)
    c = wheelgym.tune("Gyrowheel-v0", seed=6, **kw)
    assert a.history == b.history and a.best_gains == b.best_gains and a.validation == b.validation
    assert a.history != c.history


@pytest.mark.parametrize("optimizer", ["optuna", "random", "grid", "cma"])
def test_every_optimizer_searches_inside_the_bounds(optimizer):
    bounds = {"gain": (50.0, 300.0), "damping": (0.0, 4.0)}
    r = wheelgym.tune("LineFollow-v0", gains=["gain", "damping"], bounds=bounds, optimizer=optimizer, budget=9,
                      population=4, envs_per_candidate=2, overrides={"task.time_limit": 2.0}, progress=False, seed=1)
    assert r.optimizer == optimizer and r.tuned == ["gain", "damping"]
    assert r.best_gains["base_voltage"] == r.default_gains["base_voltage"], "untuned gains stay"
    for h in r.history:
        for g, (lo, hi) in bounds.items():
            assert lo <= h["gains"][g] <= hi
    if optimizer == "grid":
        # 9 candidates over two gains: a 3 x 3 grid including the corners, in 3 generations of 4.
        got = {(h["gains"]["gain"], h["gains"]["damping"]) for h in r.history}
        assert {(50.0, 0.0), (300.0, 4.0), (175.0, 2.0)} <= got and len(got) == 9 and r.generations == 3
    else:
        assert r.evaluations == 12 and r.generations == 3
        # The first candidate is the start (the config's gains) for optuna and random.
        if optimizer in ("optuna", "random"):
            assert r.history[0]["gains"] == {"gain": 150.0, "damping": 1.0}


def test_objectives_and_aggregates():
    v = np.array([[1.0, 2.0], [3.0, np.nan]])
    assert aggregate_scores(v, "mean", True) == -np.inf
    assert aggregate_scores(v[:1], "worst", True) == 1.0 and aggregate_scores(v[:1], "worst", False) == 2.0
    assert aggregate_scores(np.arange(11.0), "0.1", True) == pytest.approx(1.0)
    assert grid_points(2, 10).shape == (9, 2) and grid_points(3, 7).shape == (8, 3)
    # A metric to minimize, aggregated over the worst tail, and a custom objective.
    r = wheelgym.tune("LineFollow-v0", gains=["gain", "damping"], objective="mean_abs_deviation", maximize=False,
                      aggregate=0.25, budget=8, population=4, envs_per_candidate=2,
                      overrides={"task.time_limit": 2.0}, progress=False)
    # The result is the best finalist on validation (lowest, as minimized).
    assert r.best_score == min(f["score"] for f in r.validation["finalists"])
    assert r.objective == "mean_abs_deviation" and r.aggregate == "0.25"

    def faster(e):
        return e.metrics["distance"] / e.metrics["time"]

    r = wheelgym.tune("LineFollow-v0", gains=["base_voltage", "gain"], objective=faster, budget=8, population=4,
                      envs_per_candidate=2, overrides={"task.time_limit": 2.0}, progress=False)
    assert r.objective == "faster" and r.best_gains["base_voltage"] > 12.0


def test_bad_settings_are_clear_errors():
    base = dict(budget=4, population=2, envs_per_candidate=1, progress=False)
    with pytest.raises(ConfigError, match=r"no gain \['k9'\]"):
        wheelgym.tune("LineFollow-v0", gains=["k9"], **base)
    with pytest.raises(ConfigError, match="optimizer: expected one of"):
        wheelgym.tune("LineFollow-v0", optimizer="bfgs", **base)
    with pytest.raises(ConfigError, match="low < high"):
        wheelgym.tune("LineFollow-v0", bounds={"gain": (5.0, 1.0)}, **base)
    with pytest.raises(ConfigError, match="leaves the gain's range"):
        wheelgym.tune("LineFollow-v0", bounds={"gain": (-5.0, 1.0)}, **base)
    with pytest.raises(ConfigError, match="not 'return', 'length' or a metric"):
        wheelgym.tune("LineFollow-v0", objective="speed", **base)
    with pytest.raises(ConfigError, match="state feedback is designed"):
        wheelgym.tune("LineFollow-v0", controller="state_feedback", **base)
    with pytest.raises(ConfigError, match="needs at least two gains"):
        wheelgym.tune("LineFollow-v0", gains=["gain"], **base)
    with pytest.raises(ConfigError, match="aggregate"):
        wheelgym.tune("LineFollow-v0", aggregate="median", **base)
    with pytest.raises(ConfigError, match="both tuned and fixed"):
        wheelgym.tune("LineFollow-v0", gains=["gain", "damping"], fixed={"gain": 1.0}, **base)


def test_the_cli_tunes_and_saves_json_csv_and_plots(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "run"
    code = main(["tune", "LineFollow-v0", "--gains", "gain,damping", "--bound", "gain=50:400", "--budget", "8",
                 "--population", "4", "--envs-per-candidate", "2", "--set", "task.time_limit=2", "--seed", "2",
                 "--out", str(out), "--quiet"])
    assert code == 0
    text = capsys.readouterr().out
    assert "ruler_law tuned by cma" in text and "validation on 8 fresh envs" in text
    d = json.loads((out / "tune.json").read_text())
    assert d["env_id"] == "LineFollow-v0" and d["bounds"]["gain"] == [50.0, 400.0] and len(d["history"]) == 8
    rows = list(csv.reader((out / "tune.csv").open()))
    assert rows[0] == ["generation", "candidate", "gain", "damping", "score"] and len(rows) == 9
    for png in ("convergence.png", "trajectories.png"):
        assert (out / png).stat().st_size > 10_000
    assert main(["tune", "LineFollow-v0", "--gains", "nope", "--quiet"]) == 2
    assert "no gain ['nope']" in capsys.readouterr().err
    assert main(["envs"]) == 0
    assert "Gyrowheel-v0: beta_loop + state_feedback" in capsys.readouterr().out


def test_every_cli_option_is_explained():
    from wheelgym.__main__ import parser

    p = parser()
    subs = next(a for a in p._actions if a.__class__.__name__ == "_SubParsersAction")
    assert {"tune", "map", "envs"} <= set(subs.choices)
    for name in ("tune", "map"):
        for action in subs.choices[name]._actions:
            if action.dest in ("help",):
                continue
            assert action.help, f"{name} {action.option_strings or action.dest} has no help"


def test_the_map_cli_writes_the_map(tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "map"
    assert main(["map", "Gyrowheel-v0", "--x", "k5=20:60:3", "--y", "k4=1:2:2", "--envs-per-point", "1",
                 "--set", "task.time_limit=2", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "2 x 3 points" in text and "corrected (5.6)" in text
    d = json.loads((out / "stability_map.json").read_text())
    assert d["x_name"] == "k5" and len(d["simulated"]) == 2 and (out / "stability_map.png").exists()
    assert main(["map", "Gyrowheel-v0", "--x", "k9=1:2:2", "--y", "k4=1:2:2"]) == 2
