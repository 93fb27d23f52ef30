"""The study's questionnaire, answered by each simulated participant from what they experienced.

After both conditions the study's participants answered three yes/no
questions about their background (Q1 "Have you ever used a robot arm
before?", Q2 "Do you know how robot arms work?", Q3 "Do you know what robot
kinematic singularity is?") and rated each condition's smoothness,
responsiveness, control, frustration and safety on a five-point Likert scale,
and said which condition they preferred.

Here the background answers come from a latent experience trait, thresholded
at the study's population shares (the only place the study's numbers enter,
as a prior over who takes part). The ratings are not drawn from targets: each
one is a monotone function of that person's own trials in the condition
(:data:`TRIAL_COLUMNS`), a personal leniency and rating noise. Jerky trials
lower smoothness, large hand forces lower responsiveness, conflict lowers
control and safety, conflict and trial-to-trial changes of σ̄1 raise
frustration. :func:`write_questionnaire` writes ``phenotype/questionnaire.tsv``
and its BIDS data dictionary.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import norm

from pipeline.errors import InputError
from pipeline.io.atomic import write_json, write_tsv
from pipeline.markers import CONFLICT_LEVELS

logger = logging.getLogger(__name__)

TRIAL_COLUMNS: tuple[str, ...] = ("conflict", "peak_jerk", "peak_force", "sigma_1")
"""Per-trial summaries a condition's experience table must hold: conflict level
(none / slow / sudden), peak end-effector jerk (m/s³), peak hand force (N) and
the trial's σ̄1."""

BACKGROUND_QUESTIONS: dict[str, str] = {
    "q1_used_robot_arm": "Q1. Have you ever used a robot arm before?",
    "q2_knows_robot_arms": "Q2: Do you know how robot arms work?",
    "q3_knows_singularity": "Q3: Do you know what robot kinematic singularity is?",
}
"""The study's binary questions (its Fig. 4A), by column name."""

SCALES: dict[str, str] = {
    "smoothness": "How smooth was the robot's motion?",
    "responsiveness": "How responsive was the robot to your guidance?",
    "control": "How much in control of the robot did you feel?",
    "frustration": "How frustrated did you feel?",
    "safety": "How safe did you feel?",
}
"""The study's five-point ratings (its Fig. 4B); 1 = not at all, 5 = extremely."""

CONDITIONS: tuple[str, ...] = ("openloop", "closedloop")


def _default_yes_shares() -> dict[str, float]:
    return {"q1_used_robot_arm": 0.36, "q2_knows_robot_arms": 0.36, "q3_knows_singularity": 0.14}


def _default_weights() -> dict[str, dict[str, float]]:
    return {
        "smoothness": {"jerk": 1.0},
        "responsiveness": {"force": 1.0},
        "control": {"conflict": 0.6, "force": 0.4},
        "frustration": {"conflict": 0.6, "sigma_change": 0.4},
        "safety": {"sudden": 1.0},
    }


@dataclass(frozen=True)
class QuestionnaireParams:
    """How a simulated participant answers."""

    yes_shares: dict[str, float] = field(default_factory=_default_yes_shares)
    """Population share answering yes (the study: 64 % had never used a robot arm
    nor knew how one works, 86 % did not know the task, read as Q3)."""
    experience_loading: float = 0.8
    """Correlation of each background answer's latent with the shared experience trait."""
    weights: dict[str, dict[str, float]] = field(default_factory=_default_weights)
    """Per scale, weights of the experienced burdens (jerk, force, conflict, sudden,
    sigma_change); each burden is in [0, 1), so a scale's burden is too."""
    reference_jerk: float = 50.0
    """Peak jerk (m/s³) at which the jerk burden is one half."""
    reference_force: float = 20.0
    """Peak hand force (N) at which the force burden is one half."""
    reference_sigma_change: float = 0.02
    """Mean trial-to-trial |Δσ̄1| at which the change burden is one half."""
    leniency_sd: float = 0.5
    """Between-person spread of a general tendency to rate high (Likert points)."""
    rating_noise_sd: float = 0.5
    """Within-person noise of each rating (Likert points)."""


def _saturate(value: float, reference: float) -> float:
    """``x / (x + reference)``: zero at zero, one half at ``reference``, below one."""
    value = max(float(value), 0.0)
    return value / (value + reference)


def experience_burdens(trials: pd.DataFrame, params: QuestionnaireParams = QuestionnaireParams()) -> dict[str, float]:
    """What a condition felt like, as burdens in [0, 1) (0 = none).

    Parameters
    ----------
    trials : DataFrame
        One row per trial with :data:`TRIAL_COLUMNS`.

    Returns
    -------
    dict
        ``jerk`` and ``force`` (saturated medians), ``conflict`` (mean level:
        none 0, slow ½, sudden 1), ``sudden`` (share of sudden trials) and
        ``sigma_change`` (saturated mean |Δσ̄1| between trials).
    """
    missing = [column for column in TRIAL_COLUMNS if column not in trials]
    if missing:
        raise ValueError(f"trial table lacks columns {missing}")
    if trials.empty:
        raise ValueError("trial table is empty")
    unknown = set(trials["conflict"]) - set(CONFLICT_LEVELS)
    if unknown:
        raise ValueError(f"unknown conflict levels {sorted(unknown)}")
    level = trials["conflict"].map({"none": 0.0, "slow": 0.5, "sudden": 1.0})
    sigma_change = float(np.abs(np.diff(trials["sigma_1"].to_numpy(float))).mean()) if len(trials) > 1 else 0.0
    return {
        "jerk": _saturate(trials["peak_jerk"].median(), params.reference_jerk),
        "force": _saturate(trials["peak_force"].median(), params.reference_force),
        "conflict": float(level.mean()),
        "sudden": float((trials["conflict"] == "sudden").mean()),
        "sigma_change": _saturate(sigma_change, params.reference_sigma_change),
    }


