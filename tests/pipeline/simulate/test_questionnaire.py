"""Questionnaire answers follow what each simulated participant experienced."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

from pipeline.control.policy import DampingSetting, FixedPolicy, OpenLoopPolicy
from pipeline.errors import InputError
from pipeline.simulate.operator import OperatorTraits
from pipeline.simulate.questionnaire import (
    BACKGROUND_QUESTIONS,
    experience_burdens,
    questionnaire_rows,
    write_questionnaire,
)
from pipeline.simulate.condition import simulate_condition


def trials(rng, n, sudden_share, jerk, force, sigma_sd):
    conflict = rng.choice(["none", "slow", "sudden"], size=n, p=[(1 - sudden_share) / 2, (1 - sudden_share) / 2, sudden_share])
    return pd.DataFrame(
        {
            "conflict": conflict,
            "peak_jerk": jerk * rng.uniform(0.8, 1.2, n),
            "peak_force": force * rng.uniform(0.8, 1.2, n),
            "sigma_1": 0.4 + sigma_sd * rng.standard_normal(n),
        }
    )


def experiences(n_participants, rng):
    """Closed loop calmer (less sudden conflict, less jerk) but with changing σ̄1."""
    return {
        f"{i + 1:02d}": {
            "openloop": trials(rng, 60, 0.5, 80.0, 30.0, 0.0),
            "closedloop": trials(rng, 60, 0.1, 20.0, 12.0, 0.03),
        }
        for i in range(n_participants)
    }


def test_burdens_follow_the_trials():
    rng = np.random.default_rng(0)
    rough, calm = (experience_burdens(trials(rng, 50, s, j, f, 0.0)) for s, j, f in ((0.8, 100.0, 40.0), (0.0, 5.0, 5.0)))
    for name in ("jerk", "force", "conflict", "sudden"):
        assert 0.0 <= calm[name] < rough[name] < 1.0
    assert calm["sudden"] == 0.0 and rough["sigma_change"] == 0.0
    with pytest.raises(ValueError, match="peak_force"):
        experience_burdens(pd.DataFrame({"conflict": ["none"], "peak_jerk": [1.0], "sigma_1": [0.4]}))
    with pytest.raises(ValueError, match="unknown conflict"):
        experience_burdens(pd.DataFrame({"conflict": ["huge"], "peak_jerk": [1.0], "peak_force": [1.0], "sigma_1": [0.4]}))


def test_ratings_reflect_the_experience():
    rows = questionnaire_rows(experiences(30, np.random.default_rng(1)), np.random.default_rng(2))
    assert len(rows) == 30 and rows["participant_id"].iloc[0] == "sub-01"
    for scale in ("smoothness", "responsiveness", "control", "safety"):
        assert rows[f"closedloop_{scale}"].mean() > rows[f"openloop_{scale}"].mean() + 0.5
        assert rows[f"openloop_{scale}"].between(1, 5).all()
    differences = rows["closedloop_smoothness"] - rows["openloop_smoothness"]
    assert differences.std() > 0  # people differ
    assert (rows["preference"] == "closedloop").mean() > 0.7


def test_background_answers_match_population_shares():
    many = {f"{i:03d}": {} for i in range(2000)}
    rows = questionnaire_rows(many, np.random.default_rng(3))
    assert (rows["q1_used_robot_arm"] == "yes").mean() == pytest.approx(0.36, abs=0.04)
    assert (rows["q3_knows_singularity"] == "yes").mean() == pytest.approx(0.14, abs=0.03)
    q1, q2 = (rows[q] == "yes" for q in ("q1_used_robot_arm", "q2_knows_robot_arms"))
    assert np.corrcoef(q1, q2)[0, 1] > 0.2  # one shared experience trait
    assert rows["openloop_safety"].isna().all() and (rows["preference"] == "none").all()


def test_same_seed_same_answers():
    first, second = (questionnaire_rows(experiences(5, np.random.default_rng(1)), np.random.default_rng(9)) for _ in range(2))
    pd.testing.assert_frame_equal(first, second)


def test_write_questionnaire(tmp_path):
    rows = questionnaire_rows(experiences(3, np.random.default_rng(1)), np.random.default_rng(2))
    path = write_questionnaire(rows, tmp_path)
    assert path == tmp_path / "phenotype" / "questionnaire.tsv"
    read = pd.read_csv(path, sep="\t")
    assert list(read.columns) == list(rows.columns)
    np.testing.assert_array_equal(read["closedloop_control"], rows["closedloop_control"].astype(int))
    dictionary = json.loads((tmp_path / "phenotype" / "questionnaire.json").read_text())
    assert set(read.columns) <= set(dictionary)
    for column in BACKGROUND_QUESTIONS:
        assert dictionary[column]["Levels"] == {"yes": "yes", "no": "no"}
    with pytest.raises(InputError, match="preference"):
        write_questionnaire(rows.drop(columns="preference"), tmp_path)


def test_answers_from_simulated_sessions():
    traits = OperatorTraits(preferred_sigma_1=0.42, stiffness_n_per_m=350.0, learning_rate=0.01)
    rng = np.random.default_rng(0)
    open_loop = simulate_condition(OpenLoopPolicy(rng), traits, n_trials=12, rng=rng)
    matched = simulate_condition(FixedPolicy(DampingSetting(0.25, 0.42, 0.25, 0.45)), traits, n_trials=12, rng=rng)
    burdens = {name: experience_burdens(result.trials) for name, result in (("open", open_loop), ("matched", matched))}
    assert burdens["matched"]["jerk"] < burdens["open"]["jerk"]
    assert burdens["matched"]["sudden"] < burdens["open"]["sudden"]
    rows = questionnaire_rows({"01": {"openloop": open_loop.trials, "closedloop": matched.trials}}, np.random.default_rng(1))
    assert rows.loc[0, ["openloop_smoothness", "closedloop_smoothness"]].notna().all()
