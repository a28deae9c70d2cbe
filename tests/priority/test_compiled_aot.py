"""The single step compiled ahead of time (``compiled.aot``) is the JIT kernel's twin: the
same bits on random hierarchies and configurations, the same refusal of a ``q`` that is not a
1-D float64 array (the extension itself would misread it), and a process that uses it starts
without importing numba."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from taskprio import TaskPriority
from taskprio.benchmark import task_h_hierarchy
from taskprio.priority import compiled
from taskprio.priority.compiled import aot
from taskprio.robots import turtlebot_swiftpro
from taskprio.tasks import JointLimitTask, ObstacleTask, PositionTask

pytestmark = pytest.mark.skipif(not compiled.available(), reason="numba is not installed")


@pytest.fixture(scope="module")
def aot_step():
    step = aot.load(compiled.cache_dir())
    if step is None:
        pytest.skip("the ahead-of-time step is not built (python -m taskprio.priority.compiled)")
    return step


def _controller(rng: np.random.Generator) -> TaskPriority:
    tasks = [
        ObstacleTask(list(rng.uniform([0.5, -0.5, -0.1], [1.5, 0.5, 0.0])),
                     activation_radius=0.35, release_radius=0.45, point="base"),
        *(JointLimitTask(j) for j in ("q1", "q2", "q3", "q4")),
        PositionTask(list(rng.uniform([0.5, -0.5, -0.3], [1.5, 0.5, 0.0]))),
    ]
    return TaskPriority(turtlebot_swiftpro(), tasks, damping=0.05)


def test_aot_and_jit_steps_give_the_same_bits(aot_step):
    jit = compiled.load_kernels().step_one
    rng = np.random.default_rng(7)
    for _ in range(20):
        c = _controller(rng)
        c.step(np.zeros(7))  # packs the hierarchy
        buf_jit, buf_aot = c._compiled._buf.copy(), c._compiled._buf.copy()
        for _ in range(100):
            q = np.concatenate([rng.uniform(-1, 2, 3), rng.uniform(-1.5, 1.5, 4)])
            z_jit, z_aot = np.empty(6), np.empty(6)
            assert jit(q, z_jit, buf_jit) == aot_step(q, z_aot, buf_aot)
            assert z_jit.tobytes() == z_aot.tobytes()
            assert buf_jit.tobytes() == buf_aot.tobytes()  # errors, activations, scale


@pytest.mark.parametrize("q", [
    np.zeros(7, dtype=np.int64), np.zeros(7, dtype=np.float32), np.zeros((7, 1)),
    np.zeros(7).astype(">f8"), [0.0] * 7,
], ids=["int64", "float32", "2-D", "big-endian", "list"])
def test_aot_step_refuses_what_the_dispatcher_refuses(aot_step, q):
    jit = compiled.load_kernels().step_one
    c = _controller(np.random.default_rng(1))
    c.step(np.zeros(7))
    for kernel in (jit, aot_step):
        with pytest.raises(TypeError):
            kernel(q, np.empty(6), c._compiled._buf.copy())


def test_a_controller_on_the_aot_step_converts_other_inputs(aot_step):
    tasks, q = task_h_hierarchy()
    c = TaskPriority(turtlebot_swiftpro(), tasks, damping=0.05)
    assert c._compiled._kernel is aot_step or getattr(c._compiled._kernel, "aot", False)
    expected = c.step(q).copy()
    tasks2, _ = task_h_hierarchy()
    c2 = TaskPriority(turtlebot_swiftpro(), tasks2, damping=0.05)
    assert np.array_equal(c2.step(q.tolist()), expected)
    with pytest.raises(ValueError, match="configuration q"):
        c2.step(np.full(7, np.nan))


def test_no_module_for_other_sources_is_loaded(tmp_path: Path):
    assert aot.load(tmp_path) is None
    suffix = aot.module_path(tmp_path).name[len(aot.module_name()):]
    stale = tmp_path / f"taskprio_step_0000000000000000{suffix}"
    stale.write_bytes(b"not a module")
    assert aot.load(tmp_path) is None  # the name carries the hash of the current sources
    aot.module_path(tmp_path).write_bytes(b"not a module either")
    assert aot.load(tmp_path) is None  # cannot be loaded: the JIT kernel serves


def test_a_process_on_the_aot_step_does_not_import_numba(aot_step):
    code = textwrap.dedent("""
        import sys
        import numpy as np
        from taskprio import TaskPriority
        from taskprio.robots import turtlebot_swiftpro
        from taskprio.tasks import PositionTask
        c = TaskPriority(turtlebot_swiftpro(), [PositionTask([1, 0, -0.2])])
        c.step(np.zeros(7))
        assert c.active_backend == "compiled"
        print("numba" in sys.modules)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=True)
    assert out.stdout.strip() == "False"


def test_the_module_name_follows_the_kernel_sources(monkeypatch, tmp_path: Path):
    import shutil

    for name in aot._SOURCES:
        shutil.copy(aot._HERE / name, tmp_path / name)
    aot.module_name.cache_clear()
    monkeypatch.setattr(aot, "_HERE", tmp_path)
    try:
        same = aot.module_name()
        aot.module_name.cache_clear()
        (tmp_path / "kernels.py").write_text((tmp_path / "kernels.py").read_text() + "\n# edit\n")
        edited = aot.module_name()
    finally:
        aot.module_name.cache_clear()
    monkeypatch.undo()
    assert same == aot.module_name() and edited != same


@pytest.mark.slow
def test_build_makes_a_module_that_loads_and_matches_the_jit_kernel(tmp_path: Path):
    """What ``python -m taskprio.priority.compiled`` does (about 15-30 s: a C compile)."""
    path = aot.build(tmp_path)
    assert path == aot.module_path(tmp_path) and path.is_file()
    step = aot.load(tmp_path)
    assert step is not None
    jit = compiled.load_kernels().step_one
    c = _controller(np.random.default_rng(5))
    c.step(np.zeros(7))
    q = np.array([0.3, -0.2, 0.4, 0.5, -0.3, -0.2, 0.1])
    z1, z2 = np.empty(6), np.empty(6)
    b1, b2 = c._compiled._buf.copy(), c._compiled._buf.copy()
    assert jit(q, z1, b1) == step(q, z2, b2)
    assert z1.tobytes() == z2.tobytes() and b1.tobytes() == b2.tobytes()
