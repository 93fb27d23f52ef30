"""ADJUST (Mognon, Jovicich, Bruzzone & Buiatti 2011): artifact components from spatial and temporal features.

Our own implementation of the published method (the plugin is GPL; see the
project's cleaning notes for the definitions followed here). For each
component, its scalp map ``a`` (a column of the mixing matrix) is scaled to
unit norm and its activation by the same factor; the activation is cut into
``epoch_s`` epochs.

Features: TK (mean temporal kurtosis over epochs), MEV (maximum epoch
variance over the mean), SAD (spatial average difference, frontal vs
posterior), SVD (spatial variance difference, a gate), SED (spatial eye
difference, left vs right eye zone) and GDSF (generic discontinuity: the
largest difference between a channel's map value and the weighted mean of its
``gdsf_neighbours`` nearest channels). GDSF distances are in head radii, on
the unit sphere fitted to the electrodes, with weights exp(−d/scale)
normalised to sum to one (``ADJUSTParams.gdsf_length_scale``).

Each feature's threshold comes from an EM fit of two Gaussians to its values
over the components (Bruzzone & Prieto 2000). Labels: horizontal eye movement,
vertical eye movement, blink, generic discontinuity; a component with any
label is an artifact. A zone with no electrodes gives NaN features that meet
no threshold; without electrode positions only TK and MEV exist, and no
component is labelled.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import mne
import numpy as np
from scipy.stats import kurtosis, norm

from pipeline.parameters import ADJUSTParams
from pipeline.preprocess.recording import channel_positions, unit_sphere_positions

logger = logging.getLogger(__name__)

FEATURES = ("TK", "MEV", "SAD", "SVD", "SED", "GDSF")
#: Features whose EM threshold enters a label rule (SVD is only a sign gate).
THRESHOLDED = ("TK", "MEV", "SAD", "SED", "GDSF")
#: Floor of each Gaussian's variance in the EM fit, as a share of the values' range (squared), so that a
#: class holding one value does not collapse to zero width.
EM_VARIANCE_FLOOR = 1e-6
HORIZONTAL_EYE = "horizontal eye movement"
VERTICAL_EYE = "vertical eye movement"
BLINK = "blink"
DISCONTINUITY = "generic discontinuity"


@dataclass
class AdjustResult:
    """ADJUST's verdict on every component.

    Attributes
    ----------
    features : dict
        Feature name → array over components (NaN where undefined).
    thresholds : dict
        Thresholded feature → EM threshold (NaN when it cannot be fitted).
    labels : list of list of str
        Labels of each component (empty for a kept component).
    eye_means : array, shape (n_components, 2)
        Mean map value over the left and right eye zones.
    """

    features: dict[str, np.ndarray]
    thresholds: dict[str, float]
    labels: list[list[str]]
    eye_means: np.ndarray

    @property
    def artifacts(self) -> list[int]:
        """Indices of the components with at least one label."""
        return [i for i, labels in enumerate(self.labels) if labels]


def polar_coordinates(pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """EEGLAB polar coordinates of head-frame positions.

    Parameters
    ----------
    pos : array, shape (n_channels, 3)
        MNE head coordinates (x right, y nose, z up).

    Returns
    -------
    theta : array
        Degrees, 0 at the nose, +90 at the right ear.
    radius : array
        0 at the vertex, 0.5 at the head's equator.
    """
    theta = np.degrees(np.arctan2(pos[:, 0], pos[:, 1]))
    elevation = np.degrees(np.arcsin(np.clip(pos[:, 2] / np.linalg.norm(pos, axis=1), -1, 1)))
    return theta, 0.5 - elevation / 180.0


def scalp_zones(theta: np.ndarray, radius: np.ndarray) -> dict[str, np.ndarray]:
    """ADJUST's frontal (F), posterior (P), left-eye (LE) and right-eye (RE) zones as channel masks."""
    return {"F": (np.abs(theta) < 60) & (radius > 0.4),
            "P": np.abs(theta) > 110,
            "LE": (theta > -61) & (theta < -35) & (radius > 0.3),
            "RE": (theta > 34) & (theta < 61) & (radius > 0.3)}


def _zone_mean(maps: np.ndarray, mask: np.ndarray) -> np.ndarray:
    return maps[mask].mean(axis=0) if mask.any() else np.full(maps.shape[1], np.nan)


def _zone_var(maps: np.ndarray, mask: np.ndarray) -> np.ndarray:
    return maps[mask].var(axis=0, ddof=1) if mask.sum() > 1 else np.full(maps.shape[1], np.nan)


