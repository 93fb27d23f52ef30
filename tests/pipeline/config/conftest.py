"""The manifest tests' dataset folder."""

from __future__ import annotations

from pathlib import Path

import pytest
from manifest_files import touch


@pytest.fixture
def dataset(tmp_path: Path) -> Path:
    """A small dataset folder with two participants' files (empty: the manifest does not read them)."""
    root = tmp_path / "rec"
    touch(root, "sub-01/eo.vhdr", "sub-01/ol.vhdr", "sub-01/ol.mcap", "sub-02/eo.vhdr", "q.tsv")
    return root
