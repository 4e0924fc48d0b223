#!/usr/bin/env python3
"""Whether a build's headline figures lie inside another build's spread of
seeds.

Runs each SCENARIO with the BEFORE binary at SEEDS seeds (the scenario's
own seed and the next SEEDS - 1) and with the AFTER binary at the
scenario's own seed, reads the numbers of the headline lines `affcore run`
prints at its end: the headline lines (`mood-experiment: ...`,
`pretrain: ...`, `study: ...`) and each trained network's neurons, edges
and errors. It prints a table of each figure's range over the BEFORE
seeds and the AFTER value, inside or outside, and for each kind of figure
how many lie outside beside how many would if AFTER were one more seed of
BEFORE (a figure that varies falls outside the range of n seeds with
probability 2 / (n + 1)). The exit status is 1 when a headline figure lies
outside, 0 otherwise, 2 on bad input.

    scripts/seed-spread.py BEFORE_BIN AFTER_BIN [--seeds N] SCENARIO.toml...
"""

import re
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

NUMBER = re.compile(r"-?\d+(?:\.\d+)?")
# Lines whose numbers are figures, and what they start with.
HEADLINES = ("mood-experiment: ", "pretrain: ", "study: ")
# The trained networks' lines: name, neurons, edges and errors.
NETWORK = re.compile(r"^(\S+)\s+neurons\s+\d+")
FIELD = re.compile(r"(neurons|edges|qe_train|qe)\s+(-?[\d.]+)")


def headlines(binary, scenario, seed):
    with tempfile.TemporaryDirectory() as out:
        run = subprocess.run(
            [binary, "run", scenario, "--seed", str(seed), "--out", out],
            capture_output=True,
            text=True,
        )
    if run.returncode != 0:
        sys.exit(f"{binary} run {scenario} --seed {seed} failed ({run.returncode}):\n"
                 + run.stderr[-2000:])
    figures = {}
    for line in run.stdout.splitlines():
        trained = NETWORK.match(line)
        if trained:
            name = trained.group(1)
            for field, value in FIELD.findall(line):
                figures[f"{name} {field}"] = float(value)
    for line in run.stdout.splitlines() + run.stderr.splitlines():
        for head in HEADLINES:
            if line.startswith(head):
                # Wall-clock figures are not results.
                text = re.sub(r"in [\d.]+ s \([^)]*\)", "", line)
                text = re.sub(r"\(paper [^)]*\)", "", text)
                for i, value in enumerate(NUMBER.findall(text)):
                    figures[f"{head.strip(': ')} #{i + 1}"] = float(value)
    return figures


def main(argv):
    seeds = 5
    if len(argv) >= 2 and "--seeds" in argv:
        i = argv.index("--seeds")
        try:
            seeds = int(argv[i + 1])
        except (IndexError, ValueError):
            sys.exit("--seeds takes a number")
        del argv[i : i + 2]
    if len(argv) < 3 or seeds < 2:
        print(__doc__.strip(), file=sys.stderr)
        return 2
    before, after, scenarios = argv[0], argv[1], argv[2:]
    # kind -> [figures, varying, outside]
    tally = {"headline": [0, 0, 0], "network": [0, 0, 0]}
    print("| scenario | figure | before, seeds | after | inside |")
    print("|---|---|---|---|---|")
    for scenario in scenarios:
        try:
            own = tomllib.loads(Path(scenario).read_text()).get("seed", 0)
        except (OSError, tomllib.TOMLDecodeError) as e:
            sys.exit(f"{scenario}: {e}")
        spread = [headlines(before, scenario, own + k) for k in range(seeds)]
        now = headlines(after, scenario, own)
        for name, value in now.items():
            seen = [s[name] for s in spread if name in s]
            if not seen:
                continue
            low, high = min(seen), max(seen)
            inside = low <= value <= high
            kind = "headline" if "#" in name else "network"
            tally[kind][0] += 1
            tally[kind][1] += low < high
            tally[kind][2] += not inside
            print(f"| {Path(scenario).stem} | {name} | {low:g} to {high:g} | {value:g} | "
                  f"{'yes' if inside else 'NO'} |")
    for kind, (figures, varying, out) in tally.items():
        print(f"{kind} figures: {out} of {figures} outside the before build's spread of "
              f"{seeds} seeds ({varying} vary with the seed; one more seed would put about "
              f"{2 * varying / (seeds + 1):.1f} outside)")
    return 1 if tally["headline"][2] else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
