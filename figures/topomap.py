"""Scalp maps on the project's montage, shared by figure 6 and the report."""

from __future__ import annotations

from collections.abc import Sequence
from functools import lru_cache

import mne
import numpy as np
import pandas as pd
from matplotlib.axes import Axes

from pipeline.channels import MONTAGE_NAME


@lru_cache(maxsize=8)
def montage_info(ch_names: tuple[str, ...]) -> mne.Info:
    """EEG channels ``ch_names`` placed on the ``colin27_1020`` montage."""
    info = mne.create_info(list(ch_names), 1000.0, "eeg")
    info.set_montage(MONTAGE_NAME, on_missing="raise")
    return info


def plot_values_topomap(values: pd.Series | Sequence[float], ax: Axes, *, info: mne.Info | None = None,
                        vlim: tuple[float, float] | None = None, cmap: str = "RdBu_r", mark: Sequence[str] = ()):
    """Draw one value per channel as a scalp map.

    Parameters
    ----------
    values : Series | sequence of float
        One value per channel: a Series indexed by channel name (placed on the
        ``colin27_1020`` montage), or values in the channel order of ``info``.
    ax : Axes
        Where to draw.
    info : mne.Info | None
        Channel positions for plain sequences (e.g. an ICA's info).
    vlim : (float, float) | None
        Colour limits; symmetric about zero around the largest magnitude when None.
    cmap : str
        Colour map.
    mark : sequence of str
        Channels drawn as a white circle (e.g. the channel of the box plots).

    Returns
    -------
    image : matplotlib.image.AxesImage
        The map's image (for a colour bar).
    """
    if info is None:
        if not isinstance(values, pd.Series):
            raise ValueError("values without channel names need an info")
        info = montage_info(tuple(values.index))
    data = np.asarray(values, dtype=float)
    if vlim is None:
        extent = float(np.nanmax(np.abs(data))) or 1.0
        vlim = (-extent, extent)
    mask = np.isin(info["ch_names"], list(mark)) if mark else None
    image, _ = mne.viz.plot_topomap(data, info, axes=ax, show=False, vlim=vlim, cmap=cmap, contours=4,
                                    sensors=True, mask=mask,
                                    mask_params={"marker": "o", "markerfacecolor": "white", "markeredgecolor": "black",
                                                 "markersize": 6})
    return image
