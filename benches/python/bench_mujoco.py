"""Gyrowheel-v0 against MuJoCo: the same robot in MJCF, its agreement with the theory, and speed.

    bash benches/python/setup_peers.sh            # .venv-peers: mujoco, scipy and wheelgym
    .venv-peers/bin/python benches/python/bench_mujoco.py [--sizes 1,16,256,4096] [--threads 2]
        [--seconds 1.0] [--rounds 3] [--out out/bench_mujoco]

The robot is the digest's gyrowheel of §4.2 as its §3.G reference numbers take it: the lateral
model (5.5) with ``m1 = 10`` kg at the wheel centre (the drive's pinion massless,
``robot.pinion_mass = robot.pinion_inertia = 0``), at rest (ω = 0). In MJCF (:func:`mjcf`):

* the wheel, a free body: mass ``m1``, inertia ``A1, C1, A1``, its tyre a thin ellipsoid
  (semi-axes ``r, 1 mm, r``: one contact point, as the model's thin wheel) in frictional contact
  (μ = 2, ``condim=3``: no torsional or rolling friction) with a plane;
* the platform, on a hinge about the axle (α): mass ``m2`` at ``a`` below the centre, inertia
  ``A2, C2, B2``; the drive motor on that hinge, ``Q_α = −i1 (c_u U + c_v i1 α̇)`` (an actuator
  of gear ``−i1 c_u`` and the hinge's damping ``c_v i1²``);
* the housing, on a hinge about the platform's backward axis −P.x (β): inertia ``A3, C3, A3``,
  the precession motor on it (``Q_β = u``);
* the rotor, on a free hinge about the housing's spin axis: inertia ``A4, C4, A4``, started at
  Ω = 628.3 rad/s (the model's gyrostat: its absolute spin stays Ω, ``H = C4 Ω``).

Measured, each against the theory (the corrected (5.5) of the digest, built here from its
formulas) and against wheelgym:

1. **Linearization** at the upright equilibrium: the eigenvalues of the lateral modes (the
   digest's ``0, ±5.66671, ±143.20708i``) from ``mujoco.mjd_transitionFD`` (its one-step map,
   ``log(μ)/dt``; RK4 has no derivatives in MuJoCo, so the implicit integrator at the stepping
   timestep and at 10 µs), from wheelgym's ``linearize("upright")`` and from (5.5).
2. **The tilt response** under the digest's β-feedback ``u = −(k4 β̇ + k5 β)``, ``k4 = 0.5``,
   ``k5 = 40``, applied every 10 ms (zero-order hold), for 5 s: from a small tilt (1 mrad,
   where (5.5) holds: against the theory's discrete-time closed loop) and from a moderate one
   (about 23 mrad, where the lean grows to 0.13 rad: against wheelgym's reference integrator,
   RK4 at 0.1 ms), for wheelgym (RK4 at 2 ms) and MuJoCo at every integrator and timestep of
   ``--timesteps``, with its default contact (``solref 0.02``, soft friction) and with a stiff
   one (``solref 0.002``, ``noslip_iterations = 10``). The error is the largest deviation of the
   tilt over the 5 s, relative to the reference's largest tilt.
3. **Throughput**, env-steps/s at N = ``--sizes``: wheelgym's ``step()`` on ``--threads``
   threads and MuJoCo's threaded ``mujoco.rollout`` (``--threads`` MjData, a persistent pool)
   over one control period (10 ms: ``10 ms / dt`` physics steps) per env-step, at the
   integrator and timestep MuJoCo needs to agree with the theory (``--mujoco-setting``, default
   RK4 at 1 ms with the stiff contact, the coarsest at its best agreement in step 2), and beside
   it at a fast setting of poorer agreement (``--mujoco-fast-setting``, default the implicit
   integrator at 2 ms with the default contact). Both run
   the β-feedback above plus uniform noise (±2 N m of torque, ±5 V on the drive), computed
   between steps outside the timing from each engine's own state, so that the robots stay up
   and do the same work; only ``step`` / ``rollout`` is timed; rounds alternate the engines.

Writes ``bench_mujoco.json`` (every figure, the versions and the machine), ``bench_mujoco.md``
(the tables) and ``bench_mujoco.png`` (the responses and the throughput).
"""

