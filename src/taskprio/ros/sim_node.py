"""``taskprio ros sim``: taskprio's simulator (kinematic or MuJoCo) as a ROS 1 node that
serves exactly the interface :class:`~taskprio.ros.RosRobot` uses.

Published (names from :class:`~taskprio.ros.settings.RosSettings`): joint states at the
simulation rate, ground-truth odometry, object poses (``tf2_msgs/TFMessage``) and the held
object (``std_msgs/String``), the lidar scan, and with MuJoCo the colour image and camera
info (only while someone subscribes). Subscribed: the wheel and arm velocity commands.
Served: the pump (``std_srvs/SetBool``).

Time: at ``speed == 1`` the node runs in real time on the wall clock; at any other speed
(or with ``sim_time=True``) it publishes ``/clock`` and sets ``/use_sim_time`` so that the
nodes started after it run on simulated time.

Safety, as on the real Kobuki: when no command arrived for ``command_timeout_s`` (wall
clock), the simulated wheels and arm stop.
"""

from __future__ import annotations

import contextlib
import math
import queue
import signal
import sys
import threading
import time
from collections.abc import Callable
from typing import TextIO

import numpy as np
import rosgraph
import rospy
from nav_msgs.msg import Odometry
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo as CameraInfoMsg
from sensor_msgs.msg import Image, JointState
from sensor_msgs.msg import LaserScan as LaserScanMsg
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, SetBoolResponse
from tf2_msgs.msg import TFMessage

from taskprio.interface import CommandError, NotAvailableError, RobotInterface
from taskprio.kinematics.unicycle import body_velocity
from taskprio.logging import topics

from .messages import (
    camera_info_msg,
    depth_to_image,
    quaternion_from_yaw,
    rgb_to_image,
    scan_to_msg,
    transform,
)
from .settings import RosSettings

__all__ = ["SimNode"]

LIDAR_FRAME = "turtlebot/kobuki/rplidar"
CAMERA_FRAME = "turtlebot/kobuki/realsense_color_optical"


