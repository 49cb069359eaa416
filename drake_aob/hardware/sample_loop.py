"""``drake-aob run``'s controller without a Diagram: the driver's messages decoded with
``struct``, one compiled call a cycle (:class:`~drake_aob.hardware.cycle.CompiledSample`: the
arm's kinematics and dynamics, the watchdog, the supervisor, the AOB, the feed-forward, the
law and the command less the driver's gravity), the command encoded and published.

A Drake Diagram stepped by a Simulator costs the framework's own work at each cycle (its
events, its caches, the crossings between C++ and Python): more than the whole sample's
arithmetic. :class:`ControllerProcess` computes the same sample as ``run``'s Diagram did (the
systems' parameters and initial states come from the controller station's parts that
``simulate`` makes, :func:`~drake_aob.scenarios.stations.make_controller_parts`), on the same
inputs: the
newest status and force reading that arrived, the sample time ``k T``, the desired force
through the reference filter.

The messages, on the wire, are those of Drake's drivers: ``lcmt_iiwa_status`` /
``lcmt_panda_status`` in (positions and velocities: the iiwa's measured and estimated, the
Panda's), ``lcmt_force_torque`` in (``fz``), and ``lcmt_iiwa_command`` (the measured positions
and the torques, ``utime`` echoing the status answered) or ``lcmt_panda_command`` (torque mode,
``utime`` of the wall clock) out; tests hold the codecs to Drake's generated ones.
"""

from __future__ import annotations

import copy
import math
import struct
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from drake import (
    lcmt_force_torque,
    lcmt_iiwa_command,
    lcmt_iiwa_status,
    lcmt_panda_command,
    lcmt_panda_status,
)
from pydrake.lcm import DrakeLcm
from pydrake.manipulation import PandaControlMode
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram

from drake_aob.errors import DrakeAobError, InvalidParameterError
from drake_aob.hardware.cycle import CompiledSample, fused_cycle_supported, known_rates
from drake_aob.hardware.processes import Channels, load_arm_model
from drake_aob.hardware.robots import RobotDriver
from drake_aob.hardware.watchdog import LinkWatchdog
from drake_aob.kernels.warmup import warm_up
from drake_aob.scenarios.controllers import CONTROLLERS, apply_controller, controller_label
from drake_aob.scenarios.models import reference_time_constant
from drake_aob.scenarios.scenario import Scenario
from drake_aob.scenarios.stations import ControllerParts, checked, make_controller_parts

_FINGERPRINT = 8  # bytes: every LCM message starts with its type's fingerprint
_HEADER = struct.Struct(">qi")  # utime (us), the joint count
_FORCE = struct.Struct(">q16xd")  # lcmt_force_torque: timestamp (us), (fx, fy), fz
_FORCE_TORQUE_FINGERPRINT = lcmt_force_torque._get_packed_fingerprint()


class MessageError(DrakeAobError):
    """A message on a channel is not what the robot's driver sends (its type, its joints)."""


@dataclass
class StatusCodec:
    """Reads a driver's status into flat arrays, writes its command, for an arm of
    ``num_joints`` joints in the ``messages`` convention ("iiwa", "panda")."""

    messages: str
    num_joints: int
    _fingerprint: bytes = field(init=False, repr=False)
    _velocity_offset: int = field(init=False, repr=False)
    _command: bytearray = field(init=False, repr=False)
    _positions: np.ndarray | None = field(init=False, repr=False)
    _torques: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.num_joints
        begin = _FINGERPRINT + _HEADER.size
        # Both statuses' positions follow the header; the velocities are the iiwa's second
        # array, the Panda's third (after joint_position_desired).
        status = lcmt_iiwa_status if self.messages == "iiwa" else lcmt_panda_status
        self._fingerprint = status._get_packed_fingerprint()
        self._velocity_offset = begin + 8 * n * (1 if self.messages == "iiwa" else 2)
        if self.messages == "iiwa":
            # fingerprint, utime, num_joints, joint_position, num_torques, joint_torque
            command = struct.pack(">8sqi", lcmt_iiwa_command._get_packed_fingerprint(), 0, n)
            command += bytes(8 * n) + struct.pack(">i", n) + bytes(8 * n)
            positions, torques = begin, begin + 8 * n + 4
        else:
            # fingerprint, utime, no positions, no velocities, num_joint_torque, joint_torque,
            # control_mode_expected
            command = struct.pack(
                ">8sqiii", lcmt_panda_command._get_packed_fingerprint(), 0, 0, 0, n
            )
            command += bytes(8 * n) + struct.pack(">b", PandaControlMode.kTorque)
            positions, torques = None, _FINGERPRINT + 8 + 12
        self._command = bytearray(command)
        self._positions = (
            None if positions is None else np.frombuffer(self._command, ">f8", n, positions)
        )
        self._torques = np.frombuffer(self._command, ">f8", n, torques)

    def read_status(self, data: bytes, arm_state: np.ndarray) -> int:
        """Write the status's ``[q; v]`` (rad, rad/s) into ``arm_state``; its ``utime`` (us).

        Raises:
            MessageError: not a status of this driver, or of another number of joints.
        """
        if data[:_FINGERPRINT] != self._fingerprint:
            raise MessageError(
                f"a message on the status channel is not an lcmt_{self.messages}_status"
            )
        utime, joints = _HEADER.unpack_from(data, _FINGERPRINT)
        n = self.num_joints
        if joints != n:
            raise MessageError(f"the status has {joints} joints, the arm {n}")
        arm_state[:n] = np.frombuffer(data, ">f8", n, _FINGERPRINT + _HEADER.size)
        arm_state[n:] = np.frombuffer(data, ">f8", n, self._velocity_offset)
        return utime

    def command(self, utime: int, positions: np.ndarray, torques: np.ndarray) -> bytes:
        """The encoded command: ``torques`` (N m), stamped ``utime`` (us); the iiwa's carries
        ``positions`` (rad) too."""
        struct.pack_into(">q", self._command, _FINGERPRINT, utime)
        if self._positions is not None:
            self._positions[:] = positions
        self._torques[:] = torques
        return bytes(self._command)


