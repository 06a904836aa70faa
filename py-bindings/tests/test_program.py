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


def _lap_env(model: str, n: int = 2):
    import wheelgym

    v = wheelgym.make_vec("LineFollow-v0", num_envs=n, seed=0, overrides={
        "motor.model": model, "start.speed": 1.0, "task.terminate_on_line_lost": False})
    v.reset(seed=0)
    return v


@pytest.mark.parametrize("model, within", [("reduced", 3e-5), ("full", 2e-4)])
def test_the_feedforward_drives_the_ruler_centre_along_the_oval_open_loop(model, within):
    # §3 as a controller: one lap of the default oval (two 3 m straights, two 1 m arcs) at
    # 1 m/s under the program's actions alone; M is ruler 0's centre, 0.15 m ahead of A.
    v = _lap_env(model)
    steps = int(round((6 + 2 * np.pi) / 0.01))
    a = program.feedforward(v, 1.0, steps)
    assert a.shape == (steps, 2) and a.dtype == np.float32
    assert np.all(np.abs(a) <= 1)
    worst = 0.0
    for row in a:
        v.step(np.repeat(row[None], 2, axis=0))
        s = v.state()
        mx, my = s["x"] + 0.15 * np.cos(s["heading"]), s["y"] + 0.15 * np.sin(s["heading"])
        # The oval: straights y = 0 and y = 2 for 0 <= x <= 3, arcs of radius 1 about (3, 1), (0, 1).
        d = np.where((mx >= 0) & (mx <= 3), np.minimum(np.abs(my), np.abs(my - 2)),
                     np.abs(np.hypot(np.where(mx > 3, mx - 3, mx), my - 1) - 1))
        worst = max(worst, float(d.max()))
    assert worst < within, worst
    v.close()


def test_the_feedforward_refuses_what_it_cannot_do():
    import wheelgym

    v = wheelgym.make_vec("LineFollow-v0", num_envs=1, seed=0)
    v.reset(seed=0)
    with pytest.raises(ConfigError, match="start.speed"):
        program.feedforward(v, 1.0)  # the env is at rest
    v.close()
    v = _lap_env("reduced", 1)
    with pytest.raises(ConfigError, match="out of range"):
        program.feedforward(v, 1.0, 10, env=3)
    with pytest.raises(ConfigError, match="speed must be"):
        program.feedforward(v, -1.0, 10)
    with pytest.raises(ConfigError, match="no program motion"):
        c = wheelgym.make_vec("CartPole-v1", num_envs=1, seed=0)
        c.reset(seed=0)
        program.feedforward(c, 1.0, 10)
    with pytest.raises(ConfigError, match="needs a wheelgym env"):
        program.feedforward(object(), 1.0, 10)
    # The env still steps after the refusals.
    v.step(program.feedforward(v, 1.0, 5)[:1])
    v.close()
