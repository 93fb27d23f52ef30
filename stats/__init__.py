"""Repeated-measures statistics on neuroadapt's tidy tables."""
