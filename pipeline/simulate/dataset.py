"""Whole simulated studies: the ``quick`` and ``paper`` presets of ``neuroadapt simulate``.

A simulated participant goes through the study's session (DESIGN §4): an
eyes-open and an eyes-closed baseline, then the open-loop condition (σ̄0 and
σ̄1 drawn per trial) and the closed-loop condition (σ̄0 = 0.25, the CC-DDPG
agent sets σ̄1 from the DeepConvNet's reading of each trial's EEG). Every
recording shares one LSL-like clock; the EEG starts a little before and ends a
little after the robot log of its condition, as a lab's recordings do.

The dataset is written the way a lab would keep it (DESIGN §3): BIDS with
BrainVision EEG and markers, the MCAP robot logs in ``beh/``,
``participants.tsv``, ``phenotype/questionnaire.tsv``, and the ground truth in
``derivatives/simulation``. The DeepConvNet is trained once per preset and
seed on a separate simulated "earlier study" and cached beside the dataset
(:func:`conflict_net_path`), so the workflow treats its weights as an output.
"""

from __future__ import annotations

import logging
import os
import shutil
import tempfile
from dataclasses import asdict, replace
from pathlib import Path

import numpy as np
import pandas as pd
import yaml
from tqdm import tqdm

from pipeline import __version__
from pipeline.channels import CH_NAMES_32
from pipeline.errors import InputError
from pipeline.io.atomic import atomic_path, current_umask, write_json, write_tsv
from pipeline.io.robot import write_robot_log
from pipeline.simulate.agent import CCDDPGPolicy
from pipeline.simulate.closed_loop import make_closed_loop_hook
from pipeline.simulate.conflict_net import ConflictClassifier, load_conflict_net
from pipeline.simulate.eeg import EEGTraits, simulate_recording, write_recording
from pipeline.simulate.operator import OperatorTraits
from pipeline.simulate.policy import OpenLoopPolicy
from pipeline.simulate.presets import PRESETS, Preset, conflict_net_path
from pipeline.simulate.pretraining import PretrainingParams, run_pretraining
from pipeline.simulate.questionnaire import questionnaire_rows, write_questionnaire
from pipeline.simulate.session import ConditionResult, simulate_condition

logger = logging.getLogger(__name__)

ROLES = ("eyesopen", "eyesclosed", "openloop", "closedloop")
"""Recording roles, in the order of the session."""

_TASKS = {"eyesopen": "rest", "eyesclosed": "rest", "openloop": "singularity", "closedloop": "singularity"}


SESSION_CLOCK_START_S = 5000.0
"""LSL clock (s) at the start of the first baseline; LSL clocks count from the host's boot."""
GAP_S = 30.0
"""Time between two recordings of a session (instructions, cap check), s."""
EEG_MARGIN_S = 3.0
"""The EEG of a condition starts this long before its robot log and stops this long after it, s."""


def participant_ids(preset: Preset) -> list[str]:
    """The participants' BIDS labels, ``01`` … ``NN``."""
    return [f"{index + 1:02d}" for index in range(preset.n_participants)]


def recording_paths(participant: str) -> dict[str, dict[str, str]]:
    """Each role's files relative to the dataset root (DESIGN §3)."""
    paths: dict[str, dict[str, str]] = {}
    for role in ROLES:
        base = f"sub-{participant}_task-{_TASKS[role]}_acq-{role}"
        paths[role] = {"eeg": f"sub-{participant}/eeg/{base}_eeg.vhdr"}
        if _TASKS[role] == "singularity":
            paths[role]["robot"] = f"sub-{participant}/beh/{base}_robot.mcap"
    return paths


def dataset_manifest(preset: Preset, seed: int) -> dict:
    """The ``data_manifest.yaml`` of a simulated dataset, as a mapping (paths relative to its root)."""
    return {
        "dataset": {"root": ".", "derivatives": "derivatives"},
        "simulate": {"preset": preset.name, "seed": seed},
        "participants": [{"id": p, "recordings": recording_paths(p)} for p in participant_ids(preset)],
        "questionnaire": "phenotype/questionnaire.tsv",
    }


