"""The figures stage: read the group tables, draw figures 4–8, write PNG + PDF."""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from pathlib import Path

from figures import read_tables
from figures.fig4_questionnaire import plot_questionnaire
from figures.fig5_behaviour import behaviour_comparisons, plot_behaviour
from figures.fig6_bandpower import channel_comparisons, plot_bandpower
from figures.fig7_dipoles import plot_dipoles
from figures.fig8_learning import plot_learning
from figures.output import DrawnFigure, save_figure
from pipeline.config.parameters import Parameters
from pipeline.errors import InputError

logger = logging.getLogger(__name__)

PathLike = str | os.PathLike


def run_figures(out_dir: PathLike, *, questionnaire: PathLike | None = None, behaviour: PathLike | None = None,
                posthoc: PathLike | None = None, bandpower: PathLike | None = None,
                dipoles: PathLike | None = None, rl: PathLike | None = None,
                params: Parameters | None = None) -> dict[str, list[Path]]:
    """Draw every figure whose tables are given and write ``<out_dir>/figN.png`` and ``.pdf``.

    Parameters
    ----------
    out_dir : path-like
        The figures folder (``<derivatives>/neuroadapt/figures``).
    questionnaire : path-like | None
        ``phenotype/questionnaire.tsv`` → figure 4.
    behaviour, posthoc : path-like | None
        ``group/behaviour.tsv`` and the behaviour post-hoc table
        (``condition, measure, a, b, p``) → figure 5 (both needed).
    bandpower : path-like | None
        ``group/bandpower.tsv`` → figure 6 (its stars from ``posthoc`` when given).
    dipoles : path-like | None
        ``group/dipoles.tsv`` → figure 7.
    rl : path-like | None
        The closed-loop trials (``participant, trial, action, actor_loss,
        critic_loss``) → figure 8.
    params : Parameters | None
        Uses the ``figures``, ``dipoles``, ``bands`` and ``channel`` sections.

    Returns
    -------
    written : dict of str to list of Path
        Figure name (``"fig4"`` …) → its PNG and PDF. Figures whose tables
        were not given are left out (and logged).
    """
    params = params or Parameters()
    out_dir = Path(out_dir)
    read = read_tables.read_table
    jobs: list[tuple[str, PathLike, Callable[[], DrawnFigure]]] = []
    if questionnaire is not None:
        jobs.append(("fig4", questionnaire,
                     lambda: plot_questionnaire(read(questionnaire, read_tables.QUESTIONNAIRE_COLUMNS))))
    if behaviour is not None and posthoc is not None:
        jobs.append(("fig5", behaviour,
                     lambda: plot_behaviour(read(behaviour, read_tables.BEHAVIOUR_COLUMNS),
                                            behaviour_comparisons(read(posthoc, read_tables.POSTHOC_COLUMNS)),
                                            params=params.figures)))
    if bandpower is not None:
        jobs.append(("fig6", bandpower, lambda: plot_bandpower(
            read(bandpower, read_tables.BANDPOWER_COLUMNS), list(params.bands), params.channel,
            None if posthoc is None else channel_comparisons(read(posthoc, (*read_tables.POSTHOC_COLUMNS, "by"))),
            params.figures)))
    if dipoles is not None:
        jobs.append(("fig7", dipoles, lambda: plot_dipoles(read(dipoles, read_tables.DIPOLE_COLUMNS), params.dipoles)))
    if rl is not None:
        jobs.append(("fig8", rl, lambda: plot_learning(read(rl, read_tables.RL_COLUMNS), params.figures)))
    drawn_names = {name for name, _, _ in jobs}
    for name in sorted({"fig4", "fig5", "fig6", "fig7", "fig8"} - drawn_names):
        logger.info("%s: its tables were not given; not drawn", name)
    written = {}
    for name, path, draw in jobs:
        try:
            drawn = draw()
        except (ValueError, KeyError) as err:  # a table read fine but holds values the figure cannot draw
            raise InputError(path, f"cannot draw {name} from this table: {err}") from err
        written[name] = save_figure(drawn.figure, out_dir / name, dpi=params.figures.dpi, caption=drawn.caption)
        logger.info("%s: %s", name, ", ".join(map(str, written[name])))
    return written
