"""Single equivalent dipoles of the kept ICA components, in MNI and Talairach space.

What the study did with EEGLAB's DIPFIT, done with MNE: each kept component's
scalp map is fitted with one current dipole in DIPFIT's default head model,
the 4-shell spherical BESA model (brain, CSF, skull, scalp radii 71, 72, 79,
85 mm; conductivities 0.33, 1.0, 0.0042, 0.33 S/m: DIPFIT's ``dipfitdefs.m``),
evaluated through the Berg & Scherg (1994) approximation as DIPFIT's
spherical model is (the study cites it). :func:`mne.make_sphere_model` fits
the sphere's centre and scalp radius to the electrodes (``'auto'``) and scales
the shells by DIPFIT's ratios (``DipoleParams.sphere_*``).

How a map becomes a fit: the maps of all kept components are the "time
points" of one :class:`mne.EvokedArray` (a map is a spatial pattern; its
scale is arbitrary and does not change the position); the data are
average-referenced (a projection, which :func:`mne.fit_dipole` requires for
EEG) and whitened with an ad-hoc diagonal covariance
(:func:`mne.make_ad_hoc_cov`: the same noise on every electrode, i.e. an
unweighted least-squares fit as in DIPFIT). The residual variance is
``1 - gof / 100`` of that fit, the share of the (average-referenced) map the
dipole does not explain.

Coordinates: the fit is in MNE's head frame (metres). MNE ships the head→MRI
transform of ``fsaverage`` (``mne/data/fsaverage/fsaverage-trans.fif``); the
``colin27_1020`` montage is defined in that MRI frame, and fsaverage's MRI
frame is MNI-305 space, so head → fsaverage MRI gives MNI coordinates (mm).
Those go to Talairach space with Lancaster's transform
(:mod:`pipeline.talairach`). A recording whose electrodes were digitised on
a person's own head would need that person's head→MNI registration instead;
with template positions, as here and in the study, the template transform is
the right one.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Iterable
from functools import lru_cache
from pathlib import Path

import mne
import numpy as np
import pandas as pd
from numpy.typing import NDArray

from pipeline.config.parameters import DipoleParams
from pipeline.errors import InputError
from pipeline.naming import names_from_path
from pipeline.table_schemas import DIPOLES, write_table
from pipeline.talairach import in_anterior_cingulate, mni_to_talairach

logger = logging.getLogger(__name__)

#: Columns of ``group/dipoles.tsv`` (docs/design.md, "Files").
DIPOLE_COLUMNS: tuple[str, ...] = DIPOLES.names

#: Columns of :func:`fit_map_dipoles`.
FIT_COLUMNS: tuple[str, ...] = (
    "head_x", "head_y", "head_z", "x", "y", "z", "tal_x", "tal_y", "tal_z", "rv", "in_acc",
)


@lru_cache(maxsize=1)
def fsaverage_head_to_mri() -> mne.transforms.Transform:
    """The head→MRI transform of fsaverage that MNE ships (its MRI frame ≈ MNI-305)."""
    path = Path(mne.__file__).parent / "data" / "fsaverage" / "fsaverage-trans.fif"
    return mne.read_trans(path)


def head_to_mni(pos_head_m: NDArray[np.float64]) -> NDArray[np.float64]:
    """MNI coordinates (mm) of head-frame positions (m), through fsaverage."""
    return mne.transforms.apply_trans(fsaverage_head_to_mri(), np.asarray(pos_head_m, float)) * 1e3


def mni_to_head(pos_mni_mm: NDArray[np.float64]) -> NDArray[np.float64]:
    """Head-frame positions (m) of MNI coordinates (mm): the inverse of :func:`head_to_mni`."""
    head_from_mri = mne.transforms.invert_transform(fsaverage_head_to_mri())
    return mne.transforms.apply_trans(head_from_mri, np.asarray(pos_mni_mm, float) * 1e-3)


def head_sphere(info: mne.Info, params: DipoleParams | None = None) -> mne.bem.ConductorModel:
    """DIPFIT's 4-shell sphere (``DipoleParams.sphere_*``), centred and sized on the electrodes of ``info``."""
    params = params or DipoleParams()
    radii = np.asarray(params.sphere_radii_mm, dtype=float)
    return mne.make_sphere_model("auto", "auto", info, relative_radii=tuple(radii / radii[-1]),
                                 sigmas=tuple(params.sphere_sigmas), verbose=False)


