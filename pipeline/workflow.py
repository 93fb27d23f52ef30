"""Run the workflow (the project's Snakefile) through Snakemake, and the names of its outputs.

``neuroadapt run`` is a thin shell around :func:`run_workflow`; the Snakefile
builds its targets with :func:`recording_output`, so the derivative names of
``docs/contracts.md`` are spelled in one place.
"""

from __future__ import annotations

import logging
import subprocess
import sys
from collections.abc import Sequence
from os import PathLike
from pathlib import Path

from pipeline.errors import InputError
from pipeline.manifest import Manifest, load_manifest

logger = logging.getLogger(__name__)

#: The workflow at the root of the source tree.
SNAKEFILE = Path(__file__).resolve().parents[1] / "Snakefile"


def recording_output(manifest: Manifest, what: str, participant: str = "{participant}",
                     role: str = "{role}", datatype: str = "eeg") -> str:
    """The path of one derivative of a recording, or its Snakemake pattern.

    Parameters
    ----------
    manifest : Manifest
        Gives the derivatives folder.
    what : str
        The end of the name, e.g. ``"desc-import_eeg.fif"``.
    participant, role : str
        The participant id and recording role; by default the wildcards ``{participant}``
        and ``{role}``.
    datatype : str
        The BIDS data type folder: ``eeg``, or ``beh`` for what comes from the robot log.

    Returns
    -------
    str
        ``<derivatives>/neuroadapt/sub-<id>/<datatype>/sub-<id>_acq-<role>_<what>``.
    """
    folder = manifest.derivatives / "neuroadapt" / f"sub-{participant}" / datatype
    return str(folder / f"sub-{participant}_acq-{role}_{what}")


def group_output(manifest: Manifest, what: str) -> str:
    """The path of a group output: ``<derivatives>/neuroadapt/<what>`` (e.g. ``group/bandpower.tsv``)."""
    return str(manifest.derivatives / "neuroadapt" / what)


def simulation_truth(manifest: Manifest, participant: str, role: str) -> str | None:
    """The simulator's ground truth of a recording, when the manifest names a simulated dataset.

    Parameters
    ----------
    manifest : Manifest
        A manifest with a ``simulate:`` block (else there is no truth).
    participant, role : str
        The recording.

    Returns
    -------
    str | None
        ``<root>/derivatives/simulation/sub-<id>/<recording>_truth.json`` (DESIGN §3), or None.
    """
    if manifest.simulate is None:
        return None
    eeg = next(rec.eeg for p, rec in manifest.recordings(include_excluded=True)
               if p.id == participant and rec.role == role)
    name = eeg.name.rsplit("_", 1)[0] + "_truth.json"
    return str(manifest.root / "derivatives" / "simulation" / f"sub-{participant}" / name)


def run_workflow(manifest: str | PathLike, cores: int = 2, extra: Sequence[str] = ()) -> int:
    """Run the Snakefile on a manifest in a Snakemake subprocess.

    The working directory stays the caller's (Snakemake keeps its ``.snakemake/``
    bookkeeping there). Snakemake runs with ``--keep-going``, so a recording that fails
    stops only the jobs that depend on it, and ``--rerun-incomplete``, so a run that was
    killed is completed by running again.

    Parameters
    ----------
    manifest : path-like
        The data manifest; validated first.
    cores : int
        Cores Snakemake may use.
    extra : sequence of str
        Further Snakemake arguments, passed as they are (e.g. ``["-n"]`` for a dry run,
        or target files).

    Returns
    -------
    int
        Snakemake's exit status.

    Raises
    ------
    InputError
        When the manifest is invalid, or the Snakefile is not beside the package (an
        installation that is not a source checkout).
    """
    manifest_path = Path(manifest).resolve()
    load_manifest(manifest_path)
    if not SNAKEFILE.is_file():
        raise InputError(SNAKEFILE, "the workflow is missing: install neuroadapt from its source tree "
                                    "(pip install -e .) to run it")
    command = [sys.executable, "-m", "snakemake", "--snakefile", str(SNAKEFILE), "--directory", str(Path.cwd()),
               "--config", f"manifest={manifest_path}", "--cores", str(cores), "--keep-going", "--rerun-incomplete", *extra]
    logger.info("running %s", " ".join(command))
    return subprocess.run(command, check=False).returncode
