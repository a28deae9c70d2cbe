"""The compiled backend agrees with the Python reference: zeta, errors, activations, scale and
the tasks' own set-based state, over thousands of configurations and closed-loop runs."""

from __future__ import annotations

import copy
import math
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

from taskprio import TaskPriority
from taskprio.priority import compiled
from taskprio.priority.compiled import layout
from taskprio.tasks import (
    BaseOrientationTask,
    ConfigurationTask,
    JointLimitTask,
    JointPositionTask,
    ObstacleTask,
    OrientationTask,
    PositionTask,
)
from tests.helpers import random_arm, random_q

pytestmark = pytest.mark.skipif(not compiled.available(), reason="numba is not installed")

JOINTS = ("q1", "q2", "q3", "q4")
TOL = 1e-9


def limits(rng=None):
    if rng is None:
        return [JointLimitTask(j) for j in JOINTS]
    return [JointLimitTask(j, activation=rng.uniform(0.02, 0.1), release=rng.uniform(0.12, 0.3),
                           gain=rng.uniform(0.2, 2.0)) for j in JOINTS]


def hierarchy(kind: str, rng: np.random.Generator, model) -> list:
    """Hierarchies of every built-in task, with random parameters."""
    if kind == "H":  # report's task H: obstacle on the base, joint limits, EE position
        return [ObstacleTask([rng.uniform(-1, 1), rng.uniform(-1, 1), -0.03], 0.35, 0.45,
                             point="base", name="obstacle"),
                *limits(rng), PositionTask(rng.uniform([-1, -1, -0.4], [1, 1, -0.1]),
                                           gain=rng.uniform(0.5, 8), name="ee")]
    if kind == "whole-all":
        return [ObstacleTask(rng.uniform([-1, -1, -0.5], [1, 1, 0]), 0.3, 0.4, point="ee",
                             shape="sphere", gain=0.5, name="ee obstacle"),
                ObstacleTask(rng.uniform([-1, -1, -0.3], [1, 1, 0]), 0.3, 0.4, point="arm_base",
                             name="arm-base obstacle"),
                *limits(rng),
                ConfigurationTask([*rng.uniform([-1, -1, -0.4], [1, 1, -0.1]),
                                   rng.uniform(-3, 3)], gain=rng.uniform(0.5, 5, 4),
                                  feedforward=rng.uniform(-0.1, 0.1, 4), name="ee config"),
                BaseOrientationTask(rng.uniform(-3, 3), gain=rng.uniform(0.5, 3), name="heading"),
                JointPositionTask("q4", rng.uniform(-1, 1), name="q4"),
                OrientationTask(rng.uniform(-3, 3), name="yaw")]
    if kind == "arm":
        return [*limits(rng), PositionTask(rng.uniform([0.1, -0.2, -0.05], [0.3, 0.2, 0.1]),
                                           gain=rng.uniform(0.5, 8), name="ee"),
                JointPositionTask("q2", rng.uniform(-1, 0), name="q2"),
                OrientationTask(rng.uniform(-3, 3), name="yaw")]
    if kind == "arm-config":
        return [*limits(rng), ConfigurationTask([*rng.uniform([0.1, -0.2, -0.05],
                                                              [0.3, 0.2, 0.1]),
                                                 rng.uniform(-3, 3)], gain=2.0, name="ee")]
    raise ValueError(kind)


#: Steps compared, and those among them where some active task's projected Jacobian is
#: ill-conditioned (smallest singular value below ILL_CONDITIONED: rounding residue of a
#: used-up null space, or a task next to a singularity), with their largest difference.
ILL = {"steps": 0, "compared": 0, "max_difference": 0.0}
ILL_CONDITIONED = 1e-3


class WatchedPriority(TaskPriority):
    """The Python reference, noting the smallest singular value of every projected task
    Jacobian it inverts in a step."""

    def step(self, q):
        self.smallest = math.inf
        return super().step(q)

    def _inverses(self, Jt, *args):
        self.smallest = min(self.smallest, float(np.linalg.svd(Jt, compute_uv=False).min()))
        return super()._inverses(Jt, *args)


def pair(model, tasks, **settings):
    """A compiled controller and a Python one on deep copies of the same tasks."""
    fast = TaskPriority(model, tasks, backend="compiled", **settings)
    ref = WatchedPriority(model, copy.deepcopy(tasks), backend="python", **settings)
    return fast, ref


