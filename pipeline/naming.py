"""BIDS entities of recordings and their derivatives: participant, task and condition from file names."""

from __future__ import annotations

import re
from os import PathLike
from pathlib import Path

from pipeline.errors import InputError

_NAME_PATTERN = re.compile(r"sub-(?P<participant>[^_]+)_(?:.*_)?acq-(?P<condition>[^_]+)_")
_TASK_PATTERN = re.compile(r"(?:^|_)task-(?P<task>[a-zA-Z0-9]+)(?=_)")

#: The folders the workflow writes under a derivatives folder: the derivative dataset, and beside it
#: Snakemake's log and benchmark record of every job, one folder per rule.
WORKFLOW_FOLDERS: dict[str, str] = {"outputs": "neuroadapt", "log": "neuroadapt-logs",
                                    "benchmark": "neuroadapt-benchmarks"}

#: The BIDS task label of each recording role, where the recording's own file name has none (the
#: simulator's labels: the baselines are resting state, the conditions the singularity task).
DEFAULT_TASKS: dict[str, str] = {"eyesopen": "rest", "eyesclosed": "rest", "openloop": "singularity",
                                 "closedloop": "singularity"}


def names_from_path(path: str | PathLike) -> tuple[str, str]:
    """Participant and condition in a BIDS-style name (``sub-01_task-x_acq-closedloop_…``).

    Raises
    ------
    InputError
        If the name holds no ``sub-<id>`` or no ``acq-<condition>``.
    """
    match = _NAME_PATTERN.search(Path(path).name)
    if match is None:
        raise InputError(path, "the name holds no sub-<id> and acq-<condition> (pass them explicitly)")
    return match["participant"], match["condition"]


def task_label(path: str | PathLike, role: str) -> str:
    """The BIDS ``task-`` label of a recording: its file name's, else :data:`DEFAULT_TASKS` of its role.

    The derivatives keep it (``sub-02_task-singularity_acq-closedloop_desc-clean_eeg.fif``).
    """
    match = _TASK_PATTERN.search(Path(path).name)
    return match["task"] if match else DEFAULT_TASKS[role]


def recording_entities(participant: str, task: str, role: str) -> str:
    """The entities every derivative of a recording starts with: ``sub-<id>_task-<task>_acq-<role>``."""
    return f"sub-{participant}_task-{task}_acq-{role}"
