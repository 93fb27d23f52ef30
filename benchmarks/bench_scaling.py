"""Benchmark: how the cost grows with the study, per participant and per minute of recording.

Two parts, each storing its numbers in ``OUT/scaling.json`` (a part run later
adds to what an earlier one stored); the figure ``OUT/scaling.png`` and the
table ``OUT/scaling.md`` are drawn from all that is stored.

- ``--part clean``: ``neuroadapt clean`` on simulated 15-, 10- and 5-minute
  recordings (32 channels, 1000 Hz, as ``bench_clean.py`` simulates them, seed 1
  each), each a fresh process pinned to one core with one BLAS thread
  (``bench_peers.py``'s runner), repeats interleaved: wall and CPU seconds, and
  both per minute of recording.
- ``--part workflow``: the whole workflow on the first 4, 8 and 14 participants
  of the paper preset. The dataset is simulated once (the workflow's own
  simulation jobs, up to ``simulated_dataset``, on a manifest of all 14); each size is then a fresh
  Snakemake run, in its own folder, on a manifest that lists only its
  participants and its own derivatives folder (``--config derivatives=…``; the
  same simulated files; the ``simulate:`` block is kept, so the cleaning is
  still scored against the simulator's truth, and the simulation, whose outputs
  exist, is not run again). Wall seconds end to end,
  and the jobs' summed seconds per rule from Snakemake's ``benchmark:`` records
  (``bench_workflow.py``'s table), each also per participant.

Usage::

    python benchmarks/bench_scaling.py --part clean --out /tmp/bench-scaling
    python benchmarks/bench_scaling.py --part workflow --cores 2 --out /tmp/bench-scaling
    python benchmarks/bench_scaling.py --part workflow --dry-run --out /tmp/bench-scaling-plan  # plans only

A flat cost per unit (the last columns) means a linear total; the fitted
line's intercept is the fixed cost (start-up, group statistics).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_peers import ONE_THREAD, timed  # noqa: E402
from bench_workflow import rule_table  # noqa: E402

SEED = 42


def clean_part(out: Path, minutes: list[float], repeats: int, cpu: int) -> dict:
    """``neuroadapt clean`` on recordings of each length; runs per length."""
    inputs = out / "recordings"
    inputs.mkdir(parents=True, exist_ok=True)
    fifs = {}
    for length in minutes:
        fifs[length] = inputs / f"task_{length:g}min_raw.fif"
        if not fifs[length].is_file():
            subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_clean.py"), "--simulate-only",
                            "--minutes", str(length), "--seed", "1", "--fif", str(fifs[length])], check=True,
                           env={**os.environ, **ONE_THREAD})
    runs: dict[str, list[dict]] = {f"{length:g}": [] for length in minutes}
    for repeat in range(repeats):
        for length in minutes:
            target = out / "clean" / f"{length:g}min"
            wall, cpu_s = timed([sys.executable, "-m", "pipeline.cli", "clean", str(fifs[length]), "--out",
                                 str(target)], cpu, ROOT)
            ica = json.loads(next(target.glob("*_qc.json")).read_text())["stages"]["ica"]
            runs[f"{length:g}"].append({"wall_s": wall, "cpu_s": cpu_s, "ica_iterations": ica["n_iter"],
                                        "ica_samples": ica["n_samples_fitted"],
                                        "ica_components": ica["n_components"]})
            print(f"repeat {repeat + 1}: clean {length:g} min: wall {wall:.1f} s, CPU {cpu_s:.1f} s", flush=True)
    return runs


def write_manifest(path: Path, root: Path, n_participants: int) -> Path:
    """The paper preset's manifest, its dataset at ``root`` (absolute), listing its first ``n_participants``."""
    from pipeline.simulate.study import dataset_manifest
    from pipeline.simulate.presets import PRESETS

    manifest = dataset_manifest(PRESETS["paper"], SEED)
    manifest["participants"] = manifest["participants"][:n_participants]
    manifest["dataset"] = {"root": str(root)}
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(yaml.safe_dump(manifest, sort_keys=False))
    return path


