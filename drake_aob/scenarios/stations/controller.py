"""The controller station: the operational-space law, the force controller with its reference,
supervisor, feed-forward, estimators and rate sources, as one Diagram with named ports.

Ports of the station's Diagram (``controller_station``)::

    arm_state --> operational-space law --joint_torque--> (N m, the arm's actuation)
    measured_force --> [SafetySupervisor --safe_force-->] law, force controller, estimators
    tool_tip_state --> supervisor, feed-forward, estimators, impedance law (what reads it)
    desired force (a source, or the input ``desired_force``) --> reference filter -->
        force controller (Aob | PeriodicAob | ElasticAob | Pi | Impedance) --control-->
        [+ feed-forward] --> [supervisor -->] law's force_command
    rate sources (known, true, tracked, estimated) --> periodic AOB
    estimator --stiffness_estimate--> AOB (re-design for beta), or
    estimator --tissue_estimate--> TissueAdaptationSystem --tissue_in_use--> AOB, feed-forward

Inputs are the plant station's split outputs by name
(:data:`~drake_aob.scenarios.stations.plant.SPLIT_OUTPUTS`; an input nothing reads is not there:
``tool_tip_state`` of an unsupervised AOB), ``surface_normal`` on a redundant arm's law, and
``desired_force`` (N) when the station takes it from outside (a tele-operation master); outputs
are ``joint_torque`` and what the logs read, under the log's name: ``applied_command``,
``orientation_error`` and ``null_space_drift`` (redundant arm), ``control``, ``active_state``,
``state_estimate`` (AOB), ``supervisor_status``, ``stiffness_estimate``, ``stiffness_variance``,
``tissue_estimate``, ``excitation``, ``normalised_innovation``, ``estimate_spread``,
``tissue_in_use``, ``adaptation_status``, ``feedforward``, ``surface_estimate``,
``respiration_rate``, ``heart_rate``, ``rhythms_locked``: those of its systems.

The systems are made by :func:`make_controller_parts` (one applier per section, each variant
dispatched once) and wired into the Diagram only by :meth:`ControllerParts.build`: a fused
control sample takes :attr:`ControllerParts.systems` by key and runs their steps in one system
instead (:mod:`drake_aob.hardware.cycle`). The station's port names are
``parts.station.inputs`` and ``parts.station.outputs``: a system with those ports stands in for
the station behind the same names.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, Diagram, OutputPort
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    FirstOrderLowPassFilter,
    Multiplexer,
)

from drake_aob.design.active_observer import ActiveObserverDesign
from drake_aob.design.adaptation import (
    AdaptedDesigns,
    EstimateGate,
    TissueAdaptation,
    converged_relative_std,
)
from drake_aob.design.loop_transfer import ForceController
from drake_aob.design.safety import SafetyLimits
from drake_aob.design.stiffness_estimation import StiffnessEstimator
from drake_aob.design.viscoelastic_estimation import PARAMETERS, ViscoelasticEstimator
from drake_aob.errors import InvalidParameterError
from drake_aob.motion import SurfaceMotion
from drake_aob.robots import arm_model as named_arm_model
from drake_aob.scenarios.models import (
    controller_design,
    estimator_frequencies,
    feedforward_design,
    initial_contact,
    initial_rates,
    is_default_surface,
    reference_time_constant,
    rhythm_sources,
    simulated_tissue,
    surface_motion,
)
from drake_aob.scenarios.scenario import Scenario
from drake_aob.scenarios.sections import (
    ADAPTED_PARAMETERS,
    AOB_LAWS,
    EstimatedRates,
    Impedance,
    Off,
    PeriodicAob,
    Pi,
    TrackedRates,
    TrueRates,
)
from drake_aob.scenarios.stations.station import StationBuilder
from drake_aob.systems.aob_controller import AobForceController, RedesignPolicy, RetunePolicy
from drake_aob.systems.arm import start_pose
from drake_aob.systems.baseline_controllers import ImpedanceForceController, PiForceController
from drake_aob.systems.compiled_controller import (
    CompiledController,
    compiled_controller_supported,
    input_names,
    input_sizes,
)
from drake_aob.systems.motion_feedforward import SurfaceMotionFeedforward
from drake_aob.systems.operational_space import operational_space_law
from drake_aob.systems.rates import (
    EcgHeartRate,
    RateEstimatorSystem,
    RateTrackerSystem,
    RecordedRate,
    TrueHeartRate,
)
from drake_aob.systems.safety_supervisor import SafetySupervisor
from drake_aob.systems.signals import SignedSum
from drake_aob.systems.stiffness_estimator import StiffnessEstimatorSystem
from drake_aob.systems.tissue_adaptation import TissueAdaptationSystem
from drake_aob.systems.viscoelastic_estimator import ViscoelasticEstimatorSystem

#: A signal a system reads: an output port inside the station, or a station input by name.
Source = OutputPort | str


@dataclass
class ControllerStation:
    """The controller station's Diagram and its parts.

    Attributes:
        diagram: the station (ports: the module docstring).
        systems: its subsystems by key ("osc", and "controller", "aob", "supervisor",
            "estimator", "adaptation", "feedforward", "rate_estimator", "rate_tracker",
            "surface_estimator",
            "heart_rate_source" when present).
        design: the controller design, or None with the controller off.
    """

    diagram: Diagram
    systems: dict[str, Any]
    design: ForceController | None

    def set_initial_conditions(
        self, context: Context, arm_state: np.ndarray, initial_force: float
    ) -> None:
        """Start the law's held torque from ``arm_state`` and the force (N) at t = 0
        (``context``: the root context of a Diagram that holds the station)."""
        compiled = self.systems.get("compiled_controller")
        if compiled is not None:
            compiled.set_initial_conditions(
                compiled.GetMyMutableContextFromRoot(context), arm_state, initial_force
            )
            return
        osc = self.systems["osc"]
        osc.GetMyMutableContextFromRoot(context).SetDiscreteState(
            osc.initial_state(arm_state, initial_force)
        )


@dataclass
class ControllerParts:
    """The controller station's systems, made and connected but not yet a Diagram.

    Attributes:
        station: the systems, their connections and the station's ports.
        design: the controller design, or None with the controller off.
    """

    station: StationBuilder
    design: ForceController | None

    @property
    def systems(self) -> dict[str, Any]:
        """The systems by key (see :class:`ControllerStation`)."""
        return self.station.systems

    def build(self) -> ControllerStation:
        """The station's Diagram."""
        return ControllerStation(self.station.build(), self.station.systems, self.design)


