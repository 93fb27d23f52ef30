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
import multiprocessing
import multiprocessing.connection
import os
import shlex
import shutil
import tempfile
import threading
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, TypeVar

import mne
import numpy as np
import pandas as pd
import torch
import yaml
from tqdm import tqdm

from pipeline import __version__
from pipeline.channels import CH_NAMES_32
from pipeline.errors import InputError
from pipeline.io.atomic import atomic_path, current_umask, write_json, write_tsv
from pipeline.io.robot import write_robot_log
from pipeline.naming import DEFAULT_TASKS, WORKFLOW_FOLDERS
from pipeline.simulate.agent import CCDDPGPolicy
from pipeline.simulate.closed_loop import make_closed_loop_hook
from pipeline.simulate.conflict_net import ConflictClassifier, load_conflict_net
from pipeline.simulate.eeg import EEGTraits, simulate_recording, write_recording
from pipeline.simulate.eeg.bids import single_precision_on_disk
from pipeline.simulate.operator import OperatorTraits
from pipeline.simulate.policy import OpenLoopPolicy
from pipeline.simulate.presets import PRESETS, Preset, conflict_net_path
from pipeline.simulate.pretraining import PretrainingParams, run_pretraining
from pipeline.simulate.questionnaire import questionnaire_rows, write_questionnaire
from pipeline.simulate.session import ConditionResult, simulate_condition
from pipeline.threads import single_threaded_numerics

logger = logging.getLogger(__name__)

_T = TypeVar("_T")

ROLES = ("eyesopen", "eyesclosed", "openloop", "closedloop")
"""Recording roles, in the order of the session."""

_TASKS = DEFAULT_TASKS


SESSION_CLOCK_START_S = 5000.0
"""LSL clock (s) at the start of the first baseline; LSL clocks count from the host's boot."""
GAP_S = 30.0
"""Time between two recordings of a session (instructions, cap check), s."""
EEG_MARGIN_S = 3.0
"""The EEG of a condition starts this long before its robot log and stops this long after it, s."""

BIDS_IGNORE = ("data_manifest.yaml", "*_robot.mcap")
"""The dataset's ``.bidsignore``: what BIDS has no place for (the workflow's manifest, the robot logs,
rosbag-style MCAP files of no BIDS datatype), so the BIDS validator passes the rest."""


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
    _write_eeg(simulate_recording("task", duration_s=t_last - t_first + 2 * EEG_MARGIN_S,
                                  events=_condition_events(result), traits=eeg_traits, rng=rng, corrupted=corrupted,
                                  t0_robot=t_first - EEG_MARGIN_S),
               root, participant, role)


def _write_eeg(simulated: tuple[mne.io.RawArray, dict, dict[str, np.ndarray]], root: Path, participant: str,
               role: str) -> None:
    """Write a recording from :func:`simulate_recording` into the dataset, by way of a copy on disk
    (:func:`single_precision_on_disk`): the recording in memory is freed before mne-bids converts it."""
    raw, truth, sources = simulated
    del simulated
    with single_precision_on_disk(raw, root) as staged:
        del raw
        write_recording(staged, truth, sources, root, participant, _TASKS[role], role)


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
        _write_eeg(simulate_recording(kind, duration_s=preset.baseline_s, traits=eeg_traits, rng=rest_rng,
                                      t0_robot=clock),
                   root, participant, role)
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


def _in_the_way(out: Path) -> InputError | None:
    """Why ``out`` cannot take a simulated dataset, saying who wrote the files in it; None when it holds none.

    Files are the workflow's when they lie in one of its folders (:data:`pipeline.naming.WORKFLOW_FOLDERS`,
    whose log and benchmark folders name the jobs), an earlier simulation's when ``out`` holds the
    manifest a simulation writes; removing the folder is advised only when they are all one of these.
    """
    files = [path.relative_to(out).parts for path in sorted(out.rglob("*")) if not path.is_dir()] if out.exists() else []
    if not files:
        return None
    manifest = out / "data_manifest.yaml"
    header = manifest.read_text(encoding="utf-8", errors="replace").partition("\n")[0] if manifest.is_file() else ""
    simulated = header.startswith("# Simulated by")
    workflow = {parts for parts in files if set(parts[:-1]) & set(WORKFLOW_FOLDERS.values())}
    jobs = sorted({parts[i + 1] for parts in workflow for i, folder in enumerate(parts[:-2])
                   if folder in (WORKFLOW_FOLDERS["log"], WORKFLOW_FOLDERS["benchmark"])})
    others = [parts for parts in files if parts not in workflow]
    found = []
    if others:
        found.append(f"{len(others)} of a dataset simulated earlier ({header.removeprefix('# Simulated by').strip(' .')})"
                     if simulated else f"{len(others)} other(s), e.g. {Path(*others[0])}")
    if workflow:
        found.append(f"{len(workflow)} of the workflow's outputs" + (f" (from its jobs {', '.join(jobs)})" if jobs else ""))
    advice = (f"remove the folder (rm -r {shlex.quote(str(out))}) and run again, or simulate into another folder"
              if simulated or not others else "simulate into another folder (this one holds files neither the "
                                               "simulator nor the workflow wrote)")
    return InputError(out, f"already holds {len(files)} file(s): {'; '.join(found)}. The simulator writes its "
                           f"dataset folder whole: {advice}")


