"""Robot + operator simulation of one 15-minute open-loop condition: time and peak memory on one core.

Run from the project root::

    OMP_NUM_THREADS=1 python benchmarks/bench_robot.py [--duration 900] [--out FILE.mcap]
"""

from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from pipeline.control.policy import OpenLoopPolicy  # noqa: E402
from pipeline.io.robot import write_robot_log  # noqa: E402
from pipeline.simulate.operator import OperatorTraits  # noqa: E402
from pipeline.simulate.condition import simulate_condition  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=900.0, help="condition length in s (default: %(default)s)")
    parser.add_argument("--out", default=None, help="also write the MCAP here (default: a temporary file)")
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    traits = OperatorTraits.draw(rng)
    start = time.perf_counter()
    result = simulate_condition(OpenLoopPolicy(np.random.default_rng(1)), traits, duration_s=args.duration, rng=rng)
    simulated = time.perf_counter() - start
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(args.out) if args.out else Path(tmp) / "robot.mcap"
        start = time.perf_counter()
        write_robot_log(path, result.log)
        written = time.perf_counter() - start
        size_mb = path.stat().st_size / 1e6
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    n = len(result.log.state)
    print(f"simulated {args.duration:.0f} s: {n} samples, {len(result.trials)} trials, {len(result.events)} events")
    print(f"simulation {simulated:.2f} s ({simulated / n * 1e6:.1f} us/sample), MCAP write {written:.2f} s "
          f"({size_mb:.1f} MB), peak RSS {peak_mb:.0f} MB")


if __name__ == "__main__":
    main()
