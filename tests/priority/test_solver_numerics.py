"""The controller under extreme but finite inputs, NaN, inf and exactly singular systems:
every step returns a finite zeta within max_velocity or raises ValueError naming the input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from taskprio import TaskPriority
from taskprio.priority import scale_velocity
from taskprio.priority.solver import _inverse3, _min_eigenvalue3
from taskprio.robots import swiftpro, turtlebot_swiftpro
from taskprio.tasks import (
    BaseOrientationTask,
    ConfigurationTask,
    JointLimitTask,
    ObstacleTask,
    PositionTask,
)

WHOLE, ARM = turtlebot_swiftpro(), swiftpro()
JOINTS = ("q1", "q2", "q3", "q4")

TINY_HUGE = [5e-324, 1e-300, 1e-200, 1e-150, 1e-20, 1e20, 1e150, 1e200, 1e300,
             1.7976931348623157e308]
signed = st.sampled_from(TINY_HUGE + [-v for v in TINY_HUGE] + [0.0]) | st.floats(-3.0, 3.0)
positive = st.sampled_from(TINY_HUGE) | st.floats(0.01, 10.0)
non_finite = st.sampled_from([math.nan, math.inf, -math.inf])


def hierarchy(kind: str, model, target, gain, yaw, obstacle) -> list:
    """Task H (obstacle, joint limits, EE position) or task D (joint limits, EE position and
    yaw, base heading) of the report, for the whole robot or the arm alone."""
    limits = [JointLimitTask(j) for j in JOINTS]
    if kind == "H":
        point, shape = ("base", "cylinder") if model.has_base else ("ee", "sphere")
        return [ObstacleTask(obstacle, 0.3, 0.4, point=point, shape=shape, name="obstacle"),
                *limits, PositionTask(target, gain=gain, name="ee_position")]
    tasks = [*limits, ConfigurationTask([*target, yaw], gain=gain, name="ee_configuration")]
    if model.has_base:
        tasks.append(BaseOrientationTask(yaw, gain=gain, name="heading"))
    return tasks


def check_step(controller: TaskPriority, q) -> np.ndarray | None:
    """The step's zeta (checked finite and within the limits), or None after a ValueError."""
    try:
        zeta = controller.step(q)
    except ValueError as exc:
        assert str(exc), "a ValueError must say what is wrong"
        return None
    assert zeta.shape == (controller.robot.nv,)
    assert np.all(np.isfinite(zeta)), zeta
    assert np.all(np.abs(zeta) <= controller.max_velocity), (zeta, controller.max_velocity)
    assert math.isfinite(controller.last.scale) and controller.last.scale >= 1.0
    return zeta


@st.composite
def problems(draw, values=signed, gains=positive, allow_bad_q=True):
    model = draw(st.sampled_from([WHOLE, ARM]))
    kind = draw(st.sampled_from(["H", "D"]))
    q_entry = (values | non_finite) if allow_bad_q and draw(st.booleans()) else values
    q = np.array(draw(st.lists(q_entry, min_size=model.nq, max_size=model.nq)))
    target = draw(st.lists(values, min_size=3, max_size=3))
    obstacle = draw(st.lists(values, min_size=3, max_size=3))
    yaw, gain = draw(values), draw(gains)
    weighted = draw(st.booleans())
    weights = draw(st.lists(positive, min_size=model.nv, max_size=model.nv)) if weighted else None
    params = {
        "damping": draw(st.sampled_from([0.0, 0.05]) | positive),
        "damping_region": draw(st.none() | st.just(0.1) | positive),
        "max_velocity": draw(st.none() | positive
                             | st.lists(positive, min_size=model.nv, max_size=model.nv)),
        "weights": weights,
    }
    return model, kind, q, target, obstacle, yaw, gain, params


@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
@settings(max_examples=250, deadline=None)
@given(problems())
def test_any_problem_gives_finite_bounded_zeta_or_value_error(problem):
    model, kind, q, target, obstacle, yaw, gain, params = problem
    try:
        tasks = hierarchy(kind, model, target, gain, yaw, obstacle)
        controller = TaskPriority(model, tasks, **params)
    except ValueError:
        return  # rejected when built, with a message naming the parameter
    for _ in range(3):  # set-based tasks keep state between steps
        if check_step(controller, q) is None:
            return
        if np.all(np.isfinite(q)):
            q = q + 0.01


