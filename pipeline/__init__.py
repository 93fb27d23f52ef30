"""neuroadapt: the per-recording EEG pipeline, its I/O and the closed-loop simulator."""

from pipeline.threads import limit_openmp_spinning, mne_numpy_kernels, pin_instruction_sets

# Before NumPy, torch or MNE load: they choose their kernels once, by the CPU they find (MNE whether to
# compile its own), and torch's OpenMP runtime reads how long its idle threads poll.
pin_instruction_sets()
mne_numpy_kernels()
limit_openmp_spinning()

__version__ = "0.1.0"
