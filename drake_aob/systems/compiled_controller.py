"""``simulate``'s controller in one system: the supervisor, the AOB, the feed-forward, the
stiffness estimator and the operational-space law of the composed controller station, one
compiled call a sample.

The composed station (:mod:`drake_aob.scenarios.stations.controller`) runs each of those as a
LeafSystem of its own, and a 1 ms tick crosses between C++ and Python at every update and
at every output one system reads of another. :class:`CompiledController` runs the same
sample in one periodic discrete update: one call of
:func:`~drake_aob.kernels.sample.station_sample`, which runs the kernels the composed systems'
updates run (the ones ``run``'s loop runs, :func:`~drake_aob.kernels.sample.controllers_sample`),
on the values they would read from each other's ports, in the order a Drake update gives them,
the arm's terms from the arm kernel (:class:`~drake_aob.kernels.arm.ArmKernel`, its
parameters read from the law's plant). The outputs are the updated states' values, computed by
the same call; state output ports copy them out in C++. Only the designs run in Python, as
in the composed AOB: a re-design of the AOB for a new stiffness estimate (a pole placement, at
most once a re-design period), :meth:`AobForceController.redesign_sample
<drake_aob.systems.aob_controller.AobForceController_.redesign_sample>`, and, for a periodic
AOB, the choice of the design whose Kalman gain is in use (a Riccati equation when the gain's
rates or the boost change, cached),
:meth:`~drake_aob.systems.aob_controller.AobForceController_.retuned_rates` and
:meth:`~drake_aob.systems.aob_controller.AobForceController_.step_parameters`, before the call;
the periodic AOB's per-sample arithmetic is the call's
(:func:`~drake_aob.kernels.periodic.periodic_step`). Its rates come in on ``inputs`` from the
rate sources' own systems (:data:`RATE_INPUTS`), which read the signals of the state and the
``safe_force`` output (the supervisor's force now, one Python callback where a source reads
it: the blind estimator, the tracker's own surface estimator).

The systems themselves (their parameters, their initial states) are the controller station's
own, made as the composed station makes them and wired into no Diagram. It runs a supervised
AOB (no adaptation), periodic or not, with or without the feed-forward, with or without the
stiffness estimator that re-designs it (:func:`compiled_controller_supported`), on a surface
whose normal is world z. Float only: Drake's linearisation runs the composed station.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, LeafSystem

from drake_aob.design.periodic import RATE_SOURCES
from drake_aob.errors import InvalidParameterError, require_finite_signals
from drake_aob.kernels import aob as aob_kernel
from drake_aob.kernels import periodic as periodic_kernel
from drake_aob.kernels import safety
from drake_aob.kernels import sample as kernel
from drake_aob.kernels.arm import ArmKernel
from drake_aob.systems.aob_controller import AobForceController
from drake_aob.systems.arm import TOOL_TIP_FRAME
from drake_aob.systems.safety_supervisor import SafetySupervisor
from drake_aob.systems.stiffness_estimator import StiffnessEstimatorSystem


def compiled_controller_supported(systems: dict[str, Any]) -> bool:
    """Whether :class:`CompiledController` runs the sample of a controller station's
    ``systems`` (by key, as the station names them): a supervised AOB without adaptation,
    periodic (re-tuned to the rates of any rate source, whose systems stay the station's) or
    not, with or without the feed-forward and the stiffness estimator (beta alone) that
    re-designs it, and the operational-space law; nothing else."""
    aob, estimator = systems.get("aob"), systems.get("estimator")
    feedforward, surface = systems.get("feedforward"), systems.get("surface_estimator")
    rate_systems = set()
    if isinstance(aob, AobForceController) and aob.retune is not None:
        rate_systems = {"heart_rate_source", "rate_tracker", "rate_estimator", "surface_estimator"}
    return (
        isinstance(aob, AobForceController)
        and systems.get("controller") is aob
        and aob.supervised
        and aob.anti_windup
        and isinstance(systems.get("supervisor"), SafetySupervisor)
        and set(systems)
        <= {"osc", "controller", "aob", "supervisor", "feedforward", "estimator", *rate_systems}
        and aob.adaptation is None
        and (estimator is None) == (aob.redesign is None)
        and (estimator is None or isinstance(estimator, StiffnessEstimatorSystem))
        and (feedforward is None or feedforward.adaptation is None)
        and (surface is None or surface.adaptation is None)
    )


#: What the input port ``inputs`` carries, side by side, by name: the composed station's
#: inputs of the same names (sizes for n joints), then, for a periodic AOB,
#: :data:`RATE_INPUTS`.
INPUTS = ("arm_state", "measured_force", "tool_tip_state", "desired_force")
#: A periodic AOB's rate inputs (Hz), after :data:`INPUTS`: what its rate sources give.
RATE_INPUTS = tuple(f"{source}_rate" for source in RATE_SOURCES)


def input_names(periodic: bool) -> tuple[str, ...]:
    """The names of the entries of ``inputs``: :data:`INPUTS`, and :data:`RATE_INPUTS` for a
    ``periodic`` AOB."""
    return INPUTS + RATE_INPUTS if periodic else INPUTS


def input_sizes(num_joints: int, periodic: bool = False) -> list[int]:
    """The sizes of :func:`input_names` on an arm of ``num_joints``."""
    return [2 * num_joints, 1, 6, 1] + [1] * len(RATE_INPUTS) * periodic


class CompiledController(LeafSystem):
    """The controller station's sample in one discrete update (see the module docstring).

    Input ports:   inputs [arm_state [q; v] (rad, rad/s); measured_force (N);
                   tool_tip_state [p_WoEo_W; v_WEo_W] (m, m/s); desired_force r (N);
                   with a periodic AOB, respiration_rate, heart_rate (Hz)]
                   (:func:`input_names`, one port: one evaluation a sample)
    Output ports:  state: the systems' states (:attr:`slices`), then joint_torque tau (N m,
                   the law's held torque for the applied command), then the station's other
                   outputs (:attr:`signals`, by name: applied_command, control,
                   active_state, supervisor_status, state_estimate, and those of the systems
                   present), side by side (:attr:`outputs`: each one's entries);
                   safe_force (N, the supervisor's force for the controllers now: what the
                   rate sources read)
    State:         one discrete group, the ``state`` output, updated every ``sample_period``

    Args:
        systems: the controller station's systems by key (``"supervisor"``, ``"aob"``,
            ``"osc"``, and ``"feedforward"``, ``"estimator"``, the rate sources' when present;
            see
            :func:`compiled_controller_supported`), in no Diagram.
        arm_model: the finalized plant the law computes with (the arm kernel's parameters).

    Raises:
        InvalidParameterError: ``systems`` is not one it runs, or the arm has a joint,
            constraint or force element the arm kernel does not model (named).
    """

    def __init__(self, systems: dict[str, Any], arm_model: MultibodyPlant):
        super().__init__()
        if not compiled_controller_supported(systems):
            raise InvalidParameterError(
                "controller systems",
                sorted(systems),
                "a supervised AOB without adaptation, with the law, and the feed-forward, the "
                "stiffness estimator and the rate sources when present",
            )
        self.supervisor, self.aob, self.law = systems["supervisor"], systems["aob"], systems["osc"]
        self.feedforward, self.estimator = systems.get("feedforward"), systems.get("estimator")
        self.sample_period = T = self.supervisor.sample_period
        self.arm = arm = ArmKernel(arm_model, TOOL_TIP_FRAME)
        self.num_joints = n = arm_model.num_velocities()
        initial = {
            "watchdog": np.zeros(0),
            "supervisor": _initial_state(self.supervisor),
            "aob": _initial_state(self.aob),
            "feedforward": _initial_state(self.feedforward),
            # Set by set_initial_conditions (the law's held state at the arm's start).
            "law": _initial_state(self.law),
            "estimator": _initial_state(self.estimator),
        }
        #: Each system's entries in the state, by name.
        self.slices: dict[str, slice] = {}
        begin = 0
        for name, value in initial.items():
            self.slices[name] = slice(begin, begin + value.size)
            begin += value.size
        layout = np.array([part.start for part in self.slices.values()] + [begin])
        estimator_parameters = np.zeros(0)
        if self.estimator is not None:
            estimator_parameters = np.append(
                self.estimator.estimator.parameters, self.estimator.contact_height
            )
        feedforward_parameters = (
            np.zeros(0) if self.feedforward is None else self.feedforward.design.parameters
        )
        self._fixed = (
            feedforward_parameters,
            estimator_parameters,
            self.law.parameters,
            layout,
            *arm.parameters,
            *(arm.R_WE, arm.p_WoEo_W, arm.V_WE, arm.J_WE, arm.Jdot_v, arm.M, arm.tau_bias),
            arm.tau_g,
            np.empty((3, n)),
            np.empty(3),
        )
        self._outputs_of = (feedforward_parameters, estimator_parameters, layout, n)
        #: Whether the AOB is periodic (re-tuned to the rates of the inputs).
        self.periodic = self.aob.retune is not None
        self._periodic_parameters = self.aob.retune_parameters if self.periodic else np.zeros(0)
        # The rate inputs, then the gain's rates and the boost's end (periodic_step's rates).
        self._rates = np.zeros(periodic_kernel.NUM_RATES + periodic_kernel.NUM_RETUNED)
        if not self.periodic:
            self._rates = np.zeros(0)
        # The AOB's parameters of the beta in use, kept while it holds.
        self._beta_index = self.slices["aob"].start + self.aob.design.num_states + 1
        self._beta_in_use = math.nan
        self._aob_parameters = self.aob.parameters
        sizes = [
            ("applied_command", 1),
            ("control", 1),
            ("active_state", 1),
            ("supervisor_status", 2),
            ("state_estimate", self.aob.design.plant.discrete.num_states),
        ]
        if self.estimator is not None:
            sizes += [("stiffness_estimate", 1), ("stiffness_variance", 1)]
        if self.feedforward is not None:
            sizes += [("feedforward", 1), ("surface_estimate", 2)]
        if n != 3:
            sizes += [("orientation_error", 1), ("null_space_drift", 1)]
        #: The entries of the ``state`` output: the systems' states (``"systems"``), the
        #: joint torque, the signals, by name.
        self.outputs: dict[str, slice] = {"systems": slice(0, begin)}
        for name, size in [("joint_torque", n), *sizes]:
            self.outputs[name] = slice(begin, begin + size)
            begin += size
        #: The signals' names (the station's outputs but the joint torque).
        self.signals = [name for name, _ in sizes]
        sizes = input_sizes(n, self.periodic)
        self._inputs = self.DeclareVectorInputPort("inputs", sum(sizes))
        self._arm_state = slice(0, 2 * n)
        self._measured_force = 2 * n
        self._desired = sum(input_sizes(n)) - 1
        self._rate_inputs = slice(self._desired + 1, sum(sizes))
        self.default_state = np.zeros(begin)
        self.default_state[self.outputs["systems"]] = np.concatenate(list(initial.values()))
        group = self.DeclareDiscreteState(self.default_state)
        self.DeclarePeriodicDiscreteUpdateEvent(T, 0.0, self._update)
        # A state output port: copied out in C++, no Python callback where a signal leaves.
        self.DeclareStateOutputPort("state", group)
        # What the rate sources read of the force (the supervisor's safe force now).
        self.DeclareVectorOutputPort(
            "safe_force",
            1,
            self._calc_safe_force,
            prerequisites_of_calc={self.xd_ticket(), self._inputs.ticket()},
        )

    def state_of(self, context: Context, name: str) -> np.ndarray:
        """The state of one of the systems ("supervisor", "aob", "feedforward", "law",
        "estimator") in this system's ``context`` (a copy)."""
        return context.get_discrete_state_vector().CopyToVector()[self.slices[name]]

    def set_initial_conditions(
        self, context: Context, arm_state: np.ndarray, initial_force: float
    ) -> None:
        """Start the law's held torque from ``arm_state`` and the force (N) at t = 0, as the
        composed station's law starts, and the outputs at the states' values."""
        state = self.default_state.copy()
        state[self.slices["law"]] = self.law.initial_state(arm_state, initial_force)
        self._outputs(state)
        context.SetDiscreteState(state)

    def _outputs(self, state: np.ndarray) -> None:
        """The outputs of the systems' states in ``state`` into its output entries."""
        kernel.station_outputs(
            self.supervisor.parameters, self._aob_parameters_of(state), *self._outputs_of, state
        )

    def _calc_safe_force(self, context: Context, output) -> None:
        # The composed supervisor's safe_force: the reading now against the AOB's prediction.
        state = context.get_discrete_state_vector().CopyToVector()
        safe, _, _ = safety.safe_force(
            self.supervisor.parameters,
            state[self.slices["supervisor"]],
            context.get_time(),
            self._inputs.Eval(context)[self._measured_force],
            aob_kernel.force_prediction(self._aob_parameters_of(state), state[self.slices["aob"]]),
        )
        output.SetAtIndex(0, safe)

    def _aob_parameters_of(self, state: np.ndarray) -> np.ndarray:
        """The AOB's kernel parameters of the design ``state`` runs (its beta in use)."""
        beta = state[self._beta_index]
        if beta != self._beta_in_use:
            self._beta_in_use = beta
            self._aob_parameters = self.aob.parameters_of(state[self.slices["aob"]])
        return self._aob_parameters

    def _update(self, context: Context, discrete_state) -> None:
        now = context.get_time()
        state = context.get_discrete_state_vector().CopyToVector()
        inputs = self._inputs.Eval(context)
        new = discrete_state.get_mutable_value()
        aob_parameters = self._aob_parameters_of(state)
        step_parameters, rates = aob_parameters, self._rates
        if self.periodic:
            # The Kalman gain's design (a Riccati equation on a change: in Python) from the
            # rates and the re-tune check, as the composed AOB picks it.
            aob = state[self.slices["aob"]]
            rates[: periodic_kernel.NUM_RATES] = inputs[self._rate_inputs]
            self.aob.retuned_rates(now, aob, rates)
            step_parameters = self.aob.step_parameters(aob, now, rates)
        held, safe, applied, in_contact = kernel.station_sample(
            self.supervisor.parameters,
            aob_parameters,
            self._periodic_parameters,
            step_parameters,
            rates,
            *self._fixed,
            state,
            now,
            inputs,
            new,
        )
        if not held:
            # The law's own error, which names the pose.
            self.law.held_law(inputs[self._arm_state], safe)
        desired = inputs[self._desired]
        if not (math.isfinite(safe) and math.isfinite(desired)):
            require_finite_signals(now, measured_force=safe, desired_force=desired)
        if self.estimator is None:
            return
        aob = new[self.slices["aob"]]
        # The estimate the composed AOB reads: the estimator's output before this sample.
        estimate = state[self.slices["estimator"]][0]
        if self.aob.redesign_sample(now, estimate, aob, desired):
            if not in_contact:
                self.aob.rest(aob, safe, applied)  # at rest in the design now in use
            self._outputs(new)


def _initial_state(system: LeafSystem | None) -> np.ndarray:
    if system is None:
        return np.zeros(0)
    return system.CreateDefaultContext().get_discrete_state_vector().CopyToVector()
