"""Gaussian noise with a prescribed spectrum, made by filtering white noise in the FFT domain."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

#: Samples generated per block: bounds the complex spectrum held at once (~32 MB).
_BLOCK_SAMPLES = 2**21


def spectral_noise(
    n_series: int,
    n_times: int,
    sfreq: float,
    amplitude: Callable[[np.ndarray], np.ndarray],
    rng: np.random.Generator,
) -> np.ndarray:
    """Independent stationary Gaussian series with amplitude spectrum ``amplitude(f)``.

    White complex Gaussian Fourier coefficients are weighted by the spectrum and
    transformed back (circularly, which is harmless for the long recordings and
    short epochs made here). The DC and Nyquist terms are zero.

    Parameters
    ----------
    n_series : int
        Number of independent series.
    n_times : int
        Samples per series.
    sfreq : float
        Sampling rate in Hz.
    amplitude : callable
        Maps an array of frequencies (Hz) to the relative amplitude spectrum
        (the square root of the power spectrum); its scale does not matter.
    rng : numpy.random.Generator
        The random source.

    Returns
    -------
    noise : ndarray of float32, shape (n_series, n_times)
        Series with unit expected variance (single precision is ample for
        data written as float32 µV, and halves memory and time).
    """
    freqs = np.fft.rfftfreq(n_times, 1.0 / sfreq)
    shape = np.asarray(amplitude(freqs), dtype=float)
    shape[0] = 0.0
    if n_times % 2 == 0:
        shape[-1] = 0.0
    # E|X_k|^2 = 2 s_k^2 for the one-sided coefficients; variance = 4 sum(s^2) / N^2.
    scale = (shape * n_times / (2.0 * np.sqrt(np.sum(shape**2)))).astype(np.float32)
    out = np.empty((n_series, n_times), dtype=np.float32)
    rows = max(1, _BLOCK_SAMPLES // n_times)
    for start in range(0, n_series, rows):
        stop = min(n_series, start + rows)
        size = (stop - start, freqs.size)
        coef = np.empty(size, dtype=np.complex64)
        coef.real = rng.standard_normal(size, dtype=np.float32)
        coef.imag = rng.standard_normal(size, dtype=np.float32)
        coef *= scale
        out[start:stop] = np.fft.irfft(coef, n=n_times, axis=-1)
    return out


def one_over_f(exponent: float, knee_hz: float) -> Callable[[np.ndarray], np.ndarray]:
    """Amplitude spectrum of 1/f^exponent power, flattened below ``knee_hz``."""
    return lambda freqs: (freqs**2 + knee_hz**2) ** (-exponent / 4.0)


def band(center_hz: float, width_hz: float) -> Callable[[np.ndarray], np.ndarray]:
    """Gaussian-shaped narrow band (e.g. an alpha rhythm) of standard deviation ``width_hz``."""
    return lambda freqs: np.exp(-0.5 * ((freqs - center_hz) / width_hz) ** 2)


def band_pass(low_hz: float, high_hz: float, order: int = 4) -> Callable[[np.ndarray], np.ndarray]:
    """Butterworth-like band-pass magnitude between ``low_hz`` and ``high_hz``."""

    def shape(freqs: np.ndarray) -> np.ndarray:
        with np.errstate(divide="ignore"):
            high = 1.0 / np.sqrt(1.0 + (low_hz / np.maximum(freqs, 1e-12)) ** (2 * order))
        low = 1.0 / np.sqrt(1.0 + (freqs / high_hz) ** (2 * order))
        return high * low

    return shape
