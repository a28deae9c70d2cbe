"""Control-loop rate, jitter and command latency of a mission over ROS 1.

Starts a ``roscore`` on a free port, ``taskprio ros sim`` (kinematic, real time) and
``taskprio ros mission`` as separate processes, lets the mission run to its end and prints
the loop timing the mission measured (``summary.json``'s ``ros.timing``, wall clock):

* ``rate_hz``, ``period_ms_median``, ``jitter_ms_p50/p99/max``: |period - 20 ms| of the
  50 Hz loop;
* ``latency_ms_*``: from the arrival of the joint state a tick used to the publication of
  its command (includes the wait for the tick: joint states come at 100 Hz, unsynchronised);
* ``compute_ms_*``: from reading that joint state to publishing the command (the tick's
  own work: tree, controller, logging);
* ``stamp_latency_ms_*``: from the joint state's header stamp (set by the sim node when it
  published) to the command: adds the transport between the processes.

Usage::

    python benchmarks/ros_loop.py [--mission G] [--sim kinematic] [--speed 1] [--json FILE]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _stop(proc: subprocess.Popen, sig: int = signal.SIGTERM) -> None:
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(10)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="G")
    ap.add_argument("--sim", default="kinematic", choices=("kinematic", "mujoco"))
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    tmp = Path(tempfile.mkdtemp(prefix="taskprio_ros_bench_"))
    port = _free_port()
    env = {**os.environ, "ROS_MASTER_URI": f"http://127.0.0.1:{port}", "ROS_IP": "127.0.0.1",
           "ROS_HOME": str(tmp), "ROS_LOG_DIR": str(tmp / "log")}
    taskprio = [sys.executable, "-m", "taskprio.cli", "ros"]
    procs: list[subprocess.Popen] = []

    def start(cmd: list[str], name: str) -> subprocess.Popen:
        with open(tmp / f"{name}.log", "w") as log:
            proc = subprocess.Popen(cmd, env=env, stdout=log, stderr=subprocess.STDOUT,
                                    start_new_session=True)
        procs.append(proc)
        return proc

    try:
        start(["roscore", "-p", str(port)], "roscore")
        time.sleep(2.0)
        start([*taskprio, "sim", "--world", args.mission, "--sim", args.sim,
               "--speed", str(args.speed)], "sim")
        time.sleep(2.0)
        mission = start([*taskprio, "mission", args.mission, "--out", str(tmp / "run"),
                         "--quiet", "--no-plots"], "mission")
        rc = mission.wait(900)
        if rc != 0:
            print((tmp / "mission.log").read_text(), file=sys.stderr)
            return rc
        summary = json.loads((tmp / "run" / "summary.json").read_text())
    finally:
        for proc in reversed(procs):
            _stop(proc, signal.SIGINT)
    figures = {"mission": args.mission, "simulator": args.sim, "speed": args.speed,
               "success": summary["success"], **summary["ros"]["timing"]}
    print(json.dumps(figures, indent=2))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(figures, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
