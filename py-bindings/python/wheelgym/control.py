"""Controllers that run inside the batch, and their closed-loop evaluation.

Every environment has its paper controller (``venv.controller``):

* ``LineFollow-v0``: ``ruler_law``, the corrected ruler law (4.8)-(4.9), gains
  ``base_voltage`` (U0, V), ``gain`` (k1, V/m), ``damping`` (k2, V s/rad);
* ``Snake-v0``: ``snake_pipeline``, the navigation pipeline of section 4 with the same law on
  the virtual ruler, plus ``ruler_distance`` (h_B of (4.6), m);
* ``Gyrowheel-v0``: ``beta_loop``, the precession loop (5.4) with its yaw loop and the (5.8)
  speed loop, gains ``k4``, ``k5``, ``yaw_integral``, ``yaw_filter``, ``speed_gain``,
  ``pitch_gain``, ``pitch_rate_gain``.

Its gains live in each env (the robot's on-board computer), start at the config's
``[baseline]`` values, stay across resets and are set per env with ``venv.set_gains``;
``venv.baseline_actions()`` acts with them.

``state_feedback`` is ``u = u* - K (x - x*)`` with one ``K`` per env on the true state (an
oracle: the robot's sensors do not measure it all), in the coordinates of the env's linear
model about its equilibrium (``venv.controller.feedback``), so that a ``K`` designed on
``venv.linearize(about=...)`` (e.g. by ``control.lqr``) applies as is; the action is
``u / action_scale`` clamped to the action space.

``venv.evaluate(controller, gains, episodes=E, seed=s)`` runs ``E`` whole episodes per env in
closed loop inside Rust (the GIL released, no Python per step) over the config's domain
randomization, and returns an :class:`Evaluation`. Its episodes are exactly those of stepping
the same controller from Python after ``reset(seed=s)`` (``set_gains`` then
``baseline_actions``, or ``controller_actions("state_feedback", K)``), bit for bit, on either
backend (through an env server the batch there runs them).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .errors import ConfigError

STATE_FEEDBACK = "state_feedback"


@dataclass(frozen=True)
class Gain:
    """One gain of a paper controller."""

    name: str
    unit: str
    default: float
    low: float
    high: float
    search: tuple[float, float]
    doc: str


@dataclass(frozen=True)
class Feedback:
    """The state feedback's coordinates: ``K`` is ``len(input_names) x len(state_names)``."""

    about: str
    state_names: list[str]
    input_names: list[str]
    doc: str


@dataclass(frozen=True)
class ControllerInfo:
    """An environment's paper controller (its gains in order) and its state feedback."""

    name: str
    doc: str
    gains: list[Gain]
    feedback: Feedback | None

    @property
    def gain_names(self) -> list[str]:
        return [g.name for g in self.gains]

    @property
    def defaults(self) -> np.ndarray:
        """The config's gains, ``[k]``."""
        return np.array([g.default for g in self.gains])

    @classmethod
    def _from_native(cls, d: dict) -> "ControllerInfo":
        gains = [Gain(**{**g, "search": tuple(g["search"])}) for g in d["gains"]]
        fb = d["feedback"]
        return cls(d["name"], d["doc"], gains, Feedback(**fb) if fb is not None else None)

    def names(self) -> list[str]:
        """The controller names ``evaluate`` accepts."""
        out = ["baseline", self.name]
        if self.feedback is not None:
            out.append(STATE_FEEDBACK)
        return out


