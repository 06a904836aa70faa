"""LineFollow-v0 vectorized with numpy: what a user would write in the manner of gymnasium's
``CartPoleVectorEnv``, N envs stepped together as arrays.

``NumpyLineFollowVectorEnv(num_envs)`` is a ``gymnasium.vector.VectorEnv`` re-implementing
wheelgym's default LineFollow-v0 (``configs/line_follow.toml``) for a throughput comparison with
the batched Rust core. Every per-env quantity is a length-N float64 array; the pieces of the oval
are selected per env with ``np.where``. Autoreset is ``NEXT_STEP`` like ``CartPoleVectorEnv``
(and wheelgym's default): the step after an env's episode ends resets it, returning its first
observation with reward 0 and both flags false. ``test_faithful.py`` checks it against env-core.

It mirrors env-core file by file, with the operations in the same floating-point order:

* ``models/drive_params.rs``: ``DriveParams::proposed``, the reduced mass ``m``, yaw inertia
  ``J`` and force constant ``nc/r`` of (2.25).
* ``models/drive.rs``: the full model (2.19), (2.25)-(2.26) with the armature inductance, the
  voltages saturated at +-24 V.
* ``models/drive_stepper.rs``: the ETDRK4 exponential integrator (Cox & Matthews 2002), one
  substep per 10 ms period, in the sum/difference variables of (2.33): the linear 3x3 blocks
  ``(V, i_sigma, int V dt)`` and ``(Omega, i_delta, int Omega dt)`` through ``e^{hA}``,
  ``phi1..phi3`` (from the exponential of the augmented 12x12 matrix, by scaling and squaring
  with a Taylor series in numpy, once per process), the inertial couplings ``a m1 Omega^2/m``
  and ``-a m1 V Omega/J`` at the four stages, the position by RK4 on the stage values with
  the stage headings as small-angle rotations (``math.rs`` ``small_sin_cos``) of the cached
  ``(sin psi, cos psi)``; wheel angles from the blocks' integrals; the energy from the integrated
  armature equation ``R int i dt = U T - nc dphi - L di``.
* ``sensors/ruler.rs``: the optical ruler (section 2.4), ``h = 0.15 m``, half-length 0.08 m,
  128 cells: the signal Delta of (4.6), the crossing with the smallest ``|t|`` (minimal root of
  (4.7)) quantized to cell centres; 0 and "not detected" when the line misses the ruler.
* ``sensors/encoder.rs``: pi/1024 rad pulses, the measured wheel speeds (4.2), +-5 m/s range.
* ``courses/shapes.rs``, ``courses/piece.rs``, ``courses/course.rs``: the closed oval (3 m
  straights, 1 m radius semicircles), exact ruler crossings and the nearest point (arc length
  and signed lateral deviation). Per env only the two pieces that can matter are evaluated:
  the straight on the query point's side of ``y = R`` and the semicircle on its side of
  ``x = L/2``; the other two are farther by construction.
* ``tasks/line_follow/task.rs`` (+ the batch's time limit and autoreset): observation
  ``[ruler0_signal, ruler0_detected, wheel_speed_right, wheel_speed_left]`` float32, reward
  ``w_p ds - w_d d^2 T - w_e E``, termination on line loss, truncation after 3000 steps (30 s),
  start at arc length 0 on the line at rest.

Default config only: no randomization, no noise.
"""

from __future__ import annotations

import functools
import math
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

# --- configs/line_follow.toml, the default scenario -----------------------------------------
PLATFORM_MASS = 7.0  # m1 (kg)
PLATFORM_INERTIA = 0.1372  # J1 (kg m^2)
COM_OFFSET = -0.08  # a (m)
WHEEL_MASS = 0.4  # m_k (kg)
WHEEL_INERTIA_AXLE = 0.00084375  # J_ky (kg m^2)
WHEEL_INERTIA_VERTICAL = 0.000421875  # J_kz (kg m^2)
ROTOR_INERTIA = 1.2e-6  # J_ry (kg m^2)
HALF_TRACK = 0.17  # l (m)
WHEEL_RADIUS = 0.075  # r (m)
GEAR_RATIO = 19.0  # n
MOTOR_CONSTANT = 0.045  # c (N m/A)
RESISTANCE = 1.9  # R (ohm)
INDUCTANCE = 0.0006  # L (H)
BATTERY_VOLTAGE = 24.0  # V
VISCOUS_FRICTION = 0.0  # N m s/rad
RULER_DISTANCE = 0.15  # h (m)
RULER_HALF_LENGTH = 0.08  # m
RULER_CELLS = 128
PULSE_ANGLE = 0.0030679615757712823  # pi/1024 (rad)
ENCODER_MAX_SPEED = 5.0  # m/s
STRAIGHT_LENGTH = 3.0  # oval straights (m)
RADIUS = 1.0  # oval turns (m)
CONTROL_PERIOD = 0.01  # s
TIME_LIMIT = 30.0  # s
SUBSTEPS = 1
MAX_EPISODE_STEPS = max(1, math.ceil(TIME_LIMIT / CONTROL_PERIOD - 1e-9))  # 3000
W_PROGRESS, W_DEVIATION, W_ENERGY = 1.0, 50.0, 0.001