@settings(max_examples=120, deadline=None)
@given(problems(values=st.sampled_from([0.0, 1e-300, -1e-300, 1e150, -1e150, 1e300, -1e300])
                | st.floats(-3.0, 3.0), gains=st.floats(0.0, 1.0), allow_bad_q=False))
def test_huge_configurations_and_targets_are_solved_not_rejected(problem):
    """Values near 1e150-1e300 in q and the targets (errors stay below the float range)
    give a finite zeta within the limits, without an error, weighted or not."""
    model, kind, q, target, obstacle, yaw, gain, params = problem
    params = {**params, "damping": 0.05, "damping_region": 0.1, "max_velocity": None}
    if params["weights"] is not None:
        params["weights"] = np.clip(params["weights"], 1e-6, 1e6)
    controller = TaskPriority(model, hierarchy(kind, model, target, gain, yaw, obstacle),
                              **params)
    assert check_step(controller, q) is not None, "a finite problem was rejected"


@pytest.mark.parametrize("damping", [0.0, 1e-9, 0.05])
@pytest.mark.parametrize("region", [None, 0.1])
def test_arm_at_q2_minus_half_pi_with_a_tiny_weight_on_q3(damping, region):
    """Exactly rank-deficient position task (the issue's example)."""
    for q in ([0.0, -math.pi / 2, 0.0, 0.0], [0.3, -math.pi / 2, -0.2, 0.1],
              [1.0, -math.pi / 2, -math.pi / 2, 0.0]):
        for w3 in (1e-9, 1e-300, 1e300):
            c = TaskPriority(ARM, [PositionTask([0.2, 0.1, -0.1])], damping=damping,
                             damping_region=region, weights=[1.0, 1.0, w3, 1.0])
            assert check_step(c, np.array(q)) is not None


def test_small_inverse_helpers_never_divide_by_zero():
    singular = [[1.0, 1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0]]
    assert _inverse3(singular, 0.0) is None
    assert _inverse3([[0.0] * 3 for _ in range(3)], 0.0) is None
    # a huge shift: no cofactor overflows, the inverse is about I / shift
    inv = _inverse3(singular, 1e300)
    np.testing.assert_allclose(np.array(inv) * 1e300, np.eye(3), atol=1e-12)
    assert _inverse3(singular, math.inf) == [[0.0] * 3 for _ in range(3)]
    # nearly isotropic tiny matrices (p**3 underflows) and huge ones
    for s in (1e-110, 1e-150, 1.0, 1e90):
        a = (np.eye(3) * s + np.diag([0.0, 1e-40, 2e-40]) * s).tolist()
        assert _min_eigenvalue3(a) == pytest.approx(s, rel=1e-12)
    a = np.diag([3.0, 2.0, 1e-12]).tolist()
    assert _min_eigenvalue3(a) == pytest.approx(1e-12, abs=1e-15)


