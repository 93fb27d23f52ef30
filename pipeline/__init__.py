"""neuroadapt: the per-recording EEG pipeline, its I/O and the closed-loop simulator."""

from pipeline.threads import limit_openmp_spinning, pin_instruction_sets

# Before NumPy or torch load: they choose their kernels once, by the CPU they find, and torch's OpenMP
# runtime reads how long its idle threads poll.
pin_instruction_sets()
limit_openmp_spinning()

__version__ = "0.1.0"