def train_or_load_conflict_net(path: str | os.PathLike, preset: Preset, seed: int) -> ConflictClassifier:
    """Load the cached DeepConvNet, or train it on a simulated earlier study and cache it.

    Parameters
    ----------
    path : path-like
        The cache (:func:`~pipeline.simulate.presets.conflict_net_path`); the
        training report (held-out balanced accuracy) is in the JSON beside it.
    preset : Preset
        Sets the size of the earlier study.
    seed : int
        The earlier study's seed (its own stream, apart from the participants').
    """
    path = Path(path)
    if path.exists():
        return load_conflict_net(path)
    classifier = run_pretraining(path, seed=seed, params=PretrainingParams(
        n_participants=preset.pretraining_participants, n_per_class=preset.pretraining_per_class))
    logger.info("conflict classifier: held-out balanced accuracy %.3f", classifier.report["test_balanced_accuracy"])
    return classifier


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


def _condition_events(result: ConditionResult) -> pd.DataFrame:
    """The EEG generator's events: the σ-threshold events plus the trials' start and end markers."""
    trials = result.trials
    bounds = pd.concat([
        pd.DataFrame({"t": trials["t_start"], "label": "trial_start", "trial": trials["trial"]}),
        pd.DataFrame({"t": trials["t_end"], "label": "trial_end", "trial": trials["trial"]}),
    ])
    bounds["conflict"] = None
    bounds["prediction_error"] = np.nan
    return pd.concat([result.events, bounds], ignore_index=True).sort_values("t", kind="stable")


def _write_condition(result: ConditionResult, role: str, participant: str, root: Path, eeg_traits: EEGTraits,
                     rng: np.random.Generator, corrupted: bool) -> None:
    """Write a condition's robot log and its EEG (margins on both sides) into the dataset."""
    paths = recording_paths(participant)[role]
    write_robot_log(root / paths["robot"], result.log)
    t_first, t_last = float(result.log.state["t"].iloc[0]), float(result.log.state["t"].iloc[-1])
    raw, truth, sources = simulate_recording(
        "task", duration_s=t_last - t_first + 2 * EEG_MARGIN_S, events=_condition_events(result),
        traits=eeg_traits, rng=rng, corrupted=corrupted, t0_robot=t_first - EEG_MARGIN_S)
    write_recording(raw, truth, sources, root, participant, _TASKS[role], role)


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


def _eeg_traits(rng: np.random.Generator, faults: dict[str, bool]) -> EEGTraits:
    """A participant's EEG traits, with the cap faults the preset fixes (a channel of its own for each)."""
    traits = EEGTraits.draw(rng)
    channels = [name for name in CH_NAMES_32 if name not in (traits.flat_channel, traits.noisy_channel)]
    flat, noisy = traits.flat_channel, traits.noisy_channel
    if "flat" in faults:
        flat = (flat or str(rng.choice(channels))) if faults["flat"] else None
    if "noisy" in faults:
        noisy = (noisy or str(rng.choice([c for c in channels if c != flat]))) if faults["noisy"] else None
    return replace(traits, flat_channel=flat, noisy_channel=noisy)


def _simulate_participant(participant: str, preset: Preset, root: Path, classifier: ConflictClassifier,
                          seed_sequence: np.random.SeedSequence, corrupted: bool,
                          faults: dict[str, bool]) -> dict[str, pd.DataFrame]:
    """Simulate and write one participant's session; return their trials per condition."""
    streams = [np.random.default_rng(s) for s in seed_sequence.spawn(8)]
    operator_rng, eeg_traits_rng, rest_rng, open_rng, closed_rng, agent_rng, epoch_rng, eeg_rng = streams
    traits = OperatorTraits.draw(operator_rng)
    eeg_traits = _eeg_traits(eeg_traits_rng, faults)
    clock = SESSION_CLOCK_START_S
    for role, kind in (("eyesopen", "eyesopen"), ("eyesclosed", "eyesclosed")):
        raw, truth, sources = simulate_recording(kind, duration_s=preset.baseline_s, traits=eeg_traits,
                                                 rng=rest_rng, t0_robot=clock)
        write_recording(raw, truth, sources, root, participant, _TASKS[role], role)
        clock += preset.baseline_s + GAP_S
    metadata = {"participant": participant, "preset": preset.name}
    opened = simulate_condition(OpenLoopPolicy(open_rng), traits, duration_s=preset.openloop_s, rng=open_rng,
                                t0=clock, metadata={**metadata, "condition": "openloop"})
    _write_condition(opened, "openloop", participant, root, eeg_traits, eeg_rng, corrupted)
    clock = float(opened.log.state["t"].iloc[-1]) + GAP_S
    closed = simulate_condition(CCDDPGPolicy(agent_rng), traits, n_trials=preset.closedloop_trials, rng=closed_rng,
                                t0=clock, trial_hook=make_closed_loop_hook(classifier, eeg_traits, epoch_rng),
                                metadata={**metadata, "condition": "closedloop"})
    _write_condition(closed, "closedloop", participant, root, eeg_traits, eeg_rng, corrupted)
    truth = {"participant": participant, "corrupted": corrupted, "operator_traits": asdict(traits),
             "eeg_traits": asdict(eeg_traits)}
    write_json(root / "derivatives" / "simulation" / f"sub-{participant}" / f"sub-{participant}_traits.json", truth)
    return {"openloop": opened.trials, "closedloop": closed.trials}


