"""Baseline-normalised power spectra per third, and band power.

Each 400-ms epoch's spectrum is computed with :class:`~pipeline.parameters.PSDParams`
(by default Welch's method with one Hamming window over the whole 100-sample
epoch, zero-padded to 250 points: 1-Hz bins, 2.5-Hz resolution, as EEGLAB's
``spectopo`` treats short epochs). The spectra are averaged (in power) over
the epochs of each third. The eyes-open baseline goes through the same chain:
its clean recording is cut into consecutive, non-overlapping windows of the
epoch's length, whose spectra are averaged. The normalised spectrum is the
difference in dB, ``10 log10(P_third / P_baseline)``.

Band power is the mean power over the bins in ``[low, high)`` Hz (the last
band keeps its upper edge), taken to dB and minus the baseline's band power in
dB, so a band's value is its power relative to rest.

The spectra of thousands of epochs are computed on the whole
``(n_epochs, n_channels, n_times)`` array, a chunk of epochs at a time.
:meth:`mne.Epochs.compute_psd` and :func:`mne.time_frequency.psd_array_welch`
(MNE 1.13) call SciPy once per epoch × channel through ``apply_along_axis``;
:func:`scipy.signal.welch` on the array gives the same numbers (a test checks
it) 10–20× faster on a paper-size condition (benchmarks/bench_epochs_stats.py). Multitaper uses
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
from scipy.signal import welch

from pipeline.errors import InputError
from pipeline.io.atomic import write_tsv
from pipeline.naming import names_from_path
from pipeline.parameters import Parameters, PSDParams
from pipeline.preprocess.epochs import read_clean_raw
from pipeline.preprocess.segments import segment_names

logger = logging.getLogger(__name__)

#: Columns of a recording's ``…_psd.tsv``: spectra per third, before and after normalisation.
SPECTRA_COLUMNS = ("participant", "condition", "segment", "channel", "freq", "n_epochs",
                   "psd", "baseline_psd", "power_db")


def psd_array(data: np.ndarray, sfreq: float, params: PSDParams) -> tuple[np.ndarray, np.ndarray]:
    """Power spectral density of every epoch and channel (the fast path).

    Parameters
    ----------
    data : ndarray, shape (n_epochs, n_channels, n_times)
        Epochs in volts.
    sfreq : float
        Sampling rate in Hz.
    params : PSDParams
        Method, window, FFT length, bandwidth, frequency range, chunk size.

    Returns
    -------
    psd : ndarray, shape (n_epochs, n_channels, n_freqs)
        In V²/Hz.
    freqs : ndarray, shape (n_freqs,)
    """
    n_times = data.shape[-1]
    chunks = []
    freqs = None
    for start in range(0, len(data), params.epochs_per_chunk):
        chunk = data[start:start + params.epochs_per_chunk]
        if params.method == "welch":
            # what psd_array_welch computes (constant detrend, density scaling,
            # one window per epoch), vectorised over epochs × channels
            all_freqs, psd = welch(chunk, sfreq, window=params.window, nperseg=n_times, noverlap=0,
                                   nfft=max(params.n_fft, n_times), detrend="constant", axis=-1)
            keep = (all_freqs >= params.fmin) & (all_freqs <= params.fmax)
            psd, freqs = psd[..., keep], all_freqs[keep]
        elif params.method == "multitaper":
            psd, freqs = psd_array_multitaper(chunk, sfreq, fmin=params.fmin, fmax=params.fmax,
                                              bandwidth=params.mt_bandwidth, verbose="error")
        else:
            raise ValueError(f"PSD method must be 'welch' or 'multitaper', not {params.method!r}")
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
            "power_db": 10 * np.log10(mean.ravel() / base_mean.ravel()),
        }))
    return pd.concat(frames, ignore_index=True)


def band_power(spectra: pd.DataFrame, bands: dict[str, tuple[float, float]]) -> pd.DataFrame:
    """Baseline-normalised band power in dB from per-third spectra.

    Parameters
    ----------
    spectra : DataFrame
        Rows of :func:`normalised_spectra` (any extra key columns such as
        ``participant`` and ``condition`` are kept).
    bands : dict
        ``{name: (low, high)}`` in Hz; a bin belongs to ``[low, high)``, and to the
        last band also at its upper edge.

    Returns
    -------
    power : DataFrame
        The key columns, ``band`` and ``power_db`` = 10 log10(band power / baseline band power).
    """
    keys = [c for c in spectra.columns if c not in ("freq", "n_epochs", "psd", "baseline_psd", "power_db")]
    freqs = spectra["freq"].to_numpy()
    top = max(high for _, high in bands.values())
    frames = []
    for name, (low, high) in bands.items():
        in_band = (freqs >= low) & ((freqs < high) | ((high == top) & (freqs == high)))
        if not np.any(in_band):
            raise ValueError(f"band {name} ({low}–{high} Hz) holds no frequency bin of the spectra")
        sums = spectra[in_band].groupby(keys, sort=False)[["psd", "baseline_psd"]].mean()
        frames.append(pd.DataFrame({"band": name, "power_db": 10 * np.log10(sums["psd"] / sums["baseline_psd"])})
                      .reset_index())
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
    write_tsv(psd_out, spectra[list(SPECTRA_COLUMNS)])
    logger.info("%s: spectra of %d epochs, %d baseline windows", psd_out, len(epochs), len(base))
    return Path(psd_out)
