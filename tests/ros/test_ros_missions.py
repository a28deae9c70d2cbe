"""The whole ROS path, with real processes: roscore, ``taskprio ros sim`` and ``taskprio ros
mission`` (and an observer node), each stopped by PID at the end."""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from taskprio.missions import default_scenario_path
from tests.ros.rosproc import OBSERVER, output, read_jsonl, wait_for

JS = "/turtlebot/joint_states"
WHEELS = "/turtlebot/kobuki/commands/wheel_velocities"
ARM = "/turtlebot/swiftpro/joint_velocity_controller/command"
PUMP = "/turtlebot/swiftpro/vacuum_gripper/set_pump"
JOINTS = ["swiftpro/joint1", "swiftpro/joint2", "swiftpro/joint3", "swiftpro/joint4",
          "turtlebot/kobuki/wheel_left_joint", "turtlebot/kobuki/wheel_right_joint"]


def scenario_with_ros(tmp_path: Path, mission: str, ros: str) -> Path:
    """The shipped scenario of ``mission`` with a ``[ros]`` section appended."""
    path = tmp_path / f"{mission}_ros.toml"
    path.write_text(default_scenario_path(mission).read_text() + "\n[ros]\n" + ros + "\n")
    return path


def start_sim(procs, *args: str):
    sim = procs.taskprio("sim", "ros", "sim", *args)
    wait_for(lambda: "serving" in output(sim) or sim.poll() is not None, 30, "the sim node")
    assert sim.poll() is None, output(sim)
    return sim


def run_probe(procs, tmp_path: Path, name: str, script: str, timeout: float) -> dict:
    """Run ``script`` (a RosRobot client printing one JSON line last) to its end; that
    line, parsed."""
    path = tmp_path / f"{name.replace(' ', '_')}.py"
    path.write_text(script)
    probe = procs.start(name, sys.executable, str(path))
    assert probe.wait(timeout) == 0, output(probe)
    return json.loads(output(probe).strip().splitlines()[-1])


def start_observer(procs, tmp_path: Path) -> Path:
    path = tmp_path / "observed.jsonl"
    procs.start("observer", sys.executable, str(OBSERVER), str(path))
    wait_for(lambda: path.exists() and "ready" in path.read_text(), 20, "the observer")
    return path


def commands(observed: Path, topic: str) -> list[dict]:
    return [r for r in read_jsonl(observed) if r["topic"] == topic]


def moving(observed: Path) -> bool:
    return any(any(abs(v) > 1e-6 for v in r["data"])
               for r in commands(observed, WHEELS) + commands(observed, ARM))


