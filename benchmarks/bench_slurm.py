"""The quick preset through the SLURM profile against a local run in the same window.

Starts the single-node SLURM of the tests (``tests/helpers/slurm_cluster.py``: root, Debian's
``slurm-wlm`` and ``munge``; the node offers ``--cores`` CPUs, as many as the local
run uses), simulates the preset's dataset once, and then, round after round, runs
the workflow on a fresh copy of that dataset locally (the README's ``snakemake
--cores N --keep-going --rerun-incomplete --scheduler greedy``) and through each
profile (``snakemake --profile PROFILE``, the README's cluster command), both from
the project's folder. Every run's group tables must equal the first local run's,
byte for byte. For each SLURM run it prints its wall time against the local run of
its round, the SLURM jobs (submissions) per recording, and where the excess goes:

- **queued**: submission to start, summed over jobs (``scontrol show job``);
- **start-up**: a job's SLURM run time minus the wall time of the rules it ran
  (their benchmark records): srun, the interpreter, the workflow parsed anew, once for the job and once
  more for each of its rules (the jobstep executor runs each rule in a Snakemake of its own), also given
  per Snakemake process;
- **status wait**: the job's end to the moment Snakemake saw it finished (its log),
  the cost of the plugin's status-check interval.

Usage::

    python benchmarks/bench_slurm.py --out /tmp/bench-slurm [--preset quick] [--cores 2] [--rounds 1]
    python benchmarks/bench_slurm.py --out /tmp/bench-slurm --profile profiles/slurm --profile /tmp/old-profile
"""

from __future__ import annotations

import argparse
import logging
import os
import re
import subprocess
import sys
import time
from collections import Counter
from datetime import datetime
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests" / "helpers"))

from bench_workflow import rule_table, write_manifest
from slurm_cluster import copy_run, single_node_cluster

from pipeline.config.model import ROLES

logger = logging.getLogger("bench_slurm")

#: A submission in Snakemake's log: its job id, the SLURM job id, its SLURM log (whose folder names the
#: rule or the group, and whose subfolder holds the job's wildcards).
SUBMITTED = re.compile(r"Job (\S+) has been submitted with SLURM jobid (\d+) \(log: (\S+?)\)")
#: A time stamp in Snakemake's log, then (on a following line) a finished job.
STAMP = re.compile(r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]$")
FINISHED = re.compile(r"^Finished jobid: (\S+)")
#: The rules that work on one recording (the simulation's work on a participant).
RECORDING_RULES = ("import_raw", "clean", "score", "epochs", "psd", "behaviour")
#: The README's local command (``--config manifest=…`` follows).
LOCAL = ("--keep-going", "--rerun-incomplete", "--scheduler", "greedy")
#: The group tables every run must write with the same bytes.
TABLES = ("bandpower.tsv", "behaviour.tsv", "dipoles.tsv", "rl.tsv", "exclusions.tsv", "stats/anova.tsv",
          "stats/posthoc.tsv", "stats/descriptives.tsv", "stats/summary.md")


def snakemake(*args: str) -> tuple[float, str]:
    """Run Snakemake in the project's folder; its wall time and its log (raises with the log's end when it
    fails)."""
    start = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=ROOT, capture_output=True, text=True,
                            check=False)
    wall = time.perf_counter() - start
    log = result.stdout + result.stderr
    if result.returncode != 0:
        raise RuntimeError(f"snakemake {' '.join(args)} failed:\n{log[-4000:]}")
    return wall, log


def finished_at(log: str) -> dict[str, datetime]:
    """When Snakemake's log says each job finished, by its Snakemake job id."""
    seen, stamp = {}, None
    for line in log.splitlines():
        if match := STAMP.match(line):
            stamp = datetime.strptime(match[1], "%a %b %d %H:%M:%S %Y")
        elif (match := FINISHED.match(line)) and stamp is not None:
            seen[match[1]] = stamp
    return seen


def slurm_times(job: str) -> dict[str, datetime]:
    """A finished SLURM job's submit, start and end times (the cluster keeps them for its MinJobAge)."""
    fields = dict(item.split("=", 1) for item in subprocess.run(
        ["scontrol", "-o", "show", "job", job], capture_output=True, text=True, check=True).stdout.split()
        if "=" in item)
    return {name: datetime.fromisoformat(fields[f"{name.capitalize()}Time"]) for name in ("submit", "start", "end")}


def recording_of(slurm_log: str) -> tuple[str, str] | None:
    """The (participant, role) whose work a SLURM job did, from its log's path; None for other jobs.

    A job of one rule logs to ``rule_<rule>/<its wildcards' values, joined by _>/``, a group job to
    ``group_<group id>_<its rules>/``, and the profile's recording groups are ``recording_<participant>_<role>``
    (participant ids are letters and digits).
    """
    parts = Path(slurm_log).parts
    folder, wildcards = parts[parts.index("slurm_logs") + 1: parts.index("slurm_logs") + 3]
    roles = "|".join(ROLES)
    if match := re.match(rf"group_recording_([A-Za-z0-9]+)_({roles})_", folder):
        return match[1], match[2]
    if folder.removeprefix("rule_") in RECORDING_RULES:
        values = wildcards.split("_")
        return values[0], values[-1]
    return None


