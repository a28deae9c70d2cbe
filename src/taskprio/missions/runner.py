"""Run a mission: build the world and the tree, tick it at the control rate, log everything.

Each run leaves a folder with ``run.mcap`` (ROS 2 message types), ``summary.json``, the
report's three plots (``errors.png``, ``velocities.png``, ``xy_path.png``), the tree
(``tree.txt``, ``tree.dot``) and, on request, ``video.mp4``. Ctrl-C and SIGTERM halt the
robot and end the run with a complete log and summary, also during start-up (see
:mod:`~taskprio.missions.interrupts`); the log survives even SIGKILL up to about the last
second (see :mod:`taskprio.logging`).
"""

from __future__ import annotations

import contextlib
import json
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path
from typing import Any, TextIO

import py_trees
from py_trees.common import Status

from taskprio.interface import NotAvailableError, RobotFaultError, RobotInterface
from taskprio.logging import RunLogger, topics
from taskprio.priority import compiled
from taskprio.sim import make_sim

from .context import MissionContext
from .interrupts import Interrupted, InterruptGuard, interrupt_guard
from .outcome import ObjectMonitor
from .reporting import Recorder as _Recorder
from .reporting import (
    _crash_reason,
    _log_detection,
    _log_sim_warnings,
    _log_status_changes,
    _startup_summary,
    _summary,
)
from .scenario import Scenario
from .trees import build_tree

__all__ = ["MissionResult", "default_run_dir", "fault_reason", "run_mission"]


@dataclass(frozen=True)
class MissionResult:
    """What a run produced: the summary (also in ``summary.json``) and its folder."""

    summary: dict[str, Any]
    run_dir: Path

    @property
    def success(self) -> bool:
        return bool(self.summary["success"])


def default_run_dir(mission: str, root: Path = Path("runs")) -> Path:
    """``runs/<mission>-<date>-<time>`` (``D*`` becomes ``Dstar``)."""
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    return root / f"{mission.replace('*', 'star')}-{stamp}"


def run_mission(
    scenario: Scenario,
    sim: str = "kinematic",
    out_dir: str | Path | None = None,
    seed: int | None = None,
    video: bool = False,
    quiet: bool = False,
    out: TextIO | None = None,
    make_plots: bool = True,
    robot: RobotInterface | None = None,
    on_tick: Callable[[MissionContext], None] | None = None,
) -> MissionResult:
    """Run ``scenario`` in simulator ``sim`` (``"kinematic"`` or ``"mujoco"``).

    Args:
        scenario: the mission's scenario (see :func:`~taskprio.missions.load_scenario`).
        sim: simulator kind.
        out_dir: run folder (created); default :func:`default_run_dir`.
        seed: overrides the scenario's random seed.
        video: also record ``video.mp4`` from a camera following the robot (MuJoCo only).
        quiet: no progress display.
        out: where the progress display goes (default stdout).
        make_plots: draw the three PNG plots at the end.
        robot: run on this robot (e.g. a :class:`~taskprio.ros.RosRobot`) instead of a new
            simulator; ``sim`` is then only its label in the log and summary.
        on_tick: called with the mission context after every tick of the tree.

    Returns:
        The :class:`MissionResult`.

    Raises:
        Interrupted: (a :class:`KeyboardInterrupt`) after Ctrl-C or SIGTERM, also during
            start-up: the robot was halted, the log and ``summary.json`` are complete (see
            :mod:`~taskprio.missions.interrupts`) and the plots are drawn.
        Exception: any other error of the mission code or the simulator, after the robot
            was stopped and the log and ``summary.json`` were completed ("the run stopped
            on an error: ..."). A :class:`~taskprio.interface.RobotFaultError` (or
            :class:`~taskprio.interface.NotAvailableError`) that the robot raises is not
            re-raised: the run ends as a failure naming it (:func:`fault_reason`).
    """
    if seed is not None:
        scenario = scenario.with_seed(seed)
    run_dir = Path(out_dir) if out_dir is not None else default_run_dir(scenario.name)
    with interrupt_guard() as guard:
        return _run(scenario, sim, run_dir, video, quiet, out, make_plots, guard, robot,
                    on_tick)


