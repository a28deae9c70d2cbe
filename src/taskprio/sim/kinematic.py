"""A fast, deterministic kinematic simulator of the Turtlebot 2 + Swift Pro.

:class:`KinematicSim` implements :class:`~taskprio.interface.RobotInterface` without
dynamics: the base follows the unicycle model exactly (circular arcs at constant wheel
speeds), the arm joints integrate their commanded rates and stop at their limits (like the
real arm's mechanical stops), and the suction cup attaches a box whose top face it touches.

Frames (``docs/reference.md``): world NED (x north, y east, z **down**, m); base frame
``R`` with x forward, y right, z down; yaw ``theta`` about z down, positive turns right.

Modelling choices, kept simple on purpose:

* Wheel slip: with ``World.wheel_slip = s > 0`` the wheels turn at the commanded speed
  (so the encoders, :meth:`KinematicSim.wheel_joint_positions`, integrate the command) but
  the ground sees ``cmd * (1 + s * N(0, 1))``, one draw per wheel and per
  :meth:`KinematicSim.advance` call. Odometry computed from the wheels therefore drifts.
* Odometry error (``World.wheel_radius_error``, ``wheel_track_error``,
  ``encoder_noise``): the encoders report distorted wheel angles, see
  :mod:`taskprio.sim.odometry`; off by default.
* Boxes on the floor are pushed by the base: the Kobuki body (a disc of
  ``params.body_radius``) and the platform (a rectangle) shove a box that they overlap out
  of the way by the smallest translation (no friction, no rotation; boxes do not push each
  other). The arm passes through boxes. Otherwise boxes only rest on supports. A
  released box falls straight down onto the highest support below it whose top surface
  contains the box centre: the robot's platform (then it rides with the base), another box,
  or the floor. Boxes keep the pose the :class:`~taskprio.sim.world.World` gives them until
  they are picked (no gravity at start).
* The pump picks a box when the cup tip touches the box's top face (within
  ``pick_tolerance`` vertically, inside the face horizontally): at :meth:`set_suction` and
  after every :meth:`advance` while the pump is on and nothing is held.
* Camera (with ``World.kinematic_camera`` or ``camera=True``; none by default):
  :mod:`taskprio.sim.synthetic_camera` draws the boxes' ArUco markers that the
  camera would see (line of sight in the floor plane), on a grey background; nothing else.
* Lidar: 2-D ray casting in the horizontal plane against boxes (rectangles), walls
  (rectangles of their thickness) and cylinders. Boxes held by the cup or resting on the
  robot are not seen. With ``lidar_plane_only=True`` only objects that cross the lidar's
  height are seen (like the real planar lidar); by default everything is seen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from taskprio.interface import CameraInfo, LaserScan, NotAvailableError
from taskprio.kinematics.unicycle import (
    _integrate_unicycle,
    body_velocity,
    wrap_angle,
)
from taskprio.robots.params import TURTLEBOT, TurtlebotParams
from taskprio.robots.turtlebot_swiftpro import TurtlebotSwiftPro
from taskprio.sim.simulated import SimulatedRobot
from taskprio.sim.world import Box, Wall, World

__all__ = ["KinematicSim"]

#: Slack on the joint limits when checking ``World.start_arm``, rad.
_START_LIMIT_SLACK = 1e-9


@dataclass
class _BoxState:
    """Where one box is now.

    ``parent`` is ``"world"`` (``position``/``yaw`` are world values), ``"base"`` (riding on
    the robot: ``rel_position``/``rel_yaw`` are in the base frame ``R``, z the world z) or
    ``"cup"`` (held: ``rel_yaw`` is the yaw relative to the cup).
    """

    box: Box
    position: np.ndarray
    yaw: float
    parent: str = "world"
    rel_position: np.ndarray | None = None
    rel_yaw: float = 0.0
    #: Half edge lengths (x, y, z), m (the box's size is fixed).
    half: np.ndarray = field(init=False, repr=False)
    #: Radius of the footprint's circumscribed circle, m.
    footprint_radius: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.half = 0.5 * np.asarray(self.box.size)
        self.footprint_radius = math.hypot(float(self.half[0]), float(self.half[1]))

    @property
    def top_z(self) -> float:
        """World z of the top face (NED: the smaller z), m."""
        return float(self.position[2] - self.half[2])

    @property
    def bottom_z(self) -> float:
        """World z of the bottom face, m."""
        return float(self.position[2] + self.half[2])

    def contains_xy(self, point: np.ndarray, margin: float = 0.0) -> bool:
        """Whether the world point's (x, y) lies inside the box footprint (+ ``margin``)."""
        local = _rotate(point[:2] - self.position[:2], -self.yaw)
        return bool(np.all(np.abs(local) <= self.half[:2] + margin))