def test_mission_g_over_ros_kinematic(procs, master, tmp_path: Path, roscore) -> None:
    """G succeeds over ROS (4x real time, /clock); the names and types on the wire are the
    course's; the run folder is the same as in simulation."""
    sim = start_sim(procs, "--world", "G", "--sim", "kinematic", "--speed", "4")
    observed = start_observer(procs, tmp_path)
    run = tmp_path / "run"
    mission = procs.taskprio("mission", "ros", "mission", "G", "--out", str(run))
    wait_for(lambda: "Adjust_EE ..." in output(mission) or mission.poll() is not None, 30,
             "the mission to start")

    # -- what travels: types, publishers, subscribers, the pump service
    expected = {
        JS: ("sensor_msgs/JointState", "/taskprio_sim", "/taskprio_mission"),
        WHEELS: ("std_msgs/Float64MultiArray", "/taskprio_mission", "/taskprio_sim"),
        ARM: ("std_msgs/Float64MultiArray", "/taskprio_mission", "/taskprio_sim"),
        "/turtlebot/kobuki/odom_ground_truth": ("nav_msgs/Odometry", "/taskprio_sim",
                                                "/taskprio_mission"),
        "/turtlebot/kobuki/sensors/rplidar": ("sensor_msgs/LaserScan", "/taskprio_sim",
                                              "/taskprio_mission"),
        "/clock": ("rosgraph_msgs/Clock", "/taskprio_sim", "/taskprio_mission"),
        "/taskprio/cmd/zeta": ("std_msgs/Float64MultiArray", "/taskprio_mission", None),
        "/taskprio/ee_pose": ("geometry_msgs/PoseStamped", "/taskprio_mission", None),
    }

    def wiring() -> tuple[dict, dict, dict, list]:
        pubs, subs, services = master.getSystemState()
        return dict(master.getTopicTypes()), dict(pubs), dict(subs), services

    def wired() -> bool:  # a loaded machine registers the mission's topics a little late
        types, pubs, subs, _ = wiring()
        return all(types.get(t) == m and p in pubs.get(t, []) and (not s or s in subs.get(t, []))
                   for t, (m, p, s) in expected.items())

    with contextlib.suppress(AssertionError):  # the asserts below say what is missing
        wait_for(wired, 30, "the mission's topics")
    types, pubs, subs, services = wiring()
    for topic, (msg_type, publisher, subscriber) in expected.items():
        assert types.get(topic) == msg_type, (topic, types.get(topic))
        assert publisher in pubs.get(topic, []), (topic, pubs.get(topic))
        if subscriber:
            assert subscriber in subs.get(topic, []), (topic, subs.get(topic))
    assert "/taskprio_sim" in dict(services).get(PUMP, [])
    os.environ["ROS_MASTER_URI"] = roscore["ROS_MASTER_URI"]
    import rosservice

    assert rosservice.get_service_type(PUMP) == "std_srvs/SetBool"

    assert mission.wait(120) == 0, output(mission)
    text = output(mission)
    assert "Pick_Object: holding 'box'" in text and "mission G: SUCCESS" in text
    assert re.search(r"^SUCCESS: mission G over ROS in [\d.]+ s \([\d.]+ s wall\); loop "
                     r"[\d.]+ Hz, p99 jitter [\d.]+ ms; run folder ", text, re.M), text
    types = dict(master.getTopicTypes())
    assert types.get("/taskprio/tasks/ee_position/activation") == "std_msgs/Float64", types
    summary = json.loads((run / "summary.json").read_text())
    assert summary["success"] and summary["simulator"] == "ros"
    assert summary["placed_error_m"] < 0.03  # ground truth from the sim node
    ros = summary["ros"]
    assert ros["ground_truth"] and ros["use_sim_time"] and ros["abort"] is None
    assert ros["timing"]["ticks"] > 1000
    for name in ("run.mcap", "errors.png", "velocities.png", "xy_path.png"):
        assert (run / name).stat().st_size > 0, name
    from taskprio.logging import read_log

    log = read_log(run / "run.mcap")
    assert log.complete
    assert {"/turtlebot/joint_states", "/taskprio/cmd/zeta",
            "/turtlebot/kobuki/odom_ground_truth"} <= log.topics()

    # -- the joint states' names, the commands' layout, and a stopped robot at the end
    records = read_jsonl(observed)
    names = {tuple(r["name"]) for r in records if r["topic"] == JS}
    assert names == {tuple(JOINTS)}
    assert {r["label"] for r in commands(observed, WHEELS)} == {"left,right"}
    assert {r["label"] for r in commands(observed, ARM)} == {"dq1,dq2,dq3,dq4"}
    assert commands(observed, WHEELS)[-1]["data"] == [0.0, 0.0]
    assert commands(observed, ARM)[-1]["data"] == [0.0, 0.0, 0.0, 0.0]
    assert sim.poll() is None