def _prepare_output(out: Path) -> Path:
    """A fresh folder beside ``out`` to build the dataset in (``out`` may hold only empty folders)."""
    if out.exists():
        files = [p for p in out.rglob("*") if not p.is_dir()]
        if files:
            raise InputError(out, f"already holds {len(files)} file(s); remove it or choose another folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.partial-"))


def simulate_dataset(preset: str, out: str | os.PathLike, *, seed: int = 42,
                     conflict_net: str | os.PathLike | None = None) -> Path:
    """Simulate a whole study and write it as a BIDS dataset with its manifest.

    The dataset is built in a temporary folder beside ``out`` and moved into
    place when complete, so an interrupted run leaves no half dataset.

    Parameters
    ----------
    preset : {'quick', 'paper'}
        The study's size (:data:`PRESETS`).
    out : path-like
        The dataset's root; must not exist or hold only empty folders.
    seed : int
        Same seed, byte-identical dataset.
    conflict_net : path-like | None
        The DeepConvNet cache; default :func:`conflict_net_path`. Trained and
        cached when missing.

    Returns
    -------
    Path
        The dataset's ``data_manifest.yaml``.
    """
    if preset not in PRESETS:
        raise InputError(None, f"unknown preset {preset!r}; choose one of {sorted(PRESETS)}")
    spec = PRESETS[preset]
    out = Path(out).resolve()
    classifier = train_or_load_conflict_net(conflict_net or conflict_net_path(out, preset, seed), spec, seed)
    work = _prepare_output(out)
    try:
        root_sequence = np.random.SeedSequence(seed)
        demographics_sequence, corrupted_sequence, questionnaire_sequence, faults_sequence, *participant_sequences = (
            root_sequence.spawn(4 + spec.n_participants))
        demographics = _demographics(spec, np.random.default_rng(demographics_sequence))
        ids = participant_ids(spec)
        corrupted = set(np.random.default_rng(corrupted_sequence).choice(ids, spec.n_corrupted, replace=False))
        faults = _cap_faults(spec, np.random.default_rng(faults_sequence))
        experiences = {}
        for participant, sequence in tqdm(list(zip(ids, participant_sequences)), desc=f"simulating {preset}",
                                          unit="participant", disable=None):
            experiences[participant] = _simulate_participant(participant, spec, work, classifier, sequence,
                                                             participant in corrupted, faults[participant])
        write_tsv(work / "participants.tsv", demographics)
        write_json(work / "participants.json", {
            "participant_id": {"Description": "Participant label"},
            "age": {"Description": "Age at the session", "Units": "year"},
            "sex": {"Description": "Sex", "Levels": {"F": "female", "M": "male"}},
        })
        rows = questionnaire_rows(experiences, np.random.default_rng(questionnaire_sequence))
        write_questionnaire(rows, work)
        write_json(work / "derivatives" / "simulation" / "dataset_description.json", {
            "Name": f"neuroadapt simulation ground truth ({preset} preset, seed {seed})",
            "BIDSVersion": "1.9.0", "DatasetType": "derivative",
            "GeneratedBy": [{"Name": "neuroadapt", "Version": __version__,
                             "Description": "the planted truth: bad channels, artifact sources, conflict "
                                            "source, every event's conflict level, corrupted recordings"}],
        })
        manifest = work / "data_manifest.yaml"
        with atomic_path(manifest) as tmp:
            tmp.write_text(f"# Simulated by `neuroadapt simulate --preset {preset} --seed {seed}`.\n"
                           + yaml.safe_dump(dataset_manifest(spec, seed), sort_keys=False))
        work.chmod(0o777 & ~current_umask())  # mkdtemp made it private
        if out.exists():
            shutil.rmtree(out)
        os.replace(work, out)
    finally:
        if work.exists():
            shutil.rmtree(work)
    logger.info("simulated the %s preset into %s", preset, out)
    return out / "data_manifest.yaml"
