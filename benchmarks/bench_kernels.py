"""Cost of each controller kernel (drake_aob/kernels) against the Python it replaced, in the
same run, and the kernels' compile and cache-load times.

    python benchmarks/bench_kernels.py [--reference COMMIT] [--calls 2000] [--repeats 7]
        [--robot probe_arm iiwa14 panda] [--no-compile]

The Python the kernels replaced is read from the repository at ``--reference`` (default
cf91caa, the commit tests/data/cycle_reference.npz was recorded on; ``git`` and the
repository's history are needed), imported under another package name beside the present
one, and called on the same inputs: the link watchdog's sample, the supervisor's, the AOB's
(supervised, anti-windup) and its force prediction, the feed-forward's, each arm's law on
terms already computed (the plant's calls, the same before and after, are timed apart), the
held torque with the driver's gravity removed, and run's whole fused update (the terms and
the sample: one compiled call now). Prints per call the median over ``--repeats`` of the CPU
time of this thread (us), and the ratio kernel / Python, with the load average beside.

Compile and load: a fresh process compiles every kernel into an empty cache
(``NUMBA_CACHE_DIR``, a temporary folder: the cold compile), a second one loads them from it
(the cached load); both print their ``import numba`` too. ``--no-compile`` skips them (the
cold compile takes about a minute).
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, DiagramBuilder

from drake_aob.design.active_observer import aob_parameters
from drake_aob.hardware.processes import load_arm_model
from drake_aob.kernels import aob, feedforward, operational_space, safety, watchdog
from drake_aob.robots import arm_model
from drake_aob.scenarios.models import (
    controller_design,
    feedforward_design,
    initial_contact,
    simulated_tissue,
)
from drake_aob.scenarios.scenario import preset
from drake_aob.scenarios.stations import make_controller_parts
from drake_aob.systems.arm import start_pose

ROOT = Path(__file__).resolve().parents[1]
REFERENCE = "cf91caa"


def reference_package(commit: str):
    """The package ``drake_aob`` at ``commit``, importable as ``drake_aob_<commit>``."""
    name = f"drake_aob_{commit}"
    folder = Path(tempfile.mkdtemp(prefix="bench_kernels_"))
    archive = subprocess.run(
        ["git", "archive", commit, "drake_aob"], cwd=ROOT, capture_output=True, check=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive, check=True)
    (folder / "drake_aob").rename(folder / name)
    pattern = re.compile(r"\bdrake_aob\b")
    for path in (folder / name).rglob("*.py"):
        path.write_text(pattern.sub(name, path.read_text()))
    sys.path.insert(0, str(folder))
    return name


def per_call(functions: dict, calls: int, repeats: int) -> dict[str, float]:
    """Median CPU time per call (us) of each function, the functions taking turns."""
    times = {name: [] for name in functions}
    for _ in range(repeats):
        for name, function in functions.items():
            begin = time.thread_time()
            for _ in range(calls):
                function()
            times[name].append((time.thread_time() - begin) / calls * 1e6)
    return {name: statistics.median(values) for name, values in times.items()}


def scenario_of(robot: str, feedforward_on: bool = True):
    scenario = preset("breathing")
    scenario.arm.model = robot
    scenario.controller.feedforward.enabled = feedforward_on
    return scenario


def build(package: str, robot: str):
    """The controller's systems (the reference's controller half, or the present controller
    station's parts: both by key in ``systems``), the fused cycle, what keeps them alive and
    the watchdog of ``package`` for ``robot``."""
    processes = importlib.import_module(f"{package}.hardware.processes")
    cycle_module = importlib.import_module(f"{package}.hardware.cycle")
    watchdog_module = importlib.import_module(f"{package}.hardware.watchdog")
    scenario_module = importlib.import_module(f"{package}.scenarios.scenario")
    scenario = scenario_module.preset("breathing")
    scenario.arm.model = robot
    scenario.controller.feedforward.enabled = True
    plant, plant_owner = processes.load_arm_model(scenario)
    watchdog_system = watchdog_module.LinkWatchdog(scenario.sample_period)
    if package == "drake_aob":
        parts = make_controller_parts(scenario, plant, supervised=True, approach=True)
        cycle = cycle_module.ControllerCycle(parts, watchdog_system, plant)
        return parts, cycle, (plant_owner, plant), watchdog_system
    # The reference's builder made the half into a Diagram of its own, kept alive.
    builder_module = importlib.import_module(f"{package}.scenarios.builder")
    builder = DiagramBuilder()
    half = builder_module.add_controller_half(
        builder, scenario, plant, supervised=True, approach=True
    )
    owner = builder.Build()
    cycle = cycle_module.ControllerCycle(half, owner, watchdog_system, plant)
    return half, cycle, (owner, plant_owner, plant), watchdog_system


def cycle_context(cycle, arm_state, force: float):
    context = cycle.CreateDefaultContext()
    cycle.set_initial_conditions(context, arm_state)
    context.SetTime(0.101)
    cycle.GetInputPort("arm_state").FixValue(context, arm_state)
    cycle.GetInputPort("status_time").FixValue(context, [0.101])
    reading = AbstractValue.Make(BasicVector([force, 0.101]))
    cycle.GetInputPort("force_torque_reading").FixValue(context, reading)
    cycle.GetInputPort("shutdown").FixValue(context, [0.0])
    cycle.GetInputPort("desired_force").FixValue(context, [2.0])
    return context


def kernel_rows(package: str, robots: list[str], calls: int, repeats: int) -> list[tuple]:
    """``(what, Python us, kernel us)`` rows."""
    old_safety = importlib.import_module(f"{package}.design.safety")
    old_feedforward = importlib.import_module(f"{package}.design.motion_feedforward")
    rows = []
    scenario = scenario_of("probe_arm")
    # The watchdog.
    old_half, _, _, old_watchdog = build(package, "probe_arm")
    state = np.zeros(8)
    new = np.zeros(8)
    times = per_call(
        {
            "python": lambda: old_watchdog.advance(state, 0.1, 0.1, 0.1),
            "kernel": lambda: watchdog.watchdog_step(state, 0.1, 0.1, 0.1, 5e-3, new),
        },
        calls,
        repeats,
    )
    rows.append(("link watchdog", times["python"], times["kernel"]))
    # The supervisor, engaged on a clean reading.
    limits = old_safety.SafetyLimits()
    supervisor_state = limits.initial_state(engaged=True)
    supervisor_state[old_safety.LAST_GOOD], supervisor_state[old_safety.PREVIOUS] = 2.0, 2.01
    supervisor_state[old_safety.LAST_GOOD_TIME] = 0.1
    new_limits = importlib.import_module("drake_aob.design.safety").SafetyLimits()
    parameters = new_limits.parameters(10.0, 1e-3)
    new_supervisor = np.zeros(12)
    times = per_call(
        {
            "python": lambda: old_safety.supervise(
                limits, supervisor_state, 0.101, 2.02, 2.0, 0.3, 0.001, 10.0, 1e-3
            ),
            "kernel": lambda: safety.supervise(
                parameters, supervisor_state, 0.101, 2.02, 2.0, 0.3, 0.001, new_supervisor
            ),
        },
        calls,
        repeats,
    )
    rows.append(("safety supervisor", times["python"], times["kernel"]))
    # The AOB: supervised, anti-windup, in contact; its force prediction.
    old_aob = old_half.systems["aob"]
    design = old_aob.design
    aob_state = np.array([2.0, 100.0, 800.0, 0.1, 0.3, design.plant.stiffness])
    aob_new = np.zeros(6)
    new_parameters = aob_parameters(controller_design(scenario))
    times = per_call(
        {
            "python": lambda: old_aob.advance(
                aob_state, 0.101, 2.02, 2.0, applied=0.31, in_contact=True
            ),
            "kernel": lambda: aob.aob_step(
                new_parameters, aob_state, 2.02, 2.0, 0.31, True, aob_new
            ),
        },
        calls,
        repeats,
    )
    rows.append(("AOB step (supervised, anti-windup)", times["python"], times["kernel"]))
    times = per_call(
        {
            "python": lambda: old_aob.force_prediction(aob_state),
            "kernel": lambda: aob.force_prediction(new_parameters, aob_state),
        },
        calls,
        repeats,
    )
    rows.append(("AOB force prediction", times["python"], times["kernel"]))
    # The feed-forward, engaged.
    old_design = old_half.systems["feedforward"].design
    controller = old_feedforward.FeedforwardController(old_design)
    controller.step(2.0, 0.001)
    engaged_state = controller.state.copy()
    ff_parameters = feedforward_design(scenario).parameters
    ff_new = np.zeros(7)

    def old_step():
        controller.state = engaged_state
        controller.step(2.01, 0.0011)

    times = per_call(
        {
            "python": old_step,
            "kernel": lambda: feedforward.feedforward_sample(
                ff_parameters, engaged_state, 2.01, 0.0011, ff_new
            ),
        },
        calls,
        repeats,
    )
    rows.append(("surface-motion feed-forward", times["python"], times["kernel"]))
    for robot in robots:
        rows += robot_rows(package, robot, calls, repeats)
    return rows


def robot_rows(package: str, robot: str, calls: int, repeats: int) -> list[tuple]:
    """The rows of one arm: its law, the command, run's fused update."""
    rows = []
    old_half, old_cycle, _old_owners, _ = build(package, robot)
    new_half, new_cycle, _new_owners, _ = build("drake_aob", robot)
    old_law, new_law = old_half.systems["osc"], new_half.systems["osc"]
    scenario = scenario_of(robot)
    _, p_WoEo_W = initial_contact(scenario, simulated_tissue(scenario))
    plant, _plant_owner = load_arm_model(scenario)
    pose = start_pose(plant, arm_model(robot, scenario.arm.tool_frame), p_WoEo_W)
    rng = np.random.default_rng(3)
    arm_state = np.concatenate(
        [pose + 0.01 * rng.normal(size=pose.size), 0.05 * rng.normal(size=pose.size)]
    )
    n = pose.size
    old_terms = old_law.kinematic_terms(arm_state)
    new_terms = new_law.kinematic_terms(arm_state)
    held = np.zeros(2 * n + (2 if n == 3 else 4))
    q, v = arm_state[:n].copy(), arm_state[n:].copy()
    normal = np.array([0.0, 0.0, 1.0])
    if n == 3:
        p, J, Jdot_v, M, tau_bias = new_terms

        def law_kernel():
            operational_space.held_position_law(
                new_law.parameters, p, J, Jdot_v, M, tau_bias, v, 2.0, held
            )

        label = "3-DOF law (held, with bounds)"
    else:
        R_WE, p, J, bias, M, tau_bias = new_terms

        def law_kernel():
            operational_space.held_redundant_law(
                new_law.parameters, R_WE, p, J, bias, M, tau_bias, q, v, 2.0, normal, held
            )

        label = "redundant law (held: orientation, posture, bounds)"
    times = per_call(
        {
            "python": lambda: old_law.held_law(arm_state, 2.0, terms=old_terms),
            "kernel": law_kernel,
            "old terms": lambda: old_law.kinematic_terms(arm_state),
            "terms": lambda: new_law.kinematic_terms(arm_state),
        },
        calls,
        repeats,
    )
    rows.append((f"{robot}: {label}", times["python"], times["kernel"]))
    # Drake's plant calls both times (lists then, C-ordered arrays now): not a kernel.
    rows.append(
        (
            f"{robot}: (the terms: Drake's calls, lists then, arrays now)",
            times["old terms"],
            times["terms"],
        )
    )
    old_held = np.array(old_law.held_law(arm_state, 2.0))
    tau_g = new_law.gravity()
    torque = np.zeros(n)
    times = per_call(
        {
            "python": lambda: np.asarray(old_law.held_torque(old_held, 0.3)[0]) + tau_g,
            "kernel": lambda: operational_space.driver_command(old_held, n, 0.3, tau_g, torque),
        },
        calls,
        repeats,
    )
    rows.append((f"{robot}: command less the driver's gravity", times["python"], times["kernel"]))
    old_context = cycle_context(old_cycle, arm_state, 2.0)
    new_context = cycle_context(new_cycle, arm_state, 2.0)
    old_values, new_values = (cycle.AllocateDiscreteVariables() for cycle in (old_cycle, new_cycle))
    # The update callback itself (Drake's cached evaluation of the update would not rerun it).
    times = per_call(
        {
            "python": lambda: old_cycle._update(old_context, old_values),
            "kernel": lambda: new_cycle._update(new_context, new_values),
        },
        max(1, calls // 4),
        repeats,
    )
    rows.append((f"{robot}: run's fused update (terms + sample)", times["python"], times["kernel"]))
    # Of it, the sample alone (the plant's terms and the compiled call), without the Systems
    # framework's port evaluations.
    state = new_context.get_discrete_state(0).CopyToVector()
    outputs = (np.zeros(state.size), np.zeros(6), np.zeros(n))
    inputs = (state, 0.101, arm_state, 0.101, 2.0, 0.101, 0.0, 2.0)
    times = per_call({"kernel": lambda: new_cycle.sample(*inputs, *outputs)}, calls, repeats)
    rows.append((f"{robot}: of it, the sample alone", math.nan, times["kernel"]))
    return rows


COMPILE_SCRIPT = """
import time
begin = time.perf_counter()
import numba
numba_import = time.perf_counter() - begin
from drake_aob.kernels.warmup import warm_up
seconds = warm_up()
print(numba_import, seconds["total"], max((v, k) for k, v in seconds.items() if k != "total"))
"""


def compile_times() -> list[tuple[str, str]]:
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench_kernels_cache_") as cache:
        environment = dict(os.environ, NUMBA_CACHE_DIR=cache)
        for label in ("cold compile (empty cache)", "cached load (a new process)"):
            begin = time.perf_counter()
            output = subprocess.run(
                [sys.executable, "-c", COMPILE_SCRIPT],
                env=environment,
                capture_output=True,
                text=True,
                check=True,
            ).stdout.split(None, 2)
            wall = time.perf_counter() - begin
            rows.append(
                (
                    label,
                    f"warm_up {float(output[1]):.2f} s (slowest: {output[2].strip()}), "
                    f"import numba {float(output[0]):.2f} s, the process {wall:.1f} s",
                )
            )
    return rows


def load_average() -> str:
    return " ".join(Path("/proc/loadavg").read_text().split()[:3])


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--reference", default=REFERENCE)
    parser.add_argument("--calls", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--robot", nargs="+", default=["probe_arm", "iiwa14", "panda"])
    parser.add_argument("--no-compile", action="store_true")
    arguments = parser.parse_args()
    import numba

    print(f"load average {load_average()}, numba {numba.__version__}")
    if not arguments.no_compile:
        for label, text in compile_times():
            print(f"{label:<30} {text}")
    from drake_aob.kernels.warmup import warm_up

    warm_up()
    package = reference_package(arguments.reference)
    rows = kernel_rows(package, arguments.robot, arguments.calls, arguments.repeats)
    header = f"{'per call, CPU of this thread (us)':<58} {'Python ' + arguments.reference:>16}"
    print(f"\n{header} {'kernel':>9} {'ratio':>7}")
    for what, python, compiled in rows:
        ratio = compiled / python
        python_text = f"{python:16.2f}" if math.isfinite(python) else f"{'':>16}"
        ratio_text = f"{ratio:7.3f}" if math.isfinite(ratio) else ""
        print(f"{what:<58} {python_text} {compiled:9.2f} {ratio_text}")
    print(f"load average {load_average()} (after)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