class KinematicSim(SimulatedRobot):
    """Kinematic simulator implementing :class:`RobotInterface` (see the module docstring).

    Args:
        world: the scene and the robot's start state (NED).
        params: robot parameters.
        lidar: whether the robot has a lidar (``lidar_scan`` raises
            :class:`~taskprio.interface.NotAvailableError` otherwise).
        camera: whether the robot has the synthetic marker camera (idem); ``None``: as
            ``world.kinematic_camera`` says (off by default).
        lidar_plane_only: see only objects that cross the lidar height (default: all).
        pick_tolerance: largest vertical gap between the cup tip and a box's top face at
            which the pump picks the box, m.
        support_tolerance: a released box lands on a support whose top is at most this much
            above the box bottom (a box pressed slightly into it), m.
        max_wheel_speed, max_joint_speed: command limits, rad/s (see ``RobotInterface``).
    """

    def __init__(
        self,
        world: World,
        params: TurtlebotParams = TURTLEBOT,
        *,
        lidar: bool = True,
        camera: bool | None = None,
        lidar_plane_only: bool = False,
        pick_tolerance: float = 0.005,
        support_tolerance: float = 0.01,
        max_wheel_speed: float = 20.0,
        max_joint_speed: float = 2.0,
    ) -> None:
        super().__init__(world, params, max_wheel_speed=max_wheel_speed,
                         max_joint_speed=max_joint_speed)
        for name, value in (
            ("pick_tolerance", pick_tolerance),
            ("support_tolerance", support_tolerance),
        ):
            if not math.isfinite(value) or value < 0:
                raise ValueError(f"{name} must be finite and >= 0, got {value}")
        if not math.isfinite(world.wheel_slip) or world.wheel_slip < 0:
            raise ValueError(f"world.wheel_slip must be finite and >= 0, got {world.wheel_slip}")
        if not math.isfinite(world.lidar_noise) or world.lidar_noise < 0:
            raise ValueError(f"world.lidar_noise must be finite and >= 0, got {world.lidar_noise}")
        self.model = TurtlebotSwiftPro(params)
        self.has_lidar = bool(lidar)
        self.has_camera = bool(world.kinematic_camera if camera is None else camera)
        self._camera_info: CameraInfo | None = None
        self.lidar_plane_only = bool(lidar_plane_only)
        self.pick_tolerance = float(pick_tolerance)
        self.support_tolerance = float(support_tolerance)
        self._lower = np.array(params.arm.lower_limits, dtype=float)
        self._upper = np.array(params.arm.upper_limits, dtype=float)
        self._lower_list, self._upper_list = self._lower.tolist(), self._upper.tolist()

        q_arm = np.array(world.start_arm, dtype=float)
        slack = _START_LIMIT_SLACK
        if np.any((q_arm < self._lower - slack) | (q_arm > self._upper + slack)):
            raise ValueError(
                f"world.start_arm {q_arm.tolist()} is outside the joint limits "
                f"[{self._lower.tolist()}, {self._upper.tolist()}]"
            )
        self._q_arm = np.clip(q_arm, self._lower, self._upper)
        self._pose = np.array(world.start_pose, dtype=float)
        if not -math.pi < self._pose[2] <= math.pi:  # wrap only when needed (wrapping rounds)
            self._pose[2] = wrap_angle(self._pose[2])
        self._time = 0.0
        self._wheel_angles = np.zeros(2)
        self._wheel_cmd = np.zeros(2)
        self._arm_cmd = np.zeros(4)
        # Independent streams, so reading the lidar never changes the motion.
        slip_seq, lidar_seq = np.random.SeedSequence(world.seed).spawn(2)
        self._slip_rng = np.random.default_rng(slip_seq)
        self._encoders.advance(self._wheel_angles)
        self._lidar_rng = np.random.default_rng(lidar_seq)
        self._boxes: dict[str, _BoxState] = {
            b.name: _BoxState(b, np.array(b.position, dtype=float), float(b.yaw))
            for b in world.boxes
        }
        p = params
        # Farthest point of the base's body disc and platform rectangle from its centre, m:
        # a box whose footprint circle lies beyond it cannot be pushed (cheap broad phase).
        plat = math.hypot(abs(p.platform_x) + 0.5 * p.platform_size[0],
                          abs(p.platform_y) + 0.5 * p.platform_size[1])
        self._push_reach = max(float(p.body_radius), plat)

    # ------------------------------------------------------------------ clock
    @property
    def time(self) -> float:
        """Simulated time since the start, s."""
        return self._time

    def advance(self, dt: float) -> None:
        """Simulate ``dt`` seconds (finite, >= 0) at the current commands.

        The base follows the exact unicycle arc of the achieved wheel speeds, the arm
        joints move at their commanded rates and stop at their limits, carried boxes follow
        the cup or the base, and a pump that is on picks a box it now touches.
        """
        dt = float(dt)
        if not math.isfinite(dt) or dt < 0:
            raise ValueError(f"time step dt must be finite and >= 0, got {dt}")
        if dt == 0.0:
            return
        # Python floats and few numpy calls: this runs every control tick.
        if self.world.wheel_slip > 0:
            achieved = self._wheel_cmd * (
                1.0 + self.world.wheel_slip * self._slip_rng.standard_normal(2))
            left, right = achieved.tolist()
        else:
            left, right = self._wheel_cmd.tolist()
        v, w = body_velocity(left, right, self.params.wheel_radius, self.params.wheel_separation)
        x, y, th = self._pose.tolist()
        self._pose = np.array(_integrate_unicycle(x, y, th, v, w, dt, "exact"))
        self._wheel_angles = self._wheel_angles + self._wheel_cmd * dt
        self._encoders.advance(self._wheel_angles)
        # np.minimum/np.maximum: np.clip's Python wrapper costs several microseconds
        self._q_arm = np.minimum(np.maximum(self._q_arm + self._arm_cmd * dt, self._lower),
                                 self._upper)
        self._time += dt
        if self._held is not None or self._riding:
            self._update_carried()
        self._push_boxes()
        if self._suction and self._held is None:
            self._try_pick()

    # ------------------------------------------------------------------ joint states
    def arm_joint_positions(self) -> np.ndarray:
        """Arm joints ``q1..q4``, rad, shape (4,)."""
        return self._q_arm.copy()

    def arm_joint_velocities(self) -> np.ndarray:
        """Rates the arm joints move at now, rad/s: the command, zero for a joint that is at
        a limit and commanded into it."""
        q, cmd = self._q_arm.tolist(), self._arm_cmd.tolist()
        return np.array([
            0.0 if (qi >= hi and c > 0) or (qi <= lo and c < 0) else c
            for qi, c, lo, hi in zip(q, cmd, self._lower_list, self._upper_list, strict=True)
        ])

    def wheel_joint_velocities(self) -> np.ndarray:
        """Wheel rates ``[left, right]`` from the encoders, rad/s (the command; slip happens
        at the ground; with the world's systematic odometry error applied)."""
        return self._encoders.velocities(self._wheel_cmd)

    def configuration(self) -> np.ndarray:
        """The true configuration ``q = [x, y, theta, q1, q2, q3, q4]`` (m, rad), shape (7,)."""
        return np.concatenate([self._pose, self._q_arm])

    # ------------------------------------------------------------------ commands
    def _apply_wheel_velocities(self, wheel_speeds: np.ndarray) -> None:
        self._wheel_cmd = wheel_speeds  # the interface's own new array: kept, never changed

    def _apply_arm_velocities(self, dq: np.ndarray) -> None:
        self._arm_cmd = dq

    # ------------------------------------------------------------------ suction cup
    def set_suction(self, on: bool) -> None:
        """Switch the pump. On: picks a box whose top face the cup tip touches. Off: drops
        the held box straight down onto the platform, another box or the floor."""
        on = bool(on)
        if on:
            self._suction = True
            if self._held is None:
                self._try_pick()
            return
        self._suction = False
        if self._held is not None:
            self._release()

    def ee_position(self) -> np.ndarray:
        """True position of the cup tip in the world (NED, m)."""
        return self.model.ee_position(self.configuration())

    def _try_pick(self) -> None:
        tip = self.ee_position()
        best: tuple[float, str] | None = None
        for name, st in self._boxes.items():
            gap = abs(tip[2] - st.top_z)
            closer = best is None or gap < best[0]
            if gap <= self.pick_tolerance and st.contains_xy(tip) and closer:
                best = (gap, name)
        if best is None:
            return
        st = self._boxes[best[1]]
        st.parent = "cup"
        st.rel_yaw = st.yaw - self.model.ee_yaw(self.configuration())
        self._held = best[1]
        self._update_carried()

    def _release(self) -> None:
        st = self._boxes[self._held]  # type: ignore[index]
        self._held = None
        st.parent = "world"
        self._drop(st)

    def _drop(self, st: _BoxState) -> None:
        """Let ``st`` fall straight down onto the highest support below its bottom."""
        bottom = st.bottom_z
        limit = bottom - self.support_tolerance  # supports may be this much above (smaller z)
        surface, parent = 0.0, "world"  # the floor
        x, y, th = self._pose
        local = _rotate(st.position[:2] - np.array([x, y]), -th)
        p = self.params
        plat_z = -p.platform_height
        on_platform = (
            abs(local[0] - p.platform_x) <= 0.5 * p.platform_size[0]
            and abs(local[1] - p.platform_y) <= 0.5 * p.platform_size[1]
        )
        if on_platform and limit <= plat_z < surface:
            surface, parent = plat_z, "base"
        for other in self._boxes.values():
            if other is st or other.parent == "cup":
                continue
            top = other.top_z
            if limit <= top < surface and other.contains_xy(st.position):
                surface, parent = top, ("base" if other.parent == "base" else "world")
        st.position = np.array([st.position[0], st.position[1], surface - st.half[2]])
        st.parent = parent
        if parent == "base":
            st.rel_position = np.array([local[0], local[1], st.position[2]])
            st.rel_yaw = st.yaw - th

    @property
    def _riding(self) -> bool:
        """Whether a box rides on the base (on the platform, or on a box on it)."""
        return any(st.parent == "base" for st in self._boxes.values())

    def _update_carried(self) -> None:
        """Move the boxes riding on the base and the one held by the cup."""
        x, y, th = self._pose
        for st in self._boxes.values():
            if st.parent == "base" and st.rel_position is not None:
                xy = np.array([x, y]) + _rotate(st.rel_position[:2], th)
                st.position = np.array([xy[0], xy[1], st.rel_position[2]])
                st.yaw = wrap_angle(th + st.rel_yaw)
        if self._held is not None:
            st = self._boxes[self._held]
            q = self.configuration()  # finite by construction: the unchecked kernels
            tip = self.model._ee_position(q)
            st.position = tip + np.array([0.0, 0.0, st.half[2]])
            st.yaw = wrap_angle(self.model._ee_yaw(q) + st.rel_yaw)

    def _push_boxes(self) -> None:
        """Shove floor boxes out of the base's body disc and its platform rectangle."""
        p = self.params
        x, y, th = self._pose.tolist()
        floor_top = -p.platform_height  # boxes lower than the platform's top are hit
        reach = self._push_reach + 1e-6
        centre = None  # the base's shapes, built for the first box within reach
        for st in self._boxes.values():
            if st.parent != "world" or st.bottom_z < floor_top:
                continue
            bx, by = st.position[:2].tolist()
            if math.hypot(bx - x, by - y) > reach + st.footprint_radius:
                continue  # out of reach of the disc and the platform: no push
            if centre is None:
                centre = np.array([x, y])
                plat_centre = centre + _rotate(np.array([p.platform_x, p.platform_y]), th)
                plat_half = 0.5 * np.asarray(p.platform_size, dtype=float)
            move = _disc_rectangle_push(centre, p.body_radius, st.position[:2], st.half[:2],
                                        st.yaw)
            st.position[:2] += move
            move = _rectangle_push(plat_centre, plat_half, th, st.position[:2], st.half[:2],
                                   st.yaw)
            st.position[:2] += move

    # ------------------------------------------------------------------ sensors
    def lidar_scan(self) -> LaserScan:
        """A 360-ray planar scan from the lidar (``params.lidar_*``), angles about the base
        z axis (down) from ``-pi``, positive to the robot's right; ``inf`` where nothing was
        hit within ``[range_min, range_max]``; Gaussian noise of ``World.lidar_noise`` m."""
        if not self.has_lidar:
            return super().lidar_scan()
        p = self.params
        n = int(p.lidar_rays)
        r_min, r_max = float(p.lidar_range[0]), float(p.lidar_range[1])
        x, y, th = self._pose
        origin = np.array([x + p.lidar_x * math.cos(th), y + p.lidar_x * math.sin(th)])
        inc = 2.0 * math.pi / n
        angles = -math.pi + inc * np.arange(n)
        dirs = np.stack([np.cos(th + angles), np.sin(th + angles)], axis=1)
        ranges = np.full(n, np.inf)
        for centre, half, yaw in self._lidar_rectangles():
            ranges = np.minimum(ranges, _ray_rectangle(origin, dirs, centre, half, yaw))
        for ob in self.world.obstacles:
            if self.lidar_plane_only and ob.height < p.lidar_height:
                continue
            ranges = np.minimum(ranges, _ray_circle(origin, dirs, np.asarray(ob.centre), ob.radius))
        finite = np.isfinite(ranges)
        if self.world.lidar_noise > 0:
            noise = self._lidar_rng.standard_normal(n) * self.world.lidar_noise
            ranges = np.where(finite, ranges + noise, ranges)
        ranges = np.where((ranges >= r_min) & (ranges <= r_max), ranges, np.inf)
        return LaserScan(
            angle_min=-math.pi,
            angle_increment=inc,
            ranges=ranges,
            range_min=r_min,
            range_max=r_max,
            time=self._time,
        )

    def camera_info(self) -> CameraInfo:
        """The ideal colour camera of ``params`` (the same model MuJoCo renders with)."""
        if not self.has_camera:
            raise NotAvailableError("this KinematicSim was built without a camera")
        if self._camera_info is None:
            from taskprio.perception.camera import camera_info_from_params

            self._camera_info = camera_info_from_params(self.params)
        return self._camera_info

    def camera_image(self) -> np.ndarray:
        """A synthetic RGB image of the markers in view (see the module docstring)."""
        from taskprio.sim.synthetic_camera import box_marker_faces, render_camera

        info = self.camera_info()
        faces = []
        for name, st in self._boxes.items():
            b = st.box
            if b.marker_id is None or st.parent != "world":
                continue
            faces += box_marker_faces(name, st.position, st.half, st.yaw, b.marker_id,
                                      b.marker_size, b.marker_faces)
        return render_camera(info, self._pose, faces, self._occluded)

    def _occluded(self, a: np.ndarray, b: np.ndarray, owner: str) -> bool:
        """Whether a wall, post or box other than ``owner`` cuts the segment a -> b (2-D)."""
        d = np.asarray(b, dtype=float) - a
        dist = float(np.hypot(*d))
        if dist < 1e-9:
            return False
        ray = (d / dist)[None, :]
        for st in self._boxes.values():
            if st.box.name == owner or st.parent != "world":
                continue
            if _ray_rectangle(a, ray, st.position[:2], st.half[:2], st.yaw)[0] < dist:
                return True
        for wall in self.world.walls:
            if _ray_rectangle(a, ray, *_wall_rectangle(wall))[0] < dist:
                return True
        return any(_ray_circle(a, ray, np.asarray(ob.centre), ob.radius)[0] < dist
                   for ob in self.world.obstacles)

    def _lidar_rectangles(self) -> list[tuple[np.ndarray, np.ndarray, float]]:
        """(centre xy, half extents, yaw) of every rectangle the lidar can see."""
        plane_z = -self.params.lidar_height
        rects = []
        for st in self._boxes.values():
            if st.parent != "world":
                continue
            if self.lidar_plane_only and not (st.top_z <= plane_z <= st.bottom_z):
                continue
            rects.append((st.position[:2].copy(), st.half[:2].copy(), st.yaw))
        for wall in self.world.walls:
            if self.lidar_plane_only and wall.height < self.params.lidar_height:
                continue
            rects.append(_wall_rectangle(wall))
        return rects

    # ------------------------------------------------------------------ ground truth
    def ground_truth_pose(self) -> np.ndarray:
        """True base pose ``[x, y, theta]`` in the world (NED; m, m, rad in (-pi, pi])."""
        return self._pose.copy()

    def object_position(self, name: str) -> np.ndarray:
        """True centre of box ``name`` in the world (NED, m)."""
        if name not in self._boxes:
            raise KeyError(f"no object {name!r} in the world; objects: {list(self._boxes)}")
        return self._boxes[name].position.copy()

    def object_yaw(self, name: str) -> float:
        """True yaw of box ``name`` about the world z axis (down), rad."""
        if name not in self._boxes:
            raise KeyError(f"no object {name!r} in the world; objects: {list(self._boxes)}")
        return float(self._boxes[name].yaw)


