"""Read any supported EEG recording into an mne.io.Raw on the 10-20 montage.

:func:`read_raw` is the one entry point. It picks the reader from the file's
extension (BrainVision ``.vhdr``, EDF, BDF, EEGLAB ``.set``, FIF ``.fif`` /
``.fif.gz``, XDF), checks what MNE's readers do not (a BrainVision data file
that is missing or shorter than its header says, NaN in the data), turns
triggers in a stim channel into annotations when the file has no other
markers, and places the channels on :data:`pipeline.channels.MONTAGE_NAME`
(:func:`pipeline.io.montage.place_on_montage`). Every problem with the file
is an :class:`~pipeline.errors.InputError` naming it.
"""

from __future__ import annotations

import configparser
import logging
import os
from pathlib import Path

import mne
import numpy as np

from pipeline.errors import InputError
from pipeline.io.montage import place_on_montage

logger = logging.getLogger(__name__)

#: File endings read, and the format each names.
FORMATS: dict[str, str] = {
    ".vhdr": "BrainVision", ".edf": "EDF", ".bdf": "BDF", ".set": "EEGLAB",
    ".fif": "FIF", ".fif.gz": "FIF", ".xdf": "XDF",
}
#: Bytes per sample of each BrainVision ``BinaryFormat``.
BRAINVISION_SAMPLE_BYTES = {"INT_16": 2, "UINT_16": 2, "INT_32": 4, "IEEE_FLOAT_32": 4, "IEEE_FLOAT_64": 8}
#: Seconds of data checked for NaN at a time when the recording is not preloaded.
_FINITE_CHECK_BLOCK_S = 60.0
#: BioSemi keeps triggers in the low 16 bits of its Status channel; the rest are status flags.
_BIOSEMI_TRIGGER_MASK = 0xFFFF


def recording_format(path: str | os.PathLike) -> str:
    """The format a file's extension names (``"BrainVision"``, ``"EDF"``, ...).

    Raises
    ------
    InputError
        If the extension is not one of :data:`FORMATS`.
    """
    name = Path(path).name.lower()
    for suffix in sorted(FORMATS, key=len, reverse=True):
        if name.endswith(suffix):
            return FORMATS[suffix]
    raise InputError(path, f"unsupported file type; readable are {', '.join(FORMATS)} (and .mcap robot logs)")


def _read_brainvision_header(vhdr: Path) -> configparser.ConfigParser:
    text = vhdr.read_text(encoding="latin-1")
    start = text.find("[")
    if not text.startswith("Brain Vision") or start < 0:
        raise InputError(vhdr, "not a BrainVision header (it should begin 'Brain Vision Data Exchange Header File')")
    header = configparser.ConfigParser(interpolation=None, strict=False, comment_prefixes=(";",))
    header.optionxform = str.lower
    try:
        header.read_string(text[start:])
    except configparser.Error as err:
        raise InputError(vhdr, f"unreadable BrainVision header: {err}") from err
    return header


def check_brainvision_files(vhdr: str | os.PathLike) -> None:
    """Check that a BrainVision header's data and marker files exist and are whole.

    The data file must hold ``NumberOfChannels × DataPoints`` samples of the
    header's ``BinaryFormat`` (or a whole number of multichannel samples when
    ``DataPoints`` is absent).

    Raises
    ------
    InputError
        Naming the header or the data file and what is wrong.
    """
    vhdr = Path(vhdr)
    header = _read_brainvision_header(vhdr)
    common = header["Common Infos"] if header.has_section("Common Infos") else {}
    for key in ("datafile", "markerfile"):
        if key in common and not (vhdr.parent / common[key]).is_file():
            raise InputError(vhdr, f"its {key.replace('file', ' file')} {common[key]} is missing")
    if "datafile" not in common:
        raise InputError(vhdr, "the header names no DataFile")
    data_file = vhdr.parent / common["datafile"]
    if common.get("dataformat", "BINARY").upper() != "BINARY":
        return
    sample_format = (header.get("Binary Infos", "binaryformat", fallback="INT_16") or "").upper()
    if sample_format not in BRAINVISION_SAMPLE_BYTES:
        raise InputError(vhdr, f"unknown BinaryFormat {sample_format}")
    try:
        n_channels = int(common["numberofchannels"])
        n_points = int(common["datapoints"]) if common.get("datapoints") else None
    except (KeyError, ValueError) as err:
        raise InputError(vhdr, f"NumberOfChannels/DataPoints missing or not a number: {err}") from err
    frame = n_channels * BRAINVISION_SAMPLE_BYTES[sample_format]
    size = data_file.stat().st_size
    if n_points is not None and size < n_points * frame:
        raise InputError(data_file, f"truncated: {size} bytes, the header announces {n_points} samples × "
                                    f"{n_channels} channels of {sample_format} = {n_points * frame} bytes")
    if size == 0 or size % frame:
        raise InputError(data_file, f"truncated: {size} bytes is not a whole number of samples of "
                                    f"{n_channels} channels of {sample_format}")


