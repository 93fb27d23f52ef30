"""ICLabel class probabilities (mne-icalabel, onnx backend) as a cross-check of ADJUST.

ICLabel was trained on average-referenced, 1–100 Hz filtered data decomposed
by extended infomax. The chain gives it average-referenced data and picard's
extended-infomax solution, but band-passed 2–50 Hz as the study did: that is
outside ICLabel's training conditions (the spectra it sees lack 1–2 Hz and
everything above 50 Hz), so its probabilities are recorded, not acted upon.
"""

from __future__ import annotations

import logging
import os
import warnings
from unittest import mock

#: onnxruntime (≥ 1.29), ICLabel's backend, writes a device id and a queue of telemetry events
#: under ``~/.cache/Microsoft/DeveloperTools`` as soon as it is imported, unless this variable is
#: set first; nothing of neuroadapt's is written outside its outputs, so it is set before
#: mne-icalabel (which imports onnxruntime) is. A user's own value is left alone.
os.environ.setdefault("ORT_DISABLE_TELEMETRY", "1")

import mne  # noqa: E402 - after the variable above
import numpy as np  # noqa: E402
from mne_icalabel.iclabel import features as iclabel_features  # noqa: E402
from mne_icalabel.iclabel import iclabel_label_components  # noqa: E402
from mne_icalabel.iclabel._utils import _mergepoints2D  # noqa: E402

from pipeline.preprocess.recording import channel_positions

logger = logging.getLogger(__name__)

#: ICLabel's classes, in the order of its output columns.
ICLABEL_CLASSES = ("brain", "muscle artifact", "eye blink", "heart beat", "line noise", "channel noise", "other")
#: The conditions the probabilities were computed under, for the QC record.
CONDITIONS_NOTE = ("data band-passed 2-50 Hz (ICLabel was trained on 1-100 Hz): probabilities are a cross-check, "
                   "not the rejection decision")


def biharmonic_spline_grid(x: np.ndarray, y: np.ndarray, v: np.ndarray, xq: np.ndarray,
                           yq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MATLAB's ``griddata(x, y, v, xq, yq, 'v4')`` (Sandwell's biharmonic spline) on a whole grid at once.

    What mne-icalabel's ``_gdatav4`` computes for ICLabel's scalp maps (the same merged points, Green's
    function and least-squares weights), with the grid evaluated as one product instead of a Python loop
    over its points: that loop was 80 % of ICLabel's time (5.1 of 6.4 s for 23 components). The values
    differ from the loop's only in the last bits, where the products are summed in another order.

    Parameters
    ----------
    x, y : array, shape (n_channels,)
        The channels' map coordinates.
    v : array, shape (n_channels, 1)
        The values at the channels.
    xq, yq : array, shape (n_rows, n_columns)
        The grid.

    Returns
    -------
    xq, yq : array
        The grid, as given.
    vq : array, shape (n_rows, n_columns)
        The interpolated values.
    """
    x, y, v = _mergepoints2D(x, y, v)
    points = np.squeeze(x + 1j * y)
    with np.errstate(divide="ignore", invalid="ignore"):  # log(0) where a distance is 0: set to 0 below
        distance = np.abs(np.subtract.outer(points, points))
        green = np.square(distance) * (np.log(distance) - 1)
        np.fill_diagonal(green, 0)
        weights = np.linalg.lstsq(green, v, rcond=-1)[0]
        distance = np.abs((xq + 1j * yq)[..., np.newaxis] - points)
        green = np.square(distance) * (np.log(distance) - 1)
    green[np.isclose(distance, 0)] = 0
    return xq, yq, (green @ weights).reshape(xq.shape)


def iclabel_probabilities(raw: mne.io.BaseRaw, ica: mne.preprocessing.ICA) -> tuple[np.ndarray | None, str]:
    """ICLabel's probabilities for each component, or None with the reason it could not run.

    Parameters
    ----------
    raw : mne.io.BaseRaw
        The average-referenced recording the ICA was fitted on.
    ica : mne.preprocessing.ICA

    Returns
    -------
    probabilities : array, shape (n_components, 7) | None
        Columns in the order of :data:`ICLABEL_CLASSES`.
    note : str
        Under which conditions they were computed, or why they are missing.
    """
    if channel_positions(raw.info, ica.ch_names) is None:
        return None, "skipped: channels without positions (ICLabel needs scalp maps)"
    with warnings.catch_warnings(), mne.utils.use_log_level("error"):
        # the band is outside ICLabel's training conditions by design; CONDITIONS_NOTE records it
        # (MNE also logs its warnings to stdout, where the CLI prints its results)
        warnings.filterwarnings("ignore", message=".*not filtered between 1 and 100 Hz.*")
        with mock.patch.object(iclabel_features, "_gdatav4", biharmonic_spline_grid):
            probabilities = iclabel_label_components(raw, ica, inplace=False, backend="onnx")
    return np.asarray(probabilities, dtype=float), CONDITIONS_NOTE