# --- models/drive_params.rs ------------------------------------------------------------------
AXLE_INERTIA = WHEEL_INERTIA_AXLE + GEAR_RATIO * GEAR_RATIO * ROTOR_INERTIA
MASS = PLATFORM_MASS + 2.0 * WHEEL_MASS + 2.0 * AXLE_INERTIA / (WHEEL_RADIUS * WHEEL_RADIUS)
INERTIA = (
    PLATFORM_INERTIA
    + 2.0 * WHEEL_INERTIA_VERTICAL
    + (MASS - PLATFORM_MASS) * HALF_TRACK * HALF_TRACK
    + PLATFORM_MASS * COM_OFFSET * COM_OFFSET
)
FORCE_CONSTANT = GEAR_RATIO * MOTOR_CONSTANT / WHEEL_RADIUS  # nc/r
CORIOLIS_SPEED = PLATFORM_MASS * COM_OFFSET / MASS  # a m1 / m
CORIOLIS_YAW = -PLATFORM_MASS * COM_OFFSET / INERTIA  # -a m1 / J


# --- models/drive_stepper.rs: matrix functions --------------------------------------------------
def _expm(a: np.ndarray) -> np.ndarray:
    """``e^A`` by scaling and squaring with a degree-20 Taylor polynomial (Horner form)."""
    norm = np.abs(a).sum(axis=1).max()
    squarings = 0
    while norm > 0.5:
        norm *= 0.5
        squarings += 1
    x = a * 0.5**squarings
    eye = np.eye(a.shape[0])
    result = eye
    for k in range(20, 0, -1):
        result = eye + (x @ result) / k
    for _ in range(squarings):
        result = result @ result
    return result


def _phi_functions(z: np.ndarray) -> list[np.ndarray]:
    """``[e^Z, phi1(Z), phi2(Z), phi3(Z)]``: the first block row of the exponential of
    ``[[Z, I, 0, 0], [0, 0, I, 0], [0, 0, 0, I], [0, 0, 0, 0]]``."""
    aug = np.zeros((12, 12))
    aug[:3, :3] = z
    aug[0:9, 3:12] += np.eye(9)
    ex = _expm(aug)
    return [ex[:3, 3 * k:3 * k + 3] for k in range(4)]


def _lin(terms, h):
    out = np.zeros((3, 3))
    for m, k in terms:
        out += h * k * m
    return out


def _block_coeffs(a: np.ndarray, h: float) -> dict[str, tuple[float, ...]]:
    """``BlockCoeffs::new``: the columns of the matrix functions the step reads."""
    e_half, phi1_half, _, _ = _phi_functions(_lin([(a, 1.0)], 0.5 * h))
    e_full, phi1, phi2, phi3 = _phi_functions(_lin([(a, 1.0)], h))
    p_half = _lin([(phi1_half, 1.0)], 0.5 * h)
    f1 = _lin([(phi1, 1.0), (phi2, -3.0), (phi3, 4.0)], h)
    f2 = _lin([(phi2, 2.0), (phi3, -4.0)], h)
    f3 = _lin([(phi2, -1.0), (phi3, 4.0)], h)
    phi1_full = _lin([(phi1, 1.0)], h)
    col = lambda m, j: tuple(float(v) for v in m[:, j])  # noqa: E731
    return {
        "e_half0": col(e_half, 0), "e_half1": col(e_half, 1),  # e^{hA/2}
        "p_half0": col(p_half, 0),  # (h/2) phi1(hA/2): the force on the mechanical row
        "p_half1": col(p_half, 1),  # ... and the voltage forcing of the current row
        "e_full0": col(e_full, 0), "e_full1": col(e_full, 1),  # e^{hA}
        "f1": col(f1, 0), "f2": col(f2, 0), "f3": col(f3, 0),
        "phi1_full1": col(phi1_full, 1),  # h phi1(hA), voltage forcing over the substep
    }


