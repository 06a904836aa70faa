"""LineFollow-v0 in plain Python: what a user would write without wheelgym, one env at a time.

``PurePythonLineFollow`` is a ``gymnasium.Env`` re-implementing wheelgym's default LineFollow-v0
(``configs/line_follow.toml``) so that a throughput benchmark can compare the batched Rust core
against it (run N of them in ``gymnasium.vector.SyncVectorEnv``). The step is plain Python on
floats (the ``math`` module); numpy only builds the observation array. It is checked against
env-core step by step by ``test_faithful.py``.

It mirrors env-core file by file, in the same floating-point operation order where that matters:

* ``models/drive_params.rs``: ``DriveParams::proposed`` and the reduced mass ``m``, yaw inertia
  ``J`` and force constant ``nc/r`` of (2.25).
* ``models/drive.rs``: the full model (2.19), (2.25)-(2.26) with the armature inductance, the
  input saturation at +-24 V.
* ``models/drive_stepper.rs``: the ETDRK4 exponential integrator (Cox & Matthews 2002) with one
  substep per 10 ms control period, in the sum/difference variables of (2.33): the two linear
  3x3 blocks ``(V, i_sigma, int V dt)`` and ``(Omega, i_delta, int Omega dt)`` propagated through
  ``e^{hA}``, ``phi1..phi3`` (computed once, from the exponential of the augmented 12x12 matrix
  by scaling and squaring with a Taylor series, cached per process), the inertial couplings
  ``a m1 Omega^2 / m`` and ``-a m1 V Omega / J`` sampled at the four stages, the position by RK4
  on the stage values with the stage headings as small-angle rotations (``math.rs``
  ``small_sin_cos``) of the period's initial ``(sin psi, cos psi)``; the wheel angles from the
  blocks' integrals; the charges and energy from the integrated armature equation
  ``R int i dt = U T - nc dphi - L di``.
* ``sensors/ruler.rs``: the optical ruler (section 2.4), ``h = 0.15 m`` ahead of the axle
  midpoint A, half-length 0.08 m, 128 cells; its signal is the signed distance Delta of (4.6)
  from its centre to where the line crosses it (the minimal root of (4.7)), quantized to the
  cell centres; 0 and "not detected" when the line misses it.
* ``sensors/encoder.rs``: pulses of pi/1024 rad per wheel, the measured wheel-centre speeds (4.2)
  from the pulse counts over the period, clipped to +-5 m/s.
* ``courses/shapes.rs``, ``courses/piece.rs``, ``courses/course.rs``: the closed oval (3 m
  straights, 1 m radius semicircles): the exact line/arc crossings of the ruler segment and the
  nearest point of the line (arc length and signed lateral deviation).
* ``tasks/line_follow/task.rs`` (+ the batch's time limit): observation
  ``[ruler0_signal, ruler0_detected, wheel_speed_right, wheel_speed_left]`` as float32, reward
  ``w_p ds - w_d d^2 T - w_e E``, termination when the ruler loses the line, truncation after
  3000 steps (30 s), start at arc length 0 on the line at rest.

Default config only: no randomization, no noise (the random generator is never drawn from).
"""

from __future__ import annotations

import functools
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

# --- configs/line_follow.toml, the default scenario -----------------------------------------
# [robot], [motor]: DriveParams::proposed (models/drive_params.rs)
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
# [[ruler]]
RULER_DISTANCE = 0.15  # h (m)
RULER_HALF_LENGTH = 0.08  # m
RULER_CELLS = 128
# [encoder]
PULSE_ANGLE = 0.0030679615757712823  # pi/1024 (rad)
ENCODER_MAX_SPEED = 5.0  # m/s
# [course]: the oval
STRAIGHT_LENGTH = 3.0  # m
RADIUS = 1.0  # m
# [task]
CONTROL_PERIOD = 0.01  # s
TIME_LIMIT = 30.0  # s
SUBSTEPS = 1
MAX_EPISODE_STEPS = max(1, math.ceil(TIME_LIMIT / CONTROL_PERIOD - 1e-9))  # 3000
# [reward]
W_PROGRESS = 1.0
W_DEVIATION = 50.0
W_ENERGY = 0.001

