"""The study's σ-threshold markers, and how its thresholds are read.

The study sent markers "for σ_i < σ_q, σ_i < (σ1−σ0)/2, σ_i < (σ1−σ0)/4 and
σ_i < (σ1−σ0)/8". Read literally the last three can never fire: with σ̄0 and σ̄1
in [0.25, 0.45], (σ̄1 − σ̄0)/2 ≤ 0.1 lies below σ̄0, and the damping law keeps σ
above σ̄0 while approaching. They are read here as fractions of the damping
band measured from its floor, and σ_q as the band's top, where damping begins::

    sigma_q       = σ̄1
    sigma_half    = σ̄0 + (σ̄1 − σ̄0) / 2
    sigma_quarter = σ̄0 + (σ̄1 − σ̄0) / 4
    sigma_eighth  = σ̄0 + (σ̄1 − σ̄0) / 8

so the four markers follow the arm deeper into the damping, as the study's
sequence suggests. A marker is sent at the first sample of a trial at which σ
has fallen below its level while approaching (the approaching pair of the
trial sets the levels); each level fires at most once per trial.
"""

from __future__ import annotations

import numpy as np

from pipeline.markers import SIGMA_ROLES

THRESHOLD_FRACTIONS = (1.0, 0.5, 0.25, 0.125)
"""Position of each level in the band [σ̄0, σ̄1], as a fraction of its width above σ̄0."""


def threshold_levels(sigma_0: float, sigma_1: float) -> dict[str, float]:
    """The σ level of each threshold marker for the approaching pair (σ̄0, σ̄1)."""
    return {label: sigma_0 + fraction * (sigma_1 - sigma_0)
            for label, fraction in zip(SIGMA_ROLES, THRESHOLD_FRACTIONS)}


def threshold_crossings(sigma: np.ndarray, approaching: np.ndarray, sigma_0: float,
                        sigma_1: float) -> list[tuple[int, str]]:
    """Samples at which σ first falls below each threshold while approaching.

    Parameters
    ----------
    sigma : ndarray, shape (n,)
        σ over one trial.
    approaching : ndarray of bool, shape (n,)
        Whether the motion from each sample to the next approached the singularity.
    sigma_0, sigma_1 : float
        The trial's approaching pair.

    Returns
    -------
    crossings : list of (index, label)
        In time order (levels crossed at the same sample in the order of
        :data:`~pipeline.markers.SIGMA_ROLES`).
    """
    sigma = np.asarray(sigma, dtype=float)
    approaching = np.asarray(approaching, dtype=bool)
    crossings = []
    for order, (label, level) in enumerate(threshold_levels(sigma_0, sigma_1).items()):
        below = sigma < level
        entered = below[1:] & ~below[:-1] & approaching[:-1]  # the step into the sample approached
        hits = np.flatnonzero(entered) + 1
        if len(hits):
            crossings.append((int(hits[0]), order, label))
    return [(index, label) for index, _, label in sorted(crossings)]
