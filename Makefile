# taskprio: everything a fresh machine needs, from two commands: `make demo` and `make test`.
#
# PYTHON is the one interpreter variable (Python >= 3.11). It defaults to Debian's
# /usr/bin/python3, the only interpreter ROS 1's rospy exists for (apt); the venv is built
# with --system-site-packages so that rospy imports while the venv's own numpy, mujoco, ...
# (pip-installed into it) come first. Another PYTHON (`make PYTHON=python3.12 setup`) works
# for everything but the ROS tests, which then skip with the reason.
PYTHON ?= $(shell test -x /usr/bin/python3 && echo /usr/bin/python3 || echo python3)
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
export MUJOCO_GL ?= egl

.PHONY: all setup system-deps ros-deps demo test test-quick lint bench clean

all: test

# Mesa's EGL libraries for headless MuJoCo rendering (installed only if missing; OSMesa
# comes along as the fallback renderer).
system-deps:
	@if ! ldconfig -p 2>/dev/null | grep -q 'libEGL.so.1' || ! ldconfig -p 2>/dev/null | grep -q 'libGL.so.1'; then \
		if [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
			echo "installing Mesa EGL/OSMesa for headless rendering"; \
			(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
				libegl1 libgl1 libgles2 libosmesa6 >/dev/null) || echo "warning: apt-get failed"; \
		else \
			echo "warning: libEGL/libOSMesa not found; install Mesa (libegl1 libosmesa6) for camera images"; \
		fi; \
	fi

# ROS 1 (Noetic-compatible rospy 1.15 and roscore) from Debian's packages, for
# /usr/bin/python3 only; installed only if missing and only where we are root with apt-get.
ROS_DEBS := ros-core python3-rospy python3-rosgraph python3-rosgraph-msgs python3-rosnode \
	python3-rosservice python3-sensor-msgs python3-nav-msgs python3-geometry-msgs \
	python3-std-srvs python3-tf2-msgs
ros-deps:
	@if ! command -v roscore >/dev/null || ! /usr/bin/python3 -c 'import rospy, rosnode, rosservice, sensor_msgs.msg, nav_msgs.msg, geometry_msgs.msg, std_srvs.srv, tf2_msgs.msg, rosgraph_msgs.msg' 2>/dev/null; then \
		if [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null; then \
			echo "installing ROS 1 from Debian: $(ROS_DEBS)"; \
			(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq \
				$(ROS_DEBS) >/dev/null) || echo "warning: apt-get failed; the ROS tests will skip"; \
		else \
			echo "warning: ROS 1 (rospy, roscore) not found and not root: the ROS tests will skip"; \
		fi; \
	fi

# A venv made before it saw the system's packages (no rospy) is rebuilt.
$(STAMP): pyproject.toml Makefile
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), f"taskprio needs Python >= 3.11, PYTHON={sys.executable} is {sys.version.split()[0]}"'
	@if [ -f $(VENV)/pyvenv.cfg ] && ! grep -q '^include-system-site-packages = true' $(VENV)/pyvenv.cfg; then \
		echo "rebuilding $(VENV) with --system-site-packages (for rospy)"; rm -rf $(VENV); fi
	$(PYTHON) -m venv --system-site-packages $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet --no-compile -e '.[dev]'
	$(PY) -m taskprio.priority.compiled
	@touch $(STAMP)

setup: system-deps ros-deps $(STAMP)

# The main job, headless: mission I (explore, map, fetch and place every marked object) in
# MuJoCo, with a video; about two minutes on two cores. The run folder is printed.
demo: setup
	$(VENV)/bin/taskprio mission I --sim mujoco --out runs/demo --video

lint: setup
	$(VENV)/bin/ruff check src tests benchmarks

# Where make can install ROS (root with apt-get, Debian's python) the ROS tests must run:
# they fail instead of skipping if rospy or roscore is missing there.
ROS_REQUIRED := $(shell [ "$$(id -u)" = "0" ] && command -v apt-get >/dev/null \
	&& [ "$(PYTHON)" = /usr/bin/python3 ] && echo 1)

# The tests run on every core (pytest-xdist), at most 8 workers: tests/conftest.py starts
# the slow mission runs first and --maxschedchunk 1 hands tests out one at a time, so the
# workers end together. `make test TEST_JOBS=0` runs them all in one process.
TEST_JOBS ?= $(shell n=$$(nproc 2>/dev/null || echo 2); [ "$$n" -gt 8 ] && n=8; echo $$n)
PYTEST := TASKPRIO_REQUIRE_ROS=$(ROS_REQUIRED) $(PY) -m pytest -q -n $(TEST_JOBS) --maxschedchunk 1

# Every test, slow MuJoCo missions included.
test: lint
	$(PYTEST)

# The quick subset (no slow MuJoCo missions).
test-quick: lint
	$(PYTEST) -m "not slow"

bench: setup
	$(PY) -m pip install --quiet -e '.[dev,bench]'
	$(PY) benchmarks/controller_step.py --json runs/bench_controller.json
	$(PY) benchmarks/sim_speed.py --json runs/bench_sim.json
	$(PY) benchmarks/navigation.py --json runs/bench_navigation.json
	$(PY) benchmarks/log_step.py --json runs/bench_log.json
	@if $(PY) -c 'import rospy' 2>/dev/null && command -v roscore >/dev/null; then \
		$(PY) benchmarks/ros_loop.py --json runs/bench_ros.json; \
	else echo "ROS 1 not installed: benchmarks/ros_loop.py skipped"; fi

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache
