"""Facts about a recording that several cleaning stages need: its source file and its electrode positions."""

from __future__ import annotations

import mne
import numpy as np


def source_of(raw: mne.io.BaseRaw) -> str | None:
    """The file a recording was read from, or None for one built in memory (named in errors)."""
    filenames = getattr(raw, "filenames", ()) or ()
    return str(filenames[0]) if filenames and filenames[0] is not None else None


def channel_positions(info: mne.Info, ch_names: list[str]) -> np.ndarray | None:
    """Head-frame positions (metres) of ``ch_names``, or None when any of them has none.

    A channel without a position has NaN or all-zero coordinates in ``info``.
    """
    pos = np.array([info["chs"][info["ch_names"].index(name)]["loc"][:3] for name in ch_names], dtype=float)
    if pos.size == 0 or not np.all(np.isfinite(pos)) or np.any(np.all(pos == 0.0, axis=1)):
        return None
    return pos


def sphere_centre(pos: np.ndarray) -> np.ndarray:
    """Centre of the least-squares sphere through positions (any unit).

    |p − c|² = r² is linear in (c, r² − |c|²): 2 p·c + (r² − |c|²) = |p|².
    """
    design = np.column_stack([2 * pos, np.ones(len(pos))])
    solution, *_ = np.linalg.lstsq(design, np.sum(pos**2, axis=1), rcond=None)
    return solution[:3]


def unit_sphere_positions(pos: np.ndarray) -> np.ndarray:
    """Project electrode positions on the unit sphere fitted to them (least-squares sphere).

    Parameters
    ----------
    pos : array, shape (n_channels, 3)
        Positions in any unit.

    Returns
    -------
    array, shape (n_channels, 3)
        Unit vectors from the fitted centre; distances between them are in head radii.
    """
    centred = pos - sphere_centre(pos)
    return centred / np.linalg.norm(centred, axis=1, keepdims=True)
