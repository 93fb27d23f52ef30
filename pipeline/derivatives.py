"""The workflow's outputs as a BIDS derivative dataset: its description, its ``desc-`` labels, its suffixes.

``<derivatives>/neuroadapt/`` is a BIDS derivative dataset (BIDS "Derivatives"):
``dataset_description.json`` (``DatasetType: derivative``, ``GeneratedBy``,
``SourceDatasets``), ``descriptions.tsv`` saying what each ``desc-`` label
means, and per recording ``sub-<id>/<datatype>/<source entities>[_desc-<label>]_<suffix>.<ext>``
(:func:`pipeline.outputs.recording_output`). What BIDS has no place for (the
group tables, the figures, the report) is listed in the dataset's ``.bidsignore``.
The names, suffixes and departures are documented in docs/contracts.md.
"""

from __future__ import annotations

import importlib.metadata
import json
import os
from os import PathLike
from pathlib import Path

import pandas as pd

from pipeline import __version__
from pipeline.io.atomic import atomic_path, write_json
from pipeline.table_schemas import DESCRIPTIONS, write_table

#: The BIDS version the derivative dataset follows.
BIDS_VERSION = "1.10.0"

#: Every ``desc-`` label of the derivative dataset, with what a file carrying it holds.
DESC_LABELS: dict[str, str] = {
    "import": "record of the import: what the source recording holds (channels, rate, markers and their roles) "
              "and the SHA-256 of its files",
    "screen": "record of the screening: whether the recording holds usable EEG, and why not",
    "clean": "the cleaned recording (resampled, band-passed, bad channels interpolated, ASR, ICA with ADJUST's "
             "rejections) and what was derived from it: its ICA, epochs and spectra; the JSON is the cleaning's "
             "QC record",
    "filt": "the recording before ASR: resampled, band-passed, every channel, the bad ones marked",
    "asr": "the recording after Artifact Subspace Reconstruction, the bad channels removed and the rejected "
           "stretches annotated (BAD_ASR_...): what ICA was learned from",
    "score": "record of the scoring of the cleaning against the simulator's ground truth (simulated data only)",
    "epochs": "record of the epoching: the alignment to the robot log, the segment edges, the counts",
    "psd": "record of the spectra stage",
    "behaviour": "record of the behaviour stage (from the robot log)",
    "segments": "force and acceleration per part of the session (the study's thirds), from the robot log",
    "samples": "force and acceleration of every robot-log sample inside the session's span",
}

#: Suffixes BIDS has none for, each used for one kind of file (MNE-Python's file conventions).
CUSTOM_SUFFIXES: dict[str, str] = {
    "ica": "an MNE ICA decomposition (.fif): the cleaning's ICA, its rejected components marked",
    "epo": "MNE epochs (.fif) after the sigma-threshold markers, with their metadata",
    "psd": "spectra per third and channel, before and after the baseline normalisation (.tsv)",
}

#: Where the derivative files depart from BIDS's extensions, by suffix: BIDS's EEG derivatives are
#: EDF/BDF/BrainVision/EEGLAB; the cleaned recording is MNE's FIF (which the later stages read), and
#: the per-sample behaviour table is gzip-compressed (BIDS's beh files are plain .tsv).
EXTENSION_DEPARTURES: dict[str, tuple[str, ...]] = {"eeg": (".fif",), "beh": (".tsv.gz",)}

#: What the derivative dataset's ``.bidsignore`` lists: the group level, which BIDS has no place for.
BIDS_IGNORE: tuple[str, ...] = ("group/", "figures/", "report.html")


def code_url() -> str:
    """Where the code that made the derivatives is: the package's ``Source`` project URL when its
    metadata declares one, else the source tree's ``file://`` URI."""
    try:
        urls = importlib.metadata.metadata("neuroadapt").get_all("Project-URL") or []
    except importlib.metadata.PackageNotFoundError:
        urls = []
    for entry in urls:
        label, _, url = entry.partition(",")
        if label.strip().lower() in ("source", "repository", "homepage"):
            return url.strip()
    return Path(__file__).resolve().parents[1].as_uri()


def dataset_description(folder: str | PathLike, source_root: str | PathLike) -> dict:
    """The derivative dataset's ``dataset_description.json``.

    Parameters
    ----------
    folder : path-like
        The derivative dataset (``<derivatives>/neuroadapt``).
    source_root : path-like
        The source dataset's root (the manifest's ``dataset.root``): named in ``SourceDatasets``
        by its path relative to ``folder`` (a BIDS URI ``bids:raw:`` through ``DatasetLinks``), with
        its ``DatasetDOI`` and version when its own description gives them.
    """
    source_root = Path(source_root)
    source = {"URL": "bids:raw:"}
    described = source_root / "dataset_description.json"
    if described.is_file():
        try:
            own = json.loads(described.read_text(encoding="utf-8"))
        except ValueError:
            own = {}
        if isinstance(own, dict):
            if own.get("DatasetDOI"):
                source["DOI"] = str(own["DatasetDOI"])
            if own.get("DatasetVersion"):
                source["Version"] = str(own["DatasetVersion"])
    link = Path(os.path.relpath(source_root.resolve(), Path(folder).resolve())).as_posix()
    return {
        "Name": "neuroadapt: cleaned EEG, epochs, spectra, behaviour and the study's group statistics",
        "BIDSVersion": BIDS_VERSION,
        "DatasetType": "derivative",
        "GeneratedBy": [{"Name": "neuroadapt", "Version": __version__, "CodeURL": code_url(),
                         "Description": "the pipeline of 'Neuroadaptation in Physical Human-Robot Collaboration' "
                                        "(import, screening, clean_rawdata/ADJUST cleaning, epochs, spectopo "
                                        "spectra, behaviour, DIPFIT dipoles, statistics)"}],
        "SourceDatasets": [source],
        "DatasetLinks": {"raw": link},
    }


def run_bids_description(folder: str | PathLike, source_root: str | PathLike) -> None:
    """The ``bids_description`` stage: ``dataset_description.json``, ``descriptions.tsv`` (+ its sidecar) and
    ``.bidsignore`` in ``folder``."""
    folder = Path(folder)
    write_json(folder / "dataset_description.json", dataset_description(folder, source_root))
    write_table(folder / "descriptions.tsv",
                pd.DataFrame({"desc_id": list(DESC_LABELS), "description": list(DESC_LABELS.values())}), DESCRIPTIONS)
    with atomic_path(folder / ".bidsignore") as tmp:
        tmp.write_text("".join(f"{pattern}\n" for pattern in BIDS_IGNORE))
