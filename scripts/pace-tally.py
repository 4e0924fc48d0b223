#!/usr/bin/env python3
"""Tallies how often a crowd lands inside Table V's shape.

Reads the crowd results of runs of scenarios/paper-pace.toml (one output
folder per `--seed`), the scenario's own reading and each variant's, and
prints, per reading, on how many seeds every condition lies inside each of
Table V's ranges and inside all of them at once, then each figure's range
over the seeds and conditions:

    scripts/pace-tally.py runs/pace-777 runs/pace-888 ...
    scripts/pace-tally.py --self-test   # checks the tally on made-up runs

The ranges: interactions 6.5-11.5, first offer 12-18, accepted offer 39-49,
final offer of aborted negotiations 45-52 (a condition with none aborted
misses it), success 75-95 %.
"""

import json
import sys
from pathlib import Path

RANGES = {
    "interactions": (6.5, 11.5),
    "first_offer": (12.0, 18.0),
    "accepted_offer": (39.0, 49.0),
    "final_offer_if_rejected": (45.0, 52.0),
    "success_rate": (0.75, 0.95),
}


def value(condition, field):
    v = condition.get(field)
    if isinstance(v, dict):
        v = v.get("mean")
    return v


def inside(condition, field):
    v = value(condition, field)
    low, high = RANGES[field]
    return v is not None and low <= v <= high


def readings(run):
    yield "default", run / "crowd" / "results.json"
    variants = run / "variants"
    if variants.is_dir():
        for v in sorted(variants.iterdir()):
            yield v.name, v / "crowd" / "results.json"


def tally_runs(runs):
    """Per reading: seeds, and seeds inside each range and all of them."""
    tally = {}
    for run in map(Path, runs):
        for name, path in readings(run):
            if not path.is_file():
                raise SystemExit(f"{path}: no crowd results")
            conditions = json.loads(path.read_text())["conditions"]
            row = tally.setdefault(name, {f: 0 for f in [*RANGES, "all"]} | {"seeds": 0})
            row["seeds"] += 1
            for f in RANGES:
                values = [value(c, f) for c in conditions]
                row.setdefault("spread", {}).setdefault(f, []).extend(
                    v for v in values if v is not None
                )
            each = {f: all(inside(c, f) for c in conditions) for f in RANGES}
            for f, ok in each.items():
                row[f] += ok
            row["all"] += all(each.values())
    return tally


def self_test():
    import tempfile

    def condition(interactions, aborted_final):
        return {
            "interactions": {"mean": interactions},
            "first_offer": {"mean": 14.0},
            "accepted_offer": {"mean": 44.0},
            "final_offer_if_rejected": {"mean": aborted_final},
            "success_rate": 0.85,
        }

    with tempfile.TemporaryDirectory() as tmp:
        runs = []
        for seed, (interactions, aborted) in enumerate([(8.7, 48.0), (2.6, 48.0), (8.7, None)]):
            crowd = Path(tmp, f"run-{seed}", "crowd")
            crowd.mkdir(parents=True)
            conditions = [condition(8.0, 47.0), condition(interactions, aborted)]
            (crowd / "results.json").write_text(json.dumps({"conditions": conditions}))
            runs.append(str(crowd.parent))
        row = tally_runs(runs)["default"]
        expected = {"seeds": 3, "interactions": 2, "first_offer": 3, "accepted_offer": 3,
                    "final_offer_if_rejected": 2, "success_rate": 3, "all": 1}
        spread = row.pop("spread")
        assert row == expected, row
        assert spread["interactions"] == [8.0, 8.7, 8.0, 2.6, 8.0, 8.7], spread
    print("pace-tally: self-test passed")
    return 0


def main(runs):
    if runs == ["--self-test"]:
        return self_test()
    if not runs:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    tally = tally_runs(runs)
    fields = [*RANGES, "all"]
    print("| reading | seeds | " + " | ".join(fields) + " |")
    print("|---|---|" + "---|" * len(fields))
    for name, row in tally.items():
        cells = " | ".join(str(row[f]) for f in fields)
        print(f"| {name} | {row['seeds']} | {cells} |")
    print()
    print("| reading | " + " | ".join(RANGES) + " |")
    print("|---|" + "---|" * len(RANGES))
    for name, row in tally.items():
        spread = row.get("spread", {})
        cells = []
        for f in RANGES:
            v = spread.get(f, [])
            scale = 100.0 if f == "success_rate" else 1.0
            cells.append(f"{scale * min(v):.1f}-{scale * max(v):.1f}" if v else "-")
        print(f"| {name} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
