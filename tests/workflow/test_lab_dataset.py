"""Acceptance: a lab's own study as it comes off its rig, through ``check-manifest --deep`` and ``neuroadapt run``.

The dataset is built here from the real recordings of ``../shared/data/real``:

- sub-01: BrainVision (testbva) with the lab's ``S nn`` codes (renumbered ``S 11`` … ``S 14``);
- sub-02: BDF (test.bdf) with its trigger codes ``254``/``255``;
- sub-03: XDF (clock_resets.xdf) with its own marker strings (``Marker``, ``Test…``, ``Blah``);

each participant's eyes-open baseline a copy of the same recording, and each open-loop
recording's robot log a ROS 2 bag written with ``mcap_ros2`` (JointState, WrenchStamped,
String markers carrying the lab's labels, on the robot's own clock); sub-03's closed loop
has no robot log. The manifest maps the labels with a dataset ``markers:`` block and
per-participant overrides. Checked: the deep check's marker counts per role; the run
completes, epochs every task recording, computes behaviour from the bags (σ from the joint
angles as the arm model gives it; force and acceleration as the log holds them), lists the
recording without a robot log with its reason in ``exclusions.tsv`` and the report, and
writes a BIDS derivative dataset (tests/helpers/bids_names.py).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from bids_names import derivative_problems
from io_headers import xdf_with_channel_labels
from ros2_bags import reach_angles, write_ros2_bag
from test_markers import lab_brainvision

from pipeline.arm import UR10, sigma_and_wrist
from pipeline.config.parameters import Parameters
from pipeline.io.eeg import read_raw
from pipeline.io.robot import read_robot_log
from pipeline.io.robot_source import RobotSource
from stats.group_tables import NO_ROBOT_LOG_REASON

pytestmark = pytest.mark.slow

#: How long each robot log runs before its EEG recording starts (s): the EEG-to-robot clock offset.
ROBOT_LEAD_S = {"01": 2.25, "02": 1.5, "03": 4.0}
#: The lab's labels of each participant's recordings, as MNE reads them from the EEG.
LAB_MARKERS = textwrap.dedent("""\
    markers:
      sigma_q: {regex: "S 14$"}
      sigma_half: {regex: "S 12$"}
      sigma_quarter: {regex: "S 13$"}
      trial_start: {regex: "S 11$"}
""")
#: clock_resets.xdf's EEG stream, and the labels of its 8 channels (a lab's own choice of sites).
XDF_EEG_STREAM, XDF_CHANNELS = 2, ("Fz", "Cz", "Pz", "F3", "F4", "C3", "C4", "Oz")


def force(t: np.ndarray) -> np.ndarray:
    """The human's force the bags' wrench sensor logs (N), varying as a hand's does."""
    return np.column_stack([3.0 + np.sin(t), np.zeros(len(t)), 4.0 + np.cos(0.7 * t)])


def neuroadapt(*args: str, cwd: Path, timeout: float) -> tuple[int, str]:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PYTHONPATH": str(Path(__file__).resolve().parents[2])}
    result = subprocess.run([sys.executable, "-m", "pipeline.cli", *args], cwd=cwd, env=env, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, timeout=timeout, check=False)
    return result.returncode, result.stdout


def bag_for(eeg: Path, bag: Path, participant: str) -> Path:
    """A ROS 2 bag of the session: joint states and wrench at 125 Hz from :data:`ROBOT_LEAD_S` before the
    recording to 1 s after it, the EEG's markers (the lab's own labels, without MNE's ``Stimulus/`` prefix)
    at the robot clock's times (a bag's times count from its first message)."""
    raw = read_raw(eeg, preload=False)
    lead = ROBOT_LEAD_S[participant]
    t = np.arange(int((lead + raw.n_times / raw.info["sfreq"] + 1.0) * 125)) / 125.0
    q = reach_angles(t, duration_s=4.0)
    markers = [(float(onset) + lead, label.removeprefix("Stimulus/"))
               for onset, label in zip(raw.annotations.onset, raw.annotations.description)
               if not label.endswith("boundary")]
    return write_ros2_bag(bag, t, q, force(t), markers)


