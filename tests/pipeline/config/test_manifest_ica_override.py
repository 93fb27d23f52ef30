"""The manifest's ICA override: per recording, its file's form, and its problems listed together."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest
from manifest_files import dataset  # noqa: F401 (a fixture)
from manifest_files import problem_at, problems_of, write_manifest

from pipeline.config.check import load_manifest
from pipeline.config.describe import describe_manifest
from pipeline.config.model import ROLES, ComponentOverride


def test_ica_override_must_exist(tmp_path, dataset):
    path = write_manifest(tmp_path, """
        dataset: {root: rec}
        participants:
          - id: "01"
            recordings: {eyesopen: {eeg: sub-01/eo.vhdr}}
            ica_override: sub-01/ica_override.yaml
    """)
    override = dataset / "sub-01" / "ica_override.yaml"
    assert str(override) in problem_at(problems_of(path), "participants[0].ica_override")
    override.write_text("eyesopen: {reject: [2]}\n")
    assert load_manifest(path).participants[0].ica_override == override


OVERRIDE_MANIFEST = """
    dataset: {root: rec}
    participants:
      - id: "01"
        recordings:
          eyesopen: {eeg: sub-01/eo.vhdr}
          openloop: {eeg: sub-01/ol.vhdr, robot: sub-01/ol.mcap}
        ica_override: sub-01/ica.yaml
      - id: "02"
        recordings: {eyesopen: {eeg: sub-02/eo.vhdr}}
"""


def override_problems(tmp_path: Path, dataset: Path, content: str) -> list[str]:
    """The problems of the override file of participant 01, with the common prefix checked and cut off."""
    (dataset / "sub-01" / "ica.yaml").write_text(textwrap.dedent(content))
    problems = problems_of(write_manifest(tmp_path, OVERRIDE_MANIFEST))
    prefix = f"participants[0].ica_override (line 8): {dataset / 'sub-01' / 'ica.yaml'}: "
    assert all(problem.startswith(prefix) for problem in problems), problems
    return [problem[len(prefix):] for problem in problems]


def test_ica_override_entries_go_to_their_recordings(tmp_path, dataset):
    override = dataset / "sub-01" / "ica.yaml"
    override.write_text("openloop:\n  reject: [3, 1, 3]\n  keep: [0]\neyesopen: {keep: [5]}\n")
    manifest = load_manifest(write_manifest(tmp_path, OVERRIDE_MANIFEST))
    recordings = manifest.participants[0].recordings
    assert recordings["openloop"].ica_override == ComponentOverride(reject=(1, 3), keep=(0,), file=str(override),
                                                                     role="openloop")
    assert recordings["eyesopen"].ica_override == ComponentOverride(reject=(), keep=(5,), file=str(override),
                                                                     role="eyesopen")
    assert manifest.participants[1].recordings["eyesopen"].ica_override is None
    assert "sub-01: eyesopen, openloop (+ robot log); no eyesclosed, closedloop recording; ICA override for " \
           "eyesopen, openloop" in describe_manifest(manifest)
    override.write_text('{"openloop": {"reject": [2]}}')  # JSON is read too; a role left out gets no override
    recordings = load_manifest(tmp_path / "manifest.yaml").participants[0].recordings
    assert recordings["openloop"].ica_override.reject == (2,)
    assert recordings["eyesopen"].ica_override is None


def test_ica_override_flat_form_is_refused(tmp_path, dataset):
    problems = override_problems(tmp_path, dataset, "reject: [3]\nkeep: [0]\n")
    assert len(problems) == 1
    assert problems[0].startswith("reject (line 1): a flat reject/keep list would apply the same component indices "
                                  "to every recording")
    assert f"key the entries by role ({', '.join(ROLES)})" in problems[0]


def test_ica_override_problems_are_listed_together(tmp_path, dataset):
    problems = override_problems(tmp_path, dataset, """
        closedlop: {reject: [3]}
        closedloop: {reject: [3]}
        openloop:
          reject: [3, -1, "x", 2.0]
          keep: [3, 0]
          rejekt: [1]
        eyesopen: {reject: 4}
    """)
    assert problems == [
        "closedlop (line 2): unknown key 'closedlop' (did you mean 'closedloop'?)",
        "eyesopen.reject (line 8): must be a list of component indices such as [1, 3], not a whole number (4)",
        "openloop.rejekt (line 7): unknown key 'rejekt' (did you mean 'reject'?)",
        "openloop.reject[1] (line 5): must be a component index (a whole number ≥ 0), not -1",
        "openloop.reject[2] (line 5): must be a component index (a whole number ≥ 0), not 'x'",
        "openloop.reject[3] (line 5): must be a component index (a whole number ≥ 0), not 2.0",
        "openloop (line 4): component 3 is both rejected and kept",
        "closedloop (line 3): the participant has no closedloop recording (only eyesopen, openloop)",
    ]


@pytest.mark.parametrize(("content", "expected"), [
    ("", "<top level> (line 1): must be a mapping with the keys eyesopen, eyesclosed, openloop, closedloop, "
         "not nothing"),
    ("[1, 2]\n", "<top level> (line 1): must be a mapping with the keys"),
    ("openloop: [1, 2]\n", "openloop (line 1): must be a mapping with the keys reject, keep, not a list"),
    ("openloop: {reject: [1]\n", "YAML syntax error at line 2"),
])
def test_ica_override_file_that_is_not_a_role_mapping(tmp_path, dataset, content, expected):
    problems = override_problems(tmp_path, dataset, content)
    assert len(problems) == 1 and problems[0].startswith(expected), problems