# ---------------------------------------------------------------------- geometry helpers
def _wall_rectangle(wall: Wall) -> tuple[np.ndarray, np.ndarray, float]:
    """(centre xy, half extents, yaw) of a wall's footprint: its length by its thickness."""
    a, b = np.asarray(wall.start), np.asarray(wall.end)
    d = b - a
    half = np.array([0.5 * float(np.hypot(*d)), 0.5 * wall.thickness])
    return 0.5 * (a + b), half, math.atan2(d[1], d[0])


def _rotate(v: np.ndarray, angle: float) -> np.ndarray:
    """Rotate the 2-D vector ``v`` by ``angle`` (x towards y), rad."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1]])


def _ray_rectangle(
    origin: np.ndarray, dirs: np.ndarray, centre: np.ndarray, half: np.ndarray, yaw: float
) -> np.ndarray:
    """Distance along each unit ray (n x 2) to an oriented rectangle; ``inf`` on a miss or
    when the origin is inside it (slab method in the rectangle's frame)."""
    o = _rotate(origin - centre, -yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    d = np.stack([c * dirs[:, 0] + s * dirs[:, 1], -s * dirs[:, 0] + c * dirs[:, 1]], axis=1)
    t_near = np.full(len(dirs), -np.inf)
    t_far = np.full(len(dirs), np.inf)
    for k in range(2):
        dk = d[:, k]
        parallel = np.abs(dk) < 1e-12
        safe = np.where(parallel, 1.0, dk)
        t1 = (-half[k] - o[k]) / safe
        t2 = (half[k] - o[k]) / safe
        lo = np.where(parallel, -np.inf, np.minimum(t1, t2))
        hi = np.where(parallel, np.inf, np.maximum(t1, t2))
        if abs(o[k]) > half[k]:
            # Parallel rays outside the slab never enter it.
            lo = np.where(parallel, np.inf, lo)
        t_near = np.maximum(t_near, lo)
        t_far = np.minimum(t_far, hi)
    hit = (t_near <= t_far) & (t_near >= 0.0)
    return np.where(hit, t_near, np.inf)


def _ray_circle(
    origin: np.ndarray, dirs: np.ndarray, centre: np.ndarray, radius: float
) -> np.ndarray:
    """Distance along each unit ray to a circle; ``inf`` on a miss or from inside."""
    m = origin - centre
    b = dirs @ m
    c = float(m @ m) - radius * radius
    disc = b * b - c
    with np.errstate(invalid="ignore"):
        t = -b - np.sqrt(disc)
    hit = (disc >= 0.0) & (t >= 0.0) & (c > 0.0)
    return np.where(hit, t, np.inf)


def _disc_rectangle_push(c: np.ndarray, r: float, centre: np.ndarray, half: np.ndarray,
                         yaw: float) -> np.ndarray:
    """Smallest x-y translation of an oriented rectangle that takes it out of a disc."""
    local = _rotate(c - centre, -yaw)
    closest = np.clip(local, -half, half)
    d = local - closest
    dist = float(np.hypot(*d))
    if dist >= r:
        return np.zeros(2)
    if dist > 1e-12:  # disc centre outside the rectangle: push along the contact normal
        return _rotate(-d / dist * (r - dist), yaw)
    # Disc centre inside: out through the nearest side.
    depth = half - np.abs(local)
    k = int(np.argmin(depth))
    push = np.zeros(2)
    push[k] = -np.sign(local[k] or 1.0) * (depth[k] + r)
    return _rotate(push, yaw)


def _rectangle_push(c1: np.ndarray, h1: np.ndarray, yaw1: float, c2: np.ndarray,
                    h2: np.ndarray, yaw2: float) -> np.ndarray:
    """Smallest translation of rectangle 2 out of rectangle 1 (separating axes)."""
    axes = [np.array([math.cos(a), math.sin(a)]) for a in (yaw1, yaw1 + math.pi / 2,
                                                            yaw2, yaw2 + math.pi / 2)]
    u1, v1 = axes[0], axes[1]
    u2, v2 = axes[2], axes[3]
    best, best_axis = math.inf, None
    for ax in axes:
        r1 = h1[0] * abs(u1 @ ax) + h1[1] * abs(v1 @ ax)
        r2 = h2[0] * abs(u2 @ ax) + h2[1] * abs(v2 @ ax)
        sep = float((c2 - c1) @ ax)
        overlap = r1 + r2 - abs(sep)
        if overlap <= 0:
            return np.zeros(2)
        if overlap < best:
            best, best_axis = overlap, ax * (1.0 if sep >= 0 else -1.0)
    return best_axis * best  # type: ignore[operator]
