"""Benchmark: the conflict classifier's training on a quiet machine and with cores taken by other processes.

Runs the workflow's ``train_conflict_net`` job (``train_or_load_conflict_net``: the simulated earlier study,
then DeepConvNet on its fixed torch threads) in a fresh process per run, for each environment given (e.g.
the OpenMP runtime's wait policy),
first on a quiet machine, then while ``--busy`` processes (started here, each spinning on one core, ended
by PID afterwards) take cores away: what a workflow job meets when another job shares its cores. Prints each
run's wall time and a digest of the network's weights (the same in every run: the thread count is fixed,
not the load).

Usage::

    python benchmarks/bench_training_load.py --preset quick --busy 1 --variants default OMP_WAIT_POLICY=PASSIVE
"""

from __future__ import annotations

import argparse
import hashlib
import multiprocessing
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def train(preset: str, seed: int, out: Path) -> None:
    """One training in this process: prints a digest of the weights."""
    import pipeline  # noqa: F401  (pins the kernels as in a workflow job)

    from pipeline.simulate.dataset import train_or_load_conflict_net
    from pipeline.simulate.presets import PRESETS
    from pipeline.threads import single_threaded_numerics

    single_threaded_numerics()
    classifier = train_or_load_conflict_net(out, PRESETS[preset], seed)
    state = classifier.model.state_dict()
    digest = hashlib.sha256(b"".join(tensor.numpy().tobytes() for tensor in state.values())).hexdigest()[:16]
    print(digest)


def spin() -> None:
    """Keep one core busy until ended."""
    while True:
        pass


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="quick")
    parser.add_argument("--seed", type=int, default=42)
    parser.add_argument("--busy", type=int, default=1, help="cores taken by spinning processes in the loaded runs")
    parser.add_argument("--variants", nargs="+", default=["default", "OMP_WAIT_POLICY=PASSIVE"],
                        help="environments to try, each NAME=VALUE[,NAME=VALUE…] ('default': as this one, "
                             "without OMP_WAIT_POLICY and GOMP_SPINCOUNT)")
    parser.add_argument("--train", type=Path, help=argparse.SUPPRESS)  # the child process's output
    args = parser.parse_args()
    if args.train is not None:
        train(args.preset, args.seed, args.train)
        return
    with tempfile.TemporaryDirectory() as folder:
        for load in ("quiet", f"{args.busy} core(s) busy"):
            spinners = []
            if load != "quiet":
                spinners = [multiprocessing.Process(target=spin, daemon=True) for _ in range(args.busy)]
                for process in spinners:
                    process.start()
            try:
                for number, variant in enumerate(args.variants):
                    env = {name: value for name, value in os.environ.items()
                           if name not in ("OMP_WAIT_POLICY", "GOMP_SPINCOUNT")}
                    env["PYTHONPATH"] = str(ROOT)
                    if variant != "default":
                        env.update(assignment.split("=", 1) for assignment in variant.split(","))
                    out = Path(folder) / f"{number}-{len(spinners)}.pt"
                    start = time.perf_counter()
                    digest = subprocess.run([sys.executable, __file__, "--preset", args.preset, "--seed", str(args.seed),
                                             "--train", str(out)], env=env, check=True, capture_output=True,
                                            text=True).stdout.split()[-1]
                    print(f"{load:<16} {variant:<28} {time.perf_counter() - start:7.1f} s  weights {digest}", flush=True)
            finally:
                for process in spinners:
                    process.kill()
                    process.join()


if __name__ == "__main__":
    main()
