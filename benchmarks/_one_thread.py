"""One thread per process for every benchmark: imported first, before numpy, MuJoCo or OpenCV.

A benchmark measures one process doing one run, as a sweep's worker does; a BLAS or OpenMP
pool of several threads would make a single process look faster than a worker beside
others on the same cores, and its figure would move with the machine's load. A setting
already in the environment is kept (to measure the threaded case on purpose). The children
that ``--baseline`` starts inherit the setting, the older tree's too.
"""

from __future__ import annotations

import os

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "VECLIB_MAXIMUM_THREADS",
                    "NUMEXPR_NUM_THREADS")
for _name in THREAD_VARIABLES:
    os.environ.setdefault(_name, "1")


def described() -> str:
    """The thread settings, for a benchmark's header line."""
    return ", ".join(f"{name}={os.environ[name]}" for name in THREAD_VARIABLES[:2])