# --- models/drive_params.rs: derived quantities of (2.25) ------------------------------------
AXLE_INERTIA = WHEEL_INERTIA_AXLE + GEAR_RATIO * GEAR_RATIO * ROTOR_INERTIA  # J_y = J_ky + n^2 J_ry
MASS = PLATFORM_MASS + 2.0 * WHEEL_MASS + 2.0 * AXLE_INERTIA / (WHEEL_RADIUS * WHEEL_RADIUS)  # m
INERTIA = (
    PLATFORM_INERTIA
    + 2.0 * WHEEL_INERTIA_VERTICAL
    + (MASS - PLATFORM_MASS) * HALF_TRACK * HALF_TRACK
    + PLATFORM_MASS * COM_OFFSET * COM_OFFSET
)  # J
FORCE_CONSTANT = GEAR_RATIO * MOTOR_CONSTANT / WHEEL_RADIUS  # nc/r


# --- models/drive_stepper.rs: the matrix functions of the two linear blocks -------------------
def _matmul(a: list[list[float]], b: list[list[float]]) -> list[list[float]]:
    bt = list(zip(*b))
    return [[sum(x * y for x, y in zip(row, col)) for col in bt] for row in a]


def _expm(a: list[list[float]]) -> list[list[float]]:
    """``e^A`` by scaling and squaring with a degree-20 Taylor polynomial (Horner form)."""
    n = len(a)
    norm = max(sum(abs(v) for v in row) for row in a)
    squarings = 0
    while norm > 0.5:
        norm *= 0.5
        squarings += 1
    scale = 0.5**squarings
    x = [[v * scale for v in row] for row in a]
    eye = [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]
    result = eye
    for k in range(20, 0, -1):
        xr = _matmul(x, result)
        result = [[eye[i][j] + xr[i][j] / k for j in range(n)] for i in range(n)]
    for _ in range(squarings):
        result = _matmul(result, result)
    return result


def _phi_functions(z: list[list[float]]) -> list[list[list[float]]]:
    """``[e^Z, phi1(Z), phi2(Z), phi3(Z)]`` of a 3x3 ``Z``: the first block row of the exponential
    of ``[[Z, I, 0, 0], [0, 0, I, 0], [0, 0, 0, I], [0, 0, 0, 0]]`` (``phi_functions``)."""
    aug = [[0.0] * 12 for _ in range(12)]
    for i in range(3):
        for j in range(3):
            aug[i][j] = z[i][j]
    for k in range(3):
        for d in range(3):
            aug[3 * k + d][3 * k + 3 + d] = 1.0
    ex = _expm(aug)
    return [[[ex[i][3 * k + j] for j in range(3)] for i in range(3)] for k in range(4)]


def _lin(terms, h):
    """``sum_k (h k) M_k`` in the order of drive_stepper.rs ``lin``."""
    out = [[0.0] * 3 for _ in range(3)]
    for m, k in terms:
        for i in range(3):
            for j in range(3):
                out[i][j] += h * k * m[i][j]
    return out


def _block_coeffs(a, h):
    """``BlockCoeffs::new``, flattened: the entries the step reads, in this order:
    ``e^{hA/2}`` first two columns (6), first column of ``(h/2) phi1(hA/2)`` (3), its second
    column (3, the voltage forcing of the current row), ``e^{hA}`` first two columns (6), first
    columns of ``h(phi1 - 3 phi2 + 4 phi3)``, ``h(2 phi2 - 4 phi3)``, ``h(-phi2 + 4 phi3)`` (9),
    second column of ``h phi1(hA)`` (3)."""
    e_half, phi1_half, _, _ = _phi_functions(_lin([(a, 1.0)], 0.5 * h))
    e_full, phi1, phi2, phi3 = _phi_functions(_lin([(a, 1.0)], h))
    p_half = _lin([(phi1_half, 1.0)], 0.5 * h)
    f1 = _lin([(phi1, 1.0), (phi2, -3.0), (phi3, 4.0)], h)
    f2 = _lin([(phi2, 2.0), (phi3, -4.0)], h)
    f3 = _lin([(phi2, -1.0), (phi3, 4.0)], h)
    phi1_full = _lin([(phi1, 1.0)], h)
    two = lambda m: (m[0][0], m[0][1], m[1][0], m[1][1], m[2][0], m[2][1])  # noqa: E731
    col = lambda m, j: (m[0][j], m[1][j], m[2][j])  # noqa: E731
    return (
        two(e_half) + col(p_half, 0) + col(p_half, 1) + two(e_full)
        + col(f1, 0) + col(f2, 0) + col(f3, 0) + col(phi1_full, 1)
    )


