"""Linear models of an env's own dynamics, for control engineers.

``venv.linearize(about="current" | <equilibrium>, speed=...)`` returns one :class:`LinearModel`
per env: ``ẋ = A (x − x0) + B (u − u0)``, ``y − y0 = C (x − x0) + D (u − u0)``, the numerical
linearization (fourth-order central differences) of the same derivative the simulator
integrates, with the state, input and output names. Inputs are physical (volts, newton metres)
in the order of the env's actions (``u = action · action_scale``); outputs are the noise-free
sensor readings. The equilibria are ``"straight"`` (LineFollow-v0, Snake-v0: steady straight
motion (2.36)) and ``"upright"`` (Gyrowheel-v0: the steady rolling (5.2)), at a forward speed.

:meth:`LinearModel.to_statespace` gives a python-control ``StateSpace`` (``pip install
control``), so that ``control.lqr``, ``control.step_response``, ``control.bode``, pole maps and
``control.ctrb`` / ``control.obsv`` work on it directly; ``discrete=True`` samples it at the
control period with the action held (zero-order hold, as the env holds its actions).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class LinearModel:
    """One env's linear model; see the module docs."""

    a: np.ndarray
    b: np.ndarray
    c: np.ndarray
    d: np.ndarray
    x0: np.ndarray
    u0: np.ndarray
    y0: np.ndarray
    action_scale: np.ndarray
    state_names: list[str]
    input_names: list[str]
    output_names: list[str]
    about: str
    dt: float

    @classmethod
    def _from_native(cls, m: dict, dt: float) -> "LinearModel":
        return cls(dt=float(dt), **m)

    def eigenvalues(self) -> np.ndarray:
        """The eigenvalues of ``A``."""
        return np.linalg.eigvals(self.a)

    def discretize(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Ad, Bd)`` of the zero-order-hold sampling at the control period ``dt``:
        ``x[k+1] − x0 = Ad (x[k] − x0) + Bd (u[k] − u0)``, from the exponential of the
        augmented matrix ``[[A, B], [0, 0]] dt`` (exact for the linear model)."""
        from scipy.linalg import expm

        n, m = self.b.shape
        big = np.zeros((n + m, n + m))
        big[:n, :n] = self.a
        big[:n, n:] = self.b
        e = expm(big * self.dt)
        return e[:n, :n], e[:n, n:]

    def to_statespace(self, discrete: bool = False):
        """A python-control ``StateSpace`` with this model's names (continuous, or sampled at
        the control period with ``discrete=True``)."""
        try:
            import control
        except ImportError as e:  # pragma: no cover - control is in the dev requirements
            raise ImportError("to_statespace() needs python-control: pip install control") from e
        names = dict(states=self.state_names, inputs=self.input_names, outputs=self.output_names)
        if discrete:
            ad, bd = self.discretize()
            return control.ss(ad, bd, self.c, self.d, self.dt, **names)
        return control.ss(self.a, self.b, self.c, self.d, **names)

    def select(self, states: list[str], inputs: list[str] | None = None, outputs: list[str] | None = None) -> "LinearModel":
        """The model restricted to some states, inputs and outputs, by name (e.g. the
        gyrowheel's lateral block). The dropped states' couplings are dropped with them: take
        a self-contained block (one the kept states' derivatives do not leave)."""
        inputs = self.input_names if inputs is None else inputs
        outputs = self.output_names if outputs is None else outputs
        si = [self.state_names.index(s) for s in states]
        ui = [self.input_names.index(u) for u in inputs]
        yi = [self.output_names.index(y) for y in outputs]
        return LinearModel(
            a=self.a[np.ix_(si, si)],
            b=self.b[np.ix_(si, ui)],
            c=self.c[np.ix_(yi, si)],
            d=self.d[np.ix_(yi, ui)],
            x0=self.x0[si],
            u0=self.u0[ui],
            y0=self.y0[yi],
            action_scale=self.action_scale[ui],
            state_names=list(states),
            input_names=list(inputs),
            output_names=list(outputs),
            about=self.about,
            dt=self.dt,
        )
