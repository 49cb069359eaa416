"""Draw a ``drake-aob run --log`` LCM log as ``simulate --plot`` draws a run: the force
against the desired one, its error, the control input and the AOB's active state, with the
tool tip's height (the sensor's reading and the joints stand in for the true contact force and
the surface's motion, which a robot does not know).
"""

from __future__ import annotations

import argparse
from pathlib import Path


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("log", type=Path, metavar="FILE.lcmlog", help="a drake-aob run --log")
    parser.add_argument(
        "-o", "--output", type=Path, required=True, metavar="FILE.png", help="the figure"
    )
    parser.add_argument("--overwrite", action="store_true", help="replace the figure")


def run(arguments: argparse.Namespace) -> int:
    from drake_aob.cli.common import figure_path
    from drake_aob.errors import InvalidDataError
    from drake_aob.hardware.lcmlog import read_controller_trace
    from drake_aob.plots.experiments import plot_hardware_log

    path = figure_path(arguments.output, arguments.overwrite, "--output")
    if not arguments.log.is_file():
        raise InvalidDataError(str(arguments.log), "no such file")
    times, signals = read_controller_trace(arguments.log)
    plot_hardware_log(times, signals, path, title=f"{arguments.log.name}: force on the robot")
    print(f"wrote {path}")
    return 0
