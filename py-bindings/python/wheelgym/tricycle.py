"""The tricycle with a caster ("piano") wheel of §2.1: free and driven motion by the Maggi
equations (2.8), the dimensionless free motion (2.13)–(2.16), its singular points and phase
portrait. The model is ``env_core::models::tricycle`` (Rust), with the digest's corrections:
the 7×2 ``H`` with the left wheel's row, the ``M2`` column ``(sin β, −b cos β − d5)/d5``, the
corrected ``B⁽ᴼ⁾`` and ``p4 = b/d5``, ``p5 = √(a22/a11)/d5``.

>>> from wheelgym import tricycle
>>> [pt["kind"] for pt in tricycle.singular_points()]          # the paper's p of fig. 2.2
['saddle', 'stable node', 'unstable node', 'saddle']
>>> robot = tricycle.Tricycle.example().balanced()               # (2.12) holds: a25 = 0
>>> run = robot.simulate(speed=0.5, yaw_rate=1.0, fork_angle=2.0, t=5.0)
>>> run["speed"].shape
(5001,)

Parameters (SI units; the paper's symbols): ``com_offset`` a = AC1 (the platform's centre of
mass ahead of the axle's centre A), ``pivot_offset`` b = AB (the fork's pivot ahead of A;
negative behind), ``fork_com`` d2 = BC2, ``trail`` d5 = BC5, ``half_track`` l,
``wheel_radius`` r, ``caster_radius`` r5, ``mass`` (m1 … m5: platform, fork, right and left
rear wheels, caster), ``gyration`` (ρ1 … ρ5, about the vertical), ``axle_gyration``
(ρy3, ρy4, ρy5, about the wheels' axles). A missing, unknown or bad one is a
:class:`wheelgym.ConfigError`.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any, Sequence

import numpy as np

from . import _native

#: The paper's parameters of figs. 2.2–2.3 for (2.16).
PAPER_P = (0.671, 0.664, 0.456, 6.0, 4.12)

#: The state's entries, in order (``simulate`` returns each as an array).
STATE_NAMES = ("x", "y", "heading", "fork_angle", "right_wheel_angle", "left_wheel_angle", "caster_angle",
               "speed", "yaw_rate")


@dataclass(frozen=True)
class Tricycle:
    """A tricycle's parameters (see the module's doc), with its coefficients and motion."""

    com_offset: float
    pivot_offset: float
    fork_com: float
    trail: float
    half_track: float
    wheel_radius: float
    caster_radius: float
    mass: tuple[float, float, float, float, float]
    gyration: tuple[float, float, float, float, float]
    axle_gyration: tuple[float, float, float]

    @classmethod
    def example(cls) -> "Tricycle":
        """An example robot: the digest's §4.1 lab platform (m1 = 7 kg, ρ1 = 0.14 m, a = −0.08 m,
        l = 0.17 m, r = 0.075 m, 0.4 kg wheels) with a caster 0.3 m behind the axle on a
        5 cm trail (the caster's numbers are ours: the paper gives none)."""
        return cls(com_offset=-0.08, pivot_offset=-0.3, fork_com=0.02, trail=0.05, half_track=0.17,
                   wheel_radius=0.075, caster_radius=0.035, mass=(7.0, 0.3, 0.4, 0.4, 0.2),
                   gyration=(0.14, 0.03, 0.03, 0.03, 0.015), axle_gyration=(0.053, 0.053, 0.025))

    def params(self) -> dict[str, Any]:
        """The parameters as the native functions take them."""
        d = asdict(self)
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}

    def coefficients(self) -> dict[str, Any]:
        """``a11, a12, a22, a25, gamma, gamma1, gamma2`` of (2.8)/(2.11)/(2.12), ``p`` (p1 … p5
        of (2.16)) and ``balanced_fork_gyration`` (the ρ2 that makes ``a25 = 0``, or None)."""
        return _native.tricycle_coefficients(self.params())

    @property
    def p(self) -> tuple[float, ...]:
        """``p1 … p5`` of (2.16); the reduction holds when ``a12 = a25 = 0``."""
        return tuple(self.coefficients()["p"])

    def balanced(self) -> "Tricycle":
        """The same robot with identical rear wheels (the right one's) and the fork's ρ2 chosen
        so that (2.12) holds: its free motion is (2.13)–(2.16). A ``ValueError`` when no real
        ρ2 does."""
        same = replace(self, mass=(*self.mass[:3], self.mass[2], self.mass[4]),
                       gyration=(*self.gyration[:3], self.gyration[2], self.gyration[4]),
                       axle_gyration=(self.axle_gyration[0], self.axle_gyration[0], self.axle_gyration[2]))
        rho2 = same.coefficients()["balanced_fork_gyration"]
        if rho2 is None:
            raise ValueError("no real fork gyration satisfies (2.12) for this caster and fork")
        g = list(same.gyration)
        g[1] = rho2
        return replace(same, gyration=tuple(g))

    def simulate(self, *, speed: float = 0.0, yaw_rate: float = 0.0, fork_angle: float = 0.0, heading: float = 0.0,
                 t: float = 10.0, dt: float = 1e-3, moments: Sequence[float] | None = None,
                 state: Sequence[float] | None = None) -> dict[str, np.ndarray]:
        """The motion over ``t`` seconds by RK4 steps of ``dt`` from rest at the origin with the
        given ``speed`` V, ``yaw_rate`` Ω, ``fork_angle`` β and ``heading`` ψ (or from a whole
        ``state`` of :data:`STATE_NAMES`), under the constant ``moments`` (M2, M3, M4, M5; N m;
        default free motion). Returns ``t`` and every state entry as arrays, with the kinetic
        energy ``energy`` (2.7)."""
        s0 = list(state) if state is not None else [0.0, 0.0, heading, fork_angle, 0.0, 0.0, 0.0, speed, yaw_rate]
        steps = int(round(t / dt))
        m = None if moments is None else tuple(float(x) for x in moments)
        if m is not None and len(m) != 4:
            raise ValueError(f"moments: expected (M2, M3, M4, M5), got {moments!r}")
        traj = _native.tricycle_simulate(self.params(), [float(x) for x in s0], float(dt), steps, m)
        out = {name: traj[:, i] for i, name in enumerate(STATE_NAMES)}
        out["energy"] = traj[:, len(STATE_NAMES)]
        out["t"] = np.arange(steps + 1) * dt
        return out


