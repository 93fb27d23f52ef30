"""Numbers, tables and verdicts of the HTML report, formatted for people.

A report reader should see ``6.3 %``, ``0.0628`` (not ``0.06279780931878642``), ``yes``/``no``
(not True/False), ``n/a`` (not None or NaN), participant ``01`` (not ``1``), and tables that
scroll sideways instead of being clipped.
"""

from __future__ import annotations

import html
import math
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from stats.sentences import format_p

#: Significant digits of a plain number.
DIGITS = 3
#: Words for the conditions (recording roles).
CONDITION_WORDS = {"eyesopen": "eyes open", "eyesclosed": "eyes closed", "openloop": "open loop",
                   "closedloop": "closed loop"}
#: Columns that hold identifiers: printed as they are (participant "01" stays "01").
TEXT_COLUMNS = ("participant", "participant_id", "condition", "segment", "band", "channel", "measure", "analysis",
                "target", "by", "A", "B", "a", "b", "effect", "status", "stage", "scope", "reason", "unit")
#: CSS the report adds: wide tables scroll instead of being clipped, badges for verdicts.
REPORT_CSS = """
.na-table { overflow-x: auto; max-width: 100%; }
.na-table table { width: auto; font-size: 0.85rem; }
.na-table td, .na-table th { white-space: nowrap; padding: 0.1rem 0.5rem; }
.na-verdict { font-size: 0.85rem; margin: 0 0.3rem 0.3rem 0; padding: 0.25rem 0.5rem; }
.na-summary p, .na-summary li { margin-bottom: 0.15rem; font-size: 0.9rem; }
.na-summary h5 { margin: 0.4rem 0 0.2rem 0; font-size: 1rem; }
.na-summary dl { margin-bottom: 0.2rem; font-size: 0.85rem; }
.na-summary dt { float: left; clear: left; width: 8.5rem; font-weight: 600; }
.na-summary dd { margin-left: 8.5rem; margin-bottom: 0; overflow-wrap: anywhere; }
.na-ic-rejected { background: #fde2e1 !important; }
.na-ic td { white-space: normal; vertical-align: middle; }
.na-ic img { max-width: 100%; height: auto; }
"""


def number(value: Any, digits: int = DIGITS) -> str:
    """A value as a person reads it: ``0.0628``, ``1,234``, ``12.3``, ``yes``, ``n/a``."""
    if value is None:
        return "n/a"
    if isinstance(value, (bool, np.bool_)):
        return "yes" if value else "no"
    if isinstance(value, (int, np.integer)):
        return f"{int(value):,}"
    if isinstance(value, (float, np.floating)):
        value = float(value)
        if not math.isfinite(value):
            return "n/a"
        if value == int(value) and abs(value) < 1e6:
            return f"{int(value):,}"
        magnitude = math.floor(math.log10(abs(value)))
        decimals = max(0, digits - 1 - magnitude)
        return f"{value:,.{decimals}f}" if magnitude >= -3 else f"{value:.{digits - 1}e}"
    if isinstance(value, Mapping):
        return "; ".join(f"{key}: {number(item, digits)}" for key, item in value.items()) or "none"
    if isinstance(value, (list, tuple, np.ndarray)):
        return ", ".join(number(item, digits) for item in value) or "none"
    return str(value)


def percent(share: float | None, digits: int = 1) -> str:
    """A share (0–1) as ``6.3 %``."""
    if share is None or not math.isfinite(float(share)):
        return "n/a"
    return f"{100 * float(share):.{digits}f} %"


def points(difference: float | None, digits: int = 1) -> str:
    """A difference of two shares in percentage points: ``+1.5 points``."""
    if difference is None or not math.isfinite(float(difference)):
        return "n/a"
    return f"{100 * float(difference):+.{digits}f} points"


def p_value(p: float | None) -> str:
    """A p-value in the study's style (``.026``, ``< .001``)."""
    return format_p(float("nan") if p is None else float(p)).removeprefix("p ").removeprefix("= ")


def condition_words(condition: str) -> str:
    """``closedloop`` → ``closed loop``."""
    return CONDITION_WORDS.get(condition, condition)


def escape(text: Any) -> str:
    """HTML-escaped text."""
    return html.escape(str(text))


def note(text: str) -> str:
    """A muted remark."""
    return f'<p class="text-muted"><em>{escape(text)}</em></p>'


def table(frame: pd.DataFrame, *, formats: Mapping[str, Any] | None = None,
          row_classes: Sequence[str] | None = None) -> str:
    """A table whose cells are formatted for people, in a box that scrolls sideways when wide.

    Parameters
    ----------
    frame : DataFrame
        The rows; identifier columns (:data:`TEXT_COLUMNS`) are printed as they are.
    formats : mapping | None
        Column → function of one value returning its text (e.g. :func:`percent`, :func:`p_value`).
    row_classes : sequence of str | None
        A CSS class per row (e.g. :data:`REPORT_CSS`'s ``na-ic-rejected``).
    """
    formats = dict(formats or {})
    head = "".join(f"<th>{escape(column)}</th>" for column in frame.columns)
    rows = []
    for i, row in enumerate(frame.itertuples(index=False)):
        cells = []
        for column, value in zip(frame.columns, row):
            if column in formats:
                text = formats[column](value)
            elif column in TEXT_COLUMNS and not (isinstance(value, float) and math.isnan(value)):
                text = str(value)
            else:
                text = number(value)
            cells.append(f"<td>{escape(text)}</td>")
        klass = f' class="{row_classes[i]}"' if row_classes is not None and row_classes[i] else ""
        rows.append(f"<tr{klass}>{''.join(cells)}</tr>")
    return (f'<div class="na-table"><table class="table table-sm table-striped"><thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(rows)}</tbody></table></div>")


def definitions(items: Iterable[tuple[str, str]]) -> str:
    """``term: text`` pairs as a compact definition list."""
    return "<dl>" + "".join(f"<dt>{escape(term)}</dt><dd>{escape(text)}</dd>" for term, text in items) + "</dl>"


def verdict_badge(name: str, passed: bool | None, figures: str) -> str:
    """``PASSED``/``FAILED`` (or ``NOT SCORED``) in colour, with the stage's figures beside it."""
    word, colour = {True: ("PASSED", "bg-success"), False: ("FAILED", "bg-danger")}.get(
        passed, ("NOT SCORED", "bg-secondary"))
    return (f'<div class="na-verdict-line" data-verdict="{word}"><span class="badge {colour} na-verdict">{word}</span>'
            f"<strong>{escape(name)}</strong>: {escape(figures)}</div>")
