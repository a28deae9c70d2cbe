# taskprio: everything a fresh machine needs, from two commands: `make demo` and `make test`.
#
# PYTHON is the one interpreter variable (Python >= 3.11). The later ROS 1 adapter will need
# Debian's /usr/bin/python3 (rospy): `make PYTHON=/usr/bin/python3 ...`.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-stamp
export MUJOCO_GL ?= egl

.PHONY: all setup system-deps demo test test-quick lint bench clean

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

$(STAMP): pyproject.toml
	@$(PYTHON) -c 'import sys; assert sys.version_info >= (3, 11), f"taskprio needs Python >= 3.11, PYTHON={sys.executable} is {sys.version.split()[0]}"'
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	$(PY) -m taskprio.priority.compiled
	@touch $(STAMP)

setup: system-deps $(STAMP)

# The main job, headless: mission H in MuJoCo, with a video; the run folder is printed.
demo: setup
	$(VENV)/bin/taskprio mission H --sim mujoco --out runs/demo --video

lint: setup
	$(VENV)/bin/ruff check src tests benchmarks

# Every test, slow MuJoCo missions included.
test: lint
	$(PY) -m pytest -q

# The quick subset (no slow MuJoCo missions).
test-quick: lint
	$(PY) -m pytest -q -m "not slow"

bench: setup
	$(PY) -m pip install --quiet -e '.[dev,bench]'
	$(PY) benchmarks/controller_step.py --json runs/bench_controller.json
	$(PY) benchmarks/sim_speed.py --json runs/bench_sim.json
	$(PY) benchmarks/log_step.py --json runs/bench_log.json

clean:
	rm -rf $(VENV) runs .pytest_cache .ruff_cache
