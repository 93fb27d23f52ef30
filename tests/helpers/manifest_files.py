"""Manifests written for the manifest tests, how their problems are read, and the dataset folder they name
(not collected; a test module imports the ``dataset`` fixture to use it)."""

from __future__ import annotations

import re
import textwrap
from pathlib import Path

import pytest

from pipeline.config.check import load_manifest
from pipeline.config.model import ManifestError

#: A simulated participant's files, as the simulator names them (``pipeline.simulate.presets.recording_paths``).
EO = "sub-01/eeg/sub-01_task-rest_acq-eyesopen_eeg.vhdr"
CL = "sub-01/eeg/sub-01_task-singularity_acq-closedloop_eeg.vhdr"
CL_ROBOT = "sub-01/beh/sub-01_task-singularity_acq-closedloop_robot.mcap"


def write_manifest(folder: Path, text: str, name: str = "manifest.yaml") -> Path:
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return path


def touch(folder: Path, *names: str) -> None:
    for name in names:
        (folder / name).parent.mkdir(parents=True, exist_ok=True)
        (folder / name).write_bytes(b"")


def problems_of(path: Path) -> list[str]:
    with pytest.raises(ManifestError) as info:
        load_manifest(path)
    assert str(path) in str(info.value)
    return list(info.value.problems)


def problem_at(problems: list[str], keypath: str) -> str:
    """The one problem reported at exactly ``keypath``."""
    matches = [line for line in problems if re.match(rf"{re.escape(keypath)}( \(line \d+\))?: ", line)]
    assert len(matches) == 1, (keypath, problems)
    return matches[0]


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    """A small dataset folder with two participants' files (empty: the manifest does not read them)."""
    root = tmp_path / "rec"
    touch(root, "sub-01/eo.vhdr", "sub-01/ol.vhdr", "sub-01/ol.mcap", "sub-02/eo.vhdr", "q.tsv")
    return root
