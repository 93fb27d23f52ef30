"""The manifest's deep check (it opens the files), and its markers and robot blocks."""

from __future__ import annotations

import re
from pathlib import Path

from manifest_files import dataset  # noqa: F401 (a fixture)
from manifest_files import problem_at, problems_of, touch, write_manifest

from pipeline.cli import main
from pipeline.config.check import load_manifest
from pipeline.config.describe import describe_manifest

PROJECT_ROOT = Path(__file__).resolve().parents[3]


def test_deep_check_passes_on_readable_files(tmp_path, real_data, capsys):
    import shutil

    for name in ("test.bdf", "testbva.vhdr", "testbva.vmrk", "testbva.dat"):
        shutil.copyfile(real_data / name, tmp_path / name)
    path = write_manifest(tmp_path, """
        dataset: {root: .}
        participants:
          - id: "01"
            recordings:
              eyesopen: {eeg: test.bdf}
              eyesclosed: {eeg: testbva.vhdr}
    """)
    assert main(["check-manifest", "--deep", str(path)]) == 0
    assert "Participants:  1 (1 included, 0 excluded)" in capsys.readouterr().out


def test_deep_check_on_a_simulated_dataset(tmp_path, monkeypatch, capsys):
    """The simulator's own files pass the deep check (no false alarm on the pipeline's data); a
    closed-loop .eeg cut in half is reported at its line (pybv writes no DataPoints: the markers
    that now lie beyond the data show the cut)."""
    from pipeline.simulate.dataset import simulate_dataset
    from pipeline.simulate.presets import PRESETS, Preset

    tiny = Preset("tiny", n_participants=2, n_female=1, age_range=(20, 30), n_corrupted=1, baseline_s=10.0,
                  openloop_s=20.0, closedloop_trials=2, flat_channel_participants=1, noisy_channel_participants=1,
                  pretraining_participants=2, pretraining_per_class=6)
    monkeypatch.setitem(PRESETS, tiny.name, tiny)
    simulated = simulate_dataset(tiny.name, tmp_path / "sim", seed=3)
    text = re.sub(r"simulate:\n(  .*\n)+", "", simulated.read_text())  # check the files as a lab's
    path = write_manifest(tmp_path / "sim", text, name="lab.yaml")
    assert main(["check-manifest", "--deep", str(path)]) == 0
    capsys.readouterr()

    manifest = load_manifest(path)
    closedloop = manifest.participants[1].recordings["closedloop"]
    eeg = closedloop.eeg.with_suffix(".eeg")
    eeg.write_bytes(eeg.read_bytes()[:eeg.stat().st_size // 2])
    assert main(["check-manifest", "--deep", str(path)]) == 2
    err = capsys.readouterr().err
    line = next(i + 1 for i, text_line in enumerate(text.splitlines())
                if text_line.strip() == f"eeg: {closedloop.eeg.relative_to(manifest.root)}")
    assert "1 problem in the manifest" in err
    problem = f"  - participants[1].recordings.closedloop.eeg (line {line}): {eeg.with_suffix('.vmrk')}: a marker"
    assert problem in err and "beyond the data's" in err and "cut short" in err


def test_markers_mapping_for_the_dataset_and_per_participant(tmp_path, dataset):
    from pipeline.markers import MarkerMapping, MarkerRule

    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        markers:
          sigma_q: "Stimulus/S 11"
          sigma_half: [12, "Stimulus/S 12"]
          trial_start: {regex: "^Stimulus/S 1[0-9]0$"}
        participants:
          - id: "01"
            recordings:
              eyesopen: {eeg: sub-01/eo.vhdr}
              openloop: {eeg: sub-01/ol.vhdr, robot: sub-01/ol.mcap}
          - id: "02"
            recordings:
              eyesopen: {eeg: sub-02/eo.vhdr}
            markers: {sigma_q: Marker, trial_end: [255]}
    """)
    manifest = load_manifest(path)
    first = MarkerMapping((MarkerRule("sigma_q", ("Stimulus/S 11",)),
                           MarkerRule("sigma_half", ("12", "Stimulus/S 12")),
                           MarkerRule("trial_start", patterns=("^Stimulus/S 1[0-9]0$",))))
    one, two = manifest.participants
    assert one.recordings["openloop"].markers == first == one.recordings["eyesopen"].markers
    assert two.recordings["eyesopen"].markers == MarkerMapping((
        MarkerRule("sigma_q", ("Marker",)), first.rules[1], first.rules[2], MarkerRule("trial_end", ("255",))))
    assert "Markers:       the lab's labels for sigma_half, sigma_q, trial_end, trial_start (2 mappings" in \
        describe_manifest(manifest)
    no_markers = load_manifest(write_manifest(tmp_path, """
        dataset: {root: rec}
        participants: [{id: "01", recordings: {eyesopen: {eeg: sub-01/eo.vhdr}}}]
    """, name="plain.yaml"))
    assert no_markers.participants[0].recordings["eyesopen"].markers is None


def test_markers_problems_are_listed_together(tmp_path, dataset):
    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        markers:
          sigma_quater: "S 13"
          sigma_q: ["Stimulus/S 11", {regex: "S 1["}]
          sigma_half: "Stimulus/S 11"
          trial_end: 2.5
        participants:
          - id: "01"
            recordings:
              eyesopen: {eeg: sub-01/eo.vhdr}
            markers:
              trial_start: {regex: "^Stimulus/S 12$"}
              sigma_eighth: "Stimulus/S 12"
    """)
    problems = problems_of(path)
    assert len(problems) == 5, problems
    assert "unknown key 'sigma_quater' (did you mean 'sigma_quarter'?)" in problem_at(problems, "markers.sigma_quater")
    invalid = problem_at(problems, "markers.sigma_q[1]")
    assert "(line 5)" in invalid and "invalid regular expression 'S 1['" in invalid
    trial_end = problem_at(problems, "markers.trial_end")
    assert "(line 7)" in trial_end and "not a number (2.5)" in trial_end
    assert "'Stimulus/S 11' is mapped to sigma_q and sigma_half" in problem_at(problems, "markers")
    assert "'Stimulus/S 12' is mapped to sigma_eighth and trial_start" in problem_at(
        problems, "participants[0].markers")


def test_robot_block(tmp_path, dataset):
    from pipeline.io.robot_source import RobotSource

    touch(dataset, "sub-01/ol.csv")
    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        robot:
          arm: ur5e
          joint_states: /ur/joint_states
          columns: {t: time, fx: Fx}
        participants:
          - id: "01"
            recordings:
              openloop: {eeg: sub-01/ol.vhdr, robot: sub-01/ol.csv}
    """)
    manifest = load_manifest(path)
    assert manifest.robot == RobotSource(arm="ur5e", joint_states="/ur/joint_states",
                                         columns=(("t", "time"), ("fx", "Fx")))
    assert manifest.robot.column("fx") == "Fx" and manifest.robot.column("fy") == "fy"
    bad = write_manifest(tmp_path, """
        dataset: {root: rec}
        robot: {arm: ur3, joints: [a, b], columns: {tt: time}, wrench: ""}
        participants:
          - id: "01"
            recordings:
              openloop: {eeg: sub-01/ol.vhdr, robot: sub-01/ol.vhdr}
    """, name="bad.yaml")
    problems = problems_of(bad)
    assert len(problems) == 5, problems
    assert "unknown arm 'ur3': choose one of ur10, ur10e, ur5e" in problem_at(problems, "robot.arm")
    assert "must be a list of 6 different joint names" in problem_at(problems, "robot.joints")
    assert "unknown key 'tt' (did you mean 't'?)" in problem_at(problems, "robot.columns.tt")
    assert "must be non-empty text" in problem_at(problems, "robot.wrench")
    assert "a robot log is an .mcap file (ours or a ROS 2 bag) or a" in problem_at(
        problems, "participants[0].recordings.openloop.robot")


def test_deep_check_counts_markers_per_role(tmp_path, real_data, capsys):
    """A lab's recordings: BDF trigger codes, BrainVision codes, XDF strings, a ROS 2 bag's String markers."""
    import shutil

    import numpy as np

    from pipeline.config.deep import marker_counts
    from ros2_bags import reach_trajectory, write_ros2_bag

    for name in ("test.bdf", "testbva.vhdr", "testbva.vmrk", "testbva.dat"):
        shutil.copyfile(real_data / name, tmp_path / name)
    shutil.copyfile(real_data / "xdf-examples" / "clock_resets.xdf", tmp_path / "clock_resets.xdf")
    t, q = reach_trajectory(duration_s=2.0, rate_hz=125.0)
    write_ros2_bag(tmp_path / "ol.mcap", t, q, np.ones((len(t), 3)), [(0.1, "255"), (0.5, "254"), (1.5, "254")])
    path = write_manifest(tmp_path, """
        dataset: {root: .}
        markers:
          trial_start: 255
          sigma_q: [254, "Stimulus/S  4"]
          sigma_half: {regex: "^Test"}
        participants:
          - id: "01"
            recordings:
              eyesopen: {eeg: testbva.vhdr}
              openloop: {eeg: test.bdf, robot: ol.mcap}
    """)
    assert main(["check-manifest", "--deep", str(path)]) == 0
    out = capsys.readouterr().out
    assert ("sub-01 eyesopen eeg: sigma_q 12, sigma_half 0, sigma_quarter 0, sigma_eighth 0, trial_start 0, "
            "trial_end 0") in out
    assert "sub-01 openloop eeg: sigma_q 40, sigma_half 0, sigma_quarter 0, sigma_eighth 0, trial_start 40," in out
    assert "sub-01 openloop robot: sigma_q 2, sigma_half 0, sigma_quarter 0, sigma_eighth 0, trial_start 1," in out
    # the XDF example has no EEG on the montage (the deep check refuses it), but its strings are counted
    with_xdf = load_manifest(write_manifest(tmp_path, path.read_text().replace(
        "eyesopen: {eeg: testbva.vhdr}", "eyesopen: {eeg: testbva.vhdr}\n      eyesclosed: {eeg: clock_resets.xdf}"),
        name="xdf.yaml"))
    xdf = next(row for row in marker_counts(with_xdf) if row["role"] == "eyesclosed")
    assert xdf["counts"] == {"sigma_q": 0, "sigma_half": 90, "sigma_quarter": 0, "sigma_eighth": 0,
                             "trial_start": 0, "trial_end": 0}
    # without the mapping the BDF's codes are no σ markers: the deep check says so and where to map them
    path.write_text(re.sub(r"markers:\n(  .*\n)+", "", path.read_text()))
    assert main(["check-manifest", "--deep", str(path)]) == 2
    err = capsys.readouterr().err
    assert "test.bdf: no σ-threshold markers" in err and "found ['254', '255']" in err and "markers:" in err


def test_readme_markers_and_robot_blocks_are_valid(tmp_path):
    """The README's markers: and robot: examples, added to its manifest, load as they read."""
    from pipeline.io.robot_source import RobotSource

    section = (PROJECT_ROOT / "README.md").read_text().split("## Your own recordings", 1)[1]
    blocks = [block.split("```", 1)[0] for block in section.split("```yaml\n")[1:]]
    example, markers, robot = blocks[0], *(b for b in blocks if b.startswith(("markers:", "robot:")))
    example = example.replace("/data/my-study", str(tmp_path / "my-study"))
    touch(tmp_path / "my-study", *re.findall(r"(?:eeg|robot): ([^,}]+)", example), "phenotype/questionnaire.tsv")
    manifest = load_manifest(write_manifest(tmp_path, example + markers + robot))
    mapping = manifest.participants[0].recordings["openloop"].markers
    assert mapping.roles == ("sigma_q", "sigma_half", "trial_start", "trial_end")
    from pipeline.markers import map_markers

    assert map_markers(["Stimulus/S 11", "12", "Stimulus/S 120", "end of trial", "Stimulus/S 13"], mapping) == [
        "sigma_q", "sigma_half", "trial_start", "trial_end", "Stimulus/S 13"]
    assert manifest.robot == RobotSource(columns=(("t", "time"), ("q1", "base"), ("fx", "Fx"), ("label", "event")))


def test_deep_check_names_a_ros2_bags_own_topics(tmp_path, real_data):
    import shutil

    import numpy as np

    from pipeline.config.deep import deep_problems
    from ros2_bags import reach_trajectory, write_ros2_bag

    shutil.copyfile(real_data / "test.bdf", tmp_path / "test.bdf")
    t, q = reach_trajectory(duration_s=1.0, rate_hz=125.0)
    write_ros2_bag(tmp_path / "ol.mcap", t, q, np.ones((len(t), 3)), [], marker_topic="/events")
    path = write_manifest(tmp_path, """
        dataset: {root: .}
        markers: {sigma_q: 254}
        robot: {markers: /lab/events}
        participants:
          - id: "01"
            recordings:
              openloop: {eeg: test.bdf, robot: ol.mcap}
    """)
    problems = deep_problems(load_manifest(path))
    assert problems == [f"participants[0].recordings.openloop.robot (line 8): {tmp_path / 'ol.mcap'}: no markers on "
                        "the topic /lab/events, which the epochs stage aligns the EEG by"]
