"""ADJUST: each feature, the EM threshold and each label rule on constructed inputs with known answers."""

from __future__ import annotations

import mne
import numpy as np
import pytest

from pipeline.channels import CH_NAMES_32, MONTAGE_NAME
from pipeline.parameters import ADJUSTParams
from pipeline.preprocess import adjust as A

PARAMS = ADJUSTParams()


def positions_from_polar(theta_deg, radius) -> np.ndarray:
    """Unit-sphere head positions with the given EEGLAB polar coordinates."""
    theta, elevation = np.radians(theta_deg), np.radians((0.5 - np.asarray(radius)) * 180)
    return np.column_stack([np.cos(elevation) * np.sin(theta), np.cos(elevation) * np.cos(theta), np.sin(elevation)])


def test_polar_coordinates_of_landmarks():
    pos = np.array([[0, 1, 0], [1, 0, 0], [-1, 0, 0], [0, 0, 1], [0, -1, 0]], dtype=float) * 0.09
    theta, radius = A.polar_coordinates(pos)
    np.testing.assert_allclose(theta, [0, 90, -90, 0, 180], atol=1e-12)
    np.testing.assert_allclose(radius, [0.5, 0.5, 0.5, 0.0, 0.5], atol=1e-12)


def test_scalp_zones_of_the_32_channel_cap():
    montage = mne.channels.make_standard_montage(MONTAGE_NAME)
    pos = montage.get_positions()["ch_pos"]
    info = mne.create_info(list(CH_NAMES_32), 250.0, "eeg")
    info.set_montage(montage)
    xyz = np.array([ch["loc"][:3] for ch in info["chs"]])
    zones = A.scalp_zones(*A.polar_coordinates(xyz))
    names = np.array(CH_NAMES_32)
    assert {"Fp1", "Fp2", "F7", "F8"} <= set(names[zones["F"]])
    assert {"O1", "O2", "Oz"} <= set(names[zones["P"]])
    assert "F7" in names[zones["LE"]] and "F8" in names[zones["RE"]]
    assert not set(names[zones["LE"]]) & set(names[zones["RE"]])
    assert len(pos) > 32


def square_wave(n: int, amplitude: float = 1.0) -> np.ndarray:
    return amplitude * np.where(np.arange(n) % 2 == 0, 1.0, -1.0)


def test_temporal_kurtosis_of_square_wave_and_spike():
    epochs = np.stack([np.stack([square_wave(100)] * 3)])  # 1 component, 3 epochs
    np.testing.assert_allclose(A.temporal_kurtosis(epochs), [-2.0])
    spike = np.zeros(100)
    spike[10] = 1.0
    # one spike in n samples: m4/σ⁴ = (n - 3 + 3/n) / (1 - 1/n) ... exact value from its moments
    centred = spike - spike.mean()
    expected = np.mean(centred**4) / np.mean(centred**2) ** 2 - 3
    np.testing.assert_allclose(A.temporal_kurtosis(spike[None, None, :]), [expected])
    assert expected > 90


def test_maximum_epoch_variance_and_its_trimming():
    epochs = np.stack([square_wave(50, a) for a in (1, 1, 1, 3)])[None]
    np.testing.assert_allclose(A.maximum_epoch_variance(epochs, PARAMS), [3.0])  # 9 / mean(1, 1, 1, 9)
    amplitudes = np.ones(200)
    amplitudes[:2] = (10.0, 7.0)  # variances 100 and 49: the top 1 % (2 epochs) is dropped
    many = np.stack([square_wave(50, a) for a in amplitudes])[None]
    np.testing.assert_allclose(A.maximum_epoch_variance(many, PARAMS), [1.0])
    amplitudes = np.ones(101)
    amplitudes[:2] = (10.0, 7.0)  # round(1.01) = 1 epoch dropped: 49 over the mean of the rest
    some = np.stack([square_wave(50, a) for a in amplitudes])[None]
    np.testing.assert_allclose(A.maximum_epoch_variance(some, PARAMS), [49 / ((49 + 99) / 100)])