def epoch_activations(activations: np.ndarray, epoch_samples: int) -> np.ndarray:
    """Cut activations (n_components, n_samples) into (n_components, n_epochs, epoch_samples); the rest is dropped."""
    n_epochs = activations.shape[1] // epoch_samples
    return activations[:, :n_epochs * epoch_samples].reshape(activations.shape[0], n_epochs, epoch_samples)


def temporal_kurtosis(epochs: np.ndarray) -> np.ndarray:
    """TK: mean over epochs of the excess kurtosis m4/σ⁴ − 3 of each component's epoch."""
    return kurtosis(epochs, axis=2, fisher=True, bias=True).mean(axis=1)


def maximum_epoch_variance(epochs: np.ndarray, params: ADJUSTParams) -> np.ndarray:
    """MEV: largest epoch variance over the mean epoch variance (top share dropped with many epochs)."""
    variances = np.sort(epochs.var(axis=2, ddof=1), axis=1)
    n_epochs = variances.shape[1]
    if n_epochs > params.mev_trim_min_epochs:
        variances = variances[:, :n_epochs - int(round(params.mev_trim_fraction * n_epochs))]
    return variances[:, -1] / variances.mean(axis=1)


def neighbour_weights(pos: np.ndarray, params: ADJUSTParams) -> np.ndarray:
    """GDSF weights (n_channels, n_channels): exp(−d/scale) over each channel's nearest neighbours, rows summing to one.

    ``d`` is measured between positions projected on the unit sphere fitted to
    the electrodes (head radii).
    """
    unit = unit_sphere_positions(pos)
    distances = np.linalg.norm(unit[:, None] - unit[None], axis=2)
    n_neighbours = min(params.gdsf_neighbours, len(pos) - 1)
    weights = np.zeros_like(distances)
    for i, row in enumerate(distances):
        nearest = np.argsort(row)[1:n_neighbours + 1]
        weights[i, nearest] = np.exp(-row[nearest] / params.gdsf_length_scale)
    return weights / weights.sum(axis=1, keepdims=True)


def spatial_features(maps: np.ndarray, pos: np.ndarray, params: ADJUSTParams) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """SAD, SVD, SED and GDSF of unit-norm scalp maps.

    Parameters
    ----------
    maps : array, shape (n_channels, n_components)
        Unit-norm maps.
    pos : array, shape (n_channels, 3)
        Head-frame positions.

    Returns
    -------
    features : dict
    eye_means : array, shape (n_components, 2)
        Mean over the left and right eye zones.
    """
    zones = scalp_zones(*polar_coordinates(pos))
    frontal, posterior = _zone_mean(maps, zones["F"]), _zone_mean(maps, zones["P"])
    left, right = _zone_mean(maps, zones["LE"]), _zone_mean(maps, zones["RE"])
    features = {"SAD": np.abs(frontal) - np.abs(posterior),
                "SVD": _zone_var(maps, zones["F"]) - _zone_var(maps, zones["P"]),
                "SED": np.abs(left - right),
                "GDSF": np.max(np.abs(maps - neighbour_weights(pos, params) @ maps), axis=0)}
    return features, np.column_stack([left, right])


def em_threshold(values: np.ndarray, params: ADJUSTParams) -> float:
    """Threshold between two Gaussians fitted by EM (Bruzzone & Prieto 2000).

    EM starts from the split at the mid-range; the threshold is the root of
    P1·N(t; μ1, σ1²) = P2·N(t; μ2, σ2²) between the two means, or the
    mid-range when there is no such real root. NaN values are ignored; NaN is
    returned with fewer than two distinct values.
    """
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    if x.size < 2 or np.ptp(x) == 0:
        return float("nan")
    mid = (x.min() + x.max()) / 2
    floor = (EM_VARIANCE_FLOOR * np.ptp(x)) ** 2
    upper = x >= mid
    resp = np.column_stack([~upper, upper]).astype(float)
    previous = -np.inf
    for _ in range(params.em_max_iter):
        weight = resp.sum(axis=0)
        prior = weight / x.size
        mean = resp.T @ x / weight
        var = np.maximum((resp * (x[:, None] - mean) ** 2).sum(axis=0) / weight, floor)
        density = prior * norm.pdf(x[:, None], mean, np.sqrt(var))
        total = np.maximum(density.sum(axis=1, keepdims=True), np.finfo(float).tiny)
        resp = density / total
        loglik = float(np.log(total).sum())
        if loglik - previous < params.em_tol * x.size:
            break
        previous = loglik
    return gaussian_crossing(prior, mean, var, mid)


