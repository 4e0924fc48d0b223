#!/usr/bin/env python3
"""SciPy's Mann-Whitney U test on the cases of tests/data/mannwhitney-scipy.csv.

    python3 .ci/mannwhitney_scipy.py --write tests/data/mannwhitney-scipy.csv
    python3 .ci/mannwhitney_scipy.py --check tests/data/mannwhitney-scipy.csv

The cases: sample sizes 3 to 12 on both sides (across SciPy's boundary
between the exact and the asymptotic method, both sizes above 8), with and
without ties, shifted by a range of offsets so that the p-values run from
tiny to 1, for the three alternatives; `method="auto"` as the engine's
`Method::Auto`. `--write` records SciPy's U, p and method beside each case;
`--check` recomputes them with the installed SciPy and fails on any
difference above 1e-12, so the table the Rust tests compare against is
SciPy's own.
"""

import argparse
import csv
import sys

import numpy as np
import scipy
from scipy.stats import mannwhitneyu
from scipy.stats._mannwhitneyu import _mwu_choose_method


def cases():
    rng = np.random.default_rng(2020)
    for n1 in range(3, 13):
        for n2 in range(3, 13):
            for ties in (False, True):
                shift = rng.uniform(-1.5, 1.5)
                if ties:
                    # Values on a coarse grid: ties within and across samples.
                    x = np.round(rng.normal(0.0, 1.0, n1) * 2) / 2
                    y = np.round((rng.normal(0.0, 1.0, n2) + shift) * 2) / 2
                else:
                    values = rng.permutation(n1 + n2) + rng.uniform(0, 0.5, n1 + n2)
                    x = values[:n1] / 4.0
                    y = values[n1:] / 4.0 + shift
                x = [round(float(v), 6) for v in x]
                y = [round(float(v), 6) for v in y]
                for alternative in ("two-sided", "less", "greater"):
                    yield n1, n2, x, y, alternative


def scipy_row(n1, n2, x, y, alternative):
    r = mannwhitneyu(x, y, alternative=alternative, method="auto")
    has_ties = len(set(x + y)) < n1 + n2
    method = _mwu_choose_method(n1, n2, has_ties)
    return float(r.statistic), float(r.pvalue), method


def fmt(values):
    return " ".join(repr(v) for v in values)


def main():
    parser = argparse.ArgumentParser()
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--write")
    group.add_argument("--check")
    args = parser.parse_args()
    if args.write:
        with open(args.write, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["n1", "n2", "alternative", "x", "y", "u", "p", "method"])
            for n1, n2, x, y, alt in cases():
                u, p, method = scipy_row(n1, n2, x, y, alt)
                w.writerow([n1, n2, alt, fmt(x), fmt(y), repr(u), repr(p), method])
        print(f"wrote {args.write} with SciPy {scipy.__version__}")
        return 0
    bad = 0
    rows = 0
    with open(args.check, newline="") as f:
        for row in csv.DictReader(f):
            rows += 1
            x = [float(v) for v in row["x"].split()]
            y = [float(v) for v in row["y"].split()]
            u, p, method = scipy_row(int(row["n1"]), int(row["n2"]), x, y, row["alternative"])
            if (
                abs(u - float(row["u"])) > 1e-12
                or abs(p - float(row["p"])) > 1e-12
                or method != row["method"]
            ):
                bad += 1
                print(f"differs: {row} -> u {u} p {p} {method}", file=sys.stderr)
    print(f"{args.check}: {rows} cases, {bad} differ from SciPy {scipy.__version__}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