@pytest.mark.parametrize("scale", [1e-140, 1e-100, 1.0, 1e100, 1e140])
def test_inverses_of_tiny_and_huge_jacobians_match_the_pseudo_inverse(scale, robot, rng):
    c = TaskPriority(robot, [PositionTask([0, 0, 0])], damping=0.0, rank_tolerance=1e-150)
    for _ in range(10):
        J = rng.normal(size=(3, 6))
        dls, pinv = c._inverses(J * scale)
        np.testing.assert_allclose(pinv * scale, np.linalg.pinv(J), rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(dls * scale, np.linalg.pinv(J), rtol=1e-9, atol=1e-12)
        J1 = J[:1]
        dls, pinv = c._inverses(J1 * scale)
        np.testing.assert_allclose(pinv * scale, np.linalg.pinv(J1), rtol=1e-9, atol=1e-12)
    for zero in (np.zeros((3, 6)), J * 1e-200):  # rank 0: singular values below 1e-150
        dls, pinv = c._inverses(zero)
        assert pinv is None and not dls.any()
    assert c._inverses(np.full((3, 6), math.inf)) is None


def test_huge_gains_give_the_same_direction_as_moderate_ones(robot):
    """Task velocities of 1e150 are composed normalised: the result equals the saturated
    result of a moderate gain (zeta is linear in the task velocities)."""
    q = np.array([0.0, 0.0, 0.3, 0.8, -0.6, -0.3, 0.0])
    target = robot.ee_position(q) + [0.3, -0.2, 0.1]

    def zeta(gain):
        tasks = [*(JointLimitTask(j) for j in JOINTS), PositionTask(target, gain=gain)]
        return TaskPriority(robot, tasks, weights=[2, 2, 1, 1, 1, 1]).step(q)

    moderate, huge = zeta(1e3), zeta(1e150)
    np.testing.assert_allclose(huge, moderate, rtol=1e-9, atol=1e-12)
    assert np.max(np.abs(huge) / robot.max_velocity) == pytest.approx(1.0)


def test_tiny_limits_and_huge_errors_stay_within_the_limits(robot):
    q = np.array([1e300, -1e300, 0.3, 0.8, -0.6, -0.3, 0.0])
    for max_velocity in (1e-300, 1e-20, 1.0, 1e300):
        c = TaskPriority(robot, [PositionTask([-1e300, 1e300, 0.0])], max_velocity=max_velocity)
        zeta = check_step(c, q)
        assert zeta is not None and np.max(np.abs(zeta)) == pytest.approx(
            max_velocity, rel=1e-12)


def test_scaling_never_rounds_past_a_limit(rng):
    limits = np.array([0.5, 1.5, 1.0, 1.0, 1.0, 1.0])
    for _ in range(2000):
        zeta = rng.normal(size=6) * 10.0 ** rng.uniform(-3, 8)
        scaled, s = scale_velocity(zeta, limits)
        assert np.all(np.abs(scaled) <= limits)
        if s > 1.0:
            np.testing.assert_allclose(scaled, zeta / s, rtol=1e-14)
    scaled, s = scale_velocity([1e308, -1e308], [1e-300, 1e-300])  # ratio overflows
    assert np.all(np.abs(scaled) <= 1e-300) and scaled[0] == -scaled[1] > 0.0
    assert math.isfinite(s)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"weights": [1, 1, 1, 1, 1, 1e-301]}, r"weights must lie in \[1e-300, 1e\+300\]"),
        ({"weights": [1, 1, 1, 1, 1, 1e301]}, "weights must lie in"),
        ({"weights": [1, 1, 1, 1, 1, 5e-324]}, "weights must lie in"),
        ({"max_velocity": 1e-301}, "max_velocity must be >= 1e-300"),
        ({"max_velocity": [1, 1, 1, 1, 1, 5e-324]}, "max_velocity must be >= 1e-300"),
        ({"max_velocity": "fast"}, "max_velocity must be a number"),
        ({"rank_tolerance": 1e-200}, "rank_tolerance must be >= 1e-150"),
        ({"rank_tolerance": math.inf}, "rank_tolerance must be finite"),
        ({"damping": math.inf}, "damping must be finite"),
        ({"damping": "0.1"}, "damping must be a number"),
        ({"damping_region": -1.0}, "damping_region must be > 0"),
    ],
)
def test_absurd_parameters_are_rejected_when_assigned(robot, kwargs, message):
    with pytest.raises(ValueError, match=message):
        TaskPriority(robot, [PositionTask([0, 0, 0])], **kwargs)


def test_overflowing_task_velocities_name_the_task(robot):
    q = np.zeros(7)
    c = TaskPriority(robot, [PositionTask([1e300, 0, 0], gain=1e300, name="reach")])
    reach = r"task 'reach': desired velocity .* gain .* error"
    with pytest.raises(ValueError, match=reach), np.errstate(over="ignore"):
        c.step(q)
    c = TaskPriority(robot, [PositionTask([1.7e308, 0, 0], name="far")])
    far = r"task 'far'.*too large to compute with"
    with pytest.raises(ValueError, match=far), np.errstate(over="ignore"):
        c.step(np.array([-1.7e308, 0, 0, 0, 0, 0, 0]))


def test_extreme_weights_step_without_numpy_warnings(robot, recwarn):
    tasks = [*(JointLimitTask(j) for j in JOINTS), PositionTask([1.0, 0.5, -0.2])]
    c = TaskPriority(robot, tasks, weights=[1e300, 1e-300, 1.0, 1e300, 1e-300, 1.0])
    assert check_step(c, np.array([0, 0, 0.3, 0.8, -0.6, -0.3, 0.0])) is not None
    assert not [w for w in recwarn if issubclass(w.category, RuntimeWarning)]
