"""Shared fixtures: robots, random configurations within the joint limits."""

from __future__ import annotations

import numpy as np
import pytest

from taskprio.robots import swiftpro, turtlebot_swiftpro


@pytest.fixture
def robot():
    return turtlebot_swiftpro()


@pytest.fixture
def arm():
    return swiftpro()


@pytest.fixture
def rng():
    return np.random.default_rng(20231)
