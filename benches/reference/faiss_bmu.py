#!/usr/bin/env python3
"""FAISS's exact flat search on the shapes of `affcore gwr bench-bmu`.

    python benches/reference/faiss_bmu.py --sizes 458 4000 100000 --dim 200 \
        --queries 4096 --repeats 3 --threads 1 > faiss.json
    affcore gwr bench-bmu --backend cpu --threads 1 --sizes 458,4000,100000 \
        --queries 4096 --repeats 3 --peer faiss.json

For each size: `IndexFlatL2` over that many random vectors of `dim` values
in [-1, 1), one batch of `queries` random queries, k = 2 (the GWR's best
and second-best unit), timed best of `repeats` after a warm-up, on
`threads` OpenMP threads (its distances are a matrix product by the
OpenBLAS it ships with, whose kernels for this CPU the peer's name gives).
Prints JSON that `bench-bmu --peer` reads: the
peer, its version and threads, and per size the neurons, dim, queries and
seconds. GFLOP/s count 2 x dim operations per query-neuron pair, as
bench-bmu does. benches/faiss-compare.sh installs FAISS (`faiss-cpu` from
PyPI) in a virtual environment and runs both.

Needs NumPy and FAISS.
"""
import argparse
import ctypes
import json
import time

import faiss
import numpy as np


def blas_core():
    """The kernels FAISS's OpenBLAS chose for this CPU (OpenBLAS's own name,
    `Haswell`, `SkylakeX`, ...; OPENBLAS_CORETYPE overrides the choice), or
    None where no OpenBLAS is loaded."""
    with open("/proc/self/maps") as maps:
        libs = {line.split()[-1] for line in maps if "openblas" in line.lower()}
    for lib in sorted(libs):
        try:
            name = ctypes.CDLL(lib).openblas_get_corename
        except (OSError, AttributeError):
            continue
        name.restype = ctypes.c_char_p
        return name().decode()
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[458, 4000, 100000])
    ap.add_argument("--dim", type=int, default=200)
    ap.add_argument("--queries", type=int, default=4096)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--k", type=int, default=2)
    a = ap.parse_args()
    faiss.omp_set_num_threads(a.threads)
    rng = np.random.default_rng(1)
    largest = max(a.sizes)
    weights = rng.uniform(-1.0, 1.0, (largest, a.dim)).astype(np.float32)
    queries = rng.uniform(-1.0, 1.0, (a.queries, a.dim)).astype(np.float32)
    sizes = []
    for n in a.sizes:
        index = faiss.IndexFlatL2(a.dim)
        index.add(np.ascontiguousarray(weights[:n]))
        index.search(queries, a.k)  # warm-up
        best = float("inf")
        for _ in range(max(a.repeats, 1)):
            start = time.perf_counter()
            index.search(queries, a.k)
            best = min(best, time.perf_counter() - start)
        sizes.append({"neurons": n, "dim": a.dim, "queries": a.queries, "seconds": best,
                      "gflops": 2.0 * a.dim * n * a.queries / best / 1e9})
    core = blas_core()
    print(json.dumps({
        "peer": f"FAISS IndexFlatL2, k = {a.k}" + (f", OpenBLAS {core} kernels" if core else ""),
        "version": faiss.__version__,
        "threads": a.threads,
        "sizes": sizes,
    }, indent=2))


if __name__ == "__main__":
    main()
