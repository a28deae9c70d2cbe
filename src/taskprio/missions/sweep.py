"""Randomised sweeps: many sensible layouts of a mission, run in parallel, judged honestly.

:func:`generate_layout` draws one layout from a seed (documented below and in the README);
:func:`run_sweep` writes each layout as a scenario file, runs them in a process pool (or on
a Ray cluster), and leaves in its folder:

* ``sweep.csv`` and ``sweep.json``: one row per run (outcome, failure reason and class,
  times, joint-limit violation, placing error, largest push, layout figures);
* ``sweep.json`` also holds the success-rate table by mission and failure class;
* ``failures.png``: where the layouts' targets lie (relative to the start pose) and which
  failed;
* ``failed/<mission>-<index>.toml``: every failed layout, a scenario file that
  ``taskprio mission MISSION --scenario FILE --sim SIM`` reproduces exactly (runs are
  deterministic for a given file).

The generator (``rng = numpy.random.default_rng([seed, index])``, world NED, metres and
radians; every layout keeps objects, places and the start at least ``MIN_GAP`` apart):

* start pose: ``x, y`` uniform in [-0.5, 0.5], ``theta`` uniform in [-pi, pi];
* D, D*: four locations 0.5-2.5 m from the start in any direction (behind and beside
  included), at cup heights 0.13-0.28 m, yaw uniform in [-pi, pi] (D); consecutive
  locations at least 0.3 m apart;
* E, F: the object within the arm's reach in front or to the left of the base (0.18-0.27 m
  from the arm's axis, 10-80 degrees left of straight ahead: straight ahead is q1's limit),
  clear of the body;
* G, H: the object 0.8-2.0 m from the start in any direction, the place 0.8-2.2 m from the
  start and 0.8 m or more from the object; box yaw uniform;
* rough priors: G knows the object within N(0, 4 mm) per axis (it places the object off
  by as much), H within N(0, 8 cm) (its camera corrects it); distractors are known within
  N(0, 1 cm);
* distractors: 0-2 more boxes (H: with other marker ids) 0.6 m or more from everything;
* sensor noise: lidar noise 0-1 cm; wheel slip (kinematic simulator) 0-0.3 %;
* I: indoor areas of 5-7 m with a loop, a dead end, furniture, three wanted boxes out of
  sight of the start and a distractor (:mod:`taskprio.missions.layout_i`).
"""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import re
import shutil
import sys
import tempfile
import time
from collections import Counter, defaultdict
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

__all__ = ["MIN_GAP", "SweepResult", "failure_class", "generate_layout", "layout_toml",
           "run_sweep"]

#: Smallest distance between the start, objects and places of a layout, m.
MIN_GAP = 0.6
BOX = (0.10, 0.10, 0.12)


# ----------------------------------------------------------------------------- generator
def _far_enough(p: np.ndarray, others: list[np.ndarray], gap: float) -> bool:
    return all(float(np.hypot(*(p - o))) >= gap for o in others)


def _ring(rng: np.random.Generator, centre: np.ndarray, r0: float, r1: float) -> np.ndarray:
    r, a = rng.uniform(r0, r1), rng.uniform(-math.pi, math.pi)
    return centre + r * np.array([math.cos(a), math.sin(a)])


def generate_layout(mission: str, seed: int, index: int) -> dict[str, Any]:
    """One random, sensible layout of ``mission`` as a scenario table (see the module
    docstring for the distributions); deterministic in ``(seed, index)``. It comes from the
    mission's registry record (``sweep_layout``).

    Raises:
        ValueError: unknown mission, or one without a layout generator.
    """
    from .registry import get_mission

    record = get_mission(mission)
    if record.sweep_layout is None:
        raise ValueError(f"mission {record.name} has no random layout generator; missions "
                         "that sweep: " + ", ".join(m.name for m in _sweepable()))
    return record.sweep_layout(record.name, seed, index)


