"""Import: read a recording in its own format and record what was read.

The first stage of the chain. Its record pins down exactly which input files
the derivatives came from (their SHA-256) and what they held. No copy of the
recording is made: screening and cleaning read the source recording through
the same reader, :func:`read_recording` (``pipeline.io.eeg.read_raw``:
montage, markers as annotations, then the lab's marker mapping), so each
stage sees what the import recorded.
"""

from __future__ import annotations

import logging
from collections import Counter
from os import PathLike
from pathlib import Path
from typing import Any

import mne
import numpy as np

from pipeline import __version__
from pipeline.errors import InputError
from pipeline.io.atomic import write_json
from pipeline.io.eeg import read_raw, recording_format
from pipeline.io.xdf import BOUNDARY_LABELS
from pipeline.markers import MarkerMapping, map_annotations, role_counts
from pipeline.stage_record import sha256_file

logger = logging.getLogger(__name__)

#: The precision every stage reads a recording's samples at: single, as EEGLAB holds ``EEG.data`` (its
#: default ``option_single``) and as FIF's ``fmt="single"`` stores them (each channel's samples as 32-bit
#: floats in units of its ``cal``), which the stages read when the import still kept a FIF copy. ICA's
#: decomposition moves with input differences of 1e-7: read in double, the quick preset's results move
#: (sub-05's closed-loop conflict component is then labelled a discontinuity by ADJUST).
SAMPLE_DTYPE = np.float32


def describe_raw(raw: mne.io.BaseRaw) -> dict[str, Any]:
    """Channels, sampling rate, length and markers of a recording, as a JSON-ready dict.

    Markers are the annotations except the ``BAD boundary``/``EDGE boundary`` pairs that mark
    gaps (as ``neuroadapt inspect`` counts them); those are counted apart.
    """
    descriptions = list(raw.annotations.description)
    counts = Counter(label for label in descriptions if label not in BOUNDARY_LABELS)
    return {
        "n_channels": len(raw.ch_names),
        "ch_names": list(raw.ch_names),
        "ch_types": raw.get_channel_types(),
        "sfreq": float(raw.info["sfreq"]),
        "n_samples": int(raw.n_times),
        "duration_s": raw.n_times / raw.info["sfreq"],
        "n_markers": sum(counts.values()),
        "marker_labels": sorted(counts),
        "marker_counts": dict(sorted(counts.items())),
        "n_boundary_annotations": sum(label in BOUNDARY_LABELS for label in descriptions),
    }


def read_recording(source: str | PathLike, markers: MarkerMapping | None = None, *,
                   preload: bool = True) -> mne.io.BaseRaw:
    """A recording as every stage of the chain reads it: ``read_raw``, then the lab's marker roles.

    Parameters
    ----------
    source : path-like
        An EEG recording in any format :func:`pipeline.io.eeg.read_raw` reads. Opened read-only.
    markers : MarkerMapping | None
        The lab's marker labels (``Recording.markers``): the annotations carry the roles instead
        (:func:`pipeline.markers.map_annotations`).
    preload : bool
        Whether the samples are read into memory (then at :data:`SAMPLE_DTYPE` precision).

    Raises
    ------
    InputError
        When the recording cannot be read, or a marker matches two roles of the mapping.
    """
    source = Path(source)
    raw = read_raw(source, preload=preload)
    if preload:
        cals = np.array([channel["cal"] for channel in raw.info["chs"]])[:, np.newaxis]
        stored = cals.astype(SAMPLE_DTYPE).astype(np.float64)  # FIF keeps each cal in single precision too
        raw.apply_function(lambda data: (data / cals).astype(SAMPLE_DTYPE) * stored, picks="all",
                           channel_wise=False)
    try:
        n_mapped = map_annotations(raw, markers)
    except ValueError as err:
        raise InputError(source, f"{err} (markers:)") from None
    if n_mapped:
        logger.info("%s: %d markers relabelled with their roles", source, n_mapped)
    return raw


def run_import(source: str | PathLike, record_out: str | PathLike, *,
               markers: MarkerMapping | None = None, raw: mne.io.BaseRaw | None = None) -> dict[str, Any]:
    """Read ``source`` and write a JSON record of what it holds.

    Parameters
    ----------
    source : path-like
        An EEG recording in any format ``pipeline.io.eeg.read_raw`` reads. Opened read-only.
    record_out : path-like
        The JSON record to write (``…_desc-import_eeg.json``): the source path and the
        SHA-256 of it and of any data file it refers to, channels, sampling rate, number of
        samples, the markers (count and labels, after the mapping), the count of each marker role
        (``marker_roles``), the mapping (``marker_mapping``) and the software versions.
    markers : MarkerMapping | None
        The lab's marker labels (``Recording.markers``), as :func:`read_recording` applies them.
    raw : mne.io.BaseRaw | None
        ``source`` as :func:`read_recording` read it with ``markers`` (default: read here).

    Returns
    -------
    dict
        The record.

    Raises
    ------
    InputError
        When the recording cannot be read (raised by the reader, naming the file).
    """
    source = Path(source).resolve()
    if raw is None:
        raw = read_recording(source, markers)
    data_files = [Path(name).resolve() for name in raw.filenames if name is not None]
    record = {
        "source": {"path": str(source), "format": recording_format(source), "sha256": sha256_file(source)},
        # A header format (BrainVision) keeps its samples in other files: checksum those too.
        "data_files": [{"path": str(path), "sha256": sha256_file(path)} for path in data_files if path != source],
        **describe_raw(raw),
        "marker_roles": role_counts(raw.annotations, None),
        "marker_mapping": None if markers is None else markers.as_dict(),
        "software": {"neuroadapt": __version__, "mne": mne.__version__},
    }
    write_json(record_out, record)
    logger.info("imported %s: %d channels, %d samples at %g Hz, %d markers", source, record["n_channels"],
                record["n_samples"], record["sfreq"], record["n_markers"])
    return record
