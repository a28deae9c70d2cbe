"""The ``taskprio`` command line.

::

    taskprio mission NAME [--scenario FILE] [--sim mujoco|kinematic] [--seed N] [--out DIR]
                          [--video] [--quiet]
    taskprio plot RUN_DIR [--out DIR]
    taskprio scenario NAME            # print the default scenario file of a mission
    taskprio mjcf NAME --out DIR      # the MuJoCo model of a mission's world (or --empty)
    taskprio bench [--json FILE]      # time one controller step (Task H hierarchy)

Exit status: 0 on success, 1 when a mission fails, 2 on bad input (a bad scenario file,
an unknown mission, a missing run folder).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

__all__ = ["main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    from taskprio.missions.scenario import MISSIONS

    parser = argparse.ArgumentParser(
        prog="taskprio",
        description="Task-priority control of a Turtlebot 2 + uArm Swift Pro: missions, "
                    "logs, plots.",
    )
    sub = parser.add_subparsers(dest="command", required=True)

    m = sub.add_parser("mission", help="run a mission in simulation")
    m.add_argument("name", help=f"mission: {', '.join(MISSIONS)}")
    m.add_argument("--scenario", type=Path, help="scenario TOML file (default: the report's)")
    m.add_argument("--sim", choices=("mujoco", "kinematic"), default="mujoco",
                   help="simulator (default mujoco)")
    m.add_argument("--seed", type=int, help="random seed (overrides the scenario's)")
    m.add_argument("--out", type=Path, help="run folder (default runs/<mission>-<time>)")
    m.add_argument("--video", action="store_true",
                   help="record video.mp4 from a camera following the robot (mujoco)")
    m.add_argument("--quiet", action="store_true", help="no progress display")

    p = sub.add_parser("plot", help="redraw the report's three figures from a run's log")
    p.add_argument("run_dir", type=Path, help="run folder (or its run.mcap)")
    p.add_argument("--out", type=Path, help="where to write the PNGs (default: the run folder)")

    s = sub.add_parser("scenario", help="print the default scenario file of a mission")
    s.add_argument("name", help=f"mission: {', '.join(MISSIONS)}")

    x = sub.add_parser("mjcf", help="write the MuJoCo model (MJCF + textures) of a mission's "
                                    "world, to open in MuJoCo's viewer")
    x.add_argument("name", nargs="?", help=f"mission: {', '.join(MISSIONS)}")
    x.add_argument("--scenario", type=Path, help="scenario TOML file (default: the report's)")
    x.add_argument("--empty", action="store_true", help="the robot alone in an empty world")
    x.add_argument("--out", type=Path, required=True, help="folder to write into")

    w = sub.add_parser("sweep", help="run a mission on many random layouts and tabulate the "
                                     "outcomes")
    w.add_argument("name", help=f"mission: {', '.join(MISSIONS)}")
    w.add_argument("--n", type=int, default=20, help="number of layouts (default 20)")
    w.add_argument("--seed", type=int, default=0, help="generator seed (default 0)")
    w.add_argument("--sim", choices=("mujoco", "kinematic"), default="kinematic",
                   help="simulator (default kinematic)")
    w.add_argument("--workers", type=int, help="processes (default: the CPU count)")
    w.add_argument("--ray", metavar="ADDRESS",
                   help="run on a Ray cluster ('local': a local Ray runtime); needs ray")
    w.add_argument("--out", type=Path, help="sweep folder (default runs/sweep-<mission>-<time>)")
    w.add_argument("--quiet", action="store_true", help="no progress bar")

    b = sub.add_parser("bench", help="time one controller step against textbook Algorithm 2")
    b.add_argument("--json", type=Path, help="write the figures to this JSON file")
    return parser


def _mission(args: argparse.Namespace) -> int:
    from taskprio.missions import ScenarioError, load_scenario, run_mission

    if args.seed is not None and args.seed < 0:
        print(f"taskprio: error: --seed must be >= 0, got {args.seed}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        scenario = load_scenario(args.scenario, mission=args.name)
    except ScenarioError as exc:
        print(f"taskprio: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.video and args.sim != "mujoco":
        print("taskprio: warning: --video needs --sim mujoco; no video recorded",
              file=sys.stderr)
    try:
        result = run_mission(scenario, sim=args.sim, out_dir=args.out, seed=args.seed,
                             video=args.video, quiet=args.quiet)
    except KeyboardInterrupt:
        print("taskprio: interrupted; the log and summary of the run are complete",
              file=sys.stderr)
        return 130
    s = result.summary
    print(f"{'SUCCESS' if s['success'] else 'FAILURE'}: mission {s['mission']} in "
          f"{s['sim_time_s']:.1f} s simulated ({s['wall_time_s']:.1f} s wall); "
          f"run folder {result.run_dir}")
    if not s["success"]:
        print(f"reason: {s['failure_reason']}")
    return EXIT_OK if s["success"] else EXIT_FAILED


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


def _scenario(args: argparse.Namespace) -> int:
    from taskprio.missions import ScenarioError, default_scenario_path

    try:
        print(default_scenario_path(args.name).read_text(), end="")
    except ScenarioError as exc:
        print(f"taskprio: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_OK


def _mjcf(args: argparse.Namespace) -> int:
    from taskprio.missions import ScenarioError, load_scenario
    from taskprio.sim.mujoco.model import write_mjcf
    from taskprio.sim.world import World

    if args.empty:
        world, name = World(), "turtlebot_swiftpro"
    elif args.name is None and args.scenario is None:
        print("taskprio: error: give a mission NAME, --scenario FILE or --empty",
              file=sys.stderr)
        return EXIT_BAD_INPUT
    else:
        try:
            scenario = load_scenario(args.scenario, mission=args.name)
        except ScenarioError as exc:
            print(f"taskprio: error: {exc}", file=sys.stderr)
            return EXIT_BAD_INPUT
        world, name = scenario.world, f"world_{scenario.name.replace('*', 'star')}"
    path = write_mjcf(world, args.out, name)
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

    return bench_main(["--json", str(args.json)] if args.json else [])


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``taskprio`` command; returns the exit status."""
    os.environ.setdefault("MUJOCO_GL", "egl")
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # argparse: --help is 0, a usage error is 2
        return int(exc.code or 0)
    handler = {"mission": _mission, "plot": _plot, "scenario": _scenario, "mjcf": _mjcf,
               "bench": _bench, "sweep": _sweep}[args.command]
    return handler(args)


if __name__ == "__main__":
    sys.exit(main())