def singular_points(p: Sequence[float] = PAPER_P) -> list[dict[str, Any]]:
    """The four singular points of (2.16) on the torus (P1 (0, 0), P2 (0, π), P3 (π, π),
    P4 (π, 0)): ``name``, ``at``, ``jacobian`` (2×2 array), ``eigenvalues`` (complex) and
    ``kind`` (``saddle``, ``stable node``, ``unstable node``, ``stable focus``, ``unstable
    focus``, ``center`` or ``degenerate``)."""
    pts = _native.tricycle_singular_points([float(x) for x in _check_p(p)])
    for pt in pts:
        pt["jacobian"] = np.array(pt["jacobian"])
        pt["eigenvalues"] = np.array([complex(re, im) for re, im in pt["eigenvalues"]])
    return pts


def trajectories(starts: np.ndarray, p: Sequence[float] = PAPER_P, tau: float = 30.0, dtau: float = 0.01) -> np.ndarray:
    """Trajectories of (2.16) from ``starts`` (``[K, 2]``: α, β) over the dimensionless time
    ``tau``: ``[K, steps + 1, 2]`` (unwrapped angles)."""
    starts = np.ascontiguousarray(np.atleast_2d(starts), dtype=np.float64)
    return _native.tricycle_reduced_trajectories([float(x) for x in _check_p(p)], starts, float(dtau),
                                                 int(round(tau / dtau)))


def wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped into [−π, π)."""
    return (np.asarray(angle) + np.pi) % (2 * np.pi) - np.pi


def phase_portrait(p: Sequence[float] = PAPER_P, ax: Any = None, grid: int = 9, tau: float = 30.0) -> Any:
    """The phase portrait of (2.16) on the torus unrolled to [−π, π]² (the paper's figs. 2.2 and
    2.3): the flow's streamlines, the trajectories from a ``grid`` × ``grid`` of starts, and the
    singular points marked by type. Returns the matplotlib axes (a new figure when ``ax`` is None)."""
    import matplotlib.pyplot as plt

    p = _check_p(p)
    if ax is None:
        _, ax = plt.subplots(figsize=(6.4, 6.0))
    a, b = np.meshgrid(np.linspace(-np.pi, np.pi, 61), np.linspace(-np.pi, np.pi, 61))
    da, db = _native.tricycle_reduced_rhs(list(p), a.ravel(), b.ravel())
    ax.streamplot(a, b, da.reshape(a.shape), db.reshape(a.shape), color="0.75", density=1.2, linewidth=0.6)
    g = (np.arange(grid) - (grid - 1) / 2) * (2 * np.pi / grid)  # cell centres
    starts = np.array([[x, y] for x in g for y in g])
    for tr in trajectories(starts, p, tau):
        w = wrap(tr)
        jumps = np.flatnonzero(np.any(np.abs(np.diff(w, axis=0)) > np.pi, axis=1)) + 1
        for seg in np.split(w, jumps):
            ax.plot(seg[:, 0], seg[:, 1], "C0-", lw=0.8)
    marks = {"saddle": ("X", "C3"), "stable node": ("o", "C2"), "unstable node": ("o", "C1"),
             "stable focus": ("s", "C2"), "unstable focus": ("s", "C1"), "center": ("D", "C4"),
             "degenerate": ("*", "k")}
    for pt in singular_points(p):
        for da_ in (-2 * np.pi, 0.0):
            for db_ in (-2 * np.pi, 0.0):
                x, y = pt["at"][0] + da_, pt["at"][1] + db_
                if -np.pi - 1e-9 <= x <= np.pi + 1e-9 and -np.pi - 1e-9 <= y <= np.pi + 1e-9:
                    m, c = marks[pt["kind"]]
                    ax.plot(x, y, m, color=c, ms=9, mec="k")
        ax.annotate(f"{pt['name']} {pt['kind']}", wrap(np.array(pt["at"])), textcoords="offset points",
                    xytext=(6, 6), fontsize=8)
    ax.set_xlim(-np.pi, np.pi)
    ax.set_ylim(-np.pi, np.pi)
    ax.set_xlabel("α (rad)")
    ax.set_ylabel("β (rad)")
    ax.set_title("(2.16), p = (" + ", ".join(f"{x:g}" for x in p) + ")")
    return ax


def _check_p(p: Sequence[float]) -> tuple[float, ...]:
    p = tuple(float(x) for x in p)
    if len(p) != 5 or not all(np.isfinite(p)):
        from .errors import ConfigError

        raise ConfigError(f"p: expected five finite numbers p1 … p5, got {p!r}")
    return p
