"""The simulation as the workflow's jobs: each participant's session in two jobs, then the dataset's files.

``neuroadapt simulate`` writes a dataset whole (:func:`pipeline.simulate.dataset.simulate_dataset`).
The workflow instead simulates each participant in jobs of their own, so that a participant's
recordings are imported and cleaned while the others are still being simulated, and the baselines and
open loops run while the classifier trains (``docs/speed.md``):

1. :func:`run_first_half`: the baselines and the open loop (no classifier), while
   :func:`run_train_conflict_net` trains the classifier;
2. :func:`run_closed_loop`: the closed loop, once the classifier is trained;
3. :func:`run_dataset_files`: after every session, what describes the dataset (participants, the
   questionnaire, the manifest, the ground truth's description).

Each job simulates into a folder of its own in the :func:`~pipeline.simulate.presets.simulation_workspace`
and then moves the participant's files into the dataset, each file whole. The files mne-bids rewrites
for every recording (``sub-XX_scans.tsv``, the dataset's ``README`` and description) are not moved but
kept in the job's record (JSON, in the workspace) and written once: a participant's scans when their
closed loop is in, the dataset's files by the last job. The dataset has the same bytes as
``neuroadapt simulate`` writes (``tests/pipeline/simulate/test_simulate_dataset.py``,
``test_the_workflows_jobs_write_the_same_dataset``).
"""

from __future__ import annotations

import json
import logging
import os
import shutil
import time
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.errors import InputError
from pipeline.io.atomic import atomic_path, write_json
from pipeline.simulate.participant import (FirstHalf, ParticipantPlan, simulate_closed_loop, simulate_first_half,
                                           trial_summary_json)
from pipeline.simulate.presets import closed_loop_record, first_half_record, preset_named, simulation_workspace
from pipeline.simulate.study import plan_study, write_dataset_files
from pipeline.threads import single_threaded_numerics

logger = logging.getLogger(__name__)

#: The files mne-bids writes at a BIDS root with every recording: the same for every participant's, kept
#: from the first participant's first half and written by :func:`run_dataset_files`.
_BIDS_ROOT_FILES = ("README", "dataset_description.json")
#: The root files mne-bids writes that :func:`~pipeline.simulate.study.write_dataset_files` writes anew.
_REWRITTEN_ROOT_FILES = ("participants.tsv", "participants.json")


def _participant_plan(preset: str, seed: int, participant: str) -> ParticipantPlan:
    plan = plan_study(preset_named(preset), seed)
    if participant not in plan.participants:
        raise InputError(None, f"the {preset} preset has no participant {participant!r} "
                               f"(it has {', '.join(plan.participants)})")
    return plan.participants[participant]


def _fresh_stage(root: Path, participant: str, half: str) -> Path:
    """An empty folder of the job's own in the workspace (what an interrupted attempt left is removed)."""
    stage = simulation_workspace(root) / "sessions" / f".sub-{participant}_{half}.partial"
    if stage.exists():
        shutil.rmtree(stage)
    stage.mkdir(parents=True)
    return stage


def _scans_name(participant: str) -> str:
    return f"sub-{participant}_scans.tsv"


def _publish(stage: Path, root: Path, participant: str) -> dict[str, str]:
    """Move a participant's files from ``stage`` into the dataset at ``root``; return what stays behind.

    Returns
    -------
    dict
        The text of the files not moved, by name: the BIDS root's (:data:`_BIDS_ROOT_FILES`) and the
        participant's scans table.

    Raises
    ------
    RuntimeError
        If the stage holds a file this module does not know where to put.
    """
    kept = {name: _text(stage / name) for name in _BIDS_ROOT_FILES}
    scans = stage / f"sub-{participant}" / _scans_name(participant)
    kept[_scans_name(participant)] = _text(scans)
    scans.unlink()
    known = {stage / name for name in (*_BIDS_ROOT_FILES, *_REWRITTEN_ROOT_FILES)}
    own = (stage / f"sub-{participant}", stage / "derivatives" / "simulation" / f"sub-{participant}")
    for path in sorted(stage.rglob("*")):
        if path.is_dir() or path in known:
            continue
        if not any(folder in path.parents for folder in own):
            raise RuntimeError(f"simulating participant {participant} wrote {path.relative_to(stage)}, "
                               "which is not theirs")
        target = root / path.relative_to(stage)
        target.parent.mkdir(parents=True, exist_ok=True)
        os.replace(path, target)
    shutil.rmtree(stage)
    return kept


def _text(path: Path) -> str:
    """A text file's exact characters (no newline translation: written back, it has the same bytes)."""
    return path.read_bytes().decode("utf-8")