def make_controller_station(
    scenario: Scenario, arm_model: MultibodyPlant, *, composed: bool = False, **options
) -> ControllerStation:
    """The scenario's controller station (``options``: :func:`make_controller_parts`'s).

    The one choice between the two stations: the compiled station
    (:func:`compiled_controller_station`, one system a sample) where it runs the controller,
    ``scenario.implementation`` is ``"compiled"`` and not ``composed``; else the composed
    station (its systems wired by :meth:`ControllerParts.build`), the reference the compiled
    one is tested against and the one Drake's linearisation runs.
    """
    parts = make_controller_parts(scenario, arm_model, **options)
    if composed or scenario.implementation != "compiled":
        return parts.build()
    compiled = compiled_controller_station(parts, scenario, arm_model, options)
    return parts.build() if compiled is None else compiled


def compiled_controller_station(
    parts: ControllerParts,
    scenario: Scenario,
    arm_model: MultibodyPlant,
    options: dict[str, Any],
) -> ControllerStation | None:
    """The controller station of ``parts`` as a :class:`~drake_aob.systems.compiled_controller.
    CompiledController` behind the composed station's port names (its reference, in Drake's
    C++ systems, ahead; its signals split by name), or None where it does not run them:
    controllers other than a supervised AOB
    (:func:`~drake_aob.systems.compiled_controller.compiled_controller_supported`), a 3-D
    surface (whose normal the redundant law follows), an arm the arm kernel does not model."""
    if not (compiled_controller_supported(parts.systems) and is_default_surface(scenario)):
        return None
    try:
        system = CompiledController(parts.systems, arm_model)
    except InvalidParameterError:
        return None  # a joint, constraint or force element the arm kernel does not model
    station = StationBuilder("controller_station")
    station.add("compiled_controller", "compiled_controller", system)
    inputs = station.add(
        None, "controller_inputs", Multiplexer(input_sizes(system.num_joints, system.periodic))
    )
    outputs = list(system.outputs.items())
    split = station.add(
        None, "controller_outputs", Demultiplexer([part.stop - part.start for _, part in outputs])
    )
    station.connect(system.GetOutputPort("state"), split.get_input_port())
    signals = {name: split.get_output_port(index) for index, (name, _) in enumerate(outputs)}
    sources: dict[str, Source] = {
        "desired_force": _apply_reference(
            station, scenario, options.get("desired_force_input", False)
        )
    }
    if system.periodic:
        # The rate sources, as the composed station has them: their own systems (the
        # tracker on the feed-forward's surface estimate, an output of the sample's state).
        motion = options.get("motion")
        motion = surface_motion(scenario) if motion is None else motion
        rates = _rate_ports(
            station,
            scenario,
            motion,
            system.GetOutputPort("safe_force"),
            system.aob,
            signals["applied_command"],
            signals.get("surface_estimate"),
        )
        sources.update(rates)
        for name, port in rates.items():
            station.export(name, port)
    for index, name in enumerate(input_names(system.periodic)):
        station.connect(sources.get(name, name), inputs.get_input_port(index))
    station.connect(inputs.get_output_port(), system.get_input_port())
    for name, port in signals.items():
        if name != "systems":
            station.export(name, port)
    return ControllerStation(station.build(), {**parts.systems, **station.systems}, parts.design)