@dataclass
class Evaluation:
    """The episodes of ``venv.evaluate``: ``E`` per env, in the order each env finished them.

    ``returns``, ``lengths`` and ``end_reasons`` (names) are ``[N, E]``; ``metrics`` maps each
    of the env's metric names to ``[N, E]``. ``env_steps`` counts the steps of all episodes,
    ``wall_time`` the seconds the call took."""

    returns: np.ndarray
    lengths: np.ndarray
    end_reasons: np.ndarray
    metrics: dict[str, np.ndarray]
    env_steps: int
    wall_time: float
    controller: str
    gains: np.ndarray | None = field(default=None, repr=False)

    @property
    def num_envs(self) -> int:
        return self.returns.shape[0]

    @property
    def episodes(self) -> int:
        return self.returns.shape[1]

    @property
    def env_steps_per_s(self) -> float:
        return self.env_steps / self.wall_time if self.wall_time > 0 else float("inf")

    def ended_by(self, reason: str) -> np.ndarray:
        """``[N, E]`` booleans: the episodes that ended by ``reason`` (``"time_limit"`` or a
        termination of the env)."""
        return self.end_reasons == reason

    def per_env(self, name: str) -> np.ndarray:
        """``[N]``: metric (or ``"return"``, ``"length"``) ``name`` averaged over each env's
        episodes."""
        return self._values(name).mean(axis=1)

    def _values(self, name: str) -> np.ndarray:
        if name == "return":
            return self.returns.astype(np.float64)
        if name == "length":
            return self.lengths.astype(np.float64)
        if name not in self.metrics:
            raise KeyError(f"no metric {name!r}; the env has {sorted(self.metrics)} besides 'return' and 'length'")
        return self.metrics[name]

    def summary(self) -> dict[str, float]:
        """Every metric's mean over all episodes, with the return, the length and the share of
        episodes ending by each reason (``ended_<reason>``)."""
        out = {"return": float(self.returns.mean()), "length": float(self.lengths.mean())}
        out.update({k: float(v.mean()) for k, v in self.metrics.items()})
        for r in np.unique(self.end_reasons):
            out[f"ended_{r}"] = float((self.end_reasons == r).mean())
        return out

    def to_dict(self) -> dict:
        """Plain Python lists, for JSON."""
        return {
            "controller": self.controller,
            "returns": self.returns.tolist(),
            "lengths": self.lengths.tolist(),
            "end_reasons": self.end_reasons.tolist(),
            "metrics": {k: v.tolist() for k, v in self.metrics.items()},
            "env_steps": self.env_steps,
            "wall_time": self.wall_time,
            "gains": None if self.gains is None else self.gains.tolist(),
        }


def _real(x, what: str) -> None:
    """Refuses complex numbers (a cast would drop their imaginary parts silently)."""
    if np.iscomplexobj(x) or isinstance(x, complex):
        raise ConfigError(f"{what}: expected real numbers, got complex values")


def paper_gains(info: ControllerInfo, n: int, gains, current: np.ndarray) -> np.ndarray:
    """``gains`` as ``[n, k]`` float64: an array ``[k]`` (every env) or ``[n, k]``, or a dict
    ``{name: value or [n] values}`` over ``current`` (the envs' gains now)."""
    k = len(info.gains)
    if isinstance(gains, dict):
        out = np.array(current, dtype=np.float64, copy=True)
        for name, v in gains.items():
            if name not in info.gain_names:
                raise ConfigError(f"{info.name} has no gain {name!r}; its gains are {info.gain_names}")
            _real(v, f"gain {name!r}")
            v = np.asarray(v, dtype=np.float64)
            if v.shape not in ((), (n,)):
                raise ConfigError(f"gain {name!r}: expected a number or {n} values (one per env), got shape {v.shape}")
            out[:, info.gain_names.index(name)] = v
        return out
    _real(gains, f"{info.name} gains")
    try:
        g = np.asarray(gains, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"{info.name} gains: expected numbers, got {type(gains).__name__} ({e})") from None
    if g.shape == (k,):
        return np.broadcast_to(g, (n, k)).copy()
    if g.shape != (n, k):
        raise ConfigError(
            f"{info.name} gains: expected shape ({k},) or ({n}, {k}) for the gains {info.gain_names}, got {g.shape}"
        )
    return np.ascontiguousarray(g)


