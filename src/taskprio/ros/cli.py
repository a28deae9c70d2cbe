"""The ``taskprio ros`` command group (registered by :mod:`taskprio.cli`)::

    taskprio ros sim [--world SCENARIO] [--sim mujoco|kinematic] [--speed X] [--rate HZ]
                     [--camera-rate HZ] [--duration S] [--no-ground-truth]
    taskprio ros mission NAME [--scenario FILE] [--out DIR] [--quiet] [--no-plots]
    taskprio ros check [--scenario FILE]     # is everything a mission needs there?

``SCENARIO`` is a mission name (its shipped scenario) or a scenario file; its ``[ros]``
section names the topics. Exit status: 0 success, 1 mission failed, 2 bad input, 3 the
robot (a topic, a service, the ROS master) is not there, 130 after Ctrl-C (or a ROS node
shutdown) and 143 after SIGTERM (the robot was stopped, the log and summary are complete).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

__all__ = ["add_parser", "main"]

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT, EXIT_NO_ROBOT, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Add ``ros sim`` and ``ros mission`` to the ``taskprio`` parser."""
    from taskprio.missions.registry import describe_names

    ros = sub.add_parser("ros", help="run on ROS 1: a mission on a robot, or a simulator node")
    rsub = ros.add_subparsers(dest="ros_command", required=True)
    s = rsub.add_parser("sim", help="serve taskprio's simulator on the robot's ROS topics")
    s.add_argument("--world", help="mission name or scenario file of the world (default: "
                                   "the robot alone); its [ros] section names the topics")
    s.add_argument("--sim", choices=("mujoco", "kinematic"), default="mujoco",
                   help="simulator (default mujoco)")
    s.add_argument("--speed", type=float, default=1.0,
                   help="simulated seconds per wall second (default 1: real time; any other "
                        "value publishes /clock and sets /use_sim_time)")
    s.add_argument("--sim-time", action="store_true",
                   help="publish /clock (and set /use_sim_time) also at --speed 1")
    s.add_argument("--rate", type=float, default=100.0,
                   help="joint-state rate, Hz of simulated time (default 100)")
    s.add_argument("--camera-rate", type=float, default=5.0,
                   help="camera image rate (MuJoCo), Hz of simulated time (default 5; 0: off)")
    s.add_argument("--duration", type=float, help="stop after this many simulated seconds")
    s.add_argument("--no-ground-truth", action="store_true",
                   help="publish no ground truth (base odometry, objects, grip): offer only "
                        "what the real robot offers")

    m = rsub.add_parser("mission", help="run a mission on whatever serves the robot's topics")
    m.add_argument("name", help=f"mission: {describe_names()}")
    m.add_argument("--scenario", type=Path, help="scenario TOML file (default: the report's)")
    m.add_argument("--out", type=Path, help="run folder (default runs/<mission>-<time>)")
    m.add_argument("--quiet", action="store_true", help="no progress display")
    m.add_argument("--no-plots", action="store_true", help="do not draw the PNG plots")

    c = rsub.add_parser("check", help="connect to the robot (nothing moves) and report what it "
                                      "offers: joint states and their rate, sensors, ground "
                                      "truth")
    c.add_argument("--scenario", type=Path, help="scenario file whose [ros] section to use")


def _error(text: str, code: int) -> int:
    print(f"taskprio: error: {text}", file=sys.stderr)
    return code


def _import_rospy() -> str | None:
    try:
        import rospy  # noqa: F401
    except ImportError as exc:
        return (f"ROS 1 is not importable from {sys.executable} ({exc}). Install Debian's "
                "ros-core python3-rospy python3-sensor-msgs python3-nav-msgs python3-std-srvs "
                "python3-tf2-msgs and use a venv made with `/usr/bin/python3 -m venv "
                "--system-site-packages` (`make setup` does both)")
    return None


def main(args: argparse.Namespace) -> int:
    """Run ``taskprio ros ...``; returns the exit status."""
    problem = _import_rospy()
    if problem:
        return _error(problem, EXIT_BAD_INPUT)
    return {"sim": _sim, "mission": _mission, "check": _check}[args.ros_command](args)


