"""Benchmark: the simulated earlier study, DeepConvNet training, and one 100-trial closed loop.

Run on one core::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 python benchmarks/bench_conflict_net.py

``--prediction-error-scale S`` sets the EEG generator's
``ConflictParams.prediction_error_scale`` for the earlier study and the closed
loop alike. Prints the wall time of each step, the classifier's held-out balanced
accuracy and confusion matrix, the closed loop's σ̄1 and conflict by third,
and the peak resident memory.
"""

from __future__ import annotations

import argparse
import resource
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.control.agent import CCDDPGPolicy  # noqa: E402
from pipeline.control.closed_loop import make_closed_loop_hook  # noqa: E402
from pipeline.control.conflict_net import train_conflict_net  # noqa: E402
from pipeline.simulate.classifier_eeg import simulate_earlier_study, trial_epochs  # noqa: E402
from pipeline.simulate.eeg import ConflictParams, EEGTraits  # noqa: E402
from pipeline.simulate.operator import OperatorTraits  # noqa: E402
from pipeline.simulate.condition import simulate_condition  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--prediction-error-scale", type=float, default=ConflictParams().prediction_error_scale)
    conflict_params = ConflictParams(prediction_error_scale=parser.parse_args().prediction_error_scale)
    print(f"conflict response: {conflict_params.prediction_error_scale} prediction error = one unit")
    start = time.perf_counter()
    data = simulate_earlier_study(np.random.default_rng(0), conflict_params=conflict_params)
    generated = time.perf_counter()
    print(f"earlier study: {len(data.y)} epochs of {len(np.unique(data.groups))} participants in {generated - start:.1f} s")

    classifier, report = train_conflict_net(data.X, data.y, data.groups, rng=np.random.default_rng(1))
    trained = time.perf_counter()
    print(f"DeepConvNet: trained in {trained - generated:.1f} s on {report['n_train']} epochs")
    print(f"  held-out participants {report['test_participants']}: balanced accuracy {report['test_balanced_accuracy']:.3f}"
          f" (train {report['train_balanced_accuracy']:.3f}), confusion (rows true none/slow/sudden) {report['test_confusion']}")

    rng = np.random.default_rng(2)
    operator_traits, eeg_traits = OperatorTraits.draw(rng), EEGTraits.draw(rng)
    epochs = trial_epochs(eeg_traits, np.random.default_rng(3), conflict_params=conflict_params)
    hook = make_closed_loop_hook(classifier, epochs)
    result = simulate_condition(CCDDPGPolicy(np.random.default_rng(4)), operator_traits, n_trials=100, rng=rng, trial_hook=hook)
    looped = time.perf_counter()
    rl, trials = result.log.rl_trials, result.trials
    preferred = operator_traits.preferred_sigma_1
    thirds = np.array_split(np.arange(len(rl)), 3)
    print(f"closed loop: 100 trials in {looped - trained:.1f} s; preferred σ̄1 {preferred:.3f}")
    for name, index in zip(("T1", "T2", "T3"), thirds):
        print(f"  {name}: mean σ̄1 {rl['action'].iloc[index].mean():.3f}, |σ̄1 − preferred| {np.abs(rl['action'].iloc[index] - preferred).mean():.3f},"
              f" true conflict share {(trials['conflict'].iloc[index] != 'none').mean():.2f}"
              f" (sudden {(trials['conflict'].iloc[index] == 'sudden').mean():.2f}),"
              f" classified conflict share {(rl['conflict_class'].iloc[index] != 0).mean():.2f},"
              f" critic loss {rl['critic_loss'].iloc[index].mean():.3f}")
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"total {looped - start:.1f} s, peak RSS {peak_mb:.0f} MB")


if __name__ == "__main__":
    main()
