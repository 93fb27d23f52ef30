"""ASR with clean_rawdata's semantics: its pieces on constructed data with known answers, then ASR on short
simulated recordings scored against their ground truth (clean stretches kept, blinks, EMG and pops shrunk)."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from scipy.signal import freqz

from pipeline.parameters import ASRParams, Parameters
from pipeline.preprocess.asr import (asr_raw, calibrate_asr, calibration_windows, fit_clean_rms, geometric_median,
                                     process_asr, robust_covariance, spectral_weighting, weighted, window_offsets,
                                     window_rms)
from pipeline.preprocess.bandpass import bandpass_raw
from pipeline.preprocess.resample import resample_raw
from pipeline.preprocess.validation import ARTIFACT_MARGIN_S, TRANSIENT_KINDS, artifact_mask, edge_mask

sys.path.insert(0, str(Path(__file__).parent))
from eeg_sim_events import synthetic_events  # noqa: E402

SFREQ = 250.0


def band_limited_noise(rng: np.random.Generator, n_channels: int, n_times: int) -> np.ndarray:
    """Spatially mixed 2–40 Hz noise, in V (~10 µV)."""
    white = rng.standard_normal((n_channels, n_times + 500))
    spectrum = np.fft.rfft(white, axis=1)
    freqs = np.fft.rfftfreq(n_times + 500, 1 / SFREQ)
    spectrum[:, (freqs < 2) | (freqs > 40)] = 0
    noise = np.fft.irfft(spectrum, n_times + 500, axis=1)[:, 250:250 + n_times]
    mixing = rng.normal(size=(n_channels, n_channels)) + 2 * np.eye(n_channels)
    mixed = mixing @ noise
    return 10e-6 * mixed / mixed.std()


def test_window_offsets_follow_clean_rawdata():
    # MATLAB: round(1:125*(1-0.5):400-125) = 1 64 126 189 251 (halves round away from zero, not to even)
    np.testing.assert_array_equal(window_offsets(400, 125, 0.5), [0, 63, 125, 188, 250])
    rms = window_rms(np.arange(6.0)[None], 2, np.array([0, 2, 4]))
    np.testing.assert_allclose(rms[0], np.sqrt([0.5, 6.5, 20.5]))


def test_geometric_median_known_answers_at_any_scale():
    triangle = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, np.sqrt(3) / 2]])  # Fermat point = centroid
    np.testing.assert_allclose(geometric_median(triangle), triangle.mean(axis=0), atol=1e-4)
    line = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0], [1000.0, 0.0]])  # collinear: the median
    np.testing.assert_allclose(geometric_median(line), [2.0, 0.0], atol=1e-3)
    # covariances in V² are ~1e-10: a tolerance in absolute units would stop at the starting point
    skewed = np.random.default_rng(0).lognormal(0.0, 1.0, size=(400, 3))
    np.testing.assert_allclose(geometric_median(skewed * 1e-10), geometric_median(skewed) * 1e-10, rtol=1e-4)
    assert not np.allclose(geometric_median(skewed), np.median(skewed, axis=0), rtol=1e-3)


def test_robust_covariance_resists_a_burst():
    rng = np.random.default_rng(1)
    mixing = rng.normal(size=(4, 4))
    data = mixing @ rng.standard_normal((4, 20000))
    data[2, 5000:6000] += 30 * rng.standard_normal(1000)  # 5 % of the samples: a burst on one channel
    truth = mixing @ mixing.T
    robust = robust_covariance(data, 10)
    np.testing.assert_allclose(robust, robust.T)
    assert np.linalg.norm(robust - truth) / np.linalg.norm(truth) < 0.15
    assert np.linalg.norm(np.cov(data) - truth) / np.linalg.norm(truth) > 2


def test_spectral_weighting_is_clean_rawdatas_with_mains_notches():
    plain = spectral_weighting(SFREQ, replace(ASRParams(), line_freq_hz=None))
    notched = spectral_weighting(SFREQ, ASRParams())
    freqs = np.array([1.0, 10.0, 20.0, 30.0, 50.0, 70.0])
    _, h_plain = freqz(*plain, worN=freqs, fs=SFREQ)
    _, h_notched = freqz(*notched, worN=freqs, fs=SFREQ)
    g_plain, g_notched = np.abs(h_plain), np.abs(h_notched)
    # the inverse of the EEG's 1/f shape: more weight at delta and gamma than at alpha
    assert g_plain[0] > 2.5 * g_plain[1] and g_plain[5] > 2.5 * g_plain[1]
    assert g_notched[4] < 0.02 * g_plain[4]
    np.testing.assert_allclose(g_notched[:4], g_plain[:4], rtol=0.03)


def test_calibration_windows_drop_every_sample_of_a_bad_window():
    rng = np.random.default_rng(2)
    data = band_limited_noise(rng, 8, int(300 * SFREQ))  # ~900 windows: a stable fit of the RMS distributions
    data[:3, 2500:2550] += 300e-6 * rng.standard_normal((3, 50))  # 3 of 8 channels: more than 7.5 %
    mask = calibration_windows(data, SFREQ, ASRParams())
    window = int(SFREQ)
    expected = np.ones(data.shape[1], dtype=bool)
    for offset in window_offsets(data.shape[1], window, ASRParams().window_overlap):
        if offset < 2550 and offset + window > 2500:
            expected[offset:offset + window] = False
    np.testing.assert_array_equal(mask, expected)


def _threshold_over_typical(data: np.ndarray, params: ASRParams) -> np.ndarray:
    """(μ + kσ) / median window RMS of each calibration component, strongest component last."""
    calibration = calibrate_asr(data, SFREQ, params)
    _, V = np.linalg.eigh(calibration.M)
    x = V.T @ weighted(data, calibration.weighting)
    window = int(params.threshold_window_s * SFREQ)
    rms = window_rms(x, window, window_offsets(x.shape[1], window, params.window_overlap))
    mu, sigma = np.array([fit_clean_rms(component, params) for component in rms]).T
    return (mu + params.cutoff * sigma) / np.median(rms, axis=1)


def test_mains_interference_gets_a_threshold_it_always_nearly_reaches_unless_notched():
    rng = np.random.default_rng(3)
    n_times = int(120 * SFREQ)
    data = band_limited_noise(rng, 8, n_times)
    pattern = rng.uniform(0.5, 1.5, 8)[:, None]
    data += 15e-6 * pattern * np.sin(2 * np.pi * 50 * np.arange(n_times) / SFREQ)
    plain = _threshold_over_typical(data, replace(ASRParams(), line_freq_hz=None))
    notched = _threshold_over_typical(data, ASRParams())
    assert plain[-1] < 1.4  # the mains component: σ ≈ 1 % of μ, so k = 20 puts its threshold close above it
    assert notched.min() > 2.0  # without it every component's threshold lies far above its typical RMS


# ---- short simulated recordings, scored against their ground truth -------------------------------------

#: Recordings whose 20 s hold blinks, pops and muscle bursts (with another seed a recording may have none).
SEEDS = (2, 5)
DURATION_S = 40.0
#: A participant with a few of every transient artifact in 20 s. Muscle bursts are made stronger than the drawn
#: 10–35 µV: most of their 20–150 Hz power lies above the 50-Hz band edge, and in 2–50 Hz the drawn ones mostly
#: stay within what ASR at k = 20 accepts as EEG.
TRAITS = dict(blink_rate_per_min=9.0, saccade_rate_per_min=3.0, emg_rate_per_min=6.0, emg_amplitude_uv=80.0,
              pop_rate_per_min=3.0, line_noise_uv=4.0)


@pytest.fixture(scope="module", params=SEEDS)
def simulated_asr(request):
    from pipeline.simulate.eeg.recording import simulate_recording
    from pipeline.simulate.eeg.traits import EEGTraits

    rng = np.random.default_rng(request.param)
    raw, truth, _ = simulate_recording("task", duration_s=DURATION_S, events=synthetic_events(DURATION_S, rng),
                                       traits=EEGTraits(**TRAITS), rng=rng)
    params = Parameters()
    resampled, _ = resample_raw(raw, params.resample)
    filtered, band = bandpass_raw(resampled, params.bandpass)
    data = filtered.get_data()
    calibration = calibrate_asr(data, SFREQ, params.asr)
    clean, changed = process_asr(data, SFREQ, calibration, params.asr)
    _, facts = asr_raw(filtered, params.asr)
    return truth, filtered.ch_names, data, clean, changed, band, facts


def _stretches(truth: dict, kind: str, n_times: int):
    for artifact in truth["artifacts"]:
        if artifact["kind"] == kind:
            for onset, duration in zip(artifact["onsets_s"], artifact["durations_s"]):
                one = {"artifacts": [{"kind": kind, "onsets_s": [onset], "durations_s": [duration]}]}
                yield artifact, artifact_mask(one, SFREQ, n_times, (kind,), 0.0)


def _rms_ratio(before: np.ndarray, after: np.ndarray, rows: list[int], inside: np.ndarray) -> float:
    return float(np.sqrt(np.sum(after[np.ix_(rows, inside)] ** 2) / np.sum(before[np.ix_(rows, inside)] ** 2)))


def test_asr_leaves_artifact_free_stretches_untouched(simulated_asr):
    truth, _, before, after, changed, band, _ = simulated_asr
    n_times = before.shape[1]
    free = ~artifact_mask(truth, SFREQ, n_times, TRANSIENT_KINDS, ARTIFACT_MARGIN_S)
    free &= ~edge_mask(n_times, SFREQ, band["filter_length"], ARTIFACT_MARGIN_S)
    assert free.mean() > 0.15
    correlations = [np.corrcoef(b[free], a[free])[0, 1] for b, a in zip(before, after)]
    assert min(correlations) >= 0.99
    assert changed[free].mean() < 0.02


def test_asr_shrinks_blinks_emg_and_pops(simulated_asr):
    truth, names, before, after, _, _, _ = simulated_asr
    n_times = before.shape[1]
    frontal = [names.index("Fp1"), names.index("Fp2")]
    blinks = [_rms_ratio(before, after, frontal, inside) for _, inside in _stretches(truth, "blink", n_times)]
    assert len(blinks) >= 2 and max(blinks) < 0.7
    pops = [_rms_ratio(before, after, [names.index(ch) for ch in artifact["channels"]], inside)
            for artifact, inside in _stretches(truth, "pop", n_times)]
    assert pops and max(pops) <= 1.0 and np.median(pops) < 0.8
    emg = [_rms_ratio(before, after, [names.index(ch) for ch in artifact["channels"]], inside)
           for artifact, inside in _stretches(truth, "emg", n_times)]
    # reconstruction from the other channels may leave a burst's channels as they were (or a little stronger)
    assert emg and np.median(emg) < 1.0 and min(emg) < 0.8


def test_asr_share_changed_is_where_the_artifacts_are(simulated_asr):
    truth, _, before, after, changed, band, facts = simulated_asr
    n_times = before.shape[1]
    near = artifact_mask(truth, SFREQ, n_times, TRANSIENT_KINDS, ARTIFACT_MARGIN_S)
    near |= edge_mask(n_times, SFREQ, band["filter_length"], ARTIFACT_MARGIN_S)
    assert facts["share_changed"] == pytest.approx(changed.mean())
    assert 0.05 < facts["share_changed"] <= near.mean()
    assert changed[near].sum() >= 0.95 * changed.sum()
    assert 0.0 < facts["variance_removed"] < 1.0 and facts["line_freq_hz"] == 50.0
