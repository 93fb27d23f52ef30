"""Freed memory kept for the next array, so that large arrays cost no page faults.

glibc's ``malloc`` serves an allocation above its mmap threshold (at most 32 MB when the
threshold adapts) with fresh pages from the kernel and returns them on ``free``: every new
array of that size is zero-filled again, page by page. ICA's arrays are one such size (31
components × 150 000 samples × 8 bytes = 37 MB) and picard makes several per iteration, so a
15-minute recording's fit took half a million page faults and 2.6 s of system time in 17 s
(``benchmarks/bench_ica.py``, ``docs/speed.md``). With both thresholds at 1 GiB the memory is
kept and reused: 21 000 faults, 0.5 s, the peak resident memory 6 % higher, the same bits.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os

#: Arrays up to this size are kept on the heap after ``free`` (the mmap threshold) and the heap
#: is not given back to the kernel until this much of it is free (the trim threshold).
KEPT_BYTES = 1 << 30

#: The environment variables glibc reads when a process starts, for the processes this one starts.
MALLOC_VARIABLES = {"MALLOC_MMAP_THRESHOLD_": str(KEPT_BYTES), "MALLOC_TRIM_THRESHOLD_": str(KEPT_BYTES)}

#: ``mallopt`` parameters (glibc's ``malloc.h``).
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3


def keep_freed_memory() -> bool:
    """Keep freed memory for reuse, in this process (glibc's ``mallopt``) and in the processes it starts.

    A variable already set is left as it is, and this process follows it too. Elsewhere than glibc
    nothing changes.

    Returns
    -------
    bool
        Whether this process's allocator took the setting.
    """
    settings = {parameter: os.environ.setdefault(name, value)
                for parameter, (name, value) in zip((M_MMAP_THRESHOLD, M_TRIM_THRESHOLD), MALLOC_VARIABLES.items())}
    library = ctypes.util.find_library("c")
    try:
        mallopt = ctypes.CDLL(library).mallopt if library else None
    except (OSError, AttributeError):  # not glibc (musl, macOS, Windows)
        mallopt = None
    if mallopt is None or not all(value.isdigit() for value in settings.values()):
        return False
    return all([bool(mallopt(parameter, int(value))) for parameter, value in settings.items()])