from __future__ import annotations

import argparse
import json
import platform
import time
from pathlib import Path
from typing import Any

import numpy as np

import wheelgym

K4, K5 = 0.5, 40.0  # the digest's beta-loop (§4.2): stable at rest and at 1 m/s
PERIOD = 0.01  # s, wheelgym's control period
DURATION = 5.0  # s of the tilt response
#: The digest's robot (§3.G): the pinion's mass at the wheel centre (m1 = 10 kg), massless pinion.
OVERRIDES = {"robot.centre_mass": 10.0, "robot.pinion_mass": 0.0, "robot.pinion_inertia": 0.0}
#: §3.G's open-loop eigenvalues at rest (printed to 5 decimals).
DIGEST_EIGENVALUES = (5.66671, 143.20708)
HOUSING_MASS = 1e-3  # kg each for the housing and the rotor bodies (MuJoCo needs a mass), off m1
CONTACTS = {"default": ("0.02 1", 0), "stiff": ("0.002 1", 10)}


def cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown CPU"


def robot_params() -> dict[str, float]:
    """The robot's parameters as wheelgym draws them (``venv.params()`` of env 0)."""
    venv = wheelgym.make_vec("Gyrowheel-v0", 1, overrides=OVERRIDES)
    p = {k: float(v[0]) for k, v in venv.params().items()}
    venv.close()
    return p


