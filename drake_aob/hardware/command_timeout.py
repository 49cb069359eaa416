"""What the robots' drivers do when the controller's commands stop, for the stand-in robot
(``drake-aob sim-robot``, :class:`~drake_aob.hardware.realtime.RobotProcess`).

* Panda (drake-franka-driver, torque mode): a command is stale once its ``utime`` is more than
  the tolerance (``--expire_sec``, default 0.1 s) off the driver's wall clock; then the joints
  are damped, ``tau = -k_d qdot`` over the gravity compensation, until a fresh command comes.
* iiwa convention (drake-iiwa-driver with ``--torque_only``): a command is stale once it was
  received more than the tolerance (``--command_expire``, default 0.05 s) ago; then the pose
  measured at expiry is held (in the stand-in: braked) until a new command comes.

From the drivers' sources. drake-franka-driver, ``franka-driver/franka_driver.cc``
(``DoTorqueControl``): each tick of libfranka's 1 kHz loop it drops the command it holds once
``|now - utime|`` exceeds ``--expire_sec`` (then every later tick commands
``-k_d qdot``, with ``SetGainsForJointStiffnessErrorToTorque``'s ``k_d``, until a command
with a fresh ``utime`` arrives). drake-iiwa-driver, ``kuka-driver/kuka_driver.cc``
(``IsCommandExpired``, ``command()``): with ``--torque_only`` a command received more than
``--command_expire`` ago engages its holding controller, a joint PD (``kTorqueOnlyKp`` 1000 or
500 N m/rad, ``kTorqueOnlyKd`` 50 or 35 N m s/rad) on the pose measured at expiry, until a new
command is received. In position-and-torque mode, the one ``drake-aob run`` sends, that driver
has no expiry (the flag is "only used for --torque_only=true"): it keeps the last command, and
the KUKA controller's joint impedance (1000 or 500 N m/rad in the driver's Sunrise
application) holds its positions. The stand-in applies the torque-only rule to the iiwa
convention (the probe arm's too), with the pose held rigidly, as braked: its arm model has no
motor inertia, and the driver's gains on it are unstable at the stand-in's 1 ms step (the
iiwa's wrist).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from drake import lcmt_iiwa_command, lcmt_panda_command
from pydrake.manipulation import PandaControlMode

from drake_aob.errors import InvalidParameterError

#: Each driver convention's default tolerance, s (drake-iiwa-driver's ``--command_expire``,
#: drake-franka-driver's ``--expire_sec``).
DEFAULT_COMMAND_TIMEOUTS = {"iiwa": 0.05, "panda": 0.1}
#: drake-franka-driver's joint damping after an expired command, N m s/rad.
PANDA_EXPIRED_DAMPING = np.array([37.5, 50.0, 37.5, 25.0, 5.0, 3.75, 2.5])


@dataclass(frozen=True)
class CommandTimeout:
    """A driver's command timeout.

    Attributes:
        messages: ``"iiwa"`` or ``"panda"``, the driver's convention
            (:attr:`~drake_aob.hardware.robots.RobotDriver.messages`).
        seconds: the tolerance, s.
    """

    messages: str
    seconds: float

    @classmethod
    def of(cls, messages: str, seconds: float | None = None) -> CommandTimeout:
        """The timeout of the ``messages`` convention, its driver's default unless ``seconds``
        (``--command-timeout``: finite, > 0)."""
        if seconds is None:
            seconds = DEFAULT_COMMAND_TIMEOUTS[messages]
        elif not (math.isfinite(seconds) and seconds > 0.0):
            raise InvalidParameterError("--command-timeout", seconds, "finite and > 0 s")
        return cls(messages, float(seconds))

    def stale(self, received: float, now: float, utime: float, wall: float) -> bool:
        """Whether the newest command has expired.

        Args:
            received: when it arrived, s on the robot's clock.
            now: the robot's clock, s.
            utime: its ``utime``, s.
            wall: the wall clock, s of the epoch (what drake-franka-driver compares ``utime``
                with).
        """
        if self.messages == "panda":
            return abs(wall - utime) > self.seconds
        return now - received > self.seconds


def expired_torque(
    messages: str, velocities: np.ndarray, generalized_contact_force: np.ndarray
) -> np.ndarray:
    """The joint torque the driver applies while the command has expired, N m (over its
    gravity compensation): the Panda's damping of the joint ``velocities`` (rad/s); for the
    iiwa convention the brake's, which holds the arm against the tissue's
    ``generalized_contact_force`` (N m)."""
    if messages == "panda":
        return -PANDA_EXPIRED_DAMPING[: len(velocities)] * velocities
    return -np.asarray(generalized_contact_force, dtype=float)


def encoded_command(messages: str, positions: np.ndarray, torques: np.ndarray) -> bytes:
    """An encoded command of the ``messages`` convention (the iiwa's in position and torque,
    the Panda's in torque mode; ``utime`` zero: the stand-in does not read it from here)."""
    n = len(torques)
    if messages == "iiwa":
        command = lcmt_iiwa_command()
        command.num_joints, command.joint_position = n, [float(q) for q in positions]
        command.num_torques, command.joint_torque = n, [float(t) for t in torques]
        return command.encode()
    command = lcmt_panda_command()
    command.control_mode_expected = PandaControlMode.kTorque
    command.num_joint_torque, command.joint_torque = n, [float(t) for t in torques]
    return command.encode()