def _sim(args: argparse.Namespace) -> int:
    from taskprio.missions import ScenarioError, load_scenario
    from taskprio.missions.registry import mission_names, resolve_name
    from taskprio.sim import World, make_sim

    from .robot import RosTopicError, require_master
    from .settings import RosSettingsError, load_ros_settings
    from .sim_node import SimNode

    world, source = World(), None
    if args.world:
        try:
            if (resolve_name(args.world) in mission_names()
                    and not Path(args.world).exists()):
                scenario = load_scenario(mission=args.world)
            else:
                scenario = load_scenario(args.world)
            world, source = scenario.world, scenario.source
            settings = load_ros_settings(source)
        except (ScenarioError, RosSettingsError) as exc:
            return _error(str(exc), EXIT_BAD_INPUT)
    else:
        settings = load_ros_settings(None)
    try:
        require_master(settings.startup_timeout_s)
    except RosTopicError as exc:
        return _error(str(exc), EXIT_NO_ROBOT)
    try:
        node = SimNode(make_sim(args.sim, world), settings, speed=args.speed,
                       rate_hz=args.rate, camera_rate_hz=args.camera_rate,
                       sim_time=True if args.sim_time else None,
                       ground_truth=not args.no_ground_truth)
    except ValueError as exc:
        return _error(str(exc), EXIT_BAD_INPUT)
    try:
        node.run(duration=args.duration)
    finally:
        node.close()
    return EXIT_OK


def _mission(args: argparse.Namespace) -> int:
    from taskprio.missions import ScenarioError, load_scenario
    from taskprio.missions.interrupts import interrupt_guard
    from taskprio.missions.reporting import print_outcome

    from .mission import run_ros_mission
    from .robot import RosTopicError
    from .settings import RosSettingsError, load_ros_settings

    # As for `taskprio mission`: signals are recorded from here on and acted on at safe
    # points (the robot is stopped at the next tick); late ones are ignored at exit.
    with interrupt_guard(ignore_after=getattr(args, "exiting", False)):
        try:
            scenario = load_scenario(args.scenario, mission=args.name)
            settings = load_ros_settings(scenario.source)
        except (ScenarioError, RosSettingsError) as exc:
            return _error(str(exc), EXIT_BAD_INPUT)
        try:
            result = run_ros_mission(scenario, settings, out_dir=args.out, quiet=args.quiet,
                                     make_plots=not args.no_plots)
        except RosTopicError as exc:
            return _error(str(exc), EXIT_NO_ROBOT)
        except (RuntimeError, OSError) as exc:  # a failed service call, a dead connection
            return _error(f"mission aborted, the robot was stopped: {exc}", EXIT_FAILED)
        except KeyboardInterrupt as exc:  # Interrupted (a signal) or a ROS node shutdown
            print(f"taskprio: {getattr(exc, 'reason', 'interrupted')}; the robot was "
                  "stopped, the log and summary of the run are complete", file=sys.stderr)
            return getattr(exc, "exit_status", EXIT_INTERRUPTED)
    print_outcome(result.summary, result.run_dir)
    return EXIT_OK if result.summary["success"] else EXIT_FAILED


def _check(args: argparse.Namespace) -> int:
    import time

    import numpy as np

    from taskprio.interface import NotAvailableError

    from .robot import RosRobot, RosTopicError, master_uri
    from .settings import RosSettingsError, load_ros_settings

    try:
        settings = load_ros_settings(args.scenario)
    except RosSettingsError as exc:
        return _error(str(exc), EXIT_BAD_INPUT)
    try:
        robot = RosRobot(settings, node_name="taskprio_check")
    except RosTopicError as exc:
        return _error(str(exc), EXIT_NO_ROBOT)
    import rospy

    try:
        print(f"ROS master {master_uri()}, /use_sim_time "
              f"{bool(rospy.get_param('/use_sim_time', False))}")
        n0, t0 = robot.joint_states_received, time.monotonic()
        time.sleep(1.0)
        rate = (robot.joint_states_received - n0) / (time.monotonic() - t0)
        names = [*settings.arm_joint_names, *settings.wheel_joint_names]
        values = [*robot.arm_joint_positions(), *robot.wheel_joint_positions()]
        print(f"joint states on {settings.joint_states_topic}: about {rate:.0f} Hz")
        for name, value in zip(names, values, strict=True):
            print(f"  {name:40s} {value: .4f} rad")
        print(f"commands: {settings.wheel_command_topic}, {settings.arm_command_topic} "
              f"(subscribed); pump: {settings.pump_service} (served)")
        for what, probe in (("lidar", robot.lidar_scan), ("camera info", robot.camera_info),
                            ("camera image", robot.camera_image),
                            ("depth image", robot.depth_image),
                            ("ground truth", robot.ground_truth_pose)):
            try:
                value = probe()
                extra = ""
                if what == "lidar":
                    extra = f", {int(np.isfinite(value.ranges).sum())}/{len(value.ranges)} hits"
                elif what == "camera image":
                    extra = f", {value.shape[1]} x {value.shape[0]}"
                elif what == "depth image":
                    extra = (f", {value.shape[1]} x {value.shape[0]}, "
                             f"{100 * np.isfinite(value).mean():.0f} % of pixels with a depth")
                print(f"{what}: offered{extra}")
            except NotAvailableError as exc:
                print(f"{what}: not offered ({exc})")
        print("ground truth for evaluation: " + ("yes" if robot.is_simulated else "no"))
    finally:
        robot.close()
    return EXIT_OK