def _sweepable() -> list[Any]:
    from .registry import missions

    return [m for m in missions() if m.sweep_layout is not None]


def base_layout(mission: str, seed: int, index: int
                ) -> tuple[np.random.Generator, dict[str, Any], np.ndarray, float]:
    """The part every D-H layout shares: ``(rng, table, start_xy, start_theta)`` with the
    start pose and the sensor noise drawn (``rng = default_rng([seed, index])``)."""
    rng = np.random.default_rng([seed, index])
    start = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)])
    theta = rng.uniform(-math.pi, math.pi)
    data: dict[str, Any] = {
        "mission": {"name": mission, "description": f"sweep layout {index} of seed {seed}"},
        "robot": {"start_pose": [*start.tolist(), theta]},
        "world": {"seed": int(rng.integers(0, 2**31 - 1)),
                  "lidar_noise": float(rng.uniform(0.0, 0.01)),
                  "wheel_slip": float(rng.uniform(0.0, 0.003))},
    }
    return rng, data, start, theta


def layout_locations(rng: np.random.Generator, data: dict[str, Any], start: np.ndarray,
                     theta: float, with_yaw: bool) -> None:
    """D, D*: four locations 0.5-2.5 m from the start, cup heights 0.13-0.28 m, a yaw
    (``with_yaw``, D) uniform in [-pi, pi]; consecutive locations 0.3 m apart or more."""
    locs: list[list[float]] = []
    prev = start
    while len(locs) < 4:
        p = _ring(rng, start, 0.5, 2.5)
        if float(np.hypot(*(p - prev))) < 0.3:
            continue
        z = -rng.uniform(0.13, 0.28)
        loc = [*p.tolist(), z]
        if with_yaw:
            loc.append(rng.uniform(-math.pi, math.pi))
        locs.append(loc)
        prev = p
    data["targets"] = {"locations": locs}
    data["mission"]["timeout_s"] = 600.0


def layout_in_reach(rng: np.random.Generator, data: dict[str, Any], start: np.ndarray,
                    theta: float) -> None:
    """E, F: the object within the arm's reach in front or to the left of the base."""
    c, s = math.cos(theta), math.sin(theta)
    while True:
        # Straight ahead is q1's upper limit (pi/2), which the joint-limit task keeps
        # 0.05-0.10 rad away from: stay 10 degrees inside it.
        r, a = rng.uniform(0.18, 0.27), rng.uniform(-80.0, -10.0) * math.pi / 180
        local = np.array([0.0507 + r * math.cos(a), r * math.sin(a)])
        if float(np.hypot(*local)) >= 0.177 + 0.5 * math.hypot(*BOX[:2]) + 0.02:
            break
    obj = start + np.array([c * local[0] - s * local[1], s * local[0] + c * local[1]])
    data["boxes"] = [{"name": "box", "position": obj.tolist(), "size": list(BOX),
                      "yaw": rng.uniform(-0.3, 0.3) + theta, "marker_id": 3,
                      "marker_size": 0.075}]
    data["targets"] = {"object": "box"}


