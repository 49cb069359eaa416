"""The robots ``drake-aob run`` drives and their drivers' conventions.

=============  ====================  ==============================  =========================
robot          driver                messages (default channels)     torque sent
=============  ====================  ==============================  =========================
``probe_arm``  the iiwa convention   ``lcmt_iiwa_status`` /          without gravity (the
               (any number of        ``lcmt_iiwa_command``           driver compensates it),
               joints)               (IIWA_STATUS, IIWA_COMMAND)     with positions
``iiwa14``     drake-iiwa-driver     the same                        the same
``panda``      drake-franka-driver   ``lcmt_panda_status`` /         without gravity
                                     ``lcmt_panda_command``          (libfranka compensates
                                     (PANDA_STATUS, PANDA_COMMAND)   it), torque mode
=============  ====================  ==============================  =========================

The force/torque sensor is read from ``lcmt_force_torque`` on :data:`FORCE_CHANNEL`.
"""

from __future__ import annotations

from dataclasses import dataclass

from drake_aob.errors import InvalidParameterError

#: Default channel of the force/torque sensor's ``lcmt_force_torque`` messages.
FORCE_CHANNEL = "FORCE_TORQUE"


@dataclass(frozen=True)
class RobotDriver:
    """One robot and its driver's message conventions.

    Attributes:
        name: the robot's name on the command line, and its arm model's
            (:data:`drake_aob.robots.ARMS`).
        messages: ``"iiwa"`` or ``"panda"``: which lcmt types its driver speaks.
        status_channel, command_channel: the driver's default channels.
    """

    name: str
    messages: str
    status_channel: str
    command_channel: str


#: The robots, by name.
ROBOTS = {
    "probe_arm": RobotDriver("probe_arm", "iiwa", "IIWA_STATUS", "IIWA_COMMAND"),
    "iiwa14": RobotDriver("iiwa14", "iiwa", "IIWA_STATUS", "IIWA_COMMAND"),
    "panda": RobotDriver("panda", "panda", "PANDA_STATUS", "PANDA_COMMAND"),
}


def robot_driver(name: str) -> RobotDriver:
    """The robot called ``name``, or an error naming the robots."""
    if name not in ROBOTS:
        raise InvalidParameterError("--robot", name, f"one of {', '.join(ROBOTS)}")
    return ROBOTS[name]
