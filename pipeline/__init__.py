"""neuroadapt: the per-recording EEG pipeline, its I/O and the closed-loop simulator."""

from pipeline.threads import pin_instruction_sets

# Before NumPy or torch load: they choose their kernels once, by the CPU they find.
pin_instruction_sets()

__version__ = "0.1.0"
