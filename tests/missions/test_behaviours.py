"""Behaviours one by one, on the kinematic simulator: success and failure paths."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from taskprio.missions import load_scenario
from taskprio.missions.behaviours import (
    AtLocation,
    GetLocation,
    GoToLocation,
    PickObject,
    PlaceObject,
    SimTimeout,
)
from taskprio.missions.context import Goal, MissionContext
from taskprio.sim import make_sim


@pytest.fixture
def ctx():
    py_trees.blackboard.Blackboard.clear()
    scenario = load_scenario(mission="E")
    return MissionContext(make_sim("kinematic", scenario.world), scenario, out=None)


def tick_until_done(ctx, behaviour, max_ticks=5000):
    tree = py_trees.trees.BehaviourTree(behaviour)
    tree.setup()
    for _ in range(max_ticks):
        ctx.update_state()
        tree.tick()
        if behaviour.status != Status.RUNNING:
            return behaviour.status
        ctx.robot.advance(ctx.dt)
    raise AssertionError("behaviour still running")


def blackboard(*readable, **values):
    client = py_trees.blackboard.Client(name="test")
    for key in readable:
        client.register_key(key, access=py_trees.common.Access.READ)
    for key, value in values.items():
        client.register_key(key, access=py_trees.common.Access.WRITE)
        client.set(key, value)
    return client


def test_get_location_pops_one_location_per_tick_then_fails(ctx):
    bb = blackboard("goal", locations=[(1.0, 0.0, -0.2), (2.0, 0.1, -0.3, 0.5)])
    get = GetLocation("get", ctx)
    get.tick_once()
    assert get.status == Status.SUCCESS
    assert bb.get("goal") == Goal((1.0, 0.0, -0.2), None, "whole", label="get")
    get.tick_once()
    assert bb.get("goal").yaw == 0.5
    get.tick_once()
    assert get.status == Status.FAILURE


def test_go_to_location_succeeds_below_tolerance_and_at_location_agrees(ctx):
    target = ctx.arm_to_world(ctx.arm.ee_position(np.array([0.3, -0.4, -0.3, 0.0])))
    blackboard(goal=Goal(tuple(target), controller="arm"))
    assert tick_until_done(ctx, GoToLocation("go", ctx)) == Status.SUCCESS
    assert np.linalg.norm(ctx.ee_position() - target) < 0.01
    at = AtLocation("at", ctx)
    at.tick_once()
    assert at.status == Status.SUCCESS
    assert ctx.subtasks[-1].name == "go" and ctx.subtasks[-1].outcome == "SUCCESS"
    np.testing.assert_allclose(ctx.robot.last_arm_command, 0.0)  # stopped at the end


def test_go_to_location_times_out_in_simulated_time_with_the_reason(ctx):
    blackboard(goal=Goal((0.3, 0.0, -1.0), controller="arm"))  # far above the arm's reach
    go = GoToLocation("unreachable", ctx, timeout=3.0)
    assert tick_until_done(ctx, go) == Status.FAILURE
    assert 3.0 < ctx.time < 3.2
    assert "unreachable: timed out after 3 s" in ctx.failure_reason
    assert "position error" in go.blackboard.failure_reason


def test_pick_fails_cleanly_when_nothing_is_under_the_cup(ctx):
    blackboard(goal=Goal((0.15, -0.25, -0.25), controller="arm"))  # away from the box
    tick_until_done(ctx, GoToLocation("away", ctx))
    pick = PickObject("pick", ctx)
    assert tick_until_done(ctx, pick) == Status.FAILURE
    assert "no object under the cup" in ctx.failure_reason
    assert not ctx.robot.suction_on


def test_place_without_an_object_fails(ctx):
    assert tick_until_done(ctx, PlaceObject("place", ctx)) == Status.FAILURE
    assert "held no object" in ctx.failure_reason


def test_sim_timeout_counts_robot_time_not_wall_time(ctx):
    class Forever(py_trees.behaviour.Behaviour):
        def update(self):
            return Status.RUNNING

    guarded = SimTimeout("guard", Forever("forever"), ctx, duration=2.0)
    assert tick_until_done(ctx, guarded) == Status.FAILURE
    assert 2.0 < ctx.time < 2.1
    assert "forever: no result within 2 s" in ctx.failure_reason


def test_bad_goals_raise():
    with pytest.raises(ValueError, match="finite"):
        Goal((0.0, np.nan, 0.0))
    with pytest.raises(ValueError, match="controller"):
        Goal((0.0, 0.0, 0.0), controller="legs")


def test_face_location_turns_the_base_in_place_towards_a_point_behind(ctx):
    from taskprio.missions.behaviours import FaceLocation

    start = ctx.robot.ground_truth_pose()
    arm0 = ctx.robot.arm_joint_positions()
    face = FaceLocation("face", ctx, lambda: np.array([-1.0, -1.0]))
    assert tick_until_done(ctx, face) == Status.SUCCESS
    pose = ctx.robot.ground_truth_pose()
    assert abs(np.remainder(pose[2] - np.arctan2(-1.0, -1.0) + np.pi, 2 * np.pi) - np.pi) < 0.05
    np.testing.assert_allclose(pose[:2], start[:2], atol=1e-9)  # turned in place
    np.testing.assert_allclose(ctx.robot.arm_joint_positions(), arm0, atol=0.02)
