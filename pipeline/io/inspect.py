"""Describe one EEG recording or robot log: what ``neuroadapt inspect`` prints.

:func:`inspect_file` reads the file with the pipeline's own readers
(:func:`pipeline.io.eeg.read_raw`, :func:`pipeline.io.robot.read_robot_log`),
so what it reports is what the pipeline will see. Markers are the
annotations, leaving out the ``BAD boundary``/``EDGE boundary`` pairs that
mark gaps in a recording; for a robot log they are the ``/markers`` topic and
the channels are the state table's columns, sampled at the measured rate.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.io.xdf import BOUNDARY_LABELS

#: Keys of the summary, in order.
SUMMARY_KEYS = ("format", "n_channels", "ch_names", "sfreq", "n_samples", "duration_s", "n_markers", "marker_labels")


def _summary(fmt: str, ch_names: list[str], sfreq: float, n_samples: int, markers: list[str]) -> dict[str, Any]:
    return {
        "format": fmt,
        "n_channels": len(ch_names),
        "ch_names": list(ch_names),
        "sfreq": float(sfreq),
        "n_samples": int(n_samples),
        "duration_s": float(n_samples / sfreq) if sfreq > 0 else 0.0,
        "n_markers": len(markers),
        "marker_labels": sorted(set(markers)),
    }


def _inspect_robot_log(path: Path) -> dict[str, Any]:
    from pipeline.io.robot import read_robot_log
    from pipeline.io.ros2 import is_ros2_mcap, ros2_topics

    ros2 = path.name.lower().endswith(".mcap") and is_ros2_mcap(path)
    log = read_robot_log(path)
    times = log.state["t"].to_numpy(float)
    sfreq = 1.0 / float(np.median(np.diff(times))) if len(times) > 1 else 0.0
    fmt = "ROS 2 bag (MCAP)" if ros2 else "MCAP robot log" if path.name.lower().endswith(".mcap") else "robot log table"
    summary = _summary(fmt, list(log.state.columns), sfreq, len(times), log.markers["label"].tolist())
    if ros2:
        summary["topics"] = ros2_topics(path)
    return summary


def inspect_file(path: str | os.PathLike) -> dict[str, Any]:
    """Summarise a recording or robot log.

    Parameters
    ----------
    path : path-like
        An EEG file of a format :func:`pipeline.io.eeg.read_raw` reads, or a robot log
        (``.mcap``: ours or a ROS 2 bag; ``.csv``/``.tsv``).

    Returns
    -------
    dict
        The keys :data:`SUMMARY_KEYS`: ``format``, ``n_channels``,
        ``ch_names``, ``sfreq`` (Hz), ``n_samples``, ``duration_s``,
        ``n_markers`` and ``marker_labels`` (sorted, unique); for a ROS 2 bag also
        ``topics``, one ``{topic, type, encoding, n_messages, rate_hz}`` per topic
        (:func:`pipeline.io.ros2.ros2_topics`).

    Raises
    ------
    InputError
        If the file cannot be read (see the readers).
    """
    from pipeline.io.eeg import read_raw, recording_format

    path = Path(path)
    from pipeline.io.robot import TABLE_SUFFIXES

    if path.name.lower().endswith((".mcap", *TABLE_SUFFIXES)):
        return _inspect_robot_log(path)
    fmt = recording_format(path)
    raw = read_raw(path, preload=False)
    markers = [d for d in raw.annotations.description if d not in BOUNDARY_LABELS]
    return _summary(fmt, raw.ch_names, raw.info["sfreq"], raw.n_times, markers)


def format_summary(summary: dict[str, Any]) -> str:
    """The summary as a readable table of two columns (long lists wrapped)."""
    import textwrap

    rows = [
        ("format", summary["format"]),
        ("channels", f"{summary['n_channels']}: {', '.join(summary['ch_names'])}"),
        ("sampling rate", f"{summary['sfreq']:g} Hz"),
        ("samples", f"{summary['n_samples']} ({summary['duration_s']:.3f} s)"),
        ("markers", f"{summary['n_markers']}"
                    + (f": {', '.join(repr(label) for label in summary['marker_labels'])}"
                       if summary["marker_labels"] else "")),
    ]
    rows += [("topic", f"{topic['topic']}: {topic['type']}, {topic['n_messages']} messages, "
                       f"{topic['rate_hz']:.4g} Hz") for topic in summary.get("topics", [])]
    width = max(len(name) for name, _ in rows)
    lines = []
    for name, value in rows:
        wrapped = textwrap.wrap(value, 100 - width - 2) or [""]
        lines.append(f"{name:<{width}}  {wrapped[0]}")
        lines.extend(f"{'':<{width}}  {more}" for more in wrapped[1:])
    return "\n".join(lines)