def subscribe_link(
    lcm: DrakeLcm, channels: Channels, handler: Callable[[str, bytes], None], *, command: bool
) -> None:
    """Hand ``handler(channel, data)`` the status and force messages on ``lcm`` (and the
    commands, ``command``: for the log), one subscription a channel.

    A subscription of a ``DrakeLcm`` on UDP keeps one message between two
    ``HandleSubscriptions`` calls and drops the ones after it (LCM's queue capacity, which
    Drake sets to 1 and pydrake cannot raise; ``memq://`` keeps them all). One subscription
    for all channels therefore kept each period's status and dropped the force reading that
    left with it: the controller waited a second period for a force and ran every 2 ms, its
    10.5 s of control taking 20.9 s of the robot's.
    """
    for channel in (channels.status, channels.force) + ((channels.command,) if command else ()):
        lcm.Subscribe(channel, lambda data, channel=channel: handler(channel, data))


def read_force(data: bytes) -> tuple[float, float]:
    """``(fz (N), timestamp (s))`` of an encoded ``lcmt_force_torque``.

    Raises:
        MessageError: another message type.
    """
    if data[:_FINGERPRINT] != _FORCE_TORQUE_FINGERPRINT:
        raise MessageError("a message on the force channel is not an lcmt_force_torque")
    timestamp, fz = _FORCE.unpack_from(data, _FINGERPRINT)
    return fz, timestamp * 1e-6


def reference_force(scenario: Scenario) -> Callable[[float], float]:
    """The desired force (N) at a sample time (s): the scenario's desired force through the
    reference filter (first order, time constant
    :func:`~drake_aob.scenarios.models.reference_time_constant`, from zero at 0 s), exact at
    every sample (its input is constant)."""
    desired, time_constant = scenario.controller.desired_force, reference_time_constant(scenario)
    if time_constant == 0.0:
        return lambda now: desired
    return lambda now: desired * -math.expm1(-now / time_constant)


def _controller_parts(scenario: Scenario, arm_model: MultibodyPlant) -> ControllerParts:
    """The scenario's supervised controller station's systems as ``simulate`` makes them (in no
    Diagram), the supervisor approaching from off the tissue."""
    return make_controller_parts(checked(scenario), arm_model, supervised=True, approach=True)


def compiled_controllers(scenario: Scenario, arm_model: MultibodyPlant) -> list[str]:
    """The named controllers whose sample ``run`` computes compiled, on ``scenario``."""
    names = []
    for name in CONTROLLERS:
        candidate = apply_controller(copy.deepcopy(scenario), name)
        candidate.estimator.enabled = False
        rates = known_rates(candidate)
        if fused_cycle_supported(_controller_parts(candidate, arm_model), rates):
            names.append(name)
    return names