def gaussian_crossing(prior: np.ndarray, mean: np.ndarray, var: np.ndarray, fallback: float) -> float:
    """Root of P1·N(t; μ1, σ1²) = P2·N(t; μ2, σ2²) between μ1 and μ2, else ``fallback``."""
    (p1, p2), (m1, m2), (v1, v2) = prior, mean, var
    a = 1 / (2 * v2) - 1 / (2 * v1)
    b = m1 / v1 - m2 / v2
    c = m2**2 / (2 * v2) - m1**2 / (2 * v1) + np.log((p1 * np.sqrt(v2)) / (p2 * np.sqrt(v1)))
    if abs(a) < 1e-12 * max(abs(b), 1e-300):
        roots = np.array([-c / b]) if b != 0 else np.array([])
    else:
        roots = np.roots([a, b, c])
        roots = roots[np.abs(roots.imag) < 1e-12 * np.maximum(1, np.abs(roots.real))].real
    low, high = min(m1, m2), max(m1, m2)
    between = roots[(roots >= low) & (roots <= high)]
    return float(between[0]) if between.size else float(fallback)


def label_components(features: dict[str, np.ndarray], thresholds: dict[str, float],
                     eye_means: np.ndarray) -> list[list[str]]:
    """ADJUST's four label rules.

    - horizontal eye movement: SED ≥ T, eye-zone means of opposite sign, MEV ≥ T;
    - vertical eye movement: SAD ≥ T, eye-zone means of the same sign, SVD > 0, MEV ≥ T;
    - blink: SAD ≥ T, same sign, SVD > 0, TK ≥ T;
    - generic discontinuity: GDSF ≥ T and MEV ≥ T.

    A comparison with NaN is false.
    """
    def above(name: str) -> np.ndarray:
        return np.asarray(features[name]) >= thresholds[name]

    product = eye_means[:, 0] * eye_means[:, 1]
    same, opposite = product > 0, product < 0
    frontal = above("SAD") & same & (np.asarray(features["SVD"]) > 0)
    rules = {HORIZONTAL_EYE: above("SED") & opposite & above("MEV"),
             VERTICAL_EYE: frontal & above("MEV"),
             BLINK: frontal & above("TK"),
             DISCONTINUITY: above("GDSF") & above("MEV")}
    n_components = len(product)
    return [[label for label, hits in rules.items() if hits[i]] for i in range(n_components)]


def adjust_features(maps: np.ndarray, activations: np.ndarray, sfreq: float, pos: np.ndarray | None,
                    params: ADJUSTParams) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """All six features from a mixing matrix and the activations.

    Parameters
    ----------
    maps : array, shape (n_channels, n_components)
        Mixing matrix (scalp maps), any scale.
    activations : array, shape (n_components, n_samples)
    sfreq : float
    pos : array, shape (n_channels, 3) | None
        Head-frame positions; None gives NaN spatial features.
    params : ADJUSTParams

    Returns
    -------
    features : dict
    eye_means : array, shape (n_components, 2)
    """
    norms = np.linalg.norm(maps, axis=0)
    maps = maps / norms
    activations = activations * norms[:, None]
    epochs = epoch_activations(activations, int(round(params.epoch_s * sfreq)))
    features = {"TK": temporal_kurtosis(epochs), "MEV": maximum_epoch_variance(epochs, params)}
    if pos is None:
        features.update({name: np.full(maps.shape[1], np.nan) for name in ("SAD", "SVD", "SED", "GDSF")})
        eye_means = np.full((maps.shape[1], 2), np.nan)
    else:
        spatial, eye_means = spatial_features(maps, pos, params)
        features.update(spatial)
    return {name: features[name] for name in FEATURES}, eye_means


def run_adjust(ica: mne.preprocessing.ICA, raw: mne.io.BaseRaw, params: ADJUSTParams) -> AdjustResult:
    """ADJUST on a fitted ICA and the recording it was fitted on.

    Raises
    ------
    ValueError
        When the recording is shorter than two ADJUST epochs (the chain checks this first).
    """
    n_epochs = raw.n_times // int(round(params.epoch_s * raw.info["sfreq"]))
    if n_epochs < 2:
        raise ValueError(f"ADJUST needs at least two {params.epoch_s:g}-s epochs, got {n_epochs}")
    maps = ica.get_components()
    activations = ica.get_sources(raw).get_data()
    pos = channel_positions(raw.info, ica.ch_names)
    features, eye_means = adjust_features(maps, activations, raw.info["sfreq"], pos, params)
    thresholds = {name: em_threshold(features[name], params) for name in THRESHOLDED}
    labels = label_components(features, thresholds, eye_means)
    logger.info("ADJUST: artifacts %s", [i for i, lab in enumerate(labels) if lab])
    return AdjustResult(features=features, thresholds=thresholds, labels=labels, eye_means=eye_means)
