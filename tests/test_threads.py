"""One BLAS and OpenMP thread in every process of the pipeline, whatever the environment asked for."""

from __future__ import annotations

import json
import os
import subprocess
import sys

from conftest import PROJECT_ROOT

_PROBE = """
import json
from pipeline.threads import single_threaded_numerics
single_threaded_numerics()
import scipy.linalg, sklearn.decomposition, threadpoolctl  # each brings its own BLAS or OpenMP
print(json.dumps({info["filepath"].rsplit("/", 1)[-1]: info["num_threads"]
                  for info in threadpoolctl.threadpool_info()}))
"""


def test_libraries_loaded_before_and_after_run_on_one_thread():
    env = {**os.environ, "OMP_NUM_THREADS": "2", "OPENBLAS_NUM_THREADS": "2", "PYTHONPATH": str(PROJECT_ROOT)}
    result = subprocess.run([sys.executable, "-c", _PROBE], capture_output=True, text=True, env=env, check=True)
    threads = json.loads(result.stdout)
    assert len(threads) >= 2, threads  # NumPy's OpenBLAS and at least SciPy's or scikit-learn's runtime
    assert set(threads.values()) == {1}, threads
