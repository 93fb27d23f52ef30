"""Artifact Subspace Reconstruction with clean_rawdata's semantics.

Calibration (clean_rawdata's ``clean_windows`` and ``asr_calibrate``, our own
code from their description):

- Clean reference data (:func:`calibration_windows`): 1-s windows overlapping
  by 66 %, each channel's window RMS z-scored against a fit of its clean RMS
  distribution (``fit_eeg_distribution``); a window is bad when more than
  ``calibration_max_bad_channels`` of the channels lie above
  ``calibration_max_z``, and every sample of a bad window is dropped.
  (meegkit's own ``clean_windows`` adds a criterion clean_rawdata lacks,
  dropping every window whose z-scores are alike across channels, which
  rejects all of a recording dominated by a common signal.)
- The reference data are spectrally weighted (:func:`spectral_weighting`:
  clean_rawdata's 8th-order Yule-Walker IIR that mimics the inverse of the
  EEG's 1/f shape, with notches at the mains frequency, see below). The
  recording is weighted whole and the clean samples taken from the result;
  clean_rawdata weights the joined clean windows, whose joins then make the
  filter ring (for about half a second with the notches), inflating some
  windows' RMS and narrowing the fitted distributions. The covariance is the
  geometric median of the covariances of successive ``blocksize``-sample
  blocks (Weiszfeld's algorithm with clean_rawdata's relative tolerance;
  meegkit's ``asr_calibrate`` stops on an absolute tolerance, which on
  covariances in V² ends one step from its starting point, the mean), M its square root,
  V its eigenvectors; the RMS of each component V′x in 0.5-s windows (66 %
  overlap) is fitted like the channels above and sets the threshold matrix
  T = diag(μ + kσ)·V′. meegkit's fit of the RMS distributions is used as it
  is: it follows clean_rawdata's line by line.

Processing (clean_rawdata's ``asr_process``; meegkit's ``transform`` uses one
covariance per call): a moving window of N = max(``processing_window_s``,
1.5·channels/sfreq) seconds, rounded down to an even number of samples,
centred on the output sample (a look-ahead of half a window), its covariance
taken from the spectrally weighted data and updated every half window
(clean_asr's step). At each update the principal components whose variance
exceeds the threshold (at most ``max_dims`` of them) are removed and
reconstructed from the rest, R = M·pinv(keep·V′M)·V′, applied to the
unweighted data; successive R are blended with a raised cosine. The ends are
padded by point reflection.

``share_changed`` counts every sample a non-identity reconstruction acted on,
the raised-cosine ramps into and out of it included: around each blink about
a second. How much of the signal went is ``variance_removed``.

Mains interference. Mains pickup is a sinusoid of nearly constant amplitude
that the study's 2–50 Hz band keeps (the pass band ends at 50 Hz) and that the
Yule-Walker weighting amplifies (×1.5 at 50 Hz). Where it is strong it becomes
a component of the weighted calibration data whose window RMS hardly varies
(σ ≈ 1 % of μ), so even at k = 20 its threshold lies only ~15 % above its
typical RMS, and ordinary EEG mixed into that direction — an evoked response,
the filters' edges — crosses it. clean_rawdata's statistics assume that a
component's amplitude fluctuates like EEG; pipelines built on it remove line
noise first (CleanLine, PREP). Here the weighting gets notches at
``line_freq_hz`` and its harmonics below Nyquist, so mains interference is left
out of what ASR measures while the output keeps the band the study analyses;
``line_freq_hz=None`` gives clean_rawdata's weighting alone.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import mne
import numpy as np
from meegkit.utils.asr import fit_eeg_distribution, yulewalk
from scipy.signal import iirnotch, lfilter

from pipeline.errors import InputError
from pipeline.parameters import ASRParams
from pipeline.preprocess.recording import source_of

logger = logging.getLogger(__name__)

#: Corner frequencies (Hz, then Nyquist) and gains of clean_rawdata's Yule-Walker spectral weighting.
WEIGHTING_FREQS_HZ = (0.0, 2.0, 3.0, 13.0, 16.0, 40.0, 80.0)
WEIGHTING_GAINS = (3.0, 0.75, 0.33, 0.33, 1.0, 1.0, 3.0, 3.0)
#: Order of the Yule-Walker weighting filter (clean_rawdata's 8).
WEIGHTING_ORDER = 8
#: Relative tolerance and iteration limit of the geometric median (clean_rawdata's).
MEDIAN_TOL = 1e-5
MEDIAN_MAX_ITER = 500


@dataclass
class ASRCalibration:
    """Calibration state.

    Attributes
    ----------
    M : array, shape (n_channels, n_channels)
        Square root of the robust covariance of the weighted reference data.
    T : array, shape (n_channels, n_channels)
        Threshold matrix diag(μ + kσ)·V′.
    weighting : tuple of array
        ``(b, a)`` of the spectral weighting filter the statistics were taken through.
    seconds : float
        Seconds of reference data.
    whole_recording : bool
        Whether the whole recording calibrated (too few clean windows were found).
    """

    M: np.ndarray
    T: np.ndarray
    weighting: tuple[np.ndarray, np.ndarray]
    seconds: float
    whole_recording: bool


def window_offsets(n_samples: int, window: int, overlap: float) -> np.ndarray:
    """First samples of overlapping windows, as clean_rawdata places them (``round(1:N·(1−overlap):S−N)``)."""
    starts = np.arange(1, n_samples - window + 1e-9, window * (1 - overlap))
    return (np.floor(starts + 0.5) - 1).astype(int)


def window_rms(data: np.ndarray, window: int, offsets: np.ndarray) -> np.ndarray:
    """RMS of each row of ``data`` in the windows ``[offset, offset + window)``, shape (n_rows, n_windows)."""
    cumulative = np.zeros((data.shape[0], data.shape[1] + 1))
    np.cumsum(data**2, axis=1, out=cumulative[:, 1:])
    return np.sqrt(np.maximum(cumulative[:, offsets + window] - cumulative[:, offsets], 0.0) / window)


def fit_clean_rms(rms: np.ndarray, params: ASRParams) -> tuple[float, float]:
    """μ and σ of the clean part of a window-RMS distribution (clean_rawdata's ``fit_eeg_distribution``)."""
    # the fit divides by empty histogram bins on its way to a finite answer
    with np.errstate(divide="ignore", invalid="ignore"):
        mu, sigma, *_ = fit_eeg_distribution(rms, params.min_clean_fraction, params.max_dropout_fraction)
    return mu, sigma


def calibration_windows(data: np.ndarray, sfreq: float, params: ASRParams) -> np.ndarray:
    """Mask of the samples clean_rawdata's ``clean_windows`` keeps as calibration data.

    Parameters
    ----------
    data : array, shape (n_channels, n_samples)
    sfreq : float
    params : ASRParams

    Returns
    -------
    array of bool, shape (n_samples,)
        False on every sample of a bad window (samples no window reaches stay True).
    """
    n_channels, n_samples = data.shape
    window = int(round(params.calibration_window_s * sfreq))
    offsets = window_offsets(n_samples, window, params.window_overlap)
    if offsets.size < 2:
        return np.zeros(n_samples, dtype=bool)
    rms = window_rms(data, window, offsets)
    z = np.empty_like(rms)
    for c in range(n_channels):
        mu, sigma = fit_clean_rms(rms[c], params)
        z[c] = (rms[c] - mu) / sigma if sigma > 0 else np.where(rms[c] > mu, np.inf, 0.0)
    n_bad = int(np.floor(params.calibration_max_bad_channels * n_channels + 0.5))
    bad = np.sort(np.nan_to_num(z, nan=np.inf), axis=0)[n_channels - 1 - n_bad] > params.calibration_max_z
    mask = np.ones(n_samples, dtype=bool)
    for offset in offsets[bad]:
        mask[offset:offset + window] = False
    return mask


def spectral_weighting(sfreq: float, params: ASRParams) -> tuple[np.ndarray, np.ndarray]:
    """The IIR filter ASR takes its statistics through: clean_rawdata's Yule-Walker design and mains notches.

    Returns
    -------
    b, a : array
        Numerator and denominator.
    """
    nyquist = sfreq / 2
    freqs = [*WEIGHTING_FREQS_HZ[:-1], min(WEIGHTING_FREQS_HZ[-1], nyquist - 1), nyquist]
    gains = list(WEIGHTING_GAINS)
    if sfreq < 80:  # clean_rawdata: the 80-Hz corner lies below 40 Hz, so it is dropped with the last gain
        del freqs[-2], gains[-1]
    b, a = yulewalk(WEIGHTING_ORDER, np.array(freqs) / nyquist, np.array(gains))
    if params.line_freq_hz is not None:
        for harmonic in np.arange(params.line_freq_hz, nyquist, params.line_freq_hz):
            b_notch, a_notch = iirnotch(harmonic, harmonic / params.line_notch_width_hz, fs=sfreq)
            b, a = np.convolve(b, b_notch), np.convolve(a, a_notch)
    return b, a


def weighted(data: np.ndarray, weighting: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """``data`` through the spectral weighting, the filter starting at rest (as clean_rawdata's).

    The mains notches ring for about half a second after the start (the
    Yule-Walker filter settles within ~40 samples); no reflection of the start
    does better for both a sinusoid and EEG.
    """
    b, a = weighting
    return lfilter(b, a, data, axis=1)


def geometric_median(points: np.ndarray) -> np.ndarray:
    """Geometric median of the rows of ``points`` (Weiszfeld's algorithm from the coordinate-wise median).

    Iterates until the estimate moves by less than ``MEDIAN_TOL`` of its norm, as
    clean_rawdata does (a tolerance in absolute units would stop at once on
    covariances in V²).
    """
    estimate = np.median(points, axis=0)
    for _ in range(MEDIAN_MAX_ITER):
        distance = np.linalg.norm(points - estimate, axis=1)
        inverse = 1.0 / np.maximum(distance, np.finfo(float).eps * np.linalg.norm(estimate))
        previous, estimate = estimate, inverse @ points / inverse.sum()
        if np.linalg.norm(estimate - previous) <= MEDIAN_TOL * np.linalg.norm(estimate):
            break
    return estimate


def robust_covariance(weighted_data: np.ndarray, blocksize: int) -> np.ndarray:
    """Geometric median of the covariances of successive ``blocksize``-sample blocks (clean_rawdata's).

    The matrices enter as their upper triangles with the off-diagonal entries
    scaled by √2, which keeps the Frobenius distances the median minimises.
    """
    n_channels, n_samples = weighted_data.shape
    n_blocks = n_samples // blocksize
    rows, cols = np.triu_indices(n_channels)
    scale = np.where(rows == cols, 1.0, np.sqrt(2.0))
    blocks = weighted_data[:, :n_blocks * blocksize].reshape(n_channels, n_blocks, blocksize).transpose(1, 0, 2)
    chunk = 2048
    vectors = np.concatenate([(b @ b.transpose(0, 2, 1))[:, rows, cols] for b in
                              (blocks[i:i + chunk] for i in range(0, n_blocks, chunk))]) * (scale / blocksize)
    median = geometric_median(vectors) / scale
    cov = np.zeros((n_channels, n_channels))
    cov[rows, cols] = median
    return cov + np.triu(cov, 1).T


def _psd_sqrt(cov: np.ndarray) -> np.ndarray:
    eigenvalues, eigenvectors = np.linalg.eigh(cov)
    return (eigenvectors * np.sqrt(np.clip(eigenvalues, 0, None))) @ eigenvectors.T


def asr_thresholds(reference: np.ndarray, sfreq: float, params: ASRParams) -> tuple[np.ndarray, np.ndarray]:
    """Mixing matrix M and threshold matrix T from reference data (clean_rawdata's ``asr_calibrate``).

    Parameters
    ----------
    reference : array, shape (n_channels, n_samples)
        Clean (calibration) EEG, spectrally weighted.
    sfreq : float
    params : ASRParams

    Returns
    -------
    M, T : array, shape (n_channels, n_channels)
    """
    M = _psd_sqrt(robust_covariance(reference, params.blocksize))
    _, V = np.linalg.eigh(M)
    window = int(np.floor(params.threshold_window_s * sfreq + 0.5))
    rms = window_rms(V.T @ reference, window, window_offsets(reference.shape[1], window, params.window_overlap))
    fits = np.array([fit_clean_rms(component, params) for component in rms])
    return M, np.diag(fits[:, 0] + params.cutoff * fits[:, 1]) @ V.T


def calibrate_asr(data: np.ndarray, sfreq: float, params: ASRParams, path: str | None = None) -> ASRCalibration:
    """Calibrate ASR on the automatically chosen clean windows of ``data``.

    When the chosen windows hold less than ``min_clean_calibration_s`` (a short
    or artifact-dense recording), the whole recording is used instead, as
    clean_rawdata's ``clean_asr`` does when its window selection fails: the
    calibration's own estimators are robust.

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
    mask = calibration_windows(data, sfreq, params)
    whole = mask.sum() / sfreq < params.min_clean_calibration_s
    if whole:
        logger.warning("only %.1f s of clean calibration windows: calibrating ASR on the whole recording",
                       mask.sum() / sfreq)
    weighting = spectral_weighting(sfreq, params)
    # weighted before the clean windows are joined, so that no filter rings at the joins
    reference = weighted(data, weighting)
    if not whole:
        reference = reference[:, mask]
    M, T = asr_thresholds(reference, sfreq, params)
    return ASRCalibration(M=M, T=T, weighting=weighting, seconds=reference.shape[1] / sfreq, whole_recording=whole)


def half_window(n_channels: int, sfreq: float, params: ASRParams) -> int:
    """Half the processing window in samples (the update step and the look-ahead)."""
    window_s = max(params.processing_window_s, 1.5 * n_channels / sfreq)
    return max(1, int(window_s * sfreq) // 2)


def reconstruction_matrices(weighted_data: np.ndarray, calibration: ASRCalibration, step: int,
                            params: ASRParams) -> tuple[np.ndarray, np.ndarray]:
    """The reconstruction matrix at every update point.

    Update point ``j`` sits at sample ``j·step``; its covariance comes from the
    window [``(j−1)·step``, ``(j+1)·step``) of the spectrally weighted data.

    Parameters
    ----------
    weighted_data : array, shape (n_channels, n_samples)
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
    n_channels, n_samples = weighted_data.shape
    n_updates = -(-n_samples // step) + 1
    n_blocks = n_updates + 1
    # point-reflect both ends so that every window is full
    pad_after = n_blocks * step - n_samples - step
    padded = np.pad(weighted_data, ((0, 0), (step, max(pad_after, 0))), mode="reflect", reflect_type="odd")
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


def apply_reconstruction(data: np.ndarray, R: np.ndarray, trivial: np.ndarray,
                         step: int) -> tuple[np.ndarray, np.ndarray]:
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
    step = half_window(data.shape[0], sfreq, params)
    R, trivial = reconstruction_matrices(weighted(data, calibration.weighting), calibration, step, params)
    return apply_reconstruction(data, R, trivial, step)


def asr_raw(raw: mne.io.BaseRaw, params: ASRParams) -> tuple[mne.io.BaseRaw, dict]:
    """Run ASR on the good EEG channels of ``raw`` (a copy; bad channels are left as they are).

    Returns
    -------
    raw : mne.io.BaseRaw
    facts : dict
        ``share_changed`` (share of samples a non-identity reconstruction acted on,
        the raised-cosine ramps into and out of it included), ``variance_removed``
        (1 − output variance / input variance, summed over the channels), ``cutoff``,
        ``calibration_s``, ``calibrated_on_whole_recording``, the processing
        ``window_s`` and ``line_freq_hz`` (mains notched out of the statistics).
    """
    picks = mne.pick_types(raw.info, eeg=True, exclude="bads")
    data = raw.get_data(picks=picks)
    sfreq = raw.info["sfreq"]
    calibration = calibrate_asr(data, sfreq, params, source_of(raw))
    clean, changed = process_asr(data, sfreq, calibration, params)
    out = raw.copy()
    out._data[picks] = clean
    share = float(changed.mean())
    variance_removed = float(1 - np.sum(np.var(clean, axis=1)) / np.sum(np.var(data, axis=1)))
    logger.info("ASR changed %.1f %% of samples, removing %.1f %% of the variance", 100 * share,
                100 * variance_removed)
    return out, {"share_changed": share, "variance_removed": variance_removed, "cutoff": params.cutoff,
                 "calibration_s": round(calibration.seconds, 3),
                 "calibrated_on_whole_recording": calibration.whole_recording,
                 "window_s": 2 * half_window(len(picks), sfreq, params) / sfreq, "line_freq_hz": params.line_freq_hz}
