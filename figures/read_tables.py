"""Reading the tidy tables the figures are drawn from (docs/design.md, "Files"), with clear errors."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import pandas as pd

from pipeline.errors import InputError
from pipeline.table_schemas import BANDPOWER, DIPOLES

#: Columns each input table must have.
BANDPOWER_COLUMNS = BANDPOWER.names
BEHAVIOUR_COLUMNS = ("participant", "condition", "segment", "measure", "value")
DIPOLE_COLUMNS = DIPOLES.names
POSTHOC_COLUMNS = ("analysis", "condition", "target", "A", "B", "p_lsd")
RL_COLUMNS = ("participant", "trial", "action", "actor_loss", "critic_loss")
QUESTIONNAIRE_COLUMNS = ("participant_id", "q1_used_robot_arm", "q2_knows_robot_arms", "q3_knows_singularity")

#: Identifier columns read as text (labels such as "01" keep their zeros).
_TEXT_COLUMNS = ("participant", "participant_id", "condition", "segment", "band", "channel", "measure", "a", "b")


def check_columns(frame: pd.DataFrame, required: Sequence[str], path: str | os.PathLike | None = None) -> None:
    """Raise :class:`InputError` naming the missing columns, if any."""
    missing = [name for name in required if name not in frame.columns]
    if missing:
        raise InputError(path, f"missing column(s) {', '.join(missing)}; has {', '.join(map(str, frame.columns))}")


def read_table(path: str | os.PathLike, required: Sequence[str]) -> pd.DataFrame:
    """Read a tab-separated table and check its columns.

    Identifier columns are read as text; ``n/a`` is missing.

    Raises
    ------
    InputError
        If the file is missing, unreadable, empty or lacks a required column.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError(path, "the table does not exist")
    try:
        frame = pd.read_csv(path, sep="\t", na_values=["n/a"], keep_default_na=False,
                            dtype={name: str for name in _TEXT_COLUMNS})
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise InputError(path, f"cannot read the table: {err}") from err
    check_columns(frame, required, path)
    if frame.empty:
        raise InputError(path, "the table has no rows")
    return frame
