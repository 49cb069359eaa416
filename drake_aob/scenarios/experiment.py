"""Running a scenario and measuring it the way the paper does (Section 5).

Metrics
-------
Force errors are ``f - f_desired`` on the *true* contact force (and, in the ``*_measured`` keys, on
the sensor's measurement), over the window ``t >= metrics_start``: the initial approach from zero
force to the desired force lies before it (5 s in the moving presets, 3 s in the static one, about
15 and 25 rise times). In that window:

* ``force_error_p2p_N`` (peak to peak), ``force_error_rms_N``, ``steady_state_error_N`` (mean);
* ``compensation_ratio = 1 - p2p(controlled) / p2p(uncontrolled)``, where the uncontrolled run is
  the same scenario with the robot holding the depth that gives the desired force on the
  unmoving tissue (``force_error_p2p_N_uncontrolled``); null for a static scenario, and null
  when the run itself is uncontrolled;
* ``compensation_ratio_rms = 1 - rms(controlled error) / std(uncontrolled force)``: the same
  with RMS values, less sensitive to a single peak (the uncontrolled force's mean, set by
  where the recording's surface happens to sit, is no error the controller could remove);
* over the whole run: ``max_force_N``, ``tangential_force_max_N`` (the friction on a 3-D
  surface, :mod:`drake_aob.systems.surface_contact`; 0 on the frictionless z-axis contact),
  ``orientation_error_max_deg`` (the probe axis from the normal, on arms of 6 or more joints;
  null on the 3-DOF arm);
  for a step on static tissue only, ``overshoot_pct`` (the peak above the desired force in per
  cent of it) and ``settling_time_s`` (when the force last enters the +-2 % band around the
  desired force): on moving tissue a peak measures the motion, not a step, and both are null.
"""

from __future__ import annotations

import copy
import gc
import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import EventStatus

from drake_aob.design.viscoelastic_estimation import PARAMETERS
from drake_aob.errors import DrakeAobError
from drake_aob.numerics import single_threaded_blas
from drake_aob.processes import process_pool
from drake_aob.scenarios import controllers
from drake_aob.scenarios.scenario import Scenario, dump_scenario, scenario_from_text
from drake_aob.scenarios.sections import Off, PeriodicAob, Static
from drake_aob.scenarios.stations import LOGGED_SIGNALS, ClosedLoop, build_closed_loop


class SimulationError(DrakeAobError):
    """A simulation produced non-finite values or failed (Drake's integrator or one of its
    checks: a state that diverged to infinity, a failed assertion, which pydrake raises as
    ``SystemExit``). The message is one line: when and what, and the tissue and design
    parameters to look at when the loop diverged."""


