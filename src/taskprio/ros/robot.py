"""``RosRobot``: the robot interface over ROS 1 (the real robot, Stonefish, ``taskprio ros
sim``).

It subscribes to the joint states and the sensors, publishes wheel and arm velocity
commands and calls the pump service, on the names of a :class:`RosSettings` (the course's
by default). Time is ROS time (``/use_sim_time`` honoured) since the robot was connected.

Safety: a :class:`~taskprio.ros.watchdog.Watchdog` zeroes the wheel and arm velocities
when the joint states are older than ``state_timeout_s`` or a control period is missed by
more than ``period_margin_s``; :meth:`RosRobot.abort` (Ctrl-C, SIGTERM, an exception,
node shutdown) zeroes them too. The pump is left as it is on an abort (a carried object is
not dropped) unless ``pump_off_on_abort`` is set.
"""

from __future__ import annotations

import atexit
import contextlib
import math
import threading
import time
from collections.abc import Callable

import numpy as np
import rosgraph
import rospy
from nav_msgs.msg import Odometry
from sensor_msgs.msg import CameraInfo as CameraInfoMsg
from sensor_msgs.msg import Image, JointState
from sensor_msgs.msg import LaserScan as LaserScanMsg
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool
from tf2_msgs.msg import TFMessage

from taskprio.interface import CameraInfo, LaserScan, NotAvailableError, RobotInterface
from taskprio.perception.camera import base_T_camera_from_params
from taskprio.robots.params import TURTLEBOT, TurtlebotParams

from .messages import float_array, image_to_depth, image_to_rgb, odometry_pose, scan_from_msg
from .settings import RosSettings
from .watchdog import Watchdog, WatchdogEvent

__all__ = ["RosRobot", "RosTopicError", "master_uri", "require_master"]


class RosTopicError(RuntimeError):
    """A topic or service the robot needs is missing (the message names it)."""


def master_uri() -> str:
    """The ROS master's URI (``ROS_MASTER_URI``)."""
    return rosgraph.get_master_uri()


def require_master(timeout: float = 3.0) -> None:
    """Raise :class:`RosTopicError` unless a ROS master answers within ``timeout`` s."""
    master = rosgraph.Master("/taskprio_probe")
    deadline = time.monotonic() + timeout
    while True:
        try:
            master.getPid()
            return
        except Exception as exc:  # ConnectionRefused, socket errors
            if time.monotonic() > deadline:
                raise RosTopicError(
                    f"no ROS master at ROS_MASTER_URI={master_uri()} ({exc}); start roscore "
                    "or set ROS_MASTER_URI (and ROS_IP) to the robot's master") from None
            time.sleep(0.1)


def published_topics() -> dict[str, str]:
    """Topic -> type of everything published now (asks the master)."""
    master = rosgraph.Master("/taskprio_probe")
    return dict(master.getPublishedTopics("/"))