def feedback_gains(info: ControllerInfo, n: int, gains, states: list[str] | None) -> np.ndarray:
    """``K`` as ``[n, m, ns]`` float64 from ``[m, s]`` (every env) or ``[n, m, s]``, whose ``s``
    columns are ``states`` (default: all the feedback's states) — others get 0."""
    fb = info.feedback
    if fb is None:
        raise ConfigError("this environment has no state feedback")
    ns, m = len(fb.state_names), len(fb.input_names)
    cols = list(fb.state_names) if states is None else list(states)
    unknown = [s for s in cols if s not in fb.state_names]
    if unknown:
        raise ConfigError(f"state feedback: unknown states {unknown}; the feedback's states are {fb.state_names}")
    if len(set(cols)) != len(cols):
        raise ConfigError(f"state feedback: states repeated in {cols}")
    _real(gains, "state feedback gains")
    try:
        k = np.asarray(gains, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ConfigError(f"state feedback gains: expected numbers ({e})") from None
    s = len(cols)
    if k.shape == (m, s):
        k = np.broadcast_to(k, (n, m, s))
    elif k.shape != (n, m, s):
        raise ConfigError(
            f"state feedback gains: expected K of shape ({m}, {s}) or ({n}, {m}, {s}) "
            f"({fb.input_names} x {cols}), got {k.shape}"
        )
    full = np.zeros((n, m, ns))
    idx = [fb.state_names.index(c) for c in cols]
    full[:, :, idx] = k
    return full


def _count(name: str, v) -> int:
    """``v`` as a count >= 1, or a ``ConfigError``."""
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
        raise ConfigError(f"evaluate: {name} must be an integer >= 1, got {v!r}")
    return int(v)


class ControllerMixin:
    """``controller``, ``gains``, ``set_gains``, ``controller_actions`` and ``evaluate`` of
    ``self._batch``; see the module docs."""

    @property
    def controller(self) -> ControllerInfo:
        """The paper controller (name, gains with their units, defaults, ranges and search
        intervals) and the state feedback's coordinates."""
        self._check_open()
        return ControllerInfo._from_native(self._batch.controller)

    def gains(self) -> np.ndarray:
        """Every env's paper-controller gains, ``[N, k]`` in the order of
        ``controller.gain_names``."""
        self._check_open()
        return self._batch.gains()

    def set_gains(self, gains) -> None:
        """Sets the paper controller's gains: ``[k]`` for every env, ``[N, k]`` one row per env,
        or a dict ``{name: value or [N] values}`` changing only those gains. They stay across
        resets; ``baseline_actions()`` acts with them. A bad gain is a ``ConfigError`` naming
        it, with nothing set."""
        self._check_open()
        info = self.controller
        g = paper_gains(info, self._batch.num_envs, gains, self._batch.gains())
        self._batch.set_gains(g.ravel())

    def _native_gains(self, controller: str, gains, states):
        info = self.controller
        if controller == STATE_FEEDBACK:
            if gains is None:
                raise ConfigError("state_feedback needs its gains K")
            return feedback_gains(info, self._batch.num_envs, gains, states).ravel()
        if states is not None:
            raise ConfigError("`states` goes with state_feedback")
        if gains is None:
            return None
        if controller not in ("baseline", info.name):
            return None  # the native side names the unknown controller
        return paper_gains(info, self._batch.num_envs, gains, self._batch.gains()).ravel()

    def controller_actions(self, controller: str = "baseline", gains=None, *, states=None, speed=None) -> np.ndarray:
        """Every env's action under ``controller`` now, ``[N, A]``: ``"baseline"`` (the paper
        controller with the envs' own gains, as ``baseline_actions()``) or
        ``"state_feedback"`` with ``K`` (``[m, s]`` or ``[N, m, s]`` over ``states``, default
        all of ``controller.feedback.state_names``) about the equilibrium at ``speed``."""
        self._check_open()
        if controller != STATE_FEEDBACK and gains is not None:
            raise ConfigError("controller_actions: the paper controller acts with the envs' own gains; use set_gains")
        g = self._native_gains(controller, gains, states)
        a = self._batch.controller_actions(controller, g, None if speed is None else float(speed))
        if self._batch.discrete_actions is not None:
            return a[:, 0].astype(np.int64)
        return a

    def evaluate(
        self,
        controller: str = "baseline",
        gains=None,
        *,
        episodes: int = 1,
        seed: int = 0,
        states=None,
        speed=None,
        scenarios: int | None = None,
    ) -> Evaluation:
        """Runs ``episodes`` whole closed-loop episodes per env inside Rust and returns their
        :class:`Evaluation`. ``controller``: ``"baseline"`` or the paper controller's name,
        with ``gains`` (as ``set_gains`` takes them; the envs' own when None, and the envs'
        own are kept), or ``"state_feedback"`` with ``K`` (see ``controller_actions``). Every
        env is reset with ``seed`` first: env ``i`` on random stream ``i``, or with
        ``scenarios=m`` on stream ``i % m``, so that envs ``i, i + m, i + 2m, ...`` face the
        same drawn robot, sensors and start (common scenarios for comparing gain sets).
        Afterwards every episode has ended (the next step starts new ones; call ``reset()``
        for fresh observations)."""
        self._check_open()
        episodes = _count("episodes", episodes)
        scenarios = None if scenarios is None else _count("scenarios", scenarios)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ConfigError(f"evaluate: seed must be an integer >= 0, got {seed!r}")
        g = self._native_gains(controller, gains, states)
        t0 = time.perf_counter()
        d = self._batch.evaluate(
            controller,
            g,
            int(episodes),
            int(seed),
            None if speed is None else float(speed),
            None if scenarios is None else int(scenarios),
        )
        wall = time.perf_counter() - t0
        self._after_evaluate()
        names = np.array(self._batch.end_reason_names, dtype=object)
        metric_names = self._batch.metric_names
        return Evaluation(
            returns=d["returns"],
            lengths=d["lengths"],
            end_reasons=names[d["end_reasons"]],
            metrics={name: d["metrics"][:, :, j].copy() for j, name in enumerate(metric_names)},
            env_steps=int(d["env_steps"]),
            wall_time=wall,
            controller=controller,
            gains=None if g is None else g.reshape(self._batch.num_envs, -1),
        )

    def _after_evaluate(self) -> None:
        """What a front end must forget once evaluate has ended every episode (overridden)."""
