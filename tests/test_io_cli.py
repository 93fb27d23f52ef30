"""`neuroadapt inspect` on good and bad inputs: exit status 2, the file named, no traceback."""

from __future__ import annotations

import json
import logging
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import PROJECT_ROOT
from io_headers import xdf_chunks, xdf_without_streams

from pipeline.cli import main


def _copy_brainvision(real_data, folder, *, data: bool = True):
    for suffix in (".vhdr", ".vmrk") + ((".dat",) if data else ()):
        shutil.copyfile(real_data / f"testbva{suffix}", folder / f"testbva{suffix}")
    return folder / "testbva.vhdr"


def _inspect_fails(capsys, path, *words, named=None):
    status = main(["inspect", str(path)])
    err = capsys.readouterr().err
    assert status == 2
    assert str(named or path) in err
    assert "Traceback" not in err
    for word in words:
        assert word in err
    return err


def test_missing_file(capsys, tmp_path):
    _inspect_fails(capsys, tmp_path / "absent.vhdr", "no such file")


def test_unsupported_extension(capsys, tmp_path):
    path = tmp_path / "recording.txt"
    path.write_text("1 2 3\n")
    _inspect_fails(capsys, path, "unsupported")


def test_brainvision_data_file_missing(capsys, real_data, tmp_path):
    vhdr = _copy_brainvision(real_data, tmp_path, data=False)
    _inspect_fails(capsys, vhdr, "testbva.dat", "missing")


def test_brainvision_data_file_truncated(capsys, real_data, tmp_path):
    vhdr = _copy_brainvision(real_data, tmp_path)
    data = tmp_path / "testbva.dat"
    data.write_bytes(data.read_bytes()[:100_000])
    err = _inspect_fails(capsys, vhdr, "truncated", named=data)
    assert "2112 samples" in err


def test_brainvision_nan(capsys, real_data, tmp_path):
    vhdr = _copy_brainvision(real_data, tmp_path)
    data = tmp_path / "testbva.dat"
    samples = np.fromfile(data, dtype="<f4")
    samples[32 * 500 + 16] = np.nan  # sample 500 of channel 17 (Fz)
    samples.tofile(data)
    _inspect_fails(capsys, vhdr, "NaN", "Fz")


