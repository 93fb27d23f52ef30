"""Shared look of the study's figures: conditions, their colours, significance stars."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from matplotlib.axes import Axes

#: Conditions in drawing order with their labels (the recording roles of docs/contracts.md).
CONDITION_LABELS: dict[str, str] = {"openloop": "Open loop", "closedloop": "Closed loop"}
CONDITION_COLORS: dict[str, str] = {"openloop": "#4c72b0", "closedloop": "#dd8452"}
#: Colours of the three segments T1, T2, T3.
SEGMENT_COLORS: tuple[str, ...] = ("#8fbbd9", "#4c72b0", "#1f3d73")


def condition_order(conditions: Sequence[str]) -> list[str]:
    """Conditions present, known ones first in the study's order, then others sorted."""
    present = list(dict.fromkeys(conditions))
    return [c for c in CONDITION_LABELS if c in present] + sorted(c for c in present if c not in CONDITION_LABELS)


def condition_label(condition: str) -> str:
    """How a condition is named in a figure."""
    return CONDITION_LABELS.get(condition, condition)


def stars(p: float, levels: Sequence[float]) -> str:
    """``*``, ``**`` or ``***`` for p below the 1st, 2nd, 3rd level; ``""`` otherwise (and for NaN)."""
    if not np.isfinite(p):
        return ""
    return "*" * sum(p < level for level in levels)


def panel_label(ax: Axes, letter: str) -> None:
    """The panel's letter in its top-left corner, outside the axes."""
    ax.text(-0.12, 1.05, letter, transform=ax.transAxes, fontsize=12, fontweight="bold", va="bottom")
