"""The fault matrix: every fault on breathing and heart motion, the paper's and the periodic AOB.

    python examples/fault_matrix.py [--workers 2] [--json FILE] [--quick] [--link]

Each cell is a 10 s run of the experiment's preset with the safety supervisor on (force limit
5 N) and one fault at t = 6 s at its default parameters (drake_aob.faults), beside the same run
without a fault ("none"). Prints the matrix as markdown, first compactly (one row per fault: the
maximum true contact force after the fault, the time above the limit if any, the detection
time), then one row per cell (NaN-free, the samples above the limit, when the supervisor first
reacted and to what, when it handed back to the controller). --link runs the faults of the LCM
link instead (drake_aob.hardware.link: each cell both halves over LCM in lockstep, the link
watchdog on) on breathing and heart motion with the paper's AOB, 4 s runs with the fault at
2 s (with --quick: breathing only, 2 s runs with the fault at 1 s). --json writes the cells
as well (refusing to overwrite a file).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from drake_aob.studies.fault_matrix import (
    LINK_FAULTS,
    as_json,
    compact_table,
    fault_matrix,
    markdown_table,
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--json", type=Path, metavar="FILE")
    parser.add_argument(
        "--quick", action="store_true", help="a smoke run: three faults on breathing, 2 s runs"
    )
    parser.add_argument("--link", action="store_true", help="the faults of the LCM link")
    arguments = parser.parse_args()
    if arguments.json is not None and arguments.json.exists():
        parser.error(f"--json {arguments.json} exists; choose another file")

    def report(cell) -> None:
        print(f"  {cell.experiment} {cell.controller} {cell.fault}", file=sys.stderr)

    if arguments.link:
        # 4 s runs, the fault at 2 s: a lockstep run costs several times a simulate run.
        options = {"controllers": ("aob",), "faults": ("none", *LINK_FAULTS)}
        options |= {"start": 2.0, "duration": 4.0}
        if arguments.quick:
            options |= {"experiments": ("breathing",), "start": 1.0, "duration": 2.0}
    elif arguments.quick:
        options = {"experiments": ("breathing",), "controllers": ("aob",), "start": 1.0}
        options |= {"faults": ("none", "spike", "nan"), "duration": 2.0}
    else:
        options = {}
    cells = fault_matrix(workers=arguments.workers, progress=report, **options)
    print(compact_table(cells))
    print()
    print(markdown_table(cells))
    if arguments.json is not None:
        arguments.json.write_text(json.dumps(as_json(cells), indent=2) + "\n")


if __name__ == "__main__":
    main()