def fit_map_dipoles(maps: NDArray[np.float64], info: mne.Info,
                    params: DipoleParams | None = None) -> pd.DataFrame:
    """Fit one dipole to each scalp map.

    Parameters
    ----------
    maps : ndarray, shape (n_channels, n_maps)
        Scalp maps, one column each, on the EEG channels of ``info`` in order.
    info : mne.Info
        The channels with their positions (a montage must be set).
    params : DipoleParams | None
        Head model, Talairach variant and anterior-cingulate region; defaults when None.

    Returns
    -------
    fits : DataFrame
        One row per map: ``head_x, head_y, head_z`` (m, head frame), ``x, y, z``
        (MNI mm), ``tal_x, tal_y, tal_z`` (Talairach mm), ``rv`` (0–1),
        ``in_acc`` (bool).
    """
    params = params or DipoleParams()
    maps = np.asarray(maps, dtype=float)
    info = mne.pick_info(info, mne.pick_types(info, eeg=True, exclude=()))
    if maps.ndim != 2 or maps.shape[0] != len(info["ch_names"]):
        raise ValueError(f"maps must be (n_channels={len(info['ch_names'])}, n_maps), got {maps.shape}")
    if not info["dig"]:
        raise ValueError("the channels have no positions: set a montage before fitting dipoles")
    sphere = head_sphere(info, params)
    evoked = mne.EvokedArray(maps, info, tmin=0.0, verbose=False)
    evoked.set_eeg_reference("average", projection=True, verbose=False)
    cov = mne.make_ad_hoc_cov(evoked.info, verbose=False)
    dipoles, _ = mne.fit_dipole(evoked, cov, sphere, n_jobs=1, verbose=False)
    mni = head_to_mni(dipoles.pos)
    tal = mni_to_talairach(mni, params.talairach_variant)
    return pd.DataFrame({
        "head_x": dipoles.pos[:, 0], "head_y": dipoles.pos[:, 1], "head_z": dipoles.pos[:, 2],
        "x": mni[:, 0], "y": mni[:, 1], "z": mni[:, 2],
        "tal_x": tal[:, 0], "tal_y": tal[:, 1], "tal_z": tal[:, 2],
        "rv": 1.0 - dipoles.gof / 100.0,
        "in_acc": in_anterior_cingulate(tal, params),
    })


def fit_ica_dipoles(ica: mne.preprocessing.ICA, info: mne.Info | None = None,
                    params: DipoleParams | None = None) -> pd.DataFrame:
    """Fit one dipole to each kept (not excluded) component of an ICA.

    Parameters
    ----------
    ica : mne.preprocessing.ICA
        A fitted ICA; ``ica.exclude`` lists the rejected components.
    info : mne.Info | None
        The measurement info the ICA was fitted on, with electrode positions;
        ``ica.info`` when None.
    params : DipoleParams | None
        See :func:`fit_map_dipoles`.

    Returns
    -------
    fits : DataFrame
        :func:`fit_map_dipoles`'s columns with ``ic`` (the component index) first.
    """
    info = ica.info if info is None else info
    info = mne.pick_info(info, [info["ch_names"].index(name) for name in ica.ch_names])
    excluded = {int(index) for index in ica.exclude}
    kept = [index for index in range(ica.n_components_) if index not in excluded]
    if not kept:
        return pd.DataFrame(columns=["ic", *FIT_COLUMNS])
    fits = fit_map_dipoles(ica.get_components()[:, kept], info, params)
    fits.insert(0, "ic", kept)
    return fits


def run_dipoles(ica_files: Iterable[str | os.PathLike], out_tsv: str | os.PathLike,
                params: DipoleParams | None = None) -> pd.DataFrame:
    """Fit dipoles to the kept components of every ICA and write ``group/dipoles.tsv``.

    Parameters
    ----------
    ica_files : iterable of path-like
        ICA FIF files of the cleaning chain, named ``sub-<id>_acq-<role>_ica.fif``
        (participant and condition are read from the name); the electrode
        positions are those stored in each ICA's info.
    out_tsv : path-like
        The table to write (the columns of :data:`pipeline.table_schemas.DIPOLES`), atomically.
    params : DipoleParams | None
        Defaults when None.

    Returns
    -------
    table : DataFrame
        The rows written.
    """
    frames = []
    for path in ica_files:
        participant, condition = names_from_path(path)
        if not Path(path).is_file():
            raise InputError(path, "the ICA file does not exist")
        try:
            ica = mne.preprocessing.read_ica(path, verbose=False)
        except (OSError, ValueError, KeyError) as err:
            raise InputError(path, f"cannot read the ICA: {err}") from err
        if not ica.info["dig"]:
            raise InputError(path, "the ICA's channels have no positions (no montage was set)")
        fits = fit_ica_dipoles(ica, params=params)
        fits.insert(0, "condition", condition)
        fits.insert(0, "participant", participant)
        logger.info("%s %s: %d dipoles, %d in the anterior cingulate",
                    participant, condition, len(fits), int(fits["in_acc"].sum()))
        frames.append(fits)
    table = pd.concat(frames, ignore_index=True) if frames else pd.DataFrame(columns=list(DIPOLE_COLUMNS))
    table = table[list(DIPOLE_COLUMNS)]
    write_table(out_tsv, table, DIPOLES)
    return table