def layout_transport(rng: np.random.Generator, data: dict[str, Any], start: np.ndarray,
                     theta: float, prior_sigma: float, marker_ids: bool = False) -> None:
    """G, H: the object 0.8-2.0 m from the start, the place 0.8-2.2 m from the start and
    0.8 m from the object, a prior of the object within N(0, ``prior_sigma``) per axis,
    0-2 distractors; ``marker_ids``: the targets name the object's marker (H)."""
    targets: dict[str, Any] = {"object": "box"}
    taken = [start]
    while True:
        obj = _ring(rng, start, 0.8, 2.0)
        place = _ring(rng, start, 0.8, 2.2)
        if float(np.hypot(*(place - obj))) >= 0.8:
            break
    boxes: list[dict[str, Any]] = [{"name": "box", "position": obj.tolist(),
                                    "size": list(BOX), "yaw": rng.uniform(-math.pi, math.pi),
                                    "marker_id": 3, "marker_size": 0.075}]
    targets["place"] = place.tolist()
    targets["known_object_position"] = (obj + rng.normal(0, prior_sigma, 2)).tolist()
    if marker_ids:
        targets["marker_ids"] = [3]
    taken += [obj, place]
    known: dict[str, list[float]] = {}
    for k in range(int(rng.integers(0, 3))):
        for _ in range(100):
            p = _ring(rng, start, 0.7, 2.4)
            if _far_enough(p, taken, MIN_GAP):
                name = f"distractor{k + 1}"
                boxes.append({"name": name, "position": p.tolist(), "size": list(BOX),
                              "yaw": rng.uniform(-math.pi, math.pi),
                              "marker_id": 10 + k, "marker_size": 0.075})
                known[name] = (p + rng.normal(0, 0.01, 2)).tolist()
                taken.append(p)
                break
    if known:
        targets["known_objects"] = known
    data["boxes"] = boxes
    data["targets"] = targets


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(float(v))
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {v!r} to TOML")