def make_controller_parts(
    scenario: Scenario,
    arm_model: MultibodyPlant,
    *,
    motion: SurfaceMotion | None = None,
    supervised: bool | None = None,
    posture: np.ndarray | None = None,
    approach: bool = False,
    noise_free_reading: bool = False,
    desired_force_input: bool = False,
) -> ControllerParts:
    """The scenario's controller station's systems (the scenario validated by the caller).

    Args:
        scenario: the scenario.
        arm_model: the finalized arm plant the law computes with (it is not wired).
        motion: the surface motion whose rates the controller may know (default: the
            scenario's).
        supervised: the safety supervisor on (default ``scenario.safety.enabled``).
        posture: the joint positions the redundant arm's null-space task holds, rad (default:
            the scenario's start pose; unused on the 3-DOF arm).
        approach: the supervisor approaches the tissue and engages at contact (a robot that
            starts off the tissue) instead of engaged from the start (the scenarios' tool
            touching the unloaded tissue).
        noise_free_reading: the reading is a simulated sensor's without noise: the supervisor
            runs no stale test (a settled loop repeats such a reading exactly; on a real
            sensor, whose reading always carries noise, an exact repeat is a stuck sensor).
        desired_force_input: the desired force (N) is the station's input ``desired_force``
            instead of the scenario's constant.
    """
    law = scenario.controller.law
    motion = surface_motion(scenario) if motion is None else motion
    design = None if isinstance(law, Off) else controller_design(scenario, motion)
    _, p_WoEo_W = initial_contact(scenario, simulated_tissue(scenario))
    if posture is None:
        model = named_arm_model(scenario.arm.model, scenario.arm.tool_frame)
        posture = start_pose(arm_model, model, p_WoEo_W)
    station = StationBuilder("controller_station")
    osc = _apply_operational_space_law(station, scenario, arm_model, p_WoEo_W, posture, design)
    supervised = scenario.safety.enabled if supervised is None else supervised
    force: Source = "measured_force"  # what every consumer of the force reads
    if design is not None and supervised:
        force = _apply_supervisor(station, scenario, approach, noise_free_reading)
    station.connect(force, osc.GetInputPort("measured_force"))
    if design is None:
        hold = station.add(None, "no_force_command", ConstantVectorSource([0.0]))
        station.connect(hold.get_output_port(), osc.GetInputPort("force_command"))
    else:
        desired = _apply_reference(station, scenario, desired_force_input)
        designs = adaptation_designs(scenario, design)
        controller = _apply_force_controller(station, scenario, design, p_WoEo_W[2], designs)
        station.connect(force, controller.GetInputPort("measured_force"))
        station.connect(desired, controller.GetInputPort("desired_force"))
        _apply_command(station, scenario, force, designs)
        if isinstance(law, PeriodicAob):
            _apply_rates(station, scenario, motion, force)
        if scenario.estimator.enabled:
            _apply_estimator(station, scenario, design, motion, force, p_WoEo_W[2], designs)
    _export(station)
    return ControllerParts(station, design)


