"""A simulated condition: its robot log on disk, its events, policies and the closed-loop hook."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from pipeline.control.policy import (APPROACH_BOUNDS, AWAY_BOUNDS, DampingSetting, FixedPolicy, OpenLoopPolicy,
                                     Policy, TrialObservation)
from pipeline.io.robot import read_robot_log, write_robot_log
from pipeline.markers import CONFLICT_LEVELS, SIGMA_ROLES, TRIAL_END, TRIAL_START
from pipeline.simulate.operator import OperatorTraits
from pipeline.simulate.condition import simulate_condition


def _open_loop(seed: int, duration_s: float, t0: float = 0.0):
    rng = np.random.default_rng(seed)
    traits = OperatorTraits.draw(rng)
    return simulate_condition(OpenLoopPolicy(np.random.default_rng(seed + 1)), traits, duration_s=duration_s,
                              rng=rng, t0=t0, metadata={"participant": "01", "condition": "openloop", "seed": seed})


@pytest.fixture(scope="module")
def fifteen_minutes(tmp_path_factory):
    result = _open_loop(7, 900.0, t0=12.5)
    path = tmp_path_factory.mktemp("robot") / "sub-01_task-singularity_acq-openloop_robot.mcap"
    write_robot_log(path, result.log)
    return result, path


@pytest.mark.slow
def test_fifteen_minute_condition_writes_a_125_hz_log_with_ordered_markers(fifteen_minutes):
    result, path = fifteen_minutes
    log = read_robot_log(path)
    t = log.state["t"].to_numpy()
    rate = (len(t) - 1) / (t[-1] - t[0])
    assert rate == pytest.approx(125.0, rel=1e-3)
    assert np.diff(t).min() == pytest.approx(1 / 125, rel=1e-3) and np.diff(t).max() == pytest.approx(1 / 125, rel=1e-3)
    assert t[0] == pytest.approx(12.5) and 880 < t[-1] - t[0] <= 900
    markers = log.markers
    assert np.all(np.diff(markers["t"].to_numpy()) >= 0)
    assert markers["t"].min() >= t[0] and markers["t"].max() <= t[-1]
    assert set(markers["label"]) == {TRIAL_START, TRIAL_END, *SIGMA_ROLES}
    n_trials = len(result.trials)
    assert 90 <= n_trials <= 115
    assert (markers["label"] == TRIAL_START).sum() == n_trials == (markers["label"] == TRIAL_END).sum()
    pd.testing.assert_frame_equal(log.state, result.log.state, check_exact=True)
    assert log.metadata["condition"] == "openloop" and log.rl_trials.empty
    # Every threshold marker is an event, with its trial's conflict level.
    thresholds = markers[markers["label"].isin(SIGMA_ROLES)].reset_index(drop=True)
    np.testing.assert_array_equal(thresholds["t"], result.events["t"])
    np.testing.assert_array_equal(thresholds["label"], result.events["label"])
    per_trial = result.trials.set_index("trial")["conflict"]
    assert (result.events["conflict"].to_numpy() == per_trial.loc[result.events["trial"]].to_numpy()).all()
    assert set(result.events["conflict"]) <= set(CONFLICT_LEVELS)
    # The open loop stays within the study's bounds.
    for column, bounds in (("sigma_0", APPROACH_BOUNDS), ("sigma_1", APPROACH_BOUNDS),
                           ("away_sigma_0", AWAY_BOUNDS), ("away_sigma_1", AWAY_BOUNDS)):
        assert result.trials[column].between(*bounds).all()
    assert (result.trials["sigma_0"] < result.trials["sigma_1"]).all()


def test_same_seed_gives_byte_identical_logs(tmp_path):
    paths = []
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        path = tmp_path / f"{name}.mcap"
        write_robot_log(path, _open_loop(seed, 40.0).log)
        paths.append(path)
    assert paths[0].read_bytes() == paths[1].read_bytes()
    assert paths[0].read_bytes() != paths[2].read_bytes()


class _RecordingPolicy:
    """Alternates two σ̄1 and records what it is told, as an agent would."""

    def __init__(self):
        self.observations, self.rewards = [], []

    def select(self, observation: TrialObservation) -> DampingSetting:
        self.observations.append(observation)
        return DampingSetting(0.25, (0.36, 0.44)[observation.trial % 2], 0.25, 0.45)

    def update(self, outcome, reward):
        self.rewards.append(reward)
        return {"actor_loss": -reward / 100, "critic_loss": reward ** 2}


def test_closed_loop_hook_turns_each_trial_into_a_reward():
    policy = _RecordingPolicy()
    assert isinstance(policy, Policy)
    rng = np.random.default_rng(0)
    r_cnn = {"none": 100.0, "slow": 50.0, "sudden": -100.0}
    outcomes = []

    def hook(outcome):
        outcomes.append(outcome)
        return {"reward": r_cnn[outcome.conflict] - outcome.peak_force, "r_cnn": r_cnn[outcome.conflict],
                "r_prime": -outcome.peak_force}

    result = simulate_condition(policy, OperatorTraits.draw(rng), n_trials=4, rng=rng, trial_hook=hook)
    rl = result.log.rl_trials
    assert list(rl["trial"]) == [0, 1, 2, 3]
    np.testing.assert_allclose(rl["reward"], policy.rewards)
    np.testing.assert_allclose(rl["action"], [0.36, 0.44, 0.36, 0.44])
    np.testing.assert_allclose(rl["actor_loss"], -np.array(policy.rewards) / 100)
    assert list(rl["conflict_class"]) == [CONFLICT_LEVELS.index(o.conflict) for o in outcomes]
    # The state an action was chosen from is the previous trial's outcome.
    np.testing.assert_allclose(rl[["state_1", "state_2", "state_3", "state_4"]].to_numpy()[1:],
                               [o.observation.as_array() for o in outcomes[:-1]])
    assert policy.observations[0].previous is None and policy.observations[1].previous.approach_sigma_1 == 0.36
    assert np.all(np.diff(rl["t"]) > 0)
    assert result.trials["reward"].notna().all() and "critic_loss" in result.trials


def test_open_loop_policy_draws_within_the_study_bounds():
    policy = OpenLoopPolicy(np.random.default_rng(0))
    observation = TrialObservation(trial=0, position=1.0, velocity=0.0, force=0.0, sigma=0.9)
    settings = [policy.select(observation) for _ in range(500)]
    s0 = np.array([s.approach_sigma_0 for s in settings])
    s1 = np.array([s.approach_sigma_1 for s in settings])
    assert s0.min() >= 0.35 and s1.max() <= 0.45 and np.all(s1 - s0 >= policy.min_width)
    assert s1.mean() - s0.mean() == pytest.approx(0.1 / 3, abs=0.01)  # mean gap of two uniform draws
    away = np.array([[s.away_sigma_0, s.away_sigma_1] for s in settings])
    assert away.min() >= 0.25 and away.max() <= 0.45
    assert policy.update(None, None) == {}


def test_condition_length_is_given_exactly_once():
    policy = FixedPolicy(DampingSetting(0.3, 0.4, 0.25, 0.45))
    traits = OperatorTraits(0.42, 300.0, 0.01)
    with pytest.raises(ValueError, match="exactly one"):
        simulate_condition(policy, traits, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="exactly one"):
        simulate_condition(policy, traits, n_trials=2, duration_s=10.0, rng=np.random.default_rng(0))


def test_events_carry_the_prediction_error_after_each_marker():
    rng = np.random.default_rng(5)
    result = simulate_condition(FixedPolicy(DampingSetting(0.35, 0.37, 0.25, 0.45)), OperatorTraits.draw(rng),
                                n_trials=2, rng=rng)
    events = result.events
    assert list(events.columns) == ["t", "label", "trial", "conflict", "prediction_error"]
    assert list(events["label"][:4]) == list(SIGMA_ROLES)
    signals = result.signals
    for _, event in events.iterrows():
        window = signals[(signals["t"] >= event["t"] - 1e-9) & (signals["t"] < event["t"] + 0.4 - 1e-9)]
        assert event["prediction_error"] == pytest.approx(window["prediction_error"].max())
