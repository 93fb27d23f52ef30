"""The closed loop of the study: EEG of each trial → DeepConvNet → r_CNN → CC-DDPG → next σ̄1.

After every closed-loop trial the simulated participant's EEG around the
approach is generated from what the operator model felt (that trial's
conflict level and prediction error, through the participant's own EEG
traits), the trained classifier reads the epoch, its class gives r_CNN
(100 / 50 / −100), the trial's peak jerk gives r′, and the sum (eq. 5) is
the reward :class:`~pipeline.simulate.agent.CCDDPGPolicy` learns from. The
classifier never sees the true conflict level: a misclassified epoch gives
the wrong reward, as in the lab.

Usage with the robot simulator::

    policy = CCDDPGPolicy(rng_agent)
    hook = make_closed_loop_hook(classifier, eeg_traits, rng_eeg)
    result = simulate_condition(policy, operator_traits, n_trials=100, rng=rng_robot, trial_hook=hook)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pipeline.simulate.agent import RewardParams, trial_reward
from pipeline.simulate.conflict_net import ConflictClassifier
from pipeline.simulate.eeg import ConflictParams, EEGTraits, conflict_epoch
from pipeline.simulate.policy import TrialOutcome
from pipeline.simulate.pretraining import PretrainingParams

ClosedLoopHook = Callable[[TrialOutcome], dict[str, float]]


def make_closed_loop_hook(
    classifier: ConflictClassifier,
    eeg_traits: EEGTraits,
    rng: np.random.Generator,
    *,
    reward_params: RewardParams = RewardParams(),
    conflict_params: ConflictParams = ConflictParams(),
    epoch_tmin: float = PretrainingParams.epoch_tmin_s,
) -> ClosedLoopHook:
    """A ``trial_hook`` for :func:`pipeline.simulate.session.simulate_condition`.

    Parameters
    ----------
    classifier : ConflictClassifier
        The DeepConvNet trained on the earlier study.
    eeg_traits : EEGTraits
        The participant's EEG (the same traits as their recordings).
    rng : numpy.random.Generator
        Background EEG and response variability of each epoch.
    reward_params : RewardParams
        r′ from the trial's peak jerk.
    conflict_params : ConflictParams
        The conflict source's response model.
    epoch_tmin : float
        Start of the 1.2-s epoch relative to the approach's event (s, ≤ 0).

    Returns
    -------
    callable
        ``hook(outcome) -> {"reward", "r_prime", "r_cnn", "conflict_class"}``
        in the study's units; ``conflict_class`` is the classifier's decision.
    """

    def hook(outcome: TrialOutcome) -> dict[str, float]:
        epoch = conflict_epoch(
            outcome.conflict, outcome.prediction_error, rng, traits=eeg_traits, params=conflict_params, tmin=epoch_tmin
        )
        decided = classifier.predict(epoch)
        reward, prime, cnn = trial_reward(decided, outcome.peak_jerk, reward_params)
        return {"reward": reward, "r_prime": prime, "r_cnn": cnn, "conflict_class": decided}

    return hook