def _apply_operational_space_law(
    station: StationBuilder,
    scenario: Scenario,
    arm_model: MultibodyPlant,
    p_WoEo_W: np.ndarray,
    posture: np.ndarray,
    design: ForceController | None,
) -> Any:
    """The operational-space law (``osc``): the force axis under force control, or held in
    position with the controller off."""
    arm = scenario.arm
    osc = station.add(
        "osc",
        "operational_space_law",
        operational_space_law(
            arm_model,
            scenario.controller.velocity_gain,
            p_WoEo_W,
            posture,
            position_gain=arm.position_gain,
            damping_gain=arm.damping_gain,
            axis_mode="position" if design is None else "force",
            update_period=scenario.sample_period,
            command_limit=arm.command_limit or math.inf,
        ),
    )
    station.connect("arm_state", osc.GetInputPort("arm_state"))
    if osc.HasInputPort("surface_normal"):
        # On a 3-D surface the redundant arm's law turns the probe onto the local normal.
        station.connect("surface_normal", osc.GetInputPort("surface_normal"))
    return osc


def _apply_supervisor(
    station: StationBuilder, scenario: Scenario, approach: bool, noise_free_reading: bool
) -> OutputPort:
    """The safety supervisor (``supervisor``) on the reading; its safe force, which every
    consumer of the force reads."""
    safety = scenario.safety
    limits = SafetyLimits(
        force_limit=safety.force_limit,
        force_rate_limit=safety.force_rate_limit,
        innovation_limit=safety.innovation_limit,
        retract_speed=safety.retract_speed,
        approach_speed=safety.approach_speed,
        stale_samples=None if noise_free_reading else SafetyLimits.stale_samples,
    )
    # The controlled run starts touching the unloaded tissue: the controller makes the first
    # contact, as unsupervised, so that a normal run is the same with the supervisor.
    supervisor = station.add(
        "supervisor",
        "safety_supervisor",
        SafetySupervisor(
            limits,
            scenario.controller.velocity_gain,
            scenario.sample_period,
            start_engaged=not approach,
        ),
    )
    station.connect("measured_force", supervisor.GetInputPort("measured_force"))
    station.connect("tool_tip_state", supervisor.GetInputPort("tool_tip_state"))
    return supervisor.GetOutputPort("safe_force")


def _apply_reference(station: StationBuilder, scenario: Scenario, external: bool) -> Source:
    """The controller's reference: the desired force (N), the scenario's or the station's
    input, through the reference filter when its time constant is positive
    (:func:`~drake_aob.scenarios.models.reference_time_constant`)."""
    desired: Source = "desired_force"
    if not external:
        source = ConstantVectorSource([scenario.controller.desired_force])
        desired = station.add(None, "desired_force", source).get_output_port()
    time_constant = reference_time_constant(scenario)
    if time_constant > 0.0:
        shaped = station.add(None, "reference_filter", FirstOrderLowPassFilter(time_constant))
        station.connect(desired, shaped.get_input_port())
        desired = shaped.get_output_port()
    return desired


def reference_station(scenario: Scenario) -> StationBuilder:
    """The controller's reference alone (output ``desired_force``, N), for a fused control
    sample that stands in for the rest of the station."""
    station = StationBuilder("reference")
    station.export("desired_force", _apply_reference(station, scenario, external=False))
    return station


def adaptation_designs(scenario: Scenario, design: ForceController | None) -> AdaptedDesigns | None:
    """The designs the adaptation shares with the AOB and the feed-forward
    (``estimator.adapt``), or None: the policy on the scenario's design and feed-forward."""
    estimator = scenario.estimator
    if not (estimator.enabled and estimator.adapt and isinstance(design, ActiveObserverDesign)):
        return None
    feedforward = feedforward_design(scenario) if scenario.controller.feedforward.enabled else None
    policy = TissueAdaptation.of(design, feedforward, tolerance=estimator.adapt_tolerance)
    return AdaptedDesigns(policy, feedforward)