@functools.lru_cache(maxsize=None)
def stepper_coefficients(period: float = CONTROL_PERIOD, substeps: int = SUBSTEPS):
    """``DriveStepper::new`` for the full model: ``(sigma_block, delta_block, forcing, h)``.
    Computed once per process (some 15 ms of pure Python) and shared by every env."""
    h = period / substeps
    k, m, j, l = FORCE_CONSTANT, MASS, INERTIA, HALF_TRACK
    f = 2.0 * VISCOUS_FRICTION / (WHEEL_RADIUS * WHEEL_RADIUS)
    ll, rr = INDUCTANCE, RESISTANCE
    a_sigma = [[-f / m, k / m, 0.0], [-2.0 * k / ll, -rr / ll, 0.0], [1.0, 0.0, 0.0]]
    a_delta = [[-f * l * l / j, k * l / j, 0.0], [-2.0 * k * l / ll, -rr / ll, 0.0], [1.0, 0.0, 0.0]]
    return _block_coeffs(a_sigma, h), _block_coeffs(a_delta, h), 1.0 / ll, h


CORIOLIS_SPEED = PLATFORM_MASS * COM_OFFSET / MASS  # a m1 / m
CORIOLIS_YAW = -PLATFORM_MASS * COM_OFFSET / INERTIA  # -a m1 / J

# math.rs small_sin_cos: Taylor coefficients
_S0, _S1, _S2, _S3 = 1.0 / 6.0, 1.0 / 20.0, 1.0 / 42.0, 1.0 / 72.0
_C0, _C1, _C2, _C3, _C4 = 0.5, 1.0 / 12.0, 1.0 / 30.0, 1.0 / 56.0, 1.0 / 90.0


def small_sin_cos(d: float) -> tuple[float, float]:
    """``(sin d, cos d)`` for a small angle by Taylor series (math.rs), libm beyond 0.1 rad."""
    a = abs(d)
    if a > 0.1:
        return math.sin(d), math.cos(d)
    d2 = d * d
    if a <= 0.01:
        s = d * ((1.0 - d2 * (1.0 / 6.0)) + (d2 * d2) * (1.0 / 120.0))
        c = (1.0 - d2 * 0.5) + (d2 * d2) * ((1.0 / 24.0) - d2 * (1.0 / 720.0))
        return s, c
    d4 = d2 * d2
    d8 = d4 * d4
    s = d * ((1.0 + _E_S1 * d2) + d4 * (_E_S2 + _E_S3 * d2) + d8 * _E_S4)
    c = (1.0 + _E_C1 * d2) + d4 * (_E_C2 + _E_C3 * d2) + d8 * (_E_C4 + _E_C5 * d2)
    return s, c


# Taylor coefficients of math.rs small_sin_cos (Estrin's scheme).
_E_S1, _E_S2, _E_S3, _E_S4 = -1.0 / 6.0, 1.0 / 120.0, -1.0 / 5040.0, 1.0 / 362_880.0
_E_C1, _E_C2, _E_C3, _E_C4, _E_C5 = -0.5, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40_320.0, -1.0 / 3_628_800.0


# --- courses/shapes.rs Course::oval and courses/piece.rs PieceGeom ----------------------------
END_SLACK = 1e-12  # piece.rs
SECTOR_MARGIN = 1e-9  # piece.rs
TAU = 2.0 * math.pi
HALF_PI = 0.5 * math.pi


def _from_angle(a: float) -> tuple[float, float]:
    return math.cos(a), math.sin(a)


def _padded_box(lo, hi):
    pad = 1e-9 * (1.0 + math.hypot(hi[0] - lo[0], hi[1] - lo[1])
                  + max(abs(lo[0]), abs(lo[1]), abs(hi[0]), abs(hi[1])))
    return (lo[0] - pad, lo[1] - pad, hi[0] + pad, hi[1] + pad)


def _line(start, end):
    length = math.hypot(end[0] - start[0], end[1] - start[1])
    inv = 1.0 / length
    d = ((end[0] - start[0]) * inv, (end[1] - start[1]) * inv)
    box = _padded_box((min(start[0], end[0]), min(start[1], end[1])),
                      (max(start[0], end[0]), max(start[1], end[1])))
    return {"kind": "line", "start": start, "dir": d, "length": length, "box": box,
            "tangent0": d, "tangent1": d}


def _arc(center, radius, start_angle, sweep):
    length = radius * abs(sweep)
    sign = math.copysign(1.0, sweep)
    u0 = _from_angle(start_angle)
    u1 = _from_angle(start_angle + sign * length / radius)
    p0 = (center[0] + u0[0] * radius, center[1] + u0[1] * radius)
    p1 = (center[0] + u1[0] * radius, center[1] + u1[1] * radius)
    lo, hi = [min(p0[0], p1[0]), min(p0[1], p1[1])], [max(p0[0], p1[0]), max(p0[1], p1[1])]
    frm = start_angle if sign > 0 else start_angle - abs(sweep)
    k = math.ceil(frm / HALF_PI)
    while k * HALF_PI <= frm + abs(sweep):
        q = _from_angle(k * HALF_PI)
        x, y = center[0] + q[0] * radius, center[1] + q[1] * radius
        lo, hi = [min(lo[0], x), min(lo[1], y)], [max(hi[0], x), max(hi[1], y)]
        k += 1
    return {"kind": "arc", "center": center, "radius": radius, "sign": sign, "abs_sweep": abs(sweep),
            "u0": u0, "u1": u1, "length": length, "box": _padded_box(lo, hi),
            "tangent0": (-u0[1] * sign, u0[0] * sign), "tangent1": (-u1[1] * sign, u1[0] * sign)}


