"""Monte Carlo on Dask: the speed-up of two local workers over one, and the cost of a run.

    python benchmarks/bench_montecarlo.py [--runs 16] [--duration 5]

Draws ``--runs`` runs from the default distribution (``--duration`` s each, errors after a
fifth of it) and runs them on a LocalCluster of one worker, then of two (wall time from the
cluster's start to the last result, so the start-up counts), checks that both give the same
records, and prints the wall times, the speed-up (issue 12's target: >= 1.7x on two cores) and
the wall time per run on one worker, per simulated second of a run (each run simulates its
reference too).
"""

from __future__ import annotations

import argparse
import dataclasses
import time

from drake_aob.scenarios.scenario import preset
from drake_aob.studies import montecarlo


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=16)
    parser.add_argument("--duration", type=float, default=5.0)
    arguments = parser.parse_args()
    distribution = dataclasses.replace(
        montecarlo.load_distribution(),
        duration=arguments.duration,
        metrics_start=arguments.duration / 5.0,
    )
    specs = montecarlo.draw_runs(distribution, arguments.runs, seed=0)
    jobs = montecarlo.make_jobs(preset("breathing"), distribution, specs)
    walls, results = {}, {}
    for workers in (1, 2):
        start = time.perf_counter()
        results[workers] = montecarlo.run_on_dask(jobs, workers=workers)
        walls[workers] = time.perf_counter() - start
    print(
        f"Monte Carlo: {arguments.runs} runs of {arguments.duration:g} s (default distribution), "
        f"LocalCluster"
    )
    for workers, wall in walls.items():
        print(f"  {workers} worker{'s' if workers > 1 else ' '}  {wall:7.1f} s wall")
    print(f"  speed-up  x{walls[1] / walls[2]:.2f} (target >= 1.7 on two cores)")
    per_run = walls[1] / arguments.runs
    print(
        f"  per run   {per_run:.2f} s on one worker, {per_run / arguments.duration:.2f} s per "
        "simulated s (the run and its reference)"
    )
    print(f"  identical records on 1 and 2 workers: {results[1] == results[2]}")


if __name__ == "__main__":
    main()
