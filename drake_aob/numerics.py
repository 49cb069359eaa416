"""Numerical settings shared by the library.

Every matrix this library works with is tiny (at most a few dozen states). A multi-threaded BLAS
spends far longer waking its threads than computing on them: a Fig. 8 sweep took 7.0 s with
OpenBLAS's default two threads on the 2-core CI machine and 0.72 s with one
(``benchmarks/bench_design.py``). :func:`single_threaded_blas` limits BLAS to one thread for the
duration of a batch of such work, through threadpoolctl (the library scikit-learn uses for this).
"""

from __future__ import annotations

from contextlib import AbstractContextManager

from threadpoolctl import threadpool_limits


def single_threaded_blas() -> AbstractContextManager:
    """Context manager: BLAS runs on one thread inside (about 0.1 ms to enter)."""
    return threadpool_limits(limits=1, user_api="blas")
