"""Simulating a whole dataset with ``n_jobs`` worker processes: wall time, peak memory, same bytes.

The DeepConvNet is trained (or loaded) once first and passed in, so only the
participants' simulation and writing are timed. The training and each
``n_jobs`` run in fresh Python processes of their own, started from this
small one (Linux keeps ``ru_maxrss`` across fork and exec), so each peak RSS
(the simulating process, and the largest of its workers from
``RUSAGE_CHILDREN``) is its own; the datasets' file hashes are compared at the end.

Usage::

    OMP_NUM_THREADS=1 python benchmarks/bench_simulate_dataset.py --preset quick --jobs 1 2 --out /tmp/bench-sim
"""

from __future__ import annotations

import argparse
import hashlib
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def dataset_digest(root: Path) -> str:
    """One sha256 over every file's relative path and bytes."""
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(root)).encode() + b"\0" + hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def run_once(preset: str, out: Path, seed: int, net: Path, n_jobs: int) -> dict:
    """Simulate into ``out`` in this process; wall time and peak RSS of it and of its largest worker."""
    from pipeline.simulate.dataset import simulate_dataset

    start = time.perf_counter()
    manifest = simulate_dataset(preset, out, seed=seed, conflict_net=net, n_jobs=n_jobs)
    wall = time.perf_counter() - start
    to_mb = 1 / 1024  # ru_maxrss is in KiB on Linux
    return {"n_jobs": n_jobs, "wall_s": wall,
            "parent_peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * to_mb,
            "worker_peak_rss_mb": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * to_mb,
            "cpu_s": sum(usage.ru_utime + usage.ru_stime
                         for usage in map(resource.getrusage, (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN))),
            "digest": dataset_digest(manifest.parent)}


def _child(args: argparse.Namespace, *extra: str) -> str:
    """Run this script again in a fresh process; its last line of output."""
    child = subprocess.run([sys.executable, __file__, "--preset", args.preset, "--seed", str(args.seed),
                            "--out", str(args.out), *extra], check=True, stdout=subprocess.PIPE, text=True)
    return child.stdout.strip().splitlines()[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", choices=("quick", "paper"), default="quick")
    parser.add_argument("--jobs", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--seed", type=int, default=42)
    parser.add_argument("--out", type=Path, required=True, help="an empty folder for the network and the datasets")
    parser.add_argument("--train", action="store_true", help=argparse.SUPPRESS)  # the training process
    parser.add_argument("--run-one", type=int, help=argparse.SUPPRESS)  # a simulating process
    args = parser.parse_args()
    net = args.out / "conflict_net.pt"
    if args.train:
        from pipeline.simulate.dataset import train_or_load_conflict_net
        from pipeline.simulate.presets import PRESETS

        start = time.perf_counter()
        train_or_load_conflict_net(net, PRESETS[args.preset], args.seed)
        print(f"{time.perf_counter() - start:.1f}")
        return
    if args.run_one is not None:
        print(json.dumps(run_once(args.preset, args.out / f"jobs-{args.run_one}", args.seed, net, args.run_one)))
        return

    args.out.mkdir(parents=True, exist_ok=True)
    print(f"conflict net ready in {float(_child(args, '--train')):.1f} s (not timed below)")
    results = []
    for n_jobs in args.jobs:
        r = json.loads(_child(args, "--run-one", str(n_jobs)))
        results.append(r)
        print(f"{args.preset} preset, n_jobs={n_jobs}: {r['wall_s']:.1f} s wall, {r['cpu_s']:.1f} s CPU, "
              f"peak RSS parent {r['parent_peak_rss_mb']:.0f} MB, largest worker {r['worker_peak_rss_mb']:.0f} MB")
    same = len({r["digest"] for r in results}) == 1
    print(f"datasets byte-identical across n_jobs {args.jobs}: {same} (sha256 {results[0]['digest'][:16]}…)")


if __name__ == "__main__":
    main()
