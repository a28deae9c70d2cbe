"""Mission I (the integration task) against the issue's targets, over a few seeds.

Runs ``taskprio mission I`` on the shipped default layout (and, with ``--layouts
default,rooms``, on the rooms layout too) in the chosen simulator, once per seed (the
seed drives the lidar, wheel and encoder noise), and prints for every run and for the
worst run of each layout the targets against the measured figures of ``summary.json``:

============================== ===================================================
row                            target
============================== ===================================================
``placed error, marker N``     every wanted object placed within 3 cm of its place
``explored_fraction``          >= 0.95
``map_f1``                     >= 0.9 (occupied cells against ground truth)
``slam_ate_m``                 <= 0.05 m
``dead_reckoning / slam ATE``  >= 3 (SLAM at most a third of dead reckoning's error)
``min_wall_clearance_m``       > 0 (the base never touches a wall)
``x real time``                >= 5 in MuJoCo (simulated / wall-clock seconds);
                               printed, not judged, in the kinematic simulator
``success``                    the mission's own verdict (ground truth judges)
============================== ===================================================

Usage::

    python benchmarks/mission_i.py [--sim kinematic|mujoco] [--seeds 0 1 2]
        [--layouts default,rooms] [--json FILE] [--out DIR]

Kinematic runs take about a minute each on a shared 2-core machine; MuJoCo ones a few.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from importlib import resources
from pathlib import Path
from typing import Any

LAYOUTS = {"default": "task_i.toml", "rooms": "task_i_rooms.toml"}
PLACE_TOLERANCE_M = 0.03
REAL_TIME_TARGET = 5.0


def _rows(s: dict[str, Any], sim: str, ids: list[int]) -> list[dict[str, Any]]:
    """``{row, target, measured, pass}`` of one run's summary (``pass`` None: not judged);
    ``ids``: the wanted marker ids."""
    rows: list[dict[str, Any]] = []

    def row(name: str, target: str, measured: Any, ok: bool | None) -> None:
        rows.append({"row": name, "target": target, "measured": measured, "pass": ok})

    errors = s.get("placed_error_m") or {}
    total = int(s.get("objects_total") or len(ids))
    for k in ids:
        e = errors.get(str(k))
        row(f"placed error, marker {k} (m)", f"<= {PLACE_TOLERANCE_M:g}",
            "not placed" if e is None else e, e is not None and e <= PLACE_TOLERANCE_M)
    placed = int(s.get("objects_placed") or 0)
    row("objects placed", f"{total} of {total}", f"{placed} of {total}",
        total > 0 and placed == total)

    def num(key: str) -> float:
        v = s.get(key)
        return float(v) if isinstance(v, int | float) else math.nan

    ex, f1, slam, dr = (num("explored_fraction"), num("map_f1"), num("slam_ate_m"),
                        num("dead_reckoning_ate_m"))
    clear = num("min_wall_clearance_m")
    row("explored_fraction", ">= 0.95", ex, ex >= 0.95)
    row("map_f1", ">= 0.9", f1, f1 >= 0.9)
    row("slam_ate_m", "<= 0.05", slam, slam <= 0.05)
    ratio = dr / slam if slam > 0 else (math.inf if dr > 0 else math.nan)
    row("dead_reckoning / slam ATE", ">= 3", round(ratio, 2), ratio >= 3.0)
    row("min_wall_clearance_m", "> 0", clear, clear > 0.0)
    wall, simt = num("wall_time_s"), num("sim_time_s")
    rt = round(simt / wall, 2) if wall > 0 else math.nan
    if sim == "mujoco":
        row("x real time", f">= {REAL_TIME_TARGET:g}", rt, rt >= REAL_TIME_TARGET)
    else:
        row("x real time", f">= {REAL_TIME_TARGET:g} (MuJoCo only)", rt, None)
    row("success", "true", bool(s.get("success")), bool(s.get("success")))
    return rows


def _worst(runs: list[list[dict[str, Any]]]) -> list[dict[str, Any]]:
    """Per row, the worst measured value over the runs (a failed run's value if any)."""
    out = []
    for i, first in enumerate(runs[0]):
        same = [r[i] for r in runs if i < len(r) and r[i]["row"] == first["row"]]
        bad = [r for r in same if r["pass"] is False]
        pick = bad[0] if bad else same[0]
        measured = [r["measured"] for r in same]
        out.append({"row": first["row"], "target": first["target"],
                    "measured": pick["measured"] if bad else measured[0],
                    "all": measured,
                    "pass": None if first["pass"] is None else not bad})
    return out


def _fmt(v: Any) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def _print_table(title: str, rows: list[dict[str, Any]], out: Any) -> None:
    print(f"\n{title}", file=out)
    print(f"  {'row':32s} {'target':26s} {'measured':>26s}  result", file=out)
    for r in rows:
        verdict = {True: "pass", False: "FAIL", None: "-"}[r["pass"]]
        shown = _fmt(r["measured"])
        if "all" in r and len(r["all"]) > 1:
            shown = " / ".join(_fmt(v) for v in r["all"])
        print(f"  {r['row']:32s} {r['target']:26s} {shown:>26s}  {verdict}", file=out)


def main(argv: list[str] | None = None) -> dict[str, Any]:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--sim", choices=("kinematic", "mujoco"), default="kinematic")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--layouts", default="default",
                        help="comma-separated: default, rooms (default: default)")
    parser.add_argument("--json", metavar="FILE", help="also write the figures to FILE")
    parser.add_argument("--out", type=Path, help="keep the run folders here")
    args = parser.parse_args(argv)
    layouts = [name.strip() for name in args.layouts.split(",") if name.strip()]
    unknown = [name for name in layouts if name not in LAYOUTS]
    if unknown or not layouts:
        parser.error(f"--layouts: unknown layout(s) {unknown}; choose from {sorted(LAYOUTS)}")
    if any(s < 0 for s in args.seeds):
        parser.error(f"--seeds must be >= 0, got {args.seeds}")
    os.environ.setdefault("MUJOCO_GL", "egl")
    from taskprio.missions import load_scenario, run_mission

    root = args.out or Path(tempfile.mkdtemp(prefix="taskprio-bench-i-"))
    results: dict[str, Any] = {"sim": args.sim, "seeds": args.seeds, "layouts": {}}
    all_pass = True
    for layout in layouts:
        path = resources.files("taskprio.missions") / "scenarios" / LAYOUTS[layout]
        scenario = load_scenario(Path(str(path)))
        runs, tables = [], []
        for seed in args.seeds:
            t0 = time.monotonic()
            print(f"mission I, {layout} layout, {args.sim}, seed {seed} ...", file=sys.stderr,
                  flush=True)
            result = run_mission(scenario, sim=args.sim, seed=seed, quiet=True,
                                 make_plots=False,
                                 out_dir=root / f"{layout}-{args.sim}-seed{seed}")
            s = result.summary
            rows = _rows(s, args.sim, list(scenario.targets["marker_ids"]))
            tables.append(rows)
            runs.append({"seed": seed, "success": s.get("success"),
                         "failure_reason": s.get("failure_reason", ""),
                         "bench_wall_s": round(time.monotonic() - t0, 1),
                         "run_dir": str(result.run_dir), "rows": rows})
            _print_table(f"{layout} layout, {args.sim}, seed {seed}"
                         + ("" if s.get("success") else f" (failed: {s.get('failure_reason')})"),
                         rows, sys.stdout)
        worst = _worst(tables)
        _print_table(f"{layout} layout, {args.sim}: worst of seeds {args.seeds} (all values "
                     "shown)", worst, sys.stdout)
        all_pass &= all(r["pass"] is not False for r in worst)
        results["layouts"][layout] = {"runs": runs, "worst": worst}
    results["all_pass"] = all_pass
    print(f"\nall targets met: {'yes' if all_pass else 'no'} (run folders in {root})")
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(results, fh, indent=2, default=float)
    return results


if __name__ == "__main__":
    main()