class RosRobot(RobotInterface):
    """The robot interface on ROS 1 topics (see the module docstring).

    Args:
        settings: topic names, joint names and watchdog settings (the scenario's ``[ros]``).
        params: robot parameters (the camera mounting, wheel geometry, limits).
        node_name: name of the ROS node created if none exists in this process.
        on_event: called with a text line for every watchdog event (for the mission log).
        max_wheel_speed, max_joint_speed: command limits, rad/s (see ``RobotInterface``).

    Raises:
        RosTopicError: no master, or a required topic or service (joint states, the two
            command topics' subscribers, the pump service) is missing after
            ``settings.startup_timeout_s``; the message names it and its type.
    """

    #: True once start-up found the simulator's ground truth (base pose and objects).
    is_simulated = False

    def __init__(
        self,
        settings: RosSettings | None = None,
        params: TurtlebotParams = TURTLEBOT,
        *,
        node_name: str = "taskprio_mission",
        on_event: Callable[[str], None] | None = None,
        max_wheel_speed: float = 20.0,
        max_joint_speed: float = 2.0,
    ) -> None:
        super().__init__(params, max_wheel_speed=max_wheel_speed, max_joint_speed=max_joint_speed)
        s = self.settings = settings or RosSettings()
        self.on_event = on_event
        require_master(min(3.0, s.startup_timeout_s))
        if not rospy.core.is_initialized():
            rospy.init_node(node_name, disable_signals=True)
        self._state_lock = threading.Lock()
        self._index = {name: i for i, name in enumerate((*s.arm_joint_names,
                                                         *s.wheel_joint_names))}
        self._pos = np.zeros(6)
        self._vel = np.zeros(6)
        self._seen = np.zeros(6, dtype=bool)
        self._arrival = np.full(6, -math.inf)  # monotonic arrival time per joint
        self._stamp = np.zeros(6)
        self._js_wall = -math.inf       # arrival of the newest joint state
        self._js_stamp = 0.0            # its header stamp (ROS time)
        self._read_wall = -math.inf     # arrival of the state the last tick read
        self._read_at = -math.inf       # when it read it
        self._read_stamp = 0.0
        self._sent = {"wheel": np.zeros(2), "arm": np.zeros(4)}
        self._closed = False
        self._aborted = False  # after abort() nothing but zeros goes out
        self._ros_down = False  # the node is shutting down: the run must end
        #: Why :meth:`abort` stopped the robot (``None``: it did not).
        self.abort_reason: str | None = None
        #: Asked at the end of every :meth:`advance`: a reason to :meth:`abort` now, or
        #: ``None`` (``taskprio ros mission`` asks for a pending Ctrl-C or SIGTERM).
        self.stop_request: Callable[[], str | None] | None = None
        self._latest: dict[str, object] = {}
        self._events_cond = threading.Condition()
        #: Joint-state messages received (with at least one known joint).
        self.joint_states_received = 0
        #: Commands replaced by zeros because the joint states were stale.
        self.suppressed_commands = 0
        #: Control periods that ended later than one period (the loop resynchronised).
        self.overruns = 0
        self._tick_wall: list[float] = []
        self._latency: list[float] = []
        self._compute: list[float] = []
        self._stamp_latency: list[float] = []
        self._deadline: float | None = None
        self._image_sub: rospy.Subscriber | None = None
        self._depth_sub: rospy.Subscriber | None = None

        self.watchdog = Watchdog(self._send_zero, state_timeout=s.state_timeout_s,
                                 margin=s.period_margin_s, on_event=self._watchdog_event,
                                 period_clock=rospy.get_time)
        kw = {"queue_size": 2, "tcp_nodelay": True}
        self._wheel_pub = rospy.Publisher(s.wheel_command_topic, Float64MultiArray, **kw)
        self._arm_pub = rospy.Publisher(s.arm_command_topic, Float64MultiArray, **kw)
        self._subs = [
            rospy.Subscriber(s.joint_states_topic, JointState, self._on_joint_state,
                             queue_size=20, tcp_nodelay=True),
            rospy.Subscriber(s.lidar_topic, LaserScanMsg, self._keep("lidar"), queue_size=1),
            rospy.Subscriber(s.camera_info_topic, CameraInfoMsg, self._keep("camera_info"),
                             queue_size=1),
            rospy.Subscriber(s.ground_truth_topic, Odometry, self._keep("ground_truth"),
                             queue_size=1, tcp_nodelay=True),
            rospy.Subscriber(s.objects_topic, TFMessage, self._keep("objects"), queue_size=1),
            rospy.Subscriber(s.held_object_topic, String, self._keep("held"), queue_size=1),
        ]
        try:
            self._startup()
        except BaseException:
            self._unregister()
            raise
        self._pump = rospy.ServiceProxy(s.pump_service, SetBool, persistent=True)
        self._t0 = rospy.get_time()
        rospy.on_shutdown(self._on_ros_shutdown)
        atexit.register(self._at_exit)
        self.watchdog.start()

    # ------------------------------------------------------------------ start-up
    def _startup(self) -> None:
        s = self.settings
        timeout = s.startup_timeout_s
        deadline = time.monotonic() + timeout
        names = [*s.arm_joint_names, *s.wheel_joint_names]
        while not np.all(self._seen):
            if time.monotonic() > deadline:
                if not np.any(self._seen):
                    raise RosTopicError(
                        f"no sensor_msgs/JointState on {s.joint_states_topic} within "
                        f"{timeout:.1f} s (ROS_MASTER_URI={master_uri()}): is the robot (or "
                        "`taskprio ros sim`) running? Other names: set "
                        "ros.joint_states_topic in the scenario")
                missing = [n for n, seen in zip(names, self._seen, strict=True) if not seen]
                raise RosTopicError(
                    f"the joint states on {s.joint_states_topic} lack the joints {missing} "
                    f"after {timeout:.1f} s; set ros.arm_joint_names / ros.wheel_joint_names")
            time.sleep(0.01)
        for pub, topic in ((self._wheel_pub, s.wheel_command_topic),
                           (self._arm_pub, s.arm_command_topic)):
            while pub.get_num_connections() == 0:
                if time.monotonic() > deadline:
                    raise RosTopicError(
                        f"nobody subscribes to {topic} (std_msgs/Float64MultiArray) within "
                        f"{timeout:.1f} s: the robot's velocity controller is not running or "
                        "uses another name (set it in the scenario's [ros] section)")
                time.sleep(0.01)
        try:
            rospy.wait_for_service(s.pump_service, max(0.1, deadline - time.monotonic()))
        except rospy.ROSException:
            raise RosTopicError(
                f"no service {s.pump_service} (std_srvs/SetBool) within {timeout:.1f} s: the "
                "vacuum gripper is not running or uses another name (ros.pump_service)"
            ) from None
        # Ground truth: only where the simulator offers both the base and the objects.
        offered = published_topics()
        for key, topic in (("ground_truth", s.ground_truth_topic), ("objects", s.objects_topic)):
            if topic in offered:
                while key not in self._latest and time.monotonic() < deadline:
                    time.sleep(0.01)
        self.is_simulated = "ground_truth" in self._latest and "objects" in self._latest

    def _unregister(self) -> None:
        for sub in self._subs:
            sub.unregister()
        self._wheel_pub.unregister()
        self._arm_pub.unregister()

    # ------------------------------------------------------------------ callbacks
    def _keep(self, key: str) -> Callable[[object], None]:
        def store(msg: object) -> None:
            self._latest[key] = msg
            with self._events_cond:
                self._events_cond.notify_all()
        return store

    def _on_joint_state(self, msg: JointState) -> None:
        now = time.monotonic()
        stamp = msg.header.stamp.to_sec()
        with self._state_lock:
            got = False
            for i, name in enumerate(msg.name):
                j = self._index.get(name)
                if j is None or i >= len(msg.position) or not math.isfinite(msg.position[i]):
                    continue
                pos = float(msg.position[i])
                if i < len(msg.velocity) and math.isfinite(msg.velocity[i]):
                    vel = float(msg.velocity[i])
                elif self._seen[j] and stamp > self._stamp[j]:  # no velocity: differentiate
                    vel = (pos - self._pos[j]) / (stamp - self._stamp[j])
                else:
                    vel = 0.0
                self._pos[j], self._vel[j], self._stamp[j] = pos, vel, stamp
                self._seen[j] = True
                self._arrival[j] = now
                got = True
            if not got:
                return
            self.joint_states_received += 1
            self._js_wall, self._js_stamp = now, stamp
            if np.all(self._seen):
                self.watchdog.state_received(at=float(np.min(self._arrival)))

    def _watchdog_event(self, event: WatchdogEvent) -> None:
        text = f"watchdog: {event.reason}"
        with contextlib.suppress(Exception):
            rospy.logwarn(text)
        if self.on_event is not None:
            with contextlib.suppress(Exception):
                self.on_event(text)

    # ------------------------------------------------------------------ clock
    @property
    def time(self) -> float:
        """ROS time since the robot was connected, s (simulated time with /use_sim_time)."""
        return rospy.get_time() - self._t0

    def advance(self, dt: float) -> None:
        """Wait until one control period ``dt`` (ROS time) after the previous one ended.

        A period that ended late by more than ``dt`` counts in :attr:`overruns` and the
        schedule restarts from now. ``KeyboardInterrupt`` when the ROS node shuts down;
        after :meth:`abort` it returns at once (the caller is ending the run).
        """
        if not (math.isfinite(dt) and dt > 0):
            raise ValueError(f"control period dt must be finite and > 0 s, got {dt!r}")
        if self._ros_down or rospy.is_shutdown():
            raise KeyboardInterrupt
        if self._aborted:
            return
        self.watchdog.set_period(dt)
        now = rospy.get_time()
        if self._deadline is None:
            self._deadline = now
        self._deadline += dt
        remaining = self._deadline - now
        try:
            if remaining > 0:
                rospy.sleep(remaining)
            elif remaining < -dt:
                self.overruns += 1
                self._deadline = now
        except rospy.ROSInterruptException:
            raise KeyboardInterrupt from None
        except rospy.ROSTimeMovedBackwardsException:
            raise RuntimeError("ROS time moved backwards (the simulator restarted?)") from None
        if self._ros_down or rospy.is_shutdown():
            raise KeyboardInterrupt
        reason = self.stop_request() if self.stop_request is not None else None
        if reason:  # e.g. a signal the caller will act on right after: stop now
            self.abort(reason)
        self._tick_wall.append(time.monotonic())

    # ------------------------------------------------------------------ joint states
    def _read(self, sl: slice, velocities: bool) -> np.ndarray:
        with self._state_lock:
            self._read_wall, self._read_stamp = self._js_wall, self._js_stamp
            self._read_at = time.monotonic()
            return (self._vel if velocities else self._pos)[sl].copy()

    def arm_joint_positions(self) -> np.ndarray:
        """Arm joints ``q1..q4`` of the latest joint states, rad."""
        return self._read(slice(0, 4), False)

    def arm_joint_velocities(self) -> np.ndarray:
        """Arm joint rates of the latest joint states, rad/s."""
        return self._read(slice(0, 4), True)

    def wheel_joint_positions(self) -> np.ndarray:
        """Wheel angles ``[left, right]`` of the latest joint states, rad."""
        return self._read(slice(4, 6), False)

    def wheel_joint_velocities(self) -> np.ndarray:
        """Wheel rates ``[left, right]`` of the latest joint states, rad/s."""
        return self._read(slice(4, 6), True)

    # ------------------------------------------------------------------ commands
    def _apply_wheel_velocities(self, wheel_speeds: np.ndarray) -> None:
        self._publish("wheel", wheel_speeds)

    def _apply_arm_velocities(self, dq: np.ndarray) -> None:
        self._publish("arm", dq)

    def _publish(self, which: str, values: np.ndarray) -> None:
        pub, label = ((self._wheel_pub, "left,right") if which == "wheel"
                      else (self._arm_pub, "dq1,dq2,dq3,dq4"))
        with self.watchdog.lock:
            if self._closed or self._aborted or rospy.is_shutdown():  # zeros were sent
                return
            if not self.watchdog.state_fresh():
                if np.any(values != 0):
                    self.suppressed_commands += 1
                values = np.zeros_like(values)
            self._sent[which] = values
            pub.publish(float_array(values, label))
            self.watchdog.command_sent(bool(np.any(self._sent["wheel"])
                                            or np.any(self._sent["arm"])))
        if which == "arm" and math.isfinite(self._read_wall):
            now = time.monotonic()
            self._latency.append(now - self._read_wall)
            self._compute.append(now - self._read_at)
            self._stamp_latency.append(rospy.get_time() - self._read_stamp)

    def _send_zero(self) -> None:
        self._sent = {"wheel": np.zeros(2), "arm": np.zeros(4)}
        self._wheel_pub.publish(float_array(np.zeros(2), "left,right"))
        self._arm_pub.publish(float_array(np.zeros(4), "dq1,dq2,dq3,dq4"))

    @property
    def sent_commands(self) -> tuple[np.ndarray, np.ndarray]:
        """The wheel speeds and arm rates actually published last (zeros after a watchdog
        stop), rad/s."""
        return self._sent["wheel"].copy(), self._sent["arm"].copy()

    # ------------------------------------------------------------------ suction cup
    def set_suction(self, on: bool) -> None:
        """Call the pump service (``std_srvs/SetBool``); ``RuntimeError`` naming the service
        if the call fails or the gripper refuses."""
        name = self.settings.pump_service
        try:
            resp = self._pump(bool(on))
        except (rospy.ServiceException, OSError):
            try:  # a persistent connection breaks when the server restarts: one new try
                self._pump = rospy.ServiceProxy(name, SetBool, persistent=True)
                resp = self._pump(bool(on))
            except (rospy.ServiceException, OSError) as exc:
                raise RuntimeError(f"pump service {name} failed: {exc}") from exc
        if not resp.success:
            raise RuntimeError(f"pump service {name} refused data={bool(on)}: {resp.message}")
        self._suction = bool(on)

    @property
    def held_object(self) -> str | None:
        """The object on the cup from ``held_object_topic`` where a simulator offers it;
        without a grip sensor, a pump that is on counts as holding ``"object"``."""
        msg = self._latest.get("held")
        if msg is not None:
            return msg.data or None  # type: ignore[attr-defined]
        return "object" if self._suction else None

    # ------------------------------------------------------------------ sensors
    def _wait_for(self, key: str, topic: str, msg_type: str) -> object:
        """The latest message on an optional topic; waits for the first one only if the
        topic is published at all (``NotAvailableError`` otherwise, naming it)."""
        if key in self._latest:
            return self._latest[key]
        timeout = self.settings.startup_timeout_s
        if topic not in published_topics():
            raise NotAvailableError(f"nobody publishes {msg_type} on {topic} (remap it in the "
                                    "scenario's [ros] section)")
        deadline = time.monotonic() + timeout
        with self._events_cond:
            while key not in self._latest:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise NotAvailableError(f"no {msg_type} on {topic} within {timeout:.1f} s "
                                            "(remap it in the scenario's [ros] section)")
                self._events_cond.wait(min(left, 0.05))
        return self._latest[key]

    def _subscribe_camera(self) -> None:
        """Images are large: subscribe only once a mission asks for the camera."""
        if self._image_sub is None:
            self._image_sub = rospy.Subscriber(self.settings.camera_image_topic, Image,
                                               self._keep("image"), queue_size=1,
                                               buff_size=1 << 24)
            self._subs.append(self._image_sub)

    def camera_info(self) -> CameraInfo:
        """Intrinsics from ``camera_info_topic``; the mounting ``base_T_camera`` from the
        robot parameters (:func:`~taskprio.perception.camera.base_T_camera_from_params`)."""
        s = self.settings
        self._subscribe_camera()
        msg = self._wait_for("camera_info", s.camera_info_topic, "sensor_msgs/CameraInfo")
        dist = np.zeros(5)
        d = np.asarray(msg.D, dtype=float)  # type: ignore[attr-defined]
        dist[: min(5, d.size)] = d[:5]
        return CameraInfo(width=int(msg.width), height=int(msg.height),  # type: ignore[attr-defined]
                          K=np.asarray(msg.K, dtype=float).reshape(3, 3),  # type: ignore[attr-defined]
                          dist=dist, base_T_camera=base_T_camera_from_params(self.params))

    def camera_image(self) -> np.ndarray:
        """The latest colour image, ``h x w x 3`` uint8 RGB."""
        s = self.settings
        self._subscribe_camera()
        return image_to_rgb(self._wait_for("image", s.camera_image_topic,  # type: ignore[arg-type]
                                           "sensor_msgs/Image"))

    def depth_image(self) -> np.ndarray:
        """The latest depth image aligned to the colour image, ``h x w`` float32 metres
        along the optical axis, NaN where nothing was seen
        (:func:`~taskprio.ros.messages.image_to_depth`), from ``depth_image_topic``
        (subscribed on the first call). ``NotAvailableError`` where nobody publishes it:
        mission I then sees low obstacles only as markers."""
        s = self.settings
        if self._depth_sub is None:
            self._depth_sub = rospy.Subscriber(s.depth_image_topic, Image, self._keep("depth"),
                                               queue_size=1, buff_size=1 << 24)
            self._subs.append(self._depth_sub)
        msg = self._wait_for("depth", s.depth_image_topic, "sensor_msgs/Image (depth)")
        try:
            return image_to_depth(msg)  # type: ignore[arg-type]
        except ValueError as exc:
            raise NotAvailableError(f"depth image on {s.depth_image_topic}: {exc}") from exc

    def lidar_scan(self) -> LaserScan:
        """The latest scan, angles about the base z axis (down), see
        :func:`~taskprio.ros.messages.scan_from_msg`."""
        s = self.settings
        msg = self._wait_for("lidar", s.lidar_topic, "sensor_msgs/LaserScan")
        return scan_from_msg(msg, msg.header.stamp.to_sec() - self._t0,  # type: ignore[attr-defined]
                             z_up=s.lidar_z_up)

    def ground_truth_pose(self) -> np.ndarray:
        """**Simulators only.** ``[x, y, theta]`` from ``ground_truth_topic`` (NED)."""
        msg = self._latest.get("ground_truth")
        if msg is None:
            raise NotAvailableError(
                f"no ground truth: nothing on {self.settings.ground_truth_topic}")
        return odometry_pose(msg)  # type: ignore[arg-type]

    def object_position(self, name: str) -> np.ndarray:
        """**taskprio's simulator only.** Object centre from ``objects_topic`` (NED, m)."""
        msg = self._latest.get("objects")
        if msg is None:
            raise NotAvailableError(f"no object ground truth: nothing on "
                                    f"{self.settings.objects_topic}")
        names = []
        for t in msg.transforms:  # type: ignore[attr-defined]
            if t.child_frame_id == name:
                v = t.transform.translation
                return np.array([v.x, v.y, v.z])
            names.append(t.child_frame_id)
        raise ValueError(f"unknown object {name!r}; objects: {names}")

    # ------------------------------------------------------------------ timing and shutdown
    def timing(self) -> dict[str, float | int]:
        """Control-loop rate and jitter (wall clock) and the command latency, from the
        ticks so far: ``rate_hz``, ``period_ms_*``, ``jitter_ms_*`` (|period - nominal|),
        ``latency_ms_*`` (arrival of the joint state a tick used to its command's
        publication, in this process), ``compute_ms_*`` (reading that state to publishing
        the command: the tick's own work) and ``stamp_latency_ms_*`` (the joint state's
        header stamp to the command, ROS time: adds the transport from the robot)."""
        out: dict[str, float | int] = {"ticks": len(self._tick_wall),
                                       "overruns": self.overruns,
                                       "suppressed_commands": self.suppressed_commands,
                                       "watchdog_events": len(self.watchdog.events)}
        if len(self._tick_wall) > 2:
            periods = np.diff(self._tick_wall) * 1000
            # The nominal period on the wall clock: dt in real time; with /use_sim_time
            # the simulator's speed sets it, so the median stands for it.
            nominal = (float(np.median(periods)) if rospy.get_param("/use_sim_time", False)
                       else self.watchdog.period * 1000)
            jitter = np.abs(periods - nominal)
            out.update(rate_hz=round(1000 / float(np.mean(periods)), 2),
                       period_ms_median=round(float(np.median(periods)), 3),
                       jitter_ms_p50=round(float(np.percentile(jitter, 50)), 3),
                       jitter_ms_p99=round(float(np.percentile(jitter, 99)), 3),
                       jitter_ms_max=round(float(np.max(jitter)), 3))
        for key, values in (("latency_ms", self._latency), ("compute_ms", self._compute),
                            ("stamp_latency_ms", self._stamp_latency)):
            if values:
                v = np.asarray(values) * 1000
                out[f"{key}_p50"] = round(float(np.percentile(v, 50)), 3)
                out[f"{key}_p99"] = round(float(np.percentile(v, 99)), 3)
                out[f"{key}_max"] = round(float(np.max(v)), 3)
        return out

    def abort(self, reason: str) -> None:
        """Zero wheel and arm velocities now (Ctrl-C, SIGTERM, exception, node shutdown);
        switch the pump off only if ``pump_off_on_abort``. Safe to call more than once."""
        if self._closed or self._aborted:
            return
        with self.watchdog.lock:
            self._aborted = True
            self.abort_reason = reason
        with contextlib.suppress(Exception):
            self.watchdog.stop_robot(f"abort: {reason}: wheels and arm stopped")
        if self.settings.pump_off_on_abort and self._suction:
            with contextlib.suppress(Exception):
                self.set_suction(False)
        time.sleep(0.05)  # let the publishers' queues send the zeros

    def close(self) -> None:
        """Stop the robot and the watchdog and disconnect (the node stays up)."""
        if self._closed:
            return
        with contextlib.suppress(Exception), self.watchdog.lock:
            self._send_zero()
        time.sleep(0.05)
        self.watchdog.stop()
        with self.watchdog.lock:
            self._closed = True
        with contextlib.suppress(Exception):
            self._pump.close()
        self._unregister()

    def _on_ros_shutdown(self) -> None:
        self._ros_down = True
        self.abort("ROS node shutdown")

    def _at_exit(self) -> None:
        if not self._closed:
            self.abort("process exit")