def test_frozen_sim_gets_zero_commands_and_sigterm_stops_the_robot(procs, tmp_path) -> None:
    """SIGSTOP on the sim node (real time): zero wheel and arm commands reach the robot's
    topics within 0.2 s of the last joint state and nothing else until it resumes; SIGTERM
    on the mission then leaves the robot stopped and a complete log."""
    sim = start_sim(procs, "--world", "G", "--sim", "kinematic")
    observed = start_observer(procs, tmp_path)
    run = tmp_path / "run"
    mission = procs.taskprio("mission", "ros", "mission", "G", "--out", str(run),
                             "--no-plots")
    wait_for(lambda: moving(observed) or mission.poll() is not None, 30, "motion")
    assert mission.poll() is None, output(mission)
    time.sleep(0.3)
    os.kill(sim.pid, signal.SIGSTOP)
    frozen = time.time()  # no joint state leaves the sim after this
    time.sleep(1.0)
    os.kill(sim.pid, signal.SIGCONT)
    resumed = time.time()

    def zero_at(topic: str) -> float:
        after = [r for r in commands(observed, topic) if frozen <= r["t"] <= resumed]
        zeros = [r["t"] for r in after if not any(r["data"])]
        assert zeros, f"no zero command on {topic} while the sim was frozen"
        late = [r for r in after if r["t"] > zeros[0] and any(r["data"])]
        assert not late, f"non-zero commands on {topic} after the watchdog stop: {late[:2]}"
        return zeros[0]

    for topic in (WHEELS, ARM):
        # 0.2 s after the last joint state (sent before the freeze), plus the watchdog's
        # 5 ms check interval and some scheduling slack on a shared machine
        assert zero_at(topic) - frozen < 0.2 + 0.05, (topic, zero_at(topic) - frozen)
    # fresh joint states again: the mission moves the robot again
    wait_for(lambda: any(r["t"] > resumed and any(r["data"])
                         for r in commands(observed, ARM) + commands(observed, WHEELS)),
             10, "commands after the sim resumed")
    assert "watchdog: joint states are" in output(mission)

    stopped = time.time()
    assert procs.stop(mission, signal.SIGTERM, timeout=20) == 143, output(mission)
    assert "the robot was stopped" in output(mission)
    assert commands(observed, WHEELS)[-1]["data"] == [0.0, 0.0]
    assert commands(observed, ARM)[-1]["data"] == [0.0, 0.0, 0.0, 0.0]
    time.sleep(0.2)
    states = [r for r in read_jsonl(observed) if r["topic"] == JS and r["t"] > stopped + 0.5]
    assert states and all(not any(r["velocity"]) for r in states)
    summary = json.loads((run / "summary.json").read_text())
    assert not summary["success"] and summary["ros"]["abort"] == "SIGTERM"
    assert any("joint states are" in e for e in summary["ros"]["watchdog_events"])
    from taskprio.logging import read_log

    log = read_log(run / "run.mcap")
    assert log.complete and "/turtlebot/joint_states" in log.topics()
    assert sim.poll() is None


def test_killed_mission_leaves_the_robot_stopped(procs, tmp_path) -> None:
    """SIGKILL on the mission (no chance to clean up): the robot side's command timeout
    stops the robot, and the log up to the kill is readable."""
    start_sim(procs, "--world", "G", "--sim", "kinematic")
    observed = start_observer(procs, tmp_path)
    run = tmp_path / "run"
    mission = procs.taskprio("mission", "ros", "mission", "G", "--out", str(run),
                             "--no-plots")
    wait_for(lambda: moving(observed) or mission.poll() is not None, 30, "motion")
    time.sleep(2.5)  # the log is flushed every second (RunLogger.flush_interval)
    os.killpg(mission.pid, signal.SIGKILL)
    killed = time.time()
    time.sleep(1.2)
    states = [r for r in read_jsonl(observed) if r["topic"] == JS]
    before = [r for r in states if r["t"] < killed]
    assert any(any(r["velocity"]) for r in before[-50:]), "the robot was not moving"
    after = [r for r in states if r["t"] > killed + 0.5 + 0.2]  # command_timeout_s + slack
    assert after and all(not any(r["velocity"]) for r in after)
    from taskprio.logging import read_log

    log = read_log(run / "run.mcap")  # complete up to the last chunk (about 1 s old)
    states = [m for m in log.messages if m.topic == "/turtlebot/joint_states"]
    assert len(states) >= 20  # >= 1 s at the log rate of 20 Hz


def test_missing_joint_states_topic_is_named(procs, tmp_path) -> None:
    path = scenario_with_ros(tmp_path, "G", 'joint_states_topic = "/nobody/joint_states"\n'
                             "startup_timeout_s = 1.0")
    t0 = time.monotonic()
    mission = procs.taskprio("mission", "ros", "mission", "G", "--scenario", str(path),
                             "--out", str(tmp_path / "run"))
    assert mission.wait(30) == 3
    assert time.monotonic() - t0 < 20
    text = output(mission)
    assert "no sensor_msgs/JointState on /nobody/joint_states within 1.0 s" in text
    assert "Traceback" not in text


