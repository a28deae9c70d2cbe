"""The ``taskprio`` command line.

::

    taskprio mission NAME [--scenario FILE] [--sim mujoco|kinematic] [--seed N] [--out DIR]
                          [--video] [--quiet] [--no-plots] [--log-rate HZ] [--camera-rate HZ]
    taskprio plot RUN_DIR [--out DIR]
    taskprio scenario NAME            # print the default scenario file of a mission
    taskprio mjcf NAME --out DIR      # the MuJoCo model of a mission's world (or --empty)
    taskprio bench [--json FILE]      # controller step: reference, compiled, textbook,
                                      # mink (if installed), batch of 10,000 robots
    taskprio repair RUN_DIR|FILE      # rewrite a damaged log as a complete MCAP
    taskprio ros sim|mission|check    # on ROS 1: see taskprio.ros.cli

Exit status: 0 on success, 1 when a mission fails, 2 on bad input (a bad scenario file,
an unknown mission, a missing run folder, an ``--out`` that cannot be written; one line on
stderr), 130 after Ctrl-C (SIGINT) and 143 after SIGTERM: ``128 + signal``, as a shell
reports a process killed by that signal, but the robot was halted and the log and summary
are complete (see :mod:`taskprio.missions.interrupts`).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path
from typing import NoReturn

__all__ = ["main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
EXIT_SIGINT = 130


class _ArgumentParser(argparse.ArgumentParser):
    """argparse with one-line errors: the problem and where to look, not the whole usage."""

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message}; try '{self.prog} --help'\n")


def _error(message: str) -> int:
    print(f"taskprio: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def _check_writable_dir(path: Path) -> str | None:
    """Create ``path`` (a folder) if needed and check a file can be written in it; the
    problem in words, or ``None``."""
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".taskprio-write-test-{os.getpid()}"
        probe.write_bytes(b"")
        probe.unlink()
    except FileExistsError:
        return f"cannot use {path} as a folder: a file of that name exists"
    except OSError as exc:
        return f"cannot write into {path}: {exc.strerror or exc}"
    if not path.is_dir():
        return f"cannot use {path} as a folder: it is not a directory"
    return None


def _check_writable_file(path: Path) -> str | None:
    """Check ``path`` can be written as a file (without leaving it behind if it did not
    exist); the problem in words, or ``None``."""
    if path.is_dir():
        return f"cannot write {path}: it is a directory"
    existed = path.exists()
    try:
        with open(path, "a"):
            pass
        if not existed:
            path.unlink()
    except OSError as exc:
        return f"cannot write {path}: {exc.strerror or exc}"
    return None


def _parser() -> argparse.ArgumentParser:
    from taskprio.missions.registry import describe_names

    parser = _ArgumentParser(
        prog="taskprio",
        description="Task-priority control of a Turtlebot 2 + uArm Swift Pro: missions, "
                    "logs, plots.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    m = sub.add_parser("mission", help="run a mission in simulation")
    m.add_argument("name", help=f"mission: {describe_names()}")
    m.add_argument("--scenario", type=Path, help="scenario TOML file, or a shipped scenario's "
                   "name such as task_i_rooms (default: the report's)")
    m.add_argument("--sim", choices=("mujoco", "kinematic"), default="mujoco",
                   help="simulator (default mujoco)")
    m.add_argument("--seed", type=int, help="random seed (overrides the scenario's)")
    m.add_argument("--out", type=Path, help="run folder (default runs/<mission>-<time>)")
    m.add_argument("--video", action="store_true",
                   help="record video.mp4 from a camera following the robot (mujoco)")
    m.add_argument("--quiet", action="store_true", help="no progress display")
    m.add_argument("--no-plots", action="store_true",
                   help="do not draw the report's three PNG plots (`taskprio plot` redraws "
                        "them from the log later); a mission's own outputs (map.png) stay")
    m.add_argument("--log-rate", type=float, metavar="HZ",
                   help="rate of the logged state topics (default: the scenario's, 20 Hz)")
    m.add_argument("--camera-rate", type=float, metavar="HZ",
                   help="rate of the logged camera images, 0 for none (default: the "
                        "scenario's, 1 Hz); each image costs 15-30 ms to render in MuJoCo")

    p = sub.add_parser("plot", help="redraw the report's three figures from a run's log")
    p.add_argument("run_dir", type=Path, help="run folder (or its run.mcap)")
    p.add_argument("--out", type=Path, help="where to write the PNGs (default: the run folder)")

    s = sub.add_parser("scenario", help="print the default scenario file of a mission, or "
                                        "a shipped scenario by name")
    s.add_argument("name", help=f"mission: {describe_names()}; or a shipped scenario: "
                   f"{_shipped_names()}")

    x = sub.add_parser("mjcf", help="write the MuJoCo model (MJCF + textures) of a mission's "
                                    "world, to open in MuJoCo's viewer")
    x.add_argument("name", nargs="?", help=f"mission: {describe_names()}")
    x.add_argument("--scenario", type=Path, help="scenario TOML file (default: the report's)")
    x.add_argument("--empty", action="store_true", help="the robot alone in an empty world")
    x.add_argument("--out", type=Path, required=True, help="folder to write into")

    w = sub.add_parser("sweep", help="run a mission on many random layouts and tabulate the "
                                     "outcomes")
    w.add_argument("name", help=f"mission: {describe_names()}")
    w.add_argument("-n", "--n", type=int, default=20, help="number of layouts (default 20)")
    w.add_argument("--seed", type=int, default=0, help="generator seed (default 0)")
    w.add_argument("--sim", choices=("mujoco", "kinematic"), default="kinematic",
                   help="simulator (default kinematic)")
    w.add_argument("--workers", type=int, help="processes (default: the CPU count)")
    w.add_argument("--ray", metavar="ADDRESS",
                   help="run on a Ray cluster ('local': a local Ray runtime); needs ray")
    w.add_argument("--out", type=Path, help="sweep folder (default runs/sweep-<mission>-<time>)")
    w.add_argument("--quiet", action="store_true", help="no progress bar")

    b = sub.add_parser("bench", help="time the controller step: Python reference, compiled "
                                     "backend, textbook Algorithm 2, mink, a batch of robots")
    b.add_argument("--json", type=Path, help="write the figures to this JSON file")
    b.add_argument("--repeat", type=int, default=15, help="number of timed batches")

    r = sub.add_parser("repair", help="rewrite a damaged run log (killed run, partial copy) "
                                      "as a complete MCAP")
    r.add_argument("path", type=Path, help="run folder (or its .mcap file)")
    r.add_argument("--force", action="store_true",
                   help="rewrite even a log that is already complete")

    from taskprio.ros.cli import add_parser as add_ros_parser

    add_ros_parser(sub)
    parser.subcommands = sub.choices  # type: ignore[attr-defined]
    return parser


def _mission(args: argparse.Namespace) -> int:
    from taskprio.missions import ScenarioError, default_run_dir, load_scenario, run_mission
    from taskprio.missions.interrupts import Interrupted, interrupt_guard
    from taskprio.missions.reporting import print_outcome

    # Signals are recorded from here on and acted on at safe points: a Ctrl-C while the
    # scenario loads or the simulator starts still leaves a run folder with a summary. When
    # the process ends right after, late signals are ignored rather than allowed to kill it
    # in the middle of its exit.
    with interrupt_guard(ignore_after=args.exiting):
        if args.seed is not None and args.seed < 0:
            return _error(f"--seed must be >= 0, got {args.seed}")
        try:
            scenario = load_scenario(args.scenario, mission=args.name)
        except ScenarioError as exc:
            return _error(str(exc))
        try:
            scenario = scenario.with_rates(args.log_rate, args.camera_rate)
        except ScenarioError as exc:
            return _error(f"--log-rate/--camera-rate: {exc}")
        run_dir = args.out if args.out is not None else default_run_dir(scenario.name)
        problem = _check_writable_dir(run_dir)
        if problem:
            return _error(f"--out: {problem}")
        if args.video and args.sim != "mujoco":
            print("taskprio: warning: --video needs --sim mujoco; no video recorded",
                  file=sys.stderr)
        try:
            result = run_mission(scenario, sim=args.sim, out_dir=run_dir, seed=args.seed,
                                 video=args.video, quiet=args.quiet,
                                 make_plots=not args.no_plots)
        except Interrupted as exc:
            done = ("the log and summary of the run are complete" if exc.summary_written
                    else "no summary was written")
            print(f"taskprio: {exc.reason}; {done} (run folder {exc.run_dir or run_dir})",
                  file=sys.stderr)
            return exc.exit_status
        except Exception as exc:  # a bug or a simulator error: one line, the trace on file
            return _run_error(exc, run_dir)
    print_outcome(result.summary, result.run_dir)
    return EXIT_OK if result.summary["success"] else EXIT_FAILED


def _run_error(exc: Exception, run_dir: Path) -> int:
    """Report a run that stopped on an error (the robot was stopped, the log and summary
    are complete): one line on stderr, the traceback in ``run_dir/traceback.txt``."""
    import traceback

    from taskprio.missions.reporting import crash_reason

    where = run_dir / "traceback.txt"
    try:
        where.write_text("".join(traceback.format_exception(exc)))
        trace = f"traceback in {where}"
    except OSError:
        trace = "no traceback written"
    print(f"taskprio: {crash_reason(exc)}; the log and summary are complete (run folder "
          f"{run_dir}; {trace})", file=sys.stderr)
    return EXIT_FAILED


def _plot(args: argparse.Namespace) -> int:
    from taskprio.plots import plot_run

    try:
        paths = plot_run(args.run_dir, args.out or (args.run_dir if args.run_dir.is_dir()
                                                     else args.run_dir.parent))
    except (FileNotFoundError, ValueError) as exc:
        print(f"taskprio: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for path in paths:
        print(path)
    return EXIT_OK


def _shipped_names() -> str:
    from taskprio.missions.scenario import shipped_scenarios

    return ", ".join(shipped_scenarios())


def _scenario(args: argparse.Namespace) -> int:
    from taskprio.missions import ScenarioError, default_scenario_path
    from taskprio.missions.scenario import shipped_scenarios

    shipped = shipped_scenarios()
    try:
        path = default_scenario_path(args.name)
    except ScenarioError as exc:
        if args.name not in shipped:
            print(f"taskprio: error: {exc} (or give a shipped scenario: {_shipped_names()})",
                  file=sys.stderr)
            return EXIT_BAD_INPUT
        path = shipped[args.name]
    print(path.read_text(), end="")
    return EXIT_OK


def _mjcf(args: argparse.Namespace) -> int:
    from taskprio.missions import ScenarioError, load_scenario
    from taskprio.sim.mujoco.model import write_mjcf
    from taskprio.sim.world import World

    if args.empty:
        world, name = World(), "turtlebot_swiftpro"
    elif args.name is None and args.scenario is None:
        return _error("give a mission NAME, --scenario FILE or --empty")
    else:
        try:
            scenario = load_scenario(args.scenario, mission=args.name)
        except ScenarioError as exc:
            return _error(str(exc))
        world, name = scenario.world, f"world_{scenario.name.replace('*', 'star')}"
    problem = _check_writable_dir(args.out)
    if problem:
        return _error(f"--out: {problem}")
    try:
        path = write_mjcf(world, args.out, name)
    except OSError as exc:
        return _error(f"--out: cannot write the model into {args.out}: {exc.strerror or exc}")
    print(path)
    return EXIT_OK


def _sweep(args: argparse.Namespace) -> int:
    from taskprio.missions import default_run_dir
    from taskprio.missions.sweep import format_table, run_sweep

    if args.seed < 0:
        print(f"taskprio: error: --seed must be >= 0, got {args.seed}", file=sys.stderr)
        return 2
    out = args.out or default_run_dir(f"sweep-{args.name}")
    try:
        result = run_sweep(args.name, args.n, seed=args.seed, sim=args.sim,
                           workers=args.workers, out_dir=out, ray_address=args.ray,
                           progress=None if args.quiet else sys.stderr)
    except (ValueError, RuntimeError) as exc:
        print(f"taskprio: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("taskprio: sweep interrupted", file=sys.stderr)
        return 130
    print(format_table(json.loads((out / "sweep.json").read_text())["table"]))
    failed = [r for r in result.records if not r["success"]]
    print(f"{len(result.records) - len(failed)}/{len(result.records)} succeeded; results in "
          f"{out} (sweep.csv, sweep.json, failures.png"
          + (", failed/*.toml)" if failed else ")"))
    return 0 if not failed else 1


def _bench(args: argparse.Namespace) -> int:
    from taskprio.benchmark import main as bench_main

    if args.json is not None:
        problem = _check_writable_file(args.json)
        if problem:
            return _error(f"--json: {problem}")
    try:
        argv = ["--repeat", str(max(1, args.repeat))]
        return bench_main(argv + (["--json", str(args.json)] if args.json else []))
    except OSError as exc:
        return _error(f"--json: cannot write {args.json}: {exc.strerror or exc}")


def _repair(args: argparse.Namespace) -> int:
    from taskprio.logging import repair_log

    try:
        result = repair_log(args.path, force=args.force)
    except (FileNotFoundError, ValueError) as exc:
        return _error(str(exc))
    except OSError as exc:
        return _error(f"cannot repair {args.path}: {exc.strerror or exc}")
    if result.was_complete:
        print(f"{result.path}: already complete ({result.messages} messages up to "
              f"t = {result.end_time_s:.2f} s); nothing rewritten")
    else:
        print(f"{result.path}: rewritten as a complete MCAP with {result.messages} messages "
              f"up to t = {result.end_time_s:.2f} s (reading stopped at: {result.error}); "
              f"the damaged original is {result.backup}")
    if result.summary_written:
        print(f"{result.path.parent / 'summary.json'}: written (the run was killed)")
    return EXIT_OK


def _ros(args: argparse.Namespace) -> int:
    from taskprio.ros.cli import main as ros_main

    return ros_main(args)


def main(argv: list[str] | None = None, *, exiting: bool | None = None) -> int:
    """Entry point of the ``taskprio`` command; returns the exit status.

    Args:
        argv: the arguments (default ``sys.argv[1:]``).
        exiting: the process exits after this call (default: when ``argv`` is ``None``, as
            for the console script): after a mission, SIGINT and SIGTERM are then ignored
            for the few milliseconds left, so that no late signal interrupts the exit (a
            test calling ``main([...])`` keeps its handlers).
    """
    os.environ.setdefault("MUJOCO_GL", "egl")
    try:
        parser = _parser()
        try:
            args, extra = parser.parse_known_args(argv)
            if extra:  # name the subcommand whose options were wrong
                subcommand = parser.subcommands[args.command]  # type: ignore[attr-defined]
                subcommand.error(f"unrecognized arguments: {' '.join(extra)}")
        except SystemExit as exc:  # argparse: --help is 0, a usage error is 2
            return int(exc.code or 0)
        args.exiting = argv is None if exiting is None else exiting
        handler = {"mission": _mission, "plot": _plot, "scenario": _scenario, "mjcf": _mjcf,
                   "bench": _bench, "repair": _repair, "ros": _ros,
                   "sweep": _sweep}[args.command]
        return handler(args)
    except KeyboardInterrupt:  # outside a mission run: nothing to finish
        print("taskprio: interrupted before anything was run (no run folder was made)",
              file=sys.stderr)
        return EXIT_SIGINT


if __name__ == "__main__":
    sys.exit(main())