def assert_same_step(fast, ref, q) -> None:
    """Same zeta, errors, activations, scale and task state, to 1e-9, ill-conditioned steps
    included (both implementations form the projector from an orthonormal basis of the
    task's row space, so their rounding differences grow as eps / sigma, not eps / sigma^2).
    """
    z_fast, z_ref = fast.step(q), ref.step(q)
    ILL["compared"] += 1
    atol = TOL
    if ref.smallest < ILL_CONDITIONED:
        ILL["steps"] += 1
        ILL["max_difference"] = max(ILL["max_difference"], float(np.max(np.abs(z_fast - z_ref))))
    np.testing.assert_allclose(z_fast, z_ref, rtol=TOL, atol=atol)
    a, b = fast.last, ref.last
    assert a.names == b.names
    assert a.activations == b.activations
    for e_fast, e_ref in zip(a.errors, b.errors, strict=True):
        assert e_fast.shape == e_ref.shape
        np.testing.assert_allclose(e_fast, e_ref, rtol=TOL, atol=TOL)
    # the scale compared through the unscaled zeta (its noise is the same, times s)
    np.testing.assert_allclose(z_fast * a.scale, z_ref * b.scale, rtol=TOL,
                               atol=atol * max(a.scale, b.scale))
    # The tasks' own state follows the compiled steps.
    assert [t.activation for t in fast.tasks] == [t.activation for t in ref.tasks]


def settings(rng, model, weighted: bool, region: bool) -> dict:
    return {
        "damping": rng.uniform(0.01, 0.2),
        "damping_region": rng.uniform(0.05, 0.3) if region else None,
        "weights": rng.uniform(0.1, 10, model.nv) if weighted else None,
        "max_velocity": model.max_velocity * rng.uniform(0.2, 1.0),
    }


@pytest.mark.parametrize("kind", ["H", "whole-all", "arm", "arm-config"])
@pytest.mark.parametrize("weighted", [False, True])
def test_closed_loop_runs_agree_with_the_reference(kind, weighted, robot, arm, rng):
    """Closed-loop runs drive set-based tasks through activation and release (hysteresis),
    with and without weighting and damping regions, and with velocity scaling active."""
    model = arm if kind.startswith("arm") else robot
    seen_on = seen_off = scaled = 0
    for run in range(12):
        tasks = hierarchy(kind, rng, model)
        fast, ref = pair(model, tasks, **settings(rng, model, weighted, region=run % 3 != 0))
        q = random_q(rng) if model is robot else random_arm(rng)
        if model is robot:
            q[:2] = rng.uniform(-1, 1, 2)
        before = [0.0] * len(tasks)
        for _ in range(120):
            assert_same_step(fast, ref, q)
            acts = fast.last.activations
            seen_on += sum(b == 0 and a != 0 for a, b in zip(acts, before, strict=True))
            seen_off += sum(b != 0 and a == 0 for a, b in zip(acts, before, strict=True))
            scaled += fast.last.scale > 1.0
            before = list(acts)
            q = model.integrate(q, fast.last.zeta, 0.05)
    assert seen_on > 0 and seen_off > 0 and scaled > 0


def test_ill_conditioned_steps_were_compared():
    """(Runs after the comparisons above.) They covered many ill-conditioned steps, all
    compared at 1e-9."""
    if ILL["compared"] < 1000:
        pytest.skip("run with the comparison tests")
    print(f"compared {ILL['compared']} steps at 1e-9, {ILL['steps']} of them ill-conditioned "
          f"(largest difference there {ILL['max_difference']:.2g})")
    assert ILL["steps"] >= 0.05 * ILL["compared"], ILL
    assert ILL["max_difference"] <= TOL


@pytest.mark.parametrize("kind", ["H", "whole-all", "arm", "arm-config"])
def test_random_configurations_agree_with_the_reference(kind, robot, arm, rng):
    """Thousands of independent configurations, joints beyond the limits included."""
    model = arm if kind.startswith("arm") else robot
    for i in range(1000):
        if i % 100 == 0:
            tasks = hierarchy(kind, rng, model)
            fast, ref = pair(model, tasks, **settings(rng, model, i % 200 == 0, i % 300 != 0))
        q = random_q(rng, margin=-0.2) if model is robot else random_arm(rng, margin=-0.2)
        if model is robot:
            q[:2] = rng.uniform(-1.5, 1.5, 2)
        assert_same_step(fast, ref, q)


