"""The report's three figures from a run's MCAP log.

``read_run`` turns ``run.mcap`` into numpy arrays (:class:`RunData`); ``plot_run`` draws

1. ``errors.png``: arm joint positions q1..q4 (rad) with their limits dashed, the
   end-effector error norm and, when logged, the obstacle distance (m);
2. ``velocities.png``: the commanded quasi-velocities zeta over time;
3. ``xy_path.png``: base and end-effector paths in the world X-Y plane (NED: x north is
   up the page, y east to the right; equal aspect).

Figures are drawn on matplotlib's Agg canvas directly (no pyplot, no display, the global
backend is left alone), so plotting is headless and thread-safe.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from os import PathLike
from pathlib import Path
from typing import Any

import matplotlib
import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from taskprio.logging import (
    read_log,
    topics,
)
from taskprio.robots.params import SWIFTPRO

__all__ = ["RunData", "plot_run", "read_run"]

StrPath = str | PathLike[str]

ZETA_LABELS_6 = ("v", "w", "dq1", "dq2", "dq3", "dq4")
ZETA_LABELS_4 = ZETA_LABELS_6[2:]


@dataclass
class RunData:
    """Arrays read from one run log. Times in s, angles in rad, lengths in m."""

    #: Source file.
    path: Path
    #: Joint-state times (N,) and arm joint positions q1..q4 (N, 4).
    t_joints: np.ndarray
    q_arm: np.ndarray
    #: Joint limits (4,) from the log's ``joint_limits`` metadata, else robot params.
    q_lower: np.ndarray
    q_upper: np.ndarray
    #: End-effector error norm samples.
    t_ee_error: np.ndarray
    ee_error_norm: np.ndarray
    #: Commanded quasi-velocities: (M,) times and (M, 6) [v, w, dq1..dq4] or (M, 4) dq.
    t_zeta: np.ndarray
    zeta: np.ndarray
    #: Topic ``zeta`` came from (``/taskprio/cmd/zeta`` or ``/taskprio/cmd/arm_dq``).
    zeta_topic: str
    #: End-effector XY path (L, 2) in the world frame and its times.
    t_ee: np.ndarray
    ee_xy: np.ndarray
    #: Base XY path (K, 2) and times; empty (0, 2) when no odometry was logged.
    t_base: np.ndarray
    base_xy: np.ndarray
    #: Topic of the base path (ground truth preferred), or "" when absent.
    base_topic: str = ""
    #: Obstacle distance, or None when not logged.
    t_obstacle: np.ndarray | None = None
    obstacle_distance: np.ndarray | None = None
    #: False when the log was truncated (run killed before close).
    complete: bool = True
    #: MCAP metadata records, name -> {key: value}.
    metadata: dict[str, dict[str, str]] | None = None

    @property
    def is_arm_only(self) -> bool:
        """True when the commands are arm joint rates only (4 values)."""
        return self.zeta.shape[1] == 4


def _resolve(path: StrPath) -> Path:
    p = Path(path)
    if p.is_dir():
        cand = p / "run.mcap"
        if cand.is_file():
            return cand
        found = sorted(p.glob("*.mcap"))
        if len(found) == 1:
            return found[0]
        raise FileNotFoundError(f"no run.mcap in directory {p}")
    if not p.is_file():
        raise FileNotFoundError(f"no such run log: {p}")
    return p


def _limits(metadata: dict[str, dict[str, str]]) -> tuple[np.ndarray, np.ndarray]:
    md = metadata.get("joint_limits")
    if md is not None:
        try:
            lo = np.asarray(json.loads(md["lower"]), dtype=float)
            hi = np.asarray(json.loads(md["upper"]), dtype=float)
            if lo.shape == hi.shape == (4,):
                return lo, hi
        except (KeyError, ValueError, TypeError):
            pass
    return np.asarray(SWIFTPRO.lower_limits, float), np.asarray(SWIFTPRO.upper_limits, float)


def read_run(path: StrPath) -> RunData:
    """Read a run directory (containing ``run.mcap``) or an ``.mcap`` file.

    :raises FileNotFoundError: the file / directory does not exist or holds no log.
    :raises ValueError: a needed topic is missing (the message names them): joint states,
        EE error norm, EE pose and a command topic (``/taskprio/cmd/zeta`` or ``.../arm_dq``).
    """
    p = _resolve(path)
    wanted = (
        topics.JOINT_STATES,
        topics.EE_ERROR_NORM,
        topics.EE_POSE,
        topics.OBSTACLE_DISTANCE,
        topics.CMD_ZETA,
        topics.CMD_ARM_DQ,
        topics.ODOM_GROUND_TRUTH,
        topics.ODOM,
    )
    log = read_log(p, topics=wanted)  # skip images, scans, tf: faster on long runs
    by_topic: dict[str, list[tuple[float, Any]]] = {}
    for m in log.messages:
        by_topic.setdefault(m.topic, []).append((m.t, m.message))

    needed = (topics.JOINT_STATES, topics.EE_ERROR_NORM, topics.EE_POSE)
    missing = [tp for tp in needed if tp not in by_topic]
    zeta_topic = next((tp for tp in (topics.CMD_ZETA, topics.CMD_ARM_DQ) if tp in by_topic), "")
    if not zeta_topic:
        missing.append(f"{topics.CMD_ZETA} (or {topics.CMD_ARM_DQ})")
    if missing:
        raise ValueError(f"run log {p} lacks the topics: {', '.join(missing)}")

    # arm joints, picked by name from each JointState
    tj, qs = [], []
    for t, msg in by_topic[topics.JOINT_STATES]:
        names = list(msg.name)
        if all(j in names for j in topics.ARM_JOINTS):
            tj.append(t)
            qs.append([msg.position[names.index(j)] for j in topics.ARM_JOINTS])
    if not tj:
        arm = ", ".join(topics.ARM_JOINTS)
        raise ValueError(f"{topics.JOINT_STATES} in {p} carries none of {arm}")

    def scalars(topic: str) -> tuple[np.ndarray, np.ndarray]:
        rows = by_topic[topic]
        return np.array([r[0] for r in rows]), np.array([float(r[1].data) for r in rows])

    te, ee_err = scalars(topics.EE_ERROR_NORM)
    t_obs = d_obs = None
    if topics.OBSTACLE_DISTANCE in by_topic:
        t_obs, d_obs = scalars(topics.OBSTACLE_DISTANCE)

    width = 6 if zeta_topic == topics.CMD_ZETA else 4
    tz, zs = [], []
    for t, msg in by_topic[zeta_topic]:
        data = list(msg.data)
        if len(data) != width:
            raise ValueError(f"{zeta_topic} in {p}: expected {width} values, got {len(data)}")
        tz.append(t)
        zs.append(data)

    def path_xy(topic: str, odom: bool) -> tuple[np.ndarray, np.ndarray]:
        rows = by_topic[topic]
        pos = [(r[1].pose.pose.position if odom else r[1].pose.position) for r in rows]
        xy = np.array([[q.x, q.y] for q in pos], dtype=float).reshape(-1, 2)
        return np.array([r[0] for r in rows]), xy

    base_topic = next((tp for tp in (topics.ODOM_GROUND_TRUTH, topics.ODOM) if tp in by_topic), "")
    if base_topic:
        tb, bxy = path_xy(base_topic, odom=True)
    else:
        tb, bxy = np.zeros(0), np.zeros((0, 2))
    t_ee, ee_xy = path_xy(topics.EE_POSE, odom=False)

    lo, hi = _limits(log.metadata)
    return RunData(
        path=p,
        t_joints=np.asarray(tj, float),
        q_arm=np.asarray(qs, float).reshape(-1, 4),
        q_lower=lo,
        q_upper=hi,
        t_ee_error=te,
        ee_error_norm=ee_err,
        t_zeta=np.asarray(tz, float),
        zeta=np.asarray(zs, float).reshape(-1, width),
        zeta_topic=zeta_topic,
        t_ee=t_ee,
        ee_xy=ee_xy,
        t_base=tb,
        base_xy=bxy,
        base_topic=base_topic,
        t_obstacle=t_obs,
        obstacle_distance=d_obs,
        complete=log.complete,
        metadata=log.metadata,
    )


def _figure(size: tuple[float, float]) -> Figure:
    fig = Figure(figsize=size)
    FigureCanvasAgg(fig)
    return fig


def _title(run: RunData) -> str:
    mission = (run.metadata or {}).get("mission", {}).get("name", "")
    name = mission or run.path.parent.name or run.path.stem
    return name + ("" if run.complete else " (log truncated)")


def _plot_errors(run: RunData, out: Path) -> Path:
    n = 3 if run.obstacle_distance is not None else 2
    fig = _figure((9, 2.6 * n + 1))
    axes = fig.subplots(n, 1, sharex=True, squeeze=False)
    ax = axes[0, 0]
    colors = matplotlib.rcParams["axes.prop_cycle"].by_key()["color"]
    for i in range(4):
        c = colors[i % len(colors)]
        ax.plot(run.t_joints, run.q_arm[:, i], color=c, label=f"q{i + 1}")
        ax.axhline(run.q_lower[i], color=c, ls="--", lw=0.9, alpha=0.8)
        ax.axhline(run.q_upper[i], color=c, ls="--", lw=0.9, alpha=0.8)
    ax.set_ylabel("joint position [rad]")
    ax.set_title(f"Arm joints (dashed: limits) - {_title(run)}")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    ax.grid(True, alpha=0.3)

    ax = axes[1, 0]
    ax.plot(*_break_gaps(run.t_ee_error, run.ee_error_norm), color="k", label="EE error norm")
    ax.set_ylabel("EE error norm [m]")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    if run.obstacle_distance is not None and run.t_obstacle is not None:
        ax = axes[2, 0]
        ax.plot(*_break_gaps(run.t_obstacle, run.obstacle_distance), color="tab:red",
                label="obstacle distance")
        ax.set_ylabel("distance [m]")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    axes[-1, 0].set_xlabel("time [s]")
    fig.tight_layout()
    path = out / "errors.png"
    fig.savefig(path, dpi=120)
    return path


def _plot_velocities(run: RunData, out: Path) -> Path:
    if run.is_arm_only:
        fig = _figure((9, 3.6))
        axes = fig.subplots(1, 1, squeeze=False)
        arm_ax, groups = (
            axes[0, 0],
            [(axes[0, 0], range(4), ZETA_LABELS_4, "arm joint rates [rad/s]")],
        )
    else:
        fig = _figure((9, 6))
        axes = fig.subplots(2, 1, sharex=True, squeeze=False)
        arm_ax = axes[1, 0]
        groups = [
            (axes[0, 0], range(2), ZETA_LABELS_6[:2], "base: v [m/s], w [rad/s]"),
            (arm_ax, range(2, 6), ZETA_LABELS_6[2:], "arm joint rates [rad/s]"),
        ]
    for ax, idx, labels, ylabel in groups:
        for i, lab in zip(idx, labels, strict=True):
            ax.plot(run.t_zeta, run.zeta[:, i], label=lab)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    axes[0, 0].set_title(f"Commanded quasi-velocities ({run.zeta_topic}) - {_title(run)}")
    arm_ax.set_xlabel("time [s]")
    fig.tight_layout()
    path = out / "velocities.png"
    fig.savefig(path, dpi=120)
    return path


def _plot_xy(run: RunData, out: Path) -> Path:
    fig = _figure((7, 7))
    ax = fig.subplots()
    # NED map view: x (north) up the page, y (east) to the right
    if len(run.base_xy):
        ax.plot(run.base_xy[:, 1], run.base_xy[:, 0], color="tab:blue", label="base")
        ax.plot(run.base_xy[0, 1], run.base_xy[0, 0], "o", color="tab:blue", ms=6)
    if len(run.ee_xy):
        ax.plot(run.ee_xy[:, 1], run.ee_xy[:, 0], color="tab:orange", label="end-effector")
        ax.plot(run.ee_xy[0, 1], run.ee_xy[0, 0], "o", color="tab:orange", ms=6)
        ax.plot(run.ee_xy[-1, 1], run.ee_xy[-1, 0], "x", color="tab:orange", ms=8)
    ax.set_xlabel("y (east) [m]")
    ax.set_ylabel("x (north) [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    src = f" (base: {run.base_topic})" if run.base_topic else ""
    ax.set_title(f"X-Y paths, world NED{src}; o start, x end\n{_title(run)}", fontsize="medium")
    ax.legend(loc="best", fontsize="small")
    fig.tight_layout()
    path = out / "xy_path.png"
    fig.savefig(path, dpi=120)
    return path


def plot_run(run: RunData | StrPath, out_dir: StrPath) -> list[Path]:
    """Draw ``errors.png``, ``velocities.png`` and ``xy_path.png`` into ``out_dir``.

    :param run: data from :func:`read_run`, or a path it accepts.
    :param out_dir: output directory (created if needed).
    :returns: the three PNG paths in that order.
    """
    data = run if isinstance(run, RunData) else read_run(run)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    return [_plot_errors(data, out), _plot_velocities(data, out), _plot_xy(data, out)]


def _break_gaps(t: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Insert NaN where samples stop for a while (no motion in progress, obstacle task off),
    so the plot shows a gap instead of a straight line across it."""
    if len(t) < 3:
        return t, y
    dt = np.diff(t)
    gap = dt > 5.0 * float(np.median(dt))
    if not np.any(gap):
        return t, y
    idx = np.flatnonzero(gap) + 1
    return (np.insert(t.astype(float), idx, np.nan), np.insert(y.astype(float), idx, np.nan))
