"""The mission context is thin: state estimation, controller construction and run
reporting are parts of their own, and the context forwards to them."""

from __future__ import annotations

import io

import numpy as np
import py_trees
import pytest

from taskprio.missions import Goal, load_scenario
from taskprio.missions.context import MissionContext
from taskprio.missions.controllers import ControllerBuilder
from taskprio.missions.estimation import StateEstimation
from taskprio.missions.reporting import RunReport
from taskprio.navigation import DeadReckoning, StateEstimator
from taskprio.sim import make_sim


@pytest.fixture
def ctx():
    py_trees.blackboard.Blackboard.clear()
    scenario = load_scenario(mission="G")
    return MissionContext(make_sim("kinematic", scenario.world), scenario, out=io.StringIO())


def test_the_context_holds_the_three_parts(ctx):
    assert isinstance(ctx.estimation, StateEstimation)
    assert isinstance(ctx.controllers, ControllerBuilder)
    assert isinstance(ctx.report, RunReport)


def test_dead_reckoning_and_slam_implement_one_estimator_protocol(ctx):
    from taskprio.missions.slam_estimator import SlamEstimator

    assert isinstance(ctx.dead_reckoning, DeadReckoning)
    assert isinstance(ctx.dead_reckoning, StateEstimator)
    slam = SlamEstimator(ctx.robot, ctx.robot.params, ctx.scenario.world.start_pose)
    assert isinstance(slam, StateEstimator)


def test_a_new_estimator_is_what_the_mission_reads(ctx):
    class Fixed:  # the protocol, structurally
        pose = np.array([1.0, 2.0, 0.5])
        velocity = np.zeros(2)
        time = 0.0
        initialised = True

        def update(self, wheel_positions, time):
            return self.pose

    ctx.dead_reckoning = Fixed()
    ctx.update_state()
    np.testing.assert_array_equal(ctx.base_pose, [1.0, 2.0, 0.5])
    np.testing.assert_array_equal(ctx.q[:3], [1.0, 2.0, 0.5])
    # Frames follow the estimate: the base origin maps to the estimated position.
    np.testing.assert_allclose(ctx.base_to_world([0.0, 0.0, 0.0])[:2], [1.0, 2.0])


def test_switch_state_lives_in_the_controller_builder(ctx):
    ctx.weights = np.array(ctx.settings.lift_weights)
    assert ctx.controllers.weights is ctx.weights
    controller, _ = ctx.make_controller(Goal((1.0, 0.0, -0.2)))
    np.testing.assert_allclose(controller.weights, ctx.settings.lift_weights)
    ctx.obstacle = ctx.controllers.obstacle_around(np.array([1.0, 0.0]))
    controller, _ = ctx.make_controller(Goal((1.0, 0.0, -0.2)))
    assert controller.tasks[0] is ctx.obstacle
    arm_controller, _ = ctx.make_controller(Goal((0.3, 0.0, -0.2), controller="arm"))
    assert arm_controller.weights is None
    assert all(t is not ctx.obstacle for t in arm_controller.tasks)


def test_reporting_keeps_the_first_failure_and_the_events(ctx):
    events = []
    ctx.event_sink = lambda t, text: events.append(text)
    ctx.say("hello")
    ctx.fail("first")
    ctx.fail("second")
    assert ctx.report.failure_reason == ctx.failure_reason == "first"
    assert events == ["hello", "FAILURE: first", "FAILURE: second"]
    assert "[   0.00 s] hello" in ctx.out.getvalue()
    ctx.extra_summary["x"] = 1
    assert ctx.report.extra_summary == {"x": 1}
