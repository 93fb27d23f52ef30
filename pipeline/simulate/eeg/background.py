"""Ongoing brain activity and amplifier noise: spread 1/f sources, posterior alpha, white sensor noise.

Many independent cortical sources with the same 1/f spectrum, projected
through the forward model, give scalp data whose covariance is ``G Gᵀ`` (G the
source-to-scalp gain scaled by the source strength). Drawing all sources
separately and projecting them is exactly equivalent in distribution to
mixing 32 independent 1/f series with ``U S`` from the SVD ``G = U S Vᵀ``, which
is what is done here: the same physics at 32 instead of 240 series.
"""

from __future__ import annotations

import functools

import numpy as np

from pipeline.simulate.eeg.head import SFREQ, head_model
from pipeline.simulate.eeg.noise import band, one_over_f, spectral_noise
from pipeline.simulate.eeg.traits import EEGTraits

#: Below this frequency (Hz) the background spectrum flattens instead of growing as 1/f.
BACKGROUND_KNEE_HZ = 1.0

#: Share of random tangential tilt in a cortical source's orientation (0 = purely radial).
ORIENTATION_TILT = 0.6

#: Number of posterior cortical sources that carry the alpha rhythm.
N_ALPHA_SOURCES = 8

#: Standard deviation of the alpha peak in Hz (its spectral width).
ALPHA_WIDTH_HZ = 0.8

#: Electrodes around which the alpha generators lie (the sources nearest their centroid).
ALPHA_SITES = ("O1", "Oz", "O2", "POz")

#: Per-channel spread of amplifier noise (log-normal σ around the participant's level).
SENSOR_NOISE_SPREAD = 0.2

#: Recording kinds with the eyes closed.
EYES_CLOSED_KINDS = ("eyesclosed",)


def cortical_orientations(traits: EEGTraits) -> np.ndarray:
    """Unit orientations of the cortical sources: radial, tilted by the participant's folding."""
    head = head_model()
    rng = np.random.default_rng(traits.orientation_seed)
    ori = head.cortical_normal + ORIENTATION_TILT * rng.standard_normal(head.cortical_normal.shape)
    return ori / np.linalg.norm(ori, axis=1, keepdims=True)


def alpha_source_indices() -> np.ndarray:
    """Indices of the cortical sources that generate alpha (nearest the occipital electrodes)."""
    head = head_model()
    centre = head.electrodes[[head.ch_names.index(name) for name in ALPHA_SITES]].mean(axis=0)
    return np.argsort(np.linalg.norm(head.cortical_pos - centre, axis=1))[:N_ALPHA_SOURCES]


@functools.lru_cache(maxsize=64)
def _mixing(traits: EEGTraits) -> tuple[np.ndarray, np.ndarray]:
    """(1/f mixing matrix (32, 32), alpha gain (32, n_alpha)) in V per unit-variance series (eyes open)."""
    head = head_model()
    gain = np.einsum("cnk,nk->cn", head.cortical_gain, cortical_orientations(traits))
    u, s, _ = np.linalg.svd(gain * traits.background_moment_nam * 1e-9, full_matrices=False)
    alpha = gain[:, alpha_source_indices()] * traits.alpha_moment_nam * 1e-9
    return u * s, alpha


def simulate_background(kind: str, n_times: int, traits: EEGTraits, rng: np.random.Generator) -> np.ndarray:
    """Background EEG: 1/f cortical activity, posterior alpha and amplifier noise.

    Parameters
    ----------
    kind : str
        ``'eyesopen'``, ``'eyesclosed'`` or ``'task'`` (eyes open); closed eyes
        multiply alpha by ``traits.alpha_eyes_closed_gain``.
    n_times : int
        Samples at :data:`~pipeline.simulate.eeg.head.SFREQ`.
    traits : EEGTraits
        The participant.
    rng : numpy.random.Generator
        The random source.

    Returns
    -------
    data : ndarray of float32, shape (32, n_times)
        Scalp potentials in V.
    """
    mixing, alpha_gain = (m.astype(np.float32) for m in _mixing(traits))
    data = mixing @ spectral_noise(mixing.shape[1], n_times, SFREQ,
                                   one_over_f(traits.background_exponent, BACKGROUND_KNEE_HZ), rng)
    alpha_scale = traits.alpha_eyes_closed_gain if kind in EYES_CLOSED_KINDS else 1.0
    alpha = spectral_noise(alpha_gain.shape[1], n_times, SFREQ, band(traits.alpha_freq_hz, ALPHA_WIDTH_HZ), rng)
    data += (alpha_gain * np.float32(alpha_scale)) @ alpha
    del alpha
    levels = traits.sensor_noise_uv * 1e-6 * rng.lognormal(0.0, SENSOR_NOISE_SPREAD, size=len(data))
    for row, level in zip(data, levels):
        row += np.float32(level) * rng.standard_normal(n_times, dtype=np.float32)
    return data