# frontal pair, eye zones (also frontal), posterior pair, a central channel
ZONE_THETA = [-20, 20, -45, 45, -150, 150, 0]
ZONE_RADIUS = [0.45, 0.45, 0.45, 0.45, 0.45, 0.45, 0.1]


def test_spatial_features_known_answers():
    pos = positions_from_polar(ZONE_THETA, ZONE_RADIUS)
    zones = A.scalp_zones(*A.polar_coordinates(pos))
    np.testing.assert_array_equal(np.flatnonzero(zones["F"]), [0, 1, 2, 3])
    np.testing.assert_array_equal(np.flatnonzero(zones["P"]), [4, 5])
    np.testing.assert_array_equal(np.flatnonzero(zones["LE"]), [2])
    np.testing.assert_array_equal(np.flatnonzero(zones["RE"]), [3])
    a = np.array([0.5, 0.3, 0.6, -0.2, 0.1, -0.3, 0.0])
    features, eyes = A.spatial_features(a[:, None], pos, PARAMS)
    np.testing.assert_allclose(features["SAD"], [abs(np.mean(a[:4])) - abs(np.mean(a[4:6]))])
    np.testing.assert_allclose(features["SVD"], [np.var(a[:4], ddof=1) - np.var(a[4:6], ddof=1)])
    np.testing.assert_allclose(features["SED"], [abs(0.6 - -0.2)])
    np.testing.assert_allclose(eyes, [[0.6, -0.2]])


def test_gdsf_of_a_single_electrode_map_and_a_flat_map():
    pos = positions_from_polar(np.linspace(-170, 170, 12), np.tile([0.2, 0.45], 6))
    single = np.zeros(12)
    single[4] = 1.0
    uniform = np.full(12, 1 / np.sqrt(12))
    features, _ = A.spatial_features(np.column_stack([single, uniform]), pos, PARAMS)
    np.testing.assert_allclose(features["GDSF"], [1.0, 0.0], atol=1e-12)
    weights = A.neighbour_weights(pos, PARAMS)
    np.testing.assert_allclose(weights.sum(axis=1), 1.0)
    assert np.all(np.count_nonzero(weights, axis=1) == 10) and np.all(np.diag(weights) == 0)


def test_em_threshold_two_clusters_known_crossing():
    low = np.repeat([-1.0, 0.0, 1.0], 2)  # 6 values, mean 0, variance 2/3
    high = np.array([9.0, 10.0, 11.0])  # 3 values, mean 10, variance 2/3
    t = A.em_threshold(np.concatenate([low, high]), PARAMS)
    # equal variances: t = (μ1 + μ2)/2 + σ² ln(P1/P2)/(μ2 − μ1)
    np.testing.assert_allclose(t, 5 + (2 / 3) * np.log(2) / 10, rtol=1e-6)
    symmetric = A.em_threshold(np.concatenate([low[::2], high]), PARAMS)
    np.testing.assert_allclose(symmetric, 5.0, rtol=1e-6)


def test_em_threshold_degenerate_cases():
    assert np.isnan(A.em_threshold(np.ones(5), PARAMS))
    assert np.isnan(A.em_threshold(np.array([np.nan, 1.0]), PARAMS))
    # one Gaussian dominating everywhere: no crossing between the means, the fallback is used
    assert A.gaussian_crossing(np.array([0.99, 0.01]), np.array([0.0, 1.0]), np.array([1.0, 1.0]), 0.5) == 0.5
    root = A.gaussian_crossing(np.array([0.5, 0.5]), np.array([0.0, 4.0]), np.array([1.0, 1.0]), -1.0)
    assert root == pytest.approx(2.0)


T = {"TK": 1.0, "MEV": 1.0, "SAD": 1.0, "SED": 1.0, "GDSF": 1.0}


