"""CC-DDPG behind the robot simulator's Policy protocol, and the whole closed loop with the trained DeepConvNet.

The learning tests run the study's loop end to end: the robot simulator's
operator feels each trial's damping, the EEG generator turns that trial's
conflict into a 1.2-s epoch, the DeepConvNet trained on the simulated earlier
study classifies it, and CC-DDPG learns from r = r′ + r_CNN. Nothing in the
loop reads the true conflict level except the EEG generator.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import mannwhitneyu

from pipeline.control.agent import AgentParams, CCDDPGPolicy, trial_reward
from pipeline.control.closed_loop import make_closed_loop_hook
from pipeline.control.conflict_net import ConflictNetParams, load_conflict_net, train_conflict_net
from pipeline.control.policy import OpenLoopPolicy, Policy, TrialObservation
from pipeline.control.pretraining import PretrainingParams
from pipeline.markers import CONFLICT_LEVELS
from pipeline.simulate.classifier_eeg import simulate_earlier_study, trial_epochs
from pipeline.simulate.eeg import EEGTraits, conflict_epoch
from pipeline.simulate.operator import OperatorTraits
from pipeline.simulate.presets import conflict_net_path
from pipeline.simulate.condition import simulate_condition

N_TRIALS = 100
pytestmark = pytest.mark.slow  # 100-trial sessions with a learning agent


def true_conflict_hook(outcome):
    """r = r′ + r_CNN with a perfect classifier: the reward the agent would get if the EEG were read without error."""
    level = CONFLICT_LEVELS.index(outcome.conflict)
    reward, prime, cnn = trial_reward(level, outcome.peak_jerk)
    return {"reward": reward, "r_prime": prime, "r_cnn": cnn, "conflict_class": level}


PARTICIPANTS = ((1, 0.40), (2, 0.42), (3, 0.43), (4, 0.45))
"""(seed, preferred σ̄1) of the simulated participants: the population's 0.42 ± 0.02, up to its bound."""


def closed_loop(seed: int, preferred: float, hook=true_conflict_hook, n_trials: int = N_TRIALS):
    traits = OperatorTraits(preferred_sigma_1=preferred, stiffness_n_per_m=350.0, learning_rate=0.005)
    policy = CCDDPGPolicy(np.random.default_rng(seed))
    return simulate_condition(policy, traits, n_trials=n_trials, rng=np.random.default_rng(seed + 50), trial_hook=hook)


@pytest.fixture(scope="module")
def classifier(quick_run):
    """The DeepConvNet the README's run trained for the quick preset (the default earlier study, its seed),
    read from that run's files (training another of the same size would double the tests' longest setup):
    these tests wait for the quick run, and fail with it."""
    manifest = quick_run[3]
    return load_conflict_net(conflict_net_path(manifest.root, manifest.simulate.preset, manifest.simulate.seed))


@pytest.fixture(scope="module")
def runs(classifier):
    """Closed loops read by the trained classifier, each participant with their own EEG."""
    return {
        (seed, preferred): closed_loop(
            seed, preferred,
            hook=make_closed_loop_hook(classifier, trial_epochs(EEGTraits.draw(np.random.default_rng(seed + 100)),
                                                                np.random.default_rng(seed + 200))),
        )
        for seed, preferred in PARTICIPANTS
    }


def test_classifier_held_out_balanced_accuracy(classifier):
    report = classifier.report
    default = PretrainingParams()
    assert (report["pretraining"]["n_participants"], report["pretraining"]["n_per_class"]) == (
        default.n_participants, default.n_per_class)  # the default earlier study, not a reduced one
    assert set(report["test_participants"]).isdisjoint(report["train_participants"])
    # well above chance (1/3), near real single-trial decoding (≈ 0.7 for two classes: pipeline/simulate/eeg/conflict.py)
    assert report["test_balanced_accuracy"] >= 0.6, report["test_confusion"]


def test_policy_protocol():
    policy = CCDDPGPolicy(np.random.default_rng(0))
    assert isinstance(policy, Policy)
    setting = policy.select(TrialObservation(trial=0, position=1.0, velocity=0.0, force=0.0, sigma=0.9))
    assert setting.approach_sigma_0 == 0.25 and 0.35 <= setting.approach_sigma_1 <= 0.45
    assert (setting.away_sigma_0, setting.away_sigma_1) == AgentParams().away_setting
    with pytest.raises(ValueError, match="needs a reward"):
        policy.update(None, None)


