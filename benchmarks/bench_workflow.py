"""The whole workflow end to end: wall time, and wall time and peak memory per rule.

Runs the project's Snakefile on a fresh simulated dataset of a preset (the
simulation is the workflow's first steps), then reads the records Snakemake's
``benchmark:`` directive wrote for every job (wall seconds, peak RSS) and the
last line of every job's log, where ``pipeline.logs.job_log`` records what the
job's process used since it started by the kernel's account (``getrusage``),
with its start-up (the CPU before the job's log opened: the interpreter, the
imports, Snakemake's preamble), and prints them per rule: jobs, total and longest
wall time, CPU time by both accounts, start-up, largest peak memory. Snakemake's own ``cpu_time``
samples the job's processes once a second and counted half of what the kernel
did for a clean job (15.3 s of 33.5 s), so the CPU outside the jobs is the
whole run's CPU (Snakemake and every process it waited for) less the jobs'
rusage: Snakemake's scheduling and what it runs between jobs. The main
process's own CPU time (read from ``/proc`` while it runs) is printed beside it.

Usage::

    python benchmarks/bench_workflow.py --preset paper --cores 2 --out /tmp/bench-paper
    python benchmarks/bench_workflow.py --preset quick --cores 2 --out /tmp/bench-quick
    python benchmarks/bench_workflow.py --preset quick --cores 2 --out /tmp/bench-fused --set ica.density=fused
"""

from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import threading
import time
from pathlib import Path

import pandas as pd
import yaml

ROOT = Path(__file__).resolve().parents[1]


def write_manifest(out: Path, preset: str, seed: int, settings: list[str]) -> Path:
    """A manifest naming the preset's dataset under ``out`` (the simulator's own participant list), with the
    parameters ``settings`` names (``SECTION.FIELD=VALUE``, the value read as YAML)."""
    sys.path.insert(0, str(ROOT))
    from pipeline.simulate.study import dataset_manifest
    from pipeline.simulate.presets import PRESETS

    manifest = dataset_manifest(PRESETS[preset], seed)
    manifest["dataset"] = {"root": f"simulated-{preset}", "derivatives": f"simulated-{preset}/derivatives"}
    for setting in settings:
        name, _, value = setting.partition("=")
        section, _, field = name.partition(".")
        manifest.setdefault("parameters", {}).setdefault(section, {})[field] = yaml.safe_load(value)
    path = out / "data_manifest.yaml"
    path.write_text(yaml.safe_dump(manifest, sort_keys=False))
    return path


def logged_cpu(out: Path) -> pd.DataFrame:
    """Per rule: the CPU seconds its jobs' logs record (``pipeline.logs.job_log``'s last line), in all
    (``rusage_cpu_s``) and before each job's log opened (``startup_s``)."""
    sys.path.insert(0, str(ROOT))
    from pipeline.logs import logged_resources

    rows = []
    for log in out.rglob("*.log"):
        folders = {parent.name for parent in log.parents}
        if not folders & {"logs", "neuroadapt-logs"} or ".snakemake" in folders:
            continue
        usage = logged_resources(log)
        if usage is not None:
            rows.append({"rule": log.stem if log.parent.name in ("logs", "neuroadapt-logs") else log.parent.name,
                         "rusage_cpu_s": usage["cpu"], "startup_s": usage["startup"]})
    return pd.DataFrame(rows).groupby("rule")[["rusage_cpu_s", "startup_s"]].sum()


def rule_table(out: Path) -> pd.DataFrame:
    """Per rule: jobs, total and longest wall time (s), CPU (s) by Snakemake's benchmark and by the jobs' logs,
    largest peak RSS (MB)."""
    rows = []
    folders = ("benchmarks", "neuroadapt-benchmarks")  # the simulation's, beside the dataset; the workflow's
    for record in (path for folder in folders for path in out.rglob(f"{folder}/**/*.tsv")):
        frame = pd.read_csv(record, sep="\t")
        rows.append({"rule": record.parent.name if record.parent.name not in folders else record.stem,
                     "s": float(frame["s"].iloc[0]), "cpu_s": float(frame["cpu_time"].iloc[0]),
                     "max_rss_mb": float(frame["max_rss"].iloc[0])})
    table = pd.DataFrame(rows).groupby("rule").agg(jobs=("s", "size"), total_s=("s", "sum"), max_s=("s", "max"),
                                                   cpu_s=("cpu_s", "sum"), peak_rss_mb=("max_rss_mb", "max"))
    logged = logged_cpu(out).reindex(table.index)
    table.insert(4, "rusage_cpu_s", logged["rusage_cpu_s"])
    table.insert(5, "startup_s", logged["startup_s"])
    return table.sort_values("total_s", ascending=False)


def own_cpu_seconds(process: subprocess.Popen, clock_ticks: int) -> list[float]:
    """Start following ``process``'s own CPU time (not its children's); the list holds the last reading."""
    reading = [0.0]

    def follow() -> None:
        stat = Path(f"/proc/{process.pid}/stat")
        while process.poll() is None:
            try:
                fields = stat.read_text().rpartition(")")[2].split()
                reading[0] = (int(fields[11]) + int(fields[12])) / clock_ticks  # utime, stime
            except (OSError, IndexError, ValueError):
                pass
            time.sleep(0.5)

    threading.Thread(target=follow, daemon=True).start()
    return reading


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", choices=("mini", "quick", "paper"), default="quick")
    parser.add_argument("--cores", type=int, default=2)
    parser.add_argument("--seed", type=int, default=42)
    parser.add_argument("--out", type=Path, required=True, help="an empty folder for the dataset and its outputs")
    parser.add_argument("--set", action="append", default=[], metavar="SECTION.FIELD=VALUE",
                        help="a parameter of the manifest, e.g. ica.density=fused (repeatable)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    manifest = write_manifest(args.out, args.preset, args.seed, args.set)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    snakemake = subprocess.Popen([sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"),
                                  "--directory", str(args.out), "--cores", str(args.cores), "--keep-going",
                                  "--config", f"manifest={manifest}"])
    main_cpu = own_cpu_seconds(snakemake, os.sysconf("SC_CLK_TCK"))
    if snakemake.wait():
        raise SystemExit(f"snakemake exited with {snakemake.returncode}")
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    table = rule_table(args.out)
    in_jobs = table["rusage_cpu_s"].sum()
    outside = cpu - in_jobs
    print(f"\n{args.preset} preset, {args.cores} cores: {wall:.0f} s wall end to end "
          f"(largest job peak RSS {table['peak_rss_mb'].max():.0f} MB)")
    print(f"CPU {cpu:.0f} s in all (system {after.ru_stime - before.ru_stime:.0f} s), {in_jobs:.0f} s in the jobs "
          f"by their rusage ({table['cpu_s'].sum():.0f} s by Snakemake's benchmark records), {outside:.0f} s outside "
          f"them ({100 * outside / cpu:.1f} %); Snakemake's main process {main_cpu[0]:.0f} s; the jobs' start-up "
          f"(before each job's log opened) {table['startup_s'].sum():.0f} s")
    print(table.round(1).to_string())


if __name__ == "__main__":
    main()
