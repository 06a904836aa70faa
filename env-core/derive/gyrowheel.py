#!/usr/bin/env python3
"""Derives the gyrowheel's nonlinear equations of motion (Martynenko 2005, §5) and writes
them as Rust: ``env-core/src/models/gyrowheel/generated.rs``.

    python env-core/derive/gyrowheel.py           # regenerate the Rust file
    python env-core/derive/gyrowheel.py --check   # exit 1 if the checked-in file differs

The test ``py-bindings/tests/test_gyrowheel_derivation.py`` runs ``--check``: the Rust code the
simulator runs is what this script derives (with the pinned sympy of requirements-dev.txt).

The system (the paper's fig. 5.2): a wheel rolling without slipping on a horizontal plane; a
platform hanging in it, turned about the wheel's axle by the drive motor; a gyroscope housing
turned about an axis fixed in the platform (horizontal and along the wheel's plane when the
platform hangs straight down) by the precession motor; a rotor spinning in the housing. Plus,
for the longitudinal model of (5.7), the pinion of the drive: a gear on the motor shaft, on
the platform at ``d3 = r2 + r3`` below the wheel centre, meshing with the gear ``r2`` on the
wheel (``i1 = r2/r3``).

Coordinates (all angles in radians, SI units throughout):

* ``psi``   heading ψ of the wheel's plane (the direction of travel) from the x axis;
* ``lam``   tilt, the paper's θ − π/2: positive when the wheel leans to its left;
* ``phi``   the wheel's rotation about its axle (φ̇ > 0 rolls it forward);
* ``alpha`` the platform's rotation relative to the wheel about the axle (the paper's α), so that
  ``sigma = phi + alpha`` is the platform's swing from hanging straight down (the paper's σ);
* ``beta``  the housing's precession angle relative to the platform (the paper's β): a turn
  about the platform's backward axis (−P.x), the sign for which the linearization is the
  paper's (5.5) as printed;
* ``x, y``  the contact point, ``x' = r φ̇ cos ψ``, ``y' = r φ̇ sin ψ`` (a thin wheel).

Generalized speeds: ``u = (ψ̇, λ̇, φ̇, α̇, β̇)``. Kane's method (sympy.physics.mechanics) with
the rolling constraint built into the velocities: the wheel's material contact point is at
rest, so the wheel centre moves with ``ω_wheel × r e3`` (``e3`` the wheel plane's upward
unit vector, from the contact to the centre) and the contact forces do no work. The result is
``M(lam, sigma, beta) u' = F(lam, sigma, beta, u) + Q`` with the motors' generalized forces
``Q = (0, 0, 0, M_alpha, M_beta)`` added by the Rust model (as in the paper's
``Q_U = (0 0 0 M_α M_β)ᵀ``).

Bodies and the paper's symbols (§5, (5.3) and (5.7)):

* the wheel: inertia ``A1`` about a diameter, ``C1`` about the axle; the mass ``m1`` at its
  centre is the wheel's, the housing's and the rotor's (they all sit on the axle), less the
  pinion's ``m3``, which is a body of its own;
* the platform: mass ``m2`` at ``a`` below the centre (when hanging), inertia ``A2`` about the
  direction of travel, ``C2`` about the axle, ``B2`` about the vertical;
* the housing with the rotor: ``A3 + A4`` about the precession axis and the third axis, ``C3``
  (the housing's only) about the rotor's spin axis, which is along the axle at β = 0. The rotor
  spins freely on its axis (no axial torque), so its absolute axial rate is a first integral
  (Euler's third equation) and its axial angular momentum ``H = C4 Ω`` is a constant: the
  rotor is a gyrostat term, the torque ``−H ω_housing × e_spin`` on the housing (Routh's
  reduction of the cyclic rotor angle); its ``C4`` enters only through ``H``;
* the pinion: mass ``m3`` at its axle, inertia ``Ip`` about it (the paper's ``C3`` of (5.7),
  ``I_p`` of (5.10)), turning at ``i1 α̇`` relative to the platform; its transverse inertia
  (about 1e-5 kg m²) is neglected.
"""

