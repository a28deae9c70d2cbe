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


def pytest_collection_modifyitems(config: pytest.Config, items: list[pytest.Item]) -> None:
    """Under pytest-xdist (``make test`` runs ``-n``), start the slow tests first.

    The four mission I runs take about half of the suite's time (the longest alone about a
    fifth); started last, one of them would run on its own while the other worker idles.
    Handed out first and one at a time (``--maxschedchunk 1``), they spread over the
    workers and the many short tests fill in around them. The order is otherwise the
    collection order (stable sort), the same in every worker as xdist requires, so a
    module's tests stay together and share their module fixtures. A run without xdist
    keeps pytest's order.
    """
    if not hasattr(config, "workerinput"):
        return
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