def test_near_singular_arm_poses_agree_with_the_reference(arm, rng):
    """The EE position task close to its singularity (q2 - q3 = pi/2: the two links
    aligned), where damping and the eigen-decomposition path take over."""
    for eps in (1e-2, 1e-3, 1e-4, 1e-5, 1e-6, 1e-8, 0.0):
        for _ in range(30):
            q2 = rng.uniform(-0.3, 0.05)
            q = np.array([rng.uniform(-1, 1), q2, q2 - math.pi / 2 + eps, rng.uniform(-1, 1)])
            target = arm.ee_position(q) + rng.uniform(-0.05, 0.05, 3)
            for region in (None, 0.1):
                tasks = [PositionTask(target, gain=3.0, name="ee"),
                         ConfigurationTask([*target, 0.3], name="config"),
                         OrientationTask(0.2, name="yaw")]
                fast, ref = pair(arm, tasks, damping_region=region)
                assert_same_step(fast, ref, q)


def test_switching_backends_keeps_the_set_based_state(robot, rng):
    tasks = hierarchy("H", rng, robot)
    c = TaskPriority(robot, tasks)
    ref = TaskPriority(robot, copy.deepcopy(tasks), backend="python")
    assert c.active_backend == "compiled" and ref.active_backend == "python"
    q = random_q(rng)
    q[:2] = tasks[0].centre[:2] + [0.3, 0.0]  # inside the obstacle's activation radius
    for i in range(90):
        if i % 30 == 10:
            c.backend = "python"
        elif i % 30 == 20:
            c.backend = "auto"
        np.testing.assert_allclose(c.step(q), ref.step(q), rtol=TOL, atol=TOL)
        assert [t.activation for t in c.tasks] == [t.activation for t in ref.tasks]
        q = robot.integrate(q, c.last.zeta, 0.05)
    # State set by hand (or reset) reaches the compiled step.
    c.backend = "auto"
    tasks[0].activation = 1.0
    ref.tasks[0].activation = 1.0
    np.testing.assert_allclose(c.step(q), ref.step(q), rtol=TOL, atol=TOL)
    c.reset()
    ref.reset()
    np.testing.assert_allclose(c.step(q), ref.step(q), rtol=TOL, atol=TOL)


def test_parameters_changed_at_run_time_reach_the_compiled_step(robot, rng):
    tasks = hierarchy("whole-all", rng, robot)
    fast, ref = pair(robot, tasks)
    q = random_q(rng)
    assert_same_step(fast, ref, q)
    for c in (fast, ref):
        c.tasks[0].centre = c.tasks[0].centre + 0.1
        c.tasks[2].alpha = 0.07
        c.tasks[6].target = [0.5, 0.2, -0.2, 1.0]
        c.tasks[6].gain = 4.0
        c.tasks[6].feedforward = None
        c.tasks[8].joint = "q3"
        c.weights = np.linspace(1, 3, 6)
        c.damping = 0.2
        c.damping_region = None
        c.max_velocity = 0.3
    assert_same_step(fast, ref, q)
    with pytest.raises(ValueError, match="read-only"):
        fast.tasks[6].target[0] = 3.0  # targets change by assignment only


def test_user_tasks_and_robots_run_in_python(robot, rng):
    class MyTask(PositionTask):
        pass

    tasks = [*limits(), MyTask([1.0, 0.0, -0.2])]
    assert TaskPriority(robot, tasks).active_backend == "python"
    with pytest.raises(ValueError, match="MyTask"):
        TaskPriority(robot, tasks, backend="compiled")
    c = TaskPriority(robot, limits())
    assert c.active_backend == "compiled"
    c.tasks = [*limits(), MyTask([1.0, 0.0, -0.2])]  # changed after construction
    assert c.active_backend == "python"
    assert np.all(np.isfinite(c.step(random_q(rng))))
    with pytest.raises(ValueError, match="backend"):
        TaskPriority(robot, limits(), backend="fast")


def test_bad_configurations_raise_the_reference_errors(robot):
    fast = TaskPriority(robot, limits())
    ref = TaskPriority(robot, limits(), backend="python")
    for bad in ([0.0] * 6, np.full(7, np.nan), [0, 0, 0, 0, 0, np.inf, 0], "q", np.zeros((7, 1))):
        with pytest.raises(ValueError) as e_ref:
            ref.step(bad)
        with pytest.raises(ValueError) as e_fast:
            fast.step(bad)
        assert str(e_fast.value) == str(e_ref.value)
    q = [0.0, 0.0, 0.0, 0.5, -0.5, -0.5, 0.0]  # lists, ints, float32 and views work
    for good in (q, np.array(q, dtype=np.float32), np.array([0, 0, 0, 1, 0, 0, 0]),
                 np.tile(q, (2, 1))[:, ::1][0], np.array(q)[::-1][::-1]):
        np.testing.assert_allclose(fast.step(good), ref.step(good), rtol=TOL, atol=TOL)


