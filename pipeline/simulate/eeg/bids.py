"""Write a simulated recording as BIDS (BrainVision via mne-bids) with its ground truth beside it."""

from __future__ import annotations

import io
import logging
import tempfile
import zipfile
from collections.abc import Iterator
from contextlib import contextmanager
from os import PathLike
from pathlib import Path

import mne
import numpy as np
from mne_bids import BIDSPath, write_raw_bids

from pipeline.io.atomic import atomic_path, write_json
from pipeline.markers import SIGMA_ROLES, TRIAL_END, TRIAL_START

logger = logging.getLogger(__name__)

#: Marker codes in the ``.vmrk`` and ``events.tsv`` (fixed so files do not depend on which labels occur).
EVENT_ID: dict[str, int] = {TRIAL_START: 1, TRIAL_END: 2, **dict(zip(SIGMA_ROLES, (11, 12, 13, 14), strict=True))}

#: Folder of the ground truth under the BIDS root.
TRUTH_FOLDER = Path("derivatives") / "simulation"

#: Timestamp stored for every member of the sources archive (keeps the file reproducible).
_ZIP_DATE = (2024, 1, 1, 0, 0, 0)


def truth_paths(bids_root: str | PathLike, subject: str, task: str, acquisition: str) -> tuple[Path, Path]:
    """Paths of a recording's ``…_truth.json`` and ``…_sources.npz``."""
    folder = Path(bids_root) / TRUTH_FOLDER / f"sub-{subject}"
    base = f"sub-{subject}_task-{task}_acq-{acquisition}"
    return folder / f"{base}_truth.json", folder / f"{base}_sources.npz"


def save_sources(path: str | PathLike, sources: dict[str, np.ndarray]) -> None:
    """Write time courses as an ``.npz`` archive, atomically and byte-reproducibly.

    ``numpy.savez`` stamps members with the current time; this writes the same
    format (readable with :func:`numpy.load`) with a fixed timestamp.
    """
    with atomic_path(path) as tmp, zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as zf:
        for name, values in sources.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.asarray(values, dtype=np.float32), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            zf.writestr(info, buffer.getvalue(), compresslevel=1)


#: Samples compared at once by :func:`single_precision_on_disk` (bounds its memory).
_CHECK_BLOCK = 2**20


@contextmanager
def single_precision_on_disk(raw: mne.io.RawArray, folder: str | PathLike) -> Iterator[mne.io.BaseRaw]:
    """The recording as a single-precision FIF in a temporary folder under ``folder``, read back unloaded.

    Writing a recording that is in memory costs mne-bids four copies of its samples at once (its own copy
    of the recording, the samples in V, in µV, as float32); from a recording on disk it loads them once.
    The simulator's samples are float32 values (it computes in single precision), so a single-precision
    FIF holds them exactly, and the BrainVision file written from it has the same bytes. The FIF keeps
    positions in single precision, so the recording's montage is set again from ``raw``.

    The caller drops its own reference to ``raw`` inside the block, so that the recording in memory is
    freed before mne-bids loads the one on disk (this generator keeps none).

    Raises
    ------
    ValueError
        If a sample is not a float32 value (single precision would round it).
    """
    step = max(1, _CHECK_BLOCK // len(raw.ch_names))
    for start in range(0, raw.n_times, step):
        block = raw.get_data(start=start, stop=start + step)
        if not np.array_equal(block, block.astype(np.float32)):
            raise ValueError("the recording's samples are not float32 values; a single-precision copy would "
                             "round them")
    montage = raw.get_montage()
    with tempfile.TemporaryDirectory(dir=folder, prefix=".staged-") as tmp:
        path = Path(tmp) / "recording_raw.fif"
        raw.save(path, fmt="single", verbose="error")
        del raw
        staged = mne.io.read_raw_fif(path, preload=False, verbose="error")
        staged.set_montage(montage, verbose="error")
        yield staged


def write_recording(raw: mne.io.BaseRaw, truth: dict, sources: dict[str, np.ndarray], bids_root: str | PathLike,
                    subject: str, task: str, acquisition: str) -> dict[str, Path]:
    """Write a recording into a BIDS dataset and its ground truth into ``derivatives/simulation``.

    The EEG goes through :func:`mne_bids.write_raw_bids` as BrainVision
    (``.vhdr``/``.vmrk``/``.eeg``, float32 µV) with ``events.tsv`` and
    ``channels.tsv``. Planted bad channels are not marked bad there: finding
    them is the pipeline's job.

    Parameters
    ----------
    raw : mne.io.BaseRaw
        The recording from :func:`~pipeline.simulate.eeg.recording.simulate_recording`.
    truth : dict
        Its ground truth; ``subject``, ``task``, ``acquisition`` and
        ``sources_file`` are filled in here.
    sources : dict of str to ndarray
        Its planted time courses.
    bids_root : path-like
        Root of the BIDS dataset.
    subject, task, acquisition : str
        BIDS entities, e.g. ``'01'``, ``'singularity'``, ``'openloop'``.

    Returns
    -------
    paths : dict of str to Path
        ``eeg`` (the ``.vhdr``), ``truth`` and ``sources``.
    """
    eeg_path = write_bids_eeg(raw, bids_root, subject, task, acquisition)
    truth_path, sources_path = truth_paths(bids_root, subject, task, acquisition)
    save_sources(sources_path, sources)
    write_json(truth_path, {**truth, "subject": subject, "task": task, "acquisition": acquisition,
                            "sources_file": sources_path.name})
    return {"eeg": eeg_path, "truth": truth_path, "sources": sources_path}


def write_bids_eeg(raw: mne.io.BaseRaw, bids_root: str | PathLike, subject: str, task: str,
                   acquisition: str) -> Path:
    """Write a recording into a BIDS dataset as BrainVision, its markers coded by :data:`EVENT_ID`.

    Parameters
    ----------
    raw : mne.io.BaseRaw
        The recording (V), markers as annotations.
    bids_root : path-like
        Root of the BIDS dataset.
    subject, task, acquisition : str
        BIDS entities.

    Returns
    -------
    Path
        The ``.vhdr``.

    Raises
    ------
    ValueError
        If a marker's label has no code in :data:`EVENT_ID`.
    """
    bids_path = BIDSPath(subject=subject, task=task, acquisition=acquisition, datatype="eeg", suffix="eeg",
                         extension=".vhdr", root=bids_root)
    present = set(raw.annotations.description)
    event_id = {label: code for label, code in EVENT_ID.items() if label in present} or None
    unknown = present - set(EVENT_ID)
    if unknown:
        raise ValueError(f"markers without a code: {sorted(unknown)}")
    write_raw_bids(raw, bids_path, format="BrainVision", allow_preload=True, overwrite=True, event_id=event_id,
                   verbose=False)
    logger.info("wrote %s", bids_path.fpath)
    return Path(bids_path.fpath)
