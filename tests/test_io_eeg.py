"""read_raw on every real recording, checked against the files' own headers."""

from __future__ import annotations

import logging

import mne
import numpy as np
import pytest
from io_headers import brainvision_facts, edf_facts

from pipeline.io.eeg import read_raw, recording_format
from pipeline.io.inspect import inspect_file
from pipeline.io.montage import montage_names, place_on_montage


def _assert_matches(raw: mne.io.BaseRaw, facts: dict) -> None:
    assert raw.info["nchan"] == facts["n_channels"]
    assert raw.info["sfreq"] == pytest.approx(facts["sfreq"])
    assert raw.n_times == facts["n_samples"]
    assert sorted(raw.annotations.description) == sorted(facts["markers"])


def test_brainvision(real_data):
    vhdr = real_data / "testbva.vhdr"
    facts = brainvision_facts(vhdr)
    raw = read_raw(vhdr)
    _assert_matches(raw, facts)
    assert raw.ch_names == facts["ch_names"]
    types = dict(zip(raw.ch_names, raw.get_channel_types()))
    assert types["Eog"] == "eog" and types["Ekg1"] == types["Ekg2"] == "ecg"
    assert sum(t == "eeg" for t in types.values()) == 29
    positions = raw.get_montage().get_positions()["ch_pos"]
    assert set(positions) == {name for name, t in types.items() if t == "eeg"}
    assert np.linalg.norm(positions["Cz"] - positions["Fz"]) > 0.03
    # the marker file's positions (1-based samples) become onsets
    first = raw.annotations[0]
    assert first["description"] == "Stimulus/S  4"
    assert first["onset"] == pytest.approx(107 / facts["sfreq"])


def test_edf(real_data):
    path = real_data / "test.edf"
    facts = edf_facts(path)
    raw = read_raw(path)
    _assert_matches(raw, facts)
    # "EEG Fp1" is renamed to its 10-20 label and placed
    assert raw.ch_names == [name.removeprefix("EEG ") for name in facts["ch_names"]]
    assert set(raw.get_channel_types()) == {"eeg"}


def test_bdf_triggers_become_annotations(real_data):
    path = real_data / "test.bdf"
    facts = edf_facts(path)
    assert facts["markers"], "the Status channel of test.bdf holds triggers"
    raw = read_raw(path)
    _assert_matches(raw, facts)
    assert raw.ch_names == facts["ch_names"]
    np.testing.assert_allclose(raw.annotations.onset, facts["marker_samples"] / facts["sfreq"], atol=1e-6)
    types = dict(zip(raw.ch_names, raw.get_channel_types()))
    assert types["Status"] == "stim"
    # BioSemi ABC names: A1/A2 are scalp sites here, not the 10-20 ear lobes
    assert types["A1"] == types["A2"] == "misc"


@pytest.mark.parametrize("suffix", ["_raw.fif", "_raw.fif.gz", ".set"])
def test_fif_and_eeglab(real_data, tmp_path, suffix):
    source = read_raw(real_data / "testbva.vhdr")
    path = tmp_path / f"copy{suffix}"
    if suffix == ".set":
        mne.export.export_raw(path, source, fmt="eeglab", verbose="error")
    else:
        source.save(path, verbose="error")
    raw = read_raw(path)
    assert raw.ch_names == source.ch_names
    assert raw.info["sfreq"] == source.info["sfreq"]
    assert raw.n_times == source.n_times
    assert list(raw.annotations.description) == list(source.annotations.description)
    np.testing.assert_allclose(raw.get_data(picks="eeg"), source.get_data(picks="eeg"), atol=1e-9)
    assert inspect_file(path)["format"] == recording_format(path)


def test_unknown_positions_warned_once_and_typed(tmp_path, caplog):
    names = ["FP1", "EEG Cz", "Fz-REF", "HEOG", "EKG", "EMG1", "STI 014", "Foo"]
    raw = mne.io.RawArray(np.zeros((len(names), 100)), mne.create_info(names, 100.0, "eeg"), verbose="error")
    path = tmp_path / "odd_raw.fif"
    raw.save(path, verbose="error")
    with caplog.at_level(logging.WARNING, logger="pipeline"):
        raw = read_raw(path)
    assert raw.ch_names == ["Fp1", "Cz", "Fz", "HEOG", "EKG", "EMG1", "STI 014", "Foo"]
    assert raw.get_channel_types() == ["eeg", "eeg", "eeg", "eog", "ecg", "emg", "stim", "misc"]
    warnings = [r for r in caplog.records if r.levelno == logging.WARNING and r.name.startswith("pipeline")]
    assert len(warnings) == 1
    message = warnings[0].getMessage()
    assert str(path) in message
    for name in ("HEOG", "EKG", "EMG1", "STI 014", "Foo"):
        assert name in message
    assert "Fp1" not in message
    assert set(raw.get_montage().get_positions()["ch_pos"]) == {"Fp1", "Cz", "Fz"}


def test_montage_matching_is_safe():
    assert montage_names(["A1", "A2", "Fz"]) == {"A1": "A1", "A2": "A2", "Fz": "Fz"}
    assert montage_names(["A1", "A2", "A3", "B1", "Fz"]) == {"Fz": "Fz"}
    # two channels that would both become Fz: neither is renamed
    assert montage_names(["FZ", "fz", "Cz"]) == {"Cz": "Cz"}
    # a rename that would collide with another channel's name is refused
    assert montage_names(["EEG Cz", "Cz"]) == {"Cz": "Cz"}


def test_place_on_montage_keeps_every_channel():
    names = ["Fz", "Cz", "x1", "Status"]
    raw = mne.io.RawArray(np.zeros((4, 10)), mne.create_info(names, 10.0, ["eeg", "eeg", "eeg", "stim"]),
                          verbose="error")
    place_on_montage(raw)
    assert raw.ch_names == names
    assert raw.get_channel_types() == ["eeg", "eeg", "misc", "stim"]
