"""neuroadapt: the per-recording EEG pipeline, its I/O and the closed-loop simulator."""

__version__ = "0.1.0"