def _bisector(a, b):
    m = (a[0] + b[0], a[1] + b[1])
    nn = m[0] * m[0] + m[1] * m[1]
    if nn <= 1e-12:
        return a
    n = math.hypot(m[0], m[1])
    return (m[0] * (1.0 / n), m[1] * (1.0 / n))


def make_oval(straight_length: float = STRAIGHT_LENGTH, radius: float = RADIUS):
    """``Course::oval``: straight along +x, left semicircle, straight back, left semicircle.
    Returns ``(pieces, starts, length, joint_tangent)``."""
    l, r = straight_length, radius
    pieces = [
        _line((0.0, 0.0), (l, 0.0)),
        _arc((l, r), r, -HALF_PI, math.pi),
        _line((l, 2.0 * r), (0.0, 2.0 * r)),
        _arc((0.0, r), r, HALF_PI, math.pi),
    ]
    starts = [0.0]
    for p in pieces:
        starts.append(starts[-1] + p["length"])
    n = len(pieces)
    joint = [_bisector(pieces[-1]["tangent1"], pieces[0]["tangent0"])]
    for i in range(1, n):
        joint.append(_bisector(pieces[i - 1]["tangent1"], pieces[i]["tangent0"]))
    joint.append(joint[0])
    return pieces, starts, starts[n], joint


OVAL_PIECES, OVAL_STARTS, OVAL_LENGTH, OVAL_JOINT_TANGENT = make_oval()


def _arc_sector(c: float, e: float, vv: float, abs_sweep: float) -> int:
    """piece.rs ``arc_sector``: 1 inside, -1 outside, 0 unsure."""
    m2 = SECTOR_MARGIN * SECTOR_MARGIN * vv
    cpos, cneg = c > 0.0 and c * c > m2, c < 0.0 and c * c > m2
    epos, eneg = e > 0.0 and e * e > m2, e < 0.0 and e * e > m2
    if abs_sweep <= math.pi:
        return 1 if (cpos and epos) else (-1 if (cneg or eneg) else 0)
    return 1 if (cpos or epos) else (-1 if (cneg and eneg) else 0)


def _polar_angle(y: float, x: float) -> float:
    """The angle of ``(x, y)`` in ``[0, 2 pi)`` (numeric.rs ``polar_angle``, to 2e-15)."""
    a = math.atan2(y, x)
    return a + TAU if a < 0.0 else a


def ruler_crossing(cx: float, cy: float, dx: float, dy: float, half_len: float):
    """``Course::crossing`` on the oval: the ``t`` of the crossing of the segment
    ``{c + t d : |t| <= half_len}`` with the smallest ``|t|`` (the minimal root of (4.7)), or
    ``None``. Pieces whose padded box misses the segment's box are skipped (piece.rs)."""
    dd = dx * dx + dy * dy
    norm_dir = math.sqrt(dd)
    ex_, ey_ = abs(dx) * half_len, abs(dy) * half_len
    lox, loy, hix, hiy = cx - ex_, cy - ey_, cx + ex_, cy + ey_
    best = None
    for g in OVAL_PIECES:
        bx0, by0, bx1, by1 = g["box"]
        if not (lox <= bx1 and hix >= bx0 and loy <= by1 and hiy >= by0):
            continue
        if g["kind"] == "line":
            sx, sy = g["start"]
            ex, ey = g["dir"]
            denom = ex * dy - ey * dx
            if abs(denom) <= 1e-12 * norm_dir:
                continue
            wx, wy = cx - sx, cy - sy
            s = (wx * dy - wy * dx) / denom
            t = (wx * ey - wy * ex) / denom
            slack = END_SLACK * (1.0 + g["length"])
            if abs(t) <= half_len and -slack <= s <= g["length"] + slack:
                if best is None or abs(t) < abs(best):
                    best = t
        else:
            ccx, ccy = g["center"]
            radius, sign, abs_sweep = g["radius"], g["sign"], g["abs_sweep"]
            u0x, u0y = g["u0"]
            u1x, u1y = g["u1"]
            mx, my = cx - ccx, cy - ccy
            b = dx * mx + dy * my
            k = (mx * mx + my * my) - radius * radius
            disc = b * b - dd * k
            if not disc >= 0.0:
                continue
            q = -(b + math.copysign(math.sqrt(disc), b))
            roots = (q / dd, k / q) if q != 0.0 else (0.0,)
            for t in roots:
                if t != t or abs(t) > half_len:
                    continue
                vx, vy = mx + dx * t, my + dy * t
                c = sign * (u0x * vy - u0y * vx)
                sector = _arc_sector(c, sign * (vx * u1y - vy * u1x), vx * vx + vy * vy, abs_sweep)
                if sector == -1:
                    continue
                if sector == 0:
                    rel = _polar_angle(c, u0x * vx + u0y * vy)
                    if rel >= TAU - END_SLACK:
                        rel = 0.0
                    if not rel <= abs_sweep + END_SLACK:
                        continue
                if best is None or abs(t) < abs(best):
                    best = t
    return best


