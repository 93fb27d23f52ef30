"""The bad-input catalogue, files: damaged EEG files and robot logs (``inspect``), and ``clean``'s wrong inputs
and outputs, each refused in one line (``tests/helpers/bad_inputs.py`` says how a case is judged)."""

from __future__ import annotations

import os
import re
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
from bad_inputs import (Case, check_refused_in_one_line, copy_brainvision, copy_real, edf_field, edit_bytes,
                        eeglab_with_fdt, fif_copy, registry, robot_log, xdf_copy)

from pipeline.cli import main

CASES, case = registry()


# --- damaged EEG files: `inspect` ---------------------------------------------------------------


@case
def edf_cut_mid_data(tmp):
    path = edit_bytes(copy_real(tmp, "test.edf"), lambda b: b[:len(b) // 2 + 7])
    return Case(["inspect", str(path)], path, ("truncated", "60 data records"))


@case
def edf_record_count_beyond_file(tmp):
    path = edit_bytes(copy_real(tmp, "test.edf"), lambda b: edf_field(b, 236, 8, "120"))
    return Case(["inspect", str(path)], path, ("truncated", "120 data records", "60.00 records"))


@case
def edf_bytes_beyond_its_records(tmp):
    path = edit_bytes(copy_real(tmp, "test.edf"), lambda b: b + b[4352:4352 + 8192])
    return Case(["inspect", str(path)], path, ("8192 bytes beyond",))


@case
def edf_record_count_below_file(tmp):
    path = edit_bytes(copy_real(tmp, "test.edf"), lambda b: edf_field(b, 236, 8, "30"))
    return Case(["inspect", str(path)], path, ("beyond the data records", "30 data records"))


@case
def edf_header_sizes_not_numbers(tmp):
    path = edit_bytes(copy_real(tmp, "test.edf"), lambda b: edf_field(b, 252, 4, "xx"))
    return Case(["inspect", str(path)], path, ("not a readable EDF file",))


@case
def bdf_cut_mid_record(tmp):
    path = edit_bytes(copy_real(tmp, "test.bdf"), lambda b: b[:len(b) // 2])
    return Case(["inspect", str(path)], path, ("truncated", "whole number"))


@case
def bdf_record_count_beyond_file(tmp):
    path = edit_bytes(copy_real(tmp, "test.bdf"), lambda b: edf_field(b, 236, 8, "90"))
    return Case(["inspect", str(path)], path, ("truncated", "90 data records"))


@case
def brainvision_int16_header_over_float32_data(tmp):
    vhdr = edit_bytes(copy_brainvision(tmp), lambda b: b.replace(b"IEEE_FLOAT_32", b"INT_16"))
    return Case(["inspect", str(vhdr)], tmp / "testbva.dat", ("larger than its header says", "INT_16"))


@case
def brainvision_data_cut(tmp):
    copy_brainvision(tmp)
    data = edit_bytes(tmp / "testbva.dat", lambda b: b[:100_000])
    return Case(["inspect", str(tmp / "testbva.vhdr")], data, ("truncated", "2112 samples"))


@case
def brainvision_data_missing(tmp):
    vhdr = copy_brainvision(tmp)
    (tmp / "testbva.dat").unlink()
    return Case(["inspect", str(vhdr)], vhdr, ("testbva.dat", "missing"))


@case
def brainvision_markers_beyond_data_without_datapoints(tmp):
    vhdr = edit_bytes(copy_brainvision(tmp), lambda b: re.sub(rb"DataPoints=\d+\r?\n", b"", b))
    edit_bytes(tmp / "testbva.dat", lambda b: b[:32 * 4 * 500])
    return Case(["inspect", str(vhdr)], tmp / "testbva.vmrk", ("beyond the data's 500 samples",))


@case
def brainvision_not_a_header(tmp):
    vhdr = tmp / "garbage.vhdr"
    vhdr.write_bytes(b"\x00\x01 not a header at all\n")
    return Case(["inspect", str(vhdr)], vhdr, ("not a BrainVision header",))


@case
def brainvision_utf8_codepage_not_utf8(tmp):
    vhdr = edit_bytes(copy_brainvision(tmp), lambda b: b.replace(b"[Common Infos]\n", b"[Common Infos]\n"
                                                                  b"Codepage=UTF-8\n; caf\xe9\n"))
    return Case(["inspect", str(vhdr)], vhdr, ("Codepage=UTF-8", "not UTF-8"))


@case
def brainvision_nan_samples(tmp):
    copy_brainvision(tmp)
    edit_bytes(tmp / "testbva.dat", lambda b: b[:4000] + np.float32(np.nan).tobytes() + b[4004:])
    return Case(["inspect", str(tmp / "testbva.vhdr")], tmp / "testbva.vhdr", ("NaN",))


@case
def fif_truncated(tmp):
    path = edit_bytes(fif_copy(tmp), lambda b: b[:len(b) // 2])
    return Case(["inspect", str(path)], path, ("cut short or corrupt",))


@case
def fif_empty(tmp):
    path = tmp / "empty_raw.fif"
    path.write_bytes(b"")
    return Case(["inspect", str(path)], path, ("empty (0 bytes)",))


@case
def fif_garbage(tmp):
    path = tmp / "garbage_raw.fif"
    path.write_bytes(os.urandom(4096))
    return Case(["inspect", str(path)], path, ("not a readable FIF file",))


@case
def xdf_cut(tmp):
    path = edit_bytes(xdf_copy(tmp), lambda b: b[:len(b) // 2])
    return Case(["inspect", str(path)], path, ("cut short", "no footer"))


def xdf_samples_chunk(data: bytes) -> int:
    """Where the tag of the middle Samples chunk (tag 3) of an XDF file starts."""
    offsets, pos = [], 4  # each chunk: its length's width (1, 4 or 8), the length, a 2-byte tag, the content
    while pos < len(data):
        offsets.append(pos)
        pos += 1 + data[pos] + int.from_bytes(data[pos + 1:pos + 1 + data[pos]], "little")
    tags = [o + 1 + data[o] for o in offsets]
    samples = [t for t in tags if int.from_bytes(data[t:t + 2], "little") == 3]
    return samples[len(samples) // 2]


@case
def xdf_samples_chunk_damaged(tmp):
    """A samples chunk overwritten: pyxdf logs the corruption and skips ahead (data lost)."""
    path = xdf_copy(tmp)
    data = path.read_bytes()
    content = xdf_samples_chunk(data) + 2
    path.write_bytes(data[:content] + b"\xff" * 20 + data[content + 20:])
    return Case(["inspect", str(path)], path, ("corrupt", "XDF file corruption"))


@case
def xdf_samples_chunk_of_unknown_tag(tmp):
    """pyxdf skips a chunk whose tag it does not know, silently: the footer's sample count shows the loss."""
    path = xdf_copy(tmp)
    data = path.read_bytes()
    tag = xdf_samples_chunk(data)
    path.write_bytes(data[:tag] + (99).to_bytes(2, "little") + data[tag + 2:])
    return Case(["inspect", str(path)], path, ("holds 9040 samples", "footer announces 9519"))


@case
def xdf_header_only(tmp):
    path = edit_bytes(xdf_copy(tmp), lambda b: b[:100])
    return Case(["inspect", str(path)], path, ("not a readable XDF file",))


@case
def xdf_not_xdf(tmp):
    path = tmp / "noise.xdf"
    path.write_bytes(b"this is not XDF" * 10)
    return Case(["inspect", str(path)], path, ("not a readable XDF file",))


@case
def eeg_file_is_a_folder(tmp):
    path = tmp / "rec.edf"
    path.mkdir()
    return Case(["inspect", str(path)], path, ("is a folder",))


@case
def eeg_file_missing(tmp):
    return Case(["inspect", str(tmp / "absent.bdf")], tmp / "absent.bdf", ("no such file",))


@case
def unsupported_extension(tmp):
    path = tmp / "recording.txt"
    path.write_text("1 2 3\n")
    return Case(["inspect", str(path)], path, ("unsupported file type",))


@case
def eeglab_fdt_longer_than_announced(tmp):
    path = eeglab_with_fdt(tmp)
    edit_bytes(tmp / "rec.fdt", lambda b: b + b[:4096])
    return Case(["inspect", str(path)], tmp / "rec.fdt", ("larger than its header says", "16 channels × 15360"))


@case
def eeglab_fdt_cut(tmp):
    path = eeglab_with_fdt(tmp)
    edit_bytes(tmp / "rec.fdt", lambda b: b[:len(b) // 2])
    return Case(["inspect", str(path)], tmp / "rec.fdt", ("truncated", "983040 bytes"))


@case
def eeglab_fdt_missing(tmp):
    path = eeglab_with_fdt(tmp)
    (tmp / "rec.fdt").unlink()
    return Case(["inspect", str(path)], path, ("rec.fdt is missing",))


# --- damaged robot logs: `inspect` --------------------------------------------------------------


@case
def mcap_zstd_chunk_damaged(tmp):
    def damage(data: bytes) -> bytes:
        middle = len(data) // 3
        return data[:middle] + bytes(b ^ 0x5A for b in data[middle:middle + 40]) + data[middle + 40:]

    path = edit_bytes(robot_log(tmp / "robot.mcap", 5000), damage)
    return Case(["inspect", str(path)], path, ("not a readable MCAP file",))


@case
def mcap_truncated(tmp):
    path = edit_bytes(robot_log(tmp / "robot.mcap"), lambda b: b[:len(b) // 2])
    return Case(["inspect", str(path)], path, ("not a readable MCAP file",))


@case
def mcap_empty(tmp):
    path = tmp / "robot.mcap"
    path.write_bytes(b"")
    return Case(["inspect", str(path)], path, ("not a readable MCAP file",))


def ros2_bag(path: Path) -> Path:
    """A lab's ROS 2 bag (JointState, WrenchStamped, String) written with mcap_ros2's writer."""
    from ros2_bags import reach_trajectory, write_ros2_bag

    t, q = reach_trajectory(duration_s=10.0, rate_hz=500.0)
    return write_ros2_bag(path, t, q, np.ones((len(t), 3)), [(1.0, "trial_start"), (9.0, "trial_end")])


@case
def ros2_bag_truncated(tmp):
    path = edit_bytes(ros2_bag(tmp / "bag.mcap"), lambda b: b[:len(b) // 2])
    return Case(["inspect", str(path)], path, ("not a readable ROS 2 bag", "cut short or corrupt"))


@case
def ros2_bag_chunk_damaged(tmp):
    def damage(data: bytes) -> bytes:
        middle = len(data) // 3
        return data[:middle] + bytes(b ^ 0x5A for b in data[middle:middle + 40]) + data[middle + 40:]

    path = edit_bytes(ros2_bag(tmp / "bag.mcap"), damage)
    return Case(["inspect", str(path)], path, ("not a readable ROS 2 bag",))


# --- `clean`: wrong inputs and outputs, refused before any work ---------------------------------


@case
def clean_mcap_given_as_eeg(tmp):
    path = robot_log(tmp / "openloop.mcap")
    return Case(["clean", str(path), "--out", str(tmp / "out")], path, ("robot log (MCAP), not an EEG recording",))


@case
def clean_system_file_given_as_eeg(tmp):
    return Case(["clean", "/etc/passwd", "--out", str(tmp / "out")], "/etc/passwd", ("not an EEG recording",))


@case
def clean_edf_cut_mid_data(tmp):
    path = edit_bytes(copy_real(tmp, "test.edf"), lambda b: b[:len(b) // 3])
    return Case(["clean", str(path), "--out", str(tmp / "out")], path, ("truncated",))


@case
def clean_brainvision_int16_over_float32(tmp):
    vhdr = edit_bytes(copy_brainvision(tmp), lambda b: b.replace(b"IEEE_FLOAT_32", b"INT_16"))
    return Case(["clean", str(vhdr), "--out", str(tmp / "out")], tmp / "testbva.dat", ("larger than its header",))


@case
def clean_out_is_an_existing_file(tmp):
    out = tmp / "out.txt"
    out.write_text("keep me\n")
    return Case(["clean", str(copy_real(tmp, "test.edf")), "--out", str(out)], out, ("is a file, not a folder",))


@case
def clean_out_below_a_file(tmp):
    blocker = tmp / "results"
    blocker.write_text("keep me\n")
    out = blocker / "cleaned"
    return Case(["clean", str(copy_real(tmp, "test.edf")), "--out", str(out)], out, (f"below the file {blocker}",))


@case
def clean_out_read_only(tmp):
    read_only = tmp / "read-only"
    read_only.mkdir()
    read_only.chmod(0o555)
    prefix = [sys.executable]
    if os.geteuid() == 0:  # root writes anywhere: drop the rights that let it ignore permissions
        if shutil.which("setpriv") is None:
            pytest.skip("running as root without setpriv: a read-only folder cannot be made")
        prefix = ["setpriv", "--bounding-set=-dac_override,-dac_read_search,-fowner", sys.executable]
    return Case(["clean", str(copy_real(tmp, "test.edf")), "--out", str(read_only / "out")], read_only / "out",
                ("not writable",), subprocess_prefix=[*prefix, "-m", "pipeline.cli"])


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_refused_in_one_line(name, tmp_path, capsys):
    check_refused_in_one_line(CASES[name], tmp_path, capsys)


def test_catalogue_size():
    assert len(CASES) >= 25, len(CASES)


@pytest.mark.parametrize("build", [
    lambda tmp: copy_real(tmp, "test.edf"), lambda tmp: copy_real(tmp, "test.bdf"), copy_brainvision, fif_copy,
    xdf_copy, eeglab_with_fdt, lambda tmp: robot_log(tmp / "robot.mcap"),
], ids=["edf", "bdf", "brainvision", "fif", "xdf", "eeglab-fdt", "mcap"])
def test_the_undamaged_inputs_are_read(build, tmp_path, capsys):
    """The control of the cases above: what they damage reads before the damage."""
    path = build(tmp_path)
    assert main(["inspect", str(path)]) == 0
    assert "samples" in capsys.readouterr().out
