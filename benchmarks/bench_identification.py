"""Time to identify all six tissue models on a 10 s, 1 kHz relaxation test.

    python benchmarks/bench_identification.py [--repeats 20]

Prints the median and best wall time of `identify_all` over the repeats, and the share of the
fractional model (its Grunwald-Letnikov sum over a 10 s memory is the costliest regression).
"""

from __future__ import annotations

import argparse
import statistics
import time

from drake_aob.tissue.identification import identify, identify_all
from drake_aob.tissue.specimens import SPECIMENS, RelaxationProtocol, generate_relaxation_tests


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    arguments = parser.parse_args()
    specimen = SPECIMENS["heart-like"]
    protocol = RelaxationProtocol(step_depth=0.010, duration=10.0, sample_period=1e-3)
    (test,), _ = generate_relaxation_tests(specimen.model, protocol, 1, seed=0)
    identify_all(test)  # warm-up: imports and caches
    timings, fractional = [], []
    for _ in range(arguments.repeats):
        start = time.perf_counter()
        identify_all(test)
        timings.append(time.perf_counter() - start)
        start = time.perf_counter()
        identify(test, "fractional")
        fractional.append(time.perf_counter() - start)
    print(
        f"identify all six models, {test.num_samples} samples (10 s at 1 kHz): "
        f"median {1e3 * statistics.median(timings):.2f} ms, best {1e3 * min(timings):.2f} ms "
        f"over {arguments.repeats} runs"
    )
    print(f"  of which fractional: median {1e3 * statistics.median(fractional):.2f} ms")


if __name__ == "__main__":
    main()
