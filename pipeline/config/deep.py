"""``check-manifest --deep``: open every listed file and say what will fail before anything runs.

:func:`deep_problems` reads each included participant's recordings with the
pipeline's own readers (:func:`pipeline.io.eeg.read_raw` without preloading,
:func:`pipeline.io.robot.read_robot_log`), so a damaged file is reported with the
message its stage would give, and then checks what the stages will ask of it: a
rate the chain accepts, the analysis channel, enough EEG channels and seconds,
the σ-threshold markers and a robot log with state and markers for a task recording.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from pathlib import Path

from pipeline.config.model import TASK_ROLES, Manifest, Recording
from pipeline.errors import InputError
from pipeline.parameters import Parameters

logger = logging.getLogger(__name__)


def _eeg_problems(path: Path, role: str, params: Parameters) -> Iterator[str]:
    import mne

    from pipeline.io.eeg import read_raw
    from pipeline.preprocess.chain import minimum_duration_s
    from pipeline.preprocess.epochs import SIGMA_MARKERS

    try:
        raw = read_raw(path, preload=False)
    except InputError as err:
        yield str(err)
        return
    sfreq, n_eeg = raw.info["sfreq"], len(mne.pick_types(raw.info, eeg=True, exclude=()))
    if sfreq < params.resample.min_sfreq:
        yield (f"{path}: sampled at {sfreq:g} Hz, below the lowest rate the chain accepts "
               f"(parameters.resample.min_sfreq {params.resample.min_sfreq:g} Hz)")
    if n_eeg < params.bad_channels.min_channels:
        yield (f"{path}: {n_eeg} EEG channels on the montage, fewer than the "
               f"{params.bad_channels.min_channels} the bad-channel detection needs")
    if params.channel not in raw.ch_names:
        yield f"{path}: has no channel {params.channel} (parameters.channel), which the per-channel analysis reads"
    duration, needed = raw.n_times / sfreq, minimum_duration_s(params)
    if duration < needed:
        yield (f"{path}: {duration:.1f} s long, shorter than the {needed:g} s the cleaning chain needs "
               "(one bad-channel correlation window, two ADJUST epochs)")
    if role in TASK_ROLES and not set(raw.annotations.description) & set(SIGMA_MARKERS):
        seen = sorted(set(raw.annotations.description))
        yield (f"{path}: no σ-threshold markers {list(SIGMA_MARKERS)}, which the epochs are cut after "
               f"(found {seen[:8]}{' …' if len(seen) > 8 else ''})")


def _robot_problems(path: Path) -> Iterator[str]:
    from pipeline.io.robot import MARKERS_TOPIC, STATE_TOPIC, read_robot_log

    try:
        log = read_robot_log(path)
    except InputError as err:
        yield str(err)
        return
    for topic, table in ((STATE_TOPIC, log.state), (MARKERS_TOPIC, log.markers)):
        if table.empty:
            yield f"{path}: no messages on the topic {topic}, which the behaviour and epochs stages read"


def _recording_problems(recording: Recording, params: Parameters) -> Iterator[tuple[str, str]]:
    """``(file kind, message)`` for each problem of one recording's files."""
    if recording.eeg is not None:
        yield from (("eeg", message) for message in _eeg_problems(recording.eeg, recording.role, params))
    if recording.robot is not None:
        yield from (("robot", message) for message in _robot_problems(recording.robot))
    elif recording.role in TASK_ROLES and recording.eeg is not None:
        yield "eeg", (f"{recording.eeg}: a task recording without a robot log: its markers cannot be aligned "
                      "and the epochs stage will fail (give robot: …)")


def deep_problems(manifest: Manifest) -> list[str]:
    """Open every file of the included participants' recordings; list what the stages will refuse.

    Parameters
    ----------
    manifest : Manifest
        A manifest :func:`~pipeline.config.check.load_manifest` accepted.

    Returns
    -------
    list of str
        ``key.path (line N): file: problem``, one per problem, in manifest order; empty when
        every file will be read. A simulated dataset's recordings still to be generated are
        not judged.
    """
    problems = []
    to_generate = set(manifest.missing_files()) if manifest.simulate is not None else set()
    for participant, recording in manifest.recordings():
        if {recording.eeg, recording.robot} & to_generate:  # the simulator will write them
            continue
        for kind, message in _recording_problems(recording, manifest.parameters):
            keypath, line = manifest.sources.get((participant.id, recording.role, kind),
                                                 (f"sub-{participant.id} {recording.role}.{kind}", None))
            problems.append(f"{keypath} (line {line}): {message}" if line else f"{keypath}: {message}")
        logger.info("checked sub-%s %s", participant.id, recording.role)
    return problems