def test_missing_command_subscriber_is_named(procs, tmp_path) -> None:
    start_sim(procs, "--sim", "kinematic")
    path = scenario_with_ros(tmp_path, "G", 'wheel_command_topic = "/nobody/wheels"\n'
                             "startup_timeout_s = 1.0")
    mission = procs.taskprio("mission", "ros", "mission", "G", "--scenario", str(path))
    assert mission.wait(30) == 3
    text = output(mission)
    assert "nobody subscribes to /nobody/wheels (std_msgs/Float64MultiArray)" in text
    assert "Traceback" not in text


def test_bad_ros_section_is_bad_input(procs, tmp_path) -> None:
    path = scenario_with_ros(tmp_path, "G", 'joint_states_topic = "no slash"')
    mission = procs.taskprio("mission", "ros", "mission", "G", "--scenario", str(path))
    assert mission.wait(30) == 2
    assert "ros.joint_states_topic = 'no slash': must be a global ROS name" in output(mission)


@pytest.mark.slow
def test_mission_h_over_ros_mujoco(procs, master, tmp_path) -> None:
    """H over ROS in MuJoCo: camera images and camera info over ROS, ArUco detection.

    At 3x real time (37 s instead of 53 s at 2x; load 3.2 on 2 cores: one watchdog stop
    for joint states 203 ms old, and success)."""
    start_sim(procs, "--world", "H", "--sim", "mujoco", "--speed", "3")
    run = tmp_path / "run"
    mission = procs.taskprio("mission", "ros", "mission", "H", "--out", str(run),
                             "--no-plots")
    wait_for(lambda: "Detect_ArUco" in output(mission) or mission.poll() is not None, 200,
             "the first detection")
    types = dict(master.getTopicTypes())
    subs = dict(master.getSystemState()[1])
    for topic, msg_type in (("/turtlebot/kobuki/sensors/realsense/color/image_color",
                             "sensor_msgs/Image"),
                            ("/turtlebot/kobuki/sensors/realsense/color/camera_info",
                             "sensor_msgs/CameraInfo")):
        assert types.get(topic) == msg_type
        assert "/taskprio_mission" in subs.get(topic, [])
    assert mission.wait(420) == 0, output(mission)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["success"], summary["failure_reason"]
    assert summary["placed_error_m"] < 0.05
    assert summary["detection_error_m"] < 0.03
    assert np.isfinite(summary["ros"]["timing"]["rate_hz"])


DEPTH_PROBE = """
import json
import numpy as np
from taskprio.missions import load_scenario
from taskprio.ros import RosRobot
from taskprio.sim.mujoco import MujocoSim

robot = RosRobot()
info, depth = robot.camera_info(), robot.depth_image()
reference = MujocoSim(load_scenario(mission="H").world)
expected = reference.depth_image()
both = np.isfinite(depth) & np.isfinite(expected)
print(json.dumps({
    "shape": list(depth.shape), "camera": [info.height, info.width], "dtype": str(depth.dtype),
    "finite": float(np.isfinite(depth).mean()),
    "same_nan": bool(np.array_equal(np.isfinite(depth), np.isfinite(expected))),
    "error": np.quantile(np.abs(depth[both] - expected[both]), [0.5, 0.9, 0.99, 1.0]).tolist(),
}))
reference.close()
robot.close()
"""


@pytest.mark.slow
def test_depth_images_over_ros_are_the_simulators(procs, tmp_path) -> None:
    """The MuJoCo sim node publishes its depth image (32FC1, metres) aligned to the colour
    camera; RosRobot.depth_image reads back what the simulator renders at its start pose
    (quantiles 0.5, 0.9, 0.99, 1 of the error in "error")."""
    pytest.importorskip("taskprio.sim.mujoco")
    start_sim(procs, "--world", "H", "--sim", "mujoco")
    r = run_probe(procs, tmp_path, "depth probe", DEPTH_PROBE, 120)
    assert r["shape"] == r["camera"] and r["dtype"] == "float32"
    assert r["finite"] > 0.5 and r["same_nan"], r
    # The same to the float32 almost everywhere; a few edge pixels differ (the node has
    # stepped the physics since its start: the arm settles under gravity).
    assert r["error"][2] < 1e-4, r


