"""The quick preset through the SLURM profile: wall time, SLURM jobs, and where the overhead goes.

Starts the single-node SLURM of the tests (``tests/slurm_cluster.py``: root, Debian's
``slurm-wlm`` and ``munge``), simulates the preset's dataset, runs it once locally
(``snakemake --cores N``) and then through ``profiles/slurm`` as the README says,
with the profile's job groups and, for comparison, with a copy of the profile
without them. For each SLURM run it splits the wall time's excess over the jobs'
own computation into:

- **queued**: submission to start, summed over jobs (``scontrol show job``);
- **start-up**: a job's SLURM run time minus the wall time of the rules it ran
  (their benchmark records): srun, the interpreter, the workflow parsed anew;
- **status wait**: the job's end to the moment Snakemake saw it finished (its log),
  the cost of the plugin's status-check interval.

Usage::

    python benchmarks/bench_slurm.py --out /tmp/bench-slurm [--preset quick] [--cores 2]
    python benchmarks/bench_slurm.py --out /tmp/bench-slurm --reuse-local /tmp/bench-quick

(``--reuse-local`` takes the dataset and local outputs of an earlier
``bench_workflow.py --out`` run of the same preset instead of running it again.)
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import time
from datetime import datetime
from pathlib import Path

import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tests"))

from bench_workflow import rule_table, write_manifest
from slurm_cluster import copy_run, single_node_cluster

#: A submission in Snakemake's log: its job id, the SLURM job id.
SUBMITTED = re.compile(r"Job (\S+) has been submitted with SLURM jobid (\d+) ")
#: A time stamp in Snakemake's log, then (on a following line) a finished job.
STAMP = re.compile(r"^\[(\w{3} \w{3} +\d+ \d\d:\d\d:\d\d \d{4})\]$")
FINISHED = re.compile(r"^Finished jobid: (\S+)")


def snakemake(*args: str, cwd: Path) -> tuple[float, str]:
    """Run Snakemake; its wall time and its log (raises with the log's end when it fails)."""
    start = time.perf_counter()
    result = subprocess.run([sys.executable, "-m", "snakemake", *args], cwd=cwd, capture_output=True, text=True,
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


def overheads(log: str, derivatives: Path) -> dict[str, float]:
    """SLURM jobs and the overhead split (seconds) of one SLURM run."""
    submitted = SUBMITTED.findall(log)
    seen = finished_at(log)
    queued = run = wait = 0.0
    for job, slurm_job in submitted:
        times = slurm_times(slurm_job)
        queued += (times["start"] - times["submit"]).total_seconds()
        run += (times["end"] - times["start"]).total_seconds()
        if job in seen:
            wait += max(0.0, (seen[job] - times["end"]).total_seconds())
    computed = rule_table(derivatives.parent.parent)["total_s"].sum()
    return {"slurm_jobs": len(submitted), "job_s": run, "rules_s": computed, "startup_s": run - computed,
            "queued_s": queued, "status_wait_s": wait}


def profile_without_groups(out: Path) -> Path:
    """A copy of the SLURM profile without its job groups: one SLURM job per rule."""
    config = yaml.safe_load((ROOT / "profiles" / "slurm" / "config.yaml").read_text())
    config.pop("groups", None)
    folder = out / "profile-ungrouped"
    folder.mkdir(exist_ok=True)
    (folder / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    return folder


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", choices=("quick", "paper"), default="quick")
    parser.add_argument("--cores", type=int, default=2, help="the CPUs of the local run and of the SLURM node")
    parser.add_argument("--seed", type=int, default=42)
    parser.add_argument("--out", type=Path, required=True, help="an empty folder")
    parser.add_argument("--reuse-local", type=Path, help="the --out folder of a bench_workflow.py run to reuse")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)

    if args.reuse_local is None:
        local = args.out / "local"
        local.mkdir(exist_ok=True)
        manifest = write_manifest(local, args.preset, args.seed)
        wall, _ = snakemake("--snakefile", str(ROOT / "Snakefile"), "--directory", str(local), "--cores",
                            str(args.cores), "--config", f"manifest={manifest}", cwd=ROOT)
    else:
        local, manifest, wall = args.reuse_local, args.reuse_local / "data_manifest.yaml", float("nan")
    derivatives = local / f"simulated-{args.preset}" / "derivatives" / "neuroadapt"
    local_rules = rule_table(local)
    # the cluster runs start from the local run's simulated dataset: the local run's wall less the cores' time
    # its simulation jobs took (they ran beside the other jobs, so this is an estimate)
    simulation = [rule for rule in ("train_conflict_net", "simulate_first_half", "simulate_closed_loop",
                                    "simulated_dataset") if rule in local_rules.index]
    rows = [{"run": "local", "wall_s": wall - local_rules.loc[simulation, "total_s"].sum() / args.cores,
             "jobs": int(local_rules.drop(index=simulation)["jobs"].sum())}]

    for name, profile in (("slurm, grouped", ROOT / "profiles" / "slurm"),
                          ("slurm, one job per rule", profile_without_groups(args.out))):
        workdir = args.out / name.replace(", ", "-").replace(" ", "-")
        copy_run(local, workdir, derivatives.parent)
        run_manifest = workdir / "data_manifest.yaml"
        run_manifest.write_text(manifest.read_text())
        with single_node_cluster(args.out / f"state-{workdir.name}", cpus=args.cores, min_job_age=7200):
            wall, log = snakemake("--profile", str(profile), "--config", f"manifest={run_manifest}", cwd=ROOT)
            split = overheads(log, workdir / f"simulated-{args.preset}" / "derivatives" / "neuroadapt")
        rows.append({"run": name, "wall_s": wall, "jobs": split.pop("slurm_jobs"), **split})
        for table in ("bandpower.tsv", "behaviour.tsv", "dipoles.tsv", "stats/anova.tsv", "stats/posthoc.tsv"):
            ours = workdir / f"simulated-{args.preset}" / "derivatives" / "neuroadapt" / "group" / table
            if ours.read_bytes() != (derivatives / "group" / table).read_bytes():
                raise RuntimeError(f"{name}: group/{table} differs from the local run's")

    table = pd.DataFrame(rows).set_index("run")
    print(f"\n{args.preset} preset on {args.cores} CPUs (the simulation excluded; group tables byte-equal "
          "to the local run's in every SLURM run)")
    print(table.round(0).to_string())


if __name__ == "__main__":
    main()