def _apply_force_controller(
    station: StationBuilder,
    scenario: Scenario,
    design: ForceController,
    start_height: float,
    designs: AdaptedDesigns | None,
) -> Any:
    """The force controller of the law (``controller``; ``aob`` too for an AOB), switched by
    the adaptation's ``designs`` when there are any."""
    law = scenario.controller.law
    if isinstance(law, AOB_LAWS):
        estimator = scenario.estimator
        redesign = None
        if estimator.enabled and designs is None:
            redesign = RedesignPolicy(estimator.redesign_period, estimator.redesign_deadband)
        retune = None
        if isinstance(law, PeriodicAob):
            retune = RetunePolicy(law.retune_period, law.gain_tolerance)
        system = AobForceController(
            design,
            redesign,
            retune,
            anti_windup=True,
            supervised="supervisor" in station.systems,
            adaptation=designs,
        )
        controller = station.add("aob", "aob_controller", system)
    elif isinstance(law, Pi):
        controller = station.add(None, "pi_controller", PiForceController(design, anti_windup=True))
    elif isinstance(law, Impedance):
        controller = station.add(
            None, "impedance_controller", ImpedanceForceController(design, start_height)
        )
        station.connect("tool_tip_state", controller.GetInputPort("tool_tip_state"))
    return station.register("controller", controller)


def _apply_command(
    station: StationBuilder, scenario: Scenario, force: Source, designs: AdaptedDesigns | None
) -> None:
    """The control applied: the controller's, plus the surface-motion feed-forward
    (``feedforward``), through the supervisor to the law; what the axis applied back to the
    controller (its anti-windup), less the feed-forward."""
    systems, connect = station.systems, station.connect
    controller, osc, supervisor = systems["controller"], systems["osc"], systems.get("supervisor")
    applied = controller.GetOutputPort("control")
    feedforward = None
    if scenario.controller.feedforward.enabled:
        feedforward = _apply_feedforward(station, scenario, "feedforward", force, designs)
        total = station.add(None, "applied_control", SignedSum([1, 1]))
        connect(applied, total.get_input_port(0))
        connect(feedforward.GetOutputPort("feedforward"), total.get_input_port(1))
        applied = total.get_output_port()
    if supervisor is None:
        connect(applied, osc.GetInputPort("force_command"))
    else:
        connect(applied, supervisor.GetInputPort("command"))
        connect(supervisor.GetOutputPort("applied_command"), osc.GetInputPort("force_command"))
        if "aob" in systems:
            connect(
                controller.GetOutputPort("force_prediction"),
                supervisor.GetInputPort("force_prediction"),
            )
            connect(supervisor.GetOutputPort("in_contact"), controller.GetInputPort("in_contact"))
        else:
            unknown = station.add(None, "no_prediction", ConstantVectorSource([math.nan]))
            connect(unknown.get_output_port(), supervisor.GetInputPort("force_prediction"))
    # What the axis applied (after the clamp and any override): the rate estimator's control,
    # and, less the feed-forward, the controller's own (anti-windup).
    if controller.HasInputPort("applied_control"):
        own = osc.GetOutputPort("applied_command")
        if feedforward is not None:
            less = station.add(None, "applied_less_feedforward", SignedSum([1, -1]))
            connect(own, less.get_input_port(0))
            connect(feedforward.GetOutputPort("feedforward"), less.get_input_port(1))
            own = less.get_output_port()
        connect(own, controller.GetInputPort("applied_control"))


def _apply_feedforward(
    station: StationBuilder,
    scenario: Scenario,
    key: str,
    force: Source,
    designs: AdaptedDesigns | None = None,
) -> Any:
    """The feed-forward's surface-motion tracker on the force and the tool position: the
    feed-forward itself (``feedforward``; switched by the adaptation's ``designs`` when there
    are any), or the rate tracker's surface estimate alone (``surface_estimator``, its
    feed-forward unused: one arithmetic for the surface)."""
    name = {"feedforward": "motion_feedforward", "surface_estimator": "surface_estimator"}[key]
    if designs is None:
        system = SurfaceMotionFeedforward(feedforward_design(scenario))
    else:
        system = SurfaceMotionFeedforward(designs.initial.feedforward, designs)
    system = station.add(key, name, system)
    station.connect(force, system.GetInputPort("measured_force"))
    station.connect("tool_tip_state", system.GetInputPort("tool_tip_state"))
    return system


def _apply_rates(
    station: StationBuilder, scenario: Scenario, motion: SurfaceMotion, force: Source
) -> None:
    """The periodic AOB's respiration and heart rates, from the scenario's rate source; their
    ports become the station's outputs of the same names."""
    aob = station.systems["aob"]
    applied = station.systems["osc"].GetOutputPort("applied_command")
    ports = _rate_ports(station, scenario, motion, force, aob, applied)
    for name in ("respiration_rate", "heart_rate"):
        station.connect(ports[name], aob.GetInputPort(name))
    for name, port in ports.items():
        station.export(name, port)


