"""What a worker process costs before its first task: the library's pool against a plain one.

    python benchmarks/bench_workers.py [--workers 2]

Every study (simulate's references, compare, the fault matrix, the Monte Carlo's Dask workers)
runs its simulations in worker processes. A worker forked from the library's fork server
(:func:`drake_aob.processes.process_pool`) finds the simulation modules imported; a worker of a
plain ``spawn`` pool imports them itself. Prints each worker's CPU time (its own clock, so
other load on the machine does not count) when its first task, which imports the simulation
modules, has run, and the wall time from creating the pool to the last result.
"""

from __future__ import annotations

import argparse
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor


def first_task(_: int) -> float:
    import drake_aob.scenarios.experiment  # noqa: F401  (what every simulation task imports)

    return time.process_time()


def measure(pool: ProcessPoolExecutor, workers: int) -> tuple[list[float], float]:
    start = time.perf_counter()
    with pool:
        cpu = list(pool.map(first_task, range(workers)))
    return cpu, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2, help="workers per pool (default 2)")
    workers = parser.parse_args().workers

    from drake_aob.processes import process_pool

    def report(name: str, pool: ProcessPoolExecutor) -> None:
        cpu, wall = measure(pool, workers)
        seconds = ", ".join(f"{value:.2f}" for value in cpu)
        print(f"{name:>13}: worker CPU before its first result {seconds} s; wall {wall:.1f} s")

    report(
        "spawn pool", ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("spawn"))
    )
    report("library pool", process_pool(workers))
    # The fork server outlives a pool: the next pool's workers fork from it at once.
    report("again", process_pool(workers))


if __name__ == "__main__":
    main()