def _piece_nearest(g, px: float, py: float):
    """``PieceGeom::nearest``: ``(s, point_x, point_y, tangent_x, tangent_y, distance^2)``."""
    if g["kind"] == "line":
        sx, sy = g["start"]
        ex, ey = g["dir"]
        s = min(max((px - sx) * ex + (py - sy) * ey, 0.0), g["length"])
        qx, qy = sx + ex * s, sy + ey * s
        return s, qx, qy, ex, ey, (px - qx) * (px - qx) + (py - qy) * (py - qy)
    ccx, ccy = g["center"]
    radius, sign, abs_sweep = g["radius"], g["sign"], g["abs_sweep"]
    u0x, u0y = g["u0"]
    u1x, u1y = g["u1"]
    vx, vy = px - ccx, py - ccy
    vv = vx * vx + vy * vy
    c = sign * (u0x * vy - u0y * vx)
    sector = _arc_sector(c, sign * (vx * u1y - vy * u1x), vv, abs_sweep)
    if sector != -1:
        rel = _polar_angle(c, u0x * vx + u0y * vy)
        r = math.sqrt(vv)
        if sector == 1 or (r > 0.0 and rel <= abs_sweep):
            inv = 1.0 / r
            ux, uy = vx * inv, vy * inv
            qx, qy = ccx + ux * radius, ccy + uy * radius
            return (min(radius * rel, g["length"]), qx, qy, -uy * sign, ux * sign,
                    (px - qx) * (px - qx) + (py - qy) * (py - qy))
    ax, ay = ccx + u0x * radius, ccy + u0y * radius
    bx, by = ccx + u1x * radius, ccy + u1y * radius
    da = (px - ax) * (px - ax) + (py - ay) * (py - ay)
    db = (px - bx) * (px - bx) + (py - by) * (py - by)
    if db < da:
        return g["length"], bx, by, -u1y * sign, u1x * sign, db
    return 0.0, ax, ay, -u0y * sign, u0x * sign, da


def nearest(px: float, py: float) -> tuple[float, float]:
    """``Course::nearest_global`` (what the hinted query returns for a robot near the line):
    ``(s, lateral)``, the arc length of the nearest point and the signed deviation of ``p``
    from the line (positive to the left)."""
    best_i, best = 0, _piece_nearest(OVAL_PIECES[0], px, py)
    for i in range(1, len(OVAL_PIECES)):
        bx0, by0, bx1, by1 = OVAL_PIECES[i]["box"]
        ddx = max(bx0 - px, px - bx1, 0.0)
        ddy = max(by0 - py, py - by1, 0.0)
        if ddx * ddx + ddy * ddy > best[5]:
            continue
        c = _piece_nearest(OVAL_PIECES[i], px, py)
        if c[5] < best[5]:
            best_i, best = i, c
    s, qx, qy, tx, ty, d2 = best
    d = math.sqrt(d2)
    if s <= 0.0:
        tx, ty = OVAL_JOINT_TANGENT[best_i]
    elif s >= OVAL_PIECES[best_i]["length"]:
        tx, ty = OVAL_JOINT_TANGENT[best_i + 1]
    lateral = -d if tx * (py - qy) - ty * (px - qx) < 0.0 else d
    s = OVAL_STARTS[best_i] + s
    if s >= OVAL_LENGTH:
        s -= OVAL_LENGTH
    return s, lateral


# --- sensors/ruler.rs and sensors/encoder.rs --------------------------------------------------
INV_PULSE_ANGLE = 1.0 / PULSE_ANGLE
SPEED_PER_PULSE = PULSE_ANGLE * WHEEL_RADIUS / CONTROL_PERIOD