@dataclass
class SimulationRun:
    """Logged signals of one simulation.

    Attributes:
        scenario: the scenario simulated.
        signals: name -> (sample times, data of shape (size, samples)).
        wall_time: seconds spent in ``AdvanceTo``.
        loop: the closed loop that ran (None for a run simulated in another process).
        cpu_time: CPU seconds of this process in ``AdvanceTo`` (the simulation runs on one
            thread, so this is its cost whatever else loads the machine; nan when unknown).
    """

    scenario: Scenario
    signals: dict[str, tuple[np.ndarray, np.ndarray]]
    wall_time: float
    loop: ClosedLoop | None = field(default=None, repr=False)
    cpu_time: float = math.nan

    @property
    def realtime_factor(self) -> float:
        """Simulated time per wall-clock time."""
        return self.scenario.duration / self.wall_time if self.wall_time > 0 else math.inf

    def signal(self, name: str, row: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """``(times, values)`` of one row of a logged signal."""
        times, data = self.signals[name]
        return times, data[row]


def simulate(
    scenario: Scenario,
    *,
    meshcat: Any = None,
    progress: Callable[[float], None] | None = None,
    loop: ClosedLoop | None = None,
) -> SimulationRun:
    """Build and run ``scenario``; raise :class:`SimulationError` on non-finite results.

    ``progress`` is called with the simulated time, about every 0.5 s of it. ``loop`` is the
    scenario's closed loop if it is built already (then ``meshcat`` is the loop's).
    """
    if loop is None:
        loop = build_closed_loop(scenario, meshcat=meshcat)
    context = loop.create_context()
    simulator = Simulator(loop.diagram, context)
    ApplySimulatorConfig(scenario.simulator, simulator)
    if loop.meshcat is not None:
        simulator.set_target_realtime_rate(1.0)
    if progress is not None:
        reported = [0.0]

        def monitor(root_context):
            time = root_context.get_time()
            if time - reported[0] >= 0.5:
                reported[0] = time
                progress(time)
            return EventStatus.Succeeded()

        simulator.set_monitor(monitor)
    simulator.Initialize()
    # The callbacks allocate many small short-lived arrays and hold no reference cycles: the
    # cyclic collector only costs time (about 5 % of a run) while the simulator runs.
    collecting = gc.isenabled()
    gc.disable()
    start, cpu_start = time.perf_counter(), time.process_time()
    try:
        with single_threaded_blas():
            simulator.AdvanceTo(scenario.duration)
    except (RuntimeError, SystemExit) as error:
        # pydrake raises a failed C++ check (e.g. a non-finite state reaching the plant) as
        # SystemExit, which `except Exception` lets through: a notebook or a study's worker
        # would just exit.
        raise SimulationError(_failure(loop, context, error)) from None
    finally:
        wall_time = time.perf_counter() - start
        cpu_time = time.process_time() - cpu_start
        if collecting:
            gc.enable()
    signals = {}
    period = scenario.sample_period
    for name, logger in loop.loggers.items():
        log = logger.FindLog(context)
        times, data = log.sample_times().copy(), log.data().copy()
        if name in LOGGED_SIGNALS and LOGGED_SIGNALS[name][3]:
            # Computed by the update at t_k, published at t_{k+1}: date it t_k (builder).
            times = times - period
            keep = times > -0.5 * period
            times, data = times[keep], data[:, keep]
        # The raw reading may be NaN by design (an injected fault); nothing else may.
        if name != "reading" and not np.all(np.isfinite(data)):
            first = int(np.flatnonzero(~np.all(np.isfinite(data), axis=0))[0])
            raise SimulationError(f"signal {name} became non-finite at t = {times[first]:.4f} s")
        signals[name] = (times, data)
    return SimulationRun(scenario, signals, wall_time, loop, cpu_time)


def _failure(loop: ClosedLoop, context: Any, error: BaseException) -> str:
    """One line on a simulation that failed: when, Drake's reason, how the force diverged
    (from the logs so far), and the likely cause when the loop met a tissue far from its
    design's."""
    scenario = loop.scenario
    drake = " ".join(str(error).split())
    drake = (drake.split(" in ", 1)[-1] if drake.startswith("Failure at ") else drake).rstrip(".")
    message = f"the simulation failed at t = {context.get_time():.4g} s ({drake[:160]})"
    times, force = (
        array.copy()
        for array in (
            loop.loggers["contact_force"].FindLog(context).sample_times(),
            loop.loggers["contact_force"].FindLog(context).data()[0],
        )
    )
    limit = 10.0 * scenario.safety.force_limit
    beyond = np.flatnonzero(~np.isfinite(force) | (np.abs(force) > limit))
    if beyond.size:
        message += (
            f": the closed loop diverged, the contact force past {limit:g} N from t = "
            f"{times[beyond[0]]:.4g} s"
        )
    return message + _mismatch(scenario)


def _mismatch(scenario: Scenario) -> str:
    """The tissue's stiffness against its design's, when they are far apart (a loop designed
    on one stiffness tolerates about x0.5 to x3 of it: the paper's Fig. 8)."""
    from drake_aob.tissue.models import model_class

    tissue = model_class(scenario.tissue.model)
    stiffness_field = tissue.stiffness_field
    simulated = scenario.tissue.parameters.get(stiffness_field)
    designed = scenario.controller.design_tissue["beta"]
    if (
        tissue.units[stiffness_field] != "N/m"  # Hunt-Crossley's, a fractional's: no N/m
        or simulated is None
        or 0.33 <= simulated / designed <= 2.0
    ):
        return ""
    ratio = simulated / designed
    return (
        f"; tissue.parameters.{stiffness_field} = {simulated:g} N/m is "
        f"{f'{ratio:.0f}' if ratio >= 10.0 else f'{ratio:.2g}'} times "
        f"controller.design_tissue.beta = {designed:g} N/m, which the loop is designed on "
        "(identify the tissue, or check the units)"
    )


def uncontrolled(scenario: Scenario) -> Scenario:
    """The same scenario with the robot holding its position: the paper's reference, the
    motion's effect on the force alone (without the injected faults)."""
    reference = copy.deepcopy(scenario)
    reference.controller.law, reference.controller.name = Off(), ""
    reference.estimator.enabled = False
    reference.faults = []
    return reference


def _window(run: SimulationRun, name: str) -> tuple[np.ndarray, np.ndarray]:
    times, values = run.signal(name)
    keep = times >= run.scenario.metrics_start - 1e-9
    return times[keep], values[keep]


def force_error_statistics(run: SimulationRun, name: str) -> dict[str, float]:
    """Peak-to-peak, RMS and mean of ``force - desired`` in the metrics window."""
    _, force = _window(run, name)
    if force.size == 0:
        raise SimulationError(f"no samples after metrics_start = {run.scenario.metrics_start} s")
    error = force - run.scenario.controller.desired_force
    return {
        "p2p": float(np.ptp(error)),
        "rms": float(np.sqrt(np.mean(error**2))),
        "mean": float(np.mean(error)),
        "std": float(np.std(error)),
    }


@dataclass(frozen=True)
class ReferenceStatistics:
    """What the metrics need of the uncontrolled reference: its force errors in the window.

    A plain value, so that runs in other processes can be measured against one reference.
    """

    true_error: dict[str, float]
    measured_error: dict[str, float]

    @classmethod
    def of(cls, reference: SimulationRun) -> ReferenceStatistics:
        return cls(
            force_error_statistics(reference, "contact_force"),
            force_error_statistics(reference, "measured_force"),
        )


def settling_time(run: SimulationRun, band: float = 0.02) -> float:
    """Seconds until the force last enters ``desired * (1 +- band)`` (inf if it never does)."""
    times, force = run.signal("contact_force")
    desired = run.scenario.controller.desired_force
    outside = np.flatnonzero(np.abs(force - desired) > band * desired)
    if outside.size == 0:
        return 0.0
    if outside[-1] == force.size - 1:
        return math.inf
    return float(times[outside[-1] + 1])


def compute_metrics(
    run: SimulationRun, reference: SimulationRun | ReferenceStatistics | None
) -> dict[str, Any]:
    """The metrics of the module docstring, as a JSON-ready dict."""
    scenario = run.scenario
    desired = scenario.controller.desired_force
    controlled = not isinstance(scenario.controller.law, Off)
    true_error = force_error_statistics(run, "contact_force")
    measured_error = force_error_statistics(run, "measured_force")
    _, force = run.signal("contact_force")
    step = isinstance(scenario.motion, Static) and controlled
    controller_name, controller_built_from = controllers.controller_label(scenario.controller)
    metrics: dict[str, Any] = {
        "scenario": scenario.name,
        "controller": controller_name,
        "controller_built_from": controller_built_from,
        "desired_force_N": desired,
        "compensation_ratio": None,
        "compensation_ratio_rms": None,
        "force_error_p2p_N": true_error["p2p"],
        "force_error_p2p_N_uncontrolled": None,
        "force_error_rms_N": true_error["rms"],
        "steady_state_error_N": true_error["mean"],
        "force_error_p2p_N_measured": measured_error["p2p"],
        "force_error_p2p_N_measured_uncontrolled": None,
        "force_error_rms_N_measured": measured_error["rms"],
        "steady_state_error_N_measured": measured_error["mean"],
        "max_force_N": float(force.max()),
        "tangential_force_max_N": tangential_force_max(run),
        "overshoot_pct": max(0.0, 100.0 * (float(force.max()) - desired) / desired)
        if step
        else None,
        # None where the force never settles in the run (JSON has no inf).
        "settling_time_s": (settling if math.isfinite(settling := settling_time(run)) else None)
        if step
        else None,
        "beta_estimate_final": None,
        "realtime_factor": run.realtime_factor,
        "duration_s": scenario.duration,
        "metrics_start_s": scenario.metrics_start,
        "seed": scenario.seed,
        "noise_std_N": scenario.sensor.noise_std,
    }
    if "stiffness_estimate" in run.signals:
        metrics["beta_estimate_final"] = float(run.signal("stiffness_estimate")[1][-1])
    if "tissue_estimate" in run.signals:
        final = run.signals["tissue_estimate"][1][:, -1]
        excitation = run.signals["excitation"][1][:, -1]
        metrics["tissue_estimate_final"] = dict(zip(PARAMETERS, map(float, final), strict=True))
        metrics["excitation_final"] = dict(zip(PARAMETERS, map(float, excitation), strict=True))
    if "normalised_innovation" in run.signals:
        metrics["normalised_innovation_final"] = float(
            run.signals["normalised_innovation"][1][0, -1]
        )
    if "adaptation_status" in run.signals:
        metrics["adaptation"] = adaptation_metrics(run)
    metrics.update(safety_metrics(run))
    metrics.update(arm_metrics(run))
    if reference is not None:
        if isinstance(reference, SimulationRun):
            reference = ReferenceStatistics.of(reference)
        own = ReferenceStatistics(true_error, measured_error)
        metrics.update(compensation_metrics(own, reference, controlled=controlled))
    return metrics


def tangential_force_max(run: SimulationRun) -> float:
    """Largest friction force on the probe over the run, N (0 on the frictionless z-axis
    contact, which has none)."""
    if "tangential_force" not in run.signals:
        return 0.0
    return float(np.linalg.norm(run.signals["tangential_force"][1], axis=0).max())


def arm_metrics(run: SimulationRun) -> dict[str, Any]:
    """The arm and how its law did: the largest angle of the probe axis from the surface
    normal (deg) and null-space drift (rad) over the run (None on the 3-DOF arm, which has
    neither task); the samples (10 ms) at which some joint is at its torque, speed or position
    limit, the smallest distance of a joint from its position limits over the run (rad) and
    the largest torque against its limit (1: at it), each with the joint's name (None for a
    run simulated in another process)."""
    signals = run.signals
    metrics: dict[str, Any] = {
        "arm": run.scenario.arm.model,
        "orientation_error_max_deg": None,
        "null_space_drift_max_rad": None,
        "joint_limit_violations": None,
        "joint_limit_margin_rad": None,
        "joint_limit_margin_joint": None,
        "joint_torque_max_fraction": None,
        "joint_torque_max_joint": None,
    }
    if "orientation_error" in signals:
        metrics["orientation_error_max_deg"] = math.degrees(
            float(signals["orientation_error"][1].max())
        )
        metrics["null_space_drift_max_rad"] = float(signals["null_space_drift"][1].max())
    if run.loop is not None and "arm_state" in signals and "joint_torque" in signals:
        arm = run.loop.systems["arm"]
        joints = arm.num_positions()
        state, torque = signals["arm_state"][1], signals["joint_torque"][1]
        samples = min(state.shape[1], torque.shape[1])
        state, torque = state[:, :samples], torque[:, :samples]
        # At a limit: within a millionth of its range (the clamp holds torques exactly there).
        closeness = 1.0 - 1e-6
        at_limit = (
            (np.abs(torque) >= closeness * arm.GetEffortUpperLimits()[:, None])
            | (np.abs(state[joints:]) >= closeness * arm.GetVelocityUpperLimits()[:, None])
            | (state[:joints] <= arm.GetPositionLowerLimits()[:, None] + 1e-6)
            | (state[:joints] >= arm.GetPositionUpperLimits()[:, None] - 1e-6)
        )
        metrics["joint_limit_violations"] = int(np.sum(at_limit.any(axis=0)))
        names = joint_names(arm)
        lower, upper = arm.GetPositionLowerLimits()[:, None], arm.GetPositionUpperLimits()[:, None]
        margins = np.minimum(state[:joints] - lower, upper - state[:joints]).min(axis=1)
        fractions = (np.abs(torque) / arm.GetEffortUpperLimits()[:, None]).max(axis=1)
        # A joint without a limit (a user's continuous joint) has no distance to it.
        if np.isfinite(margins).any():
            nearest = int(np.argmin(margins))
            metrics["joint_limit_margin_rad"] = float(margins[nearest])
            metrics["joint_limit_margin_joint"] = names[nearest]
        strongest = int(np.argmax(fractions))
        metrics["joint_torque_max_fraction"] = float(fractions[strongest])
        metrics["joint_torque_max_joint"] = names[strongest]
    return metrics


def joint_names(arm) -> list[str]:
    """The names of ``arm``'s joints in the order of its positions (one each)."""
    names = [""] * arm.num_positions()
    for index in arm.GetJointIndices():
        joint = arm.get_joint(index)
        if joint.num_positions():
            names[joint.position_start()] = joint.name()
    return names


def adaptation_metrics(run: SimulationRun) -> dict[str, Any]:
    """What the adaptation did (``estimator.adapt``): the changes it accepted, the estimates it
    refused and those its gate withheld, the tissue in use at the end, the worst margins of the
    designs in use over the run (each over its estimate's neighbourhood: the margins met while
    adapting), and the last refused estimate with the reason."""
    from drake_aob.design.adaptation import tissue_key
    from drake_aob.systems.tissue_adaptation import (
        ACCEPTED,
        GAIN_MARGIN,
        PHASE_MARGIN,
        REFUSED,
        REFUSED_ESTIMATE,
        WITHHELD,
    )

    status = run.signals["adaptation_status"][1]
    final = status[:, -1]
    in_use = run.signals["tissue_in_use"][1][:, -1]
    summary: dict[str, Any] = {
        "accepted": int(final[ACCEPTED]),
        "refused": int(final[REFUSED]),
        "withheld": int(final[WITHHELD]),
        "tissue_in_use_final": dict(zip(PARAMETERS, map(float, in_use), strict=True)),
        "worst_phase_margin_deg": float(status[PHASE_MARGIN].min()),
        "worst_gain_margin": float(status[GAIN_MARGIN].min()),
        "last_refused_estimate": None,
        "last_refusal": None,
    }
    if final[REFUSED] > 0:
        estimate = tissue_key(final[REFUSED_ESTIMATE:])
        summary["last_refused_estimate"] = dict(zip(PARAMETERS, estimate, strict=True))
        summary["last_refusal"] = refusal_reason(run, estimate)
    return summary


def refusal_reason(run: SimulationRun, estimate: tuple[float, float, float]) -> str:
    """Why the adaptation of ``run`` refuses ``estimate`` (its designs, or the scenario's made
    again for a run simulated in another process)."""
    from drake_aob.scenarios.models import controller_design
    from drake_aob.scenarios.stations.controller import adaptation_designs
    from drake_aob.tissue.models import KelvinBoltzmann

    if run.loop is not None:
        designs = run.loop.systems["adaptation"].designs
    else:
        designs = adaptation_designs(run.scenario, controller_design(run.scenario))
    tissue = KelvinBoltzmann(*estimate)
    decision = designs.policy.screen(tissue, None) or designs.policy.judge(
        designs.design(tissue), None
    )
    return decision.reason


def safety_metrics(run: SimulationRun) -> dict[str, Any]:
    """What was injected, what the supervisor saw and when, and what the tissue felt.

    ``faults_detected`` lists each change of the supervisor's mode with the fault that caused
    it (``{"time", "mode", "fault"}``); ``safety_limit_violations`` counts the samples of the
    true contact force above the safety force limit (5 N unless configured), with or without
    a supervisor; ``nan_free`` says that no signal but the injected raw reading was ever NaN.
    """
    from drake_aob.design.safety import FAULTS, MODES
    from drake_aob.faults import parse_fault

    scenario = run.scenario
    _, force = run.signal("contact_force")
    detected = []
    if "supervisor_status" in run.signals:
        times, status = run.signals["supervisor_status"]
        modes = status[0].astype(int)
        for index in np.flatnonzero(np.diff(modes) != 0) + 1:
            detected.append(
                {
                    "time": float(times[index]),
                    "mode": MODES[modes[index]],
                    "fault": FAULTS[int(status[1][index])],
                }
            )
    return {
        "faults": [parse_fault(text).describe() for text in scenario.faults],
        "faults_detected": detected,
        "nan_free": all(
            bool(np.all(np.isfinite(data)))
            for name, (_, data) in run.signals.items()
            if name != "reading"
        ),
        "safety_limit_violations": int(np.sum(force > scenario.safety.force_limit)),
    }


def compensation_metrics(
    run: ReferenceStatistics, reference: ReferenceStatistics, *, controlled: bool = True
) -> dict[str, float | None]:
    """The ratios of a run's force errors to the uncontrolled reference's (module docstring)."""
    reference_true, reference_measured = reference.true_error, reference.measured_error
    metrics: dict[str, float | None] = {
        "force_error_p2p_N_uncontrolled": reference_true["p2p"],
        "force_error_p2p_N_measured_uncontrolled": reference_measured["p2p"],
    }
    if controlled and reference_true["p2p"] > 0.0:
        metrics["compensation_ratio"] = 1.0 - run.true_error["p2p"] / reference_true["p2p"]
        metrics["compensation_ratio_rms"] = 1.0 - run.true_error["rms"] / reference_true["std"]
        metrics["compensation_ratio_measured"] = (
            1.0 - run.measured_error["p2p"] / reference_measured["p2p"]
        )
    return metrics


@dataclass
class ExperimentResult:
    """A scenario's run, its uncontrolled reference (moving tissue only), their metrics, and for
    the periodic AOB the same scenario under the paper's AOB."""

    run: SimulationRun
    reference: SimulationRun | None
    metrics: dict[str, Any]
    paper_aob: SimulationRun | None = None


def paper_aob(scenario: Scenario) -> Scenario:
    """The same scenario with the paper's random-walk AOB and no feed-forward (the comparison
    for ``aob_periodic`` and the feed-forward)."""
    baseline = copy.deepcopy(scenario)
    baseline.controller.law, baseline.controller.name = controllers.paper_aob(baseline), ""
    baseline.controller.feedforward.enabled = False
    return baseline


def simulate_text(text: str) -> tuple[dict[str, tuple[np.ndarray, np.ndarray]], float]:
    """The logs and wall time of the scenario of a YAML text (for worker processes)."""
    run = simulate(scenario_from_text(text))
    return run.signals, run.wall_time


#: Simulated seconds of reference runs (their duration times their number) from which
#: ``run_experiment(parallel=True)`` sends them to worker processes. A worker starts as a fresh
#: interpreter that imports the simulation modules (seconds of start-up), and a reference costs
#: about what the scenario's own run costs: below this, running them here after it finishes
#: sooner (``benchmarks/bench_references.py`` times both ways; the results are the same).
PARALLEL_REFERENCES_MIN_SECONDS = 60.0
#: Cores that must be idle, by the load average, beside this process's own for the references
#: to go to workers: on busy cores a worker only adds its start-up.
PARALLEL_REFERENCES_IDLE_CORES = 0.5


def references_in_workers(references: dict[str, Scenario]) -> bool:
    """Whether ``run_experiment(parallel=True)`` runs these reference scenarios in worker
    processes: when they are long enough to pay for starting them
    (:data:`PARALLEL_REFERENCES_MIN_SECONDS`) and a core is free for them (the one-minute load
    average, which counts this process, at least :data:`PARALLEL_REFERENCES_IDLE_CORES` below
    the core count)."""
    simulated = sum(reference.duration for reference in references.values())
    if not references or simulated < PARALLEL_REFERENCES_MIN_SECONDS:
        return False
    idle = (os.cpu_count() or 1) - os.getloadavg()[0]
    return idle >= PARALLEL_REFERENCES_IDLE_CORES


def run_experiment(
    scenario: Scenario,
    *,
    meshcat: Any = None,
    parallel: bool = False,
    progress: Callable[[float], None] | None = None,
) -> ExperimentResult:
    """Simulate ``scenario`` and, for moving tissue, its uncontrolled reference; measure both.

    With the periodic AOB or the feed-forward the same scenario is also run with the paper's
    AOB, and its compensation ratio is reported beside (``compensation_ratio_paper_aob``). With
    ``parallel`` those reference runs go to worker processes while the scenario runs here
    (each builds its own Diagram from the scenario's YAML text) when they are long enough to
    pay for the workers' start-up (:func:`references_in_workers`); the figures are the same
    either way. ``progress`` follows the scenario's own run (simulated seconds). The
    scenario's Diagram is built before any run starts, so that a bad scenario is refused at
    once.
    """
    loop = build_closed_loop(scenario, meshcat=meshcat)
    references: dict[str, Scenario] = {}
    moving = not isinstance(scenario.motion, Static)
    controlled = not isinstance(scenario.controller.law, Off)
    if moving and controlled:
        references["uncontrolled"] = uncontrolled(scenario)
    if isinstance(scenario.controller.law, PeriodicAob) or scenario.controller.feedforward.enabled:
        references["paper_aob"] = paper_aob(scenario)
    done: dict[str, SimulationRun] = {}
    if parallel and references_in_workers(references):
        with process_pool(len(references)) as pool:
            futures = {
                name: pool.submit(simulate_text, dump_scenario(reference))
                for name, reference in references.items()
            }
            run = simulate(scenario, progress=progress, loop=loop)
            for name, future in futures.items():
                signals, wall_time = future.result()
                done[name] = SimulationRun(references[name], signals, wall_time)
    else:
        run = simulate(scenario, progress=progress, loop=loop)
        done = {name: simulate(reference) for name, reference in references.items()}
    reference = None
    if moving:
        reference = done["uncontrolled"] if controlled else run
    metrics = compute_metrics(run, reference)
    baseline = done.get("paper_aob")
    if baseline is not None:
        baseline_metrics = compute_metrics(baseline, reference)
        metrics["compensation_ratio_paper_aob"] = baseline_metrics["compensation_ratio"]
        metrics["force_error_p2p_N_paper_aob"] = baseline_metrics["force_error_p2p_N"]
    return ExperimentResult(run, reference, metrics, baseline)


def recovery_time(
    run: SimulationRun, event_time: float, limit: float, window: float = 1.0
) -> float:
    """Seconds after ``event_time`` until the force error stays below ``limit`` peak to peak.

    The error is judged over sliding windows of ``window`` seconds (stepped by 0.1 s); the
    result is the end of the first window after which every window is within ``limit``, minus
    ``event_time``; inf if that never happens before the run ends.
    """
    times, force = run.signal("contact_force")
    error = force - run.scenario.controller.desired_force
    starts = np.arange(event_time, times[-1] - window + 1e-9, 0.1)
    within = []
    for start in starts:
        chunk = error[(times >= start) & (times < start + window)]
        within.append(np.ptp(chunk) <= limit)
    for index in range(len(within)):
        if all(within[index:]):
            return float(starts[index] + window - event_time)
    return math.inf