from __future__ import annotations

import argparse
import pathlib
import sys

import sympy as sm
import sympy.physics.mechanics as me

OUT = pathlib.Path(__file__).resolve().parents[1] / "src" / "models" / "gyrowheel" / "generated.rs"

# The parameters, named as in the paper; each is a field of the Rust `Bodies`.
PARAMS = "r a d3 m1 m2 m3 A1 C1 A2 B2 C2 A3 C3 A4 Ip i1 H g"
# The sines and cosines, in the order of the lane functions' `k` array.
TRIG_NAMES = ["s_lam", "c_lam", "s_sigma", "c_sigma", "s_beta", "c_beta"]


def derive():
    """Kane's equations of the gyrowheel: mass matrix, forcing, energy and read-outs."""
    psi, lam, phi, alpha, beta = me.dynamicsymbols("psi lam phi alpha beta")
    q = [psi, lam, phi, alpha, beta]
    u = list(me.dynamicsymbols("u1:6"))
    p = dict(zip(PARAMS.split(), sm.symbols(PARAMS, real=True)))
    r, a, d3, m1, m2, m3 = (p[k] for k in "r a d3 m1 m2 m3".split())
    A1, C1, A2, B2, C2, A3, C3, A4, Ip = (p[k] for k in "A1 C1 A2 B2 C2 A3 C3 A4 Ip".split())
    i1, H, g = p["i1"], p["H"], p["g"]

    # Frames: N the ground (z up); Y turned by the heading; W the wheel's plane, leaned to the
    # left by lam about the direction of travel (W.x horizontal forward, W.y the axle to the
    # left, W.z up along the plane); B the wheel; P the platform (P.z from its centre of mass
    # up to the wheel centre); G the housing (G.y the rotor's spin axis); Q the pinion.
    N = me.ReferenceFrame("N")
    Y = N.orientnew("Y", "Axis", (psi, N.z))
    W = Y.orientnew("W", "Axis", (-lam, Y.x))
    B = W.orientnew("B", "Axis", (phi, W.y))
    P = W.orientnew("P", "Axis", (phi + alpha, W.y))
    G = P.orientnew("G", "Axis", (-beta, P.x))
    Q = P.orientnew("Q", "Axis", (0, P.y))
    Q.set_ang_vel(P, i1 * alpha.diff() * P.y)  # external mesh with the wheel's gear

    # Points: the wheel centre C (rolling without slipping: the wheel's material contact point
    # at rest), the platform's centre of mass Cp and the pinion's axle O3.
    C = me.Point("C")
    C.set_vel(N, B.ang_vel_in(N).cross(r * W.z))
    Cp = C.locatenew("Cp", -a * P.z)
    Cp.v2pt_theory(C, N, P)
    O3 = C.locatenew("O3", -d3 * P.z)
    O3.v2pt_theory(C, N, P)

    bodies = [
        me.RigidBody("wheel", C, B, m1, (me.inertia(W, A1, C1, A1), C)),
        me.RigidBody("platform", Cp, P, m2, (me.inertia(P, A2, C2, B2), Cp)),
        me.RigidBody("housing", C, G, 0, (me.inertia(G, A3 + A4, C3, A3 + A4), C)),
        me.RigidBody("pinion", O3, Q, m3, (me.inertia(P, 0, Ip, 0), O3)),
    ]
    loads = [
        (C, -m1 * g * N.z),
        (Cp, -m2 * g * N.z),
        (O3, -m3 * g * N.z),
        (G, -H * G.ang_vel_in(N).cross(G.y)),  # the rotor's gyrostatic moment on the housing
    ]
    kd = [qi.diff() - ui for qi, ui in zip(q, u)]
    kane = me.KanesMethod(N, q_ind=q, u_ind=u, kd_eqs=kd)
    kane.kanes_equations(bodies, loads)
    qd_to_u = dict(zip([qi.diff() for qi in q], u))
    mass = kane.mass_matrix
    forcing = kane.forcing.xreplace(qd_to_u)

    # Energy (kinetic of the four bodies, without the rotor's constant axial part ½C4Ω², plus
    # potential), the wheel centre's forward speed and the platform's height (for tests and
    # read-outs).
    kinetic = sum(b.kinetic_energy(N) for b in bodies).xreplace(qd_to_u)
    height = lambda pt: pt.pos_from(C).dot(N.z) + r * W.z.dot(N.z)  # noqa: E731
    potential = g * (m1 * height(C) + m2 * height(Cp) + m3 * height(O3))
    speed = C.vel(N).xreplace(qd_to_u).dot(Y.x)

    # To plain symbols: trigonometric functions of lam, sigma = phi + alpha and beta.
    sigma = sm.Symbol("sigma", real=True)
    names = ["lam", "sigma", "beta"]
    trig = {n: (sm.Symbol("s_" + n, real=True), sm.Symbol("c_" + n, real=True)) for n in names}
    speeds = sm.symbols("w_psi w_lam w_phi w_alpha w_beta", real=True)

    def plain(e):
        e = e.xreplace(dict(zip(u, speeds)))
        e = e.subs(alpha, sigma - phi)
        e = e.xreplace({lam: sm.Symbol("lam", real=True), beta: sm.Symbol("beta", real=True)})
        for n in names:
            s, c = trig[n]
            x = sm.Symbol(n, real=True) if n != "sigma" else sigma
            e = e.xreplace({sm.sin(x): s, sm.cos(x): c})
        left = e.free_symbols - set(p.values()) - set(speeds) - {s for pair in trig.values() for s in pair}
        assert not left, f"unexpected symbols {left} in {e}"
        return e

    out = {
        "mass": [[plain(mass[i, j]) for j in range(5)] for i in range(5)],
        "forcing": [plain(forcing[i]) for i in range(5)],
        "energy": plain(kinetic + potential),
        "speed": plain(speed),
    }
    for i in range(5):
        for j in range(5):
            assert sm.expand(out["mass"][i][j] - out["mass"][j][i]) == 0
    return out, p, trig, speeds