def _run(scenario: Scenario, sim: str, run_dir: Path, video: bool, quiet: bool,
         out: TextIO | None, make_plots: bool, guard: InterruptGuard,
         given_robot: RobotInterface | None = None,
         on_tick: Callable[[MissionContext], None] | None = None) -> MissionResult:
    run_dir.mkdir(parents=True, exist_ok=True)
    wall0 = time.monotonic()
    stream = None if quiet else (out or sys.stdout)
    robot = ctx = logger = root = recorder = monitor = None
    interrupted: Interrupted | None = None
    crashed: Exception | None = None
    faulted: Exception | None = None  # the robot reported a fault: a named failure
    final_status = Status.INVALID
    try:
        guard.check()
        py_trees.blackboard.Blackboard.clear()
        robot = make_sim(sim, scenario.world) if given_robot is None else given_robot
        guard.check()
        ctx = MissionContext(robot, scenario, out=stream)
        logger = RunLogger(run_dir / "run.mcap")
        ctx.run_logger = logger  # type: ignore[attr-defined]  # for a mission's own topics
        ctx.event_sink = lambda t, text: logger.text(t, topics.MISSION_EVENTS, text)
        ctx.detection_sink = lambda t, marker_id, pose, distance: _log_detection(
            logger, t, marker_id, pose, distance)
        root = build_tree(ctx)
        tree = py_trees.trees.BehaviourTree(root)
        tree.setup()
        (run_dir / "tree.txt").write_text(py_trees.display.unicode_tree(root) + "\n")
        (run_dir / "tree.dot").write_text(py_trees.display.dot_tree(root).to_string())
        if compiled.available():  # load (or compile) the controller's step before the loop
            compiled.load_step()
        guard.check()
        where = f"in the {sim} simulator" if given_robot is None else f"on {sim}"
        ctx.say(f"mission {scenario.name} {where}, seed {scenario.world.seed}, "
                f"log in {run_dir}")
        recorder = _Recorder(ctx, logger, scenario, video and sim == "mujoco")
        nodes = list(root.iterate())  # the tree's shape is fixed once built
        statuses: list[Status | None] = [None] * len(nodes)
        monitor = ObjectMonitor(robot, [b.name for b in scenario.world.boxes], robot.params)
        recorder.start()
        step = 0
        while True:
            guard.check()
            ctx.update_state()
            # BehaviourTree.tick less its visitors and handlers (this tree has none): the
            # same tick of the root without walking the whole tree once more.
            for _ in root.tick():
                pass
            tree.count += 1
            _log_status_changes(ctx, logger, nodes, statuses)
            if on_tick is not None:
                on_tick(ctx)
            recorder.record(step)
            monitor.sample(ctx.time)
            _log_sim_warnings(ctx, logger)
            if root.status in (Status.SUCCESS, Status.FAILURE):
                break
            if ctx.time >= scenario.timeout_s:
                ctx.fail(f"mission timed out after {scenario.timeout_s:.0f} s of simulated time")
                break
            robot.advance(ctx.dt)
            step += 1
    except Interrupted as exc:
        interrupted = exc
    except KeyboardInterrupt:  # raised by code of the user's, or with no guard installed
        interrupted = Interrupted(signal.SIGINT)
    except (RobotFaultError, NotAvailableError) as exc:  # the robot's own error: a named failure
        faulted = exc
    except Exception as exc:  # a bug or a simulator error: still finish the log and summary
        crashed = exc
    finally:
        guard.finishing = True  # from here on, further signals are ignored
        if robot is not None:
            with contextlib.suppress(Exception):  # never let cleanup hide the real error
                robot.stop()
        if root is not None:
            final_status = root.status
            with contextlib.suppress(Exception):
                root.stop(Status.INVALID)
        if ctx is not None and interrupted is not None:
            ctx.failure_reason = ""  # the interruption is the reason
            ctx.fail(interrupted.reason)
        if ctx is not None and crashed is not None:
            ctx.failure_reason = ""
            ctx.fail(_crash_reason(crashed))
        if ctx is not None and faulted is not None:
            ctx.failure_reason = ""
            ctx.fail(fault_reason(faulted))
        if recorder is not None:
            with contextlib.suppress(Exception):
                _log_sim_warnings(ctx, logger)
            recorder.finish()
        if ctx is not None:
            ctx.event_sink = ctx.detection_sink = None
        if logger is not None:
            logger.close()
    wall = time.monotonic() - wall0
    if ctx is None or recorder is None:  # stopped during start-up
        summary = _startup_summary(scenario, sim, interrupted, crashed, wall)
        if faulted is not None and interrupted is None and crashed is None:
            summary["failure_reason"] = fault_reason(faulted) + " during start-up"
    else:
        summary = _summary(ctx, scenario, sim, final_status, recorder, wall, interrupted,
                           crashed, monitor)
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    # The log and summary are complete; what follows only adds to the folder.
    if ctx is not None and recorder is not None and crashed is None:
        if make_plots:
            from taskprio.plots import plot_run

            try:
                plot_run(run_dir, run_dir)
            except (ValueError, FileNotFoundError) as exc:
                ctx.say(f"plots not drawn: {exc}")
        if recorder.frames:
            recorder.write_video(run_dir)
        for hook in getattr(ctx, "run_dir_hooks", ()):  # a mission's own outputs (map.png)
            try:
                hook(run_dir)
            except Exception as exc:  # an output not drawn never hides the outcome
                ctx.say(f"output not written: {type(exc).__name__}: {exc}")
    if robot is not None:
        with contextlib.suppress(Exception):
            robot.close()
    if crashed is not None:
        raise crashed
    if interrupted is not None:
        if stream is not None:
            print(f"mission {scenario.name}: stopped ({summary['failure_reason']}); the log "
                  f"and summary are complete", file=stream)
        interrupted.run_dir = run_dir
        interrupted.summary_written = True
        raise interrupted
    assert ctx is not None
    ctx.say(f"mission {scenario.name}: {'SUCCESS' if summary['success'] else 'FAILURE'}"
            + ("" if summary["success"] else f" ({summary['failure_reason']})"))
    return MissionResult(summary, run_dir)




def fault_reason(exc: Exception) -> str:
    """The failure reason of a run that the robot stopped with :class:`RobotFaultError` (or a
    sensor that went away, :class:`NotAvailableError`): one line naming the error class
    and its message."""
    text = " ".join(str(exc).split()) or "no message"
    if len(text) > 300:
        text = text[:297] + "..."
    return f"robot fault ({type(exc).__name__}): {text}; stop commanded"