def read_ruler(x: float, y: float, sn: float, cs: float) -> tuple[float, bool]:
    """``RulerSpec::read``: the quantized signal Delta (4.6) and whether the line is seen."""
    hl = RULER_HALF_LENGTH
    t = ruler_crossing(x + cs * RULER_DISTANCE, y + sn * RULER_DISTANCE, -sn, cs, hl)
    if t is None:
        return 0.0, False
    cells = float(RULER_CELLS)
    width = 2.0 * hl / cells
    cell = min(max(math.floor((t + hl) * (1.0 / width)), 0.0), cells - 1.0)
    value = (cell + 0.5) * width - hl
    value = 1.0 * value + 0.0  # scale, bias
    return min(max(value, -hl), hl), True


OBS_HIGH = np.array([RULER_HALF_LENGTH, 1.0, ENCODER_MAX_SPEED, ENCODER_MAX_SPEED], dtype=np.float32)
OBS_LOW = np.array([-RULER_HALF_LENGTH, 0.0, -ENCODER_MAX_SPEED, -ENCODER_MAX_SPEED], dtype=np.float32)


class PurePythonLineFollow(gym.Env):
    """wheelgym's default LineFollow-v0, one env, in plain Python (see the module docstring).

    Action ``Box(-1, 1, (2,), float32)``: the motor voltages (right, left) as fractions of the
    24 V battery (out-of-range or NaN actions raise ``ValueError``, as wheelgym refuses them).
    Observation ``Box([-0.08, 0, -5, -5], [0.08, 1, 5, 5], (4,), float32)``:
    ``[ruler0_signal, ruler0_detected, wheel_speed_right, wheel_speed_left]``.
    The 30 s time limit is built in (``truncated`` after 3000 steps), as in wheelgym.
    """

    metadata = {"render_modes": []}

    def __init__(self, render_mode: str | None = None):
        self.render_mode = render_mode
        self.action_space = spaces.Box(-1.0, 1.0, (2,), dtype=np.float32)
        self.observation_space = spaces.Box(OBS_LOW, OBS_HIGH, dtype=np.float32)
        self._sigma, self._delta, self._forcing, self._h = stepper_coefficients()
        self._started = False

    # -- task.rs LineFollowTask::reset ---------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        # Start: A on the line at arc length 0 (the origin, heading +x), at rest.
        self._x = self._y = self._heading = 0.0
        self._phi_r = self._phi_l = 0.0  # wheel angles (2.19)
        self._v = self._omega = 0.0  # speed V, yaw rate Omega
        self._i_r = self._i_l = 0.0  # currents i1 (right), i2 (left)
        self._sn, self._cs = 0.0, 1.0  # cached (sin psi, cos psi)
        self._course_s, self._lateral = nearest(self._x, self._y)
        self._signal, self._detected = read_ruler(self._x, self._y, self._sn, self._cs)
        self._count_r = math.floor(0.0 * INV_PULSE_ANGLE)
        self._count_l = math.floor(0.0 * INV_PULSE_ANGLE)
        # No period elapsed yet: the exact wheel speeds (V = 0, Omega = 0).
        self._speed_r = self._speed_l = min(max(1.0 * self._v + 0.0, -ENCODER_MAX_SPEED), ENCODER_MAX_SPEED)
        self._elapsed = 0
        self._started = True
        return self._obs(), {}

    def _obs(self):
        return np.array([self._signal, 1.0 if self._detected else 0.0, self._speed_r, self._speed_l],
                        dtype=np.float32)

    @property
    def drive_state(self) -> tuple[float, ...]:
        """The physical state in env-core's order (``DRIVE_STATE_NAMES``): x, y, heading,
        wheel_angle_right, wheel_angle_left, speed, yaw_rate, current_right, current_left."""
        return (self._x, self._y, self._heading, self._phi_r, self._phi_l, self._v, self._omega,
                self._i_r, self._i_l)

    # -- task.rs LineFollowTask::step ----------------------------------------------------------
    def step(self, action):
        assert self._started, "call reset before step"
        a_r, a_l = float(action[0]), float(action[1])
        if not (-1.0 <= a_r <= 1.0 and -1.0 <= a_l <= 1.0):
            raise ValueError(f"action {action!r} outside the action space [-1, 1]^2")
        bat = BATTERY_VOLTAGE
        u1 = min(max(a_r * bat, -bat), bat)  # DriveInput::saturated
        u2 = min(max(a_l * bat, -bat), bat)

        # ---- drive_stepper.rs DriveStepper::step (ETDRK4, one substep) ----
        # Coefficients of each block (see _block_coeffs): eh = e^{hA/2}, pc = first column of
        # (h/2) phi1(hA/2), pf = its voltage column, ef = e^{hA}, g1..g3 = the first columns of
        # h(phi1 - 3 phi2 + 4 phi3), h(2 phi2 - 4 phi3), h(-phi2 + 4 phi3), q = h phi1(hA) voltage column.
        (seh00, seh01, seh10, seh11, seh20, seh21, spc0, spc1, spc2, spf0, spf1, spf2,
         sef00, sef01, sef10, sef11, sef20, sef21, sg1_0, sg1_1, sg1_2, sg2_0, sg2_1, sg2_2, sg3_0, sg3_1, sg3_2,
         sq0, sq1, sq2) = self._sigma
        (deh00, deh01, deh10, deh11, deh20, deh21, dpc0, dpc1, dpc2, dpf0, dpf1, dpf2,
         def00, def01, def10, def11, def20, def21, dg1_0, dg1_1, dg1_2, dg2_0, dg2_1, dg2_2, dg3_0, dg3_1, dg3_2,
         dq0, dq1, dq2) = self._delta
        h = self._h
        cv, cy = CORIOLIS_SPEED, CORIOLIS_YAW
        fs = self._forcing * (u1 + u2)  # voltage forcing of the i_sigma row
        fd = self._forcing * (u1 - u2)  # ... and of the i_delta row
        hs0, hs1, hs2 = spf0 * fs, spf1 * fs, spf2 * fs  # (h/2) phi1(hA/2) f
        hd0, hd1, hd2 = dpf0 * fd, dpf1 * fd, dpf2 * fd
        ls0, ls1, ls2 = sq0 * fs, sq1 * fs, sq2 * fs  # h phi1(hA) f
        ld0, ld1, ld2 = dq0 * fd, dq1 * fd, dq2 * fd

        x0, y0, psi0, phr0, phl0, ir0, il0 = (self._x, self._y, self._heading, self._phi_r,
                                              self._phi_l, self._i_r, self._i_l)
        sn0, cs0 = self._sn, self._cs
        # Block states (V, i_sigma, travel) and (Omega, i_delta, turn); travel/turn from 0.
        zs0, zs1 = self._v, ir0 + il0
        zd0, zd1 = self._omega, ir0 - il0
        v_u, w_u = zs0, zd0
        ns_u, nd_u = cv * w_u * w_u, cy * v_u * w_u
        es0, es1, es2 = seh00 * zs0 + seh01 * zs1, seh10 * zs0 + seh11 * zs1, seh20 * zs0 + seh21 * zs1
        ed0, ed1, ed2 = deh00 * zd0 + deh01 * zd1, deh10 * zd0 + deh11 * zd1, deh20 * zd0 + deh21 * zd1
        # Stage a.
        sa_0, sa_1, sa_2 = es0 + spc0 * ns_u + hs0, es1 + spc1 * ns_u + hs1, es2 + spc2 * ns_u + hs2
        da_0, da_1, da_2 = ed0 + dpc0 * nd_u + hd0, ed1 + dpc1 * nd_u + hd1, ed2 + dpc2 * nd_u + hd2
        ns_a, nd_a = cv * da_0 * da_0, cy * sa_0 * da_0
        # Stage b.
        sb_0, sb_1, sb_2 = es0 + spc0 * ns_a + hs0, es1 + spc1 * ns_a + hs1, es2 + spc2 * ns_a + hs2
        db_0, db_1, db_2 = ed0 + dpc0 * nd_a + hd0, ed1 + dpc1 * nd_a + hd1, ed2 + dpc2 * nd_a + hd2
        ns_b, nd_b = cv * db_0 * db_0, cy * sb_0 * db_0
        # Stage c: from stage a, through another half step.
        k_s, k_d = 2.0 * ns_b - ns_u, 2.0 * nd_b - nd_u
        sc_0 = seh00 * sa_0 + seh01 * sa_1 + spc0 * k_s + hs0
        sc_1 = seh10 * sa_0 + seh11 * sa_1 + spc1 * k_s + hs1
        sc_2 = seh20 * sa_0 + seh21 * sa_1 + sa_2 + spc2 * k_s + hs2
        dc_0 = deh00 * da_0 + deh01 * da_1 + dpc0 * k_d + hd0
        dc_1 = deh10 * da_0 + deh11 * da_1 + dpc1 * k_d + hd1
        dc_2 = deh20 * da_0 + deh21 * da_1 + da_2 + dpc2 * k_d + hd2
        ns_c, nd_c = cv * dc_0 * dc_0, cy * sc_0 * dc_0
        # Combination.
        ss, sd = ns_a + ns_b, nd_a + nd_b
        zs0n = sef00 * zs0 + sef01 * zs1 + sg1_0 * ns_u + sg2_0 * ss + sg3_0 * ns_c + ls0
        zs1n = sef10 * zs0 + sef11 * zs1 + sg1_1 * ns_u + sg2_1 * ss + sg3_1 * ns_c + ls1
        zs2n = sef20 * zs0 + sef21 * zs1 + sg1_2 * ns_u + sg2_2 * ss + sg3_2 * ns_c + ls2
        zd0n = def00 * zd0 + def01 * zd1 + dg1_0 * nd_u + dg2_0 * sd + dg3_0 * nd_c + ld0
        zd1n = def10 * zd0 + def11 * zd1 + dg1_1 * nd_u + dg2_1 * sd + dg3_1 * nd_c + ld1
        zd2n = def20 * zd0 + def21 * zd1 + dg1_2 * nd_u + dg2_2 * sd + dg3_2 * nd_c + ld2
        # Position (2.26): RK4 on the stage values; stage headings as small rotations.
        s_, c_ = small_sin_cos(da_2)
        s_a, c_a = sn0 * c_ + cs0 * s_, cs0 * c_ - sn0 * s_
        s_, c_ = small_sin_cos(db_2)
        s_b, c_b = sn0 * c_ + cs0 * s_, cs0 * c_ - sn0 * s_
        s_, c_ = small_sin_cos(dc_2)
        s_c, c_c = sn0 * c_ + cs0 * s_, cs0 * c_ - sn0 * s_
        h6 = h / 6.0
        x = x0 + h6 * (v_u * cs0 + 2.0 * (sa_0 * c_a + sb_0 * c_b) + sc_0 * c_c)
        y = y0 + h6 * (v_u * sn0 + 2.0 * (sa_0 * s_a + sb_0 * s_b) + sc_0 * s_c)
        s_, c_ = small_sin_cos(zd2n)
        self._sn, self._cs = sn0 * c_ + cs0 * s_, cs0 * c_ - sn0 * s_
        inv_r = 1.0 / WHEEL_RADIUS
        l = HALF_TRACK
        self._x, self._y = x, y
        self._heading = psi0 + zd2n
        self._v, self._omega = zs0n, zd0n
        self._phi_r = phr0 + (zs2n + l * zd2n) * inv_r
        self._phi_l = phl0 + (zs2n - l * zd2n) * inv_r
        self._i_r, self._i_l = 0.5 * (zs1n + zd1n), 0.5 * (zs1n - zd1n)
        # DriveStepper::electrics: R int i dt = U T - nc dphi - L di.
        nc = GEAR_RATIO * MOTOR_CONSTANT
        q1 = (u1 * CONTROL_PERIOD - nc * (self._phi_r - phr0) - INDUCTANCE * (self._i_r - ir0)) / RESISTANCE
        q2 = (u2 * CONTROL_PERIOD - nc * (self._phi_l - phl0) - INDUCTANCE * (self._i_l - il0)) / RESISTANCE
        energy = u1 * q1 + u2 * q2

        # ---- encoder.rs Encoders::read (4.2) ----
        n_r = math.floor(self._phi_r * INV_PULSE_ANGLE)
        n_l = math.floor(self._phi_l * INV_PULSE_ANGLE)
        vmax = ENCODER_MAX_SPEED
        self._speed_r = min(max(1.0 * float(n_r - self._count_r) * SPEED_PER_PULSE + 0.0, -vmax), vmax)
        self._speed_l = min(max(1.0 * float(n_l - self._count_l) * SPEED_PER_PULSE + 0.0, -vmax), vmax)
        self._count_r, self._count_l = n_r, n_l
        # ---- ruler.rs ----
        self._signal, self._detected = read_ruler(x, y, self._sn, self._cs)

        # ---- task.rs: progress, reward, episode end ----
        previous_s = self._course_s
        self._course_s, self._lateral = nearest(x, y)
        ds = self._course_s - previous_s
        if ds > 0.5 * OVAL_LENGTH:
            ds -= OVAL_LENGTH
        elif ds < -0.5 * OVAL_LENGTH:
            ds += OVAL_LENGTH
        lat = self._lateral
        reward = W_PROGRESS * ds - W_DEVIATION * lat * lat * CONTROL_PERIOD - W_ENERGY * energy
        self._elapsed += 1
        terminated = not self._detected  # line_lost
        truncated = not terminated and self._elapsed >= MAX_EPISODE_STEPS  # time_limit
        return self._obs(), reward, terminated, truncated, {}
