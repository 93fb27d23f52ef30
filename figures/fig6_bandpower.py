"""Figure 6: baseline-corrected band power per third — Fz box plots and topoplots.

Input: ``group/bandpower.tsv`` (``participant, condition, segment, band,
channel, power_db``; power relative to the eyes-open baseline in dB). Box
plots show the participants' values at one channel (Fz) per band and third;
topoplots show the mean over participants at every channel, one colour scale
per band shared by both conditions and all thirds so that changes are
visible.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from figures.output import DrawnFigure
from figures.style import SEGMENT_COLORS, condition_label, condition_order, panel_label
from figures.topomap import plot_values_topomap
from pipeline.parameters import Parameters


def participant_values(bandpower: pd.DataFrame) -> pd.DataFrame:
    """One value per participant × condition × segment × band × channel (repeated rows averaged)."""
    keys = ["participant", "condition", "segment", "band", "channel"]
    return bandpower.groupby(keys, observed=True, as_index=False)["power_db"].mean()


def plot_bandpower(bandpower: pd.DataFrame, bands: Sequence[str] | None = None,
                   channel: str | None = None) -> DrawnFigure:
    """Figure 6: box plots at ``channel`` and topoplots, per band × third, for each condition.

    Parameters
    ----------
    bandpower : DataFrame
        The band-power table.
    bands : sequence of str | None
        Bands in drawing order; the parameters' bands when None.
    channel : str | None
        The box plots' channel; the parameters' (Fz) when None.

    Returns
    -------
    drawn : DrawnFigure
        Data ``"boxes"`` (participant, condition, segment, band, power_db at
        the channel: what each box summarises) and ``"topomaps"``
        (condition, segment, band, channel, power_db: the mean drawn).
    """
    defaults = Parameters()
    bands = list(defaults.bands) if bands is None else list(bands)
    channel = defaults.channel if channel is None else channel
    values = participant_values(bandpower[bandpower["band"].isin(bands)])
    if channel not in set(values["channel"]):
        raise ValueError(f"the band-power table has no rows of channel {channel}")
    conditions = condition_order(values["condition"])
    segments = sorted(values["segment"].unique())
    boxes = values[values["channel"] == channel].drop(columns="channel").reset_index(drop=True)
    topomaps = values.groupby(["condition", "segment", "band", "channel"], observed=True,
                              as_index=False)["power_db"].mean()

    figure = Figure(figsize=(3.0 * len(segments) * len(conditions), 3.2 + 1.9 * len(bands)), layout="constrained")
    top, bottom = figure.subfigures(2, 1, height_ratios=(3.2, 1.9 * len(bands)))
    box_axes = top.subplots(1, len(conditions), squeeze=False, sharey=True)[0]
    topo_figs = bottom.subfigures(1, len(conditions), squeeze=False)[0]
    limits = {band: float(np.nanmax(np.abs(topomaps.loc[topomaps["band"] == band, "power_db"]))) or 1.0
              for band in bands}
    letters = iter("ABCD")
    for condition, box_ax, topo_fig in zip(conditions, box_axes, topo_figs):
        width = 0.8 / len(segments)
        for k, segment in enumerate(segments):
            data = [boxes.loc[(boxes["condition"] == condition) & (boxes["segment"] == segment)
                              & (boxes["band"] == band), "power_db"].to_numpy() for band in bands]
            positions = np.arange(len(bands)) + (k - (len(segments) - 1) / 2) * width
            parts = box_ax.boxplot(data, positions=positions, widths=width * 0.9, patch_artist=True,
                                   manage_ticks=False)
            for patch in parts["boxes"]:
                patch.set_facecolor(SEGMENT_COLORS[k % len(SEGMENT_COLORS)])
            box_ax.plot([], [], "s", color=SEGMENT_COLORS[k % len(SEGMENT_COLORS)], label=segment)
        box_ax.set_xticks(np.arange(len(bands)), bands)
        box_ax.axhline(0, color="grey", lw=0.5)
        box_ax.set_title(f"{condition_label(condition)}: {channel}", fontsize=10)
        box_ax.set_ylabel("Power re eyes open (dB)")
        box_ax.legend(fontsize=8, ncols=len(segments))
        panel_label(box_ax, next(letters))

        topo_axes = topo_fig.subplots(len(bands), len(segments), squeeze=False)
        topo_fig.suptitle(f"{condition_label(condition)}: all channels", fontsize=10)
        for i, band in enumerate(bands):
            image = None
            for j, segment in enumerate(segments):
                ax = topo_axes[i, j]
                rows = topomaps[(topomaps["condition"] == condition) & (topomaps["segment"] == segment)
                                & (topomaps["band"] == band)]
                if rows.empty:
                    ax.set_axis_off()
                    continue
                image = plot_values_topomap(rows.set_index("channel")["power_db"], ax,
                                            vlim=(-limits[band], limits[band]))
                if i == 0:
                    ax.set_title(segment, fontsize=9)
                if j == 0:
                    ax.text(-0.15, 0.5, band, transform=ax.transAxes, rotation=90, ha="right", va="center",
                            fontsize=9)
            if image is not None:
                topo_fig.colorbar(image, ax=topo_axes[i, :].tolist(), shrink=0.8, label="dB")
        panel_label(topo_axes[0, 0], next(letters))
    return DrawnFigure(figure, {"boxes": boxes, "topomaps": topomaps})
