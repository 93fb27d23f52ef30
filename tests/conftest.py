"""Shared fixtures: paths to the project and to the real recordings beside it."""

from __future__ import annotations

from pathlib import Path

import pytest

PROJECT_ROOT = Path(__file__).resolve().parents[1]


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
