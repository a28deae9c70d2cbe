"""MuJoCo simulator of the Turtlebot 2 + uArm Swift Pro behind :class:`RobotInterface`.

All public quantities are in taskprio's frames (world NED, base frame ``R`` x forward,
y right, z down); the conversion to MuJoCo's z-up scene happens only in
:mod:`taskprio.sim.mujoco.frames`.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from taskprio.interface import CameraInfo, LaserScan
from taskprio.perception.camera import camera_info_from_params
from taskprio.robots.params import TURTLEBOT, TurtlebotParams
from taskprio.sim.mujoco import warning_router
from taskprio.sim.mujoco.frames import FLIP, mj_to_ned, yaw_mj_to_ned, yaw_ned_to_mj
from taskprio.sim.mujoco.model import ARM_GROUP, ROBOT_GROUP, ModelSettings, build_mjcf
from taskprio.sim.simulated import SimulatedRobot
from taskprio.sim.world import World

__all__ = ["MujocoSim"]

#: How far above the top face (m) the cup tip may be and still grip.
SUCTION_GAP = 0.005
#: How far below the top face (m) the cup tip may be (pressed into the box) and still grip.
SUCTION_PRESS = 0.01
#: Most MuJoCo warnings a simulator keeps until they are popped (later ones are counted).
MAX_WARNINGS = 1000


class MujocoSim(SimulatedRobot):
    """Physics simulation of the robot in ``world`` with MuJoCo.

    Args:
        world: the scene, NED.
        params: robot parameters.
        timestep: physics step, s (0.004 s gives about 100x real time on one core).
        render: whether camera images may be rendered. With ``False`` :meth:`camera_image`
            and :meth:`render_follow` raise ``RuntimeError``; with ``True`` the renderer is
            still created only on the first image.
        settings: model tuning (servo gains, wheel motors, ...); ``timestep`` overrides
            its time step.

    The wheels are velocity-servoed motors that move the base through friction, so the
    base pose (:meth:`ground_truth_pose`) drifts from wheel odometry. Arm joints are
    stepper-like: an integrated velocity target, clipped to the joint limits, tracked by a
    stiff servo. ``q3`` is the absolute angle of the upper arm as in the report's eq. (7).
    """

    def __init__(
        self,
        world: World,
        params: TurtlebotParams = TURTLEBOT,
        timestep: float = 0.004,
        render: bool = True,
        settings: ModelSettings | None = None,
    ) -> None:
        super().__init__(world, params)
        if not (math.isfinite(timestep) and 0 < timestep <= 0.02):
            raise ValueError(f"timestep must be in (0, 0.02] s, got {timestep}")
        base = settings or ModelSettings()
        self.settings = ModelSettings(**{**base.__dict__, "timestep": float(timestep)})
        self.render_enabled = bool(render)
        #: Farthest depth :meth:`depth_image` returns (a RealSense D435's useful range), m.
        self.depth_range = 6.0
        self._warnings: list[str] = []
        #: MuJoCo warnings dropped because :data:`MAX_WARNINGS` were waiting.
        self.dropped_warnings = 0
        warning_router.subscribe(self)
        xml, assets = build_mjcf(world, params, self.settings)
        #: The MJCF text the model was compiled from (for debugging and export).
        self.mjcf = xml
        self.model = mujoco.MjModel.from_xml_string(xml, assets)
        self.data = mujoco.MjData(self.model)
        self._rng = np.random.default_rng(world.seed)
        self._renderers: dict[tuple[int, int], mujoco.Renderer] = {}
        # Geom groups drawn by the robot's camera (not the base it sits in) and by the
        # follow camera (everything); sites are never drawn.
        self._camera_option = _scene_option(ROBOT_GROUP)
        self._follow_option = _scene_option(None)
        #: True after physics steps: positions derived from qpos (xpos, site_xpos, ...) are
        #: one step old until :meth:`_sync` recomputes them.
        self._dirty = False
        self._index()
        self._reset(world)
        self._encoders.advance(self.data.qpos[self._q_wheel])

    # ------------------------------------------------------------------ setup
    def _index(self) -> None:
        m = self.model

        def jid(name: str) -> int:
            return int(m.joint(name).id)

        def qadr(name: str) -> int:
            return int(m.jnt_qposadr[jid(name)])

        def vadr(name: str) -> int:
            return int(m.jnt_dofadr[jid(name)])

        self._q_base = [qadr(n) for n in ("base_x", "base_y", "base_yaw")]
        self._q_arm = {n: qadr(f"swiftpro_{n}") for n in ("q1", "q2", "j3", "jw", "q4")}
        self._v_arm = {n: vadr(f"swiftpro_{n}") for n in ("q1", "q2", "j3", "jw", "q4")}
        self._q_wheel = [qadr("wheel_left_joint"), qadr("wheel_right_joint")]
        self._v_wheel = [vadr("wheel_left_joint"), vadr("wheel_right_joint")]
        self._act_servo = [int(m.actuator(f"q{i}_servo").id) for i in range(1, 5)]
        self._act_damper = [int(m.actuator(f"q{i}_damper").id) for i in range(1, 5)]
        self._act_wheel = [int(m.actuator(f"wheel_{s}_motor").id) for s in ("left", "right")]
        self._act_adr = [int(m.actuator_actadr[a]) for a in self._act_servo]
        self._ee_site = int(m.site("ee").id)
        self._cup_body = int(m.body("swiftpro_cup").id)
        self._base_body = int(m.body("base").id)
        self._lidar_site = int(m.site("lidar").id)
        self._box_body = {b.name: int(m.body(b.name).id) for b in self.world.boxes}
        self._box_geom = {b.name: int(m.geom(f"{b.name}_geom").id) for b in self.world.boxes}
        self._box_weld = {b.name: int(m.equality(f"suction_{b.name}").id) for b in self.world.boxes}
        # Lidar: rays in the base frame, MuJoCo coordinates, and the geom groups it sees.
        n = self.params.lidar_rays
        self._lidar_angles = -math.pi + 2 * math.pi * np.arange(n) / n
        robot_groups = (ROBOT_GROUP, ARM_GROUP)
        self._lidar_groups = np.array([g not in robot_groups for g in range(6)], np.uint8)
        self._lidar_dist = np.empty(n)
        self._lidar_geom = np.empty(n, dtype=np.int32)

    def _reset(self, world: World) -> None:
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        x, y, th = world.start_pose
        d.qpos[self._q_base] = [x, -y, yaw_ned_to_mj(th)]
        q1, q2, q3, q4 = self._clip_arm(np.array(world.start_arm, dtype=float))
        qa = self._q_arm
        d.qpos[qa["q1"]], d.qpos[qa["q2"]] = q1, q2
        d.qpos[qa["j3"]], d.qpos[qa["jw"]], d.qpos[qa["q4"]] = q3 - q2, -q3, q4
        d.act[self._act_adr] = [q1, q2, q3, q4]
        mujoco.mj_forward(m, d)

    def _clip_arm(self, q: np.ndarray) -> np.ndarray:
        a = self.params.arm
        lo, hi = np.array(a.lower_limits), np.array(a.upper_limits)
        if np.any(q < lo - 1e-9) or np.any(q > hi + 1e-9):
            raise ValueError(
                f"start_arm {q.tolist()} is outside the joint limits [{list(lo)}, {list(hi)}]"
            )
        return np.clip(q, lo, hi)

    # ------------------------------------------------------------------ clock
    @property
    def time(self) -> float:
        """Simulated time, s."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Physics time step, s."""
        return float(self.model.opt.timestep)

    def advance(self, dt: float) -> None:
        """Simulate ``dt`` seconds (rounded to whole physics steps) with the current
        commands. While the pump is on and nothing is held, the cup grips a box as soon
        as its tip touches the box's top face."""
        if not math.isfinite(dt) or dt < 0:
            raise ValueError(f"dt must be finite and >= 0, got {dt}")
        n = round(dt / self.model.opt.timestep)
        if n:
            self._dirty = True
        if self._suction and self._held is None and self._box_body:
            # Check for a grip every step while the cup is searching.
            for _ in range(n):
                mujoco.mj_step(self.model, self.data)
                if self._try_grip(sync=False):
                    n_left = n - _ - 1
                    if n_left:
                        mujoco.mj_step(self.model, self.data, n_left)
                    break
        elif n:
            mujoco.mj_step(self.model, self.data, n)
        self._encoders.advance(self.data.qpos[self._q_wheel])

    def _sync(self) -> None:
        """Recompute positions from the current state (mj_step leaves them one step old)."""
        if self._dirty:
            mujoco.mj_forward(self.model, self.data)
            self._dirty = False

    # ------------------------------------------------------------------ joint states
    def arm_joint_positions(self) -> np.ndarray:
        """Arm joints ``q1..q4``, rad; ``q3`` is the absolute upper-arm angle."""
        q, qa = self.data.qpos, self._q_arm
        return np.array([q[qa["q1"]], q[qa["q2"]], q[qa["q2"]] + q[qa["j3"]], q[qa["q4"]]])

    def arm_joint_velocities(self) -> np.ndarray:
        """Arm joint rates, rad/s."""
        v, va = self.data.qvel, self._v_arm
        return np.array([v[va["q1"]], v[va["q2"]], v[va["q2"]] + v[va["j3"]], v[va["q4"]]])

    def wheel_joint_velocities(self) -> np.ndarray:
        """Wheel rates ``[left, right]``, rad/s (with the systematic odometry error)."""
        return self._encoders.velocities(self.data.qvel[self._v_wheel])

    # ------------------------------------------------------------------ commands
    def _apply_wheel_velocities(self, wheel_speeds: np.ndarray) -> None:
        self.data.ctrl[self._act_wheel] = wheel_speeds

    def _apply_arm_velocities(self, dq: np.ndarray) -> None:
        # The servo targets integrate dq (clipped to the joint range by actrange); the
        # dampers get the same rates as a velocity reference, so ramps are tracked without lag.
        self.data.ctrl[self._act_servo] = dq
        self.data.ctrl[self._act_damper] = dq

    # ------------------------------------------------------------------ suction cup
    def set_suction(self, on: bool) -> None:
        """Switch the pump. On: grip the box whose top face the cup tip touches (within
        ``SUCTION_GAP`` above or ``SUCTION_PRESS`` into it, inside the face), now or as soon
        as it touches one. Off: release the held box, which then falls."""
        self._suction = bool(on)
        if self._suction:
            if self._held is None:
                self._try_grip()
        elif self._held is not None:
            self.data.eq_active[self._box_weld[self._held]] = 0
            self._held = None

    def _touching_box(self, sync: bool = True) -> str | None:
        """The box whose upward face the cup tip is on, or ``None``. With ``sync=False``
        positions of the start of the last step are used (cheaper inside the step loop)."""
        if sync:
            self._sync()
        d = self.data
        tip = d.site_xpos[self._ee_site]
        for name, gid in self._box_geom.items():
            R = d.geom_xmat[gid].reshape(3, 3)
            local = R.T @ (tip - d.geom_xpos[gid])
            half = self.model.geom_size[gid]
            up = R[2]  # world z (up) in the box frame
            k = int(np.argmax(np.abs(up)))
            if abs(up[k]) < 0.9:
                continue  # the box lies tilted: no flat face up
            sign = math.copysign(1.0, up[k])
            height = sign * local[k] - half[k]  # tip height above the top face, m
            others = [i for i in range(3) if i != k]
            inside = all(abs(local[i]) <= half[i] for i in others)
            if inside and -SUCTION_PRESS <= height <= SUCTION_GAP:
                return name
        return None

    def _try_grip(self, sync: bool = True) -> bool:
        name = self._touching_box(sync)
        if name is None:
            return False
        m, d = self.model, self.data
        b1, b2 = self._cup_body, self._box_body[name]
        R1 = d.xmat[b1].reshape(3, 3)
        rel_pos = R1.T @ (d.xpos[b2] - d.xpos[b1])
        q1_inv = np.empty(4)
        mujoco.mju_negQuat(q1_inv, d.xquat[b1])
        rel_quat = np.empty(4)
        mujoco.mju_mulQuat(rel_quat, q1_inv, d.xquat[b2])
        eq = self._box_weld[name]
        m.eq_data[eq, 0:3] = 0.0  # anchor at the box's origin
        m.eq_data[eq, 3:6] = rel_pos
        m.eq_data[eq, 6:10] = rel_quat
        m.eq_data[eq, 10] = 1.0  # torquescale
        d.eq_active[eq] = 1
        self._held = name
        return True

    # ------------------------------------------------------------------ sensors
    def camera_info(self) -> CameraInfo:
        """Pinhole model of the RealSense colour camera.

        ``fy = (h/2) / tan(fovy/2)``, ``fx = fy``; MuJoCo pixel ``i`` covers ``[i, i+1)``,
        so the optical axis falls on ``cx = (w - 1)/2``, ``cy = (h - 1)/2`` in OpenCV's
        pixel-centre convention. ``base_T_camera`` is the optical frame (x right, y down,
        z forward) in the base frame ``R`` (x forward, y right, z down), m.
        """
        return camera_info_from_params(self.params)

    def _renderer(self, width: int, height: int) -> mujoco.Renderer:
        if not self.render_enabled:
            raise RuntimeError("this MujocoSim was built with render=False: no images")
        key = (int(width), int(height))
        if key not in self._renderers:
            for name, v in (("width", width), ("height", height)):
                if not 1 <= v <= (1280 if name == "width" else 960):
                    raise ValueError(f"image {name} must be in 1..1280x960 pixels, got {v}")
            try:
                self._renderers[key] = mujoco.Renderer(self.model, key[1], key[0])
            except Exception as exc:  # pragma: no cover - depends on the GL stack
                raise RuntimeError(
                    f"could not create a MuJoCo renderer (MUJOCO_GL={_gl_backend()!r}): {exc}. "
                    "Set MUJOCO_GL=osmesa (and PYOPENGL_PLATFORM=osmesa) before importing."
                ) from exc
        return self._renderers[key]

    def camera_image(self) -> np.ndarray:
        """The RealSense colour image now, ``480 x 640 x 3`` uint8 RGB."""
        p = self.params
        r = self._renderer(p.camera_width, p.camera_height_px)
        self._sync()
        r.update_scene(self.data, camera="realsense", scene_option=self._camera_option)
        return r.render()  # a new array each call (no copy needed)

    def depth_image(self) -> np.ndarray:
        """The RealSense depth image now, ``480 x 640`` float32 metres along the optical
        axis (aligned with :meth:`camera_image`); ``NaN`` beyond ``depth_range`` (m) where
        a real RGB-D camera returns nothing. Costs about one colour render."""
        p = self.params
        r = self._renderer(p.camera_width, p.camera_height_px)
        self._sync()
        r.update_scene(self.data, camera="realsense", scene_option=self._camera_option)
        r.enable_depth_rendering()
        try:
            depth = np.asarray(r.render(), dtype=np.float32)
        finally:
            r.disable_depth_rendering()
        depth[~(depth <= self.depth_range)] = np.nan
        return depth

    def render_follow(
        self,
        width: int = 640,
        height: int = 480,
        distance: float = 1.8,
        elevation_deg: float = -28.0,
    ) -> np.ndarray:
        """A view from behind and above the robot (for mission videos), uint8 RGB.

        Args:
            width, height: image size, pixels.
            distance: camera distance from a point 0.25 m above the base centre, m.
            elevation_deg: camera elevation, degrees (negative looks down).
        """
        r = self._renderer(width, height)
        self._sync()
        cam = mujoco.MjvCamera()
        cam.type = mujoco.mjtCamera.mjCAMERA_FREE
        d = self.data
        cam.lookat[:] = [d.qpos[self._q_base[0]], d.qpos[self._q_base[1]], 0.25]
        cam.distance = float(distance)
        cam.azimuth = math.degrees(float(d.qpos[self._q_base[2]]))
        cam.elevation = float(elevation_deg)
        r.update_scene(d, camera=cam, scene_option=self._follow_option)
        return r.render()  # a new array each call

    def lidar_scan(self) -> LaserScan:
        """360 rays from the lidar, about the base z axis (down): angle 0 is forward,
        positive angles to the robot's right, from ``-pi`` in steps of ``2 pi / n``.
        The robot's own geoms are not seen; ``inf`` where nothing is hit between the
        range limits; ``World.lidar_noise`` adds Gaussian noise (m) from the world's seed."""
        self._sync()
        p, d = self.params, self.data
        rmin, rmax = p.lidar_range
        yaw = float(d.qpos[self._q_base[2]])
        # Ray angle about z down is minus the angle about MuJoCo's z up.
        ang = yaw - self._lidar_angles
        vec = np.zeros((len(ang), 3))
        vec[:, 0], vec[:, 1] = np.cos(ang), np.sin(ang)
        pnt = d.site_xpos[self._lidar_site].copy()
        mujoco.mj_multiRay(
            self.model,
            d,
            pnt,
            vec.reshape(-1),
            self._lidar_groups,
            1,
            -1,
            self._lidar_geom,
            self._lidar_dist,
            None,
            len(ang),
            rmax,
        )
        ranges = self._lidar_dist.copy()
        if self.world.lidar_noise > 0:
            ranges = ranges + self._rng.normal(0.0, self.world.lidar_noise, len(ranges))
        bad = (self._lidar_geom < 0) | (ranges < rmin) | (ranges > rmax)
        ranges[bad] = np.inf
        return LaserScan(
            angle_min=-math.pi,
            angle_increment=2 * math.pi / len(ang),
            ranges=ranges,
            range_min=rmin,
            range_max=rmax,
            time=self.time,
        )

    # ------------------------------------------------------------------ ground truth
    def ground_truth_pose(self) -> np.ndarray:
        """True base pose ``[x, y, theta]``, NED (m, m, rad; theta wrapped to (-pi, pi])."""
        x, y, yaw = self.data.qpos[self._q_base]
        th = math.remainder(yaw_mj_to_ned(yaw), 2 * math.pi)
        return np.array([x, -y, th])

    def object_position(self, name: str) -> np.ndarray:
        """True centre of box ``name``, NED, m."""
        if name not in self._box_body:
            raise KeyError(f"no box {name!r} in the world; boxes: {list(self._box_body)}")
        self._sync()
        return mj_to_ned(self.data.xpos[self._box_body[name]])

    def object_pose(self, name: str) -> np.ndarray:
        """True pose of box ``name`` in the world (NED), 4 x 4."""
        pos = self.object_position(name)
        T = np.eye(4)
        T[:3, :3] = FLIP @ self.data.xmat[self._box_body[name]].reshape(3, 3) @ FLIP
        T[:3, 3] = pos
        return T

    def ee_position(self) -> np.ndarray:
        """True position of the suction cup tip, NED, m."""
        self._sync()
        return mj_to_ned(self.data.site_xpos[self._ee_site])

    # ------------------------------------------------------------------ MuJoCo's warnings
    def _mujoco_warning(self, text: str) -> None:
        """Called by :mod:`~taskprio.sim.mujoco.warning_router` for each MuJoCo warning."""
        if len(self._warnings) < MAX_WARNINGS:
            self._warnings.append(f"t = {self.time:.3f} s: {text}")
        else:
            self.dropped_warnings += 1

    def pop_warnings(self) -> list[str]:
        """MuJoCo's warnings since the last call (an unstable simulation, ...), oldest
        first, each prefixed with the simulated time; MuJoCo writes no MUJOCO_LOG.TXT."""
        out, self._warnings = self._warnings, []
        return out

    def close(self) -> None:
        """Free the renderers (the model and data are freed with the object)."""
        for r in self._renderers.values():
            r.close()
        self._renderers.clear()

    def __enter__(self) -> MujocoSim:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _scene_option(hidden_group: int | None) -> mujoco.MjvOption:
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = [1, 1, 1, 1, 1, 0]
    if hidden_group is not None:
        opt.geomgroup[hidden_group] = 0
    opt.sitegroup[:] = 0
    return opt


def _gl_backend() -> str:
    import os

    return os.environ.get("MUJOCO_GL", "")
