"""BIDS: the official validator on the simulated raw dataset, and the derivative rules our own checker applies.

The validator (the npm package ``bids-validator``, 1.15, run with node; ``.ci/run``
installs it) checks the raw dataset (the mini preset as the workflow simulates it, the bytes
``neuroadapt simulate`` writes: ``conftest.mini_dataset``): every file name, sidecar and TSV. It does not
look inside ``derivatives/``, so the derivative dataset's description, names and
sidecars are checked by ``tests/helpers/bids_names.py`` against the BIDS schema's rules
(bidsschematools): here on hand-made trees that break each rule, and on the
workflow's real outputs in tests/workflow/test_workflow_e2e.py and tests/workflow/test_lab_dataset.py.
"""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest
from bids_names import derivative_problems

from pipeline.derivatives import DESC_LABELS, run_bids_description
from pipeline.table_schemas import SPECTRA, write_table

VALIDATOR = shutil.which("bids-validator")


@pytest.mark.skipif(VALIDATOR is None, reason="the BIDS validator (npm install -g bids-validator@1.15.0) is absent")
def test_the_bids_validator_finds_no_error_in_the_simulated_dataset(mini_dataset):
    result = subprocess.run([VALIDATOR, str(mini_dataset), "--json"], capture_output=True, text=True, timeout=600,
                            check=False)
    report = json.loads(result.stdout)
    errors = [(issue["key"], [f["file"]["relativePath"] for f in issue["files"] if f.get("file")])
              for issue in report["issues"]["errors"]]
    assert errors == []
    summary = report["summary"]
    assert summary["subjects"] == ["01", "02", "03"] and summary["modalities"] == ["EEG"]
    assert sorted(summary["tasks"]) == ["rest", "singularity"]
    # what BIDS has no place for is ignored, not absent
    assert (mini_dataset / ".bidsignore").read_text().split() == ["data_manifest.yaml", "*_robot.mcap"]
    assert len(list(mini_dataset.glob("sub-*/beh/*_robot.mcap"))) == 6


@pytest.mark.skipif(VALIDATOR is None, reason="the BIDS validator (npm install -g bids-validator@1.15.0) is absent")
def test_the_bids_validator_reports_what_bidsignore_hides(mini_dataset, tmp_path):
    """Without its .bidsignore, the validator refuses the manifest and the robot logs: the test can fail."""
    copy = tmp_path / "dataset"
    shutil.copytree(mini_dataset, copy, ignore=shutil.ignore_patterns("*.eeg"))
    (copy / ".bidsignore").unlink()
    result = subprocess.run([VALIDATOR, str(copy), "--json", "--ignoreWarnings"], capture_output=True, text=True,
                            timeout=600, check=False)
    keys = {issue["key"]: [f["file"]["relativePath"] for f in issue["files"] if f.get("file")]
            for issue in json.loads(result.stdout)["issues"]["errors"]}
    assert "/data_manifest.yaml" in keys["NOT_INCLUDED"]
    assert sum(path.endswith("_robot.mcap") for path in keys["NOT_INCLUDED"]) == 6


def _derivative_tree(root: Path, source: Path) -> Path:
    """A small derivative dataset as the workflow writes it: its description, one recording's files."""
    run_bids_description(root, source)
    eeg = root / "sub-01" / "eeg"
    eeg.mkdir(parents=True)
    for what in ("desc-import_eeg.json", "desc-screen_eeg.json", "desc-clean_eeg.json", "desc-clean_eeg.fif",
                 "desc-clean_ica.fif", "desc-clean_epo.fif", "desc-epochs_eeg.json", "desc-psd_eeg.json"):
        (eeg / f"sub-01_task-singularity_acq-openloop_{what}").write_text("{}")
    spectra = pd.DataFrame([["01", "openloop", "T1", "Cz", 4.0, 10, 1e-12, 2e-12, -3.0]], columns=SPECTRA.names)
    write_table(eeg / "sub-01_task-singularity_acq-openloop_desc-clean_psd.tsv", spectra, SPECTRA)
    (root / "group").mkdir()
    (root / "group" / "anything.txt").write_text("")  # the group level is in .bidsignore
    return root


def test_the_derivative_rules_pass_a_tree_written_as_the_workflow_writes_it(tmp_path):
    root = _derivative_tree(tmp_path / "derivatives" / "neuroadapt", tmp_path)
    assert derivative_problems(root) == []
    description = json.loads((root / "dataset_description.json").read_text())
    assert description["DatasetType"] == "derivative" and description["GeneratedBy"][0]["Name"] == "neuroadapt"
    assert description["DatasetLinks"] == {"raw": "../.."}
    assert set(pd.read_csv(root / "descriptions.tsv", sep="\t")["desc_id"]) == set(DESC_LABELS)
    sidecar = json.loads((root / "sub-01" / "eeg" / "sub-01_task-singularity_acq-openloop_desc-clean_psd.json")
                         .read_text())
    assert sidecar["power_db"]["Units"] == "dB" and sidecar["psd"]["Units"] == "V^2/Hz"


@pytest.mark.parametrize(("name", "problem"), [
    ("sub-01_acq-openloop_desc-clean_eeg.fif", "entity task is required"),  # the task- entity dropped
    ("sub-01_acq-openloop_task-singularity_desc-clean_eeg.fif", "not in BIDS's order"),
    ("sub-01_task-singularity_acq-openloop_qc.json", "_qc is neither a BIDS suffix"),
    ("sub-01_task-singularity_acq-openloop_behaviour-samples.tsv.gz", "not <entities>_<suffix>"),
    ("sub-01_task-singularity_acq-openloop_desc-import_eeg.txt", ".txt is neither"),
    ("sub-01_task-singularity_acq-openloop_desc-nonsense_eeg.json", "not in descriptions.tsv"),
    ("sub-01_task-singularity_acq-openloop_desc-clean_psd.tsv", "no JSON sidecar"),
])
def test_the_derivative_rules_refuse_each_broken_name(tmp_path, name, problem):
    root = _derivative_tree(tmp_path / "derivatives" / "neuroadapt", tmp_path)
    (root / "sub-01" / "eeg" / "sub-01_task-singularity_acq-openloop_desc-clean_psd.json").unlink()
    if not name.endswith("desc-clean_psd.tsv"):
        (root / "sub-01" / "eeg" / "sub-01_task-singularity_acq-openloop_desc-clean_psd.tsv").unlink()
        (root / "sub-01" / "eeg" / name).write_text("a\tb\n" if ".tsv" in name else "{}")
    problems = derivative_problems(root)
    assert len(problems) >= 1 and any(problem in line for line in problems), problems


def test_the_derivative_rules_refuse_a_description_without_its_fields(tmp_path):
    root = _derivative_tree(tmp_path / "derivatives" / "neuroadapt", tmp_path)
    (root / "dataset_description.json").write_text(json.dumps({"Name": "x", "BIDSVersion": "1.10.0"}))
    problems = derivative_problems(root)
    assert "dataset_description.json: DatasetType is not derivative" in problems
    assert "dataset_description.json: GeneratedBy lacks a Name, Version or CodeURL" in problems
