"""The README's SLURM command, run on a real (single-node) SLURM.

A cluster of one node is started on this machine (``tests/slurm_cluster.py``:
Debian's ``slurm-wlm`` and ``munge``, no accounting database). The mini
preset's one-participant study, as its local uninterrupted run left it
(``mini_completed``, shared with the fault tests), is copied with its
derivatives except one closed-loop recording's outputs and the group's, and
taken through ``snakemake --profile profiles/slurm --config manifest=…`` in the
project folder, exactly as the README says (the profile's job groups included:
a recording's import, screening and cleaning are one SLURM job). So every
kind of job runs through SLURM (that recording's rules, every group rule)
while the other recordings, which would only repeat them, are not redone.
While it runs, one running job that cleans a recording is cancelled with
``scancel``: the profile's retry must complete it. The group
tables must equal the local run's, byte for byte, and no job may use more
memory or time than the profile asks for it.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import pytest
import yaml
from conftest import PROJECT_ROOT
from slurm_cluster import copy_run, missing, single_node_cluster

from pipeline.manifest import load_manifest

pytestmark = [pytest.mark.slow, pytest.mark.skipif(missing() is not None, reason=str(missing()))]

PROFILE = PROJECT_ROOT / "profiles" / "slurm"
#: The group tables a SLURM run must write exactly as a local run does.
GROUP_TABLES = ("bandpower.tsv", "behaviour.tsv", "dipoles.tsv", "rl.tsv", "exclusions.tsv", "stats/anova.tsv",
                "stats/posthoc.tsv", "stats/descriptives.tsv", "stats/summary.md")
#: A submission in Snakemake's log: its job id (a group job's is a UUID), the SLURM job id, the log's folder
#: (``rule_<rule>`` or ``group_<group>_<its rules>``, the first five and ``...``).
SUBMITTED = re.compile(r"Job (\S+) has been submitted with SLURM jobid (\d+) \(log: .*/slurm_logs/((?:rule|group)_[\w.]+?)/")


def _snakemake_command() -> list[str]:
    found = shutil.which("snakemake", path=str(Path(sys.executable).parent))
    return [found] if found else [sys.executable, "-m", "snakemake"]


class _CancelOneCleanJob(threading.Thread):
    """Cancel, once, the first SLURM job running a ``clean`` (alone or in its recording's group)."""

    def __init__(self) -> None:
        super().__init__(daemon=True)
        self.cancelled: str | None = None
        self.stop = threading.Event()

    def run(self) -> None:
        while not self.stop.is_set() and self.cancelled is None:
            listing = subprocess.run(["squeue", "-h", "-t", "RUNNING", "-o", "%i|%k|%M"], capture_output=True,
                                     text=True).stdout
            for line in listing.splitlines():
                job, comment, elapsed = line.split("|")
                if re.match(r"rule_(clean|recording_\w*clean)_", comment) and elapsed not in {"0:00", "0:01", "0:02"}:
                    subprocess.run(["scancel", job], check=True)
                    self.cancelled = job
                    break
            time.sleep(0.5)


@pytest.fixture(scope="module")
def slurm_run(mini_completed, tmp_path_factory):
    local = load_manifest(mini_completed / "m.yaml")
    workdir = tmp_path_factory.mktemp("slurm")
    redone = _a_cleaned_closed_loop(local)
    copy_run(mini_completed / "dataset", workdir / "dataset", local.derivatives, redo=redone)
    manifest = workdir / "m.yaml"
    shutil.copy(local.path, manifest)
    command = [*_snakemake_command(), "--profile", "profiles/slurm", "--config", f"manifest={manifest}"]
    # The node offers twice the machine's cores, so one job's start-up (srun, Python, the workflow parsed
    # anew) overlaps another's computation: the run fits CI's time. Results do not depend on it (one BLAS
    # thread per job; the tables are compared byte for byte).
    with single_node_cluster(tmp_path_factory.mktemp("slurm-state"), cpus=2 * (os.cpu_count() or 1)):
        canceller = _CancelOneCleanJob()
        canceller.start()
        start = time.monotonic()
        result = subprocess.run(command, cwd=PROJECT_ROOT, capture_output=True, text=True, timeout=1500)
        elapsed = time.monotonic() - start
        canceller.stop.set()
    log = result.stdout + result.stderr
    if result.returncode != 0:
        pytest.fail(f"the SLURM run failed:\n{log[-6000:]}")
    return load_manifest(manifest), local, log, canceller.cancelled, elapsed, redone


def _a_cleaned_closed_loop(run) -> str:
    """The stem of the first closed-loop recording the local run cleaned."""
    records = sorted((run.derivatives / "neuroadapt").glob("sub-*/eeg/*_acq-closedloop_desc-clean_eeg.json"))
    return next(record.name.removesuffix("_desc-clean_eeg.json") for record in records
                if json.loads(record.read_text())["status"] == "ok")


def test_runs_every_job_through_slurm_in_its_group_and_writes_every_output(slurm_run):
    manifest, local, log, _, elapsed, redone = slurm_run
    jobs = SUBMITTED.findall(log)
    folders = {folder for _, _, folder in jobs}
    # a recording's import and cleaning went as one job, its epochs and spectra as another, the group stages too
    assert any(folder.startswith("group_recording_") and "clean" in folder and "import_raw" in folder
               for folder in folders), folders
    assert any(folder.startswith("group_spectra_") and "epochs" in folder and "psd" in folder
               for folder in folders), folders
    assert "rule_behaviour" in folders and any(folder.startswith("group_group_") for folder in folders), folders
    # What the local run did for that recording and for the group ran through SLURM, and nothing else.
    ours = {path.relative_to(manifest.derivatives) for path in (manifest.derivatives / "neuroadapt-benchmarks").rglob("*.tsv")}
    theirs = {path.relative_to(local.derivatives) for path in (local.derivatives / "neuroadapt-benchmarks").rglob("*.tsv")
              if path.stem == redone or not path.name.startswith("sub-")}
    assert ours == theirs
    out = manifest.derivatives / "neuroadapt"
    assert (out / "report.html").stat().st_size > 10_000
    for figure in ("fig4", "fig5", "fig6", "fig7", "fig8"):
        assert (out / "figures" / f"{figure}.png").is_file()
    print(f"\nSLURM run: {len(jobs)} SLURM jobs, {elapsed:.0f} s wall")


def test_group_tables_equal_the_local_runs_bytes(slurm_run):
    manifest, local, _, _, _, _ = slurm_run
    for table in GROUP_TABLES:
        ours = manifest.derivatives / "neuroadapt" / "group" / table
        theirs = local.derivatives / "neuroadapt" / "group" / table
        assert ours.read_bytes() == theirs.read_bytes(), table


def test_a_cancelled_job_is_retried_to_completion(slurm_run):
    _, _, log, cancelled, _, _ = slurm_run
    assert cancelled is not None, "no clean job was seen running"
    jobs = SUBMITTED.findall(log)
    (snakemake_job,) = [job for job, slurm_job, _ in jobs if slurm_job == cancelled]
    attempts = [slurm_job for job, slurm_job, folder in jobs if job == snakemake_job and "clean" in folder]
    assert len(attempts) == 2 and attempts[0] == cancelled, attempts
    # Its failure is reported (with its SLURM log) and the job restarted under the same Snakemake job.
    assert re.search(rf"slurm_logs/\S+/{cancelled}\.log \(check log file", log)
    assert f"Trying to restart job {snakemake_job}." in log


def test_no_job_exceeds_the_resources_the_profile_asks_for(slurm_run):
    """The profile's memory and run time per rule against Snakemake's benchmark record of each job (this
    cluster has no accounting database, so neither ``sacct`` nor ``seff`` can tell)."""
    manifest, _, _, _, _, _ = slurm_run
    profile = yaml.safe_load((PROFILE / "config.yaml").read_text())
    records = sorted((manifest.derivatives / "neuroadapt-benchmarks").glob("*/*.tsv"))
    assert records
    for record in records:
        rule = record.parent.name
        asked = {**profile["default-resources"], **profile["set-resources"].get(rule, {})}
        used = pd.read_csv(record, sep="\t").iloc[-1]
        assert used["max_rss"] < asked["mem_mb"], (record, used["max_rss"], asked["mem_mb"])
        assert used["s"] < 60 * asked["runtime"], (record, used["s"], asked["runtime"])
