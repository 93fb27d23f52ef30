"""Outputs are written whole or not at all, with ordinary file modes."""

from __future__ import annotations

import os

import pytest

from pipeline.io.atomic import atomic_path, write_json


def test_written_file_has_the_mode_open_would_give(tmp_path):
    path = tmp_path / "record.json"
    write_json(path, {"a": 1})
    mask = os.umask(0)
    os.umask(mask)
    assert (path.stat().st_mode & 0o777) == (0o666 & ~mask)
    assert path.read_text() == '{\n  "a": 1\n}\n'


def test_failure_leaves_neither_output_nor_temporary(tmp_path):
    path = tmp_path / "out.tsv"
    with pytest.raises(RuntimeError):
        with atomic_path(path) as tmp:
            tmp.write_text("half")
            raise RuntimeError("stage failed")
    assert list(tmp_path.iterdir()) == []
