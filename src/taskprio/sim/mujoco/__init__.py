"""MuJoCo simulator of the Turtlebot 2 + uArm Swift Pro (:class:`MujocoSim`).

Rendering is headless: ``MUJOCO_GL`` defaults to ``egl`` (set before MuJoCo is imported);
when no EGL library can be loaded it falls back to ``osmesa``. The renderer itself is
created lazily, on the first image. MuJoCo's warnings are routed to the running simulator
(and from there into the run's log) instead of ``MUJOCO_LOG.TXT``
(:mod:`~taskprio.sim.mujoco.warning_router`).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os


def _choose_gl() -> None:
    if "MUJOCO_GL" in os.environ:
        return
    lib = ctypes.util.find_library("EGL")
    try:
        if lib is None:
            raise OSError("no libEGL")
        ctypes.CDLL(lib)
        os.environ["MUJOCO_GL"] = "egl"
    except OSError:
        os.environ["MUJOCO_GL"] = "osmesa"
        os.environ.setdefault("PYOPENGL_PLATFORM", "osmesa")


_choose_gl()

from taskprio.sim.mujoco import warning_router  # noqa: E402
from taskprio.sim.mujoco.model import ModelSettings, build_mjcf  # noqa: E402
from taskprio.sim.mujoco.sim import MujocoSim  # noqa: E402

warning_router.install()

__all__ = ["ModelSettings", "MujocoSim", "build_mjcf"]
