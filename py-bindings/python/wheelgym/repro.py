"""The paper, reproduced: ``python -m wheelgym repro [--quick] [--only SECTION] [--out DIR]``.

Each analytic result of the paper is a check: what the paper prints, the digest's corrected or
computed value (the reference), and what the simulator's models give, with a pass/fail against
a stated tolerance. The checks are ``env_core::repro`` (Rust; its tests run them too). This
module prints the table, redraws the paper's figures from the simulator and writes a Markdown
report. The exit status is 1 if any check fails.

Sections:
- §2.1: the tricycle's singular points and phase portrait (2.16);
- §2.3: the scales (2.34), the steady motion (2.36), the equilibria and their stability
  (2.37)–(2.45) on a grid, the bounded solutions (2.46)–(2.47), the attractors of figs.
  2.8–2.12 with their Lyapunov exponents, the bifurcation at α = −ν and the circle it leads to;
- §2.4: the critical ruler positions (2.56), the controllability determinant (2.53), the
  proposed robot's lateral linearization against (2.51);
- §3: program motion (3.2)–(3.6), the voltage and gear-ratio tables, and LineFollow driven
  open loop by the program;
- §4: the fix (4.11), dead reckoning against (4.14)–(4.15), one beacon's unobservable z*, the
  beacon mapping of §4.1, the spline's curvature jumps, the ruler law's closed loop;
- §5: (5.5), (5.6) (also in the nonlinear model), (5.9), (5.10).

``--quick`` (CI) runs the statistical and long-run checks shorter than the full run: 100
beacon fields instead of 1000, Lyapunov exponents over 1500 time units instead of 4000, the
stability grid at 41 values of α instead of 161.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from . import _native

SECTIONS = ("2.1", "2.3", "2.4", "3", "4", "5")


def checks(section: str | None = None, quick: bool = True) -> list[dict[str, Any]]:
    """The checks of ``section`` (all when None): dicts of ``section``, ``equation``,
    ``quantity``, ``paper``, ``reference``, ``simulated``, ``tolerance``, ``passed``. An
    unknown section is a :class:`wheelgym.ConfigError`."""
    return _native.repro_checks(section, quick)


def table(rows: list[dict[str, Any]]) -> str:
    """The checks as a Markdown table."""
    lines = ["| § | equation | quantity | paper | reference | simulated | tolerance | |",
             "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        mark = "pass" if r["passed"] else "**FAIL**"
        lines.append(f"| {r['section']} | {r['equation']} | {r['quantity']} | {r['paper']} | {r['reference']} | "
                     f"{r['simulated']} | {r['tolerance']} | {mark} |")
    return "\n".join(lines)


def figures(out: Path, section: str | None, quick: bool = True) -> list[tuple[str, str, str]]:
    """Redraws the paper's figures of ``section`` into ``out``: (file, caption, equations)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    made = []
    if section in (None, "2.1"):
        from . import tricycle

        ax = tricycle.phase_portrait()
        made.append(_save(ax.figure, out, "fig2_2_tricycle.png", "Fig. 2.2: the phase portrait of (2.16) on the torus",
                          "(2.13)–(2.16)"))
    if section in (None, "2.3"):
        from . import paper

        made += _reduced_figures(out, plt)
        sets = [("2.8", 0.69, 1.51, -1.5), ("2.9", 0.53, 2.2, -1.98), ("2.10", 0.2, 11.2, -5.3),
                ("2.11", 0.7, 3.5, -5.3), ("2.12", 0.5, 8.0, -16.3)]
        fig, grid = plt.subplots(2, 5, figsize=(20, 8))
        for ax, below, (name, tau, nu, alpha) in zip(grid[0], grid[1], sets):
            start = [alpha + 0.1, 0.1, 0.0, 0.0]
            _, xi = paper.free_motion(tau, nu, alpha, start, 1300.0 if quick else 2300.0, every=0.02)
            tail = xi[-(300 * 50):]  # the last 300 time units
            l1, l2 = paper.lyapunov_exponents(tau, nu, alpha, start, 500.0, 1500.0 if quick else 4000.0)
            ax.plot(tail[:, 0], tail[:, 1], lw=0.4)
            ax.set_title(f"fig. {name}: (τ, ν, α) = ({tau}, {nu}, {alpha})\nλ1 = {l1:.4f}, λ2 = {l2:.4f}", fontsize=9)
            ax.set_xlabel("ξ1 (speed)")
            _, path = paper.path_of_a(tau, nu, alpha, start, 150.0, every=0.02)
            below.plot(path[:, 0], path[:, 1], lw=0.5, color="C1")
            below.set_aspect("equal", adjustable="datalim")
            below.set_xlabel("x (m)")
            below.set_title("A's path over 150 time units (the robot realizing (τ, ν))", fontsize=8)
        grid[0][0].set_ylabel("ξ2 (yaw rate)")
        grid[1][0].set_ylabel("y (m)")
        made.append(_save(fig, out, "fig2_8_12_attractors.png",
                          "Figs. 2.8–2.12: the attractors of (2.35), the last 300 time units, with the two largest "
                          "Lyapunov exponents, and the paths of A", "(2.35), (2.40)–(2.47)"))
        tau, nu = 0.1, 1.0
        alphas = np.linspace(-3.0, 0.0, 31 if quick else 121)
        ends = [abs(paper.free_motion(tau, nu, a, [a, 0.05, 0, 0], 400.0, every=400.0)[1][-1, 1]) for a in alphas]
        fine = np.linspace(-3.0, -nu, 200)
        fig, ax = plt.subplots(figsize=(6, 4))
        ax.plot(fine, np.sqrt(-fine - nu), "k-", lw=1, label="(2.37): |ξ2| = √(−α−ν)")
        ax.plot([-nu, 0.0], [0, 0], "k-", lw=1)
        ax.plot(alphas, ends, "o", ms=4, label="simulated: |ξ2| after 400 time units")
        ax.axvline(-nu, color="grey", ls=":", lw=0.8)
        ax.set_xlabel("α")
        ax.set_ylabel("|ξ2| (yaw rate)")
        ax.set_title("The bifurcation at α = −ν, (τ, ν) = (0.1, 1)")
        ax.legend(fontsize=8)
        made.append(_save(fig, out, "bifurcation_2_37.png",
                          "The bifurcation at α = −ν: straight motion (2.36) above it, the circles (2.37) below it",
                          "(2.36)–(2.39)"))
    if section in (None, "3"):
        from . import program

        fig, axes = plt.subplots(1, 3, figsize=(15, 4))
        for psi0 in (0.0, 0.5, 1.0):
            run = program.two_quarter_circles(0.2, psi0, samples=4001)
            axes[0].plot(run["t"], run["heading"], label=f"ψ0 = {psi0}")
            axes[1].plot(run["t"], run["voltage_right"], label=f"ψ0 = {psi0}")
            axes[2].plot(run["t"], run["voltage_left"], label=f"ψ0 = {psi0}")
        for ax, title in zip(axes, ["Fig. 3.2: heading ψ (rad)", "Fig. 3.3a: U1 (V)", "Fig. 3.3b: U2 (V)"]):
            ax.set_title(title)
            ax.set_xlabel("t (s)")
            ax.legend(fontsize=8)
        made.append(_save(fig, out, "fig3_2_3_program.png",
                          "Figs. 3.2–3.3: the heading and the voltages along (3.4), h = 0.2 m", "(3.2)–(3.6), (2.28)"))
        made.append(_feedforward_figure(out, plt))
    if section in (None, "5"):
        made.append(_gyrowheel_figure(out, plt))
    return made


