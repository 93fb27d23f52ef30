"""Benchmark: the dipole fit of ICA components (``pipeline.dipoles``) and the start-up cost of ``scipy.signal``.

Run on one core from the project root, once in each environment to compare (e.g. two SciPy versions)::

    OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_dipoles.py [ICA files …]

With no files, the maps are 100 dipoles at random places and orientations inside DIPFIT's brain
sphere on the project's 32-channel montage, projected through the head model and given 10 % white
noise (seed 0); with files (e.g. a run's ``*_desc-clean_ica.fif``), their kept components. Prints
SciPy's version, the fit's CPU time per dipole, the mean residual variance, and the CPU time of a fresh
``python -c "import scipy.signal"`` (what every cleaning and import job pays). ``--out`` writes the fits,
to compare two environments' positions.

Measured on the two-core AMD EPYC CI uses (the 99 kept components of four quick-preset recordings): SciPy
1.17.1 26.9 s, 1.15.3 5.7 s (COBYLA in Fortran, before PRIMA's pure-Python port); mean residual variance
0.3180 and 0.3179; median position difference 0.3 mm, two components 30 mm apart (both with residual
variance above 0.57: no single dipole explains them); ``import scipy.signal`` 2.4 s and 1.4 s.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time
from pathlib import Path

import mne
import numpy as np
import pandas as pd
import scipy

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pipeline.channels import CH_NAMES_32, MONTAGE_NAME  # noqa: E402
from pipeline.dipoles import fit_ica_dipoles, fit_map_dipoles, head_sphere  # noqa: E402


def planted_maps(n_maps: int, seed: int = 0) -> tuple[np.ndarray, mne.Info]:
    """``n_maps`` noisy scalp maps of single dipoles inside the brain sphere, and their channels."""
    info = mne.create_info(list(CH_NAMES_32), 250.0, "eeg")
    info.set_montage(MONTAGE_NAME)
    sphere = head_sphere(info)
    rng = np.random.default_rng(seed)
    radius = 0.7 * sphere["layers"][0]["rad"]  # well inside the brain shell
    directions = rng.normal(size=(n_maps, 3))
    positions = sphere["r0"] + directions / np.linalg.norm(directions, axis=1, keepdims=True) * (
        radius * rng.uniform(0.2, 1.0, size=(n_maps, 1)))
    orientations = rng.normal(size=(n_maps, 3))
    dipoles = mne.Dipole(np.zeros(n_maps), positions, np.ones(n_maps), orientations, np.full(n_maps, 100.0))
    forward, _ = mne.make_forward_dipole(dipoles, sphere, info, verbose=False)
    gains = forward["sol"]["data"]  # (n_channels, n_maps): one fixed-orientation source per map
    maps = gains + 0.1 * gains.std(axis=0) * rng.normal(size=gains.shape)
    return maps, info


def import_seconds(module: str) -> float:
    """CPU seconds of a fresh interpreter that imports ``module``."""
    code = f"import resource, {module}; print(resource.getrusage(resource.RUSAGE_SELF).ru_utime)"
    return float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("ica", nargs="*", type=Path, help="ICA FIF files (default: planted maps)")
    parser.add_argument("--maps", type=int, default=100, help="planted maps when no file is given")
    parser.add_argument("--out", type=Path, help="write the fits to this TSV")
    args = parser.parse_args()
    started = time.process_time()
    if args.ica:
        fits = pd.concat([fit_ica_dipoles(mne.preprocessing.read_ica(path, verbose=False)) for path in args.ica],
                         ignore_index=True)
    else:
        maps, info = planted_maps(args.maps)
        fits = fit_map_dipoles(maps, info)
    seconds = time.process_time() - started
    if args.out:
        fits.to_csv(args.out, sep="\t", index=False)
    print(f"SciPy {scipy.__version__}: {len(fits)} dipoles in {seconds:.1f} s CPU "
          f"({1000 * seconds / len(fits):.0f} ms each), mean residual variance {fits['rv'].mean():.4f}")
    print(f"import scipy.signal in a fresh Python: {import_seconds('scipy.signal'):.2f} s CPU")


if __name__ == "__main__":
    main()