def layout_toml(data: dict[str, Any]) -> str:
    """A scenario table as TOML text (floats written exactly: ``repr``)."""
    lines = []
    for section in ("mission", "robot", "controller", "world", "targets"):
        if section in data:
            lines.append(f"[{section}]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in data[section].items()]
            lines.append("")
    for array in ("walls", "obstacles", "boxes"):
        for item in data.get(array, []):
            lines.append(f"[[{array}]]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in item.items()]
            lines.append("")
    return "\n".join(lines)


# ----------------------------------------------------------------------------- one run
_CLASSES = [
    (r"pushed", "object pushed"),
    (r"from its place target|placed off their place locations", "placed off target"),
    (r"found but not placed", "found, not placed"),
    (r"no collision-free way", "no path for the base"),
    (r"no free side", "no free approach side"),
    (r"cannot turn in place", "no room to turn"),
    (r"no object under the cup", "pick missed"),
    (r"not reached after \d+ replans: stuck", "base stuck (DWA)"),
    (r"^lidar: ", "lidar fault"),
    (r"^robot fault", "robot fault"),
    (r"stopped on an error|^exception", "exception"),
    (r"unreachable|not reachable", "goal unreachable"),
    (r"mission timed out", "mission timeout"),
    (r"timed out after \d+ s driving", "sub-task timeout"),
    (r"marker", "marker not found"),
    (r"timed out", "sub-task timeout"),
]


def failure_class(reason: str) -> str:
    """A short class of a failure reason (``""`` for a success)."""
    if not reason:
        return ""
    for pattern, name in _CLASSES:
        if re.search(pattern, reason):
            if name == "sub-task timeout":
                sub = reason.split(":", 1)[0]
                return f"timeout: {re.sub(r' [0-9]+$', '', sub)}"
            return name
    return "other"


def run_layout(job: tuple[str, str, str, int, str]) -> dict[str, Any]:
    """Run one layout file (a worker's job): ``(mission, sim, toml_text, index, keep_dir)``.
    Never raises: an exception is a failure with its reason."""
    mission, sim, text, index, keep_dir = job
    os.environ.setdefault("MUJOCO_GL", "egl")
    from taskprio.missions import load_scenario, run_mission

    t0 = time.monotonic()
    tmp = Path(tempfile.mkdtemp(prefix="taskprio-sweep-"))
    try:
        path = tmp / "layout.toml"
        path.write_text(text)
        try:
            scenario = load_scenario(path, mission=mission)
            result = run_mission(scenario, sim=sim, out_dir=tmp / "run", quiet=True,
                                 make_plots=False)
            s = result.summary
        except Exception as exc:  # a crash is a named failure, not a dead sweep
            s = {"success": False, "failure_reason": f"exception {type(exc).__name__}: {exc}",
                 "sim_time_s": math.nan, "max_joint_limit_violation_rad": math.nan}
        if not s["success"] and keep_dir:
            with contextlib.suppress(OSError):
                shutil.copytree(tmp / "run", Path(keep_dir) / f"{mission.replace('*', 'star')}"
                                f"-{index}", dirs_exist_ok=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    objects = s.get("objects", {})
    pushed = max((o.get("pushed_m", 0.0) for o in objects.values()), default=0.0)
    placed = next((o["placed_error_m"] for o in objects.values() if "placed_error_m" in o),
                  None)
    from .registry import get_mission

    extra = {k: s[k] for k in get_mission(mission).sweep_figures if k in s}
    if isinstance(extra.get("placed_error_m"), dict):  # mission I: per object
        extra["placed_error_m"] = max(extra["placed_error_m"].values(), default=None)
    return {
        "index": index,
        "mission": mission,
        "simulator": sim,
        "success": bool(s["success"]),
        "failure_class": failure_class("" if s["success"] else s["failure_reason"]),
        "failure_reason": "" if s["success"] else s["failure_reason"],
        "sim_time_s": s.get("sim_time_s"),
        "wall_time_s": round(time.monotonic() - t0, 3),
        "max_joint_limit_violation_rad": s.get("max_joint_limit_violation_rad"),
        "placed_error_m": placed,
        "max_pushed_m": round(float(pushed), 4),
        **extra,
    }




# ----------------------------------------------------------------------------- the sweep
@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` produced: every run's record and the folder."""

    records: list[dict[str, Any]]
    out_dir: Path

    @property
    def success_rate(self) -> float:
        return sum(r["success"] for r in self.records) / max(1, len(self.records))


def _progress(done: int, total: int, failed: int, t0: float, stream: TextIO | None) -> None:
    if stream is None:
        return
    width = 30
    filled = int(width * done / max(1, total))
    elapsed = time.monotonic() - t0
    eta = elapsed / done * (total - done) if done else math.nan
    eta_s = f"{eta:5.0f} s" if math.isfinite(eta) else "    ? s"
    end = "\n" if done == total else ""
    stream.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {done}/{total} "
                 f"failed {failed}  elapsed {elapsed:5.0f} s  eta {eta_s}{end}")
    stream.flush()


def _layout_features(mission: str, data: dict[str, Any]) -> dict[str, float]:
    """Targets relative to the start pose (x forward, y right), for the failure plot."""
    x0, y0, th = data["robot"]["start_pose"]
    c, s = math.cos(th), math.sin(th)

    def rel(p: list[float]) -> tuple[float, float]:
        dx, dy = p[0] - x0, p[1] - y0
        return round(c * dx + s * dy, 4), round(-s * dx + c * dy, 4)

    t = data["targets"]
    if "locations" in t:
        worst = t["locations"][-1]
        fx, fy = rel(worst)
        return {"target_fwd_m": fx, "target_right_m": fy}
    ox, oy = rel(data["boxes"][0]["position"])
    if "layout" in data:  # mission I: the first wanted box; the plan and size of the area
        return {"target_fwd_m": ox, "target_right_m": oy, **data.get("layout", {})}
    out = {"target_fwd_m": ox, "target_right_m": oy,
           "distractors": float(len(data["boxes"]) - 1)}
    if "place" in t:
        out["place_fwd_m"], out["place_right_m"] = rel(t["place"])
    return out


def run_sweep(mission: str, n: int, seed: int = 0, sim: str = "kinematic",
              workers: int | None = None, out_dir: str | Path = "runs/sweep",
              ray_address: str | None = None, progress: TextIO | None = sys.stderr,
              keep_failed_runs: bool = True,
              map_fn: Callable[..., Any] | None = None) -> SweepResult:
    """Generate ``n`` layouts of ``mission`` from ``seed``, run them and write the results
    (see the module docstring).

    Args:
        workers: processes of the local pool (default: the CPU count); 1 runs in-process.
        ray_address: run on a Ray cluster instead (``"local"`` starts a local runtime with
            ``workers`` CPUs; otherwise an address for ``ray.init``). Needs ``pip install
            ray``.
        keep_failed_runs: copy the run folders (log, summary) of failed runs into
            ``runs/`` of the sweep folder.
    """
    from .registry import get_mission

    record = get_mission(mission)  # a name or an alias; unknown: the known ones listed
    mission = record.name
    if record.sweep_layout is None:
        raise ValueError(f"mission {mission} has no random layout generator; missions that "
                         "sweep: " + ", ".join(m.name for m in _sweepable()))
    if n < 1:
        raise ValueError(f"--n must be >= 1, got {n}")
    if sim not in ("kinematic", "mujoco"):
        raise ValueError(f"sim must be 'kinematic' or 'mujoco', got {sim!r}")
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ValueError(f"--workers must be >= 1, got {workers}")
    layouts = [generate_layout(mission, seed, i) for i in range(n)]
    if record.needs_camera and sim != "mujoco" and not all(
            d.get("world", {}).get("kinematic_camera", False) for d in layouts):
        raise ValueError(f"mission {mission} needs a camera: sweep it with --sim mujoco")
    out = Path(out_dir)
    (out / "failed").mkdir(parents=True, exist_ok=True)
    keep = str(out / "runs") if keep_failed_runs else ""
    texts = [layout_toml(d) for d in layouts]
    jobs = [(mission, sim, texts[i], i, keep) for i in range(n)]
    records: list[dict[str, Any]] = []
    t0 = time.monotonic()
    failed = 0

    def collect(rec: dict[str, Any]) -> None:
        nonlocal failed
        rec.update(_layout_features(mission, layouts[rec["index"]]))
        records.append(rec)
        if not rec["success"]:
            failed += 1
            name = f"{mission.replace('*', 'star')}-{rec['index']}.toml"
            (out / "failed" / name).write_text(
                f"# failed in the {sim} simulator: {rec['failure_reason']}\n"
                f"# reproduce: taskprio mission '{mission}' --scenario failed/{name} "
                f"--sim {sim}\n" + texts[rec["index"]])
        _progress(len(records), n, failed, t0, progress)

    _progress(0, n, 0, t0, progress)
    if map_fn is not None:
        for rec in map_fn(run_layout, jobs):
            collect(rec)
    elif ray_address is not None:
        for rec in _ray_map(jobs, ray_address, workers):
            collect(rec)
    elif workers == 1:
        for job in jobs:
            collect(run_layout(job))
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = [pool.submit(run_layout, job) for job in jobs]
            for fut in as_completed(futures):
                collect(fut.result())
    records.sort(key=lambda r: r["index"])
    _write_results(out, mission, sim, seed, n, records, time.monotonic() - t0)
    return SweepResult(records, out)


def _ray_map(jobs: list[tuple], address: str, workers: int):  # type: ignore[no-untyped-def]
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError("--ray needs Ray: pip install 'ray>=2.50' (or the project's "
                           "[ray] extra)") from exc
    started = False
    if not ray.is_initialized():
        if address == "local":
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
        else:
            ray.init(address=address, log_to_driver=False)
        started = True
    try:
        remote = ray.remote(run_layout)
        pending = [remote.remote(job) for job in jobs]
        while pending:
            ready, pending = ray.wait(pending, num_returns=1)
            for ref in ready:
                yield ray.get(ref)
    finally:
        if started:
            ray.shutdown()


def summary_table(records: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows ``{mission, simulator, runs, successes, success_rate, failures: {class: n}}``."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        groups[(r["mission"], r["simulator"])].append(r)
    rows = []
    for (mission, sim), rs in sorted(groups.items()):
        ok = sum(r["success"] for r in rs)
        rows.append({"mission": mission, "simulator": sim, "runs": len(rs), "successes": ok,
                     "success_rate": round(ok / len(rs), 4),
                     "failures": dict(Counter(r["failure_class"] for r in rs
                                              if not r["success"]))})
    return rows


def format_table(rows: list[dict[str, Any]]) -> str:
    """The success-rate table as text (one line per mission and failure class)."""
    lines = [f"{'mission':8s} {'sim':10s} {'runs':>5s} {'success':>8s}  failures by class"]
    for row in rows:
        fails = ", ".join(f"{k}: {v}" for k, v in sorted(row["failures"].items())) or "-"
        lines.append(f"{row['mission']:8s} {row['simulator']:10s} {row['runs']:5d} "
                     f"{100 * row['success_rate']:7.1f}%  {fails}")
    return "\n".join(lines)


def _write_results(out: Path, mission: str, sim: str, seed: int, n: int,
                   records: list[dict[str, Any]], wall: float) -> None:
    fields: list[str] = []
    for r in records:
        fields += [k for k in r if k not in fields]
    with (out / "sweep.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=fields)
        w.writeheader()
        w.writerows(records)
    rows = summary_table(records)
    violations = [r["max_joint_limit_violation_rad"] for r in records
                  if r["max_joint_limit_violation_rad"] is not None
                  and math.isfinite(r["max_joint_limit_violation_rad"])]
    (out / "sweep.json").write_text(json.dumps({
        "mission": mission, "simulator": sim, "seed": seed, "n": n,
        "wall_time_s": round(wall, 1),
        "success_rate": round(sum(r["success"] for r in records) / max(1, n), 4),
        "max_joint_limit_violation_rad": max(violations, default=0.0),
        "table": rows,
        "runs": records,
    }, indent=1, default=float) + "\n")
    (out / "table.txt").write_text(format_table(rows) + "\n")
    try:
        _plot_failures(out / "failures.png", mission, sim, records)
    except Exception as exc:  # the plot is a convenience; the data are written
        print(f"failure plot not drawn: {exc}", file=sys.stderr)


def _plot_failures(path: Path, mission: str, sim: str, records: list[dict[str, Any]]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.4, 6.0))
    ok = [r for r in records if r["success"]]
    bad = [r for r in records if not r["success"]]
    what = "object" if any("distractors" in r for r in records) else "last location"
    # Plotted with x to the right = the robot's right, up = forward.
    ax.scatter([r["target_right_m"] for r in ok], [r["target_fwd_m"] for r in ok], s=10,
               c="tab:green", alpha=0.5, label=f"{what}, success")
    if ok and "place_fwd_m" in ok[0]:
        ax.scatter([r["place_right_m"] for r in ok], [r["place_fwd_m"] for r in ok], s=10,
                   marker="s", c="tab:blue", alpha=0.3, label="place, success")
    classes = sorted({r["failure_class"] for r in bad})
    for k, cls in enumerate(classes):
        rs = [r for r in bad if r["failure_class"] == cls]
        ax.scatter([r["target_right_m"] for r in rs], [r["target_fwd_m"] for r in rs], s=40,
                   marker="x", color=plt.cm.tab10((k + 3) % 10), label=f"{what}: {cls}")
        if "place_fwd_m" in rs[0]:
            ax.scatter([r["place_right_m"] for r in rs], [r["place_fwd_m"] for r in rs],
                       s=40, marker="+", color=plt.cm.tab10((k + 3) % 10))
    ax.plot([0], [0], "k^", ms=10, label="start (facing up)")
    ax.set_aspect("equal")
    ax.set_xlabel("right of the start pose, m")
    ax.set_ylabel("ahead of the start pose, m")
    rate = 100 * len(ok) / max(1, len(records))
    ax.set_title(f"sweep {mission} ({sim}): {len(ok)}/{len(records)} succeeded ({rate:.1f} %)")
    ax.legend(fontsize=7, loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
