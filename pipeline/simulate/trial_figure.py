"""A figure of one simulated trial, to see the damping mechanism at work.

``neuroadapt plot-trial --out trial.png [--sigma-0 0.25 --sigma-1 0.40 --seed 0]``
simulates one trial of a participant drawn from ``seed`` and draws, over
time: the elbow angle q3, σ with the damping band and the four threshold
markers, the damping scale κ the law applies, the hand force and the
operator's prediction error.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from pipeline.control.policy import AWAY_BOUNDS, DampingSetting, FixedPolicy
from pipeline.errors import InputError
from pipeline.io.atomic import atomic_path
from pipeline.markers import SIGMA_ROLES
from pipeline.simulate.threshold_markers import threshold_levels
from pipeline.simulate.operator import OperatorParams, OperatorTraits
from pipeline.simulate.condition import simulate_condition

FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def plot_trial(out: str | os.PathLike, *, sigma_0: float, sigma_1: float, seed: int) -> Path:
    """Simulate one trial and write its figure.

    Parameters
    ----------
    out : path-like
        The figure file (.png, .pdf or .svg).
    sigma_0, sigma_1 : float
        The approaching pair (σ̄0 < σ̄1); moving away uses the study's bounds (0.25, 0.45).
    seed : int
        Seeds the participant's traits and the trial.

    Returns
    -------
    Path
        ``out``.
    """
    import matplotlib  # here: only the figure needs matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # here: after the backend is chosen

    out = Path(out)
    if out.suffix.lower() not in FIGURE_SUFFIXES:
        raise InputError(out, f"the figure must end in one of {', '.join(FIGURE_SUFFIXES)}")
    try:
        setting = DampingSetting(sigma_0, sigma_1, *AWAY_BOUNDS)
    except ValueError as err:
        raise InputError(None, f"--sigma-0/--sigma-1: {err}") from err
    rng = np.random.default_rng(seed)
    traits = OperatorTraits.draw(rng)
    result = simulate_condition(FixedPolicy(setting), traits, n_trials=1, rng=rng)
    state, signals, trial = result.log.state, result.signals, result.trials.iloc[0]
    t = state["t"].to_numpy()
    force = np.linalg.norm(state[["fx", "fy", "fz"]].to_numpy(), axis=1)

    fig, axes = plt.subplots(5, 1, sharex=True, figsize=(8, 9), layout="constrained")
    axes[0].plot(t, np.abs(state["q3"]), color="k")
    axes[0].set_ylabel("|q3| (rad)")
    axes[1].plot(t, state["sigma"], color="k")
    axes[1].axhspan(sigma_0, sigma_1, color="tab:orange", alpha=0.2, label="damping band (approaching)")
    for level in threshold_levels(sigma_0, sigma_1).values():
        axes[1].axhline(level, color="tab:orange", lw=0.6, ls=":")
    axes[1].set_ylabel("σ")
    axes[1].legend(loc="upper right", fontsize="small")
    axes[2].plot(t, signals["damping_scale"], color="tab:orange")
    axes[2].set_ylabel("damping scale κ")
    axes[3].plot(t, force, color="tab:blue")
    axes[3].set_ylabel("|F_h| (N)")
    axes[4].plot(t, signals["prediction_error"], color="tab:red")
    axes[4].axhline(OperatorParams().pe_none, color="tab:red", lw=0.6, ls="--", label="no-conflict threshold")
    axes[4].set_ylabel("prediction error")
    axes[4].set_xlabel("time (s)")
    axes[4].legend(loc="upper right", fontsize="small")
    for _, marker in result.log.markers.iterrows():
        if marker["label"] in SIGMA_ROLES:
            for ax in axes:
                ax.axvline(marker["t"], color="0.6", lw=0.6)
    fig.suptitle(f"σ̄0 = {sigma_0:.3f}, σ̄1 = {sigma_1:.3f}, preferred σ̄1 = {traits.preferred_sigma_1:.3f}: "
                 f"{trial['conflict']} conflict, peak jerk {trial['peak_jerk']:.0f} m/s³", fontsize="medium")
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format=out.suffix.lstrip(".").lower(), dpi=120)
    plt.close(fig)
    return out

