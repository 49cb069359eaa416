"""The control sample of ``drake-aob run`` in one system: watchdog, tool tip, supervisor, AOB,
feed-forward, operational-space law and the driver's gravity, one Python callback a cycle.

In the composed controller station (``simulate``'s) each of those is a LeafSystem of its own,
and a 1 ms cycle of ``run`` crosses between C++ and Python some fifteen times (each crossing
costs tens of microseconds on a slow machine, more than most of the arithmetic it wraps).
:class:`ControllerCycle` runs the same sample in one discrete update: the arm's terms from
the plant, then one call of the compiled sample
(:func:`~drake_aob.kernels.sample.control_sample`), which runs the same kernels the composed
systems' updates run, on the values they would read from each other's ports, in the order a
Drake update gives them. ``run``'s loop (:mod:`drake_aob.hardware.sample_loop`) makes the
same sample without a Diagram, the arm's terms from the arm kernel, all in one compiled call
(:class:`CompiledSample`). The systems themselves (their parameters, their initial states) are
the controller station's own, made by :func:`~drake_aob.scenarios.stations.make_controller_parts`
as ``simulate`` makes them and taken by key before they are wired into any Diagram. Tests hold
the two to the same commands and the cycle to the reference recorded before the kernels.

It runs the controllers whose per-sample work is all in those systems: the AOB (``aob``,
``aob_elastic``) and the periodic AOB (``aob_periodic``, ``aob_feedforward`` and its
variants) with or without the feed-forward, no on-line estimator
(:func:`fused_cycle_supported`). The periodic AOB runs on rates the robot's side knows
(:func:`known_rates`: the scenario's constants, the ventilator's setting and a constant heart
rate), which take the place of its rate sources; its per-sample re-tune is the periodic
kernels' (:func:`~drake_aob.kernels.periodic.periodic_step`, as in ``simulate``) and the
choice of the design whose Kalman gain is in use stays in Python, as in the compiled station
(:meth:`~drake_aob.systems.aob_controller.AobForceController_.retuned_rates`,
:meth:`~drake_aob.systems.aob_controller.AobForceController_.step_parameters`): with constant
rates the gain's rates never drift, so that design is the one made at start
(:meth:`CompiledSample.initial_state` looks it up before the first sample). The lockstep
Diagram composes the others as ``simulate`` does, and ``run`` refuses them.
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from drake_aob.errors import InvalidParameterError, require_finite_signals
from drake_aob.hardware.messages import READING_SIZE
from drake_aob.hardware.watchdog import LinkWatchdog
from drake_aob.kernels import periodic as periodic_kernel
from drake_aob.kernels import sample as kernel
from drake_aob.kernels.arm import ArmKernel
from drake_aob.scenarios.models import rhythm_sources, surface_motion
from drake_aob.scenarios.scenario import Scenario
from drake_aob.scenarios.sections import KnownRates, PeriodicAob
from drake_aob.scenarios.stations import ControllerParts
from drake_aob.systems.arm import TOOL_TIP_FRAME
from drake_aob.systems.safety_supervisor import SafetySupervisor

#: The controller station's systems the cycle runs (by key of
#: :attr:`~drake_aob.scenarios.stations.ControllerParts.systems`).
FUSED_SYSTEMS = frozenset({"osc", "controller", "aob", "supervisor", "feedforward"})
#: The periodic AOB's rate source the cycle replaces by :func:`known_rates` (a constant).
KNOWN_RATE_SYSTEMS = frozenset({"heart_rate_source"})


def known_rates(scenario: Scenario) -> np.ndarray | None:
    """The periodic AOB's rates ``[respiration, heart]`` (Hz, the order of
    :data:`~drake_aob.design.periodic.RATE_SOURCES`) where the robot's side knows them: known
    rates (``rates: !Known``, the default) that are constants (``--respiration-rate``,
    ``--heart-rate``, a breathing motion's frequency with the heart's nominal 1 Hz, a static
    surface's nominal rates). None for another controller, and for rates that need a signal
    the robot does not send: an ECG, a recording's rate columns, the rate tracker, the blind
    estimator, the synthetic heart's true rate."""
    controller = scenario.controller
    if not (isinstance(controller.law, PeriodicAob) and isinstance(controller.rates, KnownRates)):
        return None
    known = rhythm_sources(scenario, surface_motion(scenario))
    if not (isinstance(known.respiration, float) and isinstance(known.heart, float)):
        return None
    return np.array([known.respiration, known.heart])


def fused_cycle_supported(parts: ControllerParts, rates: np.ndarray | None = None) -> bool:
    """Whether :class:`ControllerCycle` runs the sample of these controller station's parts: a
    supervised AOB, with or without the feed-forward, nothing else (no estimator, no
    re-design), periodic only on known constant ``rates`` (:func:`known_rates`), which stand
    for its rate source."""
    aob = parts.systems.get("aob")
    periodic = aob is not None and aob.retune is not None
    return (
        aob is not None
        and "supervisor" in parts.systems
        and set(parts.systems) <= FUSED_SYSTEMS | (KNOWN_RATE_SYSTEMS if periodic else set())
        and aob.redesign is None
        and (not periodic or rates is not None)
    )


class CompiledSample:
    """The fused control sample: the controller station's systems' parameters and initial
    states as flat arrays, and the arm's terms at each sample, from the arm kernel or from the
    plant.

    With ``compiled_arm`` (``run``'s loop) :meth:`__call__` is one call of
    :func:`~drake_aob.kernels.sample.arm_control_sample`: the arm kernel's parameters read
    from ``arm_model`` once (:class:`~drake_aob.kernels.arm.ArmKernel`), then from the arm
    state and the readings to the command, no MultibodyPlant call. Without, the terms come
    from the law's plant (Drake's calls) and the rest is
    :func:`~drake_aob.kernels.sample.control_sample`: the terms to Drake's own bits, so that a
    Diagram that runs it (the lockstep loop, whose composed twin computes with the plant)
    reproduces the composed systems' supervisor states exactly; the arm kernel agrees with
    the plant to rounding (1e-12), which a closed loop carries on. The systems' states lie
    side by side in one vector (:attr:`slices`, by name: "watchdog", "supervisor", "aob",
    "feedforward", "law").

    Args:
        parts: the controller station's parts whose systems' steps the sample runs (see
            :func:`fused_cycle_supported`; in no Diagram).
        watchdog: the link watchdog whose step it runs.
        arm_model: the plant the law computes with (the kernel's parameters come from it).
        rates: a periodic AOB's rates ``[respiration, heart]`` (Hz, constant:
            :func:`known_rates`); None for another AOB.
        compiled_arm: the arm's terms from the arm kernel (True) or the plant.

    Raises:
        InvalidParameterError: ``parts`` is not one the sample runs, or the arm has a joint,
            constraint or force element the arm kernel does not model (named).
    """

    def __init__(
        self,
        parts: ControllerParts,
        watchdog: LinkWatchdog,
        arm_model: MultibodyPlant,
        *,
        rates: np.ndarray | None = None,
        compiled_arm: bool = True,
    ):
        if not fused_cycle_supported(parts, rates):
            raise InvalidParameterError(
                "controller systems",
                sorted(parts.systems),
                f"a supervised AOB without estimator, within {sorted(FUSED_SYSTEMS)}, periodic "
                "on known constant rates",
            )
        self.parts, self.watchdog = parts, watchdog
        systems = parts.systems
        self.supervisor = systems["supervisor"]
        self.aob = systems["aob"]
        self.law = systems["osc"]
        feedforward = systems.get("feedforward")
        self.num_joints = n = arm_model.num_velocities()
        self.parameters = (
            self.supervisor.parameters,
            self.aob.parameters,
            np.zeros(0) if feedforward is None else feedforward.design.parameters,
        )
        parts = {
            "watchdog": _initial_state(watchdog),
            "supervisor": _initial_state(self.supervisor),
            "aob": _initial_state(self.aob),
            "feedforward": (
                np.zeros(0) if feedforward is None else feedforward.design.initial_state()
            ),
            "law": _initial_state(self.law),
        }
        self.slices, begin = {}, 0
        for name, value in parts.items():
            self.slices[name] = slice(begin, begin + value.size)
            begin += value.size
        self.layout = np.array([part.start for part in self.slices.values()] + [begin])
        #: The systems' states before the first sample (the law's: see :meth:`initial_state`).
        self.default_state = np.concatenate(list(parts.values()))
        #: Whether the AOB is periodic (re-tuned to the constant ``rates``).
        self.periodic = self.aob.retune is not None
        self._periodic_parameters = np.zeros(0)
        # The rate inputs, then the gain's rates and the boost's end (periodic_step's rates).
        self._rates = np.zeros(0)
        if self.periodic:
            self._periodic_parameters = self.aob.retune_parameters
            self._rates = np.zeros(periodic_kernel.NUM_RATES + periodic_kernel.NUM_RETUNED)
            self._rates[: periodic_kernel.NUM_RATES] = rates
        supervisor_parameters, aob_parameters, feedforward_parameters = self.parameters
        self._head = (watchdog.stale_after, supervisor_parameters, aob_parameters)
        self._fixed = (feedforward_parameters, self.law.parameters, self.layout)
        #: The arm kernel (None: the terms come from the plant).
        self.arm = None
        if compiled_arm:
            self.arm = arm = ArmKernel(arm_model, TOOL_TIP_FRAME)
            self._arm = (
                *arm.parameters,
                *(arm.R_WE, arm.p_WoEo_W, arm.V_WE, arm.J_WE, arm.Jdot_v, arm.M, arm.tau_bias),
                arm.tau_g,
                np.empty((3, n)),
                np.empty(3),
            )

    def initial_state(self, arm_state: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(state, command)``: the systems' states that start the law at ``arm_state``, off
        the tissue (no force), and the command (N m) that holds it there."""
        state = self.default_state.copy()
        state[self.slices["law"]] = self.law.initial_state(arm_state, 0.0)
        # initial_state computed the law at arm_state: its kinematics hold it for the gravity.
        command = np.empty(self.num_joints)
        kernel.command_torque(*self.parameters, self.layout, state, self.law.gravity(), command)
        if self.periodic:
            # The design of the gain at start (cached): not looked up inside the first sample.
            self._step_parameters(state, 0.0)
        return state, command

    def _step_parameters(self, state: np.ndarray, now: float) -> np.ndarray:
        """A periodic AOB's step parameters at ``now`` (s) from the systems' ``state``: the
        re-tune check's rates into ``_rates``, and the design of the gain in use (Python, as
        the composed AOB and the compiled station choose it; cached)."""
        aob = state[self.slices["aob"]]
        self.aob.retuned_rates(now, aob, self._rates)
        return self.aob.step_parameters(aob, now, self._rates)

    def __call__(
        self,
        state: np.ndarray,
        now: float,
        arm_state: np.ndarray,
        status_stamp: float,
        force_reading: float,
        force_stamp: float,
        shutdown: float,
        desired_force: float,
        new_state: np.ndarray,
        tool_tip: np.ndarray,
        command: np.ndarray,
    ) -> None:
        """One sample at ``now`` (s; :func:`~drake_aob.kernels.sample.control_sample`'s
        arguments, float64 C-contiguous arrays): the states after it into ``new_state``, the
        tool tip ``[p_WoEo_W; v_WEo_W]`` (m, m/s) into ``tool_tip``, the command (N m) into
        ``command``.

        Raises:
            InvalidParameterError: a non-finite desired force, or a singular pose (the law's
                own error, which names it).
        """
        if not math.isfinite(desired_force):
            require_finite_signals(now, desired_force=desired_force)
        inputs = (
            state,
            now,
            arm_state,
            status_stamp,
            force_reading,
            force_stamp,
            shutdown,
            desired_force,
        )
        outputs = (new_state, tool_tip, command)
        aob_parameters = self._head[-1]
        step_parameters = self._step_parameters(state, now) if self.periodic else aob_parameters
        fixed = (*self._head, self._periodic_parameters, step_parameters, self._rates, *self._fixed)
        if self.arm is not None:
            held = kernel.arm_control_sample(*fixed, *self._arm, *inputs, *outputs)
        else:
            held = kernel.control_sample(
                *fixed, *inputs[:-1], desired_force, *self._plant_terms(arm_state), *outputs
            )
        if not held:
            self.law.held_law(arm_state, 0.0)  # the law's own error, which names the pose

    def _plant_terms(self, arm_state: np.ndarray) -> tuple:
        """``(R_WE, p_WoEo_W, J, Jdot_v, M, tau_bias, tau_g)`` at ``arm_state`` from the law's
        plant (the 3-DOF law's translational J and Jdot_v, and no R_WE, which it does not
        read)."""
        law = self.law
        terms = law.kinematic_terms(arm_state)
        if len(terms) == 5:
            terms = (_NO_ROTATION, *terms)
        return (*terms, law.gravity())

    def control(self, state: np.ndarray) -> float:
        """The AOB's control u (m/s^2) of the systems' ``state``."""
        return self.aob.control(state[self.slices["aob"]])

    def active_state(self, state: np.ndarray) -> float:
        """The AOB's active state H_d d_hat (m/s^2) of the systems' ``state``."""
        return self.aob.active_state(state[self.slices["aob"]].copy())

    def link_status(self, state: np.ndarray) -> list[float]:
        """The watchdog's ``link_status`` of the systems' ``state``."""
        return LinkWatchdog.status_of(state[self.slices["watchdog"]])

    def supervisor_status(self, state: np.ndarray) -> list[float]:
        """The supervisor's ``status`` [mode; last fault] of the systems' ``state``."""
        return SafetySupervisor.status_of(state[self.slices["supervisor"]])


class ControllerCycle(LeafSystem):
    """The control sample of ``run``'s controller side, in one discrete update (one call of
    :class:`CompiledSample`).

    Input ports:   arm_state [q; v] (rad, rad/s, the status's), status_time (s, its stamp),
                   force_torque_reading (abstract: BasicVector [fz (N); timestamp (s)]),
                   shutdown (1: retract and stop), desired_force r (N)
    Output ports:  joint_torque (N m, the command: the law's torque less the driver's gravity
                   compensation), tool_tip_state [p_WoEo_W; v_WEo_W] (m, m/s, at the sample),
                   link_status (the watchdog's), supervisor_status [mode; last fault],
                   control u (m/s^2, the AOB's), active_state (m/s^2, the AOB's H_d d_hat)
    State:         three discrete groups, updated every ``sample_period``: the systems'
                   states side by side (the watchdog's, the supervisor's, the AOB's, the
                   feed-forward's (none without), the law's held state; :meth:`state_of`),
                   the tool tip, the command torque

    Args:
        parts: the controller station's parts whose systems' steps the cycle runs (see
            :func:`fused_cycle_supported`; in no Diagram).
        watchdog: the link watchdog whose step the cycle runs (not in a Diagram).
        arm_model: the plant the law computes with (the arm's terms: Drake's calls on it;
            see :class:`CompiledSample` for why not the arm kernel here).
        rates: a periodic AOB's constant rates (Hz; :func:`known_rates`), None for another.
    """

    def __init__(
        self,
        parts: ControllerParts,
        watchdog: LinkWatchdog,
        arm_model: MultibodyPlant,
        rates: np.ndarray | None = None,
    ):
        super().__init__()
        self.sample = sample = CompiledSample(
            parts, watchdog, arm_model, rates=rates, compiled_arm=False
        )
        self.watchdog = watchdog
        self.supervisor, self.aob, self.law = sample.supervisor, sample.aob, sample.law
        self.sample_period = T = watchdog.sample_period
        self._num_joints = n = arm_model.num_velocities()
        self._arm_state = self.DeclareVectorInputPort("arm_state", 2 * n)
        self._status_time = self.DeclareVectorInputPort("status_time", 1)
        self._reading = self.DeclareAbstractInputPort(
            "force_torque_reading", AbstractValue.Make(BasicVector(READING_SIZE))
        )
        self._shutdown = self.DeclareVectorInputPort("shutdown", 1)
        self._desired_force = self.DeclareVectorInputPort("desired_force", 1)
        # The systems' states side by side in one group (one read and one write a sample),
        # each at its slice; the tool tip and the command in groups of their own, which state
        # output ports copy out in C++: no Python callback where the command leaves.
        self._work = self.DeclareDiscreteState(sample.default_state)
        self._tool_tip = self.DeclareDiscreteState(6)
        self._command_group = self.DeclareDiscreteState(n)
        self.DeclarePeriodicDiscreteUpdateEvent(T, 0.0, self._update)
        self.DeclareStateOutputPort("joint_torque", self._command_group)
        self.DeclareStateOutputPort("tool_tip_state", self._tool_tip)
        state = {self.xd_ticket()}
        for name, size, calc in (
            ("link_status", 4, self.link_status),
            ("supervisor_status", 2, self.supervisor_status),
            ("control", 1, lambda context: [sample.control(self._work_of(context))]),
            ("active_state", 1, lambda context: [sample.active_state(self._work_of(context))]),
        ):
            self.DeclareVectorOutputPort(
                name,
                size,
                lambda context, output, calc=calc: output.SetFromVector(calc(context)),
                prerequisites_of_calc=state,
            )

    def _work_of(self, context: Context) -> np.ndarray:
        return context.get_discrete_state(self._work).get_value()

    def state_of(self, context: Context, name: str) -> np.ndarray:
        """The state of one of the systems ("watchdog", "supervisor", "aob", "feedforward",
        "law") in this system's ``context`` (a view)."""
        return self._work_of(context)[self.sample.slices[name]]

    def link_status(self, context: Context) -> list[float]:
        """The watchdog's ``link_status`` in this system's ``context``, from the state."""
        return self.sample.link_status(self._work_of(context))

    def supervisor_status(self, context: Context) -> list[float]:
        """The supervisor's ``status`` [mode; last fault] in this system's ``context``."""
        return self.sample.supervisor_status(self._work_of(context))

    def set_initial_conditions(self, context: Context, arm_state: np.ndarray) -> None:
        """Start the law at ``arm_state``, off the tissue (no force), and the command at the
        torque it holds there."""
        state, command = self.sample.initial_state(arm_state)
        context.get_mutable_discrete_state(self._work).SetFromVector(state)
        context.get_mutable_discrete_state(self._command_group).SetFromVector(command)

    def _update(self, context: Context, discrete_state) -> None:
        reading = self._reading.Eval(context)
        self.sample(
            context.get_discrete_state(self._work).CopyToVector(),
            context.get_time(),
            self._arm_state.Eval(context),
            self._status_time.Eval(context)[0],
            reading.GetAtIndex(0),
            reading.GetAtIndex(1),
            self._shutdown.Eval(context)[0],
            self._desired_force.Eval(context)[0],
            discrete_state.get_mutable_vector(self._work).get_mutable_value(),
            discrete_state.get_mutable_vector(self._tool_tip).get_mutable_value(),
            discrete_state.get_mutable_vector(self._command_group).get_mutable_value(),
        )


#: The 3-DOF law's stand-in for the tool frame's orientation, which it does not read.
_NO_ROTATION = np.eye(3)


def _initial_state(system: LeafSystem) -> np.ndarray:
    return system.CreateDefaultContext().get_discrete_state_vector().CopyToVector()
