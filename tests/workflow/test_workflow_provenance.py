"""Parameters and data as provenance: what a dry run plans after an edit, and the stage records.

The planning tests build a dataset of stand-in files, let Snakemake record every
job as done (``--touch --forceall``: metadata, params included, without running
anything), then edit one thing and ask for a dry run. Snakemake reruns a job when
the repr of its params changes, so each rule's ``params.stage`` slice decides
which jobs an edited value plans.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.config.parameters import Parameters, UndeclaredParameterError
from pipeline.errors import InputError
from pipeline.stage_record import read_record, run_recording_stage
from pipeline.outputs import recording_files
from pipeline.workflow import SNAKEFILE
from stats.group_tables import NO_ROBOT_LOG_REASON, exclusions_table

PARTICIPANTS = ("01", "02")
ROLES_HERE = ("eyesopen", "openloop")
PER_RECORDING = {"import_raw", "clean", "epochs", "psd", "behaviour"}
GROUP = {"exclusions", "group_tables", "rl_table", "dipoles", "group_stats", "figures", "report", "all"}


def _stem(participant: str, role: str) -> str:
    return f"sub-{participant}_task-x_acq-{role}"


def _write_dataset(root: Path) -> None:
    for participant in PARTICIPANTS:
        (root / f"sub-{participant}" / "beh").mkdir(parents=True)
        (root / f"sub-{participant}" / "eeg").mkdir(parents=True)
        for role in ROLES_HERE:
            base = root / f"sub-{participant}" / "eeg" / _stem(participant, role)
            (base.parent / f"{base.name}_eeg.vhdr").write_text(
                "Brain Vision Data Exchange Header File Version 1.0\n[Common Infos]\n"
                f"DataFile={base.name}_eeg.eeg\nMarkerFile={base.name}_eeg.vmrk\n")
            for suffix in ("_eeg.eeg", "_eeg.vmrk", "_events.tsv"):
                (base.parent / f"{base.name}{suffix}").write_text("stand-in\n")
        (root / f"sub-{participant}" / "beh" / f"{_stem(participant, 'openloop')}_robot.mcap").write_text("stand-in\n")


def _manifest_text(parameters: str = "") -> str:
    lines = ["dataset: {root: rec}", *([parameters] if parameters else []), "participants:"]
    for participant in PARTICIPANTS:
        lines += [f'  - id: "{participant}"', "    recordings:",
                  f"      eyesopen: {{eeg: sub-{participant}/eeg/{_stem(participant, 'eyesopen')}_eeg.vhdr}}",
                  f"      openloop: {{eeg: sub-{participant}/eeg/{_stem(participant, 'openloop')}_eeg.vhdr, "
                  f"robot: sub-{participant}/beh/{_stem(participant, 'openloop')}_robot.mcap}}"]
    return "\n".join(lines) + "\n"


def snakemake(folder: Path, *options: str) -> str:
    """Snakemake on the folder's manifest; its whole output (the plan goes to stderr)."""
    result = subprocess.run([sys.executable, "-m", "snakemake", "--snakefile", str(SNAKEFILE), "--cores", "1",
                             *options, "--config", "manifest=m.yaml"],
                            cwd=folder, capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result.stdout + result.stderr


def planned(output: str) -> set[tuple[str, str | None, str | None]]:
    """The jobs a dry run plans: (rule, participant, role), None for a group job."""
    jobs = set()
    for job in re.finditer(r"^(?:local)?rule (\w+):((?:\n    .*)*)", output, flags=re.M):
        wildcards = re.search(r"wildcards: participant=(\w+), task=\w+, role=(\w+)", job[2])
        jobs.add((job[1], *(wildcards.groups() if wildcards else (None, None))))
    return jobs


@pytest.fixture(scope="module")
def recorded(tmp_path_factory) -> Path:
    """A folder whose every job Snakemake has recorded as done (on stand-in files, which nothing reads)."""
    folder = tmp_path_factory.mktemp("plan")
    _write_dataset(folder / "rec")
    (folder / "m.yaml").write_text(_manifest_text())
    outputs = re.findall(r"^\s+output: (.+)$", snakemake(folder, "-n"), flags=re.M)
    for path in (Path(p) for line in outputs for p in line.split(", ")):
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("")
    snakemake(folder, "--touch", "--forceall")
    return folder


@pytest.fixture
def done(recorded) -> Path:
    """The recorded folder, as recorded: each test's edit (of the manifest, of a file's time) is undone after it."""
    times = {path: path.stat().st_mtime for path in (recorded / "rec").rglob("*") if path.is_file()}
    yield recorded
    (recorded / "m.yaml").write_text(_manifest_text())
    for path, mtime in times.items():
        os.utime(path, (mtime, mtime))


def test_editing_nothing_plans_nothing(done):
    assert "Nothing to be done" in snakemake(done, "-n")
    (done / "m.yaml").write_text(_manifest_text("parameters: {bandpass: {l_freq: 2.0}}"))  # the default, spelled
    assert "Nothing to be done" in snakemake(done, "-n")


def test_editing_bandpass_plans_clean_and_what_follows_not_import_screen_or_behaviour(done):
    (done / "m.yaml").write_text(_manifest_text("parameters: {bandpass: {l_freq: 1.0}}"))
    plan = snakemake(done, "-n")
    jobs = planned(plan)
    rules = {rule for rule, _, _ in jobs}
    assert rules == {"clean", "epochs", "psd", "exclusions", "group_tables", "dipoles", "group_stats", "figures",
                     "report", "all"}
    assert {(p, r) for rule, p, r in jobs if rule == "clean"} == {(p, r) for p in PARTICIPANTS for r in ROLES_HERE}
    assert "l_freq=1.0" in plan  # the new params, as Snakemake compares them


def test_editing_a_statistics_parameter_plans_only_the_group_statistics_and_what_follows(done):
    (done / "m.yaml").write_text(_manifest_text("parameters: {stats: {alpha: 0.01}}"))
    assert {rule for rule, _, _ in planned(snakemake(done, "-n"))} == {"group_stats", "figures", "report", "all"}


def test_editing_the_bands_plans_the_group_tables_not_the_spectra(done):
    (done / "m.yaml").write_text(_manifest_text("parameters: {bands: {theta: [4.0, 7.0]}}"))
    assert {rule for rule, _, _ in planned(snakemake(done, "-n"))} == {
        "group_tables", "group_stats", "figures", "report", "all"}


@pytest.mark.parametrize("suffix", ["_eeg.eeg", "_eeg.vmrk", "_events.tsv"])
def test_replacing_a_recording_file_reruns_that_recordings_chain(done, suffix):
    replaced = done / "rec" / "sub-02" / "eeg" / f"{_stem('02', 'openloop')}{suffix}"
    replaced.write_text("new data\n")
    future = replaced.stat().st_mtime + 60
    os.utime(replaced, (future, future))
    jobs = planned(snakemake(done, "-n"))
    per_recording = {(rule, p, r) for rule, p, r in jobs if p is not None}
    assert per_recording == {(rule, "02", "openloop") for rule in ("import_raw", "clean", "epochs", "psd")}
    assert {rule for rule, p, _ in jobs if p is None} == {"exclusions", "group_tables", "dipoles", "group_stats",
                                                         "figures", "report", "all"}


def test_recording_files_lists_a_brainvision_headers_companions(real_data, tmp_path):
    vhdr = real_data / "testbva.vhdr"
    files = recording_files(vhdr)
    assert files[0] == str(vhdr) and str(real_data / "testbva.dat") in files and len(files) == 3
    assert all(Path(f).is_file() for f in files)
    future = tmp_path / "sub-01_task-rest_eeg.vhdr"  # to be simulated: the names mne-bids writes
    assert recording_files(future, with_events=True) == [
        str(future), str(tmp_path / "sub-01_task-rest_eeg.eeg"), str(tmp_path / "sub-01_task-rest_eeg.vmrk"),
        str(tmp_path / "sub-01_task-rest_events.tsv")]
    assert len(recording_files(future)) == 3


def test_a_stage_reads_only_the_sections_its_rule_declared():
    params = Parameters().for_stage("psd", "epochs")
    assert params.psd.n_fft == 250 and params.epochs.n_segments == 3
    with pytest.raises(UndeclaredParameterError, match=r"parameters\.bands .*\(epochs, psd\)"):
        _ = params.bands
    with pytest.raises(UndeclaredParameterError):
        getattr(params, "stats", None)  # a default cannot hide it
    assert repr(params) == repr(Parameters().for_stage("epochs", "psd"))  # field order, whatever the call's
    assert "n_fft=250" in repr(params)
    assert params.to_dict() == {"epochs": Parameters().to_dict()["epochs"], "psd": Parameters().to_dict()["psd"]}
    with pytest.raises(TypeError):
        params["psd"] = None
    with pytest.raises(ValueError, match="nonsense"):
        Parameters().for_stage("nonsense")


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def test_a_stage_record_holds_its_provenance_or_its_failure(tmp_path):
    source, made = tmp_path / "in.txt", tmp_path / "out.txt"
    source.write_text("input")
    params = Parameters().for_stage("screen")

    def works(record: Path) -> None:
        made.write_text("output")
        record.write_text(json.dumps({"n": 3}))

    ok = run_recording_stage("screen", tmp_path / "a.json", works, inputs=[source], outputs=[made], params=params)
    assert ok == read_record(tmp_path / "a.json")
    assert ok["status"] == "ok" and ok["n"] == 3
    assert ok["outputs"] == [{"path": str(made), "sha256": _sha256(made)}]
    assert ok["provenance"]["inputs"] == [{"path": str(source), "sha256": _sha256(source)}]
    assert ok["provenance"]["parameters"] == {"screen": Parameters().to_dict()["screen"]}
    assert set(ok["provenance"]["software"]) == {"neuroadapt", "mne"}

    def fails(record: Path) -> None:
        raise InputError(source, "truncated")

    failed = run_recording_stage("clean", tmp_path / "b.json", fails, upstream=[tmp_path / "a.json"],
                                 inputs=[made], outputs=[made], params=params)
    assert failed["status"] == "failed" and failed["problem"] == {
        "stage": "clean", "status": "failed", "reason": f"{source}: truncated"}
    assert not made.exists()  # no output outlives a record that does not vouch for it

    skipped = run_recording_stage("epochs", tmp_path / "c.json", works, upstream=[tmp_path / "b.json"],
                                  outputs=[made])
    assert skipped["status"] == "skipped" and skipped["problem"] == failed["problem"] and not made.exists()
    # the first record lists an output that is now gone: a stage reading it fails, naming it
    gone = run_recording_stage("psd", tmp_path / "d.json", works, upstream=[tmp_path / "a.json"], inputs=[made])
    assert gone["status"] == "failed" and "missing, though" in gone["problem"]["reason"]


def test_exclusions_list_each_recording_once_with_its_stage_and_reason(tmp_path):
    def record(participant, role, what, status, problem=None):
        path = tmp_path / f"sub-{participant}_task-x_acq-{role}_{what}"
        path.write_text(json.dumps({"status": status, **({"problem": problem} if problem else {})}))
        return path

    cut = {"stage": "import", "status": "failed", "reason": "x.eeg: truncated"}
    base = {"stage": "psd", "status": "unusable", "reason": "the eyes-open baseline (...): screen: corrupted"}
    records = [record("01", "openloop", "desc-import_eeg.json", "failed", cut),
               record("02", "openloop", "desc-import_eeg.json", "ok"),
               record("01", "openloop", "desc-screen_eeg.json", "skipped", cut),
               record("02", "openloop", "desc-psd_eeg.json", "skipped", base),
               record("01", "openloop", "desc-behaviour_beh.json", "ok"),
               record("02", "openloop", "desc-behaviour_beh.json", "failed", cut)]
    table = exclusions_table({"09": "withdrew"}, records, no_robot_log=[("03", "closedloop")])
    assert table.to_dict("records") == [
        {"participant": "09", "condition": "all", "scope": "all", "stage": "manifest", "status": "excluded",
         "reason": "withdrew"},
        {"participant": "01", "condition": "openloop", "scope": "eeg", **cut},
        {"participant": "02", "condition": "openloop", "scope": "eeg", **base},
        {"participant": "02", "condition": "openloop", "scope": "behaviour", **cut},
        {"participant": "03", "condition": "closedloop", "scope": "behaviour", "stage": "behaviour",
         "status": "missing", "reason": NO_ROBOT_LOG_REASON}]


def test_exclusions_name_the_runs_files_relative_to_its_folder(tmp_path):
    """A reason that names one of the run's files reads the same wherever the run lies (a stored reference)."""
    folder = tmp_path / "sub-05" / "eeg"
    folder.mkdir(parents=True)
    epochs = folder / "sub-05_task-x_acq-openloop_desc-clean_epo.fif"
    record = folder / "sub-05_task-x_acq-openloop_desc-psd_eeg.json"
    record.write_text(json.dumps({"status": "failed", "problem": {"stage": "psd", "status": "failed",
                                                                  "reason": f"{epochs}: no epochs in segment T1"}}))
    table = exclusions_table({}, [record])
    assert table["reason"].tolist() == ["sub-05/eeg/sub-05_task-x_acq-openloop_desc-clean_epo.fif: no epochs in segment T1"]


def test_excluding_a_participant_plans_the_tables_that_list_exclusions(done):
    """The manifest's exclusions are params of the group rules that read them (not globals inside a job):
    editing one reruns the exclusions table and the statistics, nothing per recording."""
    text = _manifest_text().replace('  - id: "02"\n', '  - id: "02"\n    exclude: "withdrew consent"\n')
    (done / "m.yaml").write_text(text)
    rules = {rule for rule, _, _ in planned(snakemake(done, "-n"))}
    assert {"exclusions", "group_stats", "report", "all"} <= rules
    assert not rules & PER_RECORDING