BROKEN_MISSION = """
import sys
import taskprio.missions.context as context
from taskprio.missions import load_scenario
from taskprio.ros import RosSettings, run_ros_mission

original, calls = context.MissionContext.command_whole, [0]

def command_whole(self, zeta):
    calls[0] += 1
    if calls[0] > 100:
        raise RuntimeError("a bug in the controller")
    original(self, zeta)

context.MissionContext.command_whole = command_whole
run_ros_mission(load_scenario(mission="G"), RosSettings(), out_dir=sys.argv[1], quiet=True,
                make_plots=False)
"""


def assert_stopped(observed: Path, ended: float) -> None:
    """The last commands are zeros, and the robot's joint states show it still."""
    assert commands(observed, WHEELS)[-1]["data"] == [0.0, 0.0]
    assert commands(observed, ARM)[-1]["data"] == [0.0, 0.0, 0.0, 0.0]
    time.sleep(0.3)
    states = [r for r in read_jsonl(observed) if r["topic"] == JS and r["t"] > ended + 0.1]
    assert states and all(not any(r["velocity"]) for r in states)


def test_exception_in_the_mission_stops_the_robot(procs, tmp_path) -> None:
    start_sim(procs, "--world", "G", "--sim", "kinematic", "--speed", "2")
    observed = start_observer(procs, tmp_path)
    script = tmp_path / "broken.py"
    script.write_text(BROKEN_MISSION)
    run = tmp_path / "run"
    mission = procs.start("broken", sys.executable, str(script), str(run))
    assert mission.wait(60) == 1
    ended = time.time()
    assert "RuntimeError: a bug in the controller" in output(mission)
    assert moving(observed)
    assert_stopped(observed, ended)
    from taskprio.logging import read_log

    assert read_log(run / "run.mcap").complete


def held(observed: Path) -> str | None:
    """The last object-on-the-cup message of the sim node (None: none yet)."""
    records = [r for r in read_jsonl(observed) if r["topic"] == "/taskprio_sim/held_object"]
    return records[-1]["data"] if records else None


def run_until_holding(procs, tmp_path: Path, ros: str):
    start_sim(procs, "--world", "G", "--sim", "kinematic", "--speed", "4")
    observed = start_observer(procs, tmp_path)
    run = tmp_path / "run"
    scenario = scenario_with_ros(tmp_path, "G", ros)
    mission = procs.taskprio("mission", "ros", "mission", "G", "--scenario", str(scenario),
                             "--out", str(run), "--no-plots")
    wait_for(lambda: "holding 'box'" in output(mission) or mission.poll() is not None, 60,
             "the pick")
    assert mission.poll() is None, output(mission)
    time.sleep(0.3)
    assert held(observed) == "box" and moving(observed)
    return mission, observed, run


def test_node_shutdown_stops_the_robot_and_keeps_the_pump(procs, tmp_path, roscore) -> None:
    """``rosnode kill`` while carrying the object: the robot stops, the pump stays on
    (the default: a carried object is not dropped), the log and summary are complete."""
    mission, observed, run = run_until_holding(procs, tmp_path, "")
    os.environ["ROS_MASTER_URI"] = roscore["ROS_MASTER_URI"]
    import rosnode

    rosnode.kill_nodes(["/taskprio_mission"])
    assert mission.wait(30) == 130, output(mission)
    assert_stopped(observed, time.time())
    assert held(observed) == "box"
    summary = json.loads((run / "summary.json").read_text())
    assert not summary["success"] and summary["ros"]["abort"] == "ROS node shutdown"
    assert any("ROS node shutdown" in e for e in summary["ros"]["watchdog_events"]), summary


def test_pump_off_on_abort(procs, tmp_path) -> None:
    """With ``pump_off_on_abort = true`` SIGTERM also switches the pump off."""
    mission, observed, _ = run_until_holding(procs, tmp_path, "pump_off_on_abort = true")
    assert procs.stop(mission, signal.SIGTERM, timeout=20) == 143, output(mission)
    assert_stopped(observed, time.time())
    wait_for(lambda: held(observed) == "", 5, "the pump to be switched off")


