"""Reading the tidy tables without losing levels, and checking every unit has every level.

pandas turns the strings ``"None"``, ``"NA"``, ``"n/a"``, ``"null"`` … into NaN
by default, and ``groupby`` then drops those rows without a word: a band
called "None" or a participant "NA" would vanish from an ANOVA that still
runs. Tables are therefore read with ``keep_default_na=False`` and string
level columns (only the value columns may hold ``n/a``, which
:func:`pipeline.io.atomic.write_tsv` writes for missing values), and before
any test :func:`incomplete_units` lists every unit that lacks a level.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from itertools import product
from os import PathLike

import numpy as np
import pandas as pd

from pipeline.errors import InputError
from pipeline.table_schemas import BANDPOWER, BEHAVIOUR_SAMPLES

#: Level and value columns of ``group/bandpower.tsv``.
BANDPOWER_LEVELS = BANDPOWER.level_names
BANDPOWER_VALUES = BANDPOWER.value_names
#: Level and value columns of ``group/behaviour.tsv``.
BEHAVIOUR_LEVELS = ("participant", "condition", "segment", "measure")
BEHAVIOUR_VALUES = ("value",)
#: Level and value columns of the per-sample behaviour table.
SAMPLE_LEVELS = BEHAVIOUR_SAMPLES.level_names
SAMPLE_VALUES = BEHAVIOUR_SAMPLES.value_names

_MISSING = "n/a"


def read_table(path: str | PathLike, levels: Sequence[str], values: Sequence[str]) -> pd.DataFrame:
    """Read a tidy TSV keeping every level as written.

    Parameters
    ----------
    path : path-like
        The table.
    levels : sequence of str
        Columns read as strings, exactly as written (no NaN conversion).
    values : sequence of str
        Numeric columns; ``n/a`` becomes NaN, anything else unparsable is an error.

    Raises
    ------
    InputError
        If the file cannot be read, lacks a column, has an empty level or a
        value that is not a number.
    """
    try:
        header = pd.read_csv(path, sep="\t", nrows=0).columns
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as err:
        raise InputError(path, f"cannot read the table: {err}") from None
    missing = [c for c in (*levels, *values) if c not in header]
    if missing:
        raise InputError(path, f"lacks the columns {missing} (has {list(header)})")
    try:
        frame = pd.read_csv(path, sep="\t", keep_default_na=False, na_values={c: [_MISSING] for c in values},
                            dtype={**{c: str for c in levels}, **{c: float for c in values}})
    except (OSError, pd.errors.ParserError, UnicodeDecodeError) as err:  # ParserError is a ValueError: first
        raise InputError(path, f"cannot read the table: {err}") from None
    except ValueError:
        raise InputError(path, _first_non_number(path, values)) from None
    for column in levels:
        if (frame[column] == "").any():
            raise InputError(path, f"empty {column!r} in {int((frame[column] == '').sum())} rows")
    return frame


def _first_non_number(path: str | PathLike, values: Sequence[str]) -> str:
    """Describe the first value column holding text that is not a number."""
    frame = pd.read_csv(path, sep="\t", keep_default_na=False, dtype=str, usecols=list(values))
    for column in values:
        text = frame[column].str.strip()
        bad = pd.to_numeric(text.where(text != _MISSING), errors="coerce").isna() & (text != _MISSING)
        if bad.any():
            return f"{column!r} is not a number in {int(bad.sum())} rows, e.g. {text[bad].iloc[0]!r}"
    return f"a value column {list(values)} is not numeric"


def check_levels(frame: pd.DataFrame, expected: Mapping[str, Sequence[str]], path: str | PathLike | None = None) -> None:
    """Raise if a level column holds NaN or lacks an expected level altogether.

    Parameters
    ----------
    frame : DataFrame
        A tidy table.
    expected : mapping
        ``{column: levels}`` that must all be present (e.g. the bands of the parameters).
    path : path-like | None
        Named in the error.

    Raises
    ------
    InputError
        A level lost on loading (NaN) or never written.
    """
    for column, levels in expected.items():
        if frame[column].isna().any():
            raise InputError(path, f"{int(frame[column].isna().sum())} rows have no {column!r} "
                                   "(a level such as 'None' or 'NA' read as missing?)")
        absent = [level for level in levels if level not in set(frame[column])]
        if absent:
            raise InputError(path, f"the {column!r} levels {absent} are missing (present: {sorted(set(frame[column]))})")


def incomplete_units(frame: pd.DataFrame, unit: str, factors: Sequence[str], dv: str) -> dict[str, str]:
    """Units that lack a combination of the factors' levels, or have no value for one.

    Every unit must have exactly one finite ``dv`` for every combination of the
    levels of ``factors`` seen in the whole table.

    Returns
    -------
    problems : dict
        ``{unit: what is missing or duplicated}``; empty when the design is complete.
    """
    levels = [sorted(frame[f].dropna().unique()) for f in factors]
    full = pd.MultiIndex.from_tuples(list(product(*levels)), names=list(factors))
    problems = {}
    for name, rows in frame.groupby(unit, sort=True):
        keys = pd.MultiIndex.from_frame(rows[list(factors)])
        finite = np.isfinite(rows[dv].to_numpy(float))
        missing = full.difference(keys[finite])
        duplicated = keys[keys.duplicated()].unique()
        parts = []
        if len(missing):
            parts.append(f"no {dv} for {_describe(missing, factors)}")
        if len(duplicated):
            parts.append(f"more than one {dv} for {_describe(duplicated, factors)}")
        if parts:
            problems[str(name)] = "; ".join(parts)
    return problems


def _describe(index: pd.MultiIndex, factors: Sequence[str], limit: int = 4) -> str:
    items = [", ".join(f"{f}={v}" for f, v in zip(factors, key)) for key in index[:limit]]
    more = f" and {len(index) - limit} more" if len(index) > limit else ""
    return "; ".join(f"({item})" for item in items) + more
