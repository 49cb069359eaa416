"""Run the scenario's controller on a robot over LCM, in real time: the status of the robot's
driver and the force/torque sensor in, joint commands out every period, the safety supervisor
always on. Start-up waits for the first status (exit 2 if none comes), holds the measured pose
for 0.25 s, approaches the tissue slowly until contact, then controls the force; at
--duration, Ctrl-C or SIGTERM it retracts and stops (exit 0; 130 after Ctrl-C, 143 after
SIGTERM). Prints the timing report: cycles, missed periods, compute time, status-to-command
latency, max force. Each cycle is one compiled call (the arm's kinematics and dynamics, the
watchdog, the supervisor, the AOB and the law): run runs the supervised AOB and the periodic AOB,
with or without the feed-forward, the periodic one on rates known on the robot's side (constants:
--heart-rate and --respiration-rate, or a breathing motion's frequency), and refuses other
controllers and rate sources (an ECG, tracked, blind) in one line naming what it runs. --warm-up
compiles the kernels (or loads them from the cache) and exits.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from drake_aob.cli.common import finite_float, print_json, print_summary, writable_path

#: Drake's default LCM URL (multicast on the local network, TTL 0: this machine only).
DEFAULT_LCM_URL = "udpm://239.255.76.67:7667?ttl=0"


def add_link_arguments(parser: argparse.ArgumentParser, *, robot_required: bool = True) -> None:
    """The arguments ``run`` and ``sim-robot`` share (``run`` checks ``--robot`` itself:
    ``--warm-up`` needs none)."""
    from drake_aob.hardware.robots import FORCE_CHANNEL, ROBOTS

    parser.add_argument("--robot", required=robot_required, choices=tuple(ROBOTS), help="the arm")
    parser.add_argument(
        "--lcm",
        default=DEFAULT_LCM_URL,
        metavar="URL",
        help=f"LCM URL (default {DEFAULT_LCM_URL}; memq:// stays in the process)",
    )
    parser.add_argument(
        "--experiment",
        default="breathing",
        choices=("static", "breathing", "heart"),
        help="the preset scenario (default breathing)",
    )
    parser.add_argument("--scenario", type=Path, metavar="FILE.yaml", help="scenario file")
    parser.add_argument(
        "--duration", type=finite_float, metavar="S", help="seconds of force control"
    )
    parser.add_argument("--status-channel", metavar="NAME", help="default: the driver's")
    parser.add_argument("--command-channel", metavar="NAME", help="default: the driver's")
    parser.add_argument(
        "--force-channel",
        default=FORCE_CHANNEL,
        metavar="NAME",
        help=f"the force sensor's lcmt_force_torque channel (default {FORCE_CHANNEL})",
    )
    parser.add_argument("--json", action="store_true", help="print one JSON document on stdout")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from drake_aob.cli.simulate import CONTROLLER_CHOICES, PERIODIC

    add_link_arguments(parser, robot_required=False)
    parser.add_argument(
        "--controller",
        choices=CONTROLLER_CHOICES,
        help="the scenario's controller by name (run computes the AOBs: the periodic ones on "
        "known constant rates; it refuses the others, naming the ones it runs)",
    )
    parser.add_argument(
        "--heart-rate",
        type=finite_float,
        metavar="HZ",
        help=f"{PERIODIC}: the constant known heart rate, Hz (run has no ECG)",
    )
    parser.add_argument(
        "--respiration-rate",
        type=finite_float,
        metavar="HZ",
        help=f"{PERIODIC}: the constant known respiration rate, Hz (the ventilator setting)",
    )
    parser.add_argument(
        "--warm-up",
        action="store_true",
        help="compile the controller's kernels (or load them from the cache), print what it "
        "took, and exit",
    )
    parser.add_argument(
        "--status-timeout",
        type=finite_float,
        default=5.0,
        metavar="S",
        help="wait this long for the first status (default 5 s)",
    )
    parser.add_argument(
        "--stale-after",
        type=finite_float,
        default=5e-3,
        metavar="S",
        help="a link without a new sample this long is stale: hold (default 0.005 s)",
    )
    parser.add_argument("--log", type=Path, metavar="FILE.lcmlog", help="write an LCM log")
    parser.add_argument(
        "--overwrite", action="store_true", help="replace the log file if it exists"
    )


def link_setup(arguments: argparse.Namespace):
    """``(scenario, driver, lcm, channels)`` from the shared arguments (errors first)."""
    from drake_aob.cli.simulate import scenario_from_arguments
    from drake_aob.errors import InvalidParameterError, require_positive
    from drake_aob.hardware.robots import robot_driver

    driver = robot_driver(arguments.robot)
    if arguments.duration is not None:
        require_positive("--duration", arguments.duration, "s")
    # --duration is the time on the robot, not the scenario's: its metrics window stays.
    scenario = scenario_from_arguments(argparse.Namespace(**{**vars(arguments), "duration": None}))
    scenario.arm.model = driver.name
    from pydrake.lcm import DrakeLcm

    from drake_aob.hardware.processes import Channels

    try:
        lcm = DrakeLcm(arguments.lcm)
    except RuntimeError:
        raise InvalidParameterError(
            "--lcm", arguments.lcm, "an LCM URL (memq://, or udpm://ADDRESS:PORT?ttl=N)"
        ) from None
    channels = Channels(
        arguments.status_channel or driver.status_channel,
        arguments.command_channel or driver.command_channel,
        arguments.force_channel,
    )
    return scenario, driver, lcm, channels


def warm_up(arguments: argparse.Namespace) -> int:
    """Compile or load the kernels; print the seconds (the import of numba and the kernels
    included)."""
    import time

    begin = time.perf_counter()
    from drake_aob.kernels.warmup import warm_up as compile_kernels

    imported = time.perf_counter() - begin
    seconds = compile_kernels()
    summary = {
        "import_s": imported,
        "kernels_s": seconds["total"],
        "kernels": len(seconds) - 1,
        "slowest_kernel": max((name for name in seconds if name != "total"), key=seconds.get),
    }
    if arguments.json:
        print_json(summary)
    else:
        print(
            f"{summary['kernels']} kernels compiled or loaded from the cache in "
            f"{summary['kernels_s']:.2f} s (import {summary['import_s']:.2f} s; slowest: "
            f"{summary['slowest_kernel']})"
        )
    return 0


def run(arguments: argparse.Namespace) -> int:
    from drake_aob.errors import InvalidParameterError, require_positive

    if arguments.warm_up:
        return warm_up(arguments)
    if arguments.robot is None:
        raise InvalidParameterError("--robot", None, "one of the arms (or --warm-up alone)")

    log = writable_path(arguments.log, arguments.overwrite, "--log") if arguments.log else None
    require_positive("--status-timeout", arguments.status_timeout, "s")
    try:
        scenario, driver, lcm, channels = link_setup(arguments)
        from drake_aob.hardware.realtime import run_controller
        from drake_aob.hardware.sample_loop import build_controller_process

        process = build_controller_process(
            scenario, driver, lcm, channels, stale_after=arguments.stale_after
        )
        duration = arguments.duration if arguments.duration is not None else scenario.duration
        report = run_controller(process, duration, status_timeout=arguments.status_timeout, log=log)
    except KeyboardInterrupt as error:
        from drake_aob.processes import signal_of

        print("drake-aob run: interrupted before force control", file=sys.stderr)
        return 128 + signal_of(error)
    print_summary(report.summary(), arguments.json)
    return report.exit_status()
