"""Program (contour) motion of §3: a point M of the two-wheeled robot, ``h`` ahead of the axle,
moves along a given path at a given speed. The heading is then (3.2)'s solution, the speed of A
is (3.3), and the motor voltages come from the reduced model (2.28) inverted. Where the path's
curvature jumps, the voltages jump. The model is ``env_core::analysis::program`` (Rust).

>>> from wheelgym import program
>>> run = program.two_quarter_circles(h=0.2, psi0=0.0)      # the paper's fig. 3.1 path, R = 1 m, 1 m/s
>>> round(float(run["speed"][run["t"] == run["t1"]][0]), 6)  # V at t1 (continuous there)
0.979814
>>> round(program.max_voltage(run), 2)                        # the digest's 3.E table
12.88

The same inverse model drives an environment open loop: :func:`feedforward` gives the
actions that move LineFollow's ruler centre along its line (tracked to about 0.01 mm on the
reduced model).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _native


def two_quarter_circles(h: float, psi0: float = 0.0, *, radius: float = 1.0, speed: float = 1.0,
                        robot: dict[str, float] | None = None, samples: int = 2001) -> dict[str, Any]:
    """The program motion along (3.4). M is at ``h`` ahead of the axle (``0 < h < radius``), the
    path is two quarter circles of ``radius`` at ``speed``, and the start heading is ``psi0``.

    Returns arrays over ``[0, t2]`` (``samples`` times, with ``t1`` twice: just before and
    just after the corner):
    - ``t`` and ``heading`` (3.5)/(3.6);
    - ``speed`` V and ``yaw_rate`` Ω, with their rates ``speed_rate`` and ``yaw_acceleration``;
    - ``voltage_sum`` U_σ and ``voltage_difference`` U_δ;
    - the motor voltages ``voltage_right`` U1 and ``voltage_left`` U2 (unsaturated);
    - M's path ``xm``, ``ym``.

    It also gives ``t1``, ``t2`` and ``battery_voltage``. ``robot`` overrides the digest's
    proposed robot (drive parameter names, e.g. ``{"gear_ratio": 30}``). Its reduced model
    (L = 0) is inverted.
    """
    return _native.program_two_quarter_circles(float(h), float(psi0), float(radius), float(speed), robot, int(samples))


def feedforward(venv: Any, speed: float, steps: int | None = None, *, env: int = 0) -> np.ndarray:
    """Program motion of §3 as a feed-forward controller: the open-loop actions, ``[steps, 2]``
    float32, under which env ``env`` of an in-process LineFollow ``venv`` (a
    :class:`wheelgym.vector.WheelgymVectorEnv` or a single env) moves ruler 0's centre M along
    its line at ``speed`` (m/s) from where it is now.

    The heading follows (3.2) from the env's heading; the voltages are the reduced model
    (2.28) inverted, averaged over each control period, as fractions of the battery voltage.
    ``steps`` defaults to the episode's length. The env must already move as the program
    starts (the speed and yaw rate of (3.3) and (3.2) at ``t = 0``, e.g.
    ``{"start.speed": speed}`` on a straight), M must be on the line, and no period may need
    more than the battery's voltage: each is a :class:`wheelgym.ConfigError` saying which.
    Driven open loop, the reduced model (``motor.model = "reduced"``) keeps M within about
    0.01 mm of the default oval; the full model lags by ``L/R`` (about 0.06 mm).

    On the server backend the server's batch computes it, from the env's state there (the
    same values as in-process, bit for bit).
    """
    from .errors import ConfigError

    batch = getattr(getattr(venv, "unwrapped", venv), "_batch", None)
    if batch is None or not hasattr(batch, "program_actions"):
        raise ConfigError(f"feedforward: needs a wheelgym env, got {type(venv).__name__}")
    if steps is None:
        steps = int(batch.max_episode_steps)
    return batch.program_actions(int(env), float(speed), int(steps))


def max_voltage(run: dict[str, Any]) -> float:
    """The largest motor voltage magnitude of a program, against ``run["battery_voltage"]``."""
    return float(max(np.max(np.abs(run["voltage_right"])), np.max(np.abs(run["voltage_left"]))))


def plot(run: dict[str, Any], axes: Any = None) -> Any:
    """The paper's figs. 3.2 and 3.3 for one program: the heading, and both motors' voltages
    with the battery's limit. Returns the axes (a new figure when ``axes`` is None)."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(11, 4))
    ax1, ax2 = axes
    ax1.plot(run["t"], run["heading"])
    ax1.set_xlabel("t (s)")
    ax1.set_ylabel("ψ (rad)")
    ax1.set_title("heading (3.5), (3.6)")
    ax2.plot(run["t"], run["voltage_right"], label="U1 (right)")
    ax2.plot(run["t"], run["voltage_left"], label="U2 (left)")
    for s in (1, -1):
        ax2.axhline(s * run["battery_voltage"], color="k", ls=":", lw=0.8)
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("V")
    ax2.set_title("motor voltages (2.28) inverted")
    ax2.legend()
    return axes