def slurm_run_figures(log: str, derivatives: Path, slurmd_log: Path) -> dict[str, float]:
    """A SLURM run's jobs, the most and mean jobs per recording, and the overhead split (seconds); the job steps
    are counted in the node's log, ``slurmd_log``."""
    submitted = SUBMITTED.findall(log)
    per_recording = Counter(key for _, _, path in submitted if (key := recording_of(path)) is not None)
    seen = finished_at(log)
    queued = run = wait = 0.0
    for job, slurm_job, _ in submitted:
        times = slurm_times(slurm_job)
        queued += (times["start"] - times["submit"]).total_seconds()
        run += (times["end"] - times["start"]).total_seconds()
        if job in seen:
            wait += max(0.0, (seen[job] - times["end"]).total_seconds())
    computed = rule_table(derivatives.parent.parent)["total_s"].sum()
    # Each SLURM job starts Snakemake once, and inside it the jobstep executor starts Snakemake again for every
    # rule it runs (a job step: srun, then ``python -m snakemake --target-jobs``): the processes the start-up
    # is spread over.
    processes = len(submitted) + slurmd_log.read_text().count("launch task StepId=")
    return {"slurm_jobs": len(submitted), "per_recording_max": max(per_recording.values()),
            "per_recording_mean": sum(per_recording.values()) / len(per_recording), "job_s": run,
            "rules_s": computed, "startup_s": run - computed,
            "snakemake_processes": processes, "startup_per_process_s": (run - computed) / processes,
            "queued_s": queued, "status_wait_s": wait}


def same_tables(derivatives: Path, reference: Path, run: str) -> None:
    """Raise unless every group table of ``derivatives`` has the bytes of ``reference``'s."""
    for table in TABLES:
        if (derivatives / "group" / table).read_bytes() != (reference / "group" / table).read_bytes():
            raise RuntimeError(f"{run}: group/{table} differs from the first local run's")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", choices=("mini", "quick", "paper"), default="quick")
    parser.add_argument("--cores", type=int, default=2, help="the CPUs of the local run and of the SLURM node")
    parser.add_argument("--seed", type=int, default=42)
    parser.add_argument("--rounds", type=int, default=1, help="local and SLURM runs, one after the other, per round")
    parser.add_argument("--profile", type=Path, action="append",
                        help="a profile folder to run (repeatable; default: profiles/slurm)")
    parser.add_argument("--out", type=Path, required=True, help="an empty folder")
    args = parser.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")
    profiles = [path.resolve() for path in args.profile or [ROOT / "profiles" / "slurm"]]
    args.out.mkdir(parents=True, exist_ok=True)

    # The dataset, simulated once: every run starts from a copy of it, without what the workflow wrote.
    data = args.out / "dataset"
    data.mkdir(exist_ok=True)
    manifest = write_manifest(data, args.preset, args.seed, [])
    root = data / f"simulated-{args.preset}"
    simulated = [str(root / "dataset_description.json"),
                 str(root / "derivatives" / "simulation" / "dataset_description.json")]
    logger.info("simulating the %s preset's dataset", args.preset)
    snakemake(*simulated, "--cores", str(args.cores), "--config", f"manifest={manifest}")

    rows, reference = [], None
    for round_ in range(args.rounds):
        for name in ("local", *(profile.name for profile in profiles)):
            workdir = args.out / f"{round_}-{name}"
            copy_run(data, workdir, root / "derivatives")
            derivatives = workdir / f"simulated-{args.preset}" / "derivatives" / "neuroadapt"
            config = ("--config", f"manifest={workdir / 'data_manifest.yaml'}")
            logger.info("round %d: %s (load %s)", round_, name, " ".join(f"{x:.2f}" for x in os.getloadavg()))
            if name == "local":
                wall, _ = snakemake("--cores", str(args.cores), *LOCAL, *config)
                rows.append({"round": round_, "run": name, "wall_s": wall})
                local_wall = wall
            else:
                profile = next(path for path in profiles if path.name == name)
                state = args.out / f"state-{workdir.name}"
                with single_node_cluster(state, cpus=args.cores, min_job_age=7200):
                    wall, log = snakemake("--profile", str(profile), *config)
                    figures = slurm_run_figures(log, derivatives, state / "slurmd.log")
                rows.append({"round": round_, "run": name, "wall_s": wall, "x_local": wall / local_wall, **figures})
            reference = reference or derivatives
            same_tables(derivatives, reference, workdir.name)
            logger.info("%s", rows[-1])

    table = pd.DataFrame(rows).set_index(["round", "run"])
    logger.info("%s preset on %d CPUs from its simulated dataset (group tables byte-equal to the first local "
                "run's in every run); load at the end %s\n%s", args.preset, args.cores,
                " ".join(f"{x:.2f}" for x in os.getloadavg()), table.round(2).to_string())


if __name__ == "__main__":
    main()