def test_mission_g_without_ground_truth(procs, tmp_path) -> None:
    """What the real robot offers (no ground truth, no grip sensor): G still succeeds, and
    the summary has no ground-truth fields. At 6x real time (4 s less than at 4x): what
    it checks is the summary, not the timing, which test_mission_g_over_ros_kinematic
    checks at 4x; at a load of 7 on 2 cores a run had one watchdog stop and succeeded."""
    start_sim(procs, "--world", "G", "--sim", "kinematic", "--speed", "6",
              "--no-ground-truth")
    run = tmp_path / "run"
    mission = procs.taskprio("mission", "ros", "mission", "G", "--out", str(run),
                             "--no-plots", "--quiet")
    assert mission.wait(120) == 0, output(mission)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["success"] and not summary["ros"]["ground_truth"]
    assert "placed_error_m" not in summary and "final_object_positions" not in summary
    from taskprio.logging import read_log

    assert "/turtlebot/kobuki/odom_ground_truth" not in read_log(run / "run.mcap").topics()


ROBOT_PROBE = """
import json, math
import numpy as np
from taskprio.interface import CommandError
from taskprio.missions import load_scenario
from taskprio.ros import RosRobot
from taskprio.sim import KinematicSim

world = load_scenario(mission="G").world
robot = RosRobot()
reference = KinematicSim(world)
scan, expected = robot.lidar_scan(), reference.lidar_scan()
try:
    robot.command_wheel_velocities(math.nan, 0.0)
    nan_rejected = False
except CommandError:
    nan_rejected = True
robot.set_suction(True)
pump_on = robot.suction_on
robot.set_suction(False)
try:
    robot.camera_info()
    camera = "offered"
except Exception as exc:
    camera = f"{type(exc).__name__}: {exc}"
try:
    robot.depth_image()
    depth = "offered"
except Exception as exc:
    depth = f"{type(exc).__name__}: {exc}"
print(json.dumps({
    "angles": np.max(np.abs(scan.angles - expected.angles)).item(),
    "finite_equal": bool(np.array_equal(np.isfinite(scan.ranges), np.isfinite(expected.ranges))),
    "ranges": np.max(np.abs(np.where(np.isfinite(scan.ranges), scan.ranges, 0)
                            - np.where(np.isfinite(expected.ranges), expected.ranges, 0))).item(),
    "pose": robot.ground_truth_pose().tolist(), "box": robot.object_position("box").tolist(),
    "arm": robot.arm_joint_positions().tolist(), "is_simulated": robot.is_simulated,
    "nan_rejected": nan_rejected, "pump_on": pump_on, "pump_off": not robot.suction_on,
    "camera": camera, "depth": depth, "sent": [v.tolist() for v in robot.sent_commands],
}))
robot.close()
"""


def test_ros_robot_reads_what_the_simulator_has(procs, tmp_path) -> None:
    """RosRobot's sensors over ROS equal the simulator's own (lidar angles included), the
    pump service works, a NaN command is rejected before it is sent."""
    start_sim(procs, "--world", "G", "--sim", "kinematic")
    r = run_probe(procs, tmp_path, "probe", ROBOT_PROBE, 60)
    # LaserScan carries float32: 1e-7 relative
    assert r["angles"] < 1e-6 and r["finite_equal"] and r["ranges"] < 1e-5
    assert r["pose"] == pytest.approx([0.0, 0.0, 0.0], abs=1e-9)
    assert r["box"] == pytest.approx([1.5, 0.4, -0.06], abs=1e-9)
    assert r["arm"] == pytest.approx([0.0] * 4) and r["is_simulated"]
    assert r["nan_rejected"] and r["pump_on"] and r["pump_off"]
    assert r["camera"].startswith("NotAvailableError: nobody publishes sensor_msgs/CameraInfo")
    # The kinematic simulator has no depth camera: its node does not advertise one.
    assert r["depth"].startswith("NotAvailableError: nobody publishes sensor_msgs/Image "
                                 "(depth) on /turtlebot/kobuki/sensors/realsense/")
    assert r["sent"] == [[0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]


def test_check_reports_what_the_robot_offers(procs) -> None:
    start_sim(procs, "--world", "G", "--sim", "kinematic", "--no-ground-truth")
    check = procs.taskprio("check", "ros", "check")
    assert check.wait(60) == 0, output(check)
    text = output(check)
    assert "joint states on /turtlebot/joint_states: about" in text
    assert "swiftpro/joint1" in text and "lidar: offered" in text
    assert "camera info: not offered (nobody publishes sensor_msgs/CameraInfo" in text
    assert "depth image: not offered (nobody publishes sensor_msgs/Image (depth)" in text
    assert "ground truth for evaluation: no" in text
