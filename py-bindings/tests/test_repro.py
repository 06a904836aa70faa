"""python -m wheelgym repro: every check passes, the report and the figures are written, a
section alone, bad input (the quick run is what CI runs)."""

from __future__ import annotations

import pytest

from wheelgym import ConfigError, repro
from wheelgym.__main__ import main


def test_the_quick_run_passes_and_writes_the_report(tmp_path, capsys):
    assert main(["repro", "--quick", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "checks pass" in out and "FAIL" not in out
    report = (tmp_path / "report.md").read_text()
    for sec in repro.SECTIONS:
        assert f"| {sec} |" in report
    for fig in ("fig2_2_tricycle.png", "fig2_5_6_reduced.png", "fig2_7_stability.png", "fig2_8_12_attractors.png",
                "bifurcation_2_37.png", "fig3_2_3_program.png", "feedforward_line_follow.png",
                "gyrowheel_5_6_nonlinear.png"):
        assert (tmp_path / fig).stat().st_size > 10_000, fig
        assert f"({fig})" in report, fig


def test_every_item_of_the_issue_has_its_checks():
    # The coverage the paper's reproduction promises, by the quantities' words.
    text = " ".join(r["quantity"] + " " + r["equation"] for r in repro.checks(None, quick=True))
    for words in ("(2.16)", "(2.34)", "(2.36)", "bifurcation", "R_A", "(2.42)–(2.45)", "(2.46)", "Lyapunov exponents",
                  "(2.53)", "(2.56)", "psi(t1)", "gear ratio", "beyond 24 V", "LineFollow", "(4.11)", "(4.14)",
                  "curvature jump", "z*", "straight run", "critical ruler distance h_B", "virtual ruler", "(5.5)",
                  "(5.6)", "nonlinear model", "(5.8)", "(5.9)", "(5.10)", "(2.38)", "(2.39)", "(2.55)"):
        assert words in text, words


def test_one_section_and_the_checks_as_data(tmp_path):
    rows = repro.checks("2.4")
    assert rows and all(r["section"] == "2.4" and r["passed"] for r in rows)
    # The printed (2.56) is off; the corrected value is the reference the simulator matches.
    h1 = next(r for r in rows if r["quantity"].endswith("(0.1, 1, 1): h1"))
    assert float(h1["paper"]) == 0.079744 and float(h1["reference"]) == 0.114922
    assert abs(float(h1["simulated"]) - 0.114922) < 5e-7
    assert main(["repro", "--only", "5", "--no-plots", "--out", str(tmp_path)]) == 0
    assert "| 2.1 |" not in (tmp_path / "report.md").read_text()


def test_the_report_can_go_anywhere_with_its_figures_beside(tmp_path):
    assert main(["repro", "--quick", "--only", "2.1", "--out", str(tmp_path), "--report", "paper.md",
                 "--figures-dir", "img"]) == 0
    text = (tmp_path / "paper.md").read_text()
    assert "(img/fig2_2_tricycle.png)" in text and (tmp_path / "img" / "fig2_2_tricycle.png").exists()


def test_an_unknown_section_is_refused():
    with pytest.raises(ConfigError, match="unknown section"):
        repro.checks("7")
    with pytest.raises(SystemExit):
        main(["repro", "--only", "7"])