def rule_case(**values) -> tuple[dict, np.ndarray]:
    base = {"TK": 0.0, "MEV": 0.0, "SAD": 0.0, "SVD": -1.0, "SED": 0.0, "GDSF": 0.0}
    base.update({k: v for k, v in values.items() if k in base})
    return base, np.array(values.get("eyes", (1.0, 1.0)))


@pytest.mark.parametrize(("values", "expected"), [
    (dict(SED=2, MEV=2, eyes=(1.0, -1.0)), [A.HORIZONTAL_EYE]),
    (dict(SED=2, MEV=2, eyes=(1.0, 1.0)), []),  # same sign: not horizontal
    (dict(SAD=2, SVD=0.1, MEV=2), [A.VERTICAL_EYE]),
    (dict(SAD=2, SVD=0.1, TK=2), [A.BLINK]),
    (dict(SAD=2, SVD=0.1, TK=2, MEV=2), [A.VERTICAL_EYE, A.BLINK]),
    (dict(SAD=2, SVD=-0.1, TK=2, MEV=2), []),  # SVD gate
    (dict(SAD=2, SVD=0.1, TK=2, eyes=(1.0, -1.0)), []),  # eye zones of opposite sign
    (dict(GDSF=2, MEV=2), [A.DISCONTINUITY]),
    (dict(GDSF=2, MEV=0.5), []),
    (dict(TK=1.0, MEV=1.0, GDSF=1.0), [A.DISCONTINUITY]),  # "≥ T" includes equality
])
def test_label_rules(values, expected):
    features, eyes = rule_case(**values)
    arrays = {k: np.array([v]) for k, v in features.items()}
    assert A.label_components(arrays, T, eyes[None]) == [expected]


def test_nan_threshold_labels_nothing():
    features, eyes = rule_case(SAD=2, SVD=0.1, TK=2, MEV=2, GDSF=2)
    arrays = {k: np.array([v]) for k, v in features.items()}
    assert A.label_components(arrays, dict.fromkeys(T, np.nan), eyes[None]) == [[]]


def test_constructed_mixture_finds_blink_and_pop():
    """A blink-like and an electrode-pop-like source among smooth brain-like maps and Gaussian activity."""
    rng = np.random.default_rng(7)
    info = mne.create_info(list(CH_NAMES_32), 250.0, "eeg")
    info.set_montage(MONTAGE_NAME)
    pos = np.array([ch["loc"][:3] for ch in info["chs"]])
    unit = A.unit_sphere_positions(pos)
    theta, radius = A.polar_coordinates(pos)
    n_times, sfreq = 250 * 120, 250.0
    maps, sources = [], []
    frontal = np.exp(-((np.abs(theta) / 40) ** 2)) * np.clip(radius - 0.2, 0, None) * (np.abs(theta) < 90)
    blink_course = np.zeros(n_times)
    for onset in rng.choice(n_times - 100, 25, replace=False):
        blink_course[onset:onset + 75] += np.hanning(75) * 20
    maps.append(frontal)
    sources.append(blink_course + 0.1 * rng.standard_normal(n_times))
    pop_map = np.zeros(32)
    pop_map[CH_NAMES_32.index("C4")] = 1.0
    pop_course = 0.1 * rng.standard_normal(n_times)
    pop_course[20000:20000 + 500] += 30 * np.exp(-np.arange(500) / 100)
    maps.append(pop_map)
    sources.append(pop_course)
    for _ in range(10):  # smooth dipolar-like maps with Gaussian activity
        maps.append(unit @ rng.standard_normal(3) + 0.3 * rng.standard_normal())
        sources.append(rng.standard_normal(n_times))
    mixing = np.column_stack(maps)
    features, eyes = A.adjust_features(mixing, np.array(sources), sfreq, pos, PARAMS)
    thresholds = {name: A.em_threshold(features[name], PARAMS) for name in A.THRESHOLDED}
    labels = A.label_components(features, thresholds, eyes)
    assert A.BLINK in labels[0]
    assert A.DISCONTINUITY in labels[1]
    assert all(not lab for lab in labels[2:]), labels
