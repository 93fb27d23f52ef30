"""Equivalent dipoles of scalp maps and of ICA components."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from figures_sim import ACC_MNI_MM, dipole_map, fitted_ica, montage_info, simulated_raw

from pipeline.dipoles import DIPOLE_COLUMNS, fit_ica_dipoles, fit_map_dipoles, head_to_mni, mni_to_head, run_dipoles
from pipeline.errors import InputError


def test_head_mni_round_trip():
    points = np.array([[0.0, 20.0, 35.0], [-40.0, -20.0, 55.0]])
    assert np.allclose(head_to_mni(mni_to_head(points)), points)
    # fsaverage's head frame is not its MRI frame: the transform is not the identity.
    assert np.linalg.norm(mni_to_head(points) * 1e3 - points, axis=1).min() > 10


def test_map_of_the_acc_source_is_localised_in_the_acc():
    rng = np.random.default_rng(0)
    info = montage_info()
    occipital = np.array([25.0, -85.0, 10.0])
    maps = np.column_stack([dipole_map(info, ACC_MNI_MM, (0.0, 0.3, 1.0)),
                            dipole_map(info, occipital, (0.0, -1.0, 0.3))])
    maps += 0.05 * np.abs(maps).max(axis=0) * rng.standard_normal(maps.shape)  # 5 % sensor noise
    fits = fit_map_dipoles(maps, info)
    error = np.linalg.norm(fits[["x", "y", "z"]].to_numpy() - np.vstack([ACC_MNI_MM, occipital]), axis=1)
    assert error.max() < 15.0
    assert fits["in_acc"].tolist() == [True, False]
    assert ((fits["rv"] > 0) & (fits["rv"] < 0.1)).all()


def test_a_map_no_dipole_explains_has_a_large_residual_variance():
    rng = np.random.default_rng(1)
    fits = fit_map_dipoles(rng.standard_normal((32, 1)), montage_info())
    assert fits["rv"].iloc[0] > 0.5


@pytest.fixture(scope="module")
def ica_of_planted_sources():
    raw, sources = simulated_raw(np.random.default_rng(7))
    return raw, sources, fitted_ica(raw)


def test_ica_component_of_the_acc_source_is_localised_in_the_acc(ica_of_planted_sources):
    raw, sources, ica = ica_of_planted_sources
    activations = ica.get_sources(raw).get_data()
    correlation = [abs(np.corrcoef(activation, sources["acc"][0])[0, 1]) for activation in activations]
    acc_ic = int(np.argmax(correlation))
    assert correlation[acc_ic] > 0.9
    fits = fit_ica_dipoles(ica)
    row = fits.set_index("ic").loc[acc_ic]
    assert np.linalg.norm(row[["x", "y", "z"]].to_numpy(float) - ACC_MNI_MM) < 15.0
    assert row["in_acc"]
    assert fits["in_acc"].sum() == 1  # the other planted sources are elsewhere


def test_excluded_components_get_no_dipole(ica_of_planted_sources):
    _, _, ica = ica_of_planted_sources
    ica = ica.copy()
    ica.exclude = [0, 2]
    assert fit_ica_dipoles(ica)["ic"].tolist() == [1, 3, 4, 5]


def test_run_dipoles_writes_the_group_table(ica_of_planted_sources, tmp_path):
    _, _, ica = ica_of_planted_sources
    ica = ica.copy()
    ica.exclude = [5]
    ica.save(tmp_path / "sub-03_acq-closedloop_ica.fif", verbose=False)
    out = tmp_path / "group" / "dipoles.tsv"
    returned = run_dipoles([tmp_path / "sub-03_acq-closedloop_ica.fif"], out)
    table = pd.read_csv(out, sep="\t", dtype={"participant": str})
    assert tuple(table.columns) == DIPOLE_COLUMNS
    assert table["ic"].tolist() == [0, 1, 2, 3, 4]
    assert set(table["participant"]) == {"03"} and set(table["condition"]) == {"closedloop"}
    assert np.allclose(table["tal_z"], returned["tal_z"])


def test_run_dipoles_names_a_bad_file(tmp_path):
    with pytest.raises(InputError, match="holds no sub-<id> and acq-<condition>"):
        run_dipoles([tmp_path / "recording.fif"], tmp_path / "dipoles.tsv")
    with pytest.raises(InputError, match="does not exist"):
        run_dipoles([tmp_path / "sub-01_acq-openloop_ica.fif"], tmp_path / "dipoles.tsv")
    assert not (tmp_path / "dipoles.tsv").exists()
