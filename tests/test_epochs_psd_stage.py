"""The epochs and behaviour stages on files: a FIF recording and an MCAP robot log."""

from __future__ import annotations

import json

import mne
import numpy as np
import pandas as pd
import pytest

from pipeline.behaviour import behaviour_by_segment, behaviour_samples, run_behaviour
from pipeline.errors import InputError
from pipeline.io.robot import STATE_COLUMNS, RobotLog, write_robot_log
from pipeline.markers import SIGMA_ROLES
from pipeline.parameters import Parameters
from pipeline.preprocess.epochs import run_epochs

SFREQ = 250.0
ROBOT_RATE = 125.0
OFFSET_S = 3.21


def _markers(n_trials: int) -> pd.DataFrame:
    rows, t = [], 2.0
    for trial in range(n_trials):
        rows.append((t, "trial_start"))
        for k, label in enumerate(SIGMA_ROLES):
            rows.append((t + 1.0 + 0.6 * k + 0.01 * trial, label))
        t += 5.0
        rows.append((t - 0.5, "trial_end"))
    return pd.DataFrame(rows, columns=["t", "label"])


def _state(duration_s: float, rng: np.random.Generator) -> pd.DataFrame:
    """Robot samples whose hand force is 3, 2, 1 N (along x) in the three thirds of 2–62 s."""
    t = np.arange(0.0, duration_s, 1 / ROBOT_RATE)
    state = pd.DataFrame(0.0, index=np.arange(len(t)), columns=list(STATE_COLUMNS))
    state["t"] = t
    state["approaching"] = False
    robot_start, robot_stop = 2.0 + OFFSET_S, 61.5 + OFFSET_S
    third = (robot_stop - robot_start) / 3
    state["fx"] = np.select([t < robot_start + third, t < robot_start + 2 * third], [3.0, 2.0], 1.0)
    state["fy"] = rng.normal(scale=1e-3, size=len(t))
    state["az"] = 0.5
    state["ax"] = np.where(t < robot_start + third, 1.2, 0.0)  # |a| = 1.3 in T1, 0.5 after
    return state


@pytest.fixture
def files(tmp_path):
    rng = np.random.default_rng(11)
    markers = _markers(12)  # 12 trials of 5 s: 2.0 … 61.5 s
    info = mne.create_info(["Fz", "Cz", "Pz"], SFREQ, "eeg")
    raw = mne.io.RawArray(rng.normal(scale=5e-6, size=(3, int(70 * SFREQ))), info, verbose="error")
    raw.set_annotations(mne.Annotations(markers["t"].to_numpy(), 0.0, markers["label"].tolist()))
    fif = tmp_path / "sub-03_acq-openloop_desc-clean_eeg.fif"
    raw.save(fif, verbose="error")
    robot_markers = markers.assign(t=markers["t"] + OFFSET_S)
    mcap = tmp_path / "sub-03_task-singularity_acq-openloop_robot.mcap"
    write_robot_log(mcap, RobotLog(state=_state(70 + OFFSET_S, rng), markers=robot_markers))
    return fif, mcap, tmp_path


def test_run_epochs_writes_epochs_and_the_offset(files):
    fif, mcap, folder = files
    out = run_epochs(fif, mcap, folder / "sub-03_acq-openloop_epo.fif", folder / "sub-03_acq-openloop_epochs.json",
                     Parameters())
    record = json.loads(out["record"].read_text())
    assert record["alignment"]["offset_s"] == pytest.approx(OFFSET_S, abs=1e-6)
    assert record["alignment"]["n_matched"] == 12 * 6
    assert record["n_epochs"] == 48
    assert record["counts"] == {f"{label}/{seg}": 4 for label in SIGMA_ROLES for seg in ("T1", "T2", "T3")}
    epochs = mne.read_epochs(out["epochs"], verbose="error")
    assert epochs.metadata["segment"].value_counts().to_dict() == {"T1": 16, "T2": 16, "T3": 16}
    assert epochs.get_data().shape == (48, 3, 100)


def test_run_epochs_without_a_robot_log_epochs_from_the_eeg_markers_alone(files):
    """A task recording the manifest gives no robot log: the same epochs, thirds from its own trial markers,
    no alignment and no robot time."""
    fif, mcap, folder = files
    aligned = run_epochs(fif, mcap, folder / "a_epo.fif", folder / "a.json", Parameters())
    alone = run_epochs(fif, None, folder / "b_epo.fif", folder / "b.json", Parameters())
    record, reference = (json.loads(out["record"].read_text()) for out in (alone, aligned))
    assert record["alignment"] is None and record["input"]["robot"] is None
    assert record["counts"] == reference["counts"] and record["n_epochs"] == 48
    assert record["segment_edges_s"] == reference["segment_edges_s"]
    epochs = mne.read_epochs(alone["epochs"], verbose="error")
    assert epochs.metadata["t_robot"].isna().all()
    np.testing.assert_array_equal(epochs.get_data(), mne.read_epochs(aligned["epochs"], verbose="error").get_data())


def test_run_epochs_names_a_bad_recording(files, tmp_path):
    _, mcap, folder = files
    bad = folder / "broken_eeg.fif"
    bad.write_bytes(b"not a fif file")
    with pytest.raises(InputError, match="broken_eeg.fif"):
        run_epochs(bad, mcap, folder / "x_epo.fif", folder / "x.json", Parameters())
    assert not (folder / "x_epo.fif").exists()


def test_behaviour_per_third_from_the_robot_log(files):
    _, mcap, folder = files
    out = run_behaviour(mcap, folder / "beh.tsv", folder / "samples.tsv", Parameters())
    table = pd.read_csv(out["behaviour"], sep="\t", keep_default_na=False, dtype={"participant": str})
    assert set(table["participant"]) == {"03"} and set(table["condition"]) == {"openloop"}
    value = table.set_index(["segment", "measure"])["value"]
    np.testing.assert_allclose([value["T1", "force"], value["T2", "force"], value["T3", "force"]], [3, 2, 1], atol=1e-3)
    np.testing.assert_allclose([value["T1", "acceleration"], value["T3", "acceleration"]], [1.3, 0.5], atol=1e-9)
    samples = pd.read_csv(out["samples"], sep="\t", keep_default_na=False, dtype={"participant": str})
    # 59.5 s of task at 125 Hz, split evenly
    assert abs(len(samples) - 59.5 * ROBOT_RATE) <= 1
    assert samples["segment"].value_counts().max() - samples["segment"].value_counts().min() <= 1


def test_behaviour_without_trial_markers_uses_the_recording_when_asked():
    rng = np.random.default_rng(0)
    state = _state(30.0, rng)
    empty = pd.DataFrame({"t": [], "label": []})
    with pytest.raises(ValueError, match="trial_start"):
        behaviour_samples(state, empty, Parameters())
    from dataclasses import replace
    params = Parameters()
    params = replace(params, epochs=replace(params.epochs, segment_span="recording"))
    table = behaviour_by_segment(behaviour_samples(state, empty, params))
    assert table.groupby("measure")["n_samples"].sum().tolist() == [len(state), len(state)]
