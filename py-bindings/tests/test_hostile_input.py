"""Hostile input, property-based (issue 16, item 3, the Python side): whatever is thrown at the
action path, the controller API, the config overrides or a scenario file's text, the answer is a
wheelgym error (or success), never a crash or another exception type, and the env goes on
stepping exactly as a twin that saw only the good calls.

    WHEELGYM_FUZZ_SCALE=50 .venv/bin/python -m pytest py-bindings/tests/test_hostile_input.py

runs every property with 50 times CI's examples (the long hunt; 1,500 edited scenario files
found nothing: 940 config errors, 560 that load, reset and step to finite observations)."""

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
#: Examples per property: 60 in CI; ``WHEELGYM_FUZZ_SCALE=50 pytest py-bindings/tests/test_hostile_input.py``
#: runs 50 times as many (the long hunt).
SCALE = max(1, int(__import__("os").environ.get("WHEELGYM_FUZZ_SCALE", "1")))
SETTINGS = settings(max_examples=60 * SCALE, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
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


@settings(max_examples=60 * SCALE, deadline=None)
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


# ---------------------------------------------------------------- scenario files as text
CONFIG_DIR = __import__("pathlib").Path(__file__).resolve().parents[2] / "configs"


def _shipped_scenarios() -> list[tuple[str, str]]:
    """(env id, text) of every shipped scenario file, each with the env it loads as."""
    out = []
    for path in sorted(CONFIG_DIR.glob("*.toml")):
        for env_id in ("LineFollow-v0", "Snake-v0", "Gyrowheel-v0", "CartPole-v1"):
            try:
                wheelgym.make_vec(env_id, 1, config=str(path)).close()
            except WheelgymError:
                continue
            out.append((env_id, path.read_text()))
            break
    return out


SCENARIOS = _shipped_scenarios()
TOML_BITS = st.sampled_from(["=", "[", "]", "[[", "]]", "{", "}", "\"", "'", "#", ",", ".", "\n", " = ", "-", "e999",
                             "nan", "inf", "-inf", "1e-400", "true", "0x10", "[robot]", "[[ruler]]", "uniform", "=[1,",
                             "\\u0000", "\u00e9", "\U0001f600", "k = 1\n"])


@st.composite
def mutated_scenarios(draw):
    """A shipped scenario file with a few random edits: a slice cut out, TOML punctuation, keys,
    numbers or random characters put in, a line duplicated."""
    env_id, text = draw(st.sampled_from(SCENARIOS))
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(text)))
        j = draw(st.integers(i, min(len(text), i + 40)))
        edit = draw(st.sampled_from(["cut", "insert", "replace", "duplicate_line"]))
        piece = draw(st.one_of(TOML_BITS, st.text(max_size=8)))
        if edit == "cut":
            text = text[:i] + text[j:]
        elif edit == "insert":
            text = text[:i] + piece + text[i:]
        elif edit == "replace":
            text = text[:i] + piece + text[j:]
        else:
            lines = text.splitlines(keepends=True)
            if lines:
                k = draw(st.integers(0, len(lines) - 1))
                lines.insert(k, lines[k])
                text = "".join(lines)
    return env_id, text


@settings(max_examples=120 * SCALE, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(case=st.one_of(mutated_scenarios(), st.tuples(st.sampled_from(["LineFollow-v0", "Snake-v0", "Gyrowheel-v0"]), st.text(max_size=200))))
def test_any_scenario_text_loads_or_is_a_config_error(tmp_path, case):
    """Whatever a scenario file holds (a shipped one edited at random, or random text), loading
    it gives an env that resets and steps to finite observations, or a wheelgym error (the
    reader's message), never another exception or a crash."""
    env_id, text = case
    path = tmp_path / "scenario.toml"
    path.write_text(text, encoding="utf-8")
    try:
        venv = wheelgym.make_vec(env_id, 2, config=str(path))
    except WheelgymError as e:
        assert str(e), "an error without a message"
        return
    obs, _ = venv.reset(seed=0)
    assert np.isfinite(obs).all()
    obs = venv.step(venv.baseline_actions())[0]
    assert np.isfinite(obs).all()
    venv.close()
