"""Import: read a recording in its own format and store it as FIF with a record of what was read.

The first stage of the chain. Everything after it reads the FIF, so the
format-specific reading (``pipeline.io.eeg.read_raw``: montage, markers as
annotations) happens once, and the record pins down exactly which input file
the derivatives came from (its SHA-256) and what it held.
"""

from __future__ import annotations

import hashlib
import logging
from collections import Counter
from os import PathLike
from pathlib import Path
from typing import Any

import mne

from pipeline import __version__
from pipeline.errors import InputError
from pipeline.io.atomic import atomic_path, write_json
from pipeline.io.eeg import read_raw, recording_format
from pipeline.io.xdf import BOUNDARY_LABELS
from pipeline.markers import MarkerMapping, map_annotations, role_counts

logger = logging.getLogger(__name__)

#: Bytes read at a time when computing checksums.
_CHUNK = 1 << 20


def sha256_file(path: str | PathLike) -> str:
    """The SHA-256 checksum of a file, as hex digits."""
    digest = hashlib.sha256()
    with open(path, "rb") as stream:
        while chunk := stream.read(_CHUNK):
            digest.update(chunk)
    return digest.hexdigest()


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


def run_import(source: str | PathLike, fif_out: str | PathLike, record_out: str | PathLike, *,
               markers: MarkerMapping | None = None) -> dict[str, Any]:
    """Read ``source`` and write it as FIF, with a JSON record beside it.

    Parameters
    ----------
    source : path-like
        An EEG recording in any format ``pipeline.io.eeg.read_raw`` reads. Opened read-only.
    fif_out : path-like
        The FIF to write (``…_desc-import_eeg.fif``), in 32-bit floats (MNE's default: 24 bits
        of precision, as many as the finest EEG amplifier's converter).
    record_out : path-like
        The JSON record to write (``…_desc-import_record.json``): the source path and the
        SHA-256 of it and of any data file it refers to, channels, sampling rate, number of
        samples, the markers (count and labels, after the mapping), the count of each marker role
        (``marker_roles``), the mapping (``marker_mapping``) and the software versions.
    markers : MarkerMapping | None
        The lab's marker labels (``Recording.markers``): the FIF's annotations carry the roles
        instead (:func:`pipeline.markers.map_annotations`), so every later stage reads them.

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
    raw = read_raw(source)
    try:
        n_mapped = map_annotations(raw, markers)
    except ValueError as err:
        raise InputError(source, f"{err} (markers:)") from None
    if n_mapped:
        logger.info("%s: %d markers relabelled with their roles", source, n_mapped)
    data_files = [Path(name).resolve() for name in raw.filenames if name is not None]
    record = {
        "source": {"path": str(source), "format": recording_format(source), "sha256": sha256_file(source)},
        # A header format (BrainVision) keeps its samples in other files: checksum those too.
        "data_files": [{"path": str(path), "sha256": sha256_file(path)} for path in data_files if path != source],
        **describe_raw(raw),
        "marker_roles": role_counts(raw.annotations, None),
        "marker_mapping": None if markers is None else markers.as_dict(),
        "output": str(Path(fif_out).resolve()),
        "software": {"neuroadapt": __version__, "mne": mne.__version__},
    }
    with atomic_path(fif_out) as tmp:
        raw.save(tmp, overwrite=True, verbose="warning")
    write_json(record_out, record)
    logger.info("imported %s: %d channels, %d samples at %g Hz, %d markers", source, record["n_channels"],
                record["n_samples"], record["sfreq"], record["n_markers"])
    return record
