"""σ-threshold markers: levels and crossings."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.markers import SIGMA_ROLES
from pipeline.simulate.threshold_markers import threshold_crossings, threshold_levels


def test_levels_descend_from_sigma_1_into_the_band():
    levels = threshold_levels(0.3, 0.46)
    assert list(levels) == list(SIGMA_ROLES)
    assert list(levels.values()) == pytest.approx([0.46, 0.38, 0.34, 0.32])


def test_crossings_fire_once_each_while_approaching_only():
    down = np.linspace(0.6, 0.31, 60)
    up = np.linspace(0.31, 0.6, 60)
    sigma = np.concatenate([down, up, down])
    approaching = np.concatenate([np.ones(60, bool), np.zeros(60, bool), np.ones(60, bool)])
    crossings = threshold_crossings(sigma, approaching, 0.3, 0.46)
    assert [label for _, label in crossings] == list(SIGMA_ROLES)
    indices = [i for i, _ in crossings]
    assert indices == sorted(indices) and indices[-1] < 60
    for (i, label), level in zip(crossings, threshold_levels(0.3, 0.46).values()):
        assert sigma[i] < level <= sigma[i - 1]


def test_no_crossing_when_sigma_falls_while_moving_away_or_stays_above():
    sigma = np.linspace(0.6, 0.31, 60)
    assert threshold_crossings(sigma, np.zeros(60, bool), 0.3, 0.46) == []
    assert threshold_crossings(np.full(60, 0.5), np.ones(60, bool), 0.3, 0.46) == []