def rust_fn(name, doc, exprs, targets, args, ret):
    """A Rust function evaluating `exprs` (with common subexpressions) into `targets`."""
    repl, red = sm.cse(exprs, symbols=sm.numbered_symbols("t"), optimizations="basic")
    lines = [f"/// {d}" for d in doc] + ["#[inline]", f"pub fn {name}({args}) -> {ret} {{"]
    lines += prelude(exprs)
    for s, e in repl:
        lines.append(f"    let {s} = {code(e)};")
    lines.append(f"    {targets(red)}")
    lines.append("}")
    return "\n".join(lines)


def code(e):
    """Rust for an f64 expression of symbols: every sum inside a product or a power in
    parentheses, integers as float literals, integer powers by `powi` (sympy's own Rust
    printer drops the parentheses of some sums that `cse` leaves inside products)."""
    if e.is_Symbol:
        return e.name
    if e.is_Integer:
        return f"{int(e)}.0"
    if e.is_Rational:
        return f"({int(e.p)}.0 / {int(e.q)}.0)"
    if e.is_Float:
        return repr(float(e))
    if e.is_Add:
        terms = [code(t) for t in e.as_ordered_terms()]
        out = terms[0]
        for t in terms[1:]:
            out += f" - {t[1:]}" if t.startswith("-") else f" + {t}"
        return out
    if e.is_Mul:
        coeff, rest = e.as_coeff_mul()
        factors = [f"({code(f)})" if f.is_Add else code(f) for f in rest]
        body = "*".join(factors)
        if coeff == 1:
            return body
        if coeff == -1:
            return "-" + body
        c = code(coeff)
        return f"{c}*{body}" if not c.startswith("-") else f"-{c[1:]}*{body}"
    if e.is_Pow:
        base = code(e.base)
        base = base if e.base.is_Symbol else f"({base})"
        if e.exp.is_Integer:
            return f"{base}.powi({int(e.exp)})"
        if e.exp == sm.Rational(1, 2):
            return f"{base}.sqrt()"
        raise ValueError(f"cannot print the power {e}")
    raise ValueError(f"cannot print {e!r}")