@pytest.mark.parametrize("case", ["huge q", "huge target", "tiny weights", "rank deficient"])
def test_extreme_inputs_behave_as_the_reference(case, robot, arm):
    """Extreme but finite inputs: the compiled step hands them to the reference, so it
    returns what the reference returns (a finite zeta within the limits) or raises what it
    raises; ordinary inputs never take that path."""
    model = robot
    q = np.array([0.0, 0.0, 0.0, 0.5, -0.5, -0.5, 0.0])
    settings: dict = {}
    target = np.array([1.0, 0.0, -0.2])
    if case == "huge q":
        q = np.array([1e300, -1e300, 1e300, 0.5, -0.5, -0.5, 1e300])
    elif case == "huge target":
        target = np.array([1e300, -1e300, 1e300])
    elif case == "tiny weights":
        settings["weights"] = np.full(6, 1e-300)
    else:  # an arm pose where the position Jacobian loses rank
        model = arm
        q = np.array([0.3, 0.05, 0.05 - math.pi / 2, 0.0])
        target = arm.ee_position(q) + 0.01
    tasks = [*limits(), PositionTask(target, name="ee"), OrientationTask(0.3)]
    fast, ref = pair(model, tasks, **settings)
    try:
        z_ref = ref.step(q)
    except (ValueError, ArithmeticError) as exc:
        with pytest.raises(type(exc)):
            fast.step(q)
        return
    z_fast = fast.step(q)
    assert np.all(np.isfinite(z_fast))
    assert np.all(np.abs(z_fast) <= fast.max_velocity * (1 + 1e-12))
    np.testing.assert_allclose(z_fast, z_ref, rtol=TOL, atol=TOL)
    if case != "rank deficient":
        assert len(fast._last_src) == 5  # the reference ran this step


def test_the_step_record_is_built_only_when_read(robot, rng):
    from taskprio.priority.solver import StepRecord

    c = TaskPriority(robot, hierarchy("H", rng, robot))
    assert c.last is None
    c.step(random_q(rng))
    assert type(c._last_src) is not StepRecord  # nothing built yet
    rec = c.last
    assert isinstance(rec, StepRecord) and c.last is rec
    assert rec.error_of("ee").shape == (3,)
    kept = rec.errors[-1].copy()
    c.step(random_q(rng))
    np.testing.assert_array_equal(rec.errors[-1], kept)  # an old record does not change
    assert c.last is not rec


# ------------------------------------------------------------------ batch
@pytest.mark.parametrize("parallel_min", [1, 10**9])
def test_a_batch_equals_separate_controllers(parallel_min, robot, rng):
    n = 37
    tasks = hierarchy("H", rng, robot)
    c = TaskPriority(robot, tasks, weights=rng.uniform(0.5, 2, 6))
    batch = TaskPriorityBatch(c, n, parallel_min=parallel_min)
    targets = rng.uniform([-1, -1, -0.4], [1, 1, -0.1], (n, 3))
    batch.set_target("ee", targets)
    singles = []
    for i in range(n):
        t = copy.deepcopy(tasks)
        t[-1].target = targets[i]
        singles.append(TaskPriority(robot, t, weights=c.weights, backend="python"))
    Q = random_q(rng, n)
    Q[:, :2] = tasks[0].centre[:2] + rng.uniform(-0.5, 0.5, (n, 2))
    for _ in range(40):
        Z = batch.step(Q)
        for i, s in enumerate(singles):
            np.testing.assert_allclose(Z[i], s.step(Q[i]), rtol=TOL, atol=TOL)
            assert tuple(batch.activations[i]) == s.last.activations
            np.testing.assert_allclose(batch.errors("ee")[i], s.last.errors[-1], rtol=TOL,
                                       atol=TOL)
        Q = np.array([robot.integrate(Q[i], Z[i], 0.05) for i in range(n)])
    assert batch.activations[:, 0].any() and not batch.activations[:, 0].all()
    assert tasks[0].activation == 0.0  # the batch keeps its own state
    np.testing.assert_array_equal(batch.targets("ee"), targets)