def build_lab_dataset(real: Path, root: Path) -> Path:
    """The lab's dataset in ``root`` and its manifest; returns the manifest."""
    for participant in ("01", "02", "03"):
        for folder in ("eeg", "beh"):
            (root / f"sub-{participant}" / folder).mkdir(parents=True)
    # sub-01: BrainVision with S 11 … S 14 (a folder per recording: the header names its files)
    bva = {role: lab_brainvision(real, root / "sub-01" / "eeg" / role, {1: 11, 2: 12, 3: 13, 4: 14})
           for role in ("eyesopen", "openloop")}
    # sub-02: BDF; sub-03: XDF, its EEG stream's header naming the cap's channels as a lab's LabRecorder file
    # does (clock_resets.xdf's has none). Their names carry no BIDS entities: the default task labels apply.
    for role in ("eyesopen", "openloop"):
        shutil.copyfile(real / "test.bdf", root / "sub-02" / "eeg" / f"{role}.bdf")
    xdf = xdf_with_channel_labels((real / "xdf-examples" / "clock_resets.xdf").read_bytes(), XDF_EEG_STREAM,
                                  list(XDF_CHANNELS))
    for role in ("eyesopen", "openloop", "closedloop"):
        (root / "sub-03" / "eeg" / f"{role}.xdf").write_bytes(xdf)
    bags = {participant: bag_for(eeg, root / f"sub-{participant}" / "beh" / "openloop.mcap", participant)
            for participant, eeg in (("01", bva["openloop"]), ("02", root / "sub-02" / "eeg" / "openloop.bdf"),
                                     ("03", root / "sub-03" / "eeg" / "openloop.xdf"))}
    assert all(path.is_file() for path in bags.values())
    manifest = root.parent / "lab.yaml"
    manifest.write_text(LAB_MARKERS + textwrap.dedent("""\
        dataset: {root: lab, derivatives: lab/derivatives}
        parameters:
          epochs: {segment_span: recording}
          asr: {burst_rejection: false, window_criterion: null}
        participants:
          - id: "01"
            recordings:
              eyesopen: {eeg: sub-01/eeg/eyesopen/testbva.vhdr}
              openloop: {eeg: sub-01/eeg/openloop/testbva.vhdr, robot: sub-01/beh/openloop.mcap}
          - id: "02"
            markers: {sigma_q: 254, sigma_half: 255}
            recordings:
              eyesopen: {eeg: sub-02/eeg/eyesopen.bdf}
              openloop: {eeg: sub-02/eeg/openloop.bdf, robot: sub-02/beh/openloop.mcap}
          - id: "03"
            markers:
              sigma_q: Marker
              sigma_half: {regex: "^Test"}
              trial_start: Blah
            recordings:
              eyesopen: {eeg: sub-03/eeg/eyesopen.xdf}
              openloop: {eeg: sub-03/eeg/openloop.xdf, robot: sub-03/beh/openloop.mcap}
              closedloop: {eeg: sub-03/eeg/closedloop.xdf}
    """))
    return manifest


@pytest.fixture(scope="module")
def lab(real_data, tmp_path_factory) -> tuple[Path, Path]:
    folder = tmp_path_factory.mktemp("lab")
    return folder, build_lab_dataset(real_data.resolve(), folder / "lab")


def test_check_manifest_deep_lists_the_markers_found_per_role(lab):
    folder, manifest = lab
    status, output = neuroadapt("check-manifest", str(manifest), "--deep", cwd=folder, timeout=600)
    assert status == 0, output
    assert "sub-01 openloop eeg: sigma_q 12, sigma_half 1, sigma_quarter 1, sigma_eighth 0, trial_start 2, " \
           "trial_end 0" in output
    assert "sub-01 openloop robot: sigma_q 12, sigma_half 1, sigma_quarter 1" in output
    assert "sub-02 openloop eeg: sigma_q 40, sigma_half 40, sigma_quarter 0, sigma_eighth 0, trial_start 0, " \
           "trial_end 0" in output
    assert "sub-02 openloop robot: sigma_q 40, sigma_half 40" in output
    assert "sub-03 openloop eeg: sigma_q 27, sigma_half 90, sigma_quarter 0, sigma_eighth 0, trial_start 25" in output
    assert "sub-03 closedloop eeg: sigma_q 27, sigma_half 90" in output
    assert "sub-03 closedloop robot" not in output


