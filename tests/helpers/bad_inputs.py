"""The bad-input catalogue's machinery (not collected): a case, the inputs it damages, how it is run and judged.

Every case runs ``neuroadapt`` (in-process through :func:`pipeline.cli.main`, or as a
subprocess where the process's rights matter) and must end with exit status 2, one error line
naming the file and the problem (for a manifest: one line per problem, each with its key
path and line, all at once), no traceback, and every input unchanged (sha256 before and
after, the real recordings included). Damaged files are built in ``tmp_path`` from the
real recordings, never modified in place. The cases are in ``tests/pipeline/test_bad_input_files.py``
and ``tests/pipeline/test_bad_input_manifests.py``.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import subprocess
import textwrap
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from conftest import PROJECT_ROOT, REAL_DATA

from pipeline.cli import main
from pipeline.io.robot import write_robot_log
from pipeline.io.robot_log import RL_SCALAR_COLUMNS, STATE_COLUMNS, RobotLog


@dataclass
class Case:
    """One bad input: the command, the file the error must name and words it must hold."""

    argv: list[str]
    file: Path | str
    words: tuple[str, ...] = ()
    #: For a manifest: the problems expected, ``(key path, line, words)``; exactly these are reported.
    problems: list[tuple[str, int | None, tuple[str, ...]]] = field(default_factory=list)
    #: Run as a subprocess, prefixed with this (e.g. dropping root's right to write anywhere).
    subprocess_prefix: list[str] | None = None


#: A case's builder: it makes the damaged inputs in a folder and returns the case.
Builder = Callable[[Path], Case]


def registry() -> tuple[dict[str, Builder], Callable[[Builder], Builder]]:
    """A test module's cases, by name, and the decorator that adds one."""
    cases: dict[str, Builder] = {}

    def case(func: Builder) -> Builder:
        cases[func.__name__] = func
        return func

    return cases, case


# --- building inputs --------------------------------------------------------------------------


def copy_real(folder: Path, name: str, as_name: str | None = None) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / (as_name or name)
    shutil.copyfile(REAL_DATA / name, target)
    return target


def copy_brainvision(folder: Path) -> Path:
    for suffix in (".vhdr", ".vmrk", ".dat"):
        copy_real(folder, f"testbva{suffix}")
    return folder / "testbva.vhdr"


def edit_bytes(path: Path, edit: Callable[[bytes], bytes]) -> Path:
    path.write_bytes(edit(path.read_bytes()))
    return path


def edf_field(data: bytes, start: int, width: int, value: str) -> bytes:
    return data[:start] + value.ljust(width).encode("ascii") + data[start + width:]


def robot_log(path: Path, n_state: int = 2000) -> Path:
    rng = np.random.default_rng(0)
    state = pd.DataFrame({c: rng.normal(size=n_state) for c in STATE_COLUMNS})
    state["t"] = np.arange(n_state) / 125.0
    state["approaching"] = rng.random(n_state) > 0.5
    markers = pd.DataFrame({"t": [1.0, 1.5, 2.0], "label": pd.Series(["trial_start", "sigma_q", "trial_end"])})
    trials = {"t": 1.0 + np.arange(3), "trial": np.arange(1, 4)}
    trials.update({f"state_{i}": rng.normal(size=3) for i in range(1, 6)})
    trials.update({c: rng.normal(size=3) for c in RL_SCALAR_COLUMNS})
    trials["conflict_class"] = rng.integers(0, 3, 3)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_robot_log(path, RobotLog(state=state, markers=markers, rl_trials=pd.DataFrame(trials),
                                   metadata={"participant": "01", "condition": "openloop"}))
    return path


def fif_copy(folder: Path) -> Path:
    import mne

    folder.mkdir(parents=True, exist_ok=True)
    raw = mne.io.read_raw_edf(REAL_DATA / "test.edf", preload=True, verbose="error")
    path = folder / "rec_raw.fif"
    raw.save(path, verbose="error")
    return path


def eeglab_with_fdt(folder: Path) -> Path:
    """The real EDF as an EEGLAB ``.set`` whose data sit in a separate ``.fdt`` (float32, sample by sample)."""
    import mne
    from scipy.io import loadmat, savemat

    folder.mkdir(parents=True, exist_ok=True)
    raw = mne.io.read_raw_edf(REAL_DATA / "test.edf", preload=True, verbose="error")
    inline = folder / "inline.set"
    mne.export.export_raw(inline, raw, fmt="eeglab", verbose="error")
    header = {k: v for k, v in loadmat(inline, struct_as_record=False).items() if not k.startswith("__")}
    data = np.asarray(header.pop("data"), dtype="<f4")
    inline.unlink()
    savemat(folder / "rec.set", {**header, "data": np.array(["rec.fdt"])}, appendmat=False)
    data.T.tofile(folder / "rec.fdt")
    return folder / "rec.set"


