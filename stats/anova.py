"""Repeated-measures ANOVAs of band power and behaviour (pingouin), as the study ran them.

Every ANOVA returns rows with the columns :data:`ANOVA_COLUMNS`: the effect,
its uncorrected degrees of freedom, F, the uncorrected p, the
Greenhouse–Geisser ε and corrected p, and partial η². The study prints the
uncorrected form, ``F (2, 20) = 4.431, p = .026``.

The analyses (docs/design.md, "The study's values"):

:func:`channel_anova`
    4 bands × 3 segments at one channel (Fz), participants as units.
:func:`topography_anova`
    the same design over all channels with channels as units, each channel's
    value the mean over participants (the study's topoplot ANOVA, whose error
    df, e.g. F (3, 90), count channels).
:func:`behaviour_anova`
    force or acceleration over the 3 segments, participants as units (each
    participant's mean per third).
:func:`behaviour_sample_anova`
    the same with samples as units, as the study did: its error df
    (F (2, 9154), F (2, 14562) …) are all even, which is what a repeated-measures
    ANOVA gives when the rows are sample indices with one value per third
    (df = 2 (n − 1)), the three thirds side by side as SPSS columns. Here the
    k-th sample of T1, T2 and T3 of each participant form one row.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np
import pandas as pd

from pipeline.table_schemas import ANOVA, STATS_KEYS

logger = logging.getLogger(__name__)

#: Columns of every ANOVA table.
ANOVA_COLUMNS = tuple(name for name in ANOVA.names if name not in {key.name for key in STATS_KEYS})


def rm_anova(frame: pd.DataFrame, dv: str, within: Sequence[str], subject: str) -> pd.DataFrame:
    """One- or two-way repeated-measures ANOVA with the Greenhouse–Geisser correction.

    Parameters
    ----------
    frame : DataFrame
        Long table, one row per unit × cell (complete: see :mod:`stats.checks`).
    dv : str
        The dependent variable.
    within : sequence of str
        One or two within-unit factors.
    subject : str
        The column naming the units.

    Returns
    -------
    table : DataFrame
        Columns :data:`ANOVA_COLUMNS`; one row per main effect and the interaction
        (named like ``"band * segment"``). ε is 1 and ``p_gg = p`` for a two-level effect.
    """
    import pingouin as pg  # imported here: it takes seconds, and the group table jobs need none of it

    within = list(within)
    with np.errstate(invalid="ignore", divide="ignore"):
        result = pg.rm_anova(data=frame, dv=dv, within=within if len(within) > 1 else within[0], subject=subject,
                             correction=True, effsize="np2", detailed=False)

    def column(name: str) -> pd.Series:
        # pingouin leaves out a column it could not compute (F, p, ε of a measure without variance)
        return result[name].astype(float) if name in result else pd.Series(np.nan, index=result.index)

    if "p_unc" not in result:
        logger.warning("%s: no variance within the units, so no F test (F and p are n/a)", dv)
    table = pd.DataFrame({
        "effect": result["Source"].astype(str),
        "df1": column("ddof1"),
        "df2": column("ddof2"),
        "F": column("F"),
        "p": column("p_unc"),
        "eps_gg": column("eps"),
        "p_gg": column("p_GG_corr") if "p_GG_corr" in result else column("p_unc"),  # absent for two levels
        "np2": column("np2"),
        "n_units": frame[subject].nunique(),
    })
    return table[list(ANOVA_COLUMNS)]


def channel_anova(bandpower: pd.DataFrame, condition: str, channel: str) -> pd.DataFrame:
    """Bands × segments at one channel, participants as units (the study's Fz ANOVA)."""
    rows = bandpower[(bandpower["condition"] == condition) & (bandpower["channel"] == channel)]
    return rm_anova(rows, "power_db", ["band", "segment"], "participant")


def channel_means(bandpower: pd.DataFrame, condition: str) -> pd.DataFrame:
    """Each channel's power per band × segment, averaged over participants."""
    rows = bandpower[bandpower["condition"] == condition]
    return rows.groupby(["channel", "band", "segment"], as_index=False)["power_db"].mean()


def topography_anova(bandpower: pd.DataFrame, condition: str) -> pd.DataFrame:
    """Bands × segments over all channels, channels as units (the study's topoplot ANOVA)."""
    return rm_anova(channel_means(bandpower, condition), "power_db", ["band", "segment"], "channel")


def behaviour_anova(behaviour: pd.DataFrame, condition: str, measure: str) -> pd.DataFrame:
    """One measure over the segments, participants as units (each participant's mean per third)."""
    rows = behaviour[(behaviour["condition"] == condition) & (behaviour["measure"] == measure)]
    return rm_anova(rows, "value", ["segment"], "participant")


def paired_samples(samples: pd.DataFrame, condition: str, measure: str) -> pd.DataFrame:
    """Rows of the samples-as-units design: the k-th sample of each third of each participant.

    Each participant contributes as many rows as its shortest third has samples
    (the thirds differ by at most a sample or two).

    Returns
    -------
    long : DataFrame
        Columns ``participant, unit, segment, value``; ``unit`` is an integer
        numbering the (participant, k) rows.
    """
    rows = samples.loc[samples["condition"] == condition, ["participant", "segment", "t", measure]]
    rows = rows.sort_values(["participant", "segment", "t"], kind="stable")
    k = rows.groupby(["participant", "segment"], sort=False).cumcount().to_numpy()
    shortest = rows.groupby(["participant", "segment"]).size().groupby(level="participant").min()
    keep = k < rows["participant"].map(shortest).to_numpy()
    codes, _ = pd.factorize(rows["participant"], sort=True)
    unit = codes.astype(np.int64) * (int(shortest.max()) if len(shortest) else 0) + k
    return pd.DataFrame({"participant": rows["participant"].to_numpy()[keep], "unit": unit[keep],
                         "segment": rows["segment"].to_numpy()[keep], "value": rows[measure].to_numpy(float)[keep]})


def behaviour_sample_anova(samples: pd.DataFrame, condition: str, measure: str) -> pd.DataFrame:
    """One measure over the segments, samples as units (the study's form; see the module notes)."""
    return rm_anova(paired_samples(samples, condition, measure), "value", ["segment"], "unit")
