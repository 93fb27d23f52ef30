"""One BLAS and OpenMP thread per process: the same numbers on every machine.

Linear algebra split over threads can sum in a different order, so ICA and what
follows it would change with the machine's core count (NumPy and SciPy each load
their own OpenBLAS, scikit-learn its OpenMP). The pipeline's parallelism is one
recording per process instead. :func:`threadpool_limits` alone reaches only the
libraries loaded when it is called; the environment variables reach those loaded
later, and the processes this one starts.
"""

from __future__ import annotations

import os

import threadpoolctl

#: The variables the BLAS and OpenMP runtimes read when they load.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def single_threaded_numerics() -> None:
    """Limit every BLAS and OpenMP runtime of this process, and of the processes it starts, to one thread."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"
    threadpoolctl.threadpool_limits(limits=1)