def _rate_ports(
    station: StationBuilder,
    scenario: Scenario,
    motion: SurfaceMotion,
    force: Source,
    aob: AobForceController,
    applied: OutputPort,
    surface: OutputPort | None = None,
) -> dict[str, OutputPort]:
    """The scenario's rate source's systems; their outputs by name (``respiration_rate``,
    ``heart_rate``, Hz, and the tracker's ``rhythms_locked``). What they read: the safe
    ``force`` (N), the ``applied`` command (m/s^2) and the ``aob``'s plant (blind estimation),
    the ``surface`` estimate (the tracker; default: the station's feed-forward's, or a surface
    estimator's of its own on ``force``)."""
    source = scenario.controller.rates
    if isinstance(source, TrackedRates):
        return _apply_tracked_rates(station, scenario, motion, force, surface)
    if isinstance(source, EstimatedRates):
        return _apply_estimated_rates(station, scenario, motion, force, aob, applied)
    return _apply_known_rates(station, scenario, motion, isinstance(source, TrueRates))


def _apply_known_rates(
    station: StationBuilder, scenario: Scenario, motion: SurfaceMotion, true: bool
) -> dict[str, OutputPort]:
    """The ventilator and the ECG (or a recording's channels, or constants); with ``true`` the
    synthetic heart's own rate (``heart_rate_source``)."""
    known = rhythm_sources(scenario, motion)
    if isinstance(known.respiration, float):
        respiration = ConstantVectorSource([known.respiration])
    else:
        respiration = RecordedRate(known.respiration, known.period)
    respiration_port = station.add(None, "ventilator", respiration).get_output_port()
    if true:
        name, heart = "true_heart_rate", TrueHeartRate(motion)
    elif isinstance(known.heart, float):
        name, heart = "heart_rate_setting", ConstantVectorSource([known.heart])
    elif known.heart.r_peaks is not None:
        T = scenario.sample_period
        name, heart = "ecg", EcgHeartRate(known.heart, known.initial["respiration"], T)
    else:
        name, heart = "heart_rate_monitor", RecordedRate(known.heart.heart_rate, known.period)
    heart = station.add("heart_rate_source", name, heart)
    return {"respiration_rate": respiration_port, "heart_rate": heart.get_output_port()}


def _apply_tracked_rates(
    station: StationBuilder,
    scenario: Scenario,
    motion: SurfaceMotion,
    force: Source,
    surface: OutputPort | None = None,
) -> dict[str, OutputPort]:
    """The rate tracker (``rate_tracker``) on the ``surface`` estimate (default: the
    feed-forward's, or a surface estimator's of its own)."""
    prior = initial_rates(scenario, motion)
    if surface is None:
        estimator = station.systems.get("feedforward")
        if estimator is None:
            estimator = _apply_feedforward(station, scenario, "surface_estimator", force)
        surface = estimator.GetOutputPort("surface_estimate")
    tracker = station.add(
        "rate_tracker", "rate_tracker", RateTrackerSystem(prior["respiration"], prior["heart"])
    )
    station.connect(surface, tracker.GetInputPort("surface_estimate"))
    return {
        name: tracker.GetOutputPort(name)
        for name in ("respiration_rate", "heart_rate", "rhythms_locked")
    }


def _apply_estimated_rates(
    station: StationBuilder,
    scenario: Scenario,
    motion: SurfaceMotion,
    force: Source,
    aob: AobForceController,
    applied: OutputPort,
) -> dict[str, OutputPort]:
    """Blind rate estimation (``rate_estimator``) from the force and the ``applied`` control,
    on the ``aob``'s plant."""
    prior = initial_rates(scenario, motion)
    estimator = station.add(
        "rate_estimator",
        "rate_estimator",
        RateEstimatorSystem(
            aob.design.plant.discrete,
            prior["respiration"],
            prior["heart"],
            heart_harmonics=max(1, scenario.controller.law.heart_harmonics),
        ),
    )
    station.connect(force, estimator.GetInputPort("measured_force"))
    station.connect(applied, estimator.GetInputPort("control"))
    return {name: estimator.GetOutputPort(name) for name in ("respiration_rate", "heart_rate")}


