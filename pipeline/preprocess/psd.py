"""Baseline-normalised power spectra per third, and band power.

Each 400-ms epoch's spectrum is what EEGLAB's ``spectopo`` computes
(:class:`~pipeline.config.parameters.PSDParams`): by default its ``pwelch`` branch,
the one MATLAB with the Signal Processing Toolbox takes, i.e. one symmetric
Hamming window over the whole 100-sample epoch, a 100-point FFT (51 bins
2.5 Hz apart), no mean removed, density scaling. ``method="spectopo_spec"``
is its branch without the toolbox (GNU Octave's): EEGLAB's ``spec``, which
runs ``timef`` on 64-sample Hann windows. The spectra are averaged (in power)
over the epochs of each third, as ``spectopo`` averages over the epochs it is
given. The eyes-open baseline goes through the same chain: its clean recording
is cut into consecutive, non-overlapping windows of the epoch's length, whose
spectra are averaged. The normalised spectrum is the difference in dB,
``10 log10(P_third) - 10 log10(P_baseline)``, bin by bin.

Band power is taken over the bins in ``[low, high)`` Hz (the last band keeps
its upper edge): by default the mean of the bins' normalised dB values
(``PSDParams.band_average``).

The spectra of thousands of epochs are computed on the whole
``(n_epochs, n_channels, n_times)`` array, a chunk of epochs at a time, with
:func:`scipy.signal.welch` (one call per chunk; a test checks it against
:meth:`mne.Epochs.compute_psd` for ``welch_padded``). Multitaper uses
:func:`mne.time_frequency.psd_array_multitaper`, which is already vectorised.
"""

from __future__ import annotations

import logging
from os import PathLike
from pathlib import Path

import mne
import numpy as np
import pandas as pd
from mne.time_frequency import psd_array_multitaper
from numpy.typing import NDArray

from pipeline.config.parameters import Parameters, PSDParams
from pipeline.errors import InputError
from pipeline.naming import names_from_path
from pipeline.preprocess.epochs import read_clean_raw
from pipeline.preprocess.segments import segment_names
from pipeline.table_schemas import SPECTRA, write_table

logger = logging.getLogger(__name__)

#: Columns of a recording's ``…_psd.tsv``: spectra per third, before and after normalisation.
SPECTRA_COLUMNS = SPECTRA.names

#: ``method`` values of :class:`~pipeline.config.parameters.PSDParams`.
PSD_METHODS = ("spectopo", "spectopo_spec", "welch_padded", "multitaper")

#: EEGLAB's ``timef`` scales a Hann-windowed FFT's power by ``2 / 0.375`` (one-sided, and
#: the Hann window's mean square 0.375), and its ``spec`` the mean over windows by
#: ``2.7 / window`` (a factor its author fitted to MATLAB's ``psd``): constants of the
#: reference code, not choices.
_TIMEF_POWER_FACTOR = 2.0 / 0.375
_SPEC_SCALE = 2.7


def _nextpow2(value: float) -> int:
    """MATLAB's ``nextpow2``: the smallest integer ``p`` with ``2**p >= |value|``."""
    return int(np.ceil(np.log2(abs(value))))


def spectopo_window(n_times: int, sfreq: float, params: PSDParams) -> tuple[int, int]:
    """``spectopo``'s window length and FFT length in samples.

    Parameters
    ----------
    n_times : int
        Samples per epoch (``spectopo``'s ``frames``).
    sfreq : float
        Sampling rate in Hz.
    params : PSDParams
        ``winsize`` (None: ``min(round(srate), frames)``) and ``freqfac``.

    Returns
    -------
    window, n_fft : int
    """
    window = params.winsize if params.winsize is not None else min(int(np.floor(sfreq + 0.5)), n_times)
    return window, window * params.freqfac


