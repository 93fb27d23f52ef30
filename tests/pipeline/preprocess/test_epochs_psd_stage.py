"""The epochs and behaviour stages on files: a FIF recording and an MCAP robot log."""

from __future__ import annotations

import json

import mne
import numpy as np
import pandas as pd
import pytest

from pipeline.behaviour import behaviour_by_segment, behaviour_samples, run_behaviour
from pipeline.config.parameters import Parameters
from pipeline.errors import InputError
from pipeline.io.robot import write_robot_log
from pipeline.io.robot_log import STATE_COLUMNS, RobotLog
from pipeline.markers import SIGMA_ROLES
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


def _reject(fif, onsets, duration_s: float, description: str = "BAD_ASR_burst") -> None:
    """Annotate stretches of the recording in ``fif`` rejected, as ASR's rejection does."""
    raw = mne.io.read_raw_fif(fif, preload=True, verbose="error")
    raw.annotations.append(np.asarray(onsets, dtype=float), duration_s, description)
    raw.save(fif, overwrite=True, verbose="error")


def test_run_epochs_records_the_epochs_lost_per_third_beside_chance(files):
    """One rejected stretch of 6 s in T2 (21.8–41.7 s), not placed at the markers: T2 loses the five epochs
    that overlap it, about the share of windows of 400 ms anywhere in T2 that overlap it; T1 and T3 lose none."""
    fif, mcap, folder = files
    _reject(fif, [30.0], 6.0, "BAD_ASR_window")
    out = run_epochs(fif, mcap, folder / "e_epo.fif", folder / "e.json", Parameters())
    record = json.loads(out["record"].read_text())
    assert record["usable"] is True and record["reason"] is None
    loss = record["epoch_loss"]
    third = 59.5 / 3
    assert loss["segments"]["T2"] == {"n_before": 16, "n_kept": 11, "share_lost": 5 / 16,
                                      "chance_share": pytest.approx((6.0 + 0.4) / third, abs=2e-3)}
    for name in ("T1", "T3"):
        assert loss["segments"][name] == {"n_before": 16, "n_kept": 16, "share_lost": 0.0, "chance_share": 0.0}
    assert loss["all"] == {"n_before": 48, "n_kept": 43, "share_lost": 5 / 48,
                           "chance_share": pytest.approx(6.4 / 59.5, abs=2e-3)}
    assert record["n_epochs"] == 43 and record["drop_reasons"] == {"BAD_ASR_window": 5}


def test_a_third_the_cleaning_emptied_is_unusable_not_failed(files, tmp_path):
    """Every σ marker of T1 falls in a stretch the rejection removed: the recording is unusable (the data's), its
    record says which third and what it lost beside chance, no epochs are written, the spectra are skipped for
    it, and the exclusions list it as unusable (which does not make ``neuroadapt run`` exit 1)."""
    from pipeline.stage_record import run_recording_stage
    from stats.group_tables import exclusions_table

    fif, mcap, _ = files
    markers = _markers(12)
    t1 = markers[markers["label"].isin(SIGMA_ROLES) & (markers["t"] < 2.0 + 59.5 / 3)]["t"]
    _reject(fif, t1 + 0.1, 0.2)
    folder = tmp_path / "sub-03" / "eeg"
    folder.mkdir(parents=True)
    epo = folder / "sub-03_acq-openloop_desc-clean_epo.fif"
    epochs_record = folder / "sub-03_acq-openloop_desc-epochs_eeg.json"
    record = run_recording_stage("epochs", epochs_record,
                                 lambda stage_record: run_epochs(fif, mcap, epo, stage_record, Parameters()),
                                 inputs=[fif, mcap], outputs=[epo])
    assert record["status"] == "unusable" and not epo.exists() and "outputs" not in record
    assert record["problem"] == {"stage": "epochs", "status": "unusable", "reason": (
        "the cleaning left no epoch in T1 (all 16 of its epochs overlap stretches rejected as bad: BAD_ASR_burst 16)")}
    t1_loss = record["epoch_loss"]["segments"]["T1"]
    assert (t1_loss["n_before"], t1_loss["n_kept"], t1_loss["share_lost"]) == (16, 0, 1.0)
    assert t1_loss["chance_share"] == pytest.approx(16 * 0.6 / (59.5 / 3), abs=2e-3)  # marker-locked: far above it
    psd_record = folder / "sub-03_acq-openloop_desc-psd_eeg.json"
    skipped = run_recording_stage("psd", psd_record, lambda _: pytest.fail("the psd stage ran"),
                                  upstream=[epochs_record])
    assert skipped["status"] == "skipped" and skipped["problem"] == record["problem"]
    table = exclusions_table({}, [epochs_record, psd_record])
    assert table[["participant", "condition", "scope", "stage", "status"]].values.tolist() == [
        ["03", "openloop", "eeg", "epochs", "unusable"]]
    assert "T1" in table["reason"].iloc[0]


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
