"""Shared fixtures: paths to the project and to the real recordings beside it."""

from __future__ import annotations

from pathlib import Path

import pytest

PROJECT_ROOT = Path(__file__).resolve().parents[1]
REAL_DATA = PROJECT_ROOT.parent / "shared" / "data" / "real"


@pytest.fixture(scope="session")
def real_data() -> Path:
    """The folder of real recordings (``../shared/data/real``); never written to."""
    if not REAL_DATA.is_dir():
        pytest.fail(f"the real recordings are missing: {REAL_DATA}")
    return REAL_DATA
