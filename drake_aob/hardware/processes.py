"""The Diagrams of the hardware path: the controller process (``drake-aob run``), the stand-in
robot process (``drake-aob sim-robot``), and both in one process, stepped together, for tests.

Each side is a station of the closed loop (:mod:`drake_aob.scenarios.stations`) with the LCM
systems at its split ports, so that the simulated and the hardware loops are one code path: on
the controller side the robot's interface (:func:`make_robot_interface`) stands where the plant
station does in ``simulate``, behind the same port names::

    robot side:       plant station --arm_state--> IiwaStatusSender --> lcmt_iiwa_status
                      plant station --measured_force--> ForceTorqueSender --> lcmt_force_torque
                      lcmt_iiwa_command --> IiwaCommandReceiver --joint_torque--> plant station
                          (the driver's gravity compensation: an arm without gravity)
    controller side:  robot_interface: lcmt_iiwa_status --> IiwaStatusReceiver --> arm_state,
                          lcmt_force_torque --> LinkWatchdog --> measured_force,
                          ToolTipKinematics --> tool_tip_state,
                          joint_torque --> DriverGravity --> IiwaCommandSender (position and
                          torque) --> lcmt_iiwa_command
                      controller station, wired to it by name; or, for the controllers it
                          runs, ControllerCycle (watchdog, tool tip, supervisor, AOB,
                          feed-forward, law, driver gravity: one system, see
                          drake_aob.hardware.cycle) on the interface's raw ports

Status and force messages leave :data:`MESSAGE_LEAD` before each control sample, so that a
sample sees the newest status; the command leaves :data:`COMMAND_LAG` after it, so that it
carries that sample's update (Drake handles a time's update events at the start of the next
step, its publish events at the end of the step that reaches it). A cycle of the controller is
one ``AdvanceTo`` (:func:`command_time`). The command's ``utime`` echoes the status it
answers: the status-to-command latency is measured from the two stamps.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from drake import lcmt_iiwa_command, lcmt_iiwa_status, lcmt_panda_command, lcmt_panda_status
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import (
    IiwaCommandReceiver,
    IiwaCommandSender,
    IiwaControlMode,
    IiwaStatusReceiver,
    IiwaStatusSender,
    PandaCommandReceiver,
    PandaCommandSender,
    PandaControlMode,
    PandaStatusReceiver,
    PandaStatusSender,
)
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, EventStatus, OutputPort
from pydrake.systems.lcm import (
    LcmInterfaceSystem,
    LcmPublisherSystem,
    LcmSubscriberSystem,
    _Serializer_,
)
from pydrake.systems.primitives import (
    ConstantVectorSource,
    Demultiplexer,
    LogVectorOutput,
    Multiplexer,
    VectorLogSink,
)

from drake_aob.errors import InvalidParameterError
from drake_aob.hardware.cycle import ControllerCycle, fused_cycle_supported, known_rates
from drake_aob.hardware.link import FaultyLink, LinkFault
from drake_aob.hardware.messages import (
    Clock,
    DriverGravity,
    ForceTorqueSender,
    ForceTorqueSerializer,
    ReadingReceiver,
    ToolTipKinematics,
    UtimeSerializer,
    message_utime,
    restamped,
)
from drake_aob.hardware.robots import FORCE_CHANNEL, RobotDriver
from drake_aob.hardware.watchdog import LinkWatchdog
from drake_aob.robots import arm_model as named_arm_model
from drake_aob.scenarios.experiment import SimulationRun
from drake_aob.scenarios.scenario import Scenario
from drake_aob.scenarios.stations import (
    ControllerParts,
    ControllerStation,
    PlantStation,
    checked,
    connect_stations,
    make_controller_parts,
    make_plant_station,
    reference_station,
)
from drake_aob.scenarios.stations.station import StationBuilder
from drake_aob.systems.arm import add_arm

#: How long before a control sample the robot's status and force messages leave, s.
MESSAGE_LEAD = 1e-5
#: How long after a control sample its command leaves, s. Drake handles the update events of
#: a time at the start of the next step, its publish events at the end of the step that
#: reaches it: a command published at the sample itself would carry the update of the sample
#: before (one period late, though stamped with the newest status). Published just after,
#: it carries its own sample's.
COMMAND_LAG = 1e-5


def command_time(k: int, period: float) -> float:
    """The time to advance the controller's Diagram to for its ``k``-th cycle, s: the sample
    ``k period`` updated, its command published."""
    return k * period + COMMAND_LAG


#: The command message of each driver convention (:attr:`RobotDriver.messages`).
COMMAND_MESSAGES = {"iiwa": lcmt_iiwa_command, "panda": lcmt_panda_command}


@dataclass(frozen=True)
class Channels:
    """The LCM channels of one robot: its driver's status and command, the force sensor's."""

    status: str
    command: str
    force: str = FORCE_CHANNEL

    @classmethod
    def of(cls, driver: RobotDriver, force: str = FORCE_CHANNEL) -> Channels:
        return cls(driver.status_channel, driver.command_channel, force)


def load_arm_model(scenario: Scenario) -> tuple[MultibodyPlant, Diagram]:
    """The arm model the controller computes with: a plant of its own, in a Diagram of its
    own that owns it (keep both)."""
    builder = DiagramBuilder()
    plant = add_arm(builder, named_arm_model(scenario.arm.model, scenario.arm.tool_frame))
    return plant, builder.Build()


#: How ``run``'s control sample is computed: one system (:mod:`drake_aob.hardware.cycle`), the
#: composed controller station of ``simulate``, or the first where it runs the scenario's
#: controller.
CYCLES = ("auto", "fused", "composed")


@dataclass
class RobotInterface:
    """The robot's LCM interface, in the plant station's place: a station of its own.

    Ports: ``arm_state`` [q; v] (rad, rad/s, the driver's status), ``status_time`` (s, its
    stamp), ``force_torque_reading`` (the force subscriber's BasicVector [fz (N); timestamp
    (s)]), ``shutdown`` (1: retract and stop). With the watchdog in it, also the plant
    station's ``measured_force`` (N, the watchdog's: NaN when stale) and ``tool_tip_state``
    (from the joints), ``link_status``, and the input ``joint_torque`` (N m, sent with the
    driver's gravity compensation taken out); without, the input ``command_torque`` (N m, sent
    as it is: a fused sample takes the gravity out itself).

    Attributes:
        station: its systems and ports (``build()`` makes the Diagram ``robot_interface``;
            ``add_to(builder)`` adds them to a caller's Diagram instead).
        systems: by key ("status_receiver", "status_time" (a system with the ``time_measured``
            output port), "force_subscriber", "shutdown", "command_publisher", and with the
            watchdog "watchdog" and "tool_tip_kinematics").
        relay: the bus that restamps the Panda's commands with the wall clock (None: the
            commands are published directly).
    """

    station: StationBuilder
    systems: dict[str, Any]
    relay: DrakeLcm | None


def make_robot_interface(
    driver: RobotDriver,
    lcm: DrakeLcm,
    channels: Channels,
    arm_model: MultibodyPlant,
    sample_period: float,
    *,
    watchdog: LinkWatchdog | None,
    clock: str = "wall",
) -> RobotInterface:
    """The robot's LCM interface (see :class:`RobotInterface`; ``clock``: see
    :func:`add_controller_side`)."""
    station = StationBuilder("robot_interface")
    connect, export = station.connect, station.export
    n = arm_model.num_positions()
    status = _add_status_receiver(station, driver, lcm, channels.status, n)
    systems: dict[str, Any] = {"status_receiver": status.receiver, "status_time": status.time}
    joints = station.add(None, "arm_state", Multiplexer([n, n]))
    connect(status.position, joints.get_input_port(0))
    connect(status.velocity, joints.get_input_port(1))
    arm_state = joints.get_output_port()
    reading = station.add(
        "force_subscriber",
        "force_subscriber",
        LcmSubscriberSystem(channels.force, ForceTorqueSerializer(), lcm),
    ).get_output_port()
    shutdown = station.add("shutdown", "shutdown_request", ConstantVectorSource([0.0]))
    status_time = status.time.GetOutputPort("time_measured")
    export("arm_state", arm_state)
    export("status_time", status_time)
    export("force_torque_reading", reading)
    export("shutdown", shutdown.get_output_port())
    torque: OutputPort | str = "command_torque"
    if watchdog is not None:
        station.add("watchdog", "link_watchdog", watchdog)
        connect(reading, watchdog.GetInputPort("force_torque_reading"))
        connect(status_time, watchdog.GetInputPort("status_time"))
        connect(shutdown.get_output_port(), watchdog.GetInputPort("shutdown"))
        tool = station.add(
            "tool_tip_kinematics", "tool_tip_kinematics", ToolTipKinematics(arm_model)
        )
        connect(arm_state, tool.get_input_port())
        gravity = station.add(None, "gravity_removed", DriverGravity(arm_model))
        connect(arm_state, gravity.GetInputPort("arm_state"))
        connect("joint_torque", gravity.GetInputPort("joint_torque"))
        torque = gravity.get_output_port()
        export("measured_force", watchdog.GetOutputPort("measured_force"))
        export("tool_tip_state", tool.get_output_port())
        export("link_status", watchdog.GetOutputPort("link_status"))
    systems["command_publisher"], relay = _add_command_sender(
        station, driver, lcm, channels.command, sample_period, torque, n, status, clock
    )
    systems.update(station.systems)
    return RobotInterface(station, systems, relay)


@dataclass
class ControllerSide:
    """The controller station behind the robot's LCM interface, in a DiagramBuilder.

    Attributes:
        controller: the controller station (with a fused cycle, its parts: the systems whose
            steps the cycle runs, in no Diagram).
        arm_model: the plant its law computes with.
        systems: the interface's systems by key (see :class:`RobotInterface`; "cycle" with a
            fused cycle).
        outputs: the ports a log or a test reads: "link_status", "supervisor_status",
            "tool_tip_state", "control", "active_state" (None without an AOB).
        cycle: the :class:`~drake_aob.hardware.cycle.ControllerCycle`, or None (composed).
    """

    controller: ControllerStation | ControllerParts
    arm_model: MultibodyPlant
    systems: dict[str, Any]
    outputs: dict[str, Any]
    cycle: ControllerCycle | None
    _owners: tuple[Diagram, ...] = field(repr=False)
    _relay: DrakeLcm | None = field(default=None, repr=False)

    def forward_commands(self) -> None:
        """Send the commands published since the last call, restamped with the wall clock
        (the Panda's; nothing to do for the iiwa, whose commands echo the status stamp)."""
        if self._relay is not None:
            self._relay.HandleSubscriptions(0)

    def set_initial_conditions(self, context: Context, arm_state: np.ndarray) -> None:
        """Start the law at the measured ``arm_state``, off the tissue (no force)."""
        if self.cycle is None:
            self.controller.set_initial_conditions(context, arm_state, 0.0)
        else:
            self.cycle.set_initial_conditions(
                self.cycle.GetMyMutableContextFromRoot(context), arm_state
            )

    def request_shutdown(self, context: Context) -> None:
        """Make the watchdog's reading NaN for good: the supervisor holds, then retracts."""
        source = self.systems["shutdown"]
        source.get_mutable_source_value(source.GetMyMutableContextFromRoot(context)).SetAtIndex(
            0, 1.0
        )

    def status_readers(self, context: Context) -> tuple[Callable, Callable]:
        """``(link status, supervisor status)``: functions of no argument that read the two
        from the states in ``context`` (the root context), without evaluating a port (which
        runs a Python callback each new sample)."""
        if self.cycle is not None:
            own = self.cycle.GetMyContextFromRoot(context)
            return (lambda: self.cycle.link_status(own)), (
                lambda: self.cycle.supervisor_status(own)
            )
        watchdog, supervisor = self.systems["watchdog"], self.controller.systems["supervisor"]
        watchdog_context = watchdog.GetMyContextFromRoot(context)
        supervisor_context = supervisor.GetMyContextFromRoot(context)
        return (lambda: watchdog.link_status(watchdog_context)), (
            lambda: supervisor.status(supervisor_context)
        )


def add_controller_side(
    builder: DiagramBuilder,
    scenario: Scenario,
    driver: RobotDriver,
    lcm: DrakeLcm,
    channels: Channels,
    *,
    stale_after: float = 5e-3,
    approach: bool = True,
    clock: str = "wall",
    cycle: str = "auto",
) -> ControllerSide:
    """Add the controller side (supervisor always on) to ``builder``. Its subscribers see what
    ``lcm.HandleSubscriptions`` has handed them: ``run``'s loop calls it before each cycle;
    where nothing else does (see :func:`build_lockstep`), the caller adds an
    ``LcmInterfaceSystem`` for ``lcm``, first. With ``approach``
    (a robot) the supervisor makes the first contact at its approach speed; without, the
    controller is in charge from the start, as in ``simulate``. With ``clock="wall"`` the
    Panda's commands are stamped with the wall clock (call
    :meth:`ControllerSide.forward_commands` after each step); with ``"simulation"`` with the
    Diagram's time. ``cycle`` (one of :data:`CYCLES`): the control sample in one system, as
    ``simulate``'s composed station, or ``"auto"``: fused where it runs the scenario's
    controller (:func:`~drake_aob.hardware.cycle.fused_cycle_supported`)."""
    if cycle not in CYCLES:
        raise InvalidParameterError("cycle", cycle, f"one of {CYCLES}")
    T = scenario.sample_period
    arm_model, model_owner = load_arm_model(scenario)
    checked(scenario)
    parts = make_controller_parts(scenario, arm_model, supervised=True, approach=approach)
    rates = known_rates(scenario)
    fused = cycle == "fused" or (cycle == "auto" and fused_cycle_supported(parts, rates))
    watchdog = LinkWatchdog(T, stale_after)
    interface = make_robot_interface(
        driver, lcm, channels, arm_model, T, watchdog=None if fused else watchdog, clock=clock
    )
    systems = dict(interface.systems)
    if fused:
        # One system and the interface's, in this Diagram: no sub-Diagram's cost at each of
        # the cycle's steps.
        systems["cycle"] = sample = builder.AddNamedSystem(
            "controller_cycle", ControllerCycle(parts, watchdog, arm_model, rates)
        )
        inputs, ports = interface.station.add_to(builder)
        _, reference = reference_station(scenario).add_to(builder)
        for name in ("arm_state", "status_time", "force_torque_reading", "shutdown"):
            builder.Connect(ports[name], sample.GetInputPort(name))
        builder.Connect(reference["desired_force"], sample.GetInputPort("desired_force"))
        for destination in inputs["command_torque"]:
            builder.Connect(sample.GetOutputPort("joint_torque"), destination)
        controller: ControllerStation | ControllerParts = parts
        outputs = {name: sample.GetOutputPort(name) for name in SIDE_OUTPUTS}
    else:
        controller = parts.build()
        robot = builder.AddSystem(interface.station.build())
        station = builder.AddSystem(controller.diagram)
        connect_stations(builder, robot, station)
        outputs = {name: _output(name, robot, station) for name in SIDE_OUTPUTS}
    cycle_system = systems.get("cycle")
    return ControllerSide(
        controller, arm_model, systems, outputs, cycle_system, (model_owner,), interface.relay
    )


#: What :attr:`ControllerSide.outputs` holds.
SIDE_OUTPUTS = ("link_status", "supervisor_status", "tool_tip_state", "control", "active_state")


def _output(name: str, *systems: Any) -> Any:
    """The output port ``name`` of the first of ``systems`` that has one (None: none has)."""
    for system in systems:
        if system.HasOutputPort(name):
            return system.GetOutputPort(name)
    return None


@dataclass(frozen=True)
class StatusPorts:
    """What the controller reads of the driver's status: the receiver and its ports."""

    receiver: Any
    position: Any
    velocity: Any
    time: Any  # a system with a ``time_measured`` output port (s)


def _add_status_receiver(
    station: StationBuilder, driver: RobotDriver, lcm: DrakeLcm, channel: str, n: int
) -> StatusPorts:
    """Drake's status subscriber and receiver of the robot's driver."""

    def add(name: str, system: Any) -> Any:
        return station.add(None, name, system)

    connect = station.connect
    message = lcmt_iiwa_status if driver.messages == "iiwa" else lcmt_panda_status
    subscriber = add(
        "status_subscriber",
        LcmSubscriberSystem.Make(channel, message, lcm, use_cpp_serializer=True),
    )
    if driver.messages == "iiwa":
        receiver = add("status_receiver", IiwaStatusReceiver(n))
        connect(subscriber.get_output_port(), receiver.get_input_port())
        return StatusPorts(
            receiver,
            receiver.GetOutputPort("position_measured"),
            receiver.GetOutputPort("velocity_estimated"),
            receiver,
        )
    receiver = add("status_receiver", PandaStatusReceiver(n))
    connect(subscriber.get_output_port(), receiver.get_input_port())
    # PandaStatusReceiver has no time port: a second subscriber reads the stamp alone.
    stamp_subscriber = add(
        "status_stamp_subscriber", LcmSubscriberSystem(channel, UtimeSerializer(), lcm)
    )
    stamp = add("status_time", ReadingReceiver("message_time", ("time_measured",)))
    connect(stamp_subscriber.get_output_port(), stamp.get_input_port())
    return StatusPorts(
        receiver,
        receiver.GetOutputPort("position_measured"),
        receiver.GetOutputPort("velocity_measured"),
        stamp,
    )


def _add_command_sender(
    station: StationBuilder,
    driver: RobotDriver,
    lcm: DrakeLcm,
    channel: str,
    period: float,
    torque: OutputPort | str,
    n: int,
    status: StatusPorts,
    clock: str,
) -> tuple[Any, DrakeLcm | None]:
    """Drake's command sender of the robot's driver for ``n`` joints' ``torque`` (a port, or the
    station's input of that name) and its publisher, and the bus that restamps the Panda's
    commands on the way to ``lcm`` (None: published directly)."""

    def add(name: str, system: Any) -> Any:
        return station.add(None, name, system)

    connect = station.connect
    if driver.messages == "iiwa":
        # Position and torque: the iiwa driver needs positions with the torques (it copies
        # them without a length check); the measured ones leave its joint impedance nothing
        # to pull. The command's utime echoes the status it answers.
        sender = add("command_sender", IiwaCommandSender(n, IiwaControlMode.kPositionAndTorque))
        connect(status.position, sender.GetInputPort("position"))
        connect(torque, sender.GetInputPort("torque"))
        connect(status.time.GetOutputPort("time_measured"), sender.GetInputPort("time"))
        message, relay, bus = lcmt_iiwa_command, None, lcm
    else:
        # Torque mode: libfranka adds the gravity compensation (the torque leaves it out).
        sender = add("command_sender", PandaCommandSender(n, PandaControlMode.kTorque))
        connect(torque, sender.GetInputPort("torque"))
        message = lcmt_panda_command
        # PandaCommandSender stamps the Diagram's time; the driver wants its wall clock.
        relay = DrakeLcm("memq://") if clock == "wall" else None
        bus = lcm if relay is None else relay
        if relay is not None:
            relay.Subscribe(
                channel,
                lambda data: lcm.Publish(channel, restamped(data, round(time.time() * 1e6))),
            )
    publisher = add(
        "command_publisher",
        LcmPublisherSystem.Make(
            channel,
            message,
            bus,
            publish_period=period,
            publish_offset=COMMAND_LAG,
            use_cpp_serializer=True,
        ),
    )
    connect(sender.get_output_port(), publisher.get_input_port())
    return publisher, relay


class CommandInput:
    """Feeds the stand-in Diagram's ``command`` input port the newest command that arrived on
    ``lcm``, decoded by Drake's C++ serializer into the port's fixed value. (Over UDP a
    subscription keeps one message between two handles: of two commands that arrive within
    one period, the first is applied; see
    :func:`~drake_aob.hardware.sample_loop.subscribe_link`.)

    Why not an ``LcmSubscriberSystem``: the update it makes when a message arrives happens at
    the start of the Simulator's step, as an event of its own, which costs an integrator step
    of its own each period (half the stand-in's time; a quarter of the lockstep Diagram's); a
    fixed input changes only the torque the next step integrates, as the subscriber's update
    does.

    Args:
        port: the Diagram's ``command`` input port (see ``add_robot_side(lcm=None)``).
        context: the Diagram's context the Simulator steps.
        driver: the robot's driver (its command message type).
        lcm: the bus the commands arrive on.
        channel: their channel.
    """

    def __init__(self, port, context, driver: RobotDriver, lcm: DrakeLcm, channel: str):
        # The C++ serializer LcmSubscriberSystem.Make(use_cpp_serializer=True) takes.
        self._serializer = _Serializer_[COMMAND_MESSAGES[driver.messages]]()
        self._value = port.FixValue(context, self._serializer.CreateDefaultValue())
        self._lcm, self._newest = lcm, None
        #: The URL of the bus the commands arrive on.
        self.lcm_url = lcm.get_lcm_url()
        #: The newest command's ``utime``, s (None before the first).
        self.stamp: float | None = None
        lcm.Subscribe(channel, self._keep)

    def _keep(self, data: bytes) -> None:
        self._newest = data

    def apply(self) -> bool:
        """Take the commands that have arrived, apply the newest; whether there was one."""
        self._lcm.HandleSubscriptions(0)
        if self._newest is None:
            return False
        self._serializer.Deserialize(self._newest, self._value.GetMutableData())
        self.stamp, self._newest = message_utime(self._newest) * 1e-6, None
        return True

    def write(self, data: bytes) -> None:
        """Apply ``data``, an encoded command of the driver's type that the driver makes
        itself (its hold after a command timeout): :attr:`stamp` stays the newest received."""
        self._serializer.Deserialize(data, self._value.GetMutableData())


@dataclass
class RobotSide:
    """The plant station behind the messages of its driver and its force sensor.

    Attributes:
        plant: the plant station.
        systems: the LCM-side systems by key ("command_receiver", "status_publisher",
            "force_publisher").
    """

    plant: PlantStation
    systems: dict[str, Any]

    def set_initial_conditions(self, context: Context) -> None:
        self.plant.set_initial_conditions(context)


def add_robot_side(
    builder: DiagramBuilder,
    scenario: Scenario,
    driver: RobotDriver,
    lcm: DrakeLcm | None,
    publish_lcm: DrakeLcm,
    channels: Channels,
    *,
    clock: str = "wall",
    unbounded: bool = False,
    message_lead: float = MESSAGE_LEAD,
) -> RobotSide:
    """Add the stand-in robot to ``builder``: it reads commands from ``lcm`` (the caller adds
    its ``LcmInterfaceSystem``) and publishes status and force on ``publish_lcm``,
    ``message_lead`` s before each period's end. With ``lcm=None`` the command receiver's
    input is exported as the Diagram's ``command`` port instead, for the caller to fix to
    each command it decodes (:class:`CommandInput`). With ``unbounded`` it runs for as long
    as it is stepped, not for the scenario's duration (see
    :func:`~drake_aob.scenarios.stations.make_plant_station`)."""
    T = scenario.sample_period
    # The compiled contact on every arm (the 7-DOF arms' on kinematics sampled each period):
    # a stand-in with Python at each integrator stage cost several times its arm.
    plant = make_plant_station(
        checked(scenario), unbounded=unbounded, sampled_contact_kinematics=True
    )
    station = builder.AddSystem(plant.diagram)
    arm = plant.arm
    n = arm.num_positions()
    add, connect = builder.AddNamedSystem, builder.Connect
    joints = add("joints", Demultiplexer([n, n]))
    connect(station.GetOutputPort("arm_state"), joints.get_input_port())
    position, velocity = joints.get_output_port(0), joints.get_output_port(1)
    if driver.messages == "iiwa":
        command = add(
            "command_receiver", IiwaCommandReceiver(n, IiwaControlMode.kPositionAndTorque)
        )
    else:
        command = add("command_receiver", PandaCommandReceiver(n, PandaControlMode.kTorque))
    command_input = command.GetInputPort(f"lcmt_{driver.messages}_command")
    if lcm is None:
        builder.ExportInput(command_input, "command")
    else:
        subscriber = add(
            "command_subscriber",
            LcmSubscriberSystem.Make(
                channels.command, COMMAND_MESSAGES[driver.messages], lcm, use_cpp_serializer=True
            ),
        )
        connect(subscriber.get_output_port(), command_input)
    connect(position, command.GetInputPort("position_measured"))
    torque = command.GetOutputPort("torque")
    # The driver's gravity compensation, exact at every instant (the commanded torque leaves
    # it out): the arm adds -tau_g(q) to the command and gravity tau_g(q), so the arm moves as
    # without gravity. No gravity in its plant is the same dynamics without a Python system
    # evaluated at every integrator stage. Before the Diagram's contexts are made: the
    # gravity vector is a default of the plant's contexts.
    arm.mutable_gravity_field().set_gravity_vector(np.zeros(3))
    connect(torque, station.GetInputPort("joint_torque"))
    stamp = add("clock", Clock(clock))
    external = station.GetOutputPort("generalized_contact_force")
    if driver.messages == "iiwa":
        status = add("status_sender", IiwaStatusSender(n))
        connect(command.GetOutputPort("position"), status.GetInputPort("position_commanded"))
        connect(velocity, status.GetInputPort("velocity_estimated"))
        connect(stamp.get_output_port(), status.GetInputPort("time_measured"))
        status_message = lcmt_iiwa_status
    else:
        # Stamped with the Diagram's time: the robot process restamps it (wall clock).
        status = add("status_sender", PandaStatusSender(n))
        connect(position, status.GetInputPort("position_commanded"))
        connect(velocity, status.GetInputPort("velocity_measured"))
        status_message = lcmt_panda_status
    connect(position, status.GetInputPort("position_measured"))
    connect(torque, status.GetInputPort("torque_commanded"))
    connect(torque, status.GetInputPort("torque_measured"))
    connect(external, status.GetInputPort("torque_external"))
    # A zero lead publishes at the samples themselves (an offset of T would put the events
    # an ulp off k T: an extra, tiny integrator step each period).
    lead = T - message_lead if message_lead > 0.0 else 0.0
    status_publisher = add(
        "status_publisher",
        LcmPublisherSystem.Make(
            channels.status,
            status_message,
            publish_lcm,
            publish_period=T,
            publish_offset=lead,
            use_cpp_serializer=True,
        ),
    )
    connect(status.get_output_port(), status_publisher.get_input_port())
    force = add("force_sender", ForceTorqueSender())
    connect(station.GetOutputPort("measured_force"), force.GetInputPort("measured_force"))
    connect(stamp.get_output_port(), force.GetInputPort("time"))
    force_publisher = add(
        "force_publisher",
        LcmPublisherSystem(
            channel=channels.force,
            serializer=ForceTorqueSerializer(),
            lcm=publish_lcm,
            publish_period=T,
            publish_offset=lead,
        ),
    )
    connect(force.get_output_port(), force_publisher.get_input_port())
    return RobotSide(
        plant,
        {
            "command_receiver": command,
            "status_publisher": status_publisher,
            "force_publisher": force_publisher,
        },
    )


@dataclass
class Lockstep:
    """Both sides in one Diagram on ``memq://``, stepped together by one Simulator.

    Attributes:
        diagram: the Diagram.
        robot, controller: its two sides.
        link: the link between them (faults injected), pumped by :meth:`pump`.
        loggers: "contact_force", "supervisor_status", "link_status" (every period).
    """

    diagram: Diagram
    robot: RobotSide
    controller: ControllerSide
    link: FaultyLink
    loggers: dict[str, VectorLogSink]
    _robot_lcm: DrakeLcm = field(repr=False)
    _bus: DrakeLcm = field(repr=False)
    _driver: RobotDriver = field(repr=False)
    _channels: Channels = field(repr=False)
    _clock: list[float] = field(default_factory=lambda: [0.0], repr=False)
    _command: CommandInput | None = field(default=None, repr=False)

    def create_context(self) -> Context:
        """The initial conditions, with the robot's first status and force on the bus (as
        ``run`` waits for them before it starts)."""
        context = self.diagram.CreateDefaultContext()
        self._command = CommandInput(
            self.diagram.GetInputPort("command"),
            context,
            self._driver,
            self._bus,
            self._channels.command,
        )
        self.robot.set_initial_conditions(context)
        arm = self.robot.plant.arm
        state = arm.GetPositionsAndVelocities(arm.GetMyContextFromRoot(context))
        self.controller.set_initial_conditions(context, state)
        for key in ("status_publisher", "force_publisher"):
            publisher = self.robot.systems[key]
            publisher.ForcedPublish(publisher.GetMyContextFromRoot(context))
        self.pump(0.0)
        # Received before the Simulator initialises, which copies them into the context.
        self._bus.HandleSubscriptions(0)
        return context

    def pump(self, time: float) -> None:
        """Carry what the robot published to the controller's bus, and the controller's
        newest command to the robot (a simulator monitor, after each step)."""
        self._clock[0] = time
        self._robot_lcm.HandleSubscriptions(0)
        self.link.flush(time)
        if self._command is not None:
            self._command.apply()


def build_lockstep(
    scenario: Scenario,
    driver: RobotDriver,
    faults: list[LinkFault] | None = None,
    *,
    stale_after: float = 5e-3,
    cycle: str = "auto",
) -> Lockstep:
    """Both sides in one Diagram, deterministic: simulation-time stamps, ``memq://`` buses
    (``cycle``: see :func:`add_controller_side`)."""
    bus = DrakeLcm("memq://")
    robot_bus = DrakeLcm("memq://")  # the robot's own, where the faulty link picks messages up
    channels = Channels.of(driver)
    builder = DiagramBuilder()
    # First: it polls the bus when the step's events are computed, before the subscribers
    # look for new messages (added after them, a message would wait one more step).
    builder.AddNamedSystem("lcm_interface", LcmInterfaceSystem(bus))
    # The robot's commands through a fixed input (CommandInput, fed by pump), not a subscriber.
    robot = add_robot_side(builder, scenario, driver, None, robot_bus, channels, clock="simulation")
    # As simulate starts: touching the unloaded tissue, the controller in charge.
    controller = add_controller_side(
        builder,
        scenario,
        driver,
        bus,
        channels,
        stale_after=stale_after,
        approach=False,
        clock="simulation",
        cycle=cycle,
    )
    T = scenario.sample_period
    loggers = {
        "contact_force": LogVectorOutput(
            robot.plant.diagram.GetOutputPort("contact_force"), builder, T
        ),
        "supervisor_status": LogVectorOutput(controller.outputs["supervisor_status"], builder, T),
        "link_status": LogVectorOutput(controller.outputs["link_status"], builder, T),
    }
    diagram = builder.Build()
    clock = [0.0]
    link = FaultyLink(
        faults or [],
        {channels.status: "status", channels.force: "force"},
        lambda channel, data: bus.Publish(channel, data),
        scenario.seed,
    )
    for channel in (channels.status, channels.force):
        robot_bus.Subscribe(
            channel, lambda data, channel=channel: link.send(channel, data, clock[0])
        )
    return Lockstep(
        diagram, robot, controller, link, loggers, robot_bus, bus, driver, channels, clock
    )


def simulate_lockstep(
    scenario: Scenario,
    driver: RobotDriver,
    faults: list[LinkFault] | None = None,
    *,
    cycle: str = "auto",
) -> SimulationRun:
    """Run :func:`build_lockstep` for ``scenario.duration`` s with the scenario's simulator
    settings: its loggers' signals as a :class:`~drake_aob.scenarios.experiment.SimulationRun`
    ("contact_force", "supervisor_status", "link_status")."""
    lockstep = build_lockstep(scenario, driver, faults, cycle=cycle)
    context = lockstep.create_context()
    simulator = Simulator(lockstep.diagram, context)
    ApplySimulatorConfig(scenario.simulator, simulator)

    def carry(root_context: Context) -> EventStatus:
        lockstep.pump(root_context.get_time())
        return EventStatus.Succeeded()

    simulator.set_monitor(carry)
    simulator.Initialize()
    begin = time.perf_counter()
    simulator.AdvanceTo(scenario.duration)
    signals = {}
    for name, logger in lockstep.loggers.items():
        log = logger.FindLog(context)
        signals[name] = (log.sample_times(), log.data())
    return SimulationRun(scenario, signals, time.perf_counter() - begin)


def build_controller_diagram(
    scenario: Scenario,
    driver: RobotDriver,
    lcm: DrakeLcm,
    channels: Channels,
    *,
    stale_after: float = 5e-3,
    cycle: str = "auto",
) -> tuple[Simulator, ControllerSide]:
    """The controller side alone in a Diagram, with its Simulator (no ``LcmInterfaceSystem``:
    the caller hands the bus's messages to the subscribers before each ``AdvanceTo``
    (:func:`command_time`)): the Diagram ``run`` stepped before its compiled loop, for tests
    and benchmarks that compare the two (``cycle``: see :func:`add_controller_side`)."""
    builder = DiagramBuilder()
    side = add_controller_side(
        builder, scenario, driver, lcm, channels, stale_after=stale_after, cycle=cycle
    )
    return Simulator(builder.Build()), side
