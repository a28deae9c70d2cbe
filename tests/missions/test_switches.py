"""Scoped switches (py_trees' context-switch idiom): on for the work, off on any outcome."""

from __future__ import annotations

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from taskprio.missions import load_scenario
from taskprio.missions.behaviours import GoToLocation, SetGoal, SimTimeout
from taskprio.missions.context import Goal, MissionContext
from taskprio.missions.subtrees import pick
from taskprio.missions.switches import obstacle_avoidance, scoped, weighting
from taskprio.sim import make_sim


@pytest.fixture
def ctx():
    py_trees.blackboard.Blackboard.clear()
    scenario = load_scenario(mission="E")
    return MissionContext(make_sim("kinematic", scenario.world), scenario, out=None)


def run(ctx, root, max_ticks=20000, watch=None, stop_after=None):
    """Tick ``root`` until it finishes (or ``stop_after`` ticks, then stop it as an
    interruption would); ``watch(ctx)`` is called after every tick."""
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup()
    for tick in range(max_ticks):
        ctx.update_state()
        tree.tick()
        if watch is not None:
            watch(ctx)
        if stop_after is not None and tick + 1 >= stop_after:
            root.stop(Status.INVALID)
            return root.status
        if root.status != Status.RUNNING:
            return root.status
        ctx.robot.advance(ctx.dt)
    raise AssertionError("tree still running")


def test_a_failing_pick_leaves_the_obstacle_task_off(ctx):
    box = ctx.scenario.world.box(ctx.scenario.targets["object"])
    # 5 cm above the real top: the cup goes down 3 cm at most and finds nothing.
    fake_top = box.top_centre - np.array([0.0, 0.0, 0.05])
    seen = []
    steps = pick(ctx, lambda: fake_top, "whole", obstacle=lambda: box.position[:2])
    root = py_trees.composites.Sequence("pick", memory=True, children=steps)
    status = run(ctx, root, watch=lambda c: seen.append(c.obstacle is not None))
    assert status == Status.FAILURE
    assert "no object under the cup" in ctx.failure_reason
    assert any(seen)  # it was on while the pick ran
    assert ctx.obstacle is None  # and is off after the failure
    assert not ctx.robot.suction_on


def test_controllers_made_inside_the_weighting_scope_get_the_lift_weights(ctx):
    made = []

    class MakeController(py_trees.behaviour.Behaviour):
        def update(self):
            made.append(ctx.make_controller(Goal((1.0, 0.0, -0.2)))[0].weights)
            return Status.SUCCESS

    assert run(ctx, weighting(ctx, [MakeController("make")])) == Status.SUCCESS
    np.testing.assert_allclose(made[0], ctx.settings.lift_weights)
    assert ctx.weights is None
    assert ctx.make_controller(Goal((1.0, 0.0, -0.2)))[0].weights is None


def test_an_interrupted_subtree_restores_weighting(ctx):
    far = ctx.ee_position() + np.array([0.5, 0.0, 0.0])
    seen = []
    lift = weighting(ctx, [GoToLocation("slow lift", ctx, timeout=60.0)])
    root = py_trees.composites.Sequence("lift", memory=True, children=[
        SetGoal("set", ctx, lambda: Goal(tuple(far))), lift])
    status = run(ctx, root, stop_after=20, watch=lambda c: seen.append(c.weights is not None))
    assert status == Status.INVALID
    assert seen[-1]  # on until the interruption
    assert ctx.weights is None


def test_a_timed_out_scope_restores_both_switches_in_order(ctx):
    far = ctx.ee_position() + np.array([2.0, 0.0, 0.0])
    inner = weighting(ctx, [GoToLocation("never there", ctx, timeout=1000.0)])
    outer = obstacle_avoidance(ctx, "test", lambda: np.array([5.0, 5.0]), [
        SetGoal("set", ctx, lambda: Goal(tuple(far))), inner])
    status = run(ctx, SimTimeout("limit", outer, ctx, duration=1.0))
    assert status == Status.FAILURE and "no result within 1 s" in ctx.failure_reason
    assert ctx.obstacle is None and ctx.weights is None


def test_a_nested_scope_restores_the_enclosing_value(ctx):
    outer_weights = np.array([2.0, 2.0, 1.0, 1.0, 1.0, 1.0])
    ctx.weights = outer_weights
    here = ctx.ee_position()
    inner = weighting(ctx, [SetGoal("set", ctx, lambda: Goal(tuple(here)))])
    assert run(ctx, inner) == Status.SUCCESS
    np.testing.assert_array_equal(ctx.weights, outer_weights)


def test_a_scope_needs_work(ctx):
    from taskprio.missions.switches import WeightingScope

    with pytest.raises(ValueError, match="no work"):
        scoped("empty", WeightingScope("w", ctx), [])