@functools.lru_cache(maxsize=None)
def stepper_coefficients(period: float = CONTROL_PERIOD, substeps: int = SUBSTEPS):
    """``DriveStepper::new`` for the full model: ``(sigma_block, delta_block, forcing, h)``."""
    h = period / substeps
    k, m, j, l = FORCE_CONSTANT, MASS, INERTIA, HALF_TRACK
    f = 2.0 * VISCOUS_FRICTION / (WHEEL_RADIUS * WHEEL_RADIUS)
    ll, rr = INDUCTANCE, RESISTANCE
    a_sigma = np.array([[-f / m, k / m, 0.0], [-2.0 * k / ll, -rr / ll, 0.0], [1.0, 0.0, 0.0]])
    a_delta = np.array([[-f * l * l / j, k * l / j, 0.0], [-2.0 * k * l / ll, -rr / ll, 0.0],
                        [1.0, 0.0, 0.0]])
    return _block_coeffs(a_sigma, h), _block_coeffs(a_delta, h), 1.0 / ll, h


_S = (1.0 / 6.0, 1.0 / 20.0, 1.0 / 42.0, 1.0 / 72.0)
_C = (0.5, 1.0 / 12.0, 1.0 / 30.0, 1.0 / 56.0, 1.0 / 90.0)


