"""Artifact Subspace Reconstruction with clean_rawdata's semantics.

Calibration: clean reference windows are picked automatically
(:func:`calibration_windows`: 1-s windows whose channel RMS z-scores, against
meegkit's fit of each channel's clean RMS distribution, stay below
``calibration_max_z`` on all but ``calibration_max_bad_channels`` of the
channels — meegkit's own ``clean_windows`` adds a criterion clean_rawdata
lacks, dropping every window whose z-scores are alike across channels, which
rejects all of a recording dominated by a common signal); then meegkit 0.2.0's
``asr_calibrate``, which follows clean_rawdata, spectrally weights them with the Yule-Walker IIR, takes the geometric-median
covariance, its square root M and the threshold matrix T = diag(μ + kσ)·V′.

Processing (our own, from the published description, because meegkit's
``transform`` uses one covariance per call): a moving window of
N = max(``processing_window_s``, 1.5·channels/sfreq) seconds, rounded down to
an even number of samples, centred on the output sample (a look-ahead of
half a window), its covariance taken from the spectrally weighted data and
updated every half window. At each update the principal components whose
variance exceeds the threshold (at most ``max_dims`` of them) are removed and
reconstructed from the rest, R = M·pinv(keep·V′M)·V′, applied to the
unweighted data; successive R are blended with a raised cosine. The ends are
padded by point reflection.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import mne
import numpy as np
from meegkit.asr import asr_calibrate
from meegkit.utils.asr import fit_eeg_distribution, yulewalk_filter

from pipeline.errors import InputError
from pipeline.parameters import ASRParams
from pipeline.preprocess.recording import source_of

logger = logging.getLogger(__name__)


@dataclass
class ASRCalibration:
    """Calibration state: mixing matrix ``M``, threshold matrix ``T``, the seconds of data used and whether
    that was the whole recording (no clean windows found)."""

    M: np.ndarray
    T: np.ndarray
    seconds: float
    whole_recording: bool


def calibration_windows(data: np.ndarray, sfreq: float, params: ASRParams) -> np.ndarray:
    """Mask of the samples in clean calibration windows (clean_rawdata's ``clean_windows`` criterion).

    Parameters
    ----------
    data : array, shape (n_channels, n_samples)
    sfreq : float
    params : ASRParams

    Returns
    -------
    array of bool, shape (n_samples,)
    """
    n_channels, n_samples = data.shape
    window = int(round(params.calibration_window_s * sfreq))
    offsets = np.round(np.arange(0, n_samples - window, window * (1 - params.window_overlap))).astype(int)
    if offsets.size < 2:
        return np.zeros(n_samples, dtype=bool)
    cumulative = np.zeros((n_channels, n_samples + 1))
    np.cumsum(data**2, axis=1, out=cumulative[:, 1:])
    rms = np.sqrt((cumulative[:, offsets + window] - cumulative[:, offsets]) / window)
    z = np.empty_like(rms)
    for c in range(n_channels):
        mu, sigma, *_ = fit_eeg_distribution(rms[c], params.min_clean_fraction, params.max_dropout_fraction)
        z[c] = (rms[c] - mu) / sigma if sigma > 0 else np.where(rms[c] > mu, np.inf, 0.0)
    n_bad = int(np.floor(params.calibration_max_bad_channels * n_channels + 0.5))
    bad = np.sort(np.nan_to_num(z, nan=np.inf), axis=0)[n_channels - 1 - n_bad] > params.calibration_max_z
    mask = np.zeros(n_samples, dtype=bool)
    for offset in offsets[~bad]:
        mask[offset:offset + window] = True
    return mask


def calibrate_asr(data: np.ndarray, sfreq: float, params: ASRParams, path: str | None = None) -> ASRCalibration:
    """Calibrate ASR on the automatically chosen clean windows of ``data``.

    When the chosen windows hold less than ``min_calibration_s`` (a short or
    unusual recording whose RMS distribution cannot be fitted), the whole
    recording is used instead, as clean_rawdata's ``clean_asr`` does when its
    window selection fails: the calibration's own estimators are robust.

    Parameters
    ----------
    data : array, shape (n_channels, n_samples)
        Zero-mean (band-passed) EEG of the good channels.
    sfreq : float
    params : ASRParams
    path : str | None
        The source file, named in errors.

    Raises
    ------
    InputError
        When the whole recording is shorter than ``min_calibration_s``.
    """
    if data.shape[1] / sfreq < params.min_calibration_s:
        raise InputError(path, f"recording of {data.shape[1] / sfreq:.1f} s is too short to calibrate ASR on; at "
                               f"least {params.min_calibration_s:g} s are needed")
    # meegkit's distribution fit divides by empty histogram bins on its way to a finite answer
    with np.errstate(divide="ignore", invalid="ignore"):
        mask = calibration_windows(data, sfreq, params)
        whole = mask.sum() / sfreq < params.min_calibration_s
        if whole:
            logger.warning("only %.1f s of clean calibration windows: calibrating ASR on the whole recording",
                           mask.sum() / sfreq)
        clean = data if whole else data[:, mask]
        M, T = asr_calibrate(clean, sfreq, cutoff=params.cutoff, blocksize=params.blocksize,
                             win_len=params.threshold_window_s, win_overlap=params.window_overlap,
                             max_dropout_fraction=params.max_dropout_fraction,
                             min_clean_fraction=params.min_clean_fraction, method="euclid")
    return ASRCalibration(M=M, T=T, seconds=clean.shape[1] / sfreq, whole_recording=whole)


def half_window(n_channels: int, sfreq: float, params: ASRParams) -> int:
    """Half the processing window in samples (the update step and the look-ahead)."""
    window_s = max(params.processing_window_s, 1.5 * n_channels / sfreq)
    return max(1, int(window_s * sfreq) // 2)


def reconstruction_matrices(weighted: np.ndarray, calibration: ASRCalibration, step: int,
                            params: ASRParams) -> tuple[np.ndarray, np.ndarray]:
    """The reconstruction matrix at every update point.

    Update point ``j`` sits at sample ``j·step``; its covariance comes from the
    window [``(j−1)·step``, ``(j+1)·step``) of the spectrally weighted data.

    Parameters
    ----------
    weighted : array, shape (n_channels, n_samples)
        Spectrally weighted EEG.
    calibration : ASRCalibration
    step : int
        Half window in samples.
    params : ASRParams

    Returns
    -------
    R : array, shape (n_updates, n_channels, n_channels)
    trivial : array of bool, shape (n_updates,)
        True where nothing is reconstructed (R is the identity).
    """
    n_channels, n_samples = weighted.shape
    n_updates = -(-n_samples // step) + 1
    n_blocks = n_updates + 1
    # point-reflect both ends so that every window is full
    pad_after = n_blocks * step - n_samples - step
    padded = np.pad(weighted, ((0, 0), (step, max(pad_after, 0))), mode="reflect", reflect_type="odd")
    blocks = padded[:, :n_blocks * step].reshape(n_channels, n_blocks, step).transpose(1, 0, 2)
    block_cov = blocks @ blocks.transpose(0, 2, 1)
    cov = (block_cov[:-1] + block_cov[1:]) / (2 * step)
    eigenvalues, eigenvectors = np.linalg.eigh(cov)
    threshold = np.sum((calibration.T @ eigenvectors) ** 2, axis=1)
    max_dims = int(np.floor(params.max_dims * n_channels + 0.5))
    keep = (eigenvalues < threshold) | (np.arange(n_channels) < n_channels - max_dims - 1)
    trivial = keep.all(axis=1)
    R = np.broadcast_to(np.eye(n_channels), (n_updates, n_channels, n_channels)).copy()
    for j in np.flatnonzero(~trivial):
        V = eigenvectors[j]
        R[j] = calibration.M @ np.linalg.pinv(keep[j][:, None] * (V.T @ calibration.M)) @ V.T
    return R, trivial


def apply_reconstruction(data: np.ndarray, R: np.ndarray, trivial: np.ndarray, step: int) -> tuple[np.ndarray, np.ndarray]:
    """Apply the reconstruction matrices with raised-cosine blending between update points.

    Returns
    -------
    clean : array, shape (n_channels, n_samples)
    changed : array of bool, shape (n_samples,)
        Samples on which a non-identity reconstruction acted.
    """
    clean = data.copy()
    n_samples = data.shape[1]
    changed = np.zeros(n_samples, dtype=bool)
    blend = (1 - np.cos(np.pi * np.arange(1, step + 1) / step)) / 2
    for j in range(1, len(R)):
        if trivial[j - 1] and trivial[j]:
            continue
        start, stop = (j - 1) * step, min(j * step, n_samples)
        if start >= stop:
            break
        x = data[:, start:stop]
        b = blend[:stop - start]
        clean[:, start:stop] = b * (R[j] @ x) + (1 - b) * (R[j - 1] @ x)
        changed[start:stop] = True
    return clean, changed


def process_asr(data: np.ndarray, sfreq: float, calibration: ASRCalibration,
                params: ASRParams) -> tuple[np.ndarray, np.ndarray]:
    """Clean ``data`` with the calibrated ASR (moving window with look-ahead).

    Returns
    -------
    clean : array, shape (n_channels, n_samples)
    changed : array of bool, shape (n_samples,)
    """
    weighted, _ = yulewalk_filter(data, sfreq)
    step = half_window(data.shape[0], sfreq, params)
    R, trivial = reconstruction_matrices(weighted, calibration, step, params)
    return apply_reconstruction(data, R, trivial, step)


def asr_raw(raw: mne.io.BaseRaw, params: ASRParams) -> tuple[mne.io.BaseRaw, dict]:
    """Run ASR on the good EEG channels of ``raw`` (a copy; bad channels are left as they are).

    Returns
    -------
    raw : mne.io.BaseRaw
    facts : dict
        ``share_changed`` (share of samples a reconstruction acted on),
        ``cutoff``, ``calibration_s`` and the processing ``window_s``.
    """
    picks = mne.pick_types(raw.info, eeg=True, exclude="bads")
    data = raw.get_data(picks=picks)
    sfreq = raw.info["sfreq"]
    calibration = calibrate_asr(data, sfreq, params, source_of(raw))
    clean, changed = process_asr(data, sfreq, calibration, params)
    out = raw.copy()
    out._data[picks] = clean
    share = float(changed.mean())
    logger.info("ASR changed %.1f %% of samples", 100 * share)
    return out, {"share_changed": share, "cutoff": params.cutoff, "calibration_s": round(calibration.seconds, 3),
                 "calibrated_on_whole_recording": calibration.whole_recording,
                 "window_s": 2 * half_window(len(picks), sfreq, params) / sfreq}