def lcode(e):
    """As `code`, for a generic lane type `L: Lane` (crate::simd): every operation a method
    (`a.mul(b)`, `a.add(b)`, `a.sub(b)`, `a.neg()`), constants `L::splat`. The scalar model is
    this code at `L = f64`, so that the SIMD lanes give every robot the scalar result bit for
    bit (IEEE operations in the same order, no fused multiply-add)."""
    if e.is_Symbol:
        return e.name
    if e.is_Rational or e.is_Float:
        return f"L::splat({code(e)})"
    if e.is_Add:
        terms = e.as_ordered_terms()
        out = lcode(terms[0])
        for t in terms[1:]:
            if t.could_extract_minus_sign():
                out = f"{out}.sub({lcode(-t)})"
            else:
                out = f"{out}.add({lcode(t)})"
        return out
    if e.is_Mul:
        coeff, rest = e.as_coeff_mul()
        body = lcode(rest[0])
        for f in rest[1:]:
            body = f"{body}.mul({lcode(f)})"
        if coeff == 1:
            return body
        if coeff == -1:
            return f"{body}.neg()"
        return f"L::splat({code(coeff)}).mul({body})"
    if e.is_Pow:
        base = lcode(e.base)
        if e.exp.is_Integer and 1 <= int(e.exp) <= 4:
            return f"pow{int(e.exp)}({base})"
        if e.exp.is_Integer and int(e.exp) < 0:
            return f"L::splat(1.0).div({lcode(e.base ** (-e.exp))})"
        if e.exp == sm.Rational(1, 2):
            return f"{base}.sqrt()"
        raise ValueError(f"cannot print the power {e}")
    raise ValueError(f"cannot print {e!r}")


def lane_fn(name, doc, exprs, targets, args, ret):
    """A generic lane function evaluating `exprs` (with common subexpressions) into `targets`."""
    repl, red = sm.cse(exprs, symbols=sm.numbered_symbols("t"), optimizations="basic")
    lines = [f"/// {d}" for d in doc] + ["#[inline(always)]", f"pub(crate) fn {name}<L: Lane>({args}) -> {ret} {{"]
    lines += lane_prelude(exprs)
    for s_, e in repl:
        lines.append(f"    let {s_} = {lcode(e)};")
    lines.append(f"    {targets(red)}")
    lines.append("}")
    return "\n".join(lines)


def lane_prelude(exprs):
    used = set().union(*(e.free_symbols for e in exprs))
    out = []
    for i, name in enumerate(PARAMS.split()):
        if sm.Symbol(name, real=True) in used:
            out.append(f"    let {name} = p[{i}];")
    for i, n in enumerate(TRIG_NAMES):
        if sm.Symbol(n, real=True) in used:
            out.append(f"    let {n} = k[{i}];")
    for i, n in enumerate("w_psi w_lam w_phi w_alpha w_beta".split()):
        if sm.Symbol(n, real=True) in used:
            out.append(f"    let {n} = w[{i}];")
    return out


def prelude(exprs):
    used = set().union(*(e.free_symbols for e in exprs))
    out = []
    for name in PARAMS.split():
        if sm.Symbol(name, real=True) in used:
            out.append(f"    let {name} = p.{name};")
    for n in ["lam", "sigma", "beta"]:
        for f in ("s", "c"):
            if sm.Symbol(f"{f}_{n}", real=True) in used:
                out.append(f"    let {f}_{n} = k.{f}_{n};")
    for i, n in enumerate("w_psi w_lam w_phi w_alpha w_beta".split()):
        if sm.Symbol(n, real=True) in used:
            out.append(f"    let {n} = w[{i}];")
    return out


