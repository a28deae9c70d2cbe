"""The ROS tests' machinery: a real roscore on a free port, processes started in their own
process groups and always stopped by PID, and helpers to read what they leave.

The tests skip (with the reason) where ROS 1 is not installed, unless
``TASKPRIO_REQUIRE_ROS=1`` (``make test`` sets it where it can install ROS: root with
apt-get), where they fail instead.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

__all__ = ["MISSING", "Processes", "output", "read_jsonl", "wait_for"]

ROOT = Path(__file__).resolve().parents[2]
OBSERVER = Path(__file__).with_name("observer.py")


def _ros_missing() -> str | None:
    try:
        import rosgraph  # noqa: F401
        import rospy  # noqa: F401
    except ImportError as exc:
        return (f"ROS 1 (rospy) is not importable from {sys.executable} ({exc}); `make setup` "
                "installs it as root with apt-get")
    if not any((Path(d) / "roscore").exists() for d in os.environ["PATH"].split(os.pathsep)):
        return "roscore is not on PATH (Debian package ros-core)"
    return None


MISSING = _ros_missing()
if MISSING and os.environ.get("TASKPRIO_REQUIRE_ROS") == "1":
    raise RuntimeError(f"TASKPRIO_REQUIRE_ROS=1 but {MISSING}")


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Processes:
    """Started processes (each in its own process group), stopped by PID at the end."""

    def __init__(self, env: dict[str, str], logdir: Path) -> None:
        self.env, self.logdir = env, logdir
        self.procs: list[tuple[subprocess.Popen, Path]] = []

    def start(self, name: str, *args: str) -> subprocess.Popen:
        log = self.logdir / f"{name}-{len(self.procs)}.log"
        fh = open(log, "w")  # noqa: SIM115 - closed with the process
        proc = subprocess.Popen([*args], cwd=self.logdir, env=self.env, stdout=fh,
                                stderr=subprocess.STDOUT, start_new_session=True)
        fh.close()
        proc.log = log  # type: ignore[attr-defined]
        self.procs.append((proc, log))
        return proc

    def taskprio(self, name: str, *args: str) -> subprocess.Popen:
        return self.start(name, sys.executable, "-m", "taskprio.cli", *args)

    @staticmethod
    def stop(proc: subprocess.Popen, sig: int = signal.SIGTERM, timeout: float = 10.0) -> int:
        """Signal the process group of ``proc``, then SIGKILL it if it does not end."""
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGCONT)  # a frozen process cannot end
                os.killpg(proc.pid, sig)
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(5)
        with contextlib.suppress(ProcessLookupError, PermissionError):
            os.killpg(proc.pid, signal.SIGKILL)  # anything the process left behind
        return proc.returncode

    def stop_all(self) -> None:
        """SIGTERM to every group at once, then wait for each (SIGKILL after 5 s)."""
        for proc, _ in self.procs:
            if proc.poll() is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(proc.pid, signal.SIGCONT)
                    os.killpg(proc.pid, signal.SIGTERM)
        for proc, _ in reversed(self.procs):
            self.stop(proc, timeout=5.0)


def output(proc: subprocess.Popen) -> str:
    return Path(proc.log).read_text()  # type: ignore[attr-defined]


def read_jsonl(path: Path) -> list[dict]:
    lines = []
    for line in path.read_text().splitlines():
        with contextlib.suppress(json.JSONDecodeError):  # a line cut by a kill
            lines.append(json.loads(line))
    return lines


def wait_for(predicate, timeout: float, what: str, interval: float = 0.05):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(interval)
    raise AssertionError(f"timed out after {timeout:.0f} s waiting for {what}")


@pytest.fixture(scope="module")
def roscore(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, str]]:
    """A roscore on a free port; yields the environment that points at it."""
    if MISSING:
        pytest.skip(MISSING)
    import rosgraph

    home = tmp_path_factory.mktemp("ros_home")
    port = free_port()
    env = {**os.environ, "ROS_MASTER_URI": f"http://127.0.0.1:{port}", "ROS_IP": "127.0.0.1",
           "ROS_HOME": str(home), "ROS_LOG_DIR": str(home / "log"), "MUJOCO_GL": "egl",
           "PYTHONPATH": str(ROOT / "src")}
    env.pop("ROS_HOSTNAME", None)
    log = open(home / "roscore.log", "w")  # noqa: SIM115
    core = subprocess.Popen(["roscore", "-p", str(port)], env=env, stdout=log,
                            stderr=subprocess.STDOUT, start_new_session=True)
    master = rosgraph.Master("/taskprio_tests", master_uri=env["ROS_MASTER_URI"])

    def up() -> bool:
        try:
            master.getPid()
            return True
        except Exception:
            return core.poll() is not None  # died: stop waiting, fail below

    try:
        wait_for(up, 20, "roscore")
        assert core.poll() is None, (home / "roscore.log").read_text()
        yield env
    finally:
        Processes.stop(core, signal.SIGINT, timeout=10)
        log.close()


@pytest.fixture
def procs(roscore: dict[str, str], tmp_path: Path) -> Iterator[Processes]:
    """Start processes against the test roscore; every one is stopped at the end."""
    p = Processes(roscore, tmp_path)
    try:
        yield p
    finally:
        p.stop_all()


@pytest.fixture
def master(roscore: dict[str, str]):
    import rosgraph

    return rosgraph.Master("/taskprio_tests", master_uri=roscore["ROS_MASTER_URI"])
