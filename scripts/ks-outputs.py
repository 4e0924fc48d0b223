#!/usr/bin/env python3
"""Whether two crowd runs' sessions come from the same distributions.

Reads the sessions.csv of two `affcore run` output folders of a crowd (two
builds, or two seeds) and runs SciPy's two-sample Kolmogorov-Smirnov test
on every numeric column of every condition: what the simulated
respondents did (rejections, final offers, the chunks they stayed) and
the robots' moods at the end. The p-values are Bonferroni-corrected for
the number of tests; the exit status is 1 when a corrected p is below
ALPHA (0.01), 0 otherwise, 2 on bad input.

    scripts/ks-outputs.py BEFORE_OUT AFTER_OUT
    scripts/ks-outputs.py --self-test

Runs with independent seeds test the distributions; runs with the same
seed are not independent samples (KS is then conservative), and the
script says how many sessions differ at all.
"""

import csv
import sys
from pathlib import Path

ALPHA = 0.01
COLUMNS = ("rejections", "first_offer", "final_offer", "chunks", "mood_arousal", "mood_valence")


def read(folder):
    path = Path(folder) / "sessions.csv"
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        sys.exit(f"{path}: {e.strerror}")
    if not rows:
        sys.exit(f"{path}: no sessions")
    missing = [c for c in ("condition", *COLUMNS) if c not in rows[0]]
    if missing:
        sys.exit(f"{path}: no column {', '.join(missing)}")
    by = {}
    for line, row in enumerate(rows, start=2):
        values = by.setdefault(row["condition"], {c: [] for c in COLUMNS})
        for c in COLUMNS:
            if row[c] == "":
                continue
            try:
                values[c].append(float(row[c]))
            except ValueError:
                sys.exit(f"{path}, line {line}, column {c}: {row[c]!r} is not a number")
    return rows, by


def compare(before, after):
    """Rows of (condition, column, n before, n after, D, p) and the test count."""
    from scipy.stats import ks_2samp

    out = []
    for condition in sorted(set(before) & set(after)):
        for c in COLUMNS:
            x, y = before[condition][c], after[condition][c]
            if len(x) < 2 or len(y) < 2:
                continue
            r = ks_2samp(x, y)
            out.append((condition, c, len(x), len(y), float(r.statistic), float(r.pvalue)))
    return out


def report(rows_before, rows_after, tests):
    same = sum(1 for a, b in zip(rows_before, rows_after) if a == b)
    print(f"{len(rows_before)} and {len(rows_after)} sessions; {same} rows identical")
    m = len(tests)
    print(f"{m} two-sample Kolmogorov-Smirnov tests (SciPy), Bonferroni-corrected:")
    print("| condition | column | n | D | p | corrected p |")
    print("|---|---|---|---|---|---|")
    moved = 0
    for condition, c, n1, n2, d, p in tests:
        corrected = min(1.0, p * m)
        moved += corrected < ALPHA
        print(f"| {condition} | {c} | {n1} / {n2} | {d:.4f} | {p:.4f} | {corrected:.4f} |")
    smallest = min((t[5] for t in tests), default=1.0)
    print(f"smallest p {smallest:.4f}, corrected {min(1.0, smallest * m):.4f}; "
          f"{moved} below {ALPHA} corrected")
    return moved


def self_test():
    import random

    rng = random.Random(1)
    base = {"a": {c: [rng.gauss(0, 1) for _ in range(400)] for c in COLUMNS}}
    same = {"a": {c: [rng.gauss(0, 1) for _ in range(400)] for c in COLUMNS}}
    shifted = {"a": {c: [rng.gauss(0.5, 1) for _ in range(400)] for c in COLUMNS}}
    assert all(min(1.0, t[5] * 6) >= ALPHA for t in compare(base, same))
    assert all(min(1.0, t[5] * 6) < ALPHA for t in compare(base, shifted))
    print("ks-outputs self-test: ok")


def main(argv):
    if argv == ["--self-test"]:
        self_test()
        return 0
    if len(argv) != 2:
        print(__doc__.strip().splitlines()[0], file=sys.stderr)
        print("usage: ks-outputs.py BEFORE_OUT AFTER_OUT | --self-test", file=sys.stderr)
        return 2
    rows_before, before = read(argv[0])
    rows_after, after = read(argv[1])
    if set(before) != set(after):
        sys.exit(f"the runs' conditions differ: {sorted(before)} and {sorted(after)}")
    return 1 if report(rows_before, rows_after, compare(before, after)) else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