@dataclass
class ControllerProcess:
    """What ``drake-aob run`` runs: the compiled sample between the driver's messages.

    It takes in the status and force messages on ``lcm`` from its construction on (the bus
    hands them over at each ``lcm.HandleSubscriptions``): the newest of each channel in
    :attr:`latest`, their count in :attr:`arrivals`, each handed to the :attr:`listeners`
    (``listener(channel, data)``: the LCM log).

    Attributes:
        sample: the compiled sample.
        codec: the driver's status and command codec.
        state: the systems' states (the sample's :attr:`~CompiledSample.slices`).
        arm_state: the newest status's ``[q; v]`` (rad, rad/s); ``status_utime`` its stamp (us).
        force_reading: the newest force (N), ``force_stamp`` its stamp (s).
        tool_tip: ``[p_WoEo_W; v_WEo_W]`` (m, m/s) at the last sample.
        command: the last command (N m, less the driver's gravity).
        shutdown: 1.0 once a shutdown is requested (the supervisor holds and retracts).
        desired_force: N at a sample time (s).
    """

    scenario: Scenario
    driver: RobotDriver
    lcm: DrakeLcm
    channels: Channels
    arm_model: MultibodyPlant
    sample: CompiledSample
    codec: StatusCodec
    desired_force: Callable[[float], float]
    _owners: tuple[Diagram, ...] = field(repr=False)
    state: np.ndarray = field(init=False)
    arm_state: np.ndarray = field(init=False)
    status_utime: int = 0
    force_reading: float = math.nan
    force_stamp: float = 0.0
    shutdown: float = 0.0
    tool_tip: np.ndarray = field(init=False)
    command: np.ndarray = field(init=False)
    latest: dict[str, bytes] = field(default_factory=dict)
    arrivals: Counter[str] = field(default_factory=Counter)
    listeners: list[Callable[[str, bytes], None]] = field(default_factory=list)
    _next: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        subscribe_link(self.lcm, self.channels, self._receive, command=False)
        n = self.codec.num_joints
        self.state = self.sample.default_state.copy()
        self._next = np.empty_like(self.state)
        self.arm_state = np.zeros(2 * n)
        self.tool_tip = np.zeros(6)
        self.command = np.zeros(n)

    def _receive(self, channel: str, data: bytes) -> None:
        self.latest[channel] = data
        self.arrivals[channel] += 1
        for listener in self.listeners:
            listener(channel, data)

    def take_status(self, data: bytes) -> None:
        """The newest status (an encoded message of the driver's type)."""
        self.status_utime = self.codec.read_status(data, self.arm_state)

    def take_force(self, data: bytes) -> None:
        """The newest force reading (an encoded ``lcmt_force_torque``)."""
        self.force_reading, self.force_stamp = read_force(data)

    def start(self) -> None:
        """Start the law at the newest status's arm state, off the tissue (no force)."""
        self.state, self.command = self.sample.initial_state(self.arm_state.copy())
        self.shutdown = 0.0

    def request_shutdown(self) -> None:
        """Make the watchdog's reading NaN for good: the supervisor holds, then retracts."""
        self.shutdown = 1.0

    def step(self, now: float) -> None:
        """The sample at ``now`` (s) on the newest status and reading, and its command
        published (stamped with the status it answers: the iiwa's; the wall clock: the
        Panda's)."""
        new = self._next
        self.sample(
            self.state,
            now,
            self.arm_state,
            self.status_utime * 1e-6,
            self.force_reading,
            self.force_stamp,
            self.shutdown,
            self.desired_force(now),
            new,
            self.tool_tip,
            self.command,
        )
        self._next, self.state = self.state, new
        n = self.codec.num_joints
        utime = self.status_utime if self.codec.messages == "iiwa" else round(time.time() * 1e6)
        self.lcm.Publish(
            self.channels.command, self.codec.command(utime, self.arm_state[:n], self.command)
        )

    def link_status(self) -> list[float]:
        return self.sample.link_status(self.state)

    def supervisor_status(self) -> list[float]:
        return self.sample.supervisor_status(self.state)


def build_controller_process(
    scenario: Scenario,
    driver: RobotDriver,
    lcm: DrakeLcm,
    channels: Channels,
    *,
    stale_after: float = 5e-3,
) -> ControllerProcess:
    """``run``'s controller for ``scenario`` (the supervisor approaching from off the tissue),
    its kernels compiled or loaded from the cache (:func:`~drake_aob.kernels.warmup.warm_up`):
    before the status wait, not at the first cycle, inside the hold.

    Raises:
        InvalidParameterError: a controller the compiled sample does not run (an on-line
            estimator, a periodic AOB on rates the robot's side does not know, a baseline),
            naming the ones it runs.
    """
    warm_up()
    arm_model, model_owner = load_arm_model(scenario)
    parts = _controller_parts(scenario, arm_model)
    rates = known_rates(scenario)
    if not fused_cycle_supported(parts, rates):
        name, built_from = controller_label(scenario.controller)
        if scenario.estimator.enabled:
            built_from += " with the on-line estimator"
        raise InvalidParameterError(
            "controller",
            name if name == built_from else f"{name} ({built_from})",
            "one whose sample run computes compiled: "
            + ", ".join(compiled_controllers(scenario, arm_model))
            + " (without the on-line estimator; the periodic ones on known constant rates: "
            "--heart-rate and --respiration-rate, not an ECG, a recording's rate columns, "
            "tracked, blind or true rates)",
        )
    sample = CompiledSample(
        parts, LinkWatchdog(scenario.sample_period, stale_after), arm_model, rates=rates
    )
    codec = StatusCodec(driver.messages, arm_model.num_positions())
    return ControllerProcess(
        scenario,
        driver,
        lcm,
        channels,
        arm_model,
        sample,
        codec,
        reference_force(scenario),
        (model_owner,),
    )
