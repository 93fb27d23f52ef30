"""MNI to Talairach coordinates (Lancaster's icbm2tal) and the anterior-cingulate region.

The transform is the best-fit affine "MNI-to-Talairach" (MTT, or icbm2tal)
transform of Lancaster JL et al., Hum Brain Mapp 2007;28:1194–1205, as the
authors distribute it (brainmap.org ``icbm_spm2tal.m``, ``icbm_fsl2tal.m``,
``icbm_other2tal.m``; GingerALE uses the same matrices). Three matrices exist,
one per way of reaching MNI space: SPM2 with the ICBM-152 template, FSL/FLIRT
with the ICBM-152 template, and a pooled one for other normalisations.
:class:`pipeline.parameters.DipoleParams` chooses ``"other"``: neuroadapt's MNI
positions come from MNE's fsaverage, whose MRI frame is MNI-305 (FreeSurfer's
``talairach.xfm`` of fsaverage is the identity), not an SPM or FSL fit.

The anterior-cingulate test is a box in Talairach space, not an atlas look-up:
Brodmann areas 24 and 32 of the Talairach & Tournoux (1988) atlas lie within
it (both hemispheres' cingulate gyri within ~15 mm of the midline; from behind
the anterior commissure to the genu of the corpus callosum; from the
pregenual cingulate to the dorsal bank of the cingulate sulcus). Its edges are
parameters (``DipoleParams.acc_*``).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeline.parameters import DipoleParams

#: Lancaster et al. (2007) MNI → Talairach affine matrices (mm), by normalisation.
LANCASTER_MNI_TO_TAL: dict[str, NDArray[np.float64]] = {
    "spm": np.array([[0.9254, 0.0024, -0.0118, -1.0207],
                     [-0.0048, 0.9316, -0.0871, -1.7667],
                     [0.0152, 0.0883, 0.8924, 4.0926],
                     [0.0, 0.0, 0.0, 1.0]]),
    "fsl": np.array([[0.9464, 0.0034, -0.0026, -1.0680],
                     [-0.0083, 0.9479, -0.0580, -1.0239],
                     [0.0053, 0.0617, 0.9010, 3.1883],
                     [0.0, 0.0, 0.0, 1.0]]),
    "other": np.array([[0.9357, 0.0029, -0.0072, -1.0423],
                       [-0.0065, 0.9396, -0.0726, -1.3940],
                       [0.0103, 0.0752, 0.8967, 3.6475],
                       [0.0, 0.0, 0.0, 1.0]]),
}


def _matrix(variant: str) -> NDArray[np.float64]:
    try:
        return LANCASTER_MNI_TO_TAL[variant]
    except KeyError:
        raise ValueError(f"unknown Talairach variant {variant!r}; choose one of {sorted(LANCASTER_MNI_TO_TAL)}") from None


def _apply(matrix: NDArray[np.float64], xyz: ArrayLike) -> NDArray[np.float64]:
    points = np.asarray(xyz, dtype=float)
    if points.shape[-1] != 3:
        raise ValueError(f"coordinates must have 3 values in the last axis, got shape {points.shape}")
    return points @ matrix[:3, :3].T + matrix[:3, 3]


def mni_to_talairach(mni_xyz: ArrayLike, variant: str = "other") -> NDArray[np.float64]:
    """Talairach coordinates of MNI points (Lancaster et al. 2007).

    Parameters
    ----------
    mni_xyz : array-like, shape (..., 3)
        MNI coordinates in mm.
    variant : {"other", "spm", "fsl"}
        Which of the published matrices to use (see the module's notes).

    Returns
    -------
    tal_xyz : ndarray, shape (..., 3)
        Talairach coordinates in mm.
    """
    return _apply(_matrix(variant), mni_xyz)


def talairach_to_mni(tal_xyz: ArrayLike, variant: str = "other") -> NDArray[np.float64]:
    """MNI coordinates of Talairach points: the inverse of :func:`mni_to_talairach`."""
    return _apply(np.linalg.inv(_matrix(variant)), tal_xyz)


def in_anterior_cingulate(tal_xyz: ArrayLike, params: DipoleParams | None = None) -> NDArray[np.bool_]:
    """Whether Talairach points fall in the anterior-cingulate region.

    Parameters
    ----------
    tal_xyz : array-like, shape (..., 3)
        Talairach coordinates in mm.
    params : DipoleParams | None
        The region's edges (``acc_abs_x_mm``, ``acc_y_mm``, ``acc_z_mm``);
        the defaults when None.

    Returns
    -------
    inside : ndarray of bool, shape (...)
        True where the point is inside the region (edges included).
    """
    params = params or DipoleParams()
    points = np.asarray(tal_xyz, dtype=float)
    if points.shape[-1] != 3:
        raise ValueError(f"coordinates must have 3 values in the last axis, got shape {points.shape}")
    x, y, z = points[..., 0], points[..., 1], points[..., 2]
    return ((np.abs(x) <= params.acc_abs_x_mm)
            & (params.acc_y_mm[0] <= y) & (y <= params.acc_y_mm[1])
            & (params.acc_z_mm[0] <= z) & (z <= params.acc_z_mm[1]))
