"""The paper's models beyond the environments, for reproducing its figures and checking a
controller against its theory (the models are ``env_core::analysis``, Rust):

- the dimensionless free motion (2.35) of §2.3 and its reduced model (2.38): runs, the two
  largest Lyapunov exponents (limit cycles against irregular attractors, figs. 2.8–2.12), and
  the equilibria's stability on a grid (fig. 2.7);
- the gyrowheel's β-loop of §5 in the nonlinear model after a lateral push (the corrected
  bound (5.6) in simulation).

>>> from wheelgym import paper
>>> l1, l2 = paper.lyapunov_exponents(0.5, 8.0, -16.3, [-16.2, 0.1, 0, 0], 500, 1500)  # fig. 2.12
>>> l1 > 0.04                                                                     # irregular
True
"""

from __future__ import annotations

import numpy as np

from . import _native


def free_motion(tau: float, nu: float, alpha: float, xi0, duration: float, every: float = 0.05
                ) -> tuple[np.ndarray, np.ndarray]:
    """A run of the dimensionless free motion (2.35) at ``u_σ = α``, ``u_δ = 0`` from ``xi0``
    (4 values) over ``[0, duration]`` (RK4 at step 0.005), sampled every ``every``:
    ``(t, xi)`` with ``xi`` of shape ``[n, 4]``. ``tau = 0`` runs the reduced model (2.38)
    from ``xi0[:2]``, the currents algebraic (``ξ3 = α − ξ1``, ``ξ4 = −νξ2``). Bad parameters
    are a :class:`wheelgym.ConfigError`."""
    return _native.free_motion_run(float(tau), float(nu), float(alpha), [float(x) for x in xi0], float(duration),
                                   float(every))


def lyapunov_exponents(tau: float, nu: float, alpha: float, xi0, transient: float = 1000.0,
                       duration: float = 4000.0) -> tuple[float, float]:
    """The two largest finite-time Lyapunov exponents of (2.35) at ``u_σ = α`` from ``xi0``
    (``tau > 0``), over ``[transient, transient + duration]`` (Benettin's method on the
    analytic Jacobian). On a limit cycle (figs. 2.8–2.10) the largest is 0 and the next
    negative; on an irregular attractor (figs. 2.11–2.12) the largest is positive and the next
    0."""
    return _native.free_motion_exponents(float(tau), float(nu), float(alpha), [float(x) for x in xi0],
                                         float(transient), float(duration))


def stability_abscissa(taus, nu: float, alphas, circling: bool = False) -> np.ndarray:
    """The spectral abscissa of (2.35)'s Jacobian, ``[len(alphas), len(taus)]``, at the straight
    motion (2.36) or at the circles (2.37) (``circling``; NaN where ``α ≥ −ν``): negative where
    the equilibrium is stable, the paper's fig. 2.7 from the eigenvalues rather than from the
    inequalities (2.41), (2.43)–(2.45)."""
    return _native.free_motion_abscissa([float(t) for t in np.atleast_1d(taus)], float(nu),
                                        [float(a) for a in np.atleast_1d(alphas)], bool(circling))


def realized_scales(tau: float, nu: float) -> tuple[float, float]:
    """``(Ψ_h, L_h)`` of (2.34) (rad, m) for the digest's proposed robot with its platform
    inertia and inductance set to realize ``(tau, nu)`` (its wheels, motors and ``a`` kept)."""
    return _native.realized_scales(float(tau), float(nu))


def path_of_a(tau: float, nu: float, alpha: float, xi0, duration: float, every: float = 0.05,
              psi_h: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The path of the axle midpoint A along a run of (2.35) from ``xi0``, starting at the
    origin heading along ``x``: ``(t, path)`` with ``path`` ``[n, 3]`` of ``(x, y, ψ)``
    (m, m, rad) every ``every`` time units. The path needs the robot's angle scale ``Ψ_h``;
    by default that of :func:`realized_scales` (and lengths in its ``L_h``); with ``psi_h``
    given, ``x`` and ``y`` are in units of ``L_h``."""
    if psi_h is None:
        psi_h, l_h = realized_scales(tau, nu)
    else:
        l_h = 1.0
    t, p = _native.free_motion_path(float(tau), float(nu), float(alpha), [float(x) for x in xi0], float(psi_h),
                                    float(duration), float(every))
    p[:, :2] *= l_h
    return t, p


def gyrowheel_tilt(omega: float, k4: float, k5: float, push: float = 0.01, t_end: float = 10.0,
                   every: float = 0.01) -> tuple[np.ndarray, np.ndarray]:
    """The gyrowheel's tilt (rad) under the β-loop ``u = −(k4 β̇ + k5 β)`` in the nonlinear
    model, from the steady motion (5.2) at wheel spin ``omega`` (rad/s) after a lateral push
    (a tilt rate ``push``, rad/s), for the digest's lumped robot of §3.G (its (5.6) bound is
    32.29 N m/rad at rest, 18.46 at 4 rad/s): ``(t, tilt)`` every ``every`` seconds until
    ``t_end`` or a fall (|tilt| > 0.5 rad)."""
    return _native.gyrowheel_tilt_run(float(omega), float(k4), float(k5), float(push), float(t_end), float(every))
