"""The one vector check (check_vector), the scalar check and short quotations of values."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from taskprio.interface import CommandError
from taskprio.validation import MAX_QUOTE, check_scalar, check_vector, short_repr

NAMES = ("x", "y", "theta")


def test_a_finite_float_vector_passes_unchanged_and_uncopied():
    q = np.array([0.0, -1.5, 1e300])
    assert check_vector("q", q, 3) is q
    out = check_vector("q", [1, 2, 3], 3)
    assert out.dtype == np.float64 and out.tolist() == [1.0, 2.0, 3.0]
    # finite values whose sum overflows still pass (the slow path checks each entry)
    huge = np.array([1.7e308, 1.7e308, 0.0])
    np.testing.assert_array_equal(check_vector("q", huge, 3), huge)
    # other dtypes and byte orders are converted
    assert check_vector("q", np.ones(3, dtype=np.float32), 3).dtype == np.float64
    assert check_vector("q", np.ones(3, dtype=">f8"), 3).tolist() == [1.0, 1.0, 1.0]


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ([0.0, math.nan, 0.0], r"^q has non-finite entries \['y'\]: \[0.0, nan, 0.0\]$"),
        (np.array([math.inf, 0.0, -math.inf]), r"non-finite entries \['x', 'theta'\]"),
        (np.zeros(2), r"^q must have shape \(3,\), got shape \(2,\): \[0.0, 0.0\]$"),
        (np.zeros(6), r"shape \(6,\)"),
        (np.zeros(8), r"shape \(8,\)"),
        (np.zeros(17), r"got shape \(17,\)"),
        (np.zeros((1, 3)), r"got shape \(1, 3\)"),
        (np.zeros((3, 3)), r"got shape \(3, 3\)"),
        (5.0, r"got shape \(\)"),
        ("abc", r"^q must be 3 numbers, got 'abc'$"),
        (["1", "2", "3"], "must be 3 numbers"),
        (None, r"^q must be 3 numbers, got None$"),
        ([1j, 0, 0], "must be 3 numbers"),
        ([1, [2, 3], 4], "must be 3 numbers"),
        ({"x": 1}, "must be 3 numbers"),
        ([10**400, 0, 0], "must be 3 numbers"),
    ],
)
def test_bad_vectors_raise_naming_the_quantity(value, message):
    with pytest.raises(ValueError, match=message):
        check_vector("q", value, 3, NAMES)


def test_the_caller_chooses_the_error_class():
    with pytest.raises(CommandError, match="arm command"):
        check_vector("arm command", [0, 0], 4, error=CommandError)


@pytest.mark.parametrize("value", [True, None, "1.5", b"1", np.array([1.0]), [1.0], math.nan,
                                   -math.inf, 10**400, object()])
def test_bad_scalars_raise(value):
    with pytest.raises(ValueError, match=r"^dt must be"):
        check_scalar("dt", value)


def test_good_scalars():
    assert check_scalar("dt", 0.5) == 0.5
    assert check_scalar("dt", 2) == 2.0 and type(check_scalar("dt", 2)) is float
    assert check_scalar("dt", np.float32(0.25)) == 0.25
    assert check_scalar("dt", np.array(3.0)) == 3.0
    assert check_scalar("dt", -1e308) == -1e308


def test_error_about_a_50_mb_array_is_one_short_line():
    big = np.full(50 * 1024 * 1024 // 8, math.nan)  # 50 MB
    with pytest.raises(ValueError) as info:
        check_vector("configuration q", big, 7)
    message = str(info.value)
    assert "\n" not in message
    assert len(message) < 200
    assert "shape (6553600,)" in message
    with pytest.raises(ValueError) as info:
        check_vector("configuration q", big.tolist(), 7)  # the same as a Python list
    assert len(str(info.value)) < 200
    with pytest.raises(ValueError) as info:
        check_scalar("dt", "x" * 10**7)
    assert len(str(info.value)) < 200


@settings(max_examples=150, deadline=None)
@given(st.one_of(
    st.lists(st.floats(allow_nan=True), max_size=40),
    st.text(max_size=500),
    st.dictionaries(st.text(max_size=20), st.integers(), max_size=30),
    st.integers(),
    st.binary(max_size=500),
))
def test_short_repr_never_exceeds_its_limit(value):
    assert len(short_repr(value)) <= MAX_QUOTE
    assert len(short_repr(np.asarray(value) if isinstance(value, list) else value, 40)) <= 40


@settings(max_examples=200, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=0, max_size=9))
def test_check_vector_accepts_exactly_the_finite_vectors_of_the_right_size(values):
    ok = len(values) == 3 and all(math.isfinite(v) for v in values)
    try:
        out = check_vector("q", values, 3)
    except ValueError as exc:
        assert not ok
        assert str(exc).startswith("q ")
    else:
        assert ok
        assert out.tolist() == values


def _huge_inputs():
    from taskprio import TaskPriority
    from taskprio.kinematics import DHChain, integrate_unicycle
    from taskprio.robots import swiftpro, turtlebot_swiftpro
    from taskprio.tasks import JointPositionTask, ObstacleTask, PositionTask

    robot, arm = turtlebot_swiftpro(), swiftpro()
    big = np.full(2 * 10**6, math.nan)  # 16 MB
    text = "x" * 10**6
    return {
        "robot q": lambda: robot.ee_position(big),
        "arm integrate": lambda: arm.integrate(np.zeros(4), big, 0.1),
        "dt": lambda: arm.integrate(np.zeros(4), np.zeros(4), big),
        "point": lambda: robot.point_position(np.zeros(7), text),
        "joint": lambda: JointPositionTask(text, 0.0).compute_error(
            __import__("taskprio").Configuration(robot, np.zeros(7))),
        "target": lambda: PositionTask(big),
        "gain": lambda: PositionTask([0, 0, 0], gain=big),
        "centre": lambda: ObstacleTask(big, 0.3, 0.4),
        "shape": lambda: ObstacleTask([0, 0, 0], 0.3, 0.4, shape=text),
        "tasks": lambda: TaskPriority(robot, [big]),
        "weights": lambda: TaskPriority(robot, [], weights=big),
        "max_velocity": lambda: TaskPriority(robot, [], max_velocity=big),
        "method": lambda: integrate_unicycle([0, 0, 0], 0.0, 0.0, 0.1, text),
        "dh": lambda: DHChain(d=tuple(big[:1000]), theta=(0.0,) * 1000, a=(0.0,) * 1000,
                              alpha=(0.0,) * 1000, revolute=(True,) * 1000),
    }


@pytest.mark.parametrize("case", sorted(_huge_inputs()))
def test_errors_about_huge_values_in_every_layer_are_one_short_line(case):
    with pytest.raises(ValueError) as info:
        _huge_inputs()[case]()
    message = str(info.value)
    assert "\n" not in message and len(message) < 300, message[:400]
