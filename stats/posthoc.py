"""LSD post-hoc tests: uncorrected paired comparisons of marginal means, with Holm beside.

SPSS's ``/EMMEANS=TABLES(band*segment) COMPARE(segment) ADJ(LSD)`` in a fully
within-unit design compares, for each band, every pair of segments by a paired
t-test on each unit's estimated marginal means (df = n − 1), with no
adjustment for the number of comparisons. :func:`lsd_posthoc` does exactly
that; factors other than ``factor`` and ``by`` are averaged within each unit
first. The Holm-adjusted p (within each level of ``by``, the family a
``COMPARE`` statement tests) is given beside the LSD p.
"""

from __future__ import annotations

from itertools import combinations

import numpy as np
import pandas as pd

from pipeline.table_schemas import POSTHOC, STATS_KEYS

#: Columns of every post-hoc table (``by`` holds the level of the ``by`` factor, or "all").
POSTHOC_COLUMNS = tuple(name for name in POSTHOC.names if name not in {key.name for key in STATS_KEYS})


def marginal_means(frame: pd.DataFrame, dv: str, factor: str, subject: str) -> pd.DataFrame:
    """Each unit's mean of ``dv`` per level of ``factor`` (units × levels, wide)."""
    return frame.groupby([subject, factor])[dv].mean().unstack(factor)


def lsd_posthoc(frame: pd.DataFrame, dv: str, factor: str, subject: str, by: str | None = None,
                confidence: float = 0.95) -> pd.DataFrame:
    """Paired t-tests of every pair of levels of ``factor`` (Fisher's LSD), per level of ``by``.

    Parameters
    ----------
    frame : DataFrame
        Long table (complete: see :mod:`stats.checks`).
    dv : str
        The dependent variable.
    factor : str
        The factor whose levels are compared (e.g. ``"segment"``), in sorted order.
    subject : str
        The column naming the units (participants, channels or samples).
    by : str | None
        Compare within each level of this factor (e.g. ``"band"``); ``None``
        compares the marginal means over every other factor.
    confidence : float
        Level of the confidence interval of the mean difference.

    Returns
    -------
    table : DataFrame
        Columns :data:`POSTHOC_COLUMNS`: ``mean_diff = mean_A − mean_B``, its
        standard error, t, df = n − 1, the LSD (uncorrected) p, Holm's p.
    """
    import pingouin as pg  # imported here: it (and scipy.stats) take seconds, which the group table jobs need not pay
    from scipy import stats as sps  # here: as pingouin

    groups = [("all", frame)] if by is None else list(frame.groupby(by, sort=True))
    rows = []
    for level, part in groups:
        wide = marginal_means(part, dv, factor, subject)
        family = []
        for a, b in combinations(sorted(wide.columns), 2):
            diff = (wide[a] - wide[b]).to_numpy(float)
            n = len(diff)
            test = sps.ttest_rel(wide[a], wide[b])
            se = diff.std(ddof=1) / np.sqrt(n)
            half = sps.t.ppf(0.5 + confidence / 2, n - 1) * se
            family.append({"by": str(level), "A": a, "B": b, "n": n, "mean_A": wide[a].mean(),
                           "mean_B": wide[b].mean(), "mean_diff": diff.mean(), "se": se,
                           "t": float(test.statistic), "df": n - 1, "p_lsd": float(test.pvalue),
                           "ci_low": diff.mean() - half, "ci_high": diff.mean() + half})
        _, holm = pg.multicomp([row["p_lsd"] for row in family], method="holm")
        for row, p in zip(family, holm):
            row["p_holm"] = float(p)
        rows.extend(family)
    return pd.DataFrame(rows, columns=list(POSTHOC_COLUMNS))