def snakemake(folder: Path, manifest: Path, derivatives: Path, cores: int, *options: str) -> float:
    """Run the workflow in ``folder``, writing into ``derivatives``; its wall seconds."""
    start = time.perf_counter()
    subprocess.run([sys.executable, "-m", "snakemake", "--snakefile", str(ROOT / "Snakefile"), "--directory",
                    str(folder), "--cores", str(cores), "--keep-going", "--config", f"manifest={manifest}",
                    f"derivatives={derivatives}", *options], check=True)
    return time.perf_counter() - start


def workflow_part(out: Path, participants: list[int], cores: int, dry_run: bool = False) -> dict:
    """The workflow on the first n participants of one simulated paper dataset, for each n.

    Each size writes its derivatives into its own folder (``--config derivatives=…``), so
    every run starts from the same simulated files and nothing else; ``dry_run`` only plans
    the runs (``snakemake -n``), to check the manifests.
    """
    root = out / "simulated-paper"
    extra = ("-n",) if dry_run else ()
    full = write_manifest(out / "simulate" / "data_manifest.yaml", root, max(participants))
    simulate_s = snakemake(out / "simulate", full, root / "derivatives", cores, *extra, "simulated_dataset")
    sizes = {}
    for n in participants:
        folder = out / f"workflow-{n:02d}"
        manifest = write_manifest(folder / "data_manifest.yaml", root, n)
        wall = snakemake(folder, manifest, folder / "derivatives", cores, *extra)
        if dry_run:
            continue
        table = rule_table(folder)
        sizes[str(n)] = {"wall_s": wall, "job_s": float(table["total_s"].sum()),
                         "rules_s": table["total_s"].round(1).to_dict(),
                         "peak_rss_mb": float(table["peak_rss_mb"].max())}
        print(f"{n} participants: {wall:.0f} s wall, {table['total_s'].sum():.0f} job-seconds", flush=True)
    return {"cores": cores, "simulate_s": simulate_s, "sizes": sizes}


def fit_line(x: list[float], y: list[float]) -> tuple[float, float]:
    """Least-squares slope and intercept."""
    slope, intercept = np.polyfit(np.asarray(x, dtype=float), np.asarray(y, dtype=float), 1)
    return float(slope), float(intercept)


