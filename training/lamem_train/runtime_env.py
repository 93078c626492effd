"""Process environment that makes Debian's python3-torch usable on this
machine (measured, training/notebook/training-recipes-1-19.md "Speed"):

  * glibc malloc thresholds raised (MALLOC_TRIM_THRESHOLD_, MALLOC_MMAP_-
    THRESHOLD_, MALLOC_TOP_PAD_): torch otherwise returns freed tensors to
    the OS and pays a page fault per 4 KB page on the next allocation (about
    14 us per page in this VM), about 2x on a training step;
  * OpenBLAS (OpenMP build) ahead of the system libblas.so.3, which may be
    the netlib reference BLAS (about 20x slower GEMMs here);
  * OMP_WAIT_POLICY=passive: with the 2 cores shared by several processes,
    spinning OpenMP barriers wait for a descheduled thread (the C++
    services set the same, common/service).

glibc and the dynamic loader read these only at process start, so
ensure() re-executes the interpreter once with them set.
"""

import os
import sys

OPENBLAS_DIR = "/usr/lib/x86_64-linux-gnu/openblas-openmp"
MALLOC = {"MALLOC_TRIM_THRESHOLD_": "17179869184",   # never trim the heap
          "MALLOC_MMAP_THRESHOLD_": "33554432",      # glibc's maximum: big tensors from the heap, not mmap
          "MALLOC_TOP_PAD_": "1073741824"}           # grow the heap in large steps
MARK = "LAMEM_TRAIN_ENV"


def ensure():
    if os.environ.get(MARK) == "1":
        return
    env = dict(os.environ)
    env[MARK] = "1"
    for k, v in MALLOC.items():
        env.setdefault(k, v)
    env.setdefault("OMP_WAIT_POLICY", "passive")
    if os.path.isdir(OPENBLAS_DIR):
        env["LD_LIBRARY_PATH"] = OPENBLAS_DIR + (":" + env["LD_LIBRARY_PATH"] if env.get("LD_LIBRARY_PATH") else "")
    sys.stdout.flush()
    sys.stderr.flush()
    os.execve(sys.executable, [sys.executable] + sys.argv, env)