def _write_text(path: Path, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(text.encode("utf-8"))


def _merged_scans(*tables: str) -> str:
    """One participant's scans table from those of their halves, rows by file name (as mne-bids keeps it)."""
    header, *_ = tables[0].splitlines(keepends=True)
    rows = [row for table in tables for row in table.splitlines(keepends=True)[1:]]
    return header + "".join(sorted(rows))


def run_first_half(root: str | os.PathLike, preset: str, seed: int, participant: str) -> None:
    """The job of a participant's baselines and open loop: simulate, move into the dataset, record.

    Parameters
    ----------
    root : path-like
        The simulated dataset's root.
    preset, seed
        The study (:func:`~pipeline.simulate.study.plan_study`).
    participant : str
        The participant's label.
    """
    root, started = Path(root), time.perf_counter()
    plan = _participant_plan(preset, seed, participant)
    stage = _fresh_stage(root, participant, "first-half")
    first_half = simulate_first_half(plan, stage)
    kept = _publish(stage, root, participant)
    write_json(first_half_record(root, participant), {"first_half": first_half.to_json(), "kept": kept})
    logger.info("simulated sub-%s's baselines and open loop in %.1f s", participant, time.perf_counter() - started)


def run_train_conflict_net(net: str | os.PathLike, preset: str, seed: int, n_threads: int) -> None:
    """The job that trains the preset's DeepConvNet on its simulated earlier study (or keeps the cached one).

    Parameters
    ----------
    net : path-like
        The weights (:func:`~pipeline.simulate.presets.conflict_net_path`).
    preset, seed
        The study (:func:`~pipeline.simulate.dataset.train_or_load_conflict_net`).
    n_threads : int
        Torch threads for the training (the job's); the earlier study's simulation stays on one.
    """
    from pipeline.simulate.dataset import train_or_load_conflict_net  # here: torch, as in run_closed_loop

    # Snakemake gives a script job's BLAS and OpenMP its thread count: the simulated earlier study's numerics
    # stay on one thread as in every job; the training sets torch's threads itself
    single_threaded_numerics()
    train_or_load_conflict_net(net, preset_named(preset), seed, n_threads=n_threads)


def run_closed_loop(root: str | os.PathLike, preset: str, seed: int, participant: str,
                    conflict_net: str | os.PathLike) -> None:
    """The job of a participant's closed loop, after their first half and the classifier's training.

    Parameters
    ----------
    root : path-like
        The simulated dataset's root.
    preset, seed
        The study (:func:`~pipeline.simulate.study.plan_study`).
    participant : str
        The participant's label.
    conflict_net : path-like
        The trained DeepConvNet.
    """
    import torch  # here: the closed loop is the only job of the simulation that needs torch

    from pipeline.control.conflict_net import load_conflict_net  # torch, as above

    root, started = Path(root), time.perf_counter()
    torch.set_num_threads(1)
    plan = _participant_plan(preset, seed, participant)
    first = json.loads(first_half_record(root, participant).read_text(encoding="utf-8"))
    stage = _fresh_stage(root, participant, "closedloop")
    trials = simulate_closed_loop(plan, stage, load_conflict_net(conflict_net), FirstHalf.from_json(first["first_half"]))
    kept = _publish(stage, root, participant)
    scans = root / f"sub-{participant}" / _scans_name(participant)
    _write_text(scans, _merged_scans(first["kept"][scans.name], kept[scans.name]))
    write_json(closed_loop_record(root, participant), {"closedloop_trials": trial_summary_json(trials)})
    logger.info("simulated sub-%s's closed loop in %.1f s", participant, time.perf_counter() - started)


def run_dataset_files(root: str | os.PathLike, preset: str, seed: int) -> None:
    """The last job of the simulation: the files that describe the dataset, from every participant's records.

    Parameters
    ----------
    root : path-like
        The simulated dataset's root.
    preset, seed
        The study (:func:`~pipeline.simulate.study.plan_study`).
    """
    root = Path(root)
    plan = plan_study(preset_named(preset), seed)
    experiences: dict[str, dict[str, pd.DataFrame]] = {}
    kept: dict[str, str] = {}
    for participant in plan.participants:
        first: dict[str, Any] = json.loads(first_half_record(root, participant).read_text(encoding="utf-8"))
        closed = json.loads(closed_loop_record(root, participant).read_text(encoding="utf-8"))
        experiences[participant] = {"openloop": FirstHalf.from_json(first["first_half"]).openloop_trials,
                                    "closedloop": pd.DataFrame(closed["closedloop_trials"])}
        kept = kept or first["kept"]  # the first participant's, as a dataset written whole keeps
    for name in _BIDS_ROOT_FILES:
        _write_text(root / name, kept[name])
    write_dataset_files(plan, root, experiences)
    logger.info("wrote the %s dataset's description files in %s", preset, root)