def report(out: Path, results: dict) -> None:
    """The table (printed and ``scaling.md``) and the figure (``scaling.png``) of what is stored."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    lines = []
    panels = [part for part in ("workflow", "clean") if part in results]
    fig, axes = plt.subplots(2, len(panels), figsize=(5.5 * len(panels), 7), squeeze=False)
    if "clean" in results:
        runs = results["clean"]
        minutes = sorted(runs, key=float)
        x = [float(m) for m in minutes]
        wall = [statistics.median(r["wall_s"] for r in runs[m]) for m in minutes]
        cpu = [statistics.median(r["cpu_s"] for r in runs[m]) for m in minutes]
        slope, intercept = fit_line(x, cpu)
        ica = [runs[m][0].get("ica_iterations", "?") for m in minutes], [runs[m][0].get("ica_samples", "?")
                                                                            for m in minutes]
        lines += ["## neuroadapt clean, one core (median of the repeats)", "",
                  "| minutes | wall s | CPU s | wall s / min | CPU s / min | ICA iterations | ICA samples |",
                  "|---:|---:|---:|---:|---:|---:|---:|"]
        lines += [f"| {m:g} | {w:.1f} | {c:.1f} | {w / m:.2f} | {c / m:.2f} | {i} | {k} |"
                  for m, w, c, i, k in zip(x, wall, cpu, *ica)]
        lines += ["", f"CPU s = {slope:.2f} · minutes {intercept:+.1f} (least squares)", ""]
        column = panels.index("clean")
        axes[0, column].plot(x, wall, "o-", label="wall")
        axes[0, column].plot(x, cpu, "s-", label="CPU")
        axes[0, column].plot(x, [slope * m + intercept for m in x], "k:", label="CPU, fitted line")
        axes[0, column].set(xlabel="recording, minutes", ylabel="s", title="neuroadapt clean (one core)")
        axes[0, column].legend()
        axes[1, column].plot(x, [w / m for m, w in zip(x, wall)], "o-", label="wall")
        axes[1, column].plot(x, [c / m for m, c in zip(x, cpu)], "s-", label="CPU")
        axes[1, column].set(xlabel="recording, minutes", ylabel="s per minute of recording", ylim=(0, None))
        axes[1, column].legend()
    if "workflow" in results:
        sizes = results["workflow"]["sizes"]
        counts = sorted(sizes, key=int)
        n = [int(c) for c in counts]
        wall = [sizes[c]["wall_s"] for c in counts]
        jobs = [sizes[c]["job_s"] for c in counts]
        slope, intercept = fit_line(n, wall)
        lines += [f"## The workflow, {results['workflow']['cores']} cores (simulation of the dataset apart: "
                  f"{results['workflow']['simulate_s']:.0f} s)", "",
                  "| participants | wall s | job s | wall s / participant | job s / participant | peak RSS MB |",
                  "|---:|---:|---:|---:|---:|---:|"]
        lines += [f"| {k} | {w:.0f} | {j:.0f} | {w / k:.1f} | {j / k:.1f} | {sizes[c]['peak_rss_mb']:.0f} |"
                  for k, c, w, j in zip(n, counts, wall, jobs)]
        lines += ["", f"wall s = {slope:.1f} · participants {intercept:+.0f} (least squares)", ""]
        column = panels.index("workflow")
        axes[0, column].plot(n, wall, "o-", label="wall")
        axes[0, column].plot(n, jobs, "s-", label="summed job seconds")
        axes[0, column].plot(n, [slope * k + intercept for k in n], "k:", label="wall, fitted line")
        axes[0, column].set(xlabel="participants", ylabel="s",
                            title=f"the workflow ({results['workflow']['cores']} cores)")
        axes[0, column].legend()
        axes[1, column].plot(n, [w / k for k, w in zip(n, wall)], "o-", label="wall")
        axes[1, column].plot(n, [j / k for k, j in zip(n, jobs)], "s-", label="summed job seconds")
        axes[1, column].set(xlabel="participants", ylabel="s per participant", ylim=(0, None))
        axes[1, column].legend()
    fig.tight_layout()
    fig.savefig(out / "scaling.png", dpi=120)
    plt.close(fig)
    (out / "scaling.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    print(f"figure: {out / 'scaling.png'}; table: {out / 'scaling.md'}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--part", choices=("clean", "workflow", "report"), required=True,
                        help="what to measure (report: only redraw the figure and table from scaling.json)")
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--minutes", type=float, nargs="+", default=[15.0, 10.0, 5.0])
    parser.add_argument("--participants", type=int, nargs="+", default=[4, 8, 14])
    parser.add_argument("--repeats", type=int, default=2, help="repeats of each cleaning (interleaved)")
    parser.add_argument("--cpu", type=int, default=0, help="the core the cleanings are pinned to")
    parser.add_argument("--cores", type=int, default=2, help="Snakemake's --cores for the workflow part")
    parser.add_argument("--dry-run", action="store_true", help="workflow part: only plan the runs (snakemake -n)")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    store = args.out / "scaling.json"
    results = json.loads(store.read_text()) if store.is_file() else {}
    if args.part == "clean":
        results["clean"] = clean_part(args.out, args.minutes, args.repeats, args.cpu)
    elif args.part == "workflow" and args.dry_run:
        workflow_part(args.out, args.participants, args.cores, dry_run=True)
        return
    elif args.part == "workflow":
        results["workflow"] = workflow_part(args.out, args.participants, args.cores)
    store.write_text(json.dumps(results, indent=1))
    report(args.out, results)


if __name__ == "__main__":
    main()
