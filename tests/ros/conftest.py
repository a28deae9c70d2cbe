"""Fixtures of the ROS tests (see :mod:`tests.ros.rosproc`)."""

from tests.ros.rosproc import master, procs, roscore  # noqa: F401