def _prepare_output(out: Path) -> Path:
    """A fresh folder beside ``out`` to build the dataset in (``out`` may hold only empty folders).

    Raises
    ------
    InputError
        When ``out`` holds any file (:func:`_in_the_way`).
    """
    refusal = _in_the_way(out)
    if refusal is not None:
        raise refusal
    out.parent.mkdir(parents=True, exist_ok=True)
    return Path(tempfile.mkdtemp(dir=out.parent, prefix=f".{out.name}.partial-"))


@dataclass(frozen=True)
class _ParticipantJob:
    """What a participant's simulation needs besides the classifier (sent to a worker as it is)."""

    participant: str
    preset: Preset
    stage: Path
    seed_sequence: np.random.SeedSequence
    corrupted: bool
    faults: dict[str, bool]

    def run(self, classifier: ConflictClassifier) -> dict[str, pd.DataFrame]:
        """Simulate the participant into their own folder, ``stage``."""
        self.stage.mkdir()
        return _simulate_participant(self.participant, self.preset, self.stage, classifier, self.seed_sequence,
                                     self.corrupted, self.faults)


def _merge_stage(stage: Path, root: Path) -> None:
    """Move a participant's folder into the dataset: folders merge; a file ``root`` already has stays.

    The only files two participants both write are those mne-bids keeps at
    the BIDS root (``README``, ``dataset_description.json``, the same for
    every recording, and ``participants.tsv``/``.json``, rewritten from the
    demographics afterwards); merged in participant order, the first one's
    are kept, as when one process writes every participant into one folder.
    """
    for entry in sorted(stage.iterdir()):
        target = root / entry.name
        if not target.exists():
            os.replace(entry, target)
        elif entry.is_dir() and target.is_dir():
            _merge_stage(entry, target)


_worker_classifier: ConflictClassifier | None = None
"""The DeepConvNet of a worker process, loaded once by :func:`_init_worker`."""


def _exit_with_parent() -> None:
    """End this worker as soon as its parent process is gone, however it ended (even SIGKILL)."""
    multiprocessing.connection.wait([multiprocessing.parent_process().sentinel])
    os._exit(1)


def _init_worker(conflict_net: str, log_level: int) -> None:
    """Set up a worker: one BLAS and torch thread, the classifier from its cache, the parent's log level."""
    global _worker_classifier
    threading.Thread(target=_exit_with_parent, name="exit-with-parent", daemon=True).start()
    single_threaded_numerics()
    torch.set_num_threads(1)
    logging.basicConfig(level=log_level, format="%(levelname)s %(name)s [%(processName)s]: %(message)s")
    _worker_classifier = load_conflict_net(conflict_net)


def _run_in_worker(job: _ParticipantJob) -> dict[str, pd.DataFrame]:
    """:meth:`_ParticipantJob.run` with the worker's classifier."""
    return job.run(_worker_classifier)


def effective_n_jobs(n_jobs: int) -> int:
    """Worker processes for ``n_jobs``, read as MNE (and joblib) do: -1 all CPUs, -2 all but one, ….

    Raises
    ------
    InputError
        If ``n_jobs`` is 0.
    """
    if n_jobs == 0:
        raise InputError(None, "n_jobs must be a number of processes (1, 2, …) or negative (-1: every CPU)")
    if n_jobs > 0:
        return n_jobs
    cpus = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
    return max(cpus + 1 + n_jobs, 1)