def _likert(value: float) -> int:
    return int(np.clip(np.rint(value), 1, 5))


def _participant_id(label: str) -> str:
    return label if label.startswith("sub-") else f"sub-{label}"


def questionnaire_rows(
    experiences: Mapping[str, Mapping[str, pd.DataFrame]],
    rng: np.random.Generator,
    params: QuestionnaireParams = QuestionnaireParams(),
) -> pd.DataFrame:
    """Every participant's answers, one row each (BIDS phenotype layout).

    Parameters
    ----------
    experiences : mapping
        ``{participant: {condition: trials}}`` with conditions among
        ``openloop`` / ``closedloop`` and trial tables holding
        :data:`TRIAL_COLUMNS` (a :class:`~pipeline.simulate.condition.ConditionResult`'s
        ``trials`` table has them). A condition a participant did not do is left
        out and its ratings are ``n/a``.
    rng : numpy.random.Generator
        Traits and rating noise; participants are answered in sorted order.
    params : QuestionnaireParams

    Returns
    -------
    DataFrame
        ``participant_id``, the three background answers (``yes`` / ``no``),
        ``<condition>_<scale>`` ratings 1–5, and ``preference``
        (``openloop``, ``closedloop`` or ``none``).
    """
    thresholds = {question: norm.ppf(1.0 - share) for question, share in params.yes_shares.items()}
    loading = params.experience_loading
    rows = []
    for label in sorted(experiences):
        conditions = experiences[label]
        unknown = set(conditions) - set(CONDITIONS)
        if unknown:
            raise ValueError(f"{label}: unknown conditions {sorted(unknown)}")
        experience = rng.standard_normal()
        leniency = params.leniency_sd * rng.standard_normal()
        row: dict[str, object] = {"participant_id": _participant_id(label)}
        for question, threshold in thresholds.items():
            latent = loading * experience + np.sqrt(1.0 - loading**2) * rng.standard_normal()
            row[question] = "yes" if latent > threshold else "no"
        comfort = {}
        for condition in CONDITIONS:
            if condition not in conditions:
                row.update({f"{condition}_{scale}": np.nan for scale in SCALES})
                continue
            burdens = experience_burdens(conditions[condition], params)
            total = 0.0
            for scale in SCALES:
                burden = sum(weight * burdens[name] for name, weight in params.weights[scale].items())
                noise = params.rating_noise_sd * rng.standard_normal()
                if scale == "frustration":
                    rating = _likert(1.0 + 4.0 * burden - leniency + noise)
                    total += 6 - rating
                else:
                    rating = _likert(5.0 - 4.0 * burden + leniency + noise)
                    total += rating
                row[f"{condition}_{scale}"] = rating
            comfort[condition] = total
        if len(comfort) == len(CONDITIONS) and comfort["openloop"] != comfort["closedloop"]:
            row["preference"] = max(comfort, key=comfort.get)
        else:
            row["preference"] = "none"
        rows.append(row)
    columns = ["participant_id", *BACKGROUND_QUESTIONS, *(f"{c}_{s}" for c in CONDITIONS for s in SCALES), "preference"]
    frame = pd.DataFrame(rows, columns=columns)
    for column in columns[1 + len(BACKGROUND_QUESTIONS) : -1]:
        frame[column] = frame[column].astype("Int64")
    return frame


def questionnaire_dictionary() -> dict[str, dict]:
    """The BIDS data dictionary (``questionnaire.json``) of :func:`questionnaire_rows`' columns."""
    dictionary: dict[str, dict] = {
        "MeasurementToolMetadata": {
            "Description": "Post-session questionnaire of 'Neuroadaptation in Physical Human-Robot Collaboration' "
            "(Singh, Liu, Lin), Fig. 4; answered by simulated participants.",
        },
        "participant_id": {"Description": "Participant label"},
    }
    for column, question in BACKGROUND_QUESTIONS.items():
        dictionary[column] = {"Description": question, "Levels": {"yes": "yes", "no": "no"}}
    likert = {str(value): label for value, label in zip(range(1, 6), ("not at all", "slightly", "moderately", "very", "extremely"))}
    for condition in CONDITIONS:
        for scale, question in SCALES.items():
            dictionary[f"{condition}_{scale}"] = {
                "LongName": f"{scale} ({condition})",
                "Description": f"{question} Five-point Likert rating of the {condition} condition.",
                "Levels": likert,
            }
    dictionary["preference"] = {
        "Description": "Which condition the participant preferred.",
        "Levels": {"openloop": "open loop", "closedloop": "closed loop", "none": "no preference"},
    }
    return dictionary


def write_questionnaire(rows: pd.DataFrame, bids_root: str | os.PathLike) -> Path:
    """Write ``phenotype/questionnaire.tsv`` and ``questionnaire.json`` under ``bids_root``.

    Returns
    -------
    Path
        The TSV written.

    Raises
    ------
    InputError
        If ``rows`` lacks a column of the data dictionary.
    """
    dictionary = questionnaire_dictionary()
    path = Path(bids_root) / "phenotype" / "questionnaire.tsv"
    expected = [name for name in dictionary if name != "MeasurementToolMetadata"]
    missing = [name for name in expected if name not in rows]
    if missing:
        raise InputError(path, f"questionnaire rows lack columns {missing}")
    write_tsv(path, rows[expected])
    write_json(path.with_suffix(".json"), dictionary)
    logger.info("questionnaire: %d participants → %s", len(rows), path)
    return path
