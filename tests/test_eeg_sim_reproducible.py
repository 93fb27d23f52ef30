"""Same seed, byte-identical files; another seed, other files."""

from __future__ import annotations

import numpy as np
from eeg_sim_events import synthetic_events

from pipeline.simulate.eeg import EEGTraits, simulate_recording, write_recording


def _files(root, seed):
    rng = np.random.default_rng(seed)
    traits = EEGTraits.draw(rng)
    events = synthetic_events(30.0, rng, t0_robot=5.0)
    raw, truth, sources = simulate_recording("task", duration_s=30.0, events=events, traits=traits, rng=rng,
                                             t0_robot=5.0)
    paths = write_recording(raw, truth, sources, root, "01", "singularity", "closedloop")
    eeg = paths["eeg"]
    written = [eeg, eeg.with_suffix(".vmrk"), eeg.with_suffix(".eeg"), paths["truth"], paths["sources"],
               eeg.with_name(eeg.name.replace("_eeg.vhdr", "_events.tsv"))]
    return {path.name: path.read_bytes() for path in written}


def test_same_seed_gives_identical_bytes(tmp_path):
    first, second = _files(tmp_path / "a", 3), _files(tmp_path / "b", 3)
    assert first.keys() == second.keys()
    for name in first:
        assert first[name] == second[name], name


def test_different_seed_gives_different_files(tmp_path):
    first, other = _files(tmp_path / "a", 3), _files(tmp_path / "b", 4)
    for name in ("sub-01_task-singularity_acq-closedloop_eeg.eeg", "sub-01_task-singularity_acq-closedloop_truth.json",
                 "sub-01_task-singularity_acq-closedloop_eeg.vmrk"):
        assert first[name] != other[name], name
