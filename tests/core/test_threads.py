"""Inside a strategy run BLAS and OpenMP use one thread whatever the environment says,
CasADi's own OpenBLAS under IPOPT and MUMPS included (the README asked users to set
OMP_NUM_THREADS=1 themselves)."""

from __future__ import annotations

import json
import os
import subprocess
import sys

SCRIPT = """
import json
from threadpoolctl import threadpool_info
from codesign_ocp import examples
from codesign_ocp.strategies import STRATEGIES, run_strategy

seen = []

def probe(problem, transcription, solver_options, **options):
    res = STRATEGIES["simultaneous"](problem, transcription, solver_options, refine=None, **options)
    seen.extend(threadpool_info())
    return res

STRATEGIES["probe"] = probe
assert run_strategy("probe", examples.actuator_sizing(N=10), {"scheme": "trapezoidal"}).success
print(json.dumps([(i["filepath"], i["num_threads"]) for i in seen]))
print(json.dumps([(i["filepath"], i["num_threads"]) for i in threadpool_info()]))
"""


def test_strategies_run_blas_on_one_thread_without_environment_variables(tmp_path):
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
    }
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT], env=env, capture_output=True, text=True, cwd=tmp_path
    )
    assert done.returncode == 0, done.stderr
    inside, after = (json.loads(line) for line in done.stdout.strip().splitlines()[-2:])
    assert any("libcasadi-tp-openblas" in path for path, _ in inside)
    assert all(n == 1 for _, n in inside), inside
    if (os.cpu_count() or 1) > 1:  # restored after the run (the default is the core count)
        assert any(n > 1 for _, n in after), after
