"""Figure 4: the questionnaire — experience questions and Likert ratings per condition.

Input: ``phenotype/questionnaire.tsv``, one row per participant, columns

- ``participant_id``;
- ``q1_used_robot_arm``, ``q2_knows_robot_arms``, ``q3_knows_singularity``:
  the study's yes/no questions ("Have you ever used a robot arm before?",
  "Do you know how robot arms work?", "Do you know what robot kinematic
  singularity is?"), as ``yes``/``no`` (``1``/``0`` and ``true``/``false``
  are read too; ``n/a`` is a missing answer);
- ``<condition>_<item>``: five-point Likert ratings (1–5) of the items
  smoothness, responsiveness, control, frustration and safety for each
  condition, e.g. ``openloop_smoothness``, ``closedloop_smoothness``.

This is the layout the bundled simulator writes, with its BIDS data
dictionary (``questionnaire.json``) beside it.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from figures.output import DrawnFigure
from figures.style import CONDITION_COLORS, condition_label, panel_label

#: The study's binary questions.
QUESTIONS: dict[str, str] = {
    "q1_used_robot_arm": "Q1. Used a robot arm before?",
    "q2_knows_robot_arms": "Q2. Know how robot arms work?",
    "q3_knows_singularity": "Q3. Know what kinematic singularity is?",
}
#: The study's five-point rating items.
RATING_ITEMS: tuple[str, ...] = ("smoothness", "responsiveness", "control", "frustration", "safety")
#: The rating scale's range.
LIKERT_RANGE: tuple[int, int] = (1, 5)

_ANSWERS = {"yes": True, "y": True, "1": True, "true": True, "no": False, "n": False, "0": False, "false": False}


def _yes_no(column: pd.Series) -> pd.Series:
    text = column.astype("string").str.strip().str.lower()
    unknown = sorted(set(text.dropna()) - set(_ANSWERS))
    if unknown:
        raise ValueError(f"column {column.name}: answers must be yes/no, found {', '.join(unknown)}")
    return text.map(_ANSWERS, na_action="ignore")


def answer_shares(questionnaire: pd.DataFrame) -> pd.DataFrame:
    """Count and percentage of yes and no per question (missing answers left out)."""
    rows = []
    for question in QUESTIONS:
        answers = _yes_no(questionnaire[question]).dropna().astype(bool)
        for answer, count in (("yes", int(answers.sum())), ("no", int((~answers).sum()))):
            rows.append({"question": question, "answer": answer, "count": count,
                         "percent": 100.0 * count / len(answers) if len(answers) else np.nan})
    return pd.DataFrame(rows)


def rating_summary(questionnaire: pd.DataFrame, conditions: Sequence[str] = ("openloop", "closedloop")) -> pd.DataFrame:
    """Mean, SD (ddof=1) and n of each rating item per condition."""
    rows = []
    for item in RATING_ITEMS:
        for condition in conditions:
            column = f"{condition}_{item}"
            if column not in questionnaire:
                raise ValueError(f"missing rating column {column}")
            values = pd.to_numeric(questionnaire[column], errors="raise").dropna()
            outside = values[(values < LIKERT_RANGE[0]) | (values > LIKERT_RANGE[1])]
            if len(outside):
                raise ValueError(f"column {column}: ratings must be {LIKERT_RANGE[0]}–{LIKERT_RANGE[1]}, "
                                 f"found {outside.iloc[0]}")
            rows.append({"item": item, "condition": condition, "mean": values.mean(),
                         "sd": values.std(ddof=1), "n": len(values)})
    return pd.DataFrame(rows)


def plot_questionnaire(questionnaire: pd.DataFrame,
                       conditions: Sequence[str] = ("openloop", "closedloop")) -> DrawnFigure:
    """Figure 4: (A) yes/no shares of Q1–Q3; (B) ratings per condition, mean ± SD.

    Parameters
    ----------
    questionnaire : DataFrame
        The questionnaire table (columns in the module's notes).
    conditions : sequence of str
        Conditions whose ratings are drawn, in order.

    Returns
    -------
    drawn : DrawnFigure
        With data ``"answers"`` (question, answer, count, percent) and
        ``"ratings"`` (item, condition, mean, sd, n, and the SD bar's ``sd_low``,
        ``sd_high``, clipped to the scale).
    """
    answers = answer_shares(questionnaire)
    ratings = rating_summary(questionnaire, conditions)
    low, high = LIKERT_RANGE
    # SD bars end at the scale's ends: a rating cannot lie outside 1-5.
    ratings["sd_low"] = np.minimum(ratings["sd"], ratings["mean"] - low)
    ratings["sd_high"] = np.minimum(ratings["sd"], high - ratings["mean"])
    n_answers = answers.groupby("question")["count"].sum()
    figure = Figure(figsize=(11, 4), layout="constrained")
    ax_a, ax_b = figure.subplots(1, 2, width_ratios=(1, 1.6))

    yes = answers[answers["answer"] == "yes"].set_index("question")["percent"].reindex(list(QUESTIONS))
    positions = np.arange(len(QUESTIONS))[::-1]
    ax_a.barh(positions, yes, color="#55a868", label="Yes")
    ax_a.barh(positions, 100 - yes, left=yes, color="#c44e52", label="No")
    ax_a.set_yticks(positions, [f"{text}\n(n = {n_answers.get(q, 0)})" for q, text in QUESTIONS.items()])
    ax_a.set_xlim(0, 100)
    ax_a.set_xlabel("Participants (%)")
    ax_a.legend(loc="upper center", bbox_to_anchor=(0.5, -0.18), ncols=2, fontsize=8, frameon=False)
    panel_label(ax_a, "A")

    width = 0.8 / len(conditions)
    x = np.arange(len(RATING_ITEMS))
    for k, condition in enumerate(conditions):
        rows = ratings[ratings["condition"] == condition].set_index("item").reindex(list(RATING_ITEMS))
        n = int(rows["n"].max()) if len(rows) else 0
        ax_b.bar(x + (k - (len(conditions) - 1) / 2) * width, rows["mean"] - low, width, bottom=low,
                 yerr=[rows["sd_low"], rows["sd_high"]], capsize=3, color=CONDITION_COLORS.get(condition),
                 label=f"{condition_label(condition)} (n = {n})")
    ax_b.set_xticks(x, [item.capitalize() for item in RATING_ITEMS], rotation=20, fontsize=9)
    ax_b.set_ylim(low, high)
    ax_b.set_yticks(np.arange(low, high + 1))
    ax_b.set_ylabel(f"Rating ({low}–{high}, mean ± SD)")
    ax_b.legend(loc="upper center", bbox_to_anchor=(0.5, -0.2), ncols=len(conditions), fontsize=8, frameon=False)
    panel_label(ax_b, "B")
    n_total = len(questionnaire)
    caption = (f"Figure 4. Questionnaire of {n_total} participants. (A) Answers to the yes/no questions, % of those "
               f"who answered (n per question). (B) Ratings on the {low}–{high} scale per condition, mean ± SD "
               f"(SD bars end at the scale's ends), n per condition in the legend. Descriptive; no test.")
    return DrawnFigure(figure, {"answers": answers, "ratings": ratings}, caption)
