"""Subtrees of exploration (mission I): explore while watching for wanted markers, and fetch
an object when one is waiting.

The behaviours themselves (frontier exploration, the marker watcher, the fetch) belong to
the mission; these functions give the tree its shape (fig. 21)::

    Cycle
    |- Explore + detect (Parallel, first success wins)
    |    |- <explore>
    |    '- <watch>
    '- Fetch if an object is waiting (Selector)
         |- <nothing waiting>
         '- <fetch>
"""

from __future__ import annotations

from collections.abc import Sequence

import py_trees
from py_trees.common import ParallelPolicy

__all__ = ["explore_and_detect", "explore_then_fetch", "fetch_if_waiting"]


def explore_and_detect(explore: py_trees.behaviour.Behaviour,
                       watch: py_trees.behaviour.Behaviour,
                       name: str = "Explore + detect") -> py_trees.composites.Parallel:
    """``explore`` and ``watch`` side by side: SUCCESS as soon as either succeeds (the
    area is explored, or a wanted object was seen), and the other one is stopped."""
    return py_trees.composites.Parallel(name, policy=ParallelPolicy.SuccessOnOne(),
                                        children=[explore, watch])


def fetch_if_waiting(nothing_waiting: py_trees.behaviour.Behaviour,
                     fetch: Sequence[py_trees.behaviour.Behaviour],
                     name: str = "Fetch if an object is waiting"
                     ) -> py_trees.composites.Selector:
    """``nothing_waiting`` (SUCCESS when there is nothing to fetch), else the ``fetch``
    sequence ``"Fetch object"``."""
    body = py_trees.composites.Sequence("Fetch object", memory=True, children=list(fetch))
    return py_trees.composites.Selector(name, memory=True, children=[nothing_waiting, body])


def explore_then_fetch(explore: py_trees.behaviour.Behaviour,
                       watch: py_trees.behaviour.Behaviour,
                       nothing_waiting: py_trees.behaviour.Behaviour,
                       fetch: Sequence[py_trees.behaviour.Behaviour],
                       name: str = "Cycle") -> py_trees.composites.Sequence:
    """One cycle of fig. 21: :func:`explore_and_detect`, then :func:`fetch_if_waiting`."""
    return py_trees.composites.Sequence(name, memory=True, children=[
        explore_and_detect(explore, watch), fetch_if_waiting(nothing_waiting, fetch)])