def _read_with_mne(path: Path, fmt: str, preload: bool) -> mne.io.BaseRaw:
    readers = {
        "BrainVision": mne.io.read_raw_brainvision, "EDF": mne.io.read_raw_edf, "BDF": mne.io.read_raw_bdf,
        "EEGLAB": mne.io.read_raw_eeglab, "FIF": mne.io.read_raw_fif,
    }
    try:
        return readers[fmt](path, preload=preload, verbose="error")
    except InputError:
        raise
    except Exception as err:  # each MNE reader has its own errors for a damaged file
        raise InputError(path, f"not a readable {fmt} file: {type(err).__name__}: {err}") from err


def check_finite(path: str | os.PathLike, raw: mne.io.BaseRaw) -> None:
    """Raise :class:`InputError` if ``raw`` holds NaN or infinite samples (read in blocks if not preloaded)."""
    block = max(1, int(_FINITE_CHECK_BLOCK_S * raw.info["sfreq"]))
    for start in range(0, raw.n_times, block):
        data = raw.get_data(start=start, stop=min(start + block, raw.n_times))
        bad = ~np.isfinite(data)
        if bad.any():
            channels = sorted({raw.ch_names[i] for i in np.nonzero(bad.any(axis=1))[0]})
            raise InputError(path, f"the data contain NaN or infinite values (channels {', '.join(channels)})")


def stim_events_as_annotations(raw: mne.io.BaseRaw, *, mask: int | None = None) -> int:
    """Add the trigger codes of ``raw``'s stim channel as annotations; return how many.

    Only used when the file has no annotations of its own. Each change of the
    (masked) stim value to a non-zero code is one marker labelled by the code.
    """
    stim = [name for name, kind in zip(raw.ch_names, raw.get_channel_types()) if kind == "stim"]
    if not stim or len(raw.annotations):
        return 0
    events = mne.find_events(raw, stim_channel=stim[0], shortest_event=1, consecutive=True, mask=mask,
                             mask_type="and", initial_event=False, verbose="error")
    if len(events):
        onsets = (events[:, 0] - raw.first_samp) / raw.info["sfreq"]
        raw.set_annotations(mne.Annotations(onsets, 0.0, [str(code) for code in events[:, 2]],
                                            orig_time=raw.annotations.orig_time))
    return len(events)


def read_raw(path: str | os.PathLike, *, preload: bool = True) -> mne.io.BaseRaw:
    """Read an EEG recording with its markers and the 10-20 montage set.

    Parameters
    ----------
    path : path-like
        A BrainVision ``.vhdr``, ``.edf``, ``.bdf``, EEGLAB ``.set``, ``.fif``,
        ``.fif.gz`` or ``.xdf`` file; opened read-only.
    preload : bool
        Load the data into memory (XDF is always loaded).

    Returns
    -------
    mne.io.BaseRaw
        Scalp channels typed ``eeg`` with positions; channels without a
        position kept, typed ``eog``/``ecg``/``emg``/``stim``/``misc`` by
        name; markers as annotations.

    Raises
    ------
    InputError
        If the file is missing, of an unsupported type, cut short or
        otherwise unreadable, or its data contain NaN.
    """
    path = Path(path)
    fmt = recording_format(path)
    if not path.is_file():
        raise InputError(path, "no such file")
    if fmt == "XDF":
        from pipeline.io.xdf import read_raw_xdf

        raw = read_raw_xdf(path)
    else:
        if fmt == "BrainVision":
            check_brainvision_files(path)
        raw = _read_with_mne(path, fmt, preload)
        check_finite(path, raw)
        n_triggers = stim_events_as_annotations(raw, mask=_BIOSEMI_TRIGGER_MASK if fmt == "BDF" else None)
        if n_triggers:
            logger.info("%s: %d triggers of the stim channel added as annotations", path, n_triggers)
    place_on_montage(raw, path)
    logger.info("read %s (%s): %d channels, %g Hz, %d samples, %d annotations", path, fmt,
                raw.info["nchan"], raw.info["sfreq"], raw.n_times, len(raw.annotations))
    return raw
