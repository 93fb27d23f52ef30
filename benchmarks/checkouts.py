"""Timing this checkout against another one, alternately, each run in a fresh process.

The machine drifts (±50 % here), so a benchmark that compares two versions runs them in turn, round after
round, and each run is a fresh interpreter whose ``pipeline`` comes from its checkout (``PYTHONPATH``; the
folder it starts in must not be a checkout, which would come first on ``sys.path``).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

ROOT = Path(__file__).resolve().parents[1]
Result = TypeVar("Result")


def alternate(baseline: Path, rounds: int, arguments: Callable[[str, Path], list[str]],
              read: Callable[[Path], Result], suffix: str = "") -> dict[str, list[Result]]:
    """Run ``python *arguments(name, out)`` for the checkouts ``"baseline"`` and ``"this"`` in turn, ``rounds`` times.

    Parameters
    ----------
    baseline : Path
        The other checkout.
    rounds : int
        How many times each runs.
    arguments : callable
        The command line after ``python`` for the checkout ``name``, writing its result to ``out``.
    read : callable
        Reads a result from ``out`` (called right after its run).
    suffix : str
        The result files' suffix (e.g. ``".npz"``).

    Returns
    -------
    results : dict of str to list
        Each checkout's results, in the order run.
    """
    checkouts = {"baseline": baseline.resolve(), "this": ROOT}
    results: dict[str, list[Result]] = {name: [] for name in checkouts}
    with tempfile.TemporaryDirectory() as folder:
        for round_ in range(rounds):
            for name, checkout in checkouts.items():
                out = Path(folder) / f"{name}-{round_}{suffix}"
                env = {**os.environ, "PYTHONPATH": str(checkout), "OMP_NUM_THREADS": "1"}
                subprocess.run([sys.executable, *arguments(name, out)], cwd=folder, env=env, check=True)
                results[name].append(read(out))
    return results