HEADER = '''\
// @generated by env-core/derive/gyrowheel.py from Kane's equations of the gyrowheel (§5).
// Do not edit: change the script and rerun it (`python env-core/derive/gyrowheel.py`); the test
// py-bindings/tests/test_gyrowheel_derivation.py checks that this file is what it generates.
//
// `p`: the parameters (the paper's symbols), `k`: the sines and cosines of the tilt lam, the
// platform's swing sigma = phi + alpha and the precession angle beta, `w`: the generalized
// speeds (psi', lam', phi', alpha', beta').

//
// `mass_matrix_lanes` and `forcing_lanes` are generic over the SIMD lane type (one robot per
// lane, `p` the parameters in the order of `Bodies::lanes`, `k` the sines and cosines in the
// order s_lam, c_lam, s_sigma, c_sigma, s_beta, c_beta); the scalar model is their `f64`
// instance.

#![allow(non_snake_case, dead_code, clippy::all, clippy::pedantic, unused_parens)]

use super::Bodies;
use super::Trig;
use crate::simd::Lane;

#[inline(always)]
fn pow1<L: Lane>(x: L) -> L {
    x
}
#[inline(always)]
fn pow2<L: Lane>(x: L) -> L {
    x.mul(x)
}
#[inline(always)]
fn pow3<L: Lane>(x: L) -> L {
    x.mul(x).mul(x)
}
#[inline(always)]
fn pow4<L: Lane>(x: L) -> L {
    let y = x.mul(x);
    y.mul(y)
}
'''


def generate():
    out, _, _, _ = derive()
    mass_flat = [out["mass"][i][j] for i in range(5) for j in range(i, 5)]
    idx = [(i, j) for i in range(5) for j in range(i, 5)]

    def mass_targets(red):
        body = ["let mut m = [[L::splat(0.0); 5]; 5];"]
        for (i, j), e in zip(idx, red):
            body.append(f"m[{i}][{j}] = {lcode(e)};")
            if i != j:
                body.append(f"m[{j}][{i}] = m[{i}][{j}];")
        return "\n    ".join(body + ["m"])

    parts = [
        HEADER,
        lane_fn(
            "mass_matrix_lanes",
            ["The mass matrix M (symmetric, positive definite) of `M u' = F + Q`, per lane."],
            mass_flat,
            mass_targets,
            "p: &[L; 18], k: &[L; 6]",
            "[[L; 5]; 5]",
        ),
        lane_fn(
            "forcing_lanes",
            ["The forcing F of `M u' = F + Q` (gravity, the gyroscopic and the velocity terms), per lane."],
            out["forcing"],
            lambda red: "[" + ", ".join(lcode(e) for e in red) + "]",
            "p: &[L; 18], k: &[L; 6], w: &[L; 5]",
            "[L; 5]",
        ),
        rust_fn(
            "energy",
            [
                "Kinetic plus potential energy (J), without the rotor's constant axial part",
                "½C4Ω²; potential zero with every centre of mass at the ground.",
            ],
            [out["energy"]],
            lambda red: code(red[0]),
            "p: &Bodies, k: &Trig, w: &[f64; 5]",
            "f64",
        ),
        rust_fn(
            "forward_speed",
            ["The wheel centre's speed along the direction of travel (m/s)."],
            [out["speed"]],
            lambda red: code(red[0]),
            "p: &Bodies, k: &Trig, w: &[f64; 5]",
            "f64",
        ),
    ]
    return "\n\n".join(parts) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--check", action="store_true", help="compare with the checked-in file")
    args = ap.parse_args()
    text = generate()
    if args.check:
        if not OUT.exists() or OUT.read_text() != text:
            print(f"{OUT} is not what env-core/derive/gyrowheel.py generates: rerun it", file=sys.stderr)
            return 1
        print(f"{OUT.name} is up to date")
        return 0
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
