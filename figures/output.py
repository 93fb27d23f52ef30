"""What every figure function returns, and how figures are written."""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from pipeline.io.atomic import atomic_path


@dataclass
class DrawnFigure:
    """A figure and the numbers drawn in it.

    Attributes
    ----------
    figure : matplotlib.figure.Figure
        The figure (drawn without pyplot's global state).
    data : dict of str to DataFrame
        Each panel's numbers as a tidy table, e.g. ``"bars"`` with the height
        and error of every bar, so a reader (or a test) can check the figure
        against the tables it was drawn from.
    caption : str
        What the figure shows: the test, its correction, the units and n.
    """

    figure: Figure
    data: dict[str, pd.DataFrame] = field(default_factory=dict)
    caption: str = ""


#: Where a caption is kept in each format's metadata (the report reads the PNG's).
CAPTION_METADATA = {".png": "Description", ".pdf": "Subject"}


def save_figure(figure: Figure, stem: str | os.PathLike, dpi: int = 150, caption: str = "") -> list[Path]:
    """Write ``<stem>.png`` and ``<stem>.pdf``, each whole or not at all.

    Parameters
    ----------
    figure : matplotlib.figure.Figure
        The figure to write.
    stem : path-like
        Output path without suffix (e.g. ``figures/fig5``).
    dpi : int
        Resolution of the PNG.
    caption : str
        Stored in the files' metadata (PNG ``Description``, PDF ``Subject``).

    Returns
    -------
    paths : list of Path
        The PNG and the PDF.
    """
    stem = Path(stem)
    paths = []
    engine = figure.get_layout_engine()
    try:
        for suffix in (".png", ".pdf"):
            path = stem.with_name(stem.name + suffix)
            with atomic_path(path) as tmp:
                figure.savefig(tmp, format=suffix[1:], dpi=dpi, bbox_inches="tight",
                               metadata={CAPTION_METADATA[suffix]: caption} if caption else None)
            paths.append(path)
            # The PNG's drawing settled the layout: the PDF keeps it instead of solving it twice more (a
            # constrained layout is solved before the tight box is measured and again for the drawing)
            figure.set_layout_engine("none")
    finally:
        figure.set_layout_engine(engine)
    return paths