def test_xdf_cut_short(capsys, real_data, tmp_path):
    data = (real_data / "xdf-examples" / "clock_resets.xdf").read_bytes()
    for length in (3, 2000, len(data) // 2, len(data) - 100):
        path = tmp_path / f"cut_{length}.xdf"
        path.write_bytes(data[:length])
        _inspect_fails(capsys, path)


def test_xdf_without_eeg_stream(capsys, real_data, tmp_path):
    data = (real_data / "xdf-examples" / "minimal.xdf").read_bytes()
    headers = {int.from_bytes(content[:4], "little"): content[4:] for tag, content in xdf_chunks(data) if tag == 2}
    numeric = {sid for sid, xml in headers.items() if b"<channel_format>string" not in xml}
    assert numeric, "minimal.xdf has a numeric stream to leave out"
    path = tmp_path / "markers_only.xdf"
    path.write_bytes(xdf_without_streams(data, numeric))
    _inspect_fails(capsys, path, "no EEG stream")


def test_truncated_robot_log(capsys, tmp_path):
    from test_io_robot import _robot_log

    from pipeline.io.robot import write_robot_log

    path = tmp_path / "robot.mcap"
    write_robot_log(path, _robot_log())
    path.write_bytes(path.read_bytes()[:-50])
    _inspect_fails(capsys, path, "MCAP")


def test_inspect_json_keys(capsys, real_data):
    assert main(["inspect", str(real_data / "testbva.vhdr"), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert list(summary) == ["format", "n_channels", "ch_names", "sfreq", "n_samples", "duration_s",
                             "n_markers", "marker_labels"]
    assert summary["format"] == "BrainVision"
    assert summary["duration_s"] == pytest.approx(2112 / 200)


def test_inspect_robot_log(capsys, tmp_path):
    from test_io_robot import _robot_log

    from pipeline.io.robot import write_robot_log

    path = tmp_path / "robot.mcap"
    write_robot_log(path, _robot_log(n_state=250))
    assert main(["inspect", str(path), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["sfreq"] == pytest.approx(125.0)
    assert summary["n_samples"] == 250
    assert summary["ch_names"][:2] == ["t", "q1"]
    assert summary["marker_labels"] == ["sigma_q", "trial_end", "trial_start"]
    assert main(["inspect", str(path)]) == 0
    table = capsys.readouterr().out
    assert "125 Hz" in table and "250 (2.000 s)" in table


def _run_cli(*args):
    return subprocess.run([sys.executable, "-m", "pipeline.cli", *args], cwd=PROJECT_ROOT,
                          capture_output=True, text=True, timeout=120)


def test_process_exit_status_and_no_traceback(tmp_path):
    path = tmp_path / "absent.edf"
    result = _run_cli("inspect", str(path))
    assert result.returncode == 2
    assert str(path) in result.stderr
    assert "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_help_lists_subcommands():
    result = _run_cli("--help")
    assert result.returncode == 0
    for name in ("inspect", "check-manifest", "run", "clean", "simulate", "plot-trial"):
        assert name in result.stdout


@pytest.mark.slow
def test_clean_keeps_the_full_stem_and_writes_nothing_outside_its_outputs(real_data, tmp_path):
    """`clean` on session.2.bdf writes session.2_* (not session_*, which session.1.edf also gave), and
    ICLabel's onnxruntime leaves nothing under the home folder (its telemetry is off)."""
    recording = tmp_path / "in" / "session.2.bdf"
    recording.parent.mkdir()
    shutil.copyfile(real_data / "test.bdf", recording)
    out, home = tmp_path / "out", tmp_path / "home"
    out.mkdir()
    home.mkdir()
    first = out / "session.1_qc.json"  # what `clean session.1.edf --out out` left
    first.write_text('{"input": "session.1.edf"}\n')
    env = {key: value for key, value in os.environ.items()
           if key not in ("ORT_DISABLE_TELEMETRY", "XDG_CACHE_HOME", "XDG_CONFIG_HOME")}
    env.update(HOME=str(home), PYTHONPATH=str(PROJECT_ROOT), OMP_NUM_THREADS="1", MPLCONFIGDIR=str(tmp_path / "mpl"))
    done = subprocess.run([sys.executable, "-m", "pipeline.cli", "clean", str(recording), "--out", str(out)],
                          capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr
    assert sorted(p.name for p in out.iterdir()) == ["session.1_qc.json", "session.2_desc-clean_eeg.fif",
                                                      "session.2_ica.fif", "session.2_qc.json"]
    assert first.read_text() == '{"input": "session.1.edf"}\n'
    qc = json.loads((out / "session.2_qc.json").read_text())
    assert all(component["iclabel"] for component in qc["ica"]["components"])  # ICLabel (onnxruntime) ran
    assert sorted(str(p.relative_to(home)) for p in home.rglob("*")) == []


@pytest.mark.parametrize("flags", [("-v", "compare"), ("compare", "-v"), ("compare", "--verbose"),
                                   ("--debug", "compare"), ("compare", "--debug")])
def test_verbosity_flags_work_before_and_after_the_subcommand(tmp_path, flags):
    group = tmp_path / "derivatives" / "neuroadapt" / "group"
    group.mkdir(parents=True)
    (group / "bandpower.tsv").write_text("participant\tpower_db\n02\t1.5\n")
    before, command = (flags[0], flags[1]) if flags[0] != "compare" else ("", flags[0])
    args = [arg for arg in (before, command) if arg] + [str(tmp_path / "derivatives")] * 2
    if not before:
        args.append(flags[1])
    result = _run_cli(*args)
    assert result.returncode == 0, result.stderr
    assert "INFO pipeline.compare: compared 1 files" in result.stderr
    quiet = _run_cli(*[arg if arg not in ("-v", "--verbose", "--debug") else "-q" for arg in args])
    assert quiet.returncode == 0 and quiet.stderr == ""


def test_verbose_and_quiet_exclude_each_other_wherever_given():
    from pipeline.cli import build_parser, log_level

    parser = build_parser()
    for argv in (["-q", "inspect", "x.edf"], ["inspect", "x.edf", "-q"], ["inspect", "-q", "x.edf"]):
        args = parser.parse_args(argv)
        assert (args.quiet, args.verbose, args.debug, log_level(args)) == (True, False, False, logging.ERROR)
    assert log_level(parser.parse_args(["inspect", "x.edf"])) == logging.WARNING
    assert log_level(parser.parse_args(["inspect", "x.edf", "-v"])) == logging.INFO
    for argv in (["-v", "inspect", "x.edf", "-q"], ["inspect", "x.edf", "-v", "-q"]):
        with pytest.raises(SystemExit) as stop:
            main(argv)
        assert stop.value.code == 2


def test_log_lines_and_warnings_do_not_run_into_a_progress_bar(monkeypatch):
    """On a terminal, a log line written while a tqdm bar is drawn clears the bar first (tqdm.write)
    and stands on a line of its own; a Python warning is a log line too."""
    import io
    import re
    import warnings

    from tqdm import tqdm

    from pipeline.cli import terminal_logging

    class Terminal(io.StringIO):
        def isatty(self) -> bool:
            return True

    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    monkeypatch.setattr(logging.root, "handlers", [])
    monkeypatch.setattr(logging.root, "level", logging.root.level)
    with terminal_logging(logging.INFO), warnings.catch_warnings():
        warnings.simplefilter("always")
        for step in tqdm(range(3), desc="stages", disable=None, mininterval=0):
            if step == 1:
                logging.getLogger("pipeline.test").info("halfway")
                warnings.warn("a warning mid-bar", UserWarning)
    written = terminal.getvalue()
    assert "stages:  33%" in written  # the bar was drawn
    lines = re.split(r"[\r\n]", written)
    assert "INFO pipeline.test: halfway" in lines
    assert any(re.fullmatch(r"WARNING py\.warnings: .*UserWarning: a warning mid-bar", line) for line in lines)
    assert not any("stages" in line and ("halfway" in line or "mid-bar" in line) for line in lines)
    assert logging.getLogger("mne").propagate is False  # as MNE set it, once the command is done