def small_sin_cos(d: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """math.rs ``small_sin_cos``: Taylor series, the library call beyond 0.1 rad."""
    d2 = d * d
    d4 = d2 * d2
    d8 = d4 * d4
    s = d * ((1.0 + -1.0 / 6.0 * d2) + d4 * (1.0 / 120.0 + -1.0 / 5040.0 * d2) + d8 * (1.0 / 362_880.0))
    c = (1.0 + -0.5 * d2) + d4 * (1.0 / 24.0 + -1.0 / 720.0 * d2) + d8 * (1.0 / 40_320.0 + -1.0 / 3_628_800.0 * d2)
    small = np.abs(d) <= 0.01
    if small.any():
        s = np.where(small, d * ((1.0 - d2 * (1.0 / 6.0)) + (d2 * d2) * (1.0 / 120.0)), s)
        c = np.where(small, (1.0 - d2 * 0.5) + (d2 * d2) * ((1.0 / 24.0) - d2 * (1.0 / 720.0)), c)
    big = np.abs(d) > 0.1
    if big.any():
        s = np.where(big, np.sin(d), s)
        c = np.where(big, np.cos(d), c)
    return s, c


# --- courses: the oval's pieces (shapes.rs Course::oval, piece.rs PieceGeom::new) -------------
END_SLACK = 1e-12
SECTOR_MARGIN = 1e-9
TAU = 2.0 * math.pi
HALF_PI = 0.5 * math.pi
_L, _R = STRAIGHT_LENGTH, RADIUS
# Straights 0 and 2: start, unit direction (end - start) * (1/length), length.
_LINE_START = {0: (0.0, 0.0), 2: (_L, 2.0 * _R)}
_LINE_DIR = {i: ((e[0] - s[0]) * (1.0 / math.hypot(e[0] - s[0], e[1] - s[1])),
                 (e[1] - s[1]) * (1.0 / math.hypot(e[0] - s[0], e[1] - s[1])))
             for i, (s, e) in {0: ((0.0, 0.0), (_L, 0.0)), 2: ((_L, 2.0 * _R), (0.0, 2.0 * _R))}.items()}
LINE_LENGTH = math.hypot(_L, 0.0)
# Semicircles 1 and 3 (left turns, sweep pi): centre, unit vectors to the first and last points.
_ARC_CENTER = {1: (_L, _R), 3: (0.0, _R)}
_ARC_START_ANGLE = {1: -HALF_PI, 3: HALF_PI}
ARC_LENGTH = _R * math.pi
ARC_SIGN = 1.0
ARC_SWEEP = math.pi
_ARC_U0 = {i: (math.cos(a), math.sin(a)) for i, a in _ARC_START_ANGLE.items()}
_ARC_U1 = {i: (math.cos(a + ARC_SIGN * ARC_LENGTH / _R), math.sin(a + ARC_SIGN * ARC_LENGTH / _R))
           for i, a in _ARC_START_ANGLE.items()}
STARTS = np.array([0.0, LINE_LENGTH, LINE_LENGTH + ARC_LENGTH, LINE_LENGTH + ARC_LENGTH + LINE_LENGTH,
                   LINE_LENGTH + ARC_LENGTH + LINE_LENGTH + ARC_LENGTH])
OVAL_LENGTH = float(STARTS[4])
PIECE_LENGTH = np.array([LINE_LENGTH, ARC_LENGTH, LINE_LENGTH, ARC_LENGTH])


def _tangents():
    """course.rs ``joint_tangent``: bisectors of the tangents at each joint (index 4 = 0)."""
    t0 = {0: _LINE_DIR[0], 2: _LINE_DIR[2]}
    t1 = dict(t0)
    for i in (1, 3):
        t0[i] = (-_ARC_U0[i][1] * ARC_SIGN, _ARC_U0[i][0] * ARC_SIGN)
        t1[i] = (-_ARC_U1[i][1] * ARC_SIGN, _ARC_U1[i][0] * ARC_SIGN)

    def bis(a, b):
        m = (a[0] + b[0], a[1] + b[1])
        if m[0] * m[0] + m[1] * m[1] <= 1e-12:
            return a
        n = math.hypot(*m)
        return (m[0] * (1.0 / n), m[1] * (1.0 / n))

    jt = [bis(t1[3], t0[0])] + [bis(t1[i - 1], t0[i]) for i in (1, 2, 3)]
    return np.array(jt + [jt[0]])


JOINT_TANGENT = _tangents()


def _pick(mask, table, i0, i1):
    """Per env, the ``(x, y)`` of ``table[i0]`` where ``mask`` else of ``table[i1]``."""
    return np.where(mask, table[i0][0], table[i1][0]), np.where(mask, table[i0][1], table[i1][1])


def _arc_sector(c, e, vv):
    """piece.rs ``arc_sector`` for a sweep <= pi: 1 inside, -1 outside, 0 unsure."""
    m2 = SECTOR_MARGIN * SECTOR_MARGIN * vv
    cc, ee = c * c > m2, e * e > m2
    inside = (c > 0.0) & cc & (e > 0.0) & ee
    outside = ((c < 0.0) & cc) | ((e < 0.0) & ee)
    return np.where(inside, 1, np.where(outside, -1, 0))


def _polar_angle(y, x):
    a = np.arctan2(y, x)
    return np.where(a < 0.0, a + TAU, a)


def ruler_crossing(cx, cy, dx, dy, half_len):
    """``Course::crossing`` on the oval, batched: ``(t, found)`` of the crossing with the
    smallest ``|t|`` of the segments ``{c + t d : |t| <= half_len}``; ties to the lower piece."""
    dd = dx * dx + dy * dy
    norm_dir = np.sqrt(dd)
    with np.errstate(divide="ignore", invalid="ignore"):
        # The straight on the centre's side of y = R (piece 0 below, 2 above).
        low = cy <= _R
        sx, sy = _pick(low, _LINE_START, 0, 2)
        ex, ey = _pick(low, _LINE_DIR, 0, 2)
        denom = ex * dy - ey * dx
        wx, wy = cx - sx, cy - sy
        s = (wx * dy - wy * dx) / denom
        t_line = (wx * ey - wy * ex) / denom
        slack = END_SLACK * (1.0 + LINE_LENGTH)
        ok_line = ((np.abs(denom) > 1e-12 * norm_dir) & (np.abs(t_line) <= half_len)
                   & (s >= -slack) & (s <= LINE_LENGTH + slack))
        i_line = np.where(low, 0, 2)
        # The semicircle on the centre's side of x = L/2 (piece 1 right, 3 left).
        right = cx >= 0.5 * _L
        ccx, ccy = _pick(right, _ARC_CENTER, 1, 3)
        u0x, u0y = _pick(right, _ARC_U0, 1, 3)
        u1x, u1y = _pick(right, _ARC_U1, 1, 3)
        mx, my = cx - ccx, cy - ccy
        b = dx * mx + dy * my
        k = (mx * mx + my * my) - _R * _R
        disc = b * b - dd * k
        q = -(b + np.copysign(np.sqrt(disc), b))
        arc_ok, t_arc = np.zeros_like(cx, dtype=bool), np.zeros_like(cx)
        for root, t in enumerate((q / dd, k / q)):
            if root == 0:
                t = np.where(q != 0.0, t, 0.0)  # b = 0 and disc = 0: the double root t = 0
            vx, vy = mx + dx * t, my + dy * t
            c = ARC_SIGN * (u0x * vy - u0y * vx)
            sector = _arc_sector(c, ARC_SIGN * (vx * u1y - vy * u1x), vx * vx + vy * vy)
            rel = _polar_angle(c, u0x * vx + u0y * vy)
            rel = np.where(rel >= TAU - END_SLACK, 0.0, rel)
            ok = ((disc >= 0.0) & (np.abs(t) <= half_len)
                  & ((sector == 1) | ((sector == 0) & (rel <= ARC_SWEEP + END_SLACK))))
            if root == 1:
                ok &= q != 0.0
            take = ok & (~arc_ok | (np.abs(t) < np.abs(t_arc)))
            t_arc = np.where(take, t, t_arc)
            arc_ok |= ok
        i_arc = np.where(right, 1, 3)
    at, lt = np.abs(t_arc), np.abs(t_line)
    use_arc = arc_ok & (~ok_line | (at < lt) | ((at == lt) & (i_arc < i_line)))
    found = ok_line | arc_ok
    return np.where(use_arc, t_arc, np.where(ok_line, t_line, 0.0)), found


def nearest(px, py):
    """``Course::nearest`` on the oval, batched: ``(s, lateral)`` of the nearest point (the
    global nearest, as the hinted query gives for robots near the line)."""
    # The straight on p's side of y = R.
    low = py <= _R
    sx, sy = _pick(low, _LINE_START, 0, 2)
    ex, ey = _pick(low, _LINE_DIR, 0, 2)
    s_l = np.clip((px - sx) * ex + (py - sy) * ey, 0.0, LINE_LENGTH)
    qx_l, qy_l = sx + ex * s_l, sy + ey * s_l
    d2_l = (px - qx_l) * (px - qx_l) + (py - qy_l) * (py - qy_l)
    i_l = np.where(low, 0, 2)
    # The semicircle on p's side of x = L/2.
    right = px >= 0.5 * _L
    ccx, ccy = _pick(right, _ARC_CENTER, 1, 3)
    u0x, u0y = _pick(right, _ARC_U0, 1, 3)
    u1x, u1y = _pick(right, _ARC_U1, 1, 3)
    vx, vy = px - ccx, py - ccy
    vv = vx * vx + vy * vy
    c = ARC_SIGN * (u0x * vy - u0y * vx)
    sector = _arc_sector(c, ARC_SIGN * (vx * u1y - vy * u1x), vv)
    rel = _polar_angle(c, u0x * vx + u0y * vy)
    r = np.sqrt(vv)
    on_arc = (sector == 1) | ((sector == 0) & (r > 0.0) & (rel <= ARC_SWEEP))
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / r
    ux, uy = vx * inv, vy * inv
    qx_in, qy_in = ccx + ux * _R, ccy + uy * _R
    # Outside the sector: the nearer end point (the start on ties).
    ax, ay = ccx + u0x * _R, ccy + u0y * _R
    bx, by = ccx + u1x * _R, ccy + u1y * _R
    da = (px - ax) * (px - ax) + (py - ay) * (py - ay)
    db = (px - bx) * (px - bx) + (py - by) * (py - by)
    end_b = db < da
    s_a = np.where(on_arc, np.minimum(_R * rel, ARC_LENGTH), np.where(end_b, ARC_LENGTH, 0.0))
    qx_a = np.where(on_arc, qx_in, np.where(end_b, bx, ax))
    qy_a = np.where(on_arc, qy_in, np.where(end_b, by, ay))
    tx_a = np.where(on_arc, -uy * ARC_SIGN, np.where(end_b, -u1y, -u0y) * ARC_SIGN)
    ty_a = np.where(on_arc, ux * ARC_SIGN, np.where(end_b, u1x, u0x) * ARC_SIGN)
    d2_a = np.where(on_arc, (px - qx_in) * (px - qx_in) + (py - qy_in) * (py - qy_in),
                    np.where(end_b, db, da))
    i_a = np.where(right, 1, 3)
    # The nearer of the two, ties to the lower piece index (nearest_global).
    arc = (d2_a < d2_l) | ((d2_a == d2_l) & (i_a < i_l))
    piece = np.where(arc, i_a, i_l)
    s = np.where(arc, s_a, s_l)
    qx, qy = np.where(arc, qx_a, qx_l), np.where(arc, qy_a, qy_l)
    tx, ty = np.where(arc, tx_a, ex), np.where(arc, ty_a, ey)
    d = np.sqrt(np.where(arc, d2_a, d2_l))
    # course.rs finish_nearest: the joint bisector at a piece's ends, the side by the cross product.
    at_start, at_end = s <= 0.0, s >= PIECE_LENGTH[piece]
    if at_start.any() or at_end.any():
        jt = JOINT_TANGENT[np.where(at_start, piece, piece + 1)]
        joint = at_start | at_end
        tx, ty = np.where(joint, jt[:, 0], tx), np.where(joint, jt[:, 1], ty)
    lateral = np.where(tx * (py - qy) - ty * (px - qx) < 0.0, -d, d)
    s = STARTS[piece] + s
    s = np.where(s >= OVAL_LENGTH, s - OVAL_LENGTH, s)
    return s, lateral


# --- sensors -----------------------------------------------------------------------------------
INV_PULSE_ANGLE = 1.0 / PULSE_ANGLE
SPEED_PER_PULSE = PULSE_ANGLE * WHEEL_RADIUS / CONTROL_PERIOD


def read_ruler(x, y, sn, cs):
    """ruler.rs ``RulerSpec::read``, batched: ``(signal, detected)``."""
    hl = RULER_HALF_LENGTH
    t, found = ruler_crossing(x + cs * RULER_DISTANCE, y + sn * RULER_DISTANCE, -sn, cs, hl)
    cells = float(RULER_CELLS)
    width = 2.0 * hl / cells
    cell = np.clip(np.floor((t + hl) * (1.0 / width)), 0.0, cells - 1.0)
    value = (cell + 0.5) * width - hl
    value = 1.0 * value + 0.0  # scale, bias
    return np.where(found, np.clip(value, -hl, hl), 0.0), found


OBS_HIGH = np.array([RULER_HALF_LENGTH, 1.0, ENCODER_MAX_SPEED, ENCODER_MAX_SPEED], dtype=np.float32)
OBS_LOW = np.array([-RULER_HALF_LENGTH, 0.0, -ENCODER_MAX_SPEED, -ENCODER_MAX_SPEED], dtype=np.float32)


class NumpyLineFollowVectorEnv(VectorEnv):
    """wheelgym's default LineFollow-v0 over ``num_envs`` envs in numpy (see the module docs).

    Actions ``(num_envs, 2)`` in ``[-1, 1]`` (float32; the motor voltages, right and left, as
    fractions of 24 V; out-of-range or NaN actions raise ``ValueError``). Observations
    ``(num_envs, 4)`` float32 ``[ruler0_signal, ruler0_detected, wheel_speed_right,
    wheel_speed_left]``; rewards float32; ``NEXT_STEP`` autoreset; 3000-step time limit.
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, render_mode: str | None = None):
        self.num_envs = num_envs
        self.render_mode = render_mode
        self.max_episode_steps = MAX_EPISODE_STEPS
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.single_observation_space = spaces.Box(OBS_LOW, OBS_HIGH, dtype=np.float32)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._sigma, self._delta, self._forcing, self._h = stepper_coefficients()
        n = num_envs
        z = lambda: np.zeros(n)  # noqa: E731
        self.x, self.y, self.heading = z(), z(), z()
        self.wheel_angle_right, self.wheel_angle_left = z(), z()
        self.speed, self.yaw_rate, self.current_right, self.current_left = z(), z(), z(), z()
        self.sin, self.cos = z(), np.ones(n)
        self.course_s, self.lateral = z(), z()
        self.signal, self.detected = z(), np.zeros(n, dtype=bool)
        self.count_right, self.count_left = z(), z()  # encoder pulse counts (exact integers)
        self.wheel_speed_right, self.wheel_speed_left = z(), z()
        self.steps = np.zeros(n, dtype=np.int64)
        self.prev_done = np.zeros(n, dtype=bool)
        self._started = False

    @property
    def drive_state(self) -> np.ndarray:
        """``(num_envs, 9)``: x, y, heading, wheel_angle_right, wheel_angle_left, speed,
        yaw_rate, current_right, current_left (env-core's ``DRIVE_STATE_NAMES``)."""
        return np.stack([self.x, self.y, self.heading, self.wheel_angle_right, self.wheel_angle_left,
                         self.speed, self.yaw_rate, self.current_right, self.current_left], axis=1)

    def _start(self, mask: np.ndarray) -> None:
        """task.rs ``reset`` for the envs in ``mask``: A at arc length 0, on the line, at rest."""
        for a in (self.x, self.y, self.heading, self.wheel_angle_right, self.wheel_angle_left,
                  self.speed, self.yaw_rate, self.current_right, self.current_left, self.sin):
            a[mask] = 0.0
        self.cos[mask] = 1.0
        x, y, sn, cs = self.x[mask], self.y[mask], self.sin[mask], self.cos[mask]
        self.course_s[mask], self.lateral[mask] = nearest(x, y)
        self.signal[mask], self.detected[mask] = read_ruler(x, y, sn, cs)
        self.count_right[mask] = np.floor(self.wheel_angle_right[mask] * INV_PULSE_ANGLE)
        self.count_left[mask] = np.floor(self.wheel_angle_left[mask] * INV_PULSE_ANGLE)
        v = np.clip(1.0 * self.speed[mask] + 0.0, -ENCODER_MAX_SPEED, ENCODER_MAX_SPEED)
        self.wheel_speed_right[mask], self.wheel_speed_left[mask] = v, v
        self.steps[mask] = 0

    def _obs(self) -> np.ndarray:
        return np.stack([self.signal, self.detected.astype(np.float64), self.wheel_speed_right,
                         self.wheel_speed_left], axis=1).astype(np.float32)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._start(np.ones(self.num_envs, dtype=bool))
        self.prev_done = np.zeros(self.num_envs, dtype=bool)
        self._started = True
        return self._obs(), {}

    def step(self, actions):
        assert self._started, "call reset before step"
        act = np.asarray(actions, dtype=np.float32)
        if act.shape != (self.num_envs, 2):
            raise ValueError(f"actions must have shape {(self.num_envs, 2)}, got {act.shape}")
        if not np.all((act >= -1.0) & (act <= 1.0)):
            raise ValueError("actions must be finite and in [-1, 1]")
        bat = BATTERY_VOLTAGE
        u1 = np.clip(act[:, 0].astype(np.float64) * bat, -bat, bat)  # DriveInput::saturated
        u2 = np.clip(act[:, 1].astype(np.float64) * bat, -bat, bat)

        # ---- drive_stepper.rs DriveStepper::step (ETDRK4, one substep) ----
        S, D = self._sigma, self._delta
        (se0, se1), (de0, de1) = (S["e_half0"], S["e_half1"]), (D["e_half0"], D["e_half1"])
        sp, dp = S["p_half0"], D["p_half0"]
        fs = self._forcing * (u1 + u2)
        fd = self._forcing * (u1 - u2)
        hs = [S["p_half1"][i] * fs for i in range(3)]  # (h/2) phi1(hA/2) f
        hd = [D["p_half1"][i] * fd for i in range(3)]
        ls = [S["phi1_full1"][i] * fs for i in range(3)]  # h phi1(hA) f
        ld = [D["phi1_full1"][i] * fd for i in range(3)]
        cv, cy = CORIOLIS_SPEED, CORIOLIS_YAW
        x0, y0, psi0 = self.x, self.y, self.heading
        phr0, phl0, ir0, il0 = self.wheel_angle_right, self.wheel_angle_left, self.current_right, self.current_left
        sn0, cs0 = self.sin, self.cos
        zs0, zs1 = self.speed, ir0 + il0  # (V, i_sigma, travel = 0)
        zd0, zd1 = self.yaw_rate, ir0 - il0  # (Omega, i_delta, turn = 0)
        ns_u, nd_u = cv * zd0 * zd0, cy * zs0 * zd0
        es = [se0[i] * zs0 + se1[i] * zs1 for i in range(3)]
        ed = [de0[i] * zd0 + de1[i] * zd1 for i in range(3)]
        # Stage a.
        sa = [es[i] + sp[i] * ns_u + hs[i] for i in range(3)]
        da = [ed[i] + dp[i] * nd_u + hd[i] for i in range(3)]
        ns_a, nd_a = cv * da[0] * da[0], cy * sa[0] * da[0]
        # Stage b.
        sb = [es[i] + sp[i] * ns_a + hs[i] for i in range(3)]
        db = [ed[i] + dp[i] * nd_a + hd[i] for i in range(3)]
        ns_b, nd_b = cv * db[0] * db[0], cy * sb[0] * db[0]
        # Stage c: from stage a through another half step.
        k_s, k_d = 2.0 * ns_b - ns_u, 2.0 * nd_b - nd_u
        esa = [se0[i] * sa[0] + se1[i] * sa[1] for i in range(3)]
        esa[2] = esa[2] + sa[2]
        eda = [de0[i] * da[0] + de1[i] * da[1] for i in range(3)]
        eda[2] = eda[2] + da[2]
        sc = [esa[i] + sp[i] * k_s + hs[i] for i in range(3)]
        dc = [eda[i] + dp[i] * k_d + hd[i] for i in range(3)]
        ns_c, nd_c = cv * dc[0] * dc[0], cy * sc[0] * dc[0]
        # Combination.
        ss, sd = ns_a + ns_b, nd_a + nd_b
        ef0, ef1, gf0, gf1 = S["e_full0"], S["e_full1"], D["e_full0"], D["e_full1"]
        zs = [ef0[i] * zs0 + ef1[i] * zs1 + S["f1"][i] * ns_u + S["f2"][i] * ss + S["f3"][i] * ns_c + ls[i]
              for i in range(3)]
        zd = [gf0[i] * zd0 + gf1[i] * zd1 + D["f1"][i] * nd_u + D["f2"][i] * sd + D["f3"][i] * nd_c + ld[i]
              for i in range(3)]
        # Position (2.26): RK4 on the stage values with the stage headings as small rotations.
        s_, c_ = small_sin_cos(da[2])
        s_a, c_a = sn0 * c_ + cs0 * s_, cs0 * c_ - sn0 * s_
        s_, c_ = small_sin_cos(db[2])
        s_b, c_b = sn0 * c_ + cs0 * s_, cs0 * c_ - sn0 * s_
        s_, c_ = small_sin_cos(dc[2])
        s_c, c_c = sn0 * c_ + cs0 * s_, cs0 * c_ - sn0 * s_
        h6 = self._h / 6.0
        x = x0 + h6 * (zs0 * cs0 + 2.0 * (sa[0] * c_a + sb[0] * c_b) + sc[0] * c_c)
        y = y0 + h6 * (zs0 * sn0 + 2.0 * (sa[0] * s_a + sb[0] * s_b) + sc[0] * s_c)
        s_, c_ = small_sin_cos(zd[2])
        sn, cs = sn0 * c_ + cs0 * s_, cs0 * c_ - sn0 * s_
        inv_r, l = 1.0 / WHEEL_RADIUS, HALF_TRACK
        phr = phr0 + (zs[2] + l * zd[2]) * inv_r
        phl = phl0 + (zs[2] - l * zd[2]) * inv_r
        ir, il = 0.5 * (zs[1] + zd[1]), 0.5 * (zs[1] - zd[1])
        # DriveStepper::electrics: R int i dt = U T - nc dphi - L di.
        nc = GEAR_RATIO * MOTOR_CONSTANT
        q1 = (u1 * CONTROL_PERIOD - nc * (phr - phr0) - INDUCTANCE * (ir - ir0)) / RESISTANCE
        q2 = (u2 * CONTROL_PERIOD - nc * (phl - phl0) - INDUCTANCE * (il - il0)) / RESISTANCE
        energy = u1 * q1 + u2 * q2
        self.x, self.y, self.heading, self.sin, self.cos = x, y, psi0 + zd[2], sn, cs
        self.speed, self.yaw_rate = zs[0], zd[0]
        self.wheel_angle_right, self.wheel_angle_left = phr, phl
        self.current_right, self.current_left = ir, il

        # ---- encoder.rs Encoders::read (4.2) ----
        n_r = np.floor(phr * INV_PULSE_ANGLE)
        n_l = np.floor(phl * INV_PULSE_ANGLE)
        vmax = ENCODER_MAX_SPEED
        self.wheel_speed_right = np.clip(1.0 * (n_r - self.count_right) * SPEED_PER_PULSE + 0.0, -vmax, vmax)
        self.wheel_speed_left = np.clip(1.0 * (n_l - self.count_left) * SPEED_PER_PULSE + 0.0, -vmax, vmax)
        self.count_right, self.count_left = n_r, n_l
        # ---- ruler.rs ----
        self.signal, self.detected = read_ruler(x, y, sn, cs)

        # ---- task.rs: progress, reward, episode end ----
        previous_s = self.course_s
        self.course_s, self.lateral = nearest(x, y)
        ds = self.course_s - previous_s
        ds = np.where(ds > 0.5 * OVAL_LENGTH, ds - OVAL_LENGTH,
                      np.where(ds < -0.5 * OVAL_LENGTH, ds + OVAL_LENGTH, ds))
        lat = self.lateral
        reward = (W_PROGRESS * ds - W_DEVIATION * lat * lat * CONTROL_PERIOD - W_ENERGY * energy).astype(np.float32)
        self.steps += 1
        terminated = ~self.detected  # line_lost
        truncated = ~terminated & (self.steps >= self.max_episode_steps)  # time_limit

        # Next-step autoreset: the envs whose episode ended at the previous step start anew.
        if self.prev_done.any():
            done = self.prev_done
            self._start(done)
            reward[done] = 0.0
            terminated[done] = False
            truncated[done] = False
        self.prev_done = terminated | truncated
        return self._obs(), reward, terminated, truncated, {}
