"""Lancaster's MNI-to-Talairach transform and the anterior-cingulate region."""

from __future__ import annotations

import numpy as np
import pytest

from pipeline.parameters import DipoleParams
from pipeline.talairach import in_anterior_cingulate, mni_to_talairach, talairach_to_mni


@pytest.mark.parametrize(("mni", "tal"), [
    # Lancaster et al. (2007), Table IV: a landmark in SPM2/ICBM-152 space and in
    # Talairach space (as quoted by the test suite of Neuroimaging.jl). The MTT transform
    # is a best fit over 100 brains; the paper reports residual disparities of 1-2 mm.
    ((73.7, -26.0, 7.0), (68.3, -26.9, 8.3)),
    ((6.3, 75.1, 5.9), (5.7, 67.5, 17.1)),
])
def test_spm_transform_reproduces_published_landmarks(mni, tal):
    assert np.allclose(mni_to_talairach(mni, "spm"), tal, atol=1.5)


def test_transform_is_the_published_affine():
    # icbm_other2tal.m applied by hand to one point: x' = 0.9357 x + 0.0029 y - 0.0072 z - 1.0423, ...
    x, y, z = 10.0, -20.0, 30.0
    expected = (0.9357 * x + 0.0029 * y - 0.0072 * z - 1.0423,
                -0.0065 * x + 0.9396 * y - 0.0726 * z - 1.3940,
                0.0103 * x + 0.0752 * y + 0.8967 * z + 3.6475)
    assert np.allclose(mni_to_talairach([x, y, z], "other"), expected, atol=1e-12)
    # The FSL matrix differs from SPM's: a variant is not ignored.
    assert not np.allclose(mni_to_talairach([x, y, z], "fsl"), mni_to_talairach([x, y, z], "spm"))


def test_inverse_round_trip_on_many_points():
    points = np.random.default_rng(3).uniform(-80, 80, size=(50, 3))
    for variant in ("spm", "fsl", "other"):
        assert np.allclose(talairach_to_mni(mni_to_talairach(points, variant), variant), points, atol=1e-9)


def test_unknown_variant_is_refused():
    with pytest.raises(ValueError, match="unknown Talairach variant"):
        mni_to_talairach([0, 0, 0], "afni")


def test_anterior_cingulate_region():
    tal = mni_to_talairach([[0, 20, 35],      # the simulated ACC source
                            [25, -85, 10],    # occipital
                            [-40, -20, 55],   # left motor cortex
                            [2, 40, 5]])      # pregenual cingulate
    assert in_anterior_cingulate(tal).tolist() == [True, False, False, True]
    # The edges are parameters: a narrower box drops the pregenual point.
    narrow = DipoleParams(acc_y_mm=(-10.0, 30.0))
    assert in_anterior_cingulate(tal, narrow).tolist() == [True, False, False, False]
