"""One closed-loop step of the study: a trial's EEG epoch → DeepConvNet → r_CNN, plus r′ → the reward.

After every closed-loop trial the classifier reads the EEG epoch around the
trial's approach, its class gives r_CNN (100 / 50 / −100), the trial's peak
jerk gives r′, and the sum (eq. 5) is the reward
:class:`~pipeline.control.agent.CCDDPGPolicy` learns from. The classifier never
sees the true conflict level: a misclassified epoch gives the wrong reward, as
in the lab. Where the epoch comes from is the caller's: the simulator generates
it from what its operator felt (:func:`pipeline.simulate.classifier_eeg.trial_epochs`).

Usage with the robot simulator::

    policy = CCDDPGPolicy(rng_agent)
    hook = make_closed_loop_hook(classifier, trial_epochs(eeg_traits, rng_eeg))
    result = simulate_condition(policy, operator_traits, n_trials=100, rng=rng_robot, trial_hook=hook)
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from pipeline.control.agent import RewardParams, trial_reward
from pipeline.control.conflict_net import ConflictClassifier
from pipeline.control.policy import TrialOutcome

ClosedLoopHook = Callable[[TrialOutcome], dict[str, float]]
EpochSource = Callable[[TrialOutcome], np.ndarray]
"""``epoch_of(outcome) -> ndarray (n_channels, n_samples)``: the EEG epoch around a finished trial's approach."""


def make_closed_loop_hook(classifier: ConflictClassifier, epoch_of: EpochSource, *,
                          reward_params: RewardParams = RewardParams()) -> ClosedLoopHook:
    """A ``trial_hook`` for :func:`pipeline.simulate.condition.simulate_condition`.

    Parameters
    ----------
    classifier : ConflictClassifier
        The DeepConvNet trained on the earlier study.
    epoch_of : callable
        The EEG epoch of each finished trial (:data:`EpochSource`).
    reward_params : RewardParams
        r′ from the trial's peak jerk.

    Returns
    -------
    callable
        ``hook(outcome) -> {"reward", "r_prime", "r_cnn", "conflict_class"}``
        in the study's units; ``conflict_class`` is the classifier's decision.
    """

    def hook(outcome: TrialOutcome) -> dict[str, float]:
        decided = classifier.predict(epoch_of(outcome))
        reward, prime, cnn = trial_reward(decided, outcome.peak_jerk, reward_params)
        return {"reward": reward, "r_prime": prime, "r_cnn": cnn, "conflict_class": decided}

    return hook