class SimNode:
    """Serve ``sim`` on ROS (see the module docstring).

    Args:
        sim: the simulator (it is stepped only by this node).
        settings: the ROS names (and ``command_timeout_s``).
        speed: simulated seconds per wall second (1 = real time).
        rate_hz: joint-state (and simulation step) rate in simulated time; rounded to whole
            physics steps for MuJoCo.
        lidar_rate_hz, camera_rate_hz: sensor rates in simulated time (0: never).
        sim_time: publish ``/clock``; default: when ``speed != 1``.
        ground_truth: publish the ground truth (base odometry, objects, the object on the
            cup); ``False`` offers only what the real robot offers.
        out: where the status lines go (``None``: nowhere).
    """

    def __init__(self, sim: RobotInterface, settings: RosSettings | None = None,
                 speed: float = 1.0, rate_hz: float = 100.0, lidar_rate_hz: float = 10.0,
                 camera_rate_hz: float = 5.0, sim_time: bool | None = None,
                 ground_truth: bool = True, node_name: str = "taskprio_sim",
                 out: TextIO | None = sys.stdout) -> None:
        for name, v in (("speed", speed), ("rate_hz", rate_hz)):
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be finite and > 0, got {v!r}")
        for name, v in (("lidar_rate_hz", lidar_rate_hz), ("camera_rate_hz", camera_rate_hz)):
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"{name} must be finite and >= 0, got {v!r}")
        self.sim, self.s = sim, settings or RosSettings()
        self.speed = float(speed)
        self.sim_time = (self.speed != 1.0) if sim_time is None else bool(sim_time)
        physics = float(getattr(sim, "timestep", 0.0)) or 0.0
        step = 1.0 / rate_hz
        if physics > 0:
            step = physics * max(1, round(step / physics))
        self.step = step
        self.lidar_every = self._every(lidar_rate_hz)
        self.camera_every = self._every(camera_rate_hz)
        self.out = out
        self._cmd_lock = threading.Lock()
        #: The latest valid commands: wheel speeds and arm joint rates, rad/s.
        self._cmd = {"wheel": np.zeros(2), "arm": np.zeros(4)}
        self._last_cmd = -math.inf  # monotonic time of the last command
        self._timed_out = True
        self._pump_requests: queue.Queue = queue.Queue()
        self._stop = threading.Event()
        #: Commands received (for statistics).
        self.commands_received = 0
        self._epoch = time.time()
        # Before init_node: rospy reads /use_sim_time there (a stale value from an
        # earlier run on the same master would otherwise make this node wait for /clock).
        rosgraph.Master(f"/{node_name}").setParam("/use_sim_time", self.sim_time)
        rospy.init_node(node_name, disable_signals=True)
        s = self.s
        self._clock_pub = rospy.Publisher("/clock", Clock, queue_size=10) if self.sim_time \
            else None
        self._js_pub = rospy.Publisher(s.joint_states_topic, JointState, queue_size=10,
                                       tcp_nodelay=True)
        self.ground_truth = bool(ground_truth)
        if self.ground_truth:
            self._gt_pub = rospy.Publisher(s.ground_truth_topic, Odometry, queue_size=10)
            self._objects_pub = rospy.Publisher(s.objects_topic, TFMessage, queue_size=2)
            self._held_pub = rospy.Publisher(s.held_object_topic, String, queue_size=2)
        self._held: str | None = None
        self._lidar_pub = rospy.Publisher(s.lidar_topic, LaserScanMsg, queue_size=2)
        self._camera = None
        with contextlib.suppress(NotAvailableError):
            self._camera = sim.camera_info()
        self._image_pub = self._info_pub = self._depth_pub = None
        if self._camera is not None:
            self._image_pub = rospy.Publisher(s.camera_image_topic, Image, queue_size=1)
            if type(sim).depth_image is not RobotInterface.depth_image:  # it has one
                self._depth_pub = rospy.Publisher(s.depth_image_topic, Image, queue_size=1)
            self._info_pub = rospy.Publisher(s.camera_info_topic, CameraInfoMsg, queue_size=1,
                                             latch=True)
        self._subs = [
            rospy.Subscriber(s.wheel_command_topic, Float64MultiArray, self._on_wheels,
                             queue_size=1, tcp_nodelay=True),
            rospy.Subscriber(s.arm_command_topic, Float64MultiArray, self._on_arm,
                             queue_size=1, tcp_nodelay=True),
        ]
        self._pump_srv = rospy.Service(s.pump_service, SetBool, self._on_pump)

    def _every(self, rate: float) -> int:
        return 0 if rate <= 0 else max(1, round(1.0 / (rate * self.step)))

    # ------------------------------------------------------------------ callbacks
    def _on_command(self, msg: Float64MultiArray, what: str) -> None:
        """Keep a ``"wheel"`` or ``"arm"`` command of the right size and finite; warn of
        (at most once a second) and ignore any other."""
        values = np.asarray(msg.data, dtype=float)
        size = len(self._cmd[what])
        if values.shape != (size,) or not np.all(np.isfinite(values)):
            rospy.logwarn_throttle(1.0, f"taskprio sim: ignored a {what} command "
                                        f"{values.tolist()} (need {size} finite numbers)")
            return
        with self._cmd_lock:
            self._cmd[what], self._last_cmd = values, time.monotonic()
            self.commands_received += 1

    def _on_wheels(self, msg: Float64MultiArray) -> None:
        self._on_command(msg, "wheel")

    def _on_arm(self, msg: Float64MultiArray) -> None:
        self._on_command(msg, "arm")

    def _on_pump(self, req: object) -> SetBoolResponse:
        done = threading.Event()
        result: list[str] = []
        self._pump_requests.put((bool(req.data), done, result))  # type: ignore[attr-defined]
        if not done.wait(2.0):
            return SetBoolResponse(success=False, message="simulator busy, pump not switched")
        return SetBoolResponse(success=True, message=result[0] if result else "")

    # ------------------------------------------------------------------ loop
    def stamp(self) -> rospy.Time:
        """The stamp of what is published now (simulated or wall ROS time)."""
        if self.sim_time:
            return rospy.Time.from_sec(self._epoch + self.sim.time)
        return rospy.Time.now()

    def say(self, text: str) -> None:
        if self.out is not None:
            print(f"[taskprio ros sim] {text}", file=self.out, flush=True)

    def request_stop(self, *_: object) -> None:
        """End :meth:`run` (signal handler)."""
        self._stop.set()

    def run(self, duration: float | None = None) -> None:
        """Simulate and serve until stopped (SIGINT, SIGTERM, ROS shutdown) or for
        ``duration`` simulated seconds."""
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGINT, self.request_stop)
            signal.signal(signal.SIGTERM, self.request_stop)
        s, sim = self.s, self.sim
        clock = "publishing /clock" if self.sim_time else "wall clock"
        self.say(f"serving {type(sim).__name__} at {self.speed:g}x real time ({clock}), "
                 f"joint states at {1 / self.step:.0f} Hz on {s.joint_states_topic}; "
                 f"ROS_MASTER_URI={rosgraph.get_master_uri()}")
        t_start = sim.time
        self._publish_all(0)
        if self._info_pub is not None:
            cam = self._camera
            self._info_pub.publish(camera_info_msg(cam.width, cam.height, cam.K, cam.dist,
                                                   self.stamp(), CAMERA_FRAME))
        wall0, sim0 = time.monotonic(), sim.time
        k = 0
        try:
            while not self._stop.is_set() and not rospy.is_shutdown():
                if duration is not None and sim.time - t_start >= duration - 1e-9:
                    break
                self._apply_commands()
                self._serve_pump()
                sim.advance(self.step)
                k += 1
                self._publish_all(k)
                lag = time.monotonic() - (wall0 + (sim.time - sim0) / self.speed)
                if lag < 0:
                    time.sleep(-lag)
                elif lag > 0.5:  # too slow for this speed: restart the schedule
                    wall0, sim0 = time.monotonic(), sim.time
        finally:
            with contextlib.suppress(Exception):
                sim.stop()
            self.say(f"stopped at {sim.time:.2f} s simulated time")

    def _apply_commands(self) -> None:
        with self._cmd_lock:
            wheel, arm, last = self._cmd["wheel"], self._cmd["arm"], self._last_cmd
        if time.monotonic() - last > self.s.command_timeout_s:
            if not self._timed_out and math.isfinite(last):
                self.say(f"no command for {self.s.command_timeout_s:g} s: wheels and arm "
                         "stopped")
            self._timed_out = True
            wheel, arm = np.zeros(2), np.zeros(4)
        else:
            self._timed_out = False
        try:
            self.sim.command_wheel_velocities(*wheel)
            self.sim.command_arm_velocities(arm)
        except CommandError as exc:  # already filtered; never let a command end the node
            rospy.logwarn(f"taskprio sim: {exc}")

    def _serve_pump(self) -> None:
        while True:
            try:
                on, done, result = self._pump_requests.get_nowait()
            except queue.Empty:
                return
            self.sim.set_suction(on)
            result.append(f"pump {'on' if on else 'off'}"
                          + (f", holding {self.sim.held_object}" if self.sim.held_object else ""))
            done.set()

    def _publish_all(self, k: int) -> None:
        sim, s = self.sim, self.s
        stamp = self.stamp()
        if self._clock_pub is not None:
            self._clock_pub.publish(Clock(clock=stamp))
        js = JointState()
        js.header.stamp = stamp
        js.name = [*s.arm_joint_names, *s.wheel_joint_names]
        js.position = [float(v) for v in (*sim.arm_joint_positions(),
                                          *sim.wheel_joint_positions())]
        wheel_rates = sim.wheel_joint_velocities()
        js.velocity = [float(v) for v in (*sim.arm_joint_velocities(), *wheel_rates)]
        self._js_pub.publish(js)
        if self.ground_truth:
            self._publish_ground_truth(k, stamp, wheel_rates)
        self._publish_sensors(k, stamp)

    def _publish_ground_truth(self, k: int, stamp: rospy.Time, wheel_rates: np.ndarray) -> None:
        sim = self.sim
        with contextlib.suppress(NotAvailableError):
            x, y, th = sim.ground_truth_pose()
            odom = Odometry()
            odom.header.stamp = stamp
            odom.header.frame_id = topics.WORLD_FRAME
            odom.child_frame_id = "turtlebot/kobuki/base_footprint_ground_truth"
            odom.pose.pose.position.x, odom.pose.pose.position.y = float(x), float(y)
            odom.pose.pose.orientation = quaternion_from_yaw(float(th))
            p = sim.params
            v, w = body_velocity(wheel_rates[0], wheel_rates[1], p.wheel_radius,
                                 p.wheel_separation)
            odom.twist.twist.linear.x, odom.twist.twist.angular.z = float(v), float(w)
            self._gt_pub.publish(odom)
        held = sim.held_object or ""
        if held != self._held:  # a grip or a release goes out at once, and at 10 Hz
            self._held = held
            self._held_pub.publish(String(data=held))
        if k % max(1, round(0.1 / self.step)) == 0:  # objects at 10 Hz
            boxes = getattr(getattr(sim, "world", None), "boxes", ())
            tf = TFMessage()
            for b in boxes:
                with contextlib.suppress(NotAvailableError):
                    tf.transforms.append(transform(topics.WORLD_FRAME, b.name,
                                                   sim.object_position(b.name), 0.0, stamp))
            self._objects_pub.publish(tf)
            self._held_pub.publish(String(data=held))

    def _publish_sensors(self, k: int, stamp: rospy.Time) -> None:
        sim, s = self.sim, self.s
        if self.lidar_every and k % self.lidar_every == 0 \
                and self._lidar_pub.get_num_connections() > 0:
            with contextlib.suppress(NotAvailableError):
                self._lidar_pub.publish(scan_to_msg(sim.lidar_scan(), stamp, LIDAR_FRAME,
                                                    z_up=s.lidar_z_up,
                                                    scan_time=self.lidar_every * self.step))
        if self.camera_every and k % self.camera_every == 0:
            self._image_pub = self._publish_image(
                self._image_pub, lambda: rgb_to_image(sim.camera_image(), stamp, CAMERA_FRAME),
                "camera")
            self._depth_pub = self._publish_image(
                self._depth_pub,
                lambda: depth_to_image(sim.depth_image(), stamp, CAMERA_FRAME), "depth camera")

    def _publish_image(self, pub: rospy.Publisher | None, render: Callable[[], Image],
                       what: str) -> rospy.Publisher | None:
        """Publish ``render()`` on ``pub`` if anyone listens; the publisher, or ``None``
        once the simulator cannot render it (said once: "camera off: ...")."""
        if pub is None or pub.get_num_connections() == 0:
            return pub
        try:
            pub.publish(render())
        except (NotAvailableError, RuntimeError) as exc:
            self.say(f"{what} off: {exc}")
            return None
        return pub

    def close(self) -> None:
        """Unregister everything and close the simulator."""
        for sub in self._subs:
            sub.unregister()
        self._pump_srv.shutdown()
        self.sim.close()
