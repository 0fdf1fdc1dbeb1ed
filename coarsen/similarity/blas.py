"""One BLAS thread for the similarity solver.

Why: the solver does many small dense solves and matrix products (n ~ 1000-1700); a threaded
BLAS only adds synchronisation and, on a busy machine, contention (the timings with the
default threads and with one: docs/science/work_precision.md, "What one BLAS thread buys the
similarity solver", ``python analysis/benchmarks/bench_similarity_threads.py``). The
limit is applied with threadpoolctl (which sees every BLAS that numpy and scipy loaded) for the
duration of a solve and restored afterwards, so a caller's own settings are untouched.
"""

from __future__ import annotations

from threadpoolctl import threadpool_limits

__all__ = ["one_blas_thread"]


def one_blas_thread():
    """Context manager limiting every loaded BLAS to one thread inside the ``with`` block."""
    return threadpool_limits(limits=1, user_api="blas")