def xdf_copy(folder: Path, name: str = "test.xdf") -> Path:
    return copy_real(folder, name)


BASE_MANIFEST = """\
dataset:
  root: data
participants:
  - id: "01"
    recordings:
      eyesopen: {eeg: test.edf}
      eyesclosed: {eeg: test.bdf}
      openloop: {eeg: testbva.vhdr, robot: openloop.mcap}
  - id: "02"
    recordings:
      eyesopen: {eeg: test.edf}
"""


def dataset(tmp: Path) -> Path:
    data = tmp / "data"
    copy_real(data, "test.edf")
    copy_real(data, "test.bdf")
    copy_brainvision(data)
    robot_log(data / "openloop.mcap")
    return data


def manifest_case(tmp: Path, extra: str, problems: list[tuple[str, str | int, tuple[str, ...]]],
                  base: str = BASE_MANIFEST, argv: tuple[str, ...] = ()) -> Case:
    """A manifest of ``base`` + ``extra``; each problem as (key path, its line or a fragment of it, words)."""
    dataset(tmp)
    text = base + textwrap.dedent(extra)
    path = tmp / "manifest.yaml"
    path.write_text(text)
    lines = text.splitlines()

    def line_of(fragment: str | int) -> int | None:
        if isinstance(fragment, int) or not fragment:
            return fragment or None
        return next(i + 1 for i, line in enumerate(lines) if fragment in line)

    return Case(["check-manifest", str(path), *argv], path,
                problems=[(keypath, line_of(fragment), words) for keypath, fragment, words in problems])


def parameters_case(tmp: Path, block: str, keypath: str, *words: str) -> Case:
    """A manifest whose ``parameters:`` block is the one line ``block``; one problem at ``keypath``."""
    return manifest_case(tmp, f"parameters:\n  {block}\n", [(keypath, block, words)])


def tree_hashes(*folders: Path) -> dict[Path, str]:
    return {path: hashlib.sha256(path.read_bytes()).hexdigest() for folder in folders
            for path in sorted(folder.rglob("*")) if path.is_file()}


def run(built: Case, capsys) -> tuple[int, str, str]:
    """Run the case's command: in-process, or as a subprocess when it has a prefix."""
    if built.subprocess_prefix is None:
        status = main(built.argv)
        out, err = capsys.readouterr()
        return status, out, err
    env = {**os.environ, "PYTHONPATH": str(PROJECT_ROOT)}
    done = subprocess.run([*built.subprocess_prefix, *built.argv], capture_output=True, text=True, env=env,
                          timeout=300)
    return done.returncode, done.stdout, done.stderr



def check_refused_in_one_line(build: Builder, tmp_path: Path, capsys) -> None:
    """Build the case in ``tmp_path``, run it, and check the refusal: status 2, one error line naming the file
    (for a manifest: every problem at its key path and line), no traceback, every input unchanged."""
    inputs = tmp_path / "in"
    inputs.mkdir()
    built = build(inputs)
    protected = [Path("/etc/passwd")]
    before = tree_hashes(inputs, REAL_DATA), [hashlib.sha256(p.read_bytes()).hexdigest() for p in protected]
    status, out, err = run(built, capsys)
    assert status == 2, (out, err)
    assert "Traceback" not in out + err
    messages = [line for line in err.splitlines() if not re.match(r"(DEBUG|INFO|WARNING|ERROR) \S+: ", line)]
    assert messages and messages[0].startswith(f"neuroadapt {built.argv[0]}: error: {built.file}"), messages
    if built.problems:
        count = len(built.problems)
        assert f"{count} problem{'s' if count > 1 else ''} in the manifest" in messages[0], messages
        reported = messages[1:]
        assert len(reported) == count, reported
        for keypath, line, words in built.problems:
            where = f"  - {keypath} (line {line}): " if line else f"  - {keypath}: "
            matches = [r for r in reported if r.startswith(where) and all(w in r for w in words)]
            assert len(matches) == 1, (where, words, reported)
    else:
        assert len(messages) == 1, messages
        for word in built.words:
            assert word in messages[0], (word, messages[0])
    after = tree_hashes(inputs, REAL_DATA), [hashlib.sha256(p.read_bytes()).hexdigest() for p in protected]
    assert after == before
    assert not any(path.name.startswith(".tmp-") for path in inputs.rglob("*"))
    assert not (inputs / "out").exists()