def test_an_arm_batch_equals_separate_controllers(arm, rng):
    n = 20
    tasks = hierarchy("arm-config", rng, arm)
    batch = TaskPriority(arm, tasks).batch(n)
    targets = np.column_stack([rng.uniform([0.1, -0.2, -0.05], [0.3, 0.2, 0.1], (n, 3)),
                               rng.uniform(-3, 3, n)])
    batch.set_target("ee", targets)
    Q = random_arm(rng, n, margin=-0.1)
    Z = batch.step(Q)
    for i in range(n):
        t = copy.deepcopy(tasks)
        t[-1].target = targets[i]
        single = WatchedPriority(arm, t, backend="python")
        np.testing.assert_allclose(Z[i], single.step(Q[i]), rtol=TOL, atol=TOL)
        assert tuple(batch.activations[i]) == single.last.activations


def test_batch_errors_name_the_robot(robot, rng):
    batch = TaskPriority(robot, hierarchy("H", rng, robot)).batch(5)
    Q = random_q(rng, 5)
    Q[3, 4] = np.nan
    with pytest.raises(ValueError, match="q2"):
        batch.step(Q)
    with pytest.raises(ValueError, match=r"shape \(5, 7\)"):
        batch.step(Q[:4])
    with pytest.raises(ValueError, match="finite"):
        batch.set_target("ee", np.full((5, 3), np.inf))
    with pytest.raises(KeyError, match="nope"):
        batch.set_target("nope", [0, 0, 0])
    with pytest.raises(ValueError, match="no target"):
        batch.set_target("obstacle", [0, 0, 0])
    with pytest.raises(ValueError, match=">= 1"):
        TaskPriorityBatch(TaskPriority(robot, limits()), 0)


# ------------------------------------------------------------------ build and cache
def test_layout_constants_match_the_kernels():
    k = compiled.load_kernels()
    names = [n for n in dir(layout) if n.isupper()]
    assert len(names) > 40
    for name in names:
        assert getattr(k, name) == getattr(layout, name), name
    from taskprio.priority import solver  # the reference's guard constants, mirrored

    assert (k.SAFE_LO, k.SAFE_HI) == (solver._SAFE_LO, solver._SAFE_HI)
    assert k.HUGE_VELOCITY == solver.HUGE_VELOCITY
    assert k.SCALE_MARGIN == solver._SCALE_MARGIN
    assert k.RESIDUE == solver.RESIDUE and k.FLOAT_MAX == solver._FLOAT_MAX


def test_the_step_is_compiled_once_and_called_by_every_kernel():
    """Compile time: numba inlining the step into the single-step and batch kernels made a
    cold compile five times longer (about 100 s of CPU instead of 20 s; measured by
    ``benchmarks/compile_time.py``): the step has one specialisation and is not inlined."""
    k = compiled.load_kernels()
    assert k._step.targetoptions.get("inline", "never") == "never"
    assert len(k._step.signatures) == 1 and not k._step._can_compile
    for kernel in (k.step_one, k.step_batch_serial, k.step_batch_parallel):
        assert kernel.targetoptions.get("inline", "never") == "never"


def test_cache_goes_to_the_user_cache_dir_when_the_package_is_read_only(monkeypatch, tmp_path):
    from numba.core import config

    monkeypatch.setenv("NUMBA_CACHE_DIR", "")  # (restored to what it was afterwards)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    monkeypatch.setattr(compiled, "_writable", lambda folder: False)
    monkeypatch.setattr(config, "CACHE_DIR", config.CACHE_DIR)
    compiled._configure_cache()
    expected = tmp_path / "taskprio" / "numba"
    assert os.environ["NUMBA_CACHE_DIR"] == str(expected) == config.CACHE_DIR
    assert expected.is_dir() and compiled.cache_dir() == expected


def test_a_second_process_starts_fast_from_the_cache():
    """A fresh process loads the kernels from the cache (reported; the bound is generous:
    the machines are shared)."""
    compiled.load_kernels()  # this process compiled or loaded them: the cache is warm
    code = textwrap.dedent("""
        import sys, time
        t0 = time.perf_counter()
        import numpy as np
        from taskprio import TaskPriority
        from taskprio.robots import turtlebot_swiftpro
        from taskprio.tasks import PositionTask
        c = TaskPriority(turtlebot_swiftpro(), [PositionTask([1, 0, -0.2])])
        c.step(np.zeros(7))
        assert c.active_backend == "compiled"
        print(time.perf_counter() - t0)
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=300, check=True)
    assert "compiling" not in out.stderr
    seconds = float(out.stdout.strip())
    print(f"second process: import + first compiled step in {seconds:.2f} s")
    assert seconds < 10.0


from taskprio.priority.compiled import TaskPriorityBatch  # noqa: E402
