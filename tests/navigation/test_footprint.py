"""Footprint clearance and the detour planner (issue 11)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from taskprio.navigation.detour import plan_detour
from taskprio.navigation.footprint import Disc, Footprint
from taskprio.robots.params import TURTLEBOT

FP = Footprint(TURTLEBOT)


def test_turn_radius_includes_the_platform_corner():
    p = TURTLEBOT
    corner = math.hypot(p.platform_x - p.platform_size[0] / 2,
                        p.platform_y - p.platform_size[1] / 2)
    assert FP.turn_radius == pytest.approx(corner)
    assert FP.turn_radius > p.body_radius


def test_clearance_of_the_body_and_of_the_platform():
    # In front: only the body counts.
    assert FP.clearance((0, 0, 0), [Disc(0.5, 0.0, 0.05)]) == pytest.approx(0.5 - 0.177 - 0.05)
    # Behind and to the left (y < 0), the platform reaches further than the body.
    ob = Disc(-0.20, -0.22, 0.01)
    body = math.hypot(-0.20, -0.22) - 0.177 - 0.01
    assert FP.clearance((0, 0, 0), [ob]) < body
    # Rotating the base by pi moves the platform away from it.
    assert FP.clearance((0, 0, math.pi), [ob]) == pytest.approx(body)


def test_turn_in_place_checks_the_sweep():
    ob = Disc(0.0, -0.28, 0.03)  # beside the body, inside the platform's swept circle
    assert FP.clearance((0, 0, 0), [ob]) > 0
    assert not FP.turn_clear((0, 0), [ob])
    assert not FP.turn_sweep_clear((0, 0, 0), math.pi, [ob])
    assert FP.turn_sweep_clear((0, 0, 0), 0.05, [ob])


def test_drive_clear_sees_an_object_in_the_corridor():
    assert not FP.drive_clear((0, 0), (2, 0), [Disc(1.0, 0.15, 0.07)])
    assert FP.drive_clear((0, 0), (2, 0), [Disc(1.0, 0.5, 0.07)])


def test_detour_goes_around_an_object_on_the_way():
    obstacles = [Disc.around_box(1.0, 0.0, (0.1, 0.1), "box")]
    plan = plan_detour((0, 0, 0), (2.0, 0.0), obstacles, FP)
    assert plan is not None and not plan.direct
    assert plan.length > 2.0
    pts = [(0.0, 0.0), *plan.waypoints]
    for a, b in itertools.pairwise(pts):
        assert FP.drive_clear(a, b, obstacles, 0.03)
    direct = plan_detour((0, 0, 0), (2.0, 0.0), [], FP)
    assert direct is not None and direct.direct and direct.length == pytest.approx(2.0)


def test_no_way_out_of_a_closed_ring_is_none():
    ring = [Disc(0.5 * math.cos(a), 0.5 * math.sin(a), 0.1)
            for a in np.linspace(0, 2 * math.pi, 12, endpoint=False)]
    assert plan_detour((0, 0, 0), (2.0, 0.0), ring, FP) is None


def test_circles_cover_the_body_and_the_platform():
    circles = FP.circles()
    assert circles[0].tolist() == [0.0, 0.0, TURTLEBOT.body_radius]
    p = TURTLEBOT
    hx, hy = p.platform_size[0] / 2, p.platform_size[1] / 2
    gx, gy = np.meshgrid(np.linspace(-hx, hx, 11), np.linspace(-hy, hy, 17))
    pts = np.column_stack([gx.ravel() + p.platform_x, gy.ravel() + p.platform_y])
    inside = [(np.hypot(*(pts - c[:2]).T) <= c[2] + 1e-9) for c in circles]
    assert np.logical_or.reduce(inside).all()
    # Not much more than the rectangle: no disc reaches past the turn radius.
    assert max(np.hypot(c[0], c[1]) + c[2] for c in circles[1:]) < FP.turn_radius + 0.01