def _run_jobs(jobs: list[_ParticipantJob], classifier: ConflictClassifier, conflict_net: Path,
              n_jobs: int) -> Iterator[tuple[str, dict[str, pd.DataFrame]]]:
    """Each participant's trials, as they finish: in this process when ``n_jobs`` is 1, else in a pool.

    Workers are fresh ``spawn`` processes (torch does not survive a fork), each
    loading the classifier from ``conflict_net``. A failure names the
    participant; the pool is then cancelled and its running jobs waited for,
    so nothing writes into the dataset's folder after this returns or raises.
    """
    if n_jobs == 1:
        for job in jobs:
            yield job.participant, _named(job.participant, job.run, classifier)
        return
    pool = ProcessPoolExecutor(n_jobs, mp_context=multiprocessing.get_context("spawn"), initializer=_init_worker,
                               initargs=(str(conflict_net), logging.getLogger("pipeline").getEffectiveLevel()))
    try:
        futures = {pool.submit(_run_in_worker, job): job.participant for job in jobs}
        for future in as_completed(futures):
            yield futures[future], _named(futures[future], future.result)
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _named(participant: str, func: Callable[..., _T], *args: Any) -> _T:
    """``func(*args)``, any error but an :class:`InputError` (which names its file) raised again naming the participant."""
    try:
        return func(*args)
    except InputError:
        raise
    except Exception as error:
        raise RuntimeError(f"simulating participant {participant} failed: {type(error).__name__}: {error}") from error


def simulate_dataset(preset: str, out: str | os.PathLike, *, seed: int = 42,
                     conflict_net: str | os.PathLike | None = None, n_jobs: int = 1) -> Path:
    """Simulate a whole study and write it as a BIDS dataset with its manifest.

    The dataset is built in a temporary folder beside ``out`` and moved into
    place when complete, so an interrupted run or a failed participant leaves
    no half dataset.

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
    n_jobs : int
        Participants simulated at once, each in a worker process with one
        BLAS and torch thread; -1 uses every CPU (as ``n_jobs`` in MNE). With
        1 (the default) they run one after another in this process. The
        dataset's bytes are the same whatever ``n_jobs`` is.

    Returns
    -------
    Path
        The dataset's ``data_manifest.yaml``.
    """
    if preset not in PRESETS:
        raise InputError(None, f"unknown preset {preset!r}; choose one of {sorted(PRESETS)}")
    spec = PRESETS[preset]
    out = Path(out).resolve()
    n_jobs = min(effective_n_jobs(n_jobs), spec.n_participants)
    conflict_net = Path(conflict_net or conflict_net_path(out, preset, seed)).resolve()
    work = _prepare_output(out)  # before the network's training: a folder in the way is refused at once
    try:
        classifier = train_or_load_conflict_net(conflict_net, spec, seed)
        root_sequence = np.random.SeedSequence(seed)
        demographics_sequence, corrupted_sequence, questionnaire_sequence, faults_sequence, *participant_sequences = (
            root_sequence.spawn(4 + spec.n_participants))
        demographics = _demographics(spec, np.random.default_rng(demographics_sequence))
        ids = participant_ids(spec)
        corrupted = set(np.random.default_rng(corrupted_sequence).choice(ids, spec.n_corrupted, replace=False))
        faults = _cap_faults(spec, np.random.default_rng(faults_sequence))
        jobs = [_ParticipantJob(participant, spec, work / f".sub-{participant}", sequence, participant in corrupted,
                                faults[participant]) for participant, sequence in zip(ids, participant_sequences)]
        finished = {}
        with tqdm(total=len(jobs), desc=f"simulating {preset}", unit="participant", disable=None) as progress:
            for participant, trials in _run_jobs(jobs, classifier, conflict_net, n_jobs):
                finished[participant] = trials
                progress.update()
        for job in jobs:
            _merge_stage(job.stage, work)
            shutil.rmtree(job.stage)
        experiences = {participant: finished[participant] for participant in ids}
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
        with atomic_path(work / ".bidsignore") as tmp:
            tmp.write_text("".join(f"{pattern}\n" for pattern in BIDS_IGNORE))
        work.chmod(0o777 & ~current_umask())  # mkdtemp made it private
        refusal = _in_the_way(out)  # files written meanwhile are not removed
        if refusal is not None:
            raise refusal
        if out.exists():
            shutil.rmtree(out)
        os.replace(work, out)
    finally:
        if work.exists():
            shutil.rmtree(work)
    logger.info("simulated the %s preset into %s", preset, out)
    return out / "data_manifest.yaml"
