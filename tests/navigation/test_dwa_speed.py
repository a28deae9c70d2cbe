"""The DWA uses the speed it is given: on a straight path it cruises at its limit, brakes
to the goal within the acceleration limit without creeping the last stretch (also with a
wall just beyond the goal), and stops within the goal tolerance."""

from __future__ import annotations

import math

import numpy as np
import pytest

from taskprio.navigation import DwaStatus, DynamicWindow
from taskprio.robots.params import TURTLEBOT


def _drive(dwa: DynamicWindow, path: np.ndarray, obstacles: np.ndarray | None,
           steps: int = 400) -> tuple[np.ndarray, list[float], DwaStatus]:
    dwa.set_path(path)
    x, vs = np.array([*path[0], 0.0]), []
    cmd = None
    for _ in range(steps):
        cmd = dwa.step(x, obstacles)
        if cmd.status is not DwaStatus.MOVING:
            break
        vs.append(cmd.v)
        dt = dwa.config.dt
        x = x + dt * np.array([cmd.v * math.cos(x[2]), cmd.v * math.sin(x[2]), cmd.w])
    assert cmd is not None
    return x, vs, cmd.status


@pytest.mark.parametrize("waypoints", [2, 13, 121], ids=["sparse", "coarse", "dense"])
@pytest.mark.parametrize("wall_beyond", [False, True], ids=["open", "wall-beyond"])
def test_dwa_cruises_at_its_limit_and_brakes_to_the_goal(waypoints, wall_beyond) -> None:
    dwa = DynamicWindow(TURTLEBOT)
    path = np.column_stack([np.linspace(0.0, 6.0, waypoints), np.zeros(waypoints)])
    # Corridor walls 0.7 m either side; optionally a wall 0.45 m beyond the goal.
    side = [[t, y] for t in np.linspace(-1.0, 7.0, 161) for y in (-0.7, 0.7)]
    end = [[6.45, y] for y in np.linspace(-0.6, 0.6, 25)] if wall_beyond else []
    x, vs, status = _drive(dwa, path, np.array(side + end))
    assert status is DwaStatus.GOAL_REACHED
    assert np.linalg.norm(x[:2] - path[-1]) <= dwa.config.goal_tolerance + 1e-9
    v_max = TURTLEBOT.max_linear_velocity
    assert max(vs) == pytest.approx(v_max, abs=0.01)
    assert np.median(vs[20:-20]) >= 0.95 * v_max  # cruising, not held to lookahead/horizon
    dv = np.abs(np.diff([0.0, *vs, 0.0]))
    assert dv.max() <= TURTLEBOT.max_linear_acceleration * dwa.config.dt + 1e-9
    # No creeping: 6 m at 0.5 m/s with accelerating and braking at 0.4 m/s^2 takes
    # 13.25 s; the last decimetres at a crawl took 3-4 s more.
    assert len(vs) * dwa.config.dt <= 14.5
