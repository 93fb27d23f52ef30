"""A simulated study as a whole: what it draws before any session, and the files that describe the dataset.

From the study's seed come, in one fixed order, the participants' demographics, who has corrupted EEG,
whose cap has a flat or a noisy channel, the questionnaire's stream and every participant's own seed
(:func:`plan_study`); each session then runs on its own (:mod:`pipeline.simulate.participant`). After
the last session, :func:`write_dataset_files` writes what describes the dataset: ``participants.tsv``,
the questionnaire (which reads every participant's trials), the ground truth's description, the
dataset's manifest and ``.bidsignore``. The whole dataset in one call is
:func:`pipeline.simulate.dataset.simulate_dataset`; the workflow's jobs are
:mod:`pipeline.simulate.workflow_jobs`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from pipeline import __version__
from pipeline.io.atomic import atomic_path, write_json, write_tsv
from pipeline.simulate.participant import ParticipantPlan
from pipeline.simulate.presets import QUESTIONNAIRE_PATH, Preset, participant_ids, recording_paths
from pipeline.simulate.questionnaire import questionnaire_rows, write_questionnaire

BIDS_IGNORE = ("data_manifest.yaml", "*_robot.mcap")
"""The dataset's ``.bidsignore``: what BIDS has no place for (the workflow's manifest, the robot logs,
rosbag-style MCAP files of no BIDS datatype), so the BIDS validator passes the rest."""


def dataset_manifest(preset: Preset, seed: int) -> dict:
    """The ``data_manifest.yaml`` of a simulated dataset, as a mapping (paths relative to its root)."""
    return {
        "dataset": {"root": ".", "derivatives": "derivatives"},
        "simulate": {"preset": preset.name, "seed": seed},
        "participants": [{"id": p, "recordings": recording_paths(p)} for p in participant_ids(preset)],
        "questionnaire": QUESTIONNAIRE_PATH,
    }


@dataclass(frozen=True)
class StudyPlan:
    """What a simulated study draws from its seed before any session.

    Attributes
    ----------
    preset : Preset
    seed : int
    demographics : DataFrame
        ``participant_id``, ``age``, ``sex``: ``participants.tsv``.
    participants : dict
        Each participant's :class:`~pipeline.simulate.participant.ParticipantPlan`, by label, in order.
    questionnaire_sequence : numpy.random.SeedSequence
        The questionnaire's stream (drawn after every session).
    """

    preset: Preset
    seed: int
    demographics: pd.DataFrame
    participants: dict[str, ParticipantPlan]
    questionnaire_sequence: np.random.SeedSequence


def _demographics(preset: Preset, rng: np.random.Generator) -> pd.DataFrame:
    """Sex and age per participant: the preset's counts, ages spanning its range."""
    ids = participant_ids(preset)
    sex = np.array(["M"] * preset.n_participants)
    sex[rng.choice(preset.n_participants, preset.n_female, replace=False)] = "F"
    low, high = preset.age_range
    ages = rng.integers(low, high + 1, preset.n_participants)
    if preset.n_participants >= 2:  # the youngest and the oldest are the range the preset states
        order = rng.permutation(preset.n_participants)
        ages[order[0]], ages[order[1]] = low, high
    return pd.DataFrame({"participant_id": [f"sub-{p}" for p in ids], "age": ages, "sex": sex})


def _cap_faults(preset: Preset, rng: np.random.Generator) -> dict[str, dict[str, bool]]:
    """Which participants' caps have a flat and a noisy channel, where the preset fixes how many."""
    ids = participant_ids(preset)
    faults: dict[str, dict[str, bool]] = {p: {} for p in ids}
    for kind, count in (("flat", preset.flat_channel_participants), ("noisy", preset.noisy_channel_participants)):
        if count is not None:
            chosen = set(rng.choice(ids, count, replace=False))
            for p in ids:
                faults[p][kind] = p in chosen
    return faults


def plan_study(preset: Preset, seed: int) -> StudyPlan:
    """Draw a study's participants from its seed (the same plan for the same preset and seed)."""
    demographics_sequence, corrupted_sequence, questionnaire_sequence, faults_sequence, *participant_sequences = (
        np.random.SeedSequence(seed).spawn(4 + preset.n_participants))
    ids = participant_ids(preset)
    demographics = _demographics(preset, np.random.default_rng(demographics_sequence))
    corrupted = set(np.random.default_rng(corrupted_sequence).choice(ids, preset.n_corrupted, replace=False))
    faults = _cap_faults(preset, np.random.default_rng(faults_sequence))
    participants = {p: ParticipantPlan(p, preset, sequence, p in corrupted, faults[p])
                    for p, sequence in zip(ids, participant_sequences)}
    return StudyPlan(preset, seed, demographics, participants, questionnaire_sequence)


def write_dataset_files(plan: StudyPlan, root: Path, experiences: Mapping[str, Mapping[str, pd.DataFrame]]) -> None:
    """Write the files that describe a simulated dataset into ``root``, once every session is written.

    Parameters
    ----------
    plan : StudyPlan
    root : Path
        The dataset's root (or the folder it is built in).
    experiences : mapping
        ``{participant: {"openloop": trials, "closedloop": trials}}`` for every participant: what the
        questionnaire's answers come from.
    """
    preset, seed = plan.preset, plan.seed
    write_tsv(root / "participants.tsv", plan.demographics)
    write_json(root / "participants.json", {
        "participant_id": {"Description": "Participant label"},
        "age": {"Description": "Age at the session", "Units": "year"},
        "sex": {"Description": "Sex", "Levels": {"F": "female", "M": "male"}},
    })
    rows = questionnaire_rows({p: experiences[p] for p in plan.participants},
                              np.random.default_rng(plan.questionnaire_sequence))
    write_questionnaire(rows, root)
    write_json(root / "derivatives" / "simulation" / "dataset_description.json", {
        "Name": f"neuroadapt simulation ground truth ({preset.name} preset, seed {seed})",
        "BIDSVersion": "1.9.0", "DatasetType": "derivative",
        "GeneratedBy": [{"Name": "neuroadapt", "Version": __version__,
                         "Description": "the planted truth: bad channels, artifact sources, conflict "
                                        "source, every event's conflict level, corrupted recordings"}],
    })
    with atomic_path(root / "data_manifest.yaml") as tmp:
        tmp.write_text(f"# Simulated by `neuroadapt simulate --preset {preset.name} --seed {seed}`.\n"
                       + yaml.safe_dump(dataset_manifest(preset, seed), sort_keys=False))
    with atomic_path(root / ".bidsignore") as tmp:
        tmp.write_text("".join(f"{pattern}\n" for pattern in BIDS_IGNORE))
