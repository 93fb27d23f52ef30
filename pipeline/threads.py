"""One BLAS and OpenMP thread, and one instruction set, per process: the same numbers on every machine.

Linear algebra split over threads can sum in a different order, so ICA and what
follows it would change with the machine's core count (NumPy and SciPy each load
their own OpenBLAS, scikit-learn its OpenMP). The pipeline's parallelism is one
recording per process instead. :func:`threadpool_limits` alone reaches only the
libraries loaded when it is called; the environment variables reach those loaded
later, and the processes this one starts.

The libraries also pick their kernels by the CPU they find: NumPy's AVX-512
``exp``/``log``/``tanh``, OpenBLAS's SkylakeX or Zen kernels, torch's AVX-512
operators, MKL's per-vendor paths. Those give other last bits, and ICA and the
agent's learning carry last bits into different results. :data:`INSTRUCTION_SETS`
pins NumPy, OpenBLAS and torch to the x86-64-v3 level (AVX2 and FMA), which all
CPUs that have it then share, and MKL to the branch it keeps on every vendor's CPU.
"""

from __future__ import annotations

import os
import platform
from pathlib import Path

import threadpoolctl

#: The variables the BLAS and OpenMP runtimes read when they load.
THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")

#: What each library reads, once, to choose its kernels, and the x86-64-v3 choice.
INSTRUCTION_SETS = {
    "NPY_DISABLE_CPU_FEATURES": "X86_V4 AVX512_ICL AVX512_SPR",  # NumPy's SIMD loops, read at import
    "OPENBLAS_CORETYPE": "Haswell",  # NumPy's and SciPy's OpenBLAS, read when the library loads
    "ATEN_CPU_CAPABILITY": "avx2",  # torch's vectorised operators
    # torch's MKL: its conditional-reproducibility branch. COMPATIBLE (SSE2 without the approximate rcpps/rsqrtps)
    # is the one branch MKL honours on a CPU not made by Intel; asked for AVX2 there, it falls back to its
    # automatic choice (Intel's oneMKL developer guide), which gave the closed-loop agent other last bits on an
    # AMD EPYC than on an Intel Xeon
    "MKL_CBWR": "COMPATIBLE",
    "ONEDNN_MAX_CPU_ISA": "AVX2",  # torch's oneDNN convolutions
}

#: How many times an idle thread of torch's OpenMP runtime (libgomp) polls before it sleeps (its default
#: 300 000). The classifier trains on two threads for a fixed split of its work; with one core taken by
#: another process the waiting thread's polling took that core's share too, and training the quick
#: preset's network took 124–126 s instead of 39; with 1000 it took 71–75 s, and 35–38 s on an idle
#: machine, the same weights (``benchmarks/bench_training_load.py``; OMP_WAIT_POLICY=PASSIVE: 53–57 s
#: loaded, 51 s idle).
OPENMP_SPIN = {"GOMP_SPINCOUNT": "1000"}

#: The ``/proc/cpuinfo`` flags of x86-64-v3 that the pinned kernels use.
X86_64_V3_FLAGS = frozenset({"avx", "avx2", "fma", "bmi1", "bmi2", "f16c", "movbe"})


def single_threaded_numerics() -> None:
    """Limit every BLAS and OpenMP runtime of this process, and of the processes it starts, to one thread."""
    for name in THREAD_VARIABLES:
        os.environ[name] = "1"
    threadpoolctl.threadpool_limits(limits=1)


#: MNE compiles some kernels with Numba when it is installed (the compiled ICA density brings it), with
#: ``fastmath``: fused and reordered arithmetic whose last bits depend on the CPU. Every dipole fit then moved
#: by up to 0.23 mm between two machines; MNE's NumPy paths give the same bits everywhere.
MNE_KERNELS = {"MNE_USE_NUMBA": "false"}


def mne_numpy_kernels() -> None:
    """Keep MNE on its NumPy kernels (:data:`MNE_KERNELS`), in this process if MNE is not loaded yet and in the
    processes it starts; a value already set is left as it is."""
    for name, value in MNE_KERNELS.items():
        os.environ.setdefault(name, value)


def limit_openmp_spinning() -> None:
    """Let idle OpenMP threads sleep soon (:data:`OPENMP_SPIN`), in the libraries loaded afterwards and the
    processes this one starts; a value already set is left as it is."""
    for name, value in OPENMP_SPIN.items():
        os.environ.setdefault(name, value)


def has_x86_64_v3(cpuinfo: Path = Path("/proc/cpuinfo")) -> bool:
    """Whether this is an x86-64 CPU with every x86-64-v3 flag (read from Linux's ``cpuinfo``)."""
    if platform.machine().lower() not in {"x86_64", "amd64"}:
        return False
    try:
        flags_line = next(line for line in cpuinfo.read_text().splitlines() if line.startswith("flags"))
    except (OSError, StopIteration):
        return False
    return X86_64_V3_FLAGS <= set(flags_line.partition(":")[2].split())


def pin_instruction_sets(cpuinfo: Path = Path("/proc/cpuinfo")) -> bool:
    """Pin the numerical libraries' kernels to x86-64-v3, for this process and the ones it starts.

    A variable already set is left as it is (a user may choose other kernels,
    and then other last bits). Only libraries loaded afterwards follow, so the
    package calls this when it is imported, before NumPy or torch load. On a
    CPU without x86-64-v3 (or not x86 at all) nothing is pinned: forcing those
    kernels there would stop the process with an illegal instruction.

    Parameters
    ----------
    cpuinfo : Path
        Where the CPU's flags are read (Linux).

    Returns
    -------
    bool
        Whether the variables are set.
    """
    if not has_x86_64_v3(cpuinfo):
        return False
    for name, value in INSTRUCTION_SETS.items():
        os.environ.setdefault(name, value)
    return True
