"""Hostile input, property-based (issue 16, item 3, the Python side): whatever is thrown at the
action path, the controller API or the config overrides, the answer is a wheelgym error (or
success), never a crash or another exception type, and the env goes on stepping exactly as a
twin that saw only the good calls."""

from __future__ import annotations

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402
from hypothesis.extra import numpy as hnp  # noqa: E402

import wheelgym  # noqa: E402
from wheelgym import WheelgymError  # noqa: E402

N = 3
DTYPES = st.sampled_from([np.float32, np.float64, np.float16, np.int64, np.int32, np.uint8, np.bool_, np.complex64])
SHAPES = st.one_of(st.just((N, 2)), st.just((N,)), st.just((N, 1)), hnp.array_shapes(min_dims=0, max_dims=3, max_side=5))
VALUES = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=32),
    st.integers(min_value=-(2**40), max_value=2**40),
)
SETTINGS = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
pytestmark = pytest.mark.filterwarnings("error::numpy.exceptions.ComplexWarning")


def arrays():
    return DTYPES.flatmap(lambda dt: SHAPES.flatmap(lambda sh: hnp.arrays(dt, sh, elements=VALUES.map(_cast(dt)))))


def _cast(dt):
    def f(v):
        try:
            with np.errstate(all="ignore"):
                x = np.array(v).astype(dt)
            return x.item()
        except (OverflowError, ValueError, TypeError):
            return 0

    return f


@pytest.fixture(scope="module")
def twins():
    """Two identical LineFollow batches and two CartPole batches: one gets the hostile calls."""
    made = {}
    for env_id in ("LineFollow-v0", "CartPole-v1"):
        a = wheelgym.make_vec(env_id, N, seed=5)
        b = wheelgym.make_vec(env_id, N, seed=5)
        a.reset(seed=5), b.reset(seed=5)
        made[env_id] = (a, b)
    yield made
    for a, b in made.values():
        a.close(), b.close()


def _same(a, b):
    sa, sb = a.state(), b.state()
    return all(np.array_equal(sa[k], sb[k]) for k in sa)


@SETTINGS
@given(bad=st.one_of(arrays(), st.none(), st.text(max_size=5), st.lists(VALUES, max_size=7), st.dictionaries(st.text(max_size=2), VALUES, max_size=2)))
def test_any_action_is_stepped_or_refused_with_an_action_error(twins, bad):
    for env_id, (a, b) in twins.items():
        try:
            a.step(bad)
        except WheelgymError:
            assert _same(a, b), f"{env_id}: a refused step changed the env"
        else:
            b.step(bad)  # a valid action: both step it
        good = b.baseline_actions()
        a.step(good), b.step(good)
        assert _same(a, b), env_id


@SETTINGS
@given(bad=st.one_of(arrays(), st.none(), st.text(max_size=5), st.dictionaries(st.sampled_from(["gain", "damping", "k9", ""]), VALUES, max_size=3)))
def test_any_gains_are_set_or_refused_with_nothing_set(twins, bad):
    a, b = twins["LineFollow-v0"]
    before = a.gains().copy()
    try:
        a.set_gains(bad)
    except WheelgymError:
        assert np.array_equal(a.gains(), before, equal_nan=True), "a refused set_gains changed the gains"
    else:
        assert np.isfinite(a.gains()).all()
    a.set_gains(before)
    a.step(a.baseline_actions()), b.step(b.baseline_actions())


@SETTINGS
@given(
    controller=st.sampled_from(["baseline", "ruler_law", "state_feedback", "pid", ""]),
    gains=st.one_of(st.none(), arrays()),
    episodes=st.one_of(st.integers(-3, 2), st.floats(allow_nan=True), st.none()),
    speed=st.one_of(st.none(), st.floats(allow_nan=True, allow_infinity=True, width=32)),
)
def test_any_evaluate_call_runs_or_is_refused(controller, gains, episodes, speed):
    venv = wheelgym.make_vec("LineFollow-v0", 2, seed=0, overrides={"task.time_limit": 0.05})
    try:
        e = venv.evaluate(controller, gains, episodes=episodes, speed=speed)
    except (WheelgymError, MemoryError):
        pass
    else:
        assert e.returns.shape[0] == 2 and np.isfinite(e.returns).all()
    venv.reset(seed=0)
    venv.step(venv.baseline_actions())
    venv.close()


KEYS = st.sampled_from(["robot.platform_mass", "motor.resistance", "task.time_limit", "ruler[0].distance", "course.kind",
                        "nope.key", "robot", "ruler[5].distance", "start.lateral_offset", "baseline.gain"])
OVERRIDE_VALUES = st.one_of(VALUES, st.text(max_size=6), st.booleans(), st.none(), st.lists(VALUES, max_size=3),
                            st.fixed_dictionaries({"uniform": st.lists(VALUES, min_size=0, max_size=3)}))


@settings(max_examples=60, deadline=None)
@given(overrides=st.dictionaries(KEYS, OVERRIDE_VALUES, max_size=3))
def test_any_overrides_build_or_are_a_config_error(overrides):
    try:
        venv = wheelgym.make_vec("LineFollow-v0", 2, overrides=overrides)
    except WheelgymError:
        return
    obs, _ = venv.reset(seed=0)
    assert np.isfinite(obs).all()
    venv.step(venv.baseline_actions())
    venv.close()
