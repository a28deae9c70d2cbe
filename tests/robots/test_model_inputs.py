"""Bad and extreme inputs to both robot models and the kinematics functions: every call
returns finite output of the documented shape or raises ValueError naming the quantity."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from taskprio.kinematics import (
    DHChain,
    angle_difference,
    arm_ee_jacobian,
    arm_ee_position,
    arm_link_positions,
    arm_reach,
    integrate_unicycle,
    wrap_angle,
)
from taskprio.robots import swiftpro, turtlebot_swiftpro

WHOLE, ARM = turtlebot_swiftpro(), swiftpro()
MODELS = {"whole": WHOLE, "arm": ARM}

#: Public calls of a model taking q, and the shape of their result.
CALLS = {
    "ee_position": (lambda m, q: m.ee_position(q), (3,)),
    "ee_yaw": (lambda m, q: np.array(m.ee_yaw(q)), ()),
    "jacobian": (lambda m, q: m.jacobian(q), None),
    "ee_pose": (lambda m, q: m.ee_pose(q), (4, 4)),
    "link_positions": (lambda m, q: m.link_positions(q), None),
    "point_position": (lambda m, q: m.point_position(q, "base"), (3,)),
    "point_jacobian": (lambda m, q: m.point_jacobian(q, "ee"), None),
    "integrate": (lambda m, q: m.integrate(q, np.zeros(m.nv), 0.01), None),
}

EXTREMES = [0.0, -0.0, 5e-324, -5e-324, 1e-300, 1e-150, 1.0, -1.0, 1e150, -1e150, 1e300,
            -1e300, 1.7976931348623157e308, -1.7976931348623157e308]
BAD = [math.nan, math.inf, -math.inf]
extreme = st.sampled_from(EXTREMES) | st.floats(-10.0, 10.0)
anything = extreme | st.sampled_from(BAD) | st.floats(allow_nan=True, allow_infinity=True)


def bad_qs(n: int) -> list[object]:
    """Configurations of the wrong kind for a model with ``n`` entries."""
    return [np.zeros(n - 1), np.zeros(n + 1), np.zeros(17), np.zeros(6 if n != 6 else 8),
            np.zeros((1, n)), np.zeros((n, n)), "q" * n, None, [0.0] * (n - 1) + [None],
            ["0"] * n, 0.0, []]


@pytest.mark.parametrize("which", MODELS)
@pytest.mark.parametrize("call", CALLS)
def test_wrong_shapes_and_types_raise_value_error_naming_q(which, call):
    model, (fn, _) = MODELS[which], CALLS[call]
    for q in bad_qs(model.nq):
        with pytest.raises(ValueError, match="configuration q"):
            fn(model, q)


@pytest.mark.parametrize("which", MODELS)
@pytest.mark.parametrize("call", CALLS)
@pytest.mark.parametrize("bad", BAD)
def test_non_finite_entries_raise_naming_the_entry(which, call, bad):
    model, (fn, _) = MODELS[which], CALLS[call]
    for i, name in enumerate(model.config_names):
        q = np.zeros(model.nq)
        q[i] = bad
        message = rf"configuration q has non-finite entries \['{name}'\]"
        with pytest.raises(ValueError, match=message):
            fn(model, q)


@pytest.mark.parametrize("which", MODELS)
def test_integrate_checks_zeta_and_dt(which):
    model = MODELS[which]
    q = np.zeros(model.nq)
    for zeta in (np.zeros(model.nv + 1), np.zeros((2, model.nv)), "fast", None):
        with pytest.raises(ValueError, match="velocity zeta"):
            model.integrate(q, zeta, 0.1)
    zeta = np.zeros(model.nv)
    zeta[-1] = math.nan
    with pytest.raises(ValueError, match=r"velocity zeta has non-finite entries \['dq4'\]"):
        model.integrate(q, zeta, 0.1)
    for dt in (math.nan, math.inf, -0.1, None, "0.1", np.zeros(2)):
        with pytest.raises(ValueError, match="time step dt"):
            model.integrate(q, np.zeros(model.nv), dt)
    with pytest.raises(ValueError, match="overflows"):
        model.integrate(np.full(model.nq, 1e308), np.full(model.nv, 1e308), 10.0)


def test_unknown_points_raise(robot, arm):
    for model in (robot, arm):
        for point in ("elbow", None, 3, np.zeros(3)):
            with pytest.raises(ValueError, match="unknown point"):
                model.point_position(np.zeros(model.nq), point)
            with pytest.raises(ValueError, match="unknown point"):
                model.point_jacobian(np.zeros(model.nq), point)


def test_the_whole_robot_frames_check_q(robot):
    for fn in (robot.arm_frame, robot.base_pose):
        with pytest.raises(ValueError, match="configuration q"):
            fn(np.zeros(6))
        with pytest.raises(ValueError, match=r"non-finite entries \['x'\]"):
            fn([math.inf, 0, 0, 0, 0, 0, 0])


def _finite_result(model, fn, q, shape):
    try:
        out = fn(model, q)
    except ValueError as exc:
        return str(exc)
    out = np.asarray(out)
    assert np.all(np.isfinite(out)), (q, out)
    if shape is not None:
        assert out.shape == shape
    return None


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@settings(max_examples=60, deadline=None)
@given(data=st.data(), which=st.sampled_from(sorted(MODELS)), call=st.sampled_from(sorted(CALLS)))
def test_any_input_gives_finite_output_or_value_error(data, which, call):
    model = MODELS[which]
    fn, shape = CALLS[call]
    size = data.draw(st.sampled_from([model.nq] * 4 + [model.nq - 1, model.nq + 1, 17, 0]))
    q = np.array(data.draw(st.lists(anything, min_size=size, max_size=size)), dtype=float)
    message = _finite_result(model, fn, q, shape)
    if size == model.nq and np.all(np.isfinite(q)):
        # finite configurations are accepted unless a result is too large to represent
        assert message is None or "too large" in message, message
    else:
        assert message is not None and "configuration q" in message


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@settings(max_examples=80, deadline=None)
@given(which=st.sampled_from(sorted(MODELS)), data=st.data())
def test_integrate_any_finite_input_is_finite_or_value_error(which, data):
    model = MODELS[which]
    q = np.array(data.draw(st.lists(extreme, min_size=model.nq, max_size=model.nq)))
    zeta = np.array(data.draw(st.lists(extreme, min_size=model.nv, max_size=model.nv)))
    dt = data.draw(st.sampled_from([0.0, 1e-300, 0.01, 1.0, 1e150, 1e300]))
    method = data.draw(st.sampled_from(["exact", "euler"])) if which == "whole" else None
    try:
        out = (model.integrate(q, zeta, dt) if method is None
               else model.integrate(q, zeta, dt, method=method))
    except ValueError as exc:
        assert "overflows" in str(exc) and "too large" in str(exc)
    else:
        assert out.shape == (model.nq,) and np.all(np.isfinite(out))
        if which == "whole":
            assert -math.pi < out[2] <= math.pi


@pytest.mark.parametrize(
    ("fn", "size"),
    [(arm_ee_position, 4), (arm_ee_jacobian, 4), (arm_link_positions, 4)],
)
def test_arm_kinematics_functions_check_their_joints(fn, size):
    for q in bad_qs(size):
        with pytest.raises(ValueError, match="arm joints q"):
            fn(q)
    with pytest.raises(ValueError, match=r"non-finite entries \['q3'\]"):
        fn([0, 0, math.nan, 0])
    assert np.all(np.isfinite(fn(np.array([1e300, -1e300, 1e150, 5e-324]))))


def test_arm_reach_and_unicycle_check_their_inputs():
    with pytest.raises(ValueError, match="q2"):
        arm_reach(math.nan, 0.0)
    with pytest.raises(ValueError, match=r"pose \[x, y, theta\]"):
        integrate_unicycle([0, 0], 1.0, 0.0, 0.1)
    with pytest.raises(ValueError, match="forward speed v"):
        integrate_unicycle([0, 0, 0], math.inf, 0.0, 0.1)
    with pytest.raises(ValueError, match="yaw rate w"):
        integrate_unicycle([0, 0, 0], 0.0, "fast", 0.1)
    with pytest.raises(ValueError, match="time step dt must be >= 0"):
        integrate_unicycle([0, 0, 0], 0.0, 0.0, -1.0)
    with pytest.raises(ValueError, match="overflows"):
        integrate_unicycle([1.7e308, 0, 0], 1e308, 0.0, 10.0)
    # tiny yaw rates with large speeds: no division by a small w
    out = integrate_unicycle([0, 0, 0], 1e300, 1e-300, 1.0, "exact")
    assert np.all(np.isfinite(out)) and out[0] == pytest.approx(1e300)


def test_wrap_angle_and_angle_difference_of_huge_angles():
    with pytest.raises(ValueError, match="non-finite angle"):
        wrap_angle(math.inf)
    assert -math.pi < wrap_angle(1e300) <= math.pi
    d = angle_difference(1.7e308, -1.7e308)  # the difference itself overflows
    assert math.isfinite(d) and -math.pi < d <= math.pi
    assert angle_difference(0.1, -0.1) == pytest.approx(0.2)
    assert angle_difference(math.pi - 0.1, -math.pi + 0.1) == pytest.approx(-0.2)


def test_dh_chain_checks_joints_base_and_point():
    chain = WHOLE.base_chain
    with pytest.raises(ValueError, match=r"joint values must have shape \(2,\)"):
        chain.transforms([0.0])
    with pytest.raises(ValueError, match=r"joint values has non-finite entries \['0'\]"):
        chain.joint_frames([math.nan, 0.0])
    with pytest.raises(ValueError, match="base pose must be a 4 x 4 matrix"):
        chain.forward([0.0, 0.0], base=np.eye(3))
    with pytest.raises(ValueError, match="base pose has non-finite"):
        chain.jacobian([0.0, 0.0], base=np.full((4, 4), math.inf))
    with pytest.raises(ValueError, match="point p"):
        chain.jacobian([0.0, 0.0], point=[0, 0])
    assert np.all(np.isfinite(chain.jacobian([1e300, -1e300], point=[1e300, 0, 0])))


def test_checked_and_unchecked_paths_agree(robot, arm, rng):
    """The public (checked) methods and the kernels the controller calls are the same maths."""
    from tests.helpers import random_arm, random_q

    for model, make in ((robot, lambda: random_q(rng)), (arm, lambda: random_arm(rng))):
        for _ in range(20):
            q = make()
            np.testing.assert_array_equal(model.ee_position(q), model._ee_position(q))
            np.testing.assert_array_equal(model.jacobian(q), model._jacobian(q))
            assert model.ee_yaw(q) == model._ee_yaw(q)
            np.testing.assert_array_equal(model.ee_position(q.tolist()), model.ee_position(q))


def test_dh_chain_rejects_a_single_bad_value():
    chain = DHChain(d=(0.0,), theta=(0.0,), a=(1.0,), alpha=(0.0,), revolute=(True,))
    with pytest.raises(ValueError, match="joint values"):
        chain.forward("a")


def test_exact_arc_with_an_overflowing_mid_heading_is_a_named_error() -> None:
    from taskprio.kinematics.unicycle import integrate_unicycle

    with pytest.raises(ValueError, match="overflows"):
        integrate_unicycle([0.0, 0.0, 1.7e308], 1.0, 1e308, 1.5, "exact")
