"""Stability maps: where a closed loop is stable over two gains or parameters, from the
simulation and from the linearization side by side.

``wheelgym.stability_map(env_id, x=(name, values), y=(name, values))`` sweeps the grid:

* **simulation**: every grid point's controller runs ``envs_per_point`` envs (common
  scenarios across the grid) for one episode inside Rust; a point's verdict is the share of its
  episodes that did not fail (``line_lost`` for LineFollow; for the gyrowheel ``fell`` /
  ``precession_stop``, or a saturated limit cycle of the β-loop, more than 2 % of the steps
  with the precession torque at its limit; ``stable=`` takes any criterion). Gain axes and the operating speed of the
  two-wheeled robot are batched: the whole grid is one ``evaluate``; an axis that is a config
  key (e.g. ``ruler[0].distance``) or the gyrowheel's commanded speed makes one batch per
  value;
* **linearization**: the paper controller closed around ``venv.linearize`` of the env's own
  model about its equilibrium, continuous and sampled at the control period (zero-order
  hold); a point is stable when the growth rate (the largest real part, or ``ln|z| / dt``) of
  its modes is negative, the modes the loop cannot move left out (the two-wheeled robot's
  along-path position, the gyrowheel's first integral);
* **theory**: the paper's boundary where the axes have one: the critical ruler distance of the
  corrected ruler law (digest §1.7) ``h_B = J V0 / (m1 a V0 + k_Ω + 2 k2 g)``, and the
  corrected (5.6) bound on ``k5`` (with the printed one).

Axes: any gain of the paper controller (``venv.controller.gain_names``), ``"speed"`` (m/s: the
ruler law's base voltage set to hold it, or the gyrowheel's commanded and starting speed), or
a config key with a dot or brackets. LineFollow maps run on a straight line (``course.kind =
"straight"``) from 2 cm off it, the gyrowheel's commanded to hold its speed and run straight.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .control import Evaluation
from .errors import ConfigError

#: Episode ends that count as failures, by environment.
FAILURES = {"LineFollow-v0": ("line_lost",), "Gyrowheel-v0": ("fell", "precession_stop"), "Snake-v0": ()}
#: Overrides every map of an environment starts from (the user's come after).
BASE_OVERRIDES = {
    "LineFollow-v0": {"course.kind": "straight", "course.length": 200.0, "start.lateral_offset": 0.02,
                      "task.time_limit": 10.0},
    "Gyrowheel-v0": {"command.yaw_rate_max": 0.0, "task.time_limit": 10.0},
}
#: The gyrowheel's lateral block (5.5) and its input, for the beta-loop's linear side.
GYRO_LATERAL = ["heading_rate", "tilt", "tilt_rate", "precession_rate", "precession_angle"]


@dataclass
class StabilityMap:
    """A map over ``x_values`` (columns) and ``y_values`` (rows); see the module docs."""

    env_id: str
    x_name: str
    x_values: np.ndarray
    y_name: str
    y_values: np.ndarray
    simulated: np.ndarray
    linear: np.ndarray | None
    linear_sampled: np.ndarray | None
    theory: dict[str, dict[str, list[float]]] = field(default_factory=dict)
    settings: dict[str, Any] = field(default_factory=dict)

    def agreement(self) -> float:
        """The share of grid points where the simulation (all episodes kept) and the sampled
        linear loop (growth rate < 0) agree."""
        if self.linear_sampled is None:
            return math.nan
        return float(((self.simulated == 1.0) == (self.linear_sampled < 0)).mean())

    def to_dict(self) -> dict[str, Any]:
        def arr(a):
            return None if a is None else np.asarray(a).tolist()

        return {
            "env_id": self.env_id, "x_name": self.x_name, "x_values": arr(self.x_values), "y_name": self.y_name,
            "y_values": arr(self.y_values), "simulated": arr(self.simulated), "linear": arr(self.linear),
            "linear_sampled": arr(self.linear_sampled), "theory": self.theory, "settings": self.settings,
        }

    def save(self, out: str | Path) -> dict[str, Path]:
        """``stability_map.json`` and ``stability_map.png`` in ``out``."""
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        paths = {"json": out / "stability_map.json", "png": out / "stability_map.png"}
        paths["json"].write_text(json.dumps(self.to_dict(), indent=1))
        self.plot(paths["png"])
        return paths

    def plot(self, path: str | Path) -> Path:
        """Two panels: the simulated share of episodes kept, and the linear loop's growth
        rate (stable region filled, the sampled loop's edge as a line), each with the theory's
        boundary."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        x, y = self.x_values, self.y_values
        panels = 2 if self.linear is not None else 1
        fig, axes = plt.subplots(1, panels, figsize=(6.2 * panels, 4.8), dpi=110, squeeze=False)
        ax = axes[0, 0]
        im = ax.pcolormesh(x, y, self.simulated, shading="nearest", cmap="RdYlGn", vmin=0, vmax=1)
        fig.colorbar(im, ax=ax, label="share of episodes kept")
        ax.set_title(f"{self.env_id}: simulation")
        if self.linear is not None:
            ax2 = axes[0, 1]
            ax2.contourf(x, y, (self.linear < 0).astype(float), levels=[0.5, 1.5], colors=["#cfe8cf"])
            ax2.contour(x, y, self.linear_sampled, levels=[0.0], colors="tab:blue", linewidths=1.5)
            ax2.plot([], [], color="tab:blue", label=f"sampled at {self.settings.get('dt', 0) * 1e3:g} ms: edge")
            ax2.fill_between([], [], color="#cfe8cf", label="continuous linear loop stable")
            ax2.set_title(f"{self.env_id}: linearization")
        for a in axes[0]:
            for j, (label, c) in enumerate(self.theory.items()):
                a.plot(c["x"], c["y"], color=["k", "tab:red", "tab:purple"][j % 3], lw=1.8, ls=["-", "--", ":"][j % 3],
                       label=label)
            a.set_xlim(x.min(), x.max())
            a.set_ylim(y.min(), y.max())
            a.set_xlabel(self.x_name)
            a.set_ylabel(self.y_name)
            if a.get_legend_handles_labels()[0]:
                a.legend(fontsize=7, loc="best")
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
        return Path(path)


#: The gyrowheel's most torque saturation a stable β-loop shows (share of steps): a loop the
#: linearization calls unstable can keep the wheel up in a saturated limit cycle, saturating on
#: every swing (a third of the steps at k4 = 3.4, k5 = 50); a stable one saturates only in a
#: start transient, if at all.
GYRO_SATURATION_LIMIT = 0.02


def default_stable(env_id: str, e: Evaluation) -> np.ndarray:
    """``[N, E]``: the episodes that did not fail (``FAILURES``), for the gyrowheel also
    without a saturated limit cycle (``torque_saturation <= GYRO_SATURATION_LIMIT``)."""
    ok = ~np.isin(e.end_reasons, FAILURES.get(env_id, ()))
    if env_id == "Gyrowheel-v0":
        ok &= e.metrics["torque_saturation"] <= GYRO_SATURATION_LIMIT
    return ok


def _is_config_key(name: str) -> bool:
    return "." in name or "[" in name


def stability_map(
    env_id: str,
    x: tuple[str, Any],
    y: tuple[str, Any],
    *,
    gains: dict[str, float] | None = None,
    speed: float | None = None,
    config=None,
    overrides: dict[str, Any] | None = None,
    envs_per_point: int = 4,
    seed: int = 0,
    stable: Callable[[Evaluation], np.ndarray] | None = None,
    linear: bool = True,
    num_threads: int | None = None,
    out: str | Path | None = None,
) -> StabilityMap:
    """Sweeps the grid ``x`` x ``y`` (each ``(name, values)``); see the module docs.

    ``gains`` sets other gains of the paper controller (the config's by default), ``speed``
    the operating speed when no axis is ``"speed"`` (the ruler law's base voltage then comes
    from the config or ``gains``; the gyrowheel holds 0 m/s by default). ``stable`` maps an
    :class:`Evaluation` to ``[N, E]`` booleans. With ``out``, the map is saved there."""
    from . import make_vec

    (xn, xv), (yn, yv) = x, y
    xv, yv = np.asarray(xv, dtype=float), np.asarray(yv, dtype=float)
    if xv.ndim != 1 or yv.ndim != 1 or len(xv) < 2 or len(yv) < 2:
        raise ConfigError("stability_map: each axis needs at least two values")
    if xn == yn:
        raise ConfigError(f"stability_map: both axes are {xn!r}")
    if int(envs_per_point) < 1:
        raise ConfigError(f"envs_per_point: expected an integer >= 1, got {envs_per_point}")
    m = int(envs_per_point)
    base = {**BASE_OVERRIDES.get(env_id, {}), **(overrides or {})}
    gyro = env_id == "Gyrowheel-v0"
    drive = env_id in ("LineFollow-v0", "Snake-v0")

    probe = make_vec(env_id, 1, config=config, overrides=base, seed=seed, num_threads=1)
    info = probe.controller
    dt = probe.control_period
    names = info.gain_names
    for n in (xn, yn):
        if n not in names and n != "speed" and not _is_config_key(n):
            probe.close()
            raise ConfigError(f"axis {n!r}: expected a gain of {info.name} ({names}), 'speed' or a config key")
        if n == "speed" and not (gyro or drive):
            probe.close()
            raise ConfigError(f"axis 'speed': {env_id} has no operating speed")
    bad = [g for g in (gains or {}) if g not in names]
    if bad:
        probe.close()
        raise ConfigError(f"{info.name} has no gain {bad}; its gains are {names}")
    probe.close()
    fixed = info.defaults.copy()
    for g, v in (gains or {}).items():
        fixed[names.index(g)] = float(v)

    # Config-level axes: config keys, and the gyrowheel's speed (its command). One batch per
    # combination of their values; the other axes vary within the batch.
    def config_level(n: str) -> bool:
        return _is_config_key(n) or (gyro and n == "speed")

    grid = [(i, j) for i in range(len(yv)) for j in range(len(xv))]
    groups: dict[tuple, list[tuple[int, int]]] = {}
    for i, j in grid:
        key = tuple((n, v) for n, v in ((xn, xv[j]), (yn, yv[i])) if config_level(n))
        groups.setdefault(key, []).append((i, j))

    def point(i: int, j: int) -> dict[str, float]:
        return {xn: float(xv[j]), yn: float(yv[i])}

    sim = np.zeros((len(yv), len(xv)))
    lin = np.full((len(yv), len(xv)), np.nan) if linear and (gyro or drive) else None
    lin_s = np.full((len(yv), len(xv)), np.nan) if lin is not None else None
    for key, pts in groups.items():
        over = dict(base)
        for n, v in key:
            if n == "speed":
                over.update({"command.speed_min": v, "command.speed_max": v, "start.speed": v})
            else:
                over[n] = v
        if gyro and not any(n == "speed" for n, _ in key):
            v = 0.0 if speed is None else float(speed)
            over.update({"command.speed_min": v, "command.speed_max": v, "start.speed": v})
        venv = make_vec(env_id, len(pts) * m, config=config, overrides=over, seed=seed, num_threads=num_threads)
        try:
            rows = []
            for i, j in pts:
                rows.append(_gains_at(venv, names, fixed, point(i, j), speed, drive))
            g = np.repeat(np.array(rows), m, axis=0)
            e = venv.evaluate(info.name, g, seed=seed, scenarios=m)
            ok = np.asarray(stable(e), dtype=bool) if stable is not None else default_stable(env_id, e)
            if ok.shape != e.returns.shape:
                raise ConfigError(f"stable: expected [N, E] = {e.returns.shape} booleans, got {ok.shape}")
            for c, (i, j) in enumerate(pts):
                sim[i, j] = ok[c * m:(c + 1) * m].mean()
                if lin is not None:
                    lin[i, j], lin_s[i, j] = _linear_growth(env_id, venv, names, rows[c], point(i, j), speed, dt)
        finally:
            venv.close()

    theory = _theory(env_id, config, base, xn, xv, yn, yv, names, fixed, speed, seed)
    result = StabilityMap(env_id, xn, xv, yn, yv, sim, lin, lin_s, theory,
                          {"envs_per_point": m, "seed": seed, "overrides": base, "config": None if config is None else str(config),
                           "gains": dict(zip(names, fixed.tolist())), "speed": speed, "dt": dt})
    if out is not None:
        result.save(out)
    return result


def _model(venv, about: str, v: float):
    """Env 0's linear model about the equilibrium ``about`` at speed ``v``, cached per batch
    (the grid asks the same few speeds again and again)."""
    cache = venv.__dict__.setdefault("_stability_models", {})
    key = (about, float(v))
    if key not in cache:
        cache[key] = venv.linearize(about, speed=float(v), envs=[0])[0]
    return cache[key]


def _steady_voltage(venv, v: float) -> float:
    """The equal voltages holding straight motion at ``v`` (2.36), from the env's own model."""
    return float(_model(venv, "straight", v).u0[0])


def _gains_at(venv, names, fixed, pt: dict[str, float], speed, drive: bool) -> np.ndarray:
    row = fixed.copy()
    for n, v in pt.items():
        if n in names:
            row[names.index(n)] = v
    v = pt.get("speed", speed)
    if drive and v is not None:
        row[names.index("base_voltage")] = _steady_voltage(venv, v)
    return row


def _speed_of(venv, names, row) -> float:
    """The straight-motion speed under the ruler law's base voltage."""
    u1 = _steady_voltage(venv, 1.0)
    return float(row[names.index("base_voltage")]) / u1


def _growth(a: np.ndarray, b: np.ndarray, f: np.ndarray, dt: float, skip: int) -> tuple[float, float]:
    """The largest growth rate of ``A + B F`` (continuous) and of its zero-order-hold sampling
    at ``dt`` with the feedback applied at the samples, leaving out the ``skip`` modes closest
    to 0 (the modes no feedback moves)."""
    from scipy.linalg import expm

    ev = np.linalg.eigvals(a + b @ f)
    ev = ev[np.argsort(np.abs(ev))][skip:]
    n, k = b.shape
    big = np.zeros((n + k, n + k))
    big[:n, :n], big[:n, n:] = a, b
    e = expm(big * dt)
    z = np.linalg.eigvals(e[:n, :n] + e[:n, n:] @ f)
    z = z[np.argsort(np.abs(z - 1.0))][skip:]
    return float(ev.real.max()), float((np.log(np.abs(z)) / dt).max())


def _linear_growth(env_id, venv, names, row, pt, speed, dt) -> tuple[float, float]:
    if env_id == "Gyrowheel-v0":
        v = pt.get("speed", 0.0 if speed is None else speed)
        lm = _model(venv, "upright", float(v)).select(GYRO_LATERAL, ["precession_torque"])
        k4, k5 = row[names.index("k4")], row[names.index("k5")]
        f = -np.array([[0.0, 0.0, 0.0, k4, k5]])
        # The first integral (5.5): one zero mode the loop cannot move.
        return _growth(lm.a, lm.b, f, dt, skip=1)
    # The two-wheeled robot's corrected ruler law (4.8)-(4.9) as output feedback on the
    # straight-motion model: steer = k1 Δ - k2 Ω with Ω from the encoders' wheel speeds.
    v = _speed_of(venv, names, row)
    lm = _model(venv, "straight", v)
    keep = [s for s in lm.state_names if s != "x"]
    sub = lm.select(keep)
    c = {n: sub.c[sub.output_names.index(n)] for n in ("wheel_speed_right", "wheel_speed_left")}
    cache = venv.__dict__.setdefault("_stability_models", {})
    if "half_track" not in cache:
        cache["half_track"] = float(venv.params()["half_track"][0])
    l = cache["half_track"]
    if env_id == "LineFollow-v0":
        delta = sub.c[sub.output_names.index("ruler0_signal")]
    else:  # Snake: the virtual ruler h_B ahead of A on the planned path, Δ = -(y + h ψ)
        h = row[names.index("ruler_distance")]
        delta = np.zeros(len(keep))
        delta[keep.index("y")], delta[keep.index("heading")] = -1.0, -h
    k1, k2 = row[names.index("gain")], row[names.index("damping")]
    omega = (c["wheel_speed_right"] - c["wheel_speed_left"]) / (2 * l)
    steer = k1 * delta - k2 * omega
    f = np.vstack([steer, -steer])
    return _growth(sub.a, sub.b, f, dt, skip=0)


def _theory(env_id, config, base, xn, xv, yn, yv, names, fixed, speed, seed) -> dict[str, dict[str, list[float]]]:
    from . import make_vec

    out: dict[str, dict[str, list[float]]] = {}
    venv = make_vec(env_id, 1, config=config, overrides=base, seed=seed, num_threads=1)
    try:
        venv.reset(seed=seed)
        p = {k: float(v[0]) for k, v in venv.params().items()}
        if env_id in ("LineFollow-v0", "Snake-v0"):
            h_axis = "ruler[0].distance" if env_id == "LineFollow-v0" else "ruler_distance"
            aliases = {h_axis, "ruler.0.distance"}
            k = p["gear_ratio"] * p["motor_constant"] / p["wheel_radius"]
            ll, r_, j_ = p["half_track"], p["resistance"], p["J"]
            g = k * ll / r_
            k_omega = 2 * k * k * ll * ll / r_
            m1a = p["platform_mass"] * p["com_offset"]

            def h_crit(v0, k2):
                return j_ * v0 / (m1a * v0 + k_omega + 2 * k2 * g)

            k2 = fixed[names.index("damping")]
            v0 = speed if speed is not None else fixed[names.index("base_voltage")] / _steady_voltage(venv, 1.0)
            label = "digest §1.7: critical h_B = J V0/(m1 a V0 + kΩ + 2 k2 g)"
            for sa, ha, sv, hv in ((xn, yn, xv, yv), (yn, xn, yv, xv)):
                if ha in aliases and sa in ("speed", "damping"):
                    s = np.linspace(sv.min(), sv.max(), 200)
                    hc = h_crit(s, k2) if sa == "speed" else h_crit(v0, s)
                    xs, ys = (s, hc) if sa == xn else (hc, s)
                    out[label] = {"x": list(map(float, xs)), "y": list(map(float, ys))}
        elif env_id == "Gyrowheel-v0":
            def bounds(v):
                lm = _model(venv, "upright", float(v)).select(GYRO_LATERAL, ["precession_torque"])
                a = lm.a
                h, a11, c2, a22 = p["H"], p["a11"], p["c2"], p["a22"]
                g12 = a[0, 2] * a11 - h
                g21 = -a[2, 0] * a22
                return c2 * h * h / ((h + g12) * (h + g21) - a11 * c2), c2 * h * h / ((h + g12) * (h + g21))

            if "k5" in (xn, yn):
                k5_is_x = xn == "k5"
                other, ov = (yn, yv) if k5_is_x else (xn, xv)
                if other == "speed":
                    s = np.linspace(ov.min(), ov.max(), 60)
                    b = np.array([bounds(v) for v in s])
                    for col, label in ((0, "corrected (5.6)"), (1, "printed (5.6)")):
                        xs, ys = (b[:, col], s) if k5_is_x else (s, b[:, col])
                        out[label] = {"x": list(map(float, xs)), "y": list(map(float, ys))}
                else:
                    b = bounds(0.0 if speed is None else speed)
                    ends = [float(ov.min()), float(ov.max())]
                    for col, label in ((0, f"corrected (5.6): k5 = {b[0]:.2f}"), (1, f"printed (5.6): k5 = {b[1]:.2f}")):
                        line = [float(b[col])] * 2
                        out[label] = {"x": line, "y": ends} if k5_is_x else {"x": ends, "y": line}
    finally:
        venv.close()
    return out
