"""Mission I's time bookkeeping: the per-phase clock books each tick's time to the phase
the tree was in, and the stall watch ends a run that stops making progress (and only
then)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from taskprio.missions.integration_progress import ProgressWatch
from taskprio.missions.integration_timing import PHASES, PhaseClock


class _Leaf(py_trees.behaviour.Behaviour):
    def update(self) -> Status:
        return Status.RUNNING


def _set(b: py_trees.behaviour.Behaviour, status: Status) -> None:
    b.status = status


def test_phase_clock_books_time_to_the_running_phase() -> None:
    explore = _Leaf("Explore")
    explore.spinning, explore.search = None, None
    nav = SimpleNamespace(_backing=None)
    go, arm = _Leaf("Go to pick vicinity"), _Leaf("Move down")
    seq = py_trees.composites.Sequence("Pick", memory=True, children=[arm])
    clock = PhaseClock(explore, nav, [(go, "navigate_to_pick"), (seq, "pick"),
                                      (arm, "place")])  # the first phase given counts
    t = 0.0
    plan = ([("explore", None)] * 10 + [("sweep", None)] * 5 + [("go", None)] * 4
            + [("go", "backing")] * 3 + [("arm", None)] * 6 + [(None, None)] * 2)
    for what, backing in plan:
        for b in (explore, go, arm):
            _set(b, Status.INVALID)
        explore.spinning = 0.0 if what == "sweep" else None
        nav._backing = [] if backing else None
        if what in ("explore", "sweep"):
            _set(explore, Status.RUNNING)
        elif what == "go":
            _set(go, Status.RUNNING)
        elif what == "arm":
            _set(arm, Status.RUNNING)
        clock.book(t)
        t += 0.5
    clock.flush(t)
    s = clock.summary()["time_breakdown_s"]
    assert s == {"explore_frontiers": 5.0, "camera_sweeps": 2.5, "navigate_to_pick": 2.0,
                 "backing_out": 1.5, "pick": 3.0, "other": 1.0}
    assert sum(s.values()) == pytest.approx(t)
    assert list(s) == [p for p in PHASES if p in s]  # in PHASES order
    assert set(clock.summary()["wall_breakdown_s"]) <= set(s)
    with pytest.raises(ValueError, match="unknown phase"):
        PhaseClock(explore, nav, [(go, "driving")])


class _Grid:
    resolution = 0.05

    def __init__(self) -> None:
        self.known = np.zeros((100, 100), dtype=bool)

    def unknown(self) -> np.ndarray:
        return ~self.known


def _watch(stall_s: float = 60.0):
    ctx = SimpleNamespace(time=0.0, subtasks=[])
    grid = _Grid()
    state = SimpleNamespace(found={}, placed={}, wanted=[1, 2, 3])
    watcher = SimpleNamespace(coverage=SimpleNamespace(seen=np.zeros((100, 100), bool)))
    return ctx, grid, state, watcher, ProgressWatch(ctx, grid, state, watcher, stall_s)


def test_stall_watch_ends_a_run_without_progress_and_names_it() -> None:
    ctx, *_, watch = _watch(60.0)
    ended = None
    while ended is None and ctx.time < 1000:
        ended = watch.stalled()
        ctx.time += 0.5
    assert ended is not None and 60.0 <= ctx.time <= 66.0
    assert "no progress for" in ended and "found 0/3" in ended


@pytest.mark.parametrize("progress", ["map", "camera", "found", "placed", "subtask"])
def test_stall_watch_sees_each_kind_of_progress(progress: str) -> None:
    ctx, grid, state, watcher, watch = _watch(60.0)
    k = 0
    while ctx.time < 600:
        assert watch.stalled() is None, (progress, ctx.time)
        ctx.time += 0.5
        if int(ctx.time * 2) % 80 == 0:  # something new every 40 s
            k += 1
            if progress == "map":
                grid.known[:, :k * 2] = True  # 10 cells x 100 = 0.5 m^2
            elif progress == "camera":
                watcher.coverage.seen[:k, :30] = True
            elif progress == "found":
                state.found[k] = np.zeros(3)
            elif progress == "placed":
                state.placed[k] = np.zeros(2)
            else:
                ctx.subtasks.append(k)


def test_stall_watch_rejects_a_bad_budget() -> None:
    for bad in (0.0, -5.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="stall_s"):
            ProgressWatch(SimpleNamespace(time=0.0), _Grid(), None, None, bad)
