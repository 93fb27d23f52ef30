"""Put a recording's channels on the 10-20 montage and type the rest by name.

Readers give channel names as the amplifier wrote them (``FP1``,
``EEG Fp1``, ``Fp1-REF``, ``Eog``). :func:`place_on_montage` matches each
EEG-like channel to :data:`pipeline.channels.MONTAGE_NAME` where that is safe,
renames it to the montage's spelling, and types every channel that has no
position from its name (``eog``, ``ecg``, ``emg``, ``stim``, else ``misc``).
No channel is dropped; the unplaced ones are listed in one warning.

"Safe" means: the name matches a montage label case-insensitively after a
leading ``EEG`` and a trailing reference suffix (``-REF``, ``-LE``, ``-AR``,
``-AVG``) are stripped, no two channels match the same label (one spelt
exactly as the montage has it wins), and the
recording does not use BioSemi's ABC scheme (``A1..A32``, ``B1..``), whose
``A1``/``A2`` are scalp sites and not the 10-20 ear lobes.
"""

from __future__ import annotations

import logging
import os
import re
from functools import lru_cache

import mne

from pipeline.channels import MONTAGE_NAME

logger = logging.getLogger(__name__)

_PREFIX = re.compile(r"^eeg[\s_-]*", re.IGNORECASE)
_REFERENCE_SUFFIX = re.compile(r"[-_](ref|le|ar|avg)$", re.IGNORECASE)
_BIOSEMI_ABC = re.compile(r"^[A-H]\d{1,3}$")
#: Names that exist only in the ABC scheme (A3.., B1..): their presence marks a BioSemi ABC cap.
_BIOSEMI_ONLY = re.compile(r"^(A([3-9]|[1-9]\d+)|[BDEGH]\d+)$")
#: Channel types a name can reveal, tried in this order on the lower-case name.
_TYPE_PATTERNS: tuple[tuple[str, re.Pattern[str]], ...] = (
    ("eog", re.compile(r"eog")),
    ("ecg", re.compile(r"ecg|ekg")),
    ("emg", re.compile(r"emg")),
    ("stim", re.compile(r"^(sti|status|trig)")),
)
#: Types a reader gives to data channels that may still be scalp electrodes.
_PLACEABLE_TYPES = ("eeg", "misc")


@lru_cache(maxsize=1)
def standard_montage() -> mne.channels.DigMontage:
    """MNE's bundled 10-20 montage (:data:`~pipeline.channels.MONTAGE_NAME`)."""
    return mne.channels.make_standard_montage(MONTAGE_NAME)


def type_from_name(name: str) -> str:
    """The channel type a non-scalp channel's name says (``misc`` when it says none)."""
    lower = name.lower()
    for ch_type, pattern in _TYPE_PATTERNS:
        if pattern.search(lower):
            return ch_type
    return "misc"


def montage_names(ch_names: list[str]) -> dict[str, str]:
    """Map each channel that can safely be placed to its montage label.

    Parameters
    ----------
    ch_names : list of str
        The recording's channel names.

    Returns
    -------
    dict
        ``{channel name: montage label}`` for the channels that match.
    """
    labels = {label.lower(): label for label in standard_montage().ch_names}
    biosemi = any(_BIOSEMI_ONLY.match(name) for name in ch_names)
    candidates: dict[str, str] = {}
    for name in ch_names:
        if biosemi and _BIOSEMI_ABC.match(name):
            continue
        key = _REFERENCE_SUFFIX.sub("", _PREFIX.sub("", name.strip())).lower()
        if key in labels:
            candidates[name] = labels[key]
    claimed: dict[str, list[str]] = {}
    for name, label in candidates.items():
        claimed.setdefault(label, []).append(name)
    others = set(ch_names)
    placed = {}
    for label, names in claimed.items():
        if label in names:  # a channel already spelt as the montage has it wins
            placed[label] = label
        elif len(names) == 1 and label not in others:
            placed[names[0]] = label
    return {name: placed[name] for name in ch_names if name in placed}


def place_on_montage(raw: mne.io.BaseRaw, source: str | os.PathLike | None = None) -> mne.io.BaseRaw:
    """Rename, type and place the channels of ``raw`` in place (see the module docstring).

    Parameters
    ----------
    raw : mne.io.BaseRaw
        A recording as a reader returned it.
    source : path-like | None
        The file it came from, named in the warning.

    Returns
    -------
    mne.io.BaseRaw
        The same object, with the montage set on its scalp channels.
    """
    types = dict(zip(raw.ch_names, raw.get_channel_types()))
    placeable = [name for name in raw.ch_names if types[name] in _PLACEABLE_TYPES]
    placed = montage_names(placeable)
    renames = {name: label for name, label in placed.items() if name != label}
    if renames:
        logger.info("renamed channels to their 10-20 labels: %s", renames)
        raw.rename_channels(renames)
    new_types = {label: "eeg" for label in placed.values()}
    unplaced = [name for name in placeable if name not in placed]
    new_types.update({name: type_from_name(name) for name in unplaced})
    current = dict(zip(raw.ch_names, raw.get_channel_types()))
    changed = {name: t for name, t in new_types.items() if current[name] != t}
    if changed:
        raw.set_channel_types(changed, on_unit_change="ignore", verbose="error")
    if unplaced:
        listing = ", ".join(f"{name} ({new_types[name]})" for name in unplaced)
        logger.warning("%s: %d channel(s) have no position on the %s montage and are kept as non-EEG: %s",
                       source or "recording",
                       len(unplaced), MONTAGE_NAME, listing)
    raw.set_montage(standard_montage(), on_missing="ignore", verbose="error")
    return raw