def _apply_estimator(
    station: StationBuilder,
    scenario: Scenario,
    design: ForceController,
    motion: SurfaceMotion,
    force: Source,
    start_height: float,
    designs: AdaptedDesigns | None,
) -> None:
    """The on-line tissue estimator (``estimator``): beta alone, or alpha, beta and gamma; its
    stiffness estimate re-designs the AOB, or, with the adaptation's ``designs``, its tissue
    estimate goes to the adaptation (``adaptation``), whose tissue in use the AOB and the
    feed-forward run."""
    settings, nominal, T = scenario.estimator, design.plant.tissue, scenario.sample_period
    if settings.parameters == "all":
        system = ViscoelasticEstimatorSystem(
            ViscoelasticEstimator(
                nominal,
                T,
                settings.relative_process_variance,
                settings.measurement_variance,
                settings.initial_relative_std,
                estimator_frequencies(scenario, motion),
                excitation_window=settings.excitation_window,
                excitation_threshold=settings.excitation_threshold,
                # Adapting to part of the tissue, the estimator holds the rest.
                estimated=(
                    ADAPTED_PARAMETERS[settings.adapt_parameters]
                    if designs is not None
                    else PARAMETERS
                ),
            ),
            start_height,
        )
    else:
        system = StiffnessEstimatorSystem(
            StiffnessEstimator(
                nominal.alpha,
                nominal.gamma,
                T,
                settings.process_variance,
                settings.measurement_variance,
            ),
            nominal.beta,
            settings.initial_variance,
            start_height,
        )
    estimator = station.add("estimator", "stiffness_estimator", system)
    station.connect(force, estimator.GetInputPort("measured_force"))
    station.connect("tool_tip_state", estimator.GetInputPort("tool_tip_state"))
    if designs is None:
        station.connect(
            estimator.GetOutputPort("stiffness_estimate"),
            station.systems["aob"].GetInputPort("stiffness_estimate"),
        )
        return
    adaptation = station.add(
        "adaptation",
        "tissue_adaptation",
        TissueAdaptationSystem(
            designs,
            settings.adapt_period,
            ADAPTED_PARAMETERS[settings.adapt_parameters],
            estimate_gate(settings),
        ),
    )
    for port in ("tissue_estimate", "normalised_innovation", "excitation", "estimate_spread"):
        if adaptation.HasInputPort(port):
            station.connect(estimator.GetOutputPort(port), adaptation.GetInputPort(port))
    for key in ("aob", "feedforward"):
        if key in station.systems:
            station.connect(
                adaptation.GetOutputPort("tissue_in_use"),
                station.systems[key].GetInputPort("tissue_in_use"),
            )


def estimate_gate(settings) -> EstimateGate | None:
    """The adaptation's gate of an ``estimator`` section (None with ``adapt_gate`` false)."""
    if not settings.adapt_gate:
        return None
    return EstimateGate(
        settings.adapt_max_normalised_innovation,
        converged_relative_std(settings.adapt_tolerance),
    )


#: The station's outputs: (system key, its output port, the station's name for it).
EXPORTED = (
    ("osc", "joint_torque", "joint_torque"),
    ("osc", "applied_command", "applied_command"),
    ("osc", "orientation_error", "orientation_error"),
    ("osc", "null_space_drift", "null_space_drift"),
    ("controller", "control", "control"),
    ("aob", "active_state", "active_state"),
    ("aob", "state_estimate", "state_estimate"),
    ("supervisor", "status", "supervisor_status"),
    ("estimator", "stiffness_estimate", "stiffness_estimate"),
    ("estimator", "stiffness_variance", "stiffness_variance"),
    ("estimator", "tissue_estimate", "tissue_estimate"),
    ("estimator", "excitation", "excitation"),
    ("estimator", "normalised_innovation", "normalised_innovation"),
    ("estimator", "estimate_spread", "estimate_spread"),
    ("adaptation", "tissue_in_use", "tissue_in_use"),
    ("adaptation", "adaptation_status", "adaptation_status"),
    ("feedforward", "feedforward", "feedforward"),
    ("feedforward", "surface_estimate", "surface_estimate"),
)


def _export(station: StationBuilder) -> None:
    for key, port, name in EXPORTED:
        system = station.systems.get(key)
        if system is not None and system.HasOutputPort(port):
            station.export(name, system.GetOutputPort(port))
