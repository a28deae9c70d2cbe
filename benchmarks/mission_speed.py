"""Real-time factor of a mission as the CLI runs it: each run a fresh process.

Each run starts a new Python process that imports the package and runs the mission once
(``taskprio mission G --sim kinematic`` by default, plots off), as ``taskprio mission`` does;
inside it, the mission's own window is timed: from :func:`~taskprio.missions.run_mission`'s
start (simulator, tree, loading the controller's compiled step, the loop, closing the log)
to its end, on the wall clock (the summary's ``wall_time_s``, what the CLI prints) and in
process CPU time. A second run in the same process is timed too (a warm process: nothing
left to load). The machine's load average is printed with the figures: on a shared machine
the wall clock moves with it, the CPU time much less.

Usage::

    python benchmarks/mission_speed.py [--mission G] [--sim kinematic] [--runs 3] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import textwrap

_CHILD = textwrap.dedent("""
    import json, sys, time
    from taskprio.missions import load_scenario, run_mission
    import_cpu = time.process_time()  # the interpreter's start and the package's imports
    scenario = load_scenario(mission=sys.argv[1])
    out = []
    for k in range(2):
        c0 = time.process_time()
        result = run_mission(scenario, sim=sys.argv[2], out_dir=f"{sys.argv[3]}/run{k}",
                             quiet=True, make_plots=False)
        s = result.summary
        out.append({"success": s["success"], "sim_s": s["sim_time_s"],
                    "wall_s": s["wall_time_s"], "cpu_s": time.process_time() - c0,
                    "import_cpu_s": import_cpu,
                    "heavy": [m for m in ("gtsam", "ompl", "small_gicp", "scipy.ndimage")
                              if m in sys.modules]})
    print(json.dumps(out))
""")


def run(mission: str = "G", sim: str = "kinematic", runs: int = 3) -> dict[str, object]:
    """``runs`` fresh processes; the medians of the first (cold) and second (warm) runs."""
    cold, warm, loads = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(runs):
            loads.append(os.getloadavg()[0])
            out = subprocess.run([sys.executable, "-c", _CHILD, mission, sim, tmp],
                                 capture_output=True, text=True, check=True)
            first, second = json.loads(out.stdout.strip().splitlines()[-1])
            if not (first["success"] and second["success"]):
                raise RuntimeError(f"mission {mission} failed: {first} {second}")
            cold.append(first)
            warm.append(second)
    sim_s = cold[0]["sim_s"]

    def med(rows: list[dict], key: str) -> float:
        return statistics.median(r[key] for r in rows)

    return {
        "mission": mission, "sim": sim, "runs": runs, "sim_time_s": sim_s,
        "load_average": [round(v, 1) for v in loads],
        "cold_wall_s": med(cold, "wall_s"), "cold_cpu_s": round(med(cold, "cpu_s"), 3),
        "warm_wall_s": med(warm, "wall_s"), "warm_cpu_s": round(med(warm, "cpu_s"), 3),
        "cold_wall_rtf": round(sim_s / med(cold, "wall_s"), 1),
        "cold_cpu_rtf": round(sim_s / med(cold, "cpu_s"), 1),
        "warm_wall_rtf": round(sim_s / med(warm, "wall_s"), 1),
        "warm_cpu_rtf": round(sim_s / med(warm, "cpu_s"), 1),
        "cold_wall_all_s": [r["wall_s"] for r in cold],
        "cold_cpu_all_s": [round(r["cpu_s"], 3) for r in cold],
        "import_cpu_s": round(med(cold, "import_cpu_s"), 3),
        "heavy_modules_loaded": sorted({m for r in cold + warm for m in r["heavy"]}),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mission", default="G")
    parser.add_argument("--sim", default="kinematic", choices=("kinematic", "mujoco"))
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args(argv)
    r = run(args.mission, args.sim, args.runs)
    print(f"mission {r['mission']} ({r['sim']}), {r['sim_time_s']} s simulated, "
          f"{r['runs']} fresh processes, load average {r['load_average']}")
    print(f"  first run in a process: wall {r['cold_wall_s']:.3f} s ({r['cold_wall_rtf']}x), "
          f"CPU {r['cold_cpu_s']:.3f} s ({r['cold_cpu_rtf']}x); all: wall "
          f"{r['cold_wall_all_s']}, CPU {r['cold_cpu_all_s']}")
    print(f"  second run, same process: wall {r['warm_wall_s']:.3f} s ({r['warm_wall_rtf']}x), "
          f"CPU {r['warm_cpu_s']:.3f} s ({r['warm_cpu_rtf']}x)")
    print(f"  before the window: {r['import_cpu_s']:.3f} s of CPU (interpreter start, imports);"
          f" mapping libraries loaded: {r['heavy_modules_loaded'] or 'none'}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(r, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main())