def _spectopo_pwelch(data: NDArray, sfreq: float, params: PSDParams) -> tuple[NDArray, NDArray]:
    """``spectopo``'s ``pwelch`` branch on every epoch and channel."""
    from scipy.signal import welch  # imported here: the group jobs that import this module need none of it
    from scipy.signal.windows import hamming  # here: as welch

    window, n_fft = spectopo_window(data.shape[-1], sfreq, params)
    freqs, psd = welch(data, sfreq, window=hamming(window, sym=True), nperseg=window, noverlap=params.overlap,
                       nfft=n_fft, detrend=False, scaling="density", axis=-1)
    return psd, freqs


def _eeglab_hanning(n: int) -> NDArray:
    """EEGLAB's (and MATLAB's) symmetric ``hanning(n)``: no zero at either end."""
    return 0.5 * (1.0 - np.cos(2.0 * np.pi * np.arange(1, n + 1) / (n + 1)))


def _spectopo_spec(data: NDArray, sfreq: float, params: PSDParams) -> tuple[NDArray, NDArray]:
    """``spectopo``'s toolbox-free branch: EEGLAB's ``spec`` (through ``timef``) on every epoch and channel."""
    n_times = data.shape[-1]
    window, n_fft = spectopo_window(n_times, sfreq, params)
    # spec(): the FFT length and window are promoted to powers of two and capped by the epoch
    n_fft = min(n_times, 2 ** _nextpow2(n_fft))
    win = min(2 ** _nextpow2(window), n_times)
    win = 2 ** int(np.floor(np.log2(win)))
    padratio = 2 ** _nextpow2(n_fft / win)
    n_windows = max(n_times // (win - params.overlap), 2)
    # timef(): at most frames - winsize windows, spread evenly from the first to the last sample
    n_windows = min(n_windows, n_times - win)
    if n_windows < 2:
        raise ValueError(f"EEGLAB's spec needs epochs longer than its {win}-sample window, got {n_times} samples")
    step = (n_times - win) / (n_windows - 1)
    taper = _eeglab_hanning(win)
    length = padratio * win
    power = np.zeros((*data.shape[:-1], length // 2))
    for j in range(n_windows):
        start = int(np.floor(j * step))
        segment = data[..., start:start + win]
        segment = segment - segment.mean(axis=-1, keepdims=True)
        spectrum = np.fft.fft(segment * taper, n=length, axis=-1) / win
        power += _TIMEF_POWER_FACTOR * np.abs(spectrum[..., 1:length // 2 + 1]) ** 2
    freqs = np.linspace(0.0, sfreq / 2, length // 2 + 1)[1:]
    return power / n_windows * _SPEC_SCALE / win, freqs


def _welch_padded(data: NDArray, sfreq: float, params: PSDParams) -> tuple[NDArray, NDArray]:
    """What :func:`mne.time_frequency.psd_array_welch` computes with one zero-padded window per epoch."""
    from scipy.signal import welch  # here: as above

    n_times = data.shape[-1]
    freqs, psd = welch(data, sfreq, window=params.window, nperseg=n_times, noverlap=0,
                       nfft=max(params.n_fft, n_times), detrend="constant", axis=-1)
    return psd, freqs


def psd_array(data: np.ndarray, sfreq: float, params: PSDParams) -> tuple[np.ndarray, np.ndarray]:
    """Power spectral density of every epoch and channel (the fast path).

    Parameters
    ----------
    data : ndarray, shape (n_epochs, n_channels, n_times)
        Epochs (volts in the pipeline; any unit U gives U²/Hz).
    sfreq : float
        Sampling rate in Hz.
    params : PSDParams
        Method, window, FFT length, bandwidth, frequency range, chunk size.

    Returns
    -------
    psd : ndarray, shape (n_epochs, n_channels, n_freqs)
        In V²/Hz, the bins within ``[fmin, fmax]``.
    freqs : ndarray, shape (n_freqs,)
    """
    if params.method not in PSD_METHODS:
        raise ValueError(f"PSD method must be one of {', '.join(PSD_METHODS)}, not {params.method!r}")
    chunks = []
    freqs = None
    for start in range(0, len(data), params.epochs_per_chunk):
        chunk = np.asarray(data[start:start + params.epochs_per_chunk], dtype=float)
        if params.method == "multitaper":
            psd, freqs = psd_array_multitaper(chunk, sfreq, fmin=params.fmin, fmax=params.fmax,
                                              bandwidth=params.mt_bandwidth, verbose="error")
        else:
            compute = {"spectopo": _spectopo_pwelch, "spectopo_spec": _spectopo_spec,
                       "welch_padded": _welch_padded}[params.method]
            psd, all_freqs = compute(chunk, sfreq, params)
            keep = (all_freqs >= params.fmin) & (all_freqs <= params.fmax)
            psd, freqs = psd[..., keep], all_freqs[keep]
        chunks.append(psd)
    return np.concatenate(chunks), freqs


def baseline_epochs(raw: mne.io.BaseRaw, n_times: int) -> mne.Epochs:
    """Cut a baseline recording into consecutive, non-overlapping windows of ``n_times`` samples.

    Windows that touch a ``BAD_…`` annotation are dropped, as for the task epochs.
    """
    duration = n_times / raw.info["sfreq"]
    return mne.make_fixed_length_epochs(raw, duration=duration, overlap=0.0, preload=True,
                                        reject_by_annotation=True, verbose="error")


def normalised_spectra(epochs: mne.BaseEpochs, baseline: mne.BaseEpochs, params: Parameters) -> pd.DataFrame:
    """Mean spectrum of each third, its baseline, and their ratio in dB.

    Parameters
    ----------
    epochs : mne.Epochs
        Task epochs with a ``segment`` metadata column (:func:`.epochs.make_epochs`).
    baseline : mne.Epochs
        Baseline windows of the same length and channels (:func:`baseline_epochs`).
    params : Parameters
        ``params.psd`` and ``params.epochs.n_segments``.

    Returns
    -------
    spectra : DataFrame
        Columns ``segment, channel, freq, n_epochs, psd, baseline_psd, power_db``
        (power in V²/Hz), one row per segment × channel × frequency.

    Raises
    ------
    ValueError
        If the channels differ, or a segment has no epochs.
    """
    if epochs.ch_names != baseline.ch_names:
        raise ValueError(f"the baseline's channels {baseline.ch_names} differ from the epochs' {epochs.ch_names}")
    if epochs.info["sfreq"] != baseline.info["sfreq"]:
        raise ValueError(f"the baseline is at {baseline.info['sfreq']} Hz, the epochs at {epochs.info['sfreq']} Hz")
    sfreq = epochs.info["sfreq"]
    psd, freqs = psd_array(epochs.get_data(picks="all"), sfreq, params.psd)
    base_psd, _ = psd_array(baseline.get_data(picks="all"), sfreq, params.psd)
    base_mean = base_psd.mean(axis=0)
    segments = epochs.metadata["segment"].to_numpy()
    frames = []
    for name in segment_names(params.epochs.n_segments):
        selected = segments == name
        if not selected.any():
            raise ValueError(f"no epochs in segment {name}")
        mean = psd[selected].mean(axis=0)
        frames.append(pd.DataFrame({
            "segment": name,
            "channel": np.repeat(epochs.ch_names, len(freqs)),
            "freq": np.tile(freqs, len(epochs.ch_names)),
            "n_epochs": int(selected.sum()),
            "psd": mean.ravel(),
            "baseline_psd": base_mean.ravel(),
            "power_db": 10 * np.log10(mean.ravel()) - 10 * np.log10(base_mean.ravel()),
        }))
    return pd.concat(frames, ignore_index=True)


def band_power(spectra: pd.DataFrame, bands: dict[str, tuple[float, float]],
               average: str | None = None) -> pd.DataFrame:
    """Baseline-normalised band power in dB from per-third spectra.

    Parameters
    ----------
    spectra : DataFrame
        Rows of :func:`normalised_spectra` (any extra key columns such as
        ``participant`` and ``condition`` are kept).
    bands : dict
        ``{name: (low, high)}`` in Hz; a bin belongs to ``[low, high)``, and to the
        last band also at its upper edge.
    average : {"db", "power"} | None
        ``"db"``: the mean of the bins' ``power_db``; ``"power"``: 10 log10 of the
        bins' mean power over their mean baseline power. None:
        ``PSDParams().band_average``.

    Returns
    -------
    power : DataFrame
        The key columns, ``band`` and ``power_db``.
    """
    average = PSDParams().band_average if average is None else average
    if average not in ("db", "power"):
        raise ValueError(f"band average must be 'db' or 'power', not {average!r}")
    keys = [c for c in spectra.columns if c not in ("freq", *SPECTRA.value_names)]
    freqs = spectra["freq"].to_numpy()
    top = max(high for _, high in bands.values())
    frames = []
    for name, (low, high) in bands.items():
        in_band = (freqs >= low) & ((freqs < high) | ((high == top) & (freqs == high)))
        if not np.any(in_band):
            raise ValueError(f"band {name} ({low}–{high} Hz) holds no frequency bin of the spectra")
        groups = spectra[in_band].groupby(keys, sort=False)
        if average == "db":
            value = groups["power_db"].mean()
        else:
            means = groups[["psd", "baseline_psd"]].mean()
            value = 10 * np.log10(means["psd"] / means["baseline_psd"])
        frames.append(pd.DataFrame({"band": name, "power_db": value}).reset_index())
    return pd.concat(frames, ignore_index=True)[[*keys, "band", "power_db"]]


def run_psd(epo_fif: str | PathLike, baseline_fif: str | PathLike, psd_out: str | PathLike,
            params: Parameters, *, participant: str | None = None, condition: str | None = None) -> Path:
    """The PSD stage: epochs + clean eyes-open baseline → ``…_psd.tsv`` (spectra per third).

    Parameters
    ----------
    epo_fif : path-like
        Epochs of one condition (``…_epo.fif`` from :func:`.epochs.run_epochs`).
    baseline_fif : path-like
        The clean eyes-open recording of the same participant (``…acq-eyesopen_desc-clean_eeg.fif``).
    psd_out : path-like
        The TSV to write (columns :data:`SPECTRA_COLUMNS`).
    params : Parameters
        The manifest's parameters.
    participant, condition : str | None
        Default: read from ``epo_fif``'s name.

    Returns
    -------
    psd_out : Path
    """
    if participant is None or condition is None:
        parsed = names_from_path(epo_fif)
        participant, condition = participant or parsed[0], condition or parsed[1]
    try:
        epochs = mne.read_epochs(epo_fif, preload=True, verbose="error")
    except Exception as err:  # MNE raises many kinds on a foreign or truncated file
        raise InputError(epo_fif, f"cannot read the epochs: {err!r}") from None
    if epochs.metadata is None or "segment" not in epochs.metadata:
        raise InputError(epo_fif, "the epochs have no 'segment' metadata (made by run_epochs?)")
    base = baseline_epochs(read_clean_raw(baseline_fif), len(epochs.times))
    if len(base) == 0:
        raise InputError(baseline_fif, "no clean baseline window of the epoch's length")
    try:
        spectra = normalised_spectra(epochs, base, params)
    except ValueError as err:
        raise InputError(epo_fif, str(err)) from None
    spectra.insert(0, "condition", condition)
    spectra.insert(0, "participant", participant)
    write_table(psd_out, spectra, SPECTRA)
    logger.info("%s: spectra of %d epochs, %d baseline windows", psd_out, len(epochs), len(base))
    return Path(psd_out)
