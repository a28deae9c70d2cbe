"""Cost of the run log: wall-clock time of one logged state step inside a real mission.

Runs mission G in the kinematic simulator with the state logged at the full control rate
(every tick) and times every call of the recorder's ``log_state`` (which gathers the state
and writes about 25 messages: joint states, odometry, tf, commands, poses, task errors and
activations). Reports:

* ``log_step_us``: median wall-clock microseconds of one logged state step,
* ``log_step_mean_us``: the mean (includes the chunk writes, about once a second),
* ``messages_per_step``: messages written per logged step,
* ``log_share``: the share of the mission's wall-clock time spent logging the state,
* ``mission_rtf``: simulated / wall-clock time of the mission loop (plots excluded).

Usage::

    python benchmarks/log_step.py [--json FILE]
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

from taskprio.missions import load_scenario, run_mission
from taskprio.missions import runner as runner_module


def run() -> dict[str, float]:
    """Run mission G once with per-tick logging; returns the figures described above."""
    scenario = load_scenario(mission="G")
    scenario = dataclasses.replace(scenario,
                                   log_rate_hz=scenario.controller.control_rate_hz)
    samples: list[float] = []
    recorder_cls = runner_module._Recorder
    original = recorder_cls.log_state

    def timed(self: object) -> None:
        t0 = time.perf_counter()
        original(self)  # type: ignore[arg-type]
        samples.append(time.perf_counter() - t0)

    recorder_cls.log_state = timed  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            result = run_mission(scenario, sim="kinematic", out_dir=Path(tmp) / "g",
                                 quiet=True, make_plots=False)
            wall = time.perf_counter() - t0
            from taskprio.logging import read_log

            messages = len(read_log(Path(tmp) / "g").messages)
    finally:
        recorder_cls.log_state = original  # type: ignore[method-assign]
    if not result.success:
        raise RuntimeError(f"mission G failed: {result.summary['failure_reason']}")
    steps = len(samples)
    return {
        "log_step_us": statistics.median(samples) * 1e6,
        "log_step_mean_us": statistics.fmean(samples) * 1e6,
        "messages_per_step": messages / steps,
        "log_share": sum(samples) / wall,
        "mission_rtf": result.summary["sim_time_s"] / wall,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--json", type=Path, help="write the figures to this JSON file")
    args = parser.parse_args(argv)
    r = run()
    print("run log, mission G (kinematic), state logged every control tick")
    print(f"  one logged state step : {r['log_step_us']:8.1f} us median, "
          f"{r['log_step_mean_us']:.1f} us mean, {r['messages_per_step']:.1f} messages")
    print(f"  share of mission wall : {100 * r['log_share']:8.1f} %")
    print(f"  mission real-time factor: {r['mission_rtf']:6.1f} x")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(r, indent=2) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
