"""Shared fixtures: paths to the project and to the real recordings beside it, and one quick-preset run."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from pipeline.manifest import load_manifest

PROJECT_ROOT = Path(__file__).resolve().parents[1]
SNAKEFILE = PROJECT_ROOT / "Snakefile"


def _find_real_data() -> Path:
    """``shared/data/real`` beside the project or beside one of its parent folders (git worktrees)."""
    for folder in PROJECT_ROOT.parents:
        candidate = folder / "shared" / "data" / "real"
        if candidate.is_dir():
            return candidate
    return PROJECT_ROOT.parent / "shared" / "data" / "real"


REAL_DATA = _find_real_data()


@pytest.fixture(scope="session")
def real_data() -> Path:
    """The folder of real recordings (``../shared/data/real``); never written to."""
    if not REAL_DATA.is_dir():
        pytest.fail(f"the real recordings are missing: {REAL_DATA}")
    return REAL_DATA


def snakemake(workdir: Path, manifest: Path, *args: str, timeout: float = 1800) -> subprocess.CompletedProcess:
    """Run the project's Snakefile in ``workdir`` as ``neuroadapt run`` does."""
    command = [sys.executable, "-m", "snakemake", "--snakefile", str(SNAKEFILE), "--directory", str(workdir),
               "--cores", "2", "--keep-going", "--rerun-incomplete", "--config", f"manifest={manifest}", *args]
    return subprocess.run(command, capture_output=True, text=True, timeout=timeout, check=False)


#: Session fixtures that run a workflow, by the xdist group of the test modules that use them.
WORKFLOW_RUNS = ("quick_run", "mini_dataset")


def pytest_collection_modifyitems(config, items):
    """Share the work of ``pytest -n`` (pytest-xdist, ``--dist loadgroup``) without repeating any of it.

    Each test module runs on one worker, so its module fixtures are made once; the modules that use one of
    :data:`WORKFLOW_RUNS` form one group with it, so that workflow runs once. The quick run's group, the
    longest, goes first, so the other worker takes everything else meanwhile.
    """
    runs_of_module: dict[str, set[str]] = {}
    for item in items:
        runs_of_module.setdefault(item.module.__name__, set()).update(
            name for name in WORKFLOW_RUNS if name in item.fixturenames)
    for item in items:
        runs = runs_of_module[item.module.__name__]
        item.add_marker(pytest.mark.xdist_group(WORKFLOW_RUNS[min(map(WORKFLOW_RUNS.index, runs))] if runs
                                                else item.module.__name__))
    items.sort(key=lambda item: "quick_run" not in runs_of_module[item.module.__name__])


@pytest.fixture(scope="session")
def quick_run(tmp_path_factory):
    """The root manifest copied into an empty folder and run to the end, locally (the end-to-end tests read
    it; the SLURM test compares its own run with it)."""
    workdir = tmp_path_factory.mktemp("quick")
    manifest = workdir / "data_manifest.yaml"
    shutil.copy(PROJECT_ROOT / "data_manifest.yaml", manifest)
    result = snakemake(workdir, manifest)
    if result.returncode != 0:
        pytest.fail(f"the workflow failed:\n{result.stdout[-4000:]}\n{result.stderr[-8000:]}")
    return workdir, manifest, result, load_manifest(manifest)
