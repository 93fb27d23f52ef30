"""The 32-channel layout and the montage every recording is placed on."""

from __future__ import annotations

#: MNE's bundled 10-20 positions (``standard_1020`` is deprecated in MNE 1.13).
MONTAGE_NAME = "colin27_1020"

#: A 32-channel actiCAP/MOVE-style layout. It keeps FCz as a recorded channel
#: (the frontal-midline site of conflict responses) and POz in place of the
#: PO9/PO10 pair.
CH_NAMES_32: tuple[str, ...] = (
    "Fp1", "Fp2", "F7", "F3", "Fz", "F4", "F8",
    "FC5", "FC1", "FCz", "FC2", "FC6",
    "T7", "C3", "Cz", "C4", "T8",
    "TP9", "CP5", "CP1", "CP2", "CP6", "TP10",
    "P7", "P3", "Pz", "P4", "P8",
    "O1", "POz", "Oz", "O2",
)