def _save(fig, out: Path, name: str, caption: str, equations: str) -> tuple[str, str, str]:
    """Writes ``fig`` to ``out/name`` and closes it; the report's ``(file, caption, equations)``."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(out / name, dpi=90)
    plt.close(fig)
    return name, caption, equations


def _reduced_figures(out: Path, plt) -> list[tuple[str, str, str]]:
    """Figs. 2.5–2.6 (the reduced model (2.38) either side of α = −ν) and fig. 2.7 (the
    stability regions of (2.36) and (2.37)), from runs and eigenvalues of the simulator."""
    from . import paper

    made = []
    nu = 1.0
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    for ax, (name, alpha) in zip(axes, [("2.5", -0.5), ("2.6", -2.0)]):
        for x1 in np.linspace(-3.5, 1.5, 11):
            for x2 in (-2.0, -1.0, -0.3, 0.3, 1.0, 2.0):
                _, xi = paper.free_motion(0.0, nu, alpha, [x1, x2, 0, 0], 15.0, every=0.02)
                ax.plot(xi[:, 0], xi[:, 1], lw=0.5, color="C0")
        ax.plot([alpha], [0], "ko" if alpha > -nu else "kx", ms=6)
        if alpha < -nu:
            w = np.sqrt(-alpha - nu)
            ax.plot([-nu, -nu], [w, -w], "ro", ms=6)
        ax.set_xlim(-3.5, 1.5)
        ax.set_ylim(-2.2, 2.2)
        ax.set_xlabel("ξ1 (speed)")
        ax.set_ylabel("ξ2 (yaw rate)")
        ax.set_title(f"fig. {name}: (2.38), ν = {nu}, α = {alpha}")
    made.append(_save(fig, out, "fig2_5_6_reduced.png",
                      "Figs. 2.5–2.6: the reduced model (2.38), a stable node (2.36) for α > −ν; "
                      "a saddle and two stable foci (2.39) for α < −ν", "(2.38), (2.39)"))
    taus = np.linspace(0.01, 1.5, 150)
    alphas = np.linspace(-12.0, 3.0, 151)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    a = paper.stability_abscissa(taus, 2.0, alphas)
    axes[0].contourf(taus, alphas, a < 0, levels=[0.5, 1.5], colors=["C2"], alpha=0.5)
    axes[0].plot(taus, -1 / taus, "k--", lw=0.8, label="α = −1/τ (2.41)")
    axes[0].axhline(-2.0, color="k", ls=":", lw=0.8, label="α = −ν (2.41)")
    axes[0].set_ylim(alphas[0], alphas[-1])
    axes[0].set_title("fig. 2.7 a: (2.36) stable (shaded), ν = 2")
    for nu_k, color in [(0.5, "C0"), (1.0, "C1"), (2.0, "C2"), (4.0, "C3")]:
        c = paper.stability_abscissa(taus, nu_k, alphas, circling=True)
        axes[1].contour(taus, alphas, np.nan_to_num(c, nan=1.0), levels=[0.0], colors=[color])
        axes[1].plot([], [], color=color, label=f"ν = {nu_k}")
    axes[1].set_title("fig. 2.7 b: where (2.37) turns stable (eigenvalues)")
    for ax in axes:
        ax.set_xlabel("τ")
        ax.set_ylabel("α")
        ax.legend(fontsize=8)
    made.append(_save(fig, out, "fig2_7_stability.png",
                      "Fig. 2.7: the stability regions of (2.36) and (2.37) from the numerical eigenvalues of (2.35)",
                      "(2.40)–(2.45)"))
    return made


def _gyrowheel_figure(out: Path, plt) -> tuple[str, str, str]:
    """The corrected bound (5.6) in the nonlinear model: the tilt after a push, 3 % either side."""
    from . import paper

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, (omega, bound) in zip(axes, [(0.0, 32.29184), (4.0, 18.46287)]):
        for k5, style in [(0.97 * bound, "C3"), (1.03 * bound, "C2")]:
            t, tilt = paper.gyrowheel_tilt(omega, 0.5, k5, t_end=20.0)
            ax.plot(t, tilt, color=style, lw=0.8, label=f"k5 = {k5:.2f} ({k5 / bound:.2f} × bound)")
        ax.set_ylim(-0.12, 0.12)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("tilt (rad)")
        ax.set_title(f"ω = {omega} rad/s: the corrected (5.6) bound {bound:.2f} N m/rad")
        ax.legend(fontsize=8)
    return _save(fig, out, "gyrowheel_5_6_nonlinear.png",
                 "§5: the β-loop in the nonlinear model after a push, 3 % either side of the corrected bound (5.6)",
                 "(5.5), (5.6)")


def _feedforward_figure(out: Path, plt) -> tuple[str, str, str]:
    """LineFollow driven open loop by the program: M's distance from the oval over a lap, for
    the reduced and the full model, and the actions."""
    from . import make_vec, program

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(12, 4))
    steps = int(round((6 + 2 * np.pi) / 0.01))
    for model in ("reduced", "full"):
        v = make_vec("LineFollow-v0", num_envs=1, seed=0, overrides={
            "motor.model": model, "start.speed": 1.0, "task.terminate_on_line_lost": False})
        v.reset(seed=0)
        a = program.feedforward(v, 1.0, steps)
        dist = []
        for row in a:
            v.step(row[None])
            st = v.state()
            mx, my = st["x"][0] + 0.15 * np.cos(st["heading"][0]), st["y"][0] + 0.15 * np.sin(st["heading"][0])
            on_straight = 0 <= mx <= 3
            dist.append(min(abs(my), abs(my - 2)) if on_straight
                        else abs(np.hypot(mx - 3 if mx > 3 else mx, my - 1) - 1))
        v.close()
        t = 0.01 * np.arange(1, steps + 1)
        ax1.semilogy(t, np.maximum(dist, 1e-9), lw=0.8, label=f"{model} model")
        if model == "reduced":
            ax2.plot(t, 24 * a[:, 0], lw=0.8, label="U1 (right)")
            ax2.plot(t, 24 * a[:, 1], lw=0.8, label="U2 (left)")
    ax1.set_xlabel("t (s)")
    ax1.set_ylabel("M's distance from the line (m)")
    ax1.set_title("LineFollow, the oval at 1 m/s, open loop")
    ax1.legend(fontsize=8)
    ax2.set_xlabel("t (s)")
    ax2.set_ylabel("V")
    ax2.set_title("the program's voltages, per 10 ms period")
    ax2.legend(fontsize=8)
    return _save(fig, out, "feedforward_line_follow.png",
                 "§3 in LineFollow: the program's voltages drive ruler 0's centre M around the oval open loop",
                 "(3.2), (3.3), (2.28)")


def run(quick: bool = True, only: str | None = None, out: str | Path = "out/repro", plots: bool = True,
        report: str = "report.md", figures_dir: str = ".") -> int:
    """Runs the checks, prints the table, writes ``out/<report>`` with the figures in
    ``out/<figures_dir>``; returns the exit status (0 when every check passes)."""
    t0 = time.perf_counter()
    rows = checks(only, quick)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / figures_dir).mkdir(parents=True, exist_ok=True)
    made = figures(out / figures_dir, only, quick) if plots else []
    failed = [r for r in rows if not r["passed"]]
    wall = time.perf_counter() - t0
    summary = f"{len(rows) - len(failed)} of {len(rows)} checks pass ({'quick' if quick else 'full'} run, {wall:.1f} s)"
    print(table(rows))
    print(summary)
    lines = ["# The paper, reproduced", "",
              "Yu. G. Martynenko, *Motion control of mobile wheeled robots* (2005), against the digest's corrected "
              "forms and wheelgym's models. Generated by `python -m wheelgym repro"
              + (" --quick" if quick else "") + (f" --only {only}" if only else "") + "`.", "",
              summary, "", table(rows), ""]
    for f, caption, eqs in made:
        link = f if figures_dir == "." else f"{figures_dir}/{f}"
        lines += [f"## {caption}", "", f"Checks {eqs}.", "", f"![{caption}]({link})", ""]
    (out / report).write_text("\n".join(lines))
    print(f"wrote {out / report}")
    return 1 if failed else 0
