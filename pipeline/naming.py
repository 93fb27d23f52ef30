"""Participant and condition from the names of recordings and derivatives."""

from __future__ import annotations

import re
from os import PathLike
from pathlib import Path

from pipeline.errors import InputError

_NAME_PATTERN = re.compile(r"sub-(?P<participant>[^_]+)_(?:.*_)?acq-(?P<condition>[^_]+)_")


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
