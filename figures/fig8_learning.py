"""Figure 8: the CC-DDPG agent — actor and critic cost over trials, σ̄1 per participant.

Input: a tidy table of the closed-loop trials, one row per participant and
trial: ``participant, trial, action, actor_loss, critic_loss`` (``action`` is
the σ̄1 the agent set; the losses are those logged in the robot log's
``/rl/trial`` topic; :func:`rl_table` builds it from those frames).
"""

from __future__ import annotations

from collections.abc import Mapping

import pandas as pd
from matplotlib.figure import Figure

from figures.output import DrawnFigure
from figures.style import panel_label
from pipeline.parameters import FigureParams

_COSTS = (("actor_loss", "Actor cost"), ("critic_loss", "Critic cost"))


def rl_table(rl_trials: Mapping[str, pd.DataFrame]) -> pd.DataFrame:
    """Stack the closed-loop ``rl_trials`` frames of several participants into the figure's table.

    Parameters
    ----------
    rl_trials : mapping of str to DataFrame
        Participant → the ``rl_trials`` frame of their robot log.
    """
    columns = ["trial", "action", "actor_loss", "critic_loss"]
    frames = [frame[columns].assign(participant=participant) for participant, frame in rl_trials.items()]
    return pd.concat(frames, ignore_index=True)[["participant", *columns]]


def plot_learning(rl: pd.DataFrame, params: FigureParams | None = None) -> DrawnFigure:
    """Figure 8: (A) actor cost, (B) critic cost over trials; (C) σ̄1 per participant.

    Costs are drawn per participant (thin) and as the mean over participants
    per trial (bold).

    Parameters
    ----------
    rl : DataFrame
        ``participant, trial, action, actor_loss, critic_loss``.
    params : FigureParams | None
        The σ̄1 bounds drawn in panel C; defaults when None.

    Returns
    -------
    drawn : DrawnFigure
        Data ``"costs"`` (trial, actor_loss, critic_loss: the means drawn bold)
        and ``"actions"`` (participant, trial, action).
    """
    params = params or FigureParams()
    rl = rl.sort_values(["participant", "trial"])
    costs = rl.groupby("trial", as_index=False)[["actor_loss", "critic_loss"]].mean()
    actions = rl[["participant", "trial", "action"]].reset_index(drop=True)

    figure = Figure(figsize=(13, 3.6), layout="constrained")
    axes = figure.subplots(1, 3)
    for ax, (column, label), letter in zip(axes, _COSTS, "AB"):
        for _, rows in rl.groupby("participant"):
            ax.plot(rows["trial"], rows[column], color="0.75", lw=0.6)
        ax.plot(costs["trial"], costs[column], color="black", lw=1.6, label="mean over participants")
        ax.set_xlabel("Trial")
        ax.set_ylabel(label)
        ax.legend(fontsize=8)
        panel_label(ax, letter)
    ax = axes[2]
    for participant, rows in actions.groupby("participant"):
        ax.plot(rows["trial"], rows["action"], lw=0.9, label=str(participant))
    for bound in params.action_bounds:
        ax.axhline(bound, color="grey", ls="--", lw=0.8)
    ax.set_xlabel("Trial")
    ax.set_ylabel("σ̄1 set by CC-DDPG")
    ax.legend(fontsize=6, ncols=2, title="participant", title_fontsize=7)
    panel_label(ax, "C")
    return DrawnFigure(figure, {"costs": costs, "actions": actions})
