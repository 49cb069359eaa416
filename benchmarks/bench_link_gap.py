"""What one gap in the robot's status stream costs the compensation on breathing: both halves
of ``run`` and ``sim-robot`` in one process, stepped together (the deterministic lockstep of
``drake_aob.hardware.processes``), with one ``freeze-status`` link fault of each length.

    python benchmarks/bench_link_gap.py [--robot probe_arm] [--gap-ms 4 6 10 20] [--at 5]
        [--duration 10]

A status stream that repeats its last message for longer than the watchdog's ``stale_after``
(5 ms) makes the link stale: the supervisor holds the axis, and hands back to the controller
once the link has been clean for its ``clear_time`` (50 ms). Prints, per gap, the compensation
ratio of the true contact force (its error's peak-to-peak against the uncontrolled
reference's, from the scenario's ``metrics_start``, as ``simulate`` and ``sim-robot`` compute
it) and how many samples the supervisor held; the first row is the run without a gap. This is
the price of a stall of the link in a real-time pair (``bench_hardware.py`` counts them as the
controller's stale events), free of the machine's noise.
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from drake_aob.design.safety import HOLD
from drake_aob.hardware.link import LinkFault
from drake_aob.hardware.processes import simulate_lockstep
from drake_aob.hardware.robots import robot_driver
from drake_aob.scenarios.experiment import (
    ReferenceStatistics,
    SimulationRun,
    force_error_statistics,
    simulate,
    uncontrolled,
)
from drake_aob.scenarios.scenario import preset


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robot", nargs="+", default=["probe_arm"])
    parser.add_argument("--gap-ms", type=float, nargs="+", default=[4.0, 6.0, 10.0, 20.0])
    parser.add_argument("--at", type=float, default=5.0, help="s, when the gap begins")
    parser.add_argument("--duration", type=float, default=10.0, help="s simulated")
    arguments = parser.parse_args()
    if not 0.0 < arguments.at < arguments.duration:
        parser.error(f"--at must be within (0, --duration), got {arguments.at}")
    for robot in arguments.robot:
        scenario = preset("breathing")
        scenario.arm.model = robot
        scenario.duration = arguments.duration
        reference = ReferenceStatistics.of(simulate(uncontrolled(scenario))).true_error["p2p"]
        for gap_ms in [0.0, *arguments.gap_ms]:
            faults = []
            if gap_ms > 0.0:
                parameters = {"start": arguments.at, "duration": gap_ms * 1e-3}
                faults.append(LinkFault("freeze-status", parameters))
            run = simulate_lockstep(scenario, robot_driver(robot), faults)
            contact = SimulationRun(scenario, {"contact_force": run.signals["contact_force"]}, 0.0)
            p2p = force_error_statistics(contact, "contact_force")["p2p"]
            held = int(np.sum(run.signals["supervisor_status"][1][0] == HOLD))
            label = "no gap" if gap_ms == 0.0 else f"{gap_ms:g} ms gap at {arguments.at:g} s"
            print(
                f"{robot:10s} {label:18s} compensation {100 * (1 - p2p / reference):.1f} %, "
                f"{held} samples held",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
