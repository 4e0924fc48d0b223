#!/usr/bin/env python3
"""``affcore.GWR.fit`` from Python beside ``affcore gwr train`` and the
vectorised NumPy reference, on the same data and settings, in one run.

    benches/python-compare.sh [VENV]     # installs the package, runs this
    python benches/reference/gwr_python.py --affcore target/release/affcore

The data are the NumPy reference's perception-size blobs (20,000 x 200 in
150 Gaussian blobs), written by ``gwr_numpy.py --perception-size
--save-data``, which also times the reference; the settings are preset
`paper`, 50 epochs, one thread. The CLI's time is its whole run (reading
the CSV included); Python's is ``fit`` on the rows already in memory, and
separately the same with ``np.loadtxt`` reading the CSV first. Both save
their network and the files must be identical, which shows that the two
trained the same network on the same rows. Prints a Markdown table.
"""
import argparse
import json
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

import affcore

HERE = pathlib.Path(__file__).resolve().parent


def timed(f):
    """One call of f: its time (seconds) and its result."""
    start = time.perf_counter()
    result = f()
    return time.perf_counter() - start, result


def best(repeats, f):
    """The fastest of `repeats` calls of f (seconds) and f's last result."""
    runs = [timed(f) for _ in range(repeats)]
    return min(t for t, _ in runs), runs[-1][1]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--affcore", default="target/release/affcore", help="the CLI binary")
    ap.add_argument("--repeats", type=int, default=2, help="timed runs of each (the best counts)")
    ap.add_argument("--epochs", type=int, default=50)
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = pathlib.Path(tmp)
        data = tmp / "blobs.csv"
        ref = subprocess.run(
            [sys.executable, str(HERE / "gwr_numpy.py"), "--perception-size", "--save-data",
             str(data)],
            capture_output=True, text=True, check=True,
        )
        numpy = json.loads(ref.stdout.strip().splitlines()[-1])
        X = np.loadtxt(data, delimiter=",", ndmin=2)
        for precision in ("f32", "f64"):
            cli_file, py_file = tmp / f"cli-{precision}.gwr.json", tmp / f"py-{precision}.gwr.json"
            cmd = [a.affcore, "gwr", "train", "--data", str(data), "--preset", "paper",
                   "--epochs", str(a.epochs), "--precision", precision, "--threads", "1",
                   "--save", str(cli_file), "--json"]

            def cli():
                out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
                return json.loads(out.strip().splitlines()[-1])

            def fit(rows=None):
                model = affcore.GWR(base="paper", epochs=a.epochs, precision=precision, n_jobs=1)
                return model.fit(X if rows is None else rows)

            def read_and_fit():
                return fit(np.loadtxt(data, delimiter=",", ndmin=2))

            # Alternate the two, so that a slower stretch of the machine
            # falls on both.
            cli_s, py_s = [], []
            for _ in range(a.repeats):
                t, figures = timed(cli)
                cli_s.append(t)
                t, model = timed(fit)
                py_s.append(t)
            read_s, _ = timed(read_and_fit)
            model.save(py_file)
            same = py_file.read_bytes() == cli_file.read_bytes()
            if not same:
                sys.exit(f"{precision}: the CLI's and Python's networks differ")
            rows.append((f"`affcore gwr train ... --precision {precision}` (CSV read included)",
                         min(cli_s), figures["neurons"], figures["edges"], figures["qe"]))
            rows.append((f"`affcore.GWR(precision=\"{precision}\").fit(X)` (rows in memory; "
                         "network file identical to the CLI's)",
                         min(py_s), model.n_neurons_, len(model.edges_), model.qe_))
            rows.append((f"`np.loadtxt` + `fit` ({precision})", read_s, model.n_neurons_,
                         len(model.edges_), model.qe_))
        rows.append(("`benches/reference/gwr_numpy.py --perception-size` (vectorised NumPy, "
                     "f64)", numpy["seconds"], numpy["neurons"], numpy["edges"], numpy["qe"]))
    cli_f32 = rows[0][1]
    print("Perception size (20,000 x 200, preset `paper`, 50 epochs, one thread):")
    print()
    print("| implementation | time | neurons | edges | qe | time / CLI f32 | NumPy / time |")
    print("|---|---|---|---|---|---|---|")
    for what, seconds, neurons, edges, qe in rows:
        print(f"| {what} | {seconds:.2f} s | {neurons} | {edges} | {qe:.6f} | "
              f"{seconds / cli_f32:.3f} | {numpy['seconds'] / seconds:.1f} |")
    fit_f32, fit_f64 = rows[1][1], rows[4][1]
    print()
    print(f"Python fit / CLI: f32 {fit_f32 / rows[0][1]:.3f}, f64 {fit_f64 / rows[3][1]:.3f}; "
          f"NumPy / Python fit: f32 {numpy['seconds'] / fit_f32:.1f}x, "
          f"f64 {numpy['seconds'] / fit_f64:.1f}x")
    small_networks(a.repeats)


def small_networks(repeats):
    """The golden cases' 2-d blobs (2,000 rows, 10 epochs, a_T 0.95, f64):
    maps of 66 to 95 neurons, where a step costs little and the NumPy
    reference's time is mostly the interpreter's."""
    blobs = HERE.parent.parent / "tests" / "data" / "gwr-blobs.csv"
    X = np.loadtxt(blobs, delimiter=",", ndmin=2)
    print()
    print("The golden cases' 2-d blobs (2,000 x 2, preset `reference`, a_T 0.95, 10 epochs, "
          "f64):")
    print()
    print("| network | NumPy reference | `fit` | neurons (both) | NumPy / fit |")
    print("|---|---|---|---|---|")
    for contexts in (0, 5):
        ref = subprocess.run(
            [sys.executable, str(HERE / "gwr_numpy.py"), "--data", str(blobs), "--epochs", "10",
             "--contexts", str(contexts)],
            capture_output=True, text=True, check=True,
        )
        numpy = json.loads(ref.stdout.strip().splitlines()[-1])
        if contexts:
            make = lambda: affcore.GammaGWR(  # noqa: E731
                contexts=contexts, activation_threshold=0.95, epochs=10, threads=1)
        else:
            make = lambda: affcore.GWR(activation_threshold=0.95, epochs=10, n_jobs=1)  # noqa: E731
        seconds, model = best(repeats * 5, lambda: make().fit(X))
        if model.n_neurons_ != numpy["neurons"]:
            sys.exit(f"K {contexts}: {model.n_neurons_} neurons, NumPy {numpy['neurons']}")
        name = f"Gamma-GWR, K {contexts}" if contexts else "GWR"
        print(f"| {name} | {numpy['seconds']:.3f} s | {seconds * 1000:.1f} ms | "
              f"{model.n_neurons_} | {numpy['seconds'] / seconds:.0f} |")


if __name__ == "__main__":
    main()
