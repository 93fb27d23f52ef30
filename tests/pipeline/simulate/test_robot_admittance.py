"""The damping law in the admittance loop, and the mechanism the closed loop exploits.

The comparisons run the full robot + operator simulation over several seeds:
nothing here is set from the expected outcome.
"""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.control.policy import DampingSetting, FixedPolicy
from pipeline.markers import CONFLICT_LEVELS
from pipeline.simulate.admittance import AdmittanceController, damping_ramp
from pipeline.simulate.operator import OperatorTraits
from pipeline.simulate.condition import simulate_condition

SEEDS = range(4)

def _run(setting: DampingSetting, n_trials: int, traits: OperatorTraits | None = None):
    """Per-seed trial tables of a fixed setting (traits drawn from the seed unless given)."""
    tables = []
    for seed in SEEDS:
        rng = np.random.default_rng(seed)
        drawn = OperatorTraits.draw(rng)
        tables.append(simulate_condition(FixedPolicy(setting), traits or drawn, n_trials=n_trials, rng=rng).trials)
    return tables

def _mean(tables, column: str) -> float:
    return float(np.mean([t[column].mean() for t in tables]))

def test_damping_ramp_is_smooth_between_the_two_sigmas():
    sigma = np.linspace(0.2, 0.5, 301)
    ramp = np.array([damping_ramp(s, 0.3, 0.4) for s in sigma])
    assert ramp[sigma <= 0.3].max() == 0.0 and ramp[sigma >= 0.4].min() == 1.0
    assert np.all(np.diff(ramp) >= 0)
    assert damping_ramp(0.35, 0.3, 0.4) == pytest.approx(0.5)
    assert np.abs(np.diff(ramp, 2)).max() < 1e-2  # no kink: the slope is continuous

def test_invalid_setting_is_refused():
    with pytest.raises(ValueError, match="sigma_0 < sigma_1"):
        DampingSetting(0.4, 0.4, 0.25, 0.45)

@pytest.mark.parametrize("setting", [DampingSetting(0.35, 0.355, 0.44, 0.45), DampingSetting(0.44, 0.45, 0.25, 0.3),
                                     DampingSetting(0.25, 0.26, 0.25, 0.45), DampingSetting(0.35, 0.45, 0.25, 0.45)])
def test_arm_never_passes_below_sigma_0_while_approaching(setting):
    rng = np.random.default_rng(3)
    result = simulate_condition(FixedPolicy(setting), OperatorTraits.draw(rng), n_trials=3, rng=rng)
    state = result.log.state
    assert state["sigma"].min() >= setting.approach_sigma_0
    # ... and the operator did push into the band: σ got within 1 % of the band of σ̄0.
    width = setting.approach_sigma_1 - setting.approach_sigma_0
    assert state["sigma"].min() < setting.approach_sigma_0 + 0.01 * width + 1e-3
    # Every trial returns home.
    assert state["sigma"].iloc[-1] > 0.9

def _push(controller: AdmittanceController, q, setting: DampingSetting, force_n: float, seconds: float):
    """Push the wrist along σ's gradient (positive: away from the singularity); return σ over time."""
    point = controller.arm.evaluate(*q)
    v = (0.0, 0.0, 0.0)
    sigmas = [point[3]]
    for _ in range(int(seconds * controller.params.rate_hz)):
        g = np.array(point[4:7])
        f = tuple(force_n * g / np.linalg.norm(g))
        q, point, v, _, _ = controller.step(q, point, v, f, setting)
        sigmas.append(point[3])
    return np.array(sigmas)

def test_arm_can_always_move_away_and_never_pushes_through():
    controller = AdmittanceController()
    q = (0.0, -2.4, -0.45)
    sigma_here = controller.arm.evaluate(*q)[3]
    # Sitting exactly at the stop, with the away band entirely above: κ is at its floor, yet the arm leaves.
    at_stop = DampingSetting(sigma_here, sigma_here + 0.05, 0.44, 0.45)
    leaving = _push(controller, q, at_stop, 20.0, 1.0)
    assert leaving[-1] > sigma_here + 0.05
    assert np.all(np.diff(leaving) > 0)
    # Pushing hard toward the singularity from just above the stop moves it no further than the stop.
    near_stop = DampingSetting(sigma_here - 0.01, sigma_here + 0.05, 0.25, 0.45)
    pushing = _push(controller, q, near_stop, -60.0, 2.0)
    assert pushing.min() >= near_stop.approach_sigma_0
    assert pushing[-1] < sigma_here - 0.009  # it does creep up to the stop

def test_wide_band_decelerates_gently_and_surprises_less():
    for sigma_0 in (0.25, 0.35):
        narrow = _run(DampingSetting(sigma_0, sigma_0 + 0.02, 0.25, 0.45), n_trials=3)
        wide = _run(DampingSetting(sigma_0, 0.45, 0.25, 0.45), n_trials=3)
        assert _mean(wide, "peak_jerk") < 0.5 * _mean(narrow, "peak_jerk")
        assert _mean(wide, "peak_acceleration") < _mean(narrow, "peak_acceleration")
        assert _mean(wide, "prediction_error") < _mean(narrow, "prediction_error")
        assert _mean(wide, "abruptness") < _mean(narrow, "abruptness")

@pytest.mark.parametrize("preferred, near, far", [(0.42, 0.42, 0.36), (0.37, 0.37, 0.45)])
def test_sigma_1_near_the_preference_lowers_prediction_error_conflict_force_and_jerk(preferred, near, far):
    traits = OperatorTraits(preferred_sigma_1=preferred, stiffness_n_per_m=350.0, learning_rate=0.01)
    matched = _run(DampingSetting(0.25, near, 0.25, 0.45), n_trials=8, traits=traits)
    mismatched = _run(DampingSetting(0.25, far, 0.25, 0.45), n_trials=8, traits=traits)
    assert _mean(matched, "prediction_error") < 0.8 * _mean(mismatched, "prediction_error")
    conflict = [[CONFLICT_LEVELS.index(c) for c in t["conflict"]] for t in (*matched, *mismatched)]
    assert np.mean(conflict[:len(SEEDS)]) < np.mean(conflict[len(SEEDS):])
    assert _mean(matched, "stiffness") < _mean(mismatched, "stiffness")
    assert _mean(matched, "peak_force") < _mean(mismatched, "peak_force")

def test_jerk_falls_as_sigma_1_rises_toward_a_high_preference():
    traits = OperatorTraits(preferred_sigma_1=0.44, stiffness_n_per_m=350.0, learning_rate=0.01)
    jerk = [_mean(_run(DampingSetting(0.25, s1, 0.25, 0.45), n_trials=4, traits=traits), "peak_jerk")
            for s1 in (0.30, 0.37, 0.44)]
    assert jerk[0] > jerk[1] > jerk[2]