def test_sigma_1_moves_toward_preference(runs):
    """σ̄1 moves from where the agent starts toward the participants' preferences, all above it.

    The agent starts near the study's standard σ̄1 of 0.35 and reaches the
    neighbourhood of the preferences within tens of trials, so the first ten
    trials, not the whole first third, are where it starts from. Each
    participant's σ̄1 in the last third is above the start; pooled over
    participants, the last third's distances to the preference are smaller
    (one-sided Mann–Whitney) and small on average. How close one participant
    ends is not asked: with a classifier right on 73–91 % of trials, the agent's
    path hangs on last bits (with torch's float32 arithmetic, before the agent's
    Numba kernels, the participant who prefers 0.40 ended 0.020 away with one BLAS
    thread but at the bound 0.45 with two threads and MKL's own kernels).
    """
    start = AgentParams().initial_sigma_1
    firsts, lasts = [], []
    for (_, preferred), result in runs.items():
        action = result.log.rl_trials["action"].to_numpy()
        assert action[-33:].mean() > start, preferred
        distance = np.abs(action - preferred)
        firsts.append(distance[:10])
        lasts.append(distance[-33:])
    first, last = np.concatenate(firsts), np.concatenate(lasts)
    assert last.mean() < 0.03 < first.mean()
    assert mannwhitneyu(last, first, alternative="less").pvalue < 0.01


def sudden_thirds(result):
    sudden = result.trials["conflict"].to_numpy() == "sudden"
    return sudden[:33].mean(), sudden[-33:].mean()


def test_sudden_conflict_falls_in_closed_loop_not_open_loop(runs):
    closed_first, closed_last = np.mean([sudden_thirds(result) for result in runs.values()], axis=0)
    open_runs = [
        simulate_condition(
            OpenLoopPolicy(np.random.default_rng(seed)),
            OperatorTraits(preferred_sigma_1=preferred, stiffness_n_per_m=350.0, learning_rate=0.005),
            n_trials=N_TRIALS,
            rng=np.random.default_rng(seed + 50),
        )
        for seed, preferred in runs
    ]
    open_first, open_last = np.mean([sudden_thirds(result) for result in open_runs], axis=0)
    assert closed_last < closed_first - 0.05
    assert abs(open_last - open_first) < 0.05
    assert closed_first - closed_last > open_first - open_last


def test_rl_trials_log_every_trial(runs):
    for result in runs.values():
        rl = result.log.rl_trials
        assert len(rl) == N_TRIALS and list(rl["trial"]) == list(range(N_TRIALS))
        assert rl[["actor_loss", "critic_loss", "reward", "r_prime", "r_cnn"]].notna().all().all()
        assert set(rl["r_cnn"]) <= {100.0, 50.0, -100.0}
        np.testing.assert_allclose(rl["reward"], rl["r_prime"] + rl["r_cnn"])
        assert np.all((rl["action"] >= 0.35) & (rl["action"] <= 0.45))


def test_same_seed_same_actions():
    first, again = (closed_loop(0, 0.42, n_trials=12) for _ in range(2))
    np.testing.assert_array_equal(again.log.rl_trials["action"], first.log.rl_trials["action"])


@pytest.fixture(scope="module")
def small_classifier():
    """A DeepConvNet trained briefly on the real EEG generator's epochs (mechanics, not accuracy)."""
    data = simulate_earlier_study(np.random.default_rng(0), PretrainingParams(n_participants=3, n_per_class=6))
    classifier, _ = train_conflict_net(data.X, data.y, data.groups, rng=np.random.default_rng(0), params=ConflictNetParams(epochs=1))
    return classifier


def test_closed_loop_hook_reads_the_eeg(small_classifier):
    traits = EEGTraits.draw(np.random.default_rng(4))
    hook = make_closed_loop_hook(small_classifier, trial_epochs(traits, np.random.default_rng(8)))
    result = closed_loop(3, 0.42, hook=hook, n_trials=6)
    rl, trials = result.log.rl_trials, result.trials
    replay = np.random.default_rng(8)
    for row, trial in zip(rl.itertuples(), trials.itertuples()):
        epoch = conflict_epoch(trial.conflict, trial.prediction_error, replay, traits=traits, tmin=-0.2)
        decided = small_classifier.predict(epoch)
        assert row.conflict_class == decided
        reward, prime, cnn = trial_reward(decided, trial.peak_jerk)
        assert (row.reward, row.r_prime, row.r_cnn) == pytest.approx((reward, prime, cnn))
