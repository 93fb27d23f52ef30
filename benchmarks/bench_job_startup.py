"""Benchmark: each rule's start-up, the CPU its script's imports cost before the job's log opens.

A job of the workflow is a fresh Python process that runs Snakemake's preamble (``snakemake.script`` and
the unpickled job) and then its script in ``workflow/scripts/<rule>.py``, whose imports come before its
log opens (``pipeline.logs.job_log``, whose last line reports that start-up). This times exactly those
imports, per rule, in fresh processes from an empty folder, alternately with another checkout's
``pipeline`` (``--baseline DIR``, e.g. a ``git worktree`` of the commit before a change) and with this one's,
``--rounds`` times, so both see the machine in the same state, and prints the median user + system CPU.
It does not run Snakemake: the preamble's own cost is the ``snakemake.script`` import timed alike.

Usage, from the project root::

    python benchmarks/bench_job_startup.py --baseline /tmp/base --rounds 5
    python benchmarks/bench_job_startup.py --rules import_raw clean score
"""

from __future__ import annotations

import argparse
import ast
import os
import resource
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from checkouts import ROOT  # benchmarks/checkouts.py, beside this script


def script_imports(script: Path) -> str:
    """The import statements at the top level of a rule's script, as code to run (the preamble's first)."""
    tree = ast.parse(script.read_text())
    imports = [ast.unparse(node) for node in tree.body if isinstance(node, ast.Import | ast.ImportFrom)]
    return "\n".join(["import pickle", "from snakemake import script", *imports])


def cpu_seconds(code: str, checkout: Path, cwd: str) -> float:
    """User + system CPU of a fresh interpreter that runs ``code`` with ``checkout``'s packages first."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    subprocess.run([sys.executable, "-c", code], cwd=cwd, env=env, check=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", type=Path, help="another checkout of neuroadapt to time as well")
    parser.add_argument("--rules", nargs="*", help="rules to time (default: every script in workflow/scripts)")
    parser.add_argument("--rounds", type=int, default=5)
    args = parser.parse_args()
    scripts = sorted((ROOT / "workflow" / "scripts").glob("*.py"))
    if args.rules:
        scripts = [script for script in scripts if script.stem in args.rules]
    checkouts = {"this": ROOT, **({"baseline": args.baseline.resolve()} if args.baseline else {})}
    seconds: dict[tuple[str, str], list[float]] = {}
    with tempfile.TemporaryDirectory() as empty:  # not the project root: it would come first on sys.path
        for _ in range(args.rounds):
            for script in scripts:
                for name, checkout in checkouts.items():
                    rule_script = checkout / "workflow" / "scripts" / script.name
                    if rule_script.is_file():
                        code = script_imports(rule_script)
                        seconds.setdefault((script.stem, name), []).append(cpu_seconds(code, checkout, empty))
    print(f"{'rule':>22} " + " ".join(f"{name:>10}" for name in checkouts) + "   (median CPU s of the imports, "
          f"{args.rounds} rounds)")
    for script in scripts:
        row = [seconds.get((script.stem, name)) for name in checkouts]
        print(f"{script.stem:>22} " + " ".join(f"{statistics.median(s):10.2f}" if s else f"{'-':>10}" for s in row))


if __name__ == "__main__":
    main()
