"""Automatic bad-channel detection with clean_rawdata's three criteria.

Implemented from the published description of EEGLAB's ``clean_flatlines``
and ``clean_channels`` (see the project's cleaning notes), not from its code:

- **flat**: constant (sample-to-sample change within ``flat_jitter``) for
  longer than ``flatline_s``; or, beyond clean_rawdata, a robust amplitude
  below ``flat_amplitude_ratio`` of the median channel's.
- **high-frequency noise**: the ratio of the robust amplitude above
  ``noise_split_hz`` to that below it, robustly z-scored across channels,
  above ``line_noise_z``. Unlike clean_rawdata, which takes the ratio over
  the whole recording, the ratio is the median over the
  ``correlation_window_s`` windows: a poor contact is noisy all the time,
  while muscle bursts over the temporal channels come and go (ASR and ICA
  deal with them) and otherwise push those channels over the threshold. Skipped when the recording holds nothing above the
  split (``info["lowpass"]``, e.g. an upsampled 100 Hz file).
- **poorly predicted**: in ``correlation_window_s`` windows each channel is
  correlated with the median of spherical-spline predictions from
  ``ransac_samples`` random subsets of ``ransac_fraction`` of the channels; a
  channel below ``correlation`` in more than ``max_bad_time`` of the windows
  is bad. Needs electrode positions; skipped (and said so) without them, and
  not applied when it would condemn more than ``max_bad_share`` of the
  channels: then the recording has no spatial structure to judge by (a
  majority of dead channels is caught by the flat criterion instead).

The criteria run on a high-passed copy of the resampled recording, before the
band-pass, because the noise criterion needs the band above 50 Hz.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import mne
import numpy as np
from scipy.special import eval_legendre

from pipeline.errors import InputError
from pipeline.parameters import BadChannelParams
from pipeline.preprocess.recording import channel_positions, source_of, unit_sphere_positions

logger = logging.getLogger(__name__)

#: Robust standard deviation of a normal distribution from its median absolute deviation.
MAD_TO_SD = 1.4826
#: Spherical-spline order m and number of Legendre terms (Perrin et al. 1989; MNE and EEGLAB use 4 and 7).
SPLINE_ORDER = 4
LEGENDRE_TERMS = 7
#: Smallest random subset a prediction is made from (few channels: 25 % would be one or two).
MIN_SUBSET = 3


@dataclass
class BadChannels:
    """What the detection found.

    Attributes
    ----------
    reasons : dict
        Bad channel → reason (``"flat"``, ``"high-frequency noise"``, ``"poorly predicted by the other channels"``).
    facts : dict
        Per-criterion numbers for the QC record (scores per channel, skipped criteria and why).
    """

    reasons: dict[str, str] = field(default_factory=dict)
    facts: dict = field(default_factory=dict)


def robust_sd(x: np.ndarray, axis: int = -1) -> np.ndarray:
    """Scaled median absolute deviation from the median along ``axis``."""
    median = np.median(x, axis=axis, keepdims=True)
    return MAD_TO_SD * np.median(np.abs(x - median), axis=axis)


def longest_constant_run(x: np.ndarray, jitter: float) -> np.ndarray:
    """Length in samples of the longest stretch over which each row changes by at most ``jitter`` per sample."""
    still = np.abs(np.diff(x, axis=-1)) <= jitter
    runs = np.zeros(len(x), dtype=int)
    for row, flags in enumerate(still):
        padded = np.concatenate([[False], flags, [False]])
        edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
        if edges.size:
            runs[row] = int(np.max(edges[1::2] - edges[::2])) + 1
    return runs


def _legendre_g(cosang: np.ndarray) -> np.ndarray:
    n = np.arange(1, LEGENDRE_TERMS + 1)
    factors = (2 * n + 1) / (n * (n + 1)) ** SPLINE_ORDER / (4 * np.pi)
    return sum(f * eval_legendre(k, cosang) for k, f in zip(n, factors))


def spherical_spline_matrix(pos_from: np.ndarray, pos_to: np.ndarray) -> np.ndarray:
    """Matrix predicting values at ``pos_to`` from values at ``pos_from`` by spherical splines.

    Parameters
    ----------
    pos_from, pos_to : array, shape (n_from, 3), (n_to, 3)
        Unit vectors (positions on the unit sphere).

    Returns
    -------
    array, shape (n_to, n_from)
    """
    g_from = _legendre_g(np.clip(pos_from @ pos_from.T, -1, 1))
    g_to = _legendre_g(np.clip(pos_to @ pos_from.T, -1, 1))
    n_from = len(pos_from)
    system = np.block([[g_from, np.ones((n_from, 1))], [np.ones((1, n_from)), np.zeros((1, 1))]])
    return np.hstack([g_to, np.ones((len(pos_to), 1))]) @ np.linalg.pinv(system)[:, :n_from]


def ransac_projectors(pos: np.ndarray, params: BadChannelParams, rng: np.random.Generator) -> np.ndarray:
    """Spline predictions of every channel from random channel subsets.

    Returns
    -------
    array, shape (ransac_samples, n_channels, n_channels)
        ``P[k] @ X`` predicts all channels from subset ``k`` (columns outside the subset are zero).
    """
    n_channels = len(pos)
    unit = unit_sphere_positions(pos)
    subset_size = max(MIN_SUBSET, int(round(params.ransac_fraction * n_channels)))
    projectors = np.zeros((params.ransac_samples, n_channels, n_channels))
    for k in range(params.ransac_samples):
        subset = np.sort(rng.choice(n_channels, subset_size, replace=False))
        projectors[k][:, subset] = spherical_spline_matrix(unit[subset], unit)
    return projectors


def prediction_correlations(data: np.ndarray, projectors: np.ndarray, window: int) -> np.ndarray:
    """Correlation of each channel with the median of its RANSAC predictions, per window.

    Parameters
    ----------
    data : array, shape (n_channels, n_samples)
        High-passed EEG.
    projectors : array, shape (n_subsets, n_channels, n_channels)
    window : int
        Window length in samples (the incomplete last window is dropped).

    Returns
    -------
    array, shape (n_channels, n_windows)
    """
    n_subsets, n_channels, _ = projectors.shape
    stacked = projectors.reshape(n_subsets * n_channels, n_channels).astype(np.float32)
    n_windows = data.shape[1] // window
    correlations = np.empty((n_channels, n_windows))
    for w in range(n_windows):
        x = data[:, w * window:(w + 1) * window]
        predictions = (stacked @ x.astype(np.float32)).reshape(n_subsets, n_channels, window)
        prediction = np.median(predictions, axis=0).astype(float)
        numerator = np.sum(x * prediction, axis=1)
        denominator = np.sqrt(np.sum(x**2, axis=1) * np.sum(prediction**2, axis=1))
        correlations[:, w] = np.divide(numerator, denominator, out=np.zeros(len(x)), where=denominator > 0)
    return correlations


def find_bad_channels(raw: mne.io.BaseRaw, params: BadChannelParams) -> BadChannels:
    """Find flat, noisy and poorly predicted EEG channels of ``raw``.

    Parameters
    ----------
    raw : mne.io.BaseRaw
        The resampled recording (not yet band-passed), loaded; its EEG channels are judged.
    params : BadChannelParams

    Returns
    -------
    BadChannels

    Raises
    ------
    InputError
        Too few EEG channels, a recording shorter than one correlation window, or
        more than ``max_bad_share`` of the channels bad.
    """
    path = source_of(raw)
    ch_names = [raw.ch_names[i] for i in mne.pick_types(raw.info, eeg=True, exclude=[])]
    if len(ch_names) < params.min_channels:
        raise InputError(path, f"{len(ch_names)} EEG channel(s); the cleaning chain needs at least "
                               f"{params.min_channels} to judge channels against one another")
    sfreq = raw.info["sfreq"]
    window = int(round(params.correlation_window_s * sfreq))
    if raw.n_times < window:
        raise InputError(path, f"recording of {raw.n_times / sfreq:.2f} s is shorter than one "
                               f"{params.correlation_window_s:g}-s bad-channel window")
    data = raw.get_data(picks=ch_names)
    result = BadChannels()

    runs = longest_constant_run(data, params.flat_jitter) / sfreq
    highpassed = mne.filter.filter_data(data, sfreq, params.highpass_hz, None, verbose="error")
    amplitude = robust_sd(highpassed)
    relative = amplitude / max(float(np.median(amplitude)), np.finfo(float).tiny)
    for name, run_s, ratio in zip(ch_names, runs, relative):
        if run_s > params.flatline_s or ratio < params.flat_amplitude_ratio:
            result.reasons[name] = "flat"
    result.facts["flat"] = {"longest_constant_s": dict(zip(ch_names, np.round(runs, 3).tolist())),
                            "relative_amplitude": dict(zip(ch_names, np.round(relative, 4).tolist()))}
    _check_usable(path, ch_names, result, params)

    alive = [i for i, name in enumerate(ch_names) if name not in result.reasons]
    alive_names = [ch_names[i] for i in alive]
    alive_data = highpassed[alive]
    _noise_criterion(raw, alive_names, alive_data, sfreq, params, result)
    _correlation_criterion(raw, alive_names, alive_data, window, params, result)
    _check_usable(path, ch_names, result, params)
    logger.info("bad channels: %s", result.reasons or "none")
    return result


def _noise_criterion(raw, names, data, sfreq, params, result) -> None:
    lowpass = float(raw.info["lowpass"])
    if lowpass <= params.noise_split_hz:
        result.facts["noise"] = {"skipped": f"nothing recorded above {params.noise_split_hz:g} Hz "
                                            f"(low-pass {lowpass:g} Hz)"}
        return
    low = mne.filter.filter_data(data, sfreq, None, params.noise_split_hz, verbose="error")
    window = int(round(params.correlation_window_s * sfreq))
    n_windows = data.shape[1] // window
    shape = (len(data), n_windows, window)
    high_sd = robust_sd((data - low)[:, :n_windows * window].reshape(shape))
    low_sd = robust_sd(low[:, :n_windows * window].reshape(shape))
    noisiness = np.median(high_sd / np.maximum(low_sd, np.finfo(float).tiny), axis=1)
    spread = max(float(robust_sd(noisiness)), np.finfo(float).tiny)
    z = (noisiness - np.median(noisiness)) / spread
    for name, score in zip(names, z):
        if score > params.line_noise_z:
            result.reasons[name] = "high-frequency noise"
    result.facts["noise"] = {"z": dict(zip(names, np.round(z, 3).tolist()))}


def _correlation_criterion(raw, names, data, window, params, result) -> None:
    pos = channel_positions(raw.info, names)
    if pos is None:
        result.facts["correlation"] = {"skipped": "channels without positions: no spatial prediction possible"}
        logger.warning("correlation criterion skipped: not every EEG channel has a position")
        return
    projectors = ransac_projectors(pos, params, np.random.default_rng(params.ransac_seed))
    correlations = prediction_correlations(data, projectors, window)
    bad_share = np.mean(correlations < params.correlation, axis=1)
    flagged = [name for name, share in zip(names, bad_share) if share > params.max_bad_time]
    result.facts["correlation"] = {"median_correlation": dict(zip(names, np.round(np.median(correlations, axis=1), 4).tolist())),
                                   "share_of_windows_below": dict(zip(names, np.round(bad_share, 4).tolist())),
                                   "n_windows": int(correlations.shape[1])}
    if len(flagged) > params.max_bad_share * len(names):
        # a criterion that condemns most channels measures the recording (no
        # spatial structure to predict from), not the channels
        result.facts["correlation"]["skipped"] = (f"{len(flagged)} of {len(names)} channels are poorly predicted: the "
                                                  "recording has no spatial structure to judge channels by")
        logger.warning("correlation criterion not applied: %s", result.facts["correlation"]["skipped"])
        return
    for name in flagged:
        result.reasons.setdefault(name, "poorly predicted by the other channels")


def _check_usable(path, ch_names, result, params) -> None:
    share = len(result.reasons) / len(ch_names)
    if share > params.max_bad_share:
        raise InputError(path, f"{len(result.reasons)} of {len(ch_names)} EEG channels are bad "
                               f"({', '.join(f'{n}: {r}' for n, r in result.reasons.items())}); "
                               "the recording is unusable")
