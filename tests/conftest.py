"""Shared fixtures: paths to the project and to the real recordings beside it, one quick-preset run and the
mini preset's dataset and run."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from filelock import FileLock

import mini_study

from pipeline.manifest import load_manifest
from pipeline.threads import single_threaded_numerics

# Every test computes as the workflow's jobs do, on one BLAS and OpenMP thread, so that a result does not
# depend on which tests ran before it in the same process (one that limits the threads changes last bits:
# the closed-loop agent's test took another path after other tests had run in its process).
single_threaded_numerics()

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


def pytest_collection_modifyitems(config, items):
    """Share the work of ``pytest -n`` (pytest-xdist, ``--dist loadgroup``) without repeating any of it.

    Each test module runs on one worker, so its module fixtures are made once, and the modules that use
    the mini dataset (:func:`mini_dataset`, :func:`mini_completed`) run on one worker, so it is
    simulated and run once. The quick run is shared between workers (:func:`quick_run`): the module with the most
    tests of it is put first and the other modules reading it last, so that no worker waits for it while
    there is other work. (pytest-xdist's default ``--loadscope-reorder`` then queues the groups by their
    number of tests, so this order only decides among groups of equal size.)
    """
    items_of_module: dict[str, list] = {}
    for item in items:
        items_of_module.setdefault(item.module.__name__, []).append(item)
    uses = {module: {name for item in module_items for name in item.fixturenames}
            for module, module_items in items_of_module.items()}
    quick_readers = sorted((module for module in items_of_module if "quick_run" in uses[module]),
                           key=lambda module: -sum("quick_run" in item.fixturenames for item in items_of_module[module]))
    for module, module_items in items_of_module.items():
        for item in module_items:
            item.add_marker(pytest.mark.xdist_group("mini_dataset" if "mini_dataset" in uses[module] else module))
    order = {module: 0 if quick_readers[:1] == [module] else 2 if module in quick_readers else 1
             for module in items_of_module}
    items.sort(key=lambda item: order[item.module.__name__])


@pytest.fixture(scope="session")
def quick_run(tmp_path_factory, worker_id):
    """The root manifest copied into an empty folder and run to the end, locally, once for all workers (the
    end-to-end tests read it; none may change it).

    The first worker to ask runs it in the folder its workers share, under a lock; the others wait for it
    and read the same run. Its failure fails every test that asks.
    """
    shared = tmp_path_factory.getbasetemp()
    if worker_id != "master":
        shared = shared.parent  # pytest-xdist: the run's folder, above each worker's own
    workdir, record = shared / "quick", shared / "quick-run.json"
    manifest = workdir / "data_manifest.yaml"
    with FileLock(shared / "quick-run.lock"):
        if not record.exists():
            workdir.mkdir()
            shutil.copy(PROJECT_ROOT / "data_manifest.yaml", manifest)
            try:
                result = snakemake(workdir, manifest, timeout=3000)
            except subprocess.TimeoutExpired as timeout:
                result = subprocess.CompletedProcess(timeout.cmd, 1, "", f"the quick run took over {timeout.timeout} s")
            record.write_text(json.dumps({"args": result.args, "returncode": result.returncode,
                                          "stdout": result.stdout, "stderr": result.stderr}))
    result = subprocess.CompletedProcess(**json.loads(record.read_text()))
    if result.returncode != 0:
        pytest.fail(f"the workflow failed:\n{result.stdout[-4000:]}\n{result.stderr[-8000:]}")
    return workdir, manifest, result, load_manifest(manifest)


@pytest.fixture(scope="session")
def mini_dataset(tmp_path_factory) -> Path:
    """The mini preset, simulated once (``tests/mini_study.py``)."""
    return mini_study.simulate(tmp_path_factory.mktemp("mini"))


@pytest.fixture(scope="session")
def mini_completed(mini_dataset, tmp_path_factory) -> Path:
    """One participant's three recordings of the mini preset, run to the end without interruption (the
    interrupted runs and the SLURM run are compared with it; no test may change it)."""
    folder = mini_study.copy_study(mini_dataset, tmp_path_factory.mktemp("completed"), mini_study.ONE)
    status, output = mini_study.run(folder)
    assert status == 0, output[-4000:]
    return folder