def test_neuroadapt_run_analyses_the_lab_dataset(lab):
    folder, manifest = lab
    status, output = neuroadapt("run", "--manifest", str(manifest), "--cores", "2", cwd=folder, timeout=3000)
    assert status == 0, output[-6000:]
    out = folder / "lab" / "derivatives" / "neuroadapt"

    # Every task recording is epoched: the two with a robot log aligned to it, the one without from its markers.
    records = {(p, role): pd.read_json(path, typ="series") for p, role, path in (
        (p, role, next(out.glob(f"sub-{p}/eeg/sub-{p}_task-singularity_acq-{role}_desc-epochs_eeg.json")))
        for p, role in (("01", "openloop"), ("02", "openloop"), ("03", "openloop"), ("03", "closedloop")))}
    assert {key: record["status"] for key, record in records.items()} == dict.fromkeys(records, "ok")
    for participant in ("01", "02", "03"):
        alignment = records[participant, "openloop"]["alignment"]
        # to half a sample of the slowest recording (XDF, 100 Hz): an EEG marker counts from its sample
        assert alignment["offset_s"] == pytest.approx(ROBOT_LEAD_S[participant], abs=5e-3)
    assert records["03", "closedloop"]["alignment"] is None
    # one epoch per σ-role marker (sub-02's last ends past the recording: MNE drops it as too short)
    assert records["01", "openloop"]["n_epochs"] == 12 + 1 + 1
    assert records["02", "openloop"]["n_epochs"] + records["02", "openloop"]["n_dropped"] == 40 + 40
    assert records["03", "openloop"]["n_epochs"] == records["03", "closedloop"]["n_epochs"] == 27 + 90

    # Behaviour from the ROS 2 bags: σ from the joint angles equals the arm model's; force and acceleration
    # as the log gives them; none for the recording without a log.
    behaviour = pd.read_csv(out / "group" / "behaviour.tsv", sep="\t", dtype={"participant": str})
    assert set(zip(behaviour["participant"], behaviour["condition"])) == {
        ("01", "openloop"), ("02", "openloop"), ("03", "openloop")}
    samples = pd.read_csv(out / "group" / "behaviour-samples.tsv.gz", sep="\t", dtype={"participant": str})
    # the bags' times count from their first message, the joint state at t = 0 of force()
    np.testing.assert_allclose(samples["force"], np.linalg.norm(force(samples["t"].to_numpy()), axis=1), rtol=1e-9)
    for participant in ("01", "02", "03"):
        bag = folder / "lab" / f"sub-{participant}" / "beh" / "openloop.mcap"
        log = read_robot_log(bag, source=RobotSource(), params=Parameters().robot_log)
        sigma, _ = sigma_and_wrist(log.state[[f"q{i}" for i in range(1, 7)]].to_numpy(), UR10)
        np.testing.assert_allclose(log.state["sigma"], sigma, rtol=1e-12)
        mine = samples[samples["participant"] == participant]
        expected = np.linalg.norm(log.state.set_index("t").loc[mine["t"], ["ax", "ay", "az"]].to_numpy(), axis=1)
        np.testing.assert_allclose(mine["acceleration"], expected, rtol=1e-9)

    # The recording without a robot log: its reason in the exclusions and the report, and the run still succeeds.
    exclusions = pd.read_csv(out / "group" / "exclusions.tsv", sep="\t", dtype=str, keep_default_na=False)
    assert exclusions.to_dict("records") == [{"participant": "03", "condition": "closedloop", "scope": "behaviour",
                                              "stage": "behaviour", "status": "missing",
                                              "reason": NO_ROBOT_LOG_REASON}]
    report = (out / "report.html").read_text()
    assert "No robot log (EEG analysed, no behaviour): sub-03 closedloop (behaviour)." in report
    bandpower = pd.read_csv(out / "group" / "bandpower.tsv", sep="\t", dtype={"participant": str})
    assert ("03", "closedloop") in set(zip(bandpower["participant"], bandpower["condition"]))

    # A BIDS derivative dataset, and no copy of any recording in it.
    assert derivative_problems(out) == []
    assert not list(out.rglob("*desc-import*.fif"))
    assert not (out / "benchmarks").exists() and (out.parent / "neuroadapt-benchmarks").is_dir()
