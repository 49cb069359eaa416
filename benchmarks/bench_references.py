"""Wall time of ``drake-aob simulate`` with its reference runs here or in worker processes.

    python benchmarks/bench_references.py [--durations 20 60] [--repeats 2]

A moving-tissue experiment also runs its uncontrolled reference (and, for the periodic AOB or
the feed-forward, the paper's AOB): ``run_experiment(parallel=True)``, what ``simulate`` asks
for, runs them in worker processes when they are long enough and a core is free
(:func:`drake_aob.scenarios.experiment.references_in_workers`), else here after the
scenario's own run. This times the whole command, each way, on the breathing preset (one
reference) and the heart preset with ``aob_periodic`` (two), for each duration, the two ways
alternately in fresh processes (a worker's start-up, the fork server importing the simulation
modules, is part of what is measured), and prints the median wall time of each and their
ratio, with the load average beside: the threshold
(:data:`~drake_aob.scenarios.experiment.PARALLEL_REFERENCES_MIN_SECONDS`) is where the ratio
crosses 1 on a machine with a free core.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

EXPERIMENTS = {
    "breathing": ["breathing"],
    "heart, aob_periodic": ["heart", "--controller", "aob_periodic"],
}

#: The command line run with the references' place forced (argv[1]: "workers" or "here").
PROGRAM = (
    "import sys\n"
    "import drake_aob.scenarios.experiment as experiment\n"
    "experiment.references_in_workers = lambda references: sys.argv[1] == 'workers'\n"
    "from drake_aob.cli.main import main\n"
    "sys.exit(main(sys.argv[2:]))\n"
)


def wall_time(where: str, arguments: list[str]) -> float:
    """Seconds of one ``drake-aob simulate ARGUMENTS --json`` in a fresh process, its
    references run ``where`` ("workers" or "here")."""
    start = time.perf_counter()
    subprocess.run(
        [sys.executable, "-c", PROGRAM, where, "simulate", *arguments, "--json"],
        check=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--durations", type=float, nargs="+", default=[20.0, 60.0])
    parser.add_argument("--repeats", type=int, default=2)
    arguments = parser.parse_args()
    print(f"load average at the start: {os.getloadavg()[0]:.2f}")
    for name, experiment in EXPERIMENTS.items():
        for duration in arguments.durations:
            command = [*experiment, "--duration", f"{duration:g}"]
            here, workers = [], []
            for _ in range(arguments.repeats):
                here.append(wall_time("here", command))
                workers.append(wall_time("workers", command))
            ratio = statistics.median(w / h for w, h in zip(workers, here, strict=True))
            print(
                f"  {name}, {duration:g} s: references here {statistics.median(here):5.1f} s, "
                f"in workers {statistics.median(workers):5.1f} s wall (median of "
                f"{arguments.repeats}; workers / here {ratio:.2f})",
                flush=True,
            )
    print(f"load average at the end: {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
