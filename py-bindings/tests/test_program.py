"""Program motion of §3 from Python (wheelgym.program) against the digest's §3.E."""

from __future__ import annotations

import numpy as np
import pytest

from wheelgym import ConfigError, program


def at_t1(run, key):
    i = np.flatnonzero(run["t"] == run["t1"])
    assert len(i) == 2  # t1 before and after the corner
    return run[key][i[0]], run[key][i[1]]


def test_the_jumps_at_t1_are_the_digests():
    run = program.two_quarter_circles(h=0.2, psi0=0.0)
    v, w = at_t1(run, "speed"), at_t1(run, "yaw_rate")
    assert abs(v[0] - 0.979814) < 5e-7 and abs(v[1] - v[0]) < 1e-14
    assert abs(w[0] - 0.999559) < 5e-7 and abs(w[1] - w[0]) < 1e-14
    dv, dw = at_t1(run, "speed_rate"), at_t1(run, "yaw_acceleration")
    assert abs(dv[1] - 0.3997) < 5e-5 and abs(dw[1] + 9.7960) < 5e-5
    ud, us = at_t1(run, "voltage_difference"), at_t1(run, "voltage_sum")
    assert abs(ud[1] - ud[0] + 2.105) < 5e-4 and abs(us[1] - us[0] - 0.550) < 5e-4
    np.testing.assert_allclose(run["heading"][-1], 0.20118, atol=5e-6)


@pytest.mark.parametrize("h, psi0, start, peak", [
    (0.1, 1.0, (5.32, 24.51), 24.51), (0.1, 0.0, (12.47, 10.33), 13.05), (0.2, 1.0, (3.98, 16.02), 16.02),
])
def test_the_voltages_are_the_digests_table(h, psi0, start, peak):
    run = program.two_quarter_circles(h=h, psi0=psi0, samples=20001)
    assert abs(run["voltage_right"][0] - start[0]) <= 0.0051 and abs(run["voltage_left"][0] - start[1]) <= 0.0051
    assert abs(program.max_voltage(run) - peak) <= 0.0051
    # The digest's point: at h = 0.1, psi0 = 1 the program needs more than the 24 V battery.
    assert (program.max_voltage(run) > run["battery_voltage"]) == (peak > 24)


def test_a_larger_gear_ratio_needs_more_voltage():
    peaks = [program.max_voltage(program.two_quarter_circles(0.2, 0.0, robot={"gear_ratio": n}, samples=20001))
             for n in (19, 30, 36, 45)]
    np.testing.assert_allclose(peaks, [12.88, 20.55, 24.72, 30.95], atol=0.0051)


def test_the_path_is_the_papers_and_bad_input_is_a_config_error(tmp_path):
    run = program.two_quarter_circles(0.2)
    np.testing.assert_allclose([run["xm"][-1], run["ym"][-1]], [2.0, 2.0], atol=1e-12)
    for kw, word in [({"h": 1.5}, "h must be"), ({"h": 0.2, "robot": {"wheels": 3}}, "unknown parameter"),
                     ({"h": 0.2, "speed": -1.0}, "speed")]:
        with pytest.raises(ConfigError, match=word):
            program.two_quarter_circles(**kw)
    import matplotlib

    matplotlib.use("Agg")
    axes = program.plot(run)
    axes[0].figure.savefig(tmp_path / "program.png")