# ----------------------------------------------------------------------------------- theory
def lateral_matrices(p: dict[str, float], omega: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """The corrected (5.5) of the digest (§1.8): ``ż = A z + U u``, ``z = (ψ̇, θ, θ̇, β̇, β)``,
    with the coefficients of (5.3) from the bodies (at wheel spin ``omega``)."""
    r, a, g = p["wheel_radius"], p["platform_offset"], p["gravity"]
    m1, m2 = p["centre_mass"], p["platform_mass"]
    A1, C1 = p["wheel_inertia_diameter"], p["wheel_inertia_axle"]
    A2, B2 = p["platform_inertia_roll"], p["platform_inertia_yaw"]
    A3, A4 = p["housing_inertia_transverse"], p["rotor_inertia_transverse"]
    H = p["rotor_inertia_spin"] * p["rotor_speed"]
    a11, a22, a3 = A1 + B2 + A3 + A4, A1 + A2 + m1 * r * r + m2 * (r - a) ** 2, A3 + A4
    g12, g21 = C1 * omega, (C1 + m1 * r * r + m2 * r * (r - a)) * omega
    c2 = m1 * g * r + m2 * g * (r - a)
    A = np.array([
        [0, 0, (H + g12) / a11, H / a11, 0],
        [0, 0, 1, 0, 0],
        [-g21 / a22, c2 / a22, 0, 0, 0],
        [g21 / a22 - H / a3, -c2 / a22, 0, 0, 0],
        [0, 0, 0, 1, 0],
    ])
    U = np.array([0, 0, -1 / a22, 1 / a22 + 1 / a3, 0])
    return A, U


def theory_response(p: dict[str, float], tilt0: float) -> np.ndarray:
    """The tilt of (5.5)'s closed loop, the β-feedback held over each period (exact ZOH)."""
    from scipy.linalg import expm

    A, U = lateral_matrices(p)
    M = np.zeros((6, 6))
    M[:5, :5], M[:5, 5] = A, U
    E = expm(M * PERIOD)
    phi, gam = E[:5, :5], E[:5, 5]
    x = np.array([0.0, tilt0, 0.0, 0.0, 0.0])
    out = [tilt0]
    for _ in range(int(round(DURATION / PERIOD))):
        u = np.clip(-(K4 * x[3] + K5 * x[4]), -p["max_torque"], p["max_torque"])
        x = phi @ x + gam * u
        out.append(x[1])
    return np.array(out)


def lateral_eigenvalues(ev: np.ndarray) -> dict[str, complex]:
    """The eigenvalues of ``ev`` nearest the lateral modes: the tilt's +λ and −λ, the nutation."""
    lam, nut = DIGEST_EIGENVALUES
    pick = lambda t: complex(ev[np.argmin(np.abs(ev - t))])  # noqa: E731
    return {"fall": pick(lam), "rise": pick(-lam), "nutation": pick(1j * nut)}


# ----------------------------------------------------------------------------------- wheelgym
def start_with_tilt(at_least: float, spread: float) -> tuple[int, float]:
    """A seed whose start (tilt uniform in ±spread, at rest) has |tilt| > at_least, and the tilt."""
    ov = {**OVERRIDES, "start.tilt": spread, "start.tilt_rate": 0.0}
    venv = wheelgym.make_vec("Gyrowheel-v0", 1, overrides=ov)
    try:
        for seed in range(1000):
            venv.reset(seed=seed)
            t = float(venv.state()["tilt"][0])
            if abs(t) > at_least:
                return seed, t
    finally:
        venv.close()
    raise RuntimeError("no seed found")


def wheelgym_response(seed: int, spread: float, integrator: str = "rk4") -> np.ndarray:
    """wheelgym's tilt under the β-feedback from the start of ``seed``."""
    ov = {**OVERRIDES, "start.tilt": spread, "start.tilt_rate": 0.0, "task.integrator": integrator,
          "task.time_limit": DURATION + 1.0}
    venv = wheelgym.make_vec("Gyrowheel-v0", 1, overrides=ov)
    try:
        venv.reset(seed=seed)
        s = venv.state()
        out = [float(s["tilt"][0])]
        max_torque = float(venv.params()["max_torque"][0])
        for _ in range(int(round(DURATION / PERIOD))):
            u = -(K4 * s["precession_rate"][0] + K5 * s["precession_angle"][0])
            venv.step(np.array([[np.clip(u / max_torque, -1.0, 1.0), 0.0]], dtype=np.float32))
            s = venv.state()
            out.append(float(s["tilt"][0]))
        return np.array(out)
    finally:
        venv.close()


# ----------------------------------------------------------------------------------- MuJoCo
def mjcf(p: dict[str, float], dt: float, integrator: str, contact: str, thickness: float = 1e-3) -> str:
    """The gyrowheel in MJCF (see the module's doc)."""
    solref, noslip = CONTACTS[contact]
    r, i1 = p["wheel_radius"], p["gear_radius"] / p["pinion_radius"]
    mh = HOUSING_MASS
    friction = f'friction="2 0 0" condim="3" solref="{solref}"'
    return f"""<mujoco model="gyrowheel">
  <option timestep="{dt!r}" integrator="{integrator}" gravity="0 0 -{p['gravity']!r}" noslip_iterations="{noslip}"/>
  <worldbody>
    <geom name="floor" type="plane" size="0 0 1" {friction}/>
    <body name="wheel" pos="0 0 {r!r}">
      <freejoint name="wheel"/>
      <inertial pos="0 0 0" mass="{p['centre_mass'] - 2 * mh!r}"
                diaginertia="{p['wheel_inertia_diameter']!r} {p['wheel_inertia_axle']!r} {p['wheel_inertia_diameter']!r}"/>
      <geom name="tyre" type="ellipsoid" size="{r!r} {thickness!r} {r!r}" mass="0" {friction}/>
      <body name="platform">
        <joint name="alpha" type="hinge" axis="0 1 0" damping="{p['drive_damping'] * i1 * i1!r}"/>
        <inertial pos="0 0 {-p['platform_offset']!r}" mass="{p['platform_mass']!r}"
                  diaginertia="{p['platform_inertia_roll']!r} {p['platform_inertia_pitch']!r} {p['platform_inertia_yaw']!r}"/>
        <body name="housing">
          <joint name="beta" type="hinge" axis="-1 0 0" damping="{p['precession_friction']!r}"/>
          <inertial pos="0 0 0" mass="{mh!r}"
                    diaginertia="{p['housing_inertia_transverse']!r} {p['housing_inertia_spin']!r} {p['housing_inertia_transverse']!r}"/>
          <body name="rotor">
            <joint name="rotor" type="hinge" axis="0 1 0"/>
            <inertial pos="0 0 0" mass="{mh!r}"
                      diaginertia="{p['rotor_inertia_transverse']!r} {p['rotor_inertia_spin']!r} {p['rotor_inertia_transverse']!r}"/>
          </body>
        </body>
      </body>
    </body>
  </worldbody>
  <actuator>
    <motor name="drive" joint="alpha" gear="{-i1 * p['drive_torque_constant']!r}" ctrllimited="true"
           ctrlrange="-{p['battery_voltage']!r} {p['battery_voltage']!r}"/>
    <motor name="precession" joint="beta" gear="1" ctrllimited="true" ctrlrange="-{p['max_torque']!r} {p['max_torque']!r}"/>
  </actuator>
</mujoco>"""


class Mujoco:
    """The MJCF model with its upright start: the contact's static penetration found by
    bisection (the vertical acceleration zero), the rotor spinning at Ω."""

    BETA_Q, BETA_V, ROTOR_V = 8, 7, 8  # qpos / qvel addresses of the hinges (free joint first)

    def __init__(self, p: dict[str, float], dt: float, integrator: str, contact: str) -> None:
        import mujoco

        self.mujoco, self.p, self.dt = mujoco, p, dt
        self.model = mujoco.MjModel.from_xml_string(mjcf(p, dt, integrator, contact))
        self.data = mujoco.MjData(self.model)
        d, r = self.data, p["wheel_radius"]
        lo, hi = r - 0.02, r
        for _ in range(60):
            z = 0.5 * (lo + hi)
            mujoco.mj_resetData(self.model, d)
            d.qpos[2], d.qvel[self.ROTOR_V] = z, p["rotor_speed"]
            mujoco.mj_forward(self.model, d)
            lo, hi = (z, hi) if d.qacc[2] > 0 else (lo, z)
        self.penetration = r - z

    def upright(self, tilt: float = 0.0) -> None:
        """Sets the state: leaning by ``tilt`` about the direction of travel, at rest, β = 0."""
        m, d, r = self.model, self.data, self.p["wheel_radius"]
        self.mujoco.mj_resetData(m, d)
        d.qpos[0:3] = [0.0, r * np.sin(tilt), r * np.cos(tilt) - self.penetration]
        d.qpos[3:7] = [np.cos(-tilt / 2), np.sin(-tilt / 2), 0.0, 0.0]  # about x by −tilt
        d.qvel[self.ROTOR_V] = self.p["rotor_speed"]
        self.mujoco.mj_forward(m, d)

    def tilt(self) -> float:
        # The axle (the wheel's y axis) dips by the tilt: sin(tilt) = −axle_z.
        return float(np.arcsin(-self.data.xmat[1].reshape(3, 3)[2, 1]))

    def response(self, tilt0: float) -> tuple[np.ndarray, float]:
        """The tilt under the β-feedback, and the wall time of the stepping."""
        m, d = self.model, self.data
        self.upright(tilt0)
        nsub = int(round(PERIOD / self.dt))
        out = [self.tilt()]
        t = time.perf_counter()
        for _ in range(int(round(DURATION / PERIOD))):
            u = -(K4 * d.qvel[self.BETA_V] + K5 * d.qpos[self.BETA_Q])
            d.ctrl[:] = [0.0, u]
            for _ in range(nsub):
                self.mujoco.mj_step(m, d)
            out.append(self.tilt())
        return np.array(out), time.perf_counter() - t

    def eigenvalues(self) -> np.ndarray:
        """Continuous-time eigenvalues of the one-step map at the upright state (``log(μ)/dt``)."""
        self.upright(0.0)
        n = 2 * self.model.nv + self.model.na
        A = np.zeros((n, n))
        self.mujoco.mjd_transitionFD(self.model, self.data, 1e-6, True, A, None, None, None)
        return np.log(np.linalg.eigvals(A).astype(complex)) / self.dt


# ----------------------------------------------------------------------------------- the studies
def linearization(p: dict[str, float], stepping_dt: float) -> dict[str, Any]:
    A, _ = lateral_matrices(p)
    venv = wheelgym.make_vec("Gyrowheel-v0", 1, overrides=OVERRIDES)
    ours = np.asarray(venv.linearize("upright", speed=0.0)[0].eigenvalues())
    venv.close()
    rows = {"digest §3.G (printed)": {"fall": complex(DIGEST_EIGENVALUES[0]), "rise": complex(-DIGEST_EIGENVALUES[0]),
                                       "nutation": complex(0, DIGEST_EIGENVALUES[1])},
            "(5.5) corrected, from the bodies": lateral_eigenvalues(np.linalg.eigvals(A)),
            "wheelgym linearize()": lateral_eigenvalues(ours)}
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return {"rows": rows, "mujoco": "not installed"}
    for contact in CONTACTS:
        for dt in sorted({stepping_dt, 1e-5}, reverse=True):
            mj = Mujoco(p, dt, "implicit", contact)
            rows[f"MuJoCo implicit, dt {dt:g} s, {contact} contact"] = lateral_eigenvalues(mj.eigenvalues())
    return {"rows": rows}


def responses(p: dict[str, float], timesteps: list[float]) -> dict[str, Any]:
    small_seed, small0 = start_with_tilt(0.0007, 0.001)
    big_seed, big0 = start_with_tilt(0.02, 0.03)
    theory = theory_response(p, small0)
    reference = wheelgym_response(big_seed, 0.03, "reference")

    def err(x: np.ndarray, ref: np.ndarray) -> float:
        return float(np.max(np.abs(x - ref)) / np.max(np.abs(ref)))

    t = time.perf_counter()
    ours_small = wheelgym_response(small_seed, 0.001)
    ours_big = wheelgym_response(big_seed, 0.03)
    wall = time.perf_counter() - t
    rows = [{"engine": "wheelgym", "integrator": "RK4", "dt": 0.002, "contact": "rolling constraint",
             "vs_theory": err(ours_small, theory), "vs_reference": err(ours_big, reference), "wall_s": wall / 2}]
    curves = {"theory": theory.tolist(), "reference": reference.tolist(), "wheelgym": ours_big.tolist()}
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return {"tilt0": [small0, big0], "rows": rows, "curves": curves, "mujoco": "not installed"}
    for integrator in ("RK4", "implicit", "Euler"):
        for contact in CONTACTS:
            for dt in timesteps:
                mj = Mujoco(p, dt, integrator, contact)
                xs, w1 = mj.response(small0)
                xb, w2 = mj.response(big0)
                ok = bool(np.all(np.isfinite(xs)) and np.all(np.isfinite(xb)))
                rows.append({"engine": "MuJoCo", "integrator": integrator, "dt": dt, "contact": contact,
                             "vs_theory": err(xs, theory) if ok else float("inf"),
                             "vs_reference": err(xb, reference) if ok else float("inf"), "wall_s": (w1 + w2) / 2})
                curves[f"MuJoCo {integrator} {dt:g} {contact}"] = xb.tolist()
    return {"tilt0": [small0, big0], "rows": rows, "curves": curves}


# ----------------------------------------------------------------------------------- throughput
def feedback(beta: np.ndarray, beta_rate: np.ndarray, rng: np.random.Generator, max_torque: float) -> tuple[np.ndarray, np.ndarray]:
    """The β-feedback with noise, for every env: (torque N m, drive voltage V)."""
    n = beta.shape[0]
    u = -(K4 * beta_rate + K5 * beta) + rng.uniform(-2.0, 2.0, n)
    return np.clip(u, -max_torque, max_torque), rng.uniform(-5.0, 5.0, n)


def time_wheelgym(n: int, threads: int, seconds: float, p: dict[str, float]) -> float:
    venv = wheelgym.make_vec("Gyrowheel-v0", n, overrides=OVERRIDES, num_threads=threads)
    rng = np.random.default_rng(0)
    venv.reset(seed=0)
    steps, spent = 0, 0.0
    try:
        while spent < seconds:
            s = venv.state()
            u, v = feedback(s["precession_angle"], s["precession_rate"], rng, p["max_torque"])
            a = np.stack([u / p["max_torque"], v / p["battery_voltage"]], axis=1).astype(np.float32)
            t = time.perf_counter()
            venv.step(a)
            spent += time.perf_counter() - t
            steps += 1
    finally:
        venv.close()
    return steps * n / spent


class MujocoBatch:
    """N copies of the MJCF model stepped by ``mujoco.rollout`` over one control period per call."""

    def __init__(self, p: dict[str, float], dt: float, integrator: str, contact: str, n: int, threads: int) -> None:
        import mujoco
        from mujoco import rollout

        self.rollout = rollout
        self.mj = Mujoco(p, dt, integrator, contact)
        self.mj.upright(0.0)
        m = self.mj.model
        self.spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        size = mujoco.mj_stateSize(m, self.spec)
        x0 = np.zeros(size)
        mujoco.mj_getState(m, self.mj.data, x0, self.spec)
        self.state0 = np.tile(x0, (n, 1))
        self.nsub = int(round(PERIOD / dt))
        self.datas = [mujoco.MjData(m) for _ in range(threads)]
        self.out = np.zeros((n, self.nsub, size))
        self.control = np.zeros((n, self.nsub, m.nu))
        # Where β and β̇ sit in the full-physics state: [time, qpos, qvel, act, ...].
        self.beta_q, self.beta_v = 1 + Mujoco.BETA_Q, 1 + m.nq + Mujoco.BETA_V
        self.x = self.state0.copy()
        self.n = n

    def step(self, torque: np.ndarray, voltage: np.ndarray) -> None:
        self.control[:, :, 0] = voltage[:, None]
        self.control[:, :, 1] = torque[:, None]
        self.rollout.rollout(self.mj.model, self.datas, self.x, self.control, nstep=self.nsub, state=self.out,
                             persistent_pool=True)
        self.x[:] = self.out[:, -1, :]

    def close(self) -> None:
        self.rollout.shutdown_persistent_pool()


def time_mujoco(n: int, threads: int, seconds: float, p: dict[str, float], setting: tuple[str, float, str]) -> tuple[float, int]:
    integrator, dt, contact = setting
    b = MujocoBatch(p, dt, integrator, contact, n, threads)
    rng = np.random.default_rng(0)
    steps, spent, fallen = 0, 0.0, 0
    try:
        while spent < seconds:
            u, v = feedback(b.x[:, b.beta_q], b.x[:, b.beta_v], rng, p["max_torque"])
            t = time.perf_counter()
            b.step(u, v)
            spent += time.perf_counter() - t
            steps += 1
        # Fallen: the wheel centre below 0.8 r (its lean past about 37 degrees).
        fallen = int(np.sum(b.x[:, 1 + 2] < 0.8 * p["wheel_radius"]))
    finally:
        b.close()
    return steps * n / spent, fallen


def throughput(p: dict[str, float], sizes: list[int], threads: int, seconds: float, rounds: int,
               settings: list[tuple[str, float, str]]) -> list[dict[str, Any]]:
    """wheelgym and MuJoCo at each of ``settings`` (the first is the one compared), alternated."""
    try:
        import mujoco  # noqa: F401
        have_mujoco = True
    except ImportError:
        have_mujoco = False
    rows = []
    for n in sizes:
        ours = []
        theirs: list[list[float]] = [[] for _ in settings]
        fallen = [0 for _ in settings]
        for _ in range(rounds):
            ours.append(time_wheelgym(n, threads, seconds, p))
            if have_mujoco:
                for i, setting in enumerate(settings):
                    rate, fallen[i] = time_mujoco(n, threads, seconds, p, setting)
                    theirs[i].append(rate)
        row: dict[str, Any] = {"N": n, "wheelgym": max(ours)}
        row["mujoco"] = [max(t) if t else None for t in theirs]
        row["mujoco_fallen"] = fallen
        row["ratio"] = [row["wheelgym"] / m if m else None for m in row["mujoco"]]
        rows.append(row)
        line = f"  N={n:5d}: wheelgym {row['wheelgym']:>12,.0f} env-steps/s"
        if have_mujoco:
            for setting, m, q in zip(settings, row["mujoco"], row["ratio"]):
                line += f"   MuJoCo {setting[0]} {setting[1] * 1e3:g} ms {setting[2]}: {m:>9,.0f} ({q:.0f}x)"
        else:
            line += "   MuJoCo not installed"
        print(line, flush=True)
    return rows


# ----------------------------------------------------------------------------------- report
def fmt(z: complex) -> str:
    if abs(z.imag) < 1e-9:
        return f"{z.real:+.5f}"
    return f"{z.real:+.5f} {'+' if z.imag >= 0 else '-'} {abs(z.imag):.5f}i"


def markdown(report: dict[str, Any]) -> str:
    m = report["machine"]
    lines = [f"Machine: {m['cpu']}, {m['cores']} cores, wheelgym SIMD level `{m['simd']}`; "
             f"wheelgym {report['versions']['wheelgym']}, MuJoCo {report['versions']['mujoco']}.", "",
             "| lateral eigenvalues at rest | tilt, falling | tilt, rising | nutation |", "|---|---|---|---|"]
    for name, ev in report["linearization"]["rows"].items():
        lines.append(f"| {name} | {fmt(ev['fall'])} | {fmt(ev['rise'])} | {fmt(ev['nutation'])} |")
    t0 = report["responses"]["tilt0"]
    lines += ["", f"Tilt response under u = -({K4} beta' + {K5} beta), 5 s: largest error relative to the largest tilt; "
              f"from {t0[0] * 1e3:.3f} mrad against (5.5)'s closed loop, from {t0[1] * 1e3:.2f} mrad against "
              "wheelgym's reference integration (RK4 at 0.1 ms).", "",
              "| engine | integrator | dt | contact | vs (5.5), small tilt | vs reference, moderate tilt | wall s per 5 s |",
              "|---|---|---|---|---|---|---|"]
    for r in report["responses"]["rows"]:
        lines.append(f"| {r['engine']} | {r['integrator']} | {r['dt'] * 1e3:g} ms | {r['contact']} | "
                     f"{r['vs_theory']:.2e} | {r['vs_reference']:.2e} | {r['wall_s']:.3f} |")
    settings = report["mujoco_settings"]
    names = [f"MuJoCo {s[0]} {s[1] * 1e3:g} ms, {s[2]} contact" for s in settings]
    lines += ["", f"Env-steps/s (10 ms each), {report['threads']} threads, `mujoco.rollout` for MuJoCo; "
              "the ratio is wheelgym's over MuJoCo's:", "",
              "| N | wheelgym | " + " | ".join(f"{n} | ratio" for n in names) + " |",
              "|---|---|" + "---|---|" * len(names)]
    for r in report["throughput"]:
        cells = [f"{m:,.0f} | {q:.0f}x" if m else "- | -" for m, q in zip(r["mujoco"], r["ratio"])]
        lines.append(f"| {r['N']} | {r['wheelgym']:,.0f} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def plot(report: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(13, 4.8))
    t = np.arange(int(round(DURATION / PERIOD)) + 1) * PERIOD
    curves = report["responses"]["curves"]
    ax1.plot(t, curves["reference"], "k-", lw=3, alpha=0.4, label="wheelgym reference (RK4 0.1 ms)")
    ax1.plot(t, curves["wheelgym"], "C0-", label="wheelgym (RK4 2 ms)")
    for name in curves:
        if name.startswith("MuJoCo") and (" 0.001 " in name or " 0.002 " in name) and "Euler" not in name:
            ax1.plot(t, curves[name], "--", lw=1, label=name)
    ax1.set_xlabel("t [s]")
    ax1.set_ylabel("tilt [rad]")
    ax1.set_title("Tilt under the beta-feedback (k4 = 0.5, k5 = 40)")
    ax1.legend(fontsize=7)
    rows = report["throughput"]
    ns = [r["N"] for r in rows]
    ax2.loglog(ns, [r["wheelgym"] for r in rows], "o-", label="wheelgym")
    for i, st in enumerate(report["mujoco_settings"]):
        if all(r["mujoco"][i] for r in rows):
            ax2.loglog(ns, [r["mujoco"][i] for r in rows], "s-", label=f"MuJoCo {st[0]} {st[1] * 1e3:g} ms {st[2]}")
    ax2.set_xlabel("N (envs)")
    ax2.set_ylabel("env-steps/s")
    ax2.set_title(f"Gyrowheel, {report['threads']} threads, {report['machine']['cpu']}")
    ax2.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="1,16,256,4096")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--seconds", type=float, default=1.0, help="stepping time per measurement")
    ap.add_argument("--rounds", type=int, default=3, help="alternations; each figure is the best")
    ap.add_argument("--timesteps", default="0.002,0.001,0.0005,0.0002,0.0001", help="MuJoCo timesteps tried (s)")
    ap.add_argument("--mujoco-setting", default="RK4,0.001,stiff",
                    help="integrator,dt,contact of MuJoCo in the throughput comparison")
    ap.add_argument("--mujoco-fast-setting", default="implicit,0.002,default",
                    help="a second, faster MuJoCo setting timed beside it ('' for none)")
    ap.add_argument("--out", type=Path, default=Path("out/bench_mujoco"))
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)
    settings = []
    for text in (args.mujoco_setting, args.mujoco_fast_setting):
        if not text:
            continue
        integrator, dt, contact = text.split(",")
        if contact not in CONTACTS:
            ap.error(f"a MuJoCo setting's contact must be one of {', '.join(CONTACTS)}, got {contact!r}")
        settings.append((integrator, float(dt), contact))
    setting = settings[0]
    try:
        import mujoco

        mj_version = mujoco.__version__
    except ImportError:
        mj_version = None
        print("mujoco is not installed (bash benches/python/setup_peers.sh): measuring wheelgym alone")
    p = robot_params()
    report: dict[str, Any] = {
        "machine": {"cpu": cpu_model(), "cores": __import__("os").cpu_count(), "simd": wheelgym.simd_level()},
        "versions": {"wheelgym": wheelgym.__version__, "mujoco": mj_version},
        "threads": args.threads, "mujoco_settings": settings, "overrides": OVERRIDES,
    }
    print(f"{report['machine']['cpu']}, SIMD level {report['machine']['simd']}; MuJoCo {mj_version}")
    report["linearization"] = linearization(p, setting[1])
    for name, ev in report["linearization"]["rows"].items():
        print(f"  {name:45s} {fmt(ev['fall']):>10} {fmt(ev['rise']):>10} {fmt(ev['nutation']):>22}")
    report["responses"] = responses(p, [float(x) for x in args.timesteps.split(",")])
    for r in report["responses"]["rows"]:
        print(f"  {r['engine']:8s} {r['integrator']:8s} {r['dt'] * 1e3:6.2f} ms {r['contact']:18s} "
              f"vs (5.5) {r['vs_theory']:.2e}  vs reference {r['vs_reference']:.2e}  {r['wall_s']:.3f} s")
    report["throughput"] = throughput(p, [int(x) for x in args.sizes.split(",")], args.threads, args.seconds,
                                      args.rounds, settings)
    args.out.mkdir(parents=True, exist_ok=True)
    enc = lambda o: [o.real, o.imag] if isinstance(o, complex) else str(o)  # noqa: E731
    (args.out / "bench_mujoco.json").write_text(json.dumps(report, indent=1, default=enc))
    (args.out / "bench_mujoco.md").write_text(markdown(report))
    if not args.no_plot:
        plot(report, args.out / "bench_mujoco.png")
    print(f"wrote {args.out}/bench_mujoco.{{json,md{'' if args.no_plot else ',png'}}}")
    return report


if __name__ == "__main__":
    main()
