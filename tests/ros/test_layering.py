"""rospy (and every ROS package) is imported only inside taskprio.ros, and only on use."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

SRC = Path(__file__).resolve().parents[2] / "src" / "taskprio"
ROS_IMPORT = re.compile(r"^\s*(from|import)\s+(rospy|rosgraph|rosservice|rostopic|"
                        r"[a-z0-9_]+_msgs|std_srvs)\b", re.M)


def test_only_the_ros_package_imports_ros() -> None:
    offenders = [str(p.relative_to(SRC)) for p in SRC.rglob("*.py")
                 if "ros" not in p.relative_to(SRC).parts[:1] and ROS_IMPORT.search(p.read_text())]
    assert offenders == []


def test_importing_the_cli_and_settings_does_not_load_rospy() -> None:
    code = ("import sys, taskprio.cli, taskprio.ros, taskprio.ros.cli, taskprio.missions; "
            "taskprio.cli._parser(); "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rospy', 'rosgraph', 'std_msgs', 'sensor_msgs')))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout.strip()
    assert out == "[]"


def test_the_venvs_numpy_wins_over_debians() -> None:
    """The venv sees Debian's packages (rospy) but imports its own numpy first."""
    import numpy

    assert not numpy.__file__.startswith("/usr/lib/python3/"), numpy.__file__
    assert tuple(int(v) for v in numpy.__version__.split(".")[:2]) >= (2, 4)
