"""Task D: how three ways of reaching configuration targets fare on random targets.

Targets ``[x, y, z, yaw]`` are drawn 0.5-2.5 m from the robot in any direction (behind and
beside included), cup heights 0.13-0.28 m, any yaw. Each method starts from the home pose
at the origin and has 60 simulated seconds (kinematic model, 50 Hz, the mission's
controller settings) to bring the cup within 1 cm and 0.01 rad:

* ``plain``: joint limits + the report's configuration task (yaw row always on);
* ``yaw_blend``: the same with ``ConfigurationTask(yaw_blend=(0.25, 0.03))`` (the yaw row
  gives way far from the target and is corrected close in);
* ``placement + yaw_blend``: mission D as shipped: the base is first placed (turn, drive,
  turn) where the home-posture arm points along the target yaw, then the blended task.

Run: ``python benchmarks/task_d_methods.py [--n 40] [--plot docs/task_d_methods.png]``.
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

import numpy as np

from taskprio import TaskPriority
from taskprio.kinematics.unicycle import wrap_angle
from taskprio.missions import load_scenario, run_mission
from taskprio.robots import turtlebot_swiftpro
from taskprio.robots.params import TURTLEBOT
from taskprio.tasks import ConfigurationTask, JointLimitTask

ROBOT = turtlebot_swiftpro()
HOME = np.array([0.0, 0.0, 0.0, *TURTLEBOT.arm.home])


def targets(n: int, seed: int) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        r, a = rng.uniform(0.5, 2.5), rng.uniform(-math.pi, math.pi)
        out.append(np.array([r * math.cos(a), r * math.sin(a), -rng.uniform(0.13, 0.28),
                             rng.uniform(-math.pi, math.pi)]))
    return out


def controller_only(target: np.ndarray, blend: bool, limit_s: float = 60.0) -> bool:
    tasks = [JointLimitTask(j) for j in ("q1", "q2", "q3", "q4")]
    tasks.append(ConfigurationTask(target, name="ee",
                                   yaw_blend=(0.25, 0.03) if blend else None))
    ctl = TaskPriority(ROBOT, tasks, damping=0.05, damping_region=0.1,
                       max_velocity=[0.5, 1.5, 1, 1, 1, 1])
    lo, hi = ROBOT.joint_limits
    q, dt = HOME.copy(), 0.02
    for _ in range(int(limit_s / dt)):
        q = ROBOT.integrate(q, ctl.step(q), dt)
        q[3:] = np.clip(q[3:], lo, hi)
        if (np.linalg.norm(target[:3] - ROBOT.ee_position(q)) < 0.01
                and abs(wrap_angle(target[3] - ROBOT.ee_yaw(q))) < 0.01):
            return True
    return False


def mission(target: np.ndarray, folder: Path) -> bool:
    path = folder / "d.toml"
    path.write_text('[mission]\nname = "D"\n[controller]\nsubtask_timeout_s = 60\n'
                    f'[targets]\nlocations = [{[float(v) for v in target]}]\n')
    s = run_mission(load_scenario(path, mission="D"), sim="kinematic", out_dir=folder / "run",
                    quiet=True, make_plots=False).summary
    return bool(s["success"]) and s["max_joint_limit_violation_rad"] == 0.0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=40)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--plot", type=Path)
    args = ap.parse_args()
    ts = targets(args.n, args.seed)
    results: dict[str, list[bool]] = {"plain": [], "yaw_blend": [], "placement + yaw_blend": []}
    with tempfile.TemporaryDirectory() as tmp:
        for t in ts:
            results["plain"].append(controller_only(t, False))
            results["yaw_blend"].append(controller_only(t, True))
            results["placement + yaw_blend"].append(mission(t, Path(tmp)))
    for name, ok in results.items():
        print(f"{name:24s} {sum(ok):3d}/{len(ok)} reached ({100 * sum(ok) / len(ok):5.1f} %)")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, axes = plt.subplots(1, 3, figsize=(12, 4.2), sharex=True, sharey=True)
        for ax, (name, ok) in zip(axes, results.items(), strict=True):
            for t, good in zip(ts, ok, strict=True):
                c = "tab:green" if good else "tab:red"
                ax.plot(t[1], t[0], "o", color=c, ms=5)
                ax.arrow(t[1], t[0], 0.2 * math.sin(t[3]), 0.2 * math.cos(t[3]), color=c,
                         head_width=0.05, length_includes_head=True)
            ax.plot([0], [0], "k^", ms=10)
            ax.set_title(f"{name}: {sum(ok)}/{len(ok)}")
            ax.set_xlabel("y (right), m")
            ax.set_aspect("equal")
            ax.grid(alpha=0.3)
        axes[0].set_ylabel("x (forward), m")
        fig.suptitle("Task D, random configuration targets (arrow: target yaw); green reached "
                     "within 1 cm / 0.01 rad in 60 s, red not")
        fig.tight_layout()
        args.plot.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(args.plot, dpi=90)
        print(f"plot: {args.plot}")


if __name__ == "__main__":
    main()
