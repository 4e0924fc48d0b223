#!/usr/bin/env python3
"""A corpus of hostile and careless invocations of the affcore binary,
each run in a fresh folder under a time limit, and what each must not do:
abort (a signal, exit 134 or 101), panic, hang past its limit, exit 0 when
it must be refused, or be refused without a message that names what is
wrong. Cases where a refusal must say something in particular say it.

    scripts/hostile.py [--affcore target/debug/affcore] [--only SUBSTRING]

Prints one line a case and a tally; exits 1 if any case fails. Every case
takes at most a few seconds on the debug build.
"""

import argparse
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"
CROWD = str(DATA / "crowd-small.toml")
STUDY = str(DATA / "study-small.toml")

ROWS = "a,b\n1,2\n3,4\n5,6\n"


def scenario_with(old, new, source=CROWD):
    text = Path(source).read_text()
    assert old in text, old
    return text.replace(old, new, 1)


# Each case: (name, arguments, expectation, files to make first, env).
# Expectation: "refused" (nonzero exit, an `error:` line, every given text
# in it), "ok" (exit 0), or "warns" (exit 0 and every text in stderr).
CASES = [
    # Files that are not what they claim, or never end.
    ("a device as a scenario", ["check", "/dev/zero"], ("refused", "at most 1048576 bytes"), {}, {}),
    ("a folder as a scenario", ["check", "/tmp"], ("refused", "Is a directory"), {}, {}),
    ("an empty scenario", ["check", "empty.toml"], ("refused",), {"empty.toml": ""}, {}),
    ("a scenario of binary bytes", ["check", "bin.toml"], ("refused", "bin.toml"), {"bin.toml": b"\xff\xfe\x00\x01"}, {}),
    ("a device as data", ["gwr", "train", "--data", "/dev/zero"], ("refused", "/dev/zero"), {}, {"AFFCORE_MEMORY_LIMIT": "64M"}),
    ("a CSV of one row", ["gwr", "train", "--data", "one.csv"], ("refused", "at least 2"), {"one.csv": "a,b\n1,2\n"}, {}),
    ("a CSV with a NaN", ["gwr", "train", "--data", "nan.csv"], ("refused", "nan.csv"), {"nan.csv": "1,2\n3,NaN\n5,6\n"}, {}),
    ("a CSV with ragged rows", ["gwr", "train", "--data", "ragged.csv"], ("refused", "ragged.csv"), {"ragged.csv": "1,2\n3\n5,6\n"}, {}),
    ("a network file that is JSON of nothing", ["gwr", "nearest", "--model", "n.json", "--data", "rows.csv"], ("refused", "n.json"), {"n.json": "{}", "rows.csv": ROWS}, {}),
    ("a recording that is empty", ["recover", "empty.mcap", "--out", "r.mcap"], ("refused", "not an MCAP recording"), {"empty.mcap": ""}, {}),
    ("a recording recovered onto itself", ["recover", "self.mcap", "--out", "self.mcap"], ("refused", "another file"), {"self.mcap": b"\x89MCAP0\r\n"}, {}),
    # Sizes and counts.
    ("epochs past memory (gwr train)", ["gwr", "train", "--data", "rows.csv", "--epochs", "1000000000000"], ("refused", "`--epochs`", "memory"), {"rows.csv": ROWS}, {}),
    ("the largest epochs (gwr train)", ["gwr", "train", "--data", "rows.csv", "--epochs", "18446744073709551615"], ("refused", "memory"), {"rows.csv": ROWS}, {}),
    ("epochs that would run for days", ["check", "e.toml"], ("refused", "multiply-adds"), {"e.toml": lambda: scenario_with("epochs = 3\n", "epochs = 10000000\n")}, {}),
    ("the largest epochs (run)", ["run", "e.toml", "--out", "o"], ("refused", "field `epochs`"), {"e.toml": lambda: scenario_with("epochs = 3\n", "epochs = 18446744073709551615\n")}, {}),
    ("epochs past a u64", ["check", "e.toml"], ("refused", "e.toml"), {"e.toml": lambda: scenario_with("epochs = 3\n", "epochs = 99999999999999999999\n")}, {}),
    ("negative epochs", ["check", "e.toml"], ("refused", "e.toml"), {"e.toml": lambda: scenario_with("epochs = 3\n", "epochs = -3\n")}, {}),
    ("float epochs", ["check", "e.toml"], ("refused", "e.toml"), {"e.toml": lambda: scenario_with("epochs = 3\n", "epochs = 3.5\n")}, {}),
    ("samples past memory", ["check", "s.toml"], ("refused", "samples", "memory"), {"s.toml": lambda: scenario_with("samples = 3000", "samples = 100000000000")}, {}),
    ("zero samples", ["check", "s.toml"], ("refused", "s.toml"), {"s.toml": lambda: scenario_with("samples = 3000", "samples = 0")}, {}),
    ("a memory limit of nothing", ["check", CROWD], ("refused", "AFFCORE_MEMORY_LIMIT allows 0 B"), {}, {"AFFCORE_MEMORY_LIMIT": "0"}),
    ("a memory limit that is not a size", ["check", CROWD], ("refused", "not a size"), {}, {"AFFCORE_MEMORY_LIMIT": "lots"}),
    ("a memory limit past a u64", ["check", CROWD], ("refused", "AFFCORE_MEMORY_LIMIT"), {}, {"AFFCORE_MEMORY_LIMIT": "99999999999T"}),
    # Options.
    ("no threads", ["run", CROWD, "--threads", "0", "--out", "o"], ("refused", "must be"), {}, {}),
    ("100,000 threads", ["run", CROWD, "--threads", "100000", "--out", "o"], ("refused", "must be 1 to 1024"), {}, {}),
    ("a seed past a u64", ["run", CROWD, "--seed", "18446744073709551616", "--out", "o"], ("refused", "--seed"), {}, {}),
    ("a negative seed", ["run", CROWD, "--seed", "-5", "--out", "o"], ("refused", "--seed"), {}, {}),
    ("shard 0 of 0", ["run", CROWD, "--shard", "0/0", "--out", "o"], ("refused", "0 <= I < N"), {}, {}),
    ("shard 5 of 4", ["run", CROWD, "--shard", "5/4", "--out", "o"], ("refused", "0 <= I < N"), {}, {}),
    ("a shard of a study", ["run", STUDY, "--shard", "0/2", "--out", "o"], ("refused",), {}, {}),
    ("an empty live token", ["run", CROWD, "--live", "127.0.0.1:0", "--live-token", "", "--out", "o"], ("refused", "at least 16 characters"), {}, {}),
    ("a live token with a space", ["run", CROWD, "--live", "127.0.0.1:0", "--live-token", "sixteen chars ok", "--out", "o"], ("refused", "at least 16 characters"), {}, {}),
    ("a short study token", ["study", "serve", STUDY, "--token", "abc"], ("refused", "at least 16 characters"), {}, {}),
    ("a port past 65535", ["study", "serve", STUDY, "--addr", "127.0.0.1:99999"], ("refused", "0..=65535"), {}, {}),
    ("an address that is not one", ["study", "serve", STUDY, "--addr", "bogus"], ("refused", "--addr"), {}, {}),
    ("progress seconds that are not", ["run", CROWD, "--out", "o"], ("warns", "AFFCORE_PROGRESS_SECONDS"), {}, {"AFFCORE_PROGRESS_SECONDS": "abc"}),
    ("progress seconds past a Duration", ["run", CROWD, "--out", "o"], ("warns", "AFFCORE_PROGRESS_SECONDS"), {}, {"AFFCORE_PROGRESS_SECONDS": "1e30"}),
    # Outputs.
    ("an output folder that is a device", ["run", CROWD, "--out", "/dev/null"], ("refused", "not a folder"), {}, {}),
    ("an output name too long", ["run", CROWD, "--out", "x" * 300], ("refused", "File name too long"), {}, {}),
    ("an output folder through a link loop", ["run", CROWD, "--out", "loop1"], ("refused", "loop1"), {"@loop1": "loop2", "@loop2": "loop1"}, {}),
    ("a network saved onto a folder", ["gwr", "train", "--data", "rows.csv", "--save", "folder"], ("refused", "not a regular file"), {"rows.csv": ROWS, "folder/": None}, {}),
    ("a network saved onto a full device", ["gwr", "train", "--data", "rows.csv", "--save", "/dev/full"], ("refused", "/dev/full"), {"rows.csv": ROWS}, {}),
    ("a recording onto a folder", ["run", STUDY, "--out", "o", "--record", "folder"], ("refused", "folder"), {"folder/": None}, {}),
    ("a recording of a crowd", ["run", CROWD, "--out", "o", "--record", "c.mcap"], ("refused", "no `[study]`"), {}, {}),
    ("a merge of nothing", ["merge", "--out", "m"], ("refused",), {}, {}),
    ("a merge of a folder without a shard", ["merge", "--out", "m", "folder"], ("refused", "folder"), {"folder/": None}, {}),
    ("a merge into its input", ["merge", "--out", "folder", "folder"], ("refused", "folder"), {"folder/": None}, {}),
]


def make(folder, files):
    for name, content in files.items():
        if name.startswith("@"):
            os.symlink(content, folder / name[1:])
            continue
        path = folder / name
        if name.endswith("/"):
            path.mkdir(parents=True, exist_ok=True)
            continue
        if callable(content):
            content = content()
        if isinstance(content, str):
            content = content.encode()
        path.write_bytes(content)


def run_case(affcore, case, limit):
    name, args, expect, files, env = case
    with tempfile.TemporaryDirectory(prefix="affcore-hostile-") as folder:
        folder = Path(folder)
        make(folder, files)
        started = time.monotonic()
        try:
            r = subprocess.run(
                [affcore, *args],
                cwd=folder,
                env={**os.environ, **env},
                stdin=subprocess.DEVNULL,
                capture_output=True,
                timeout=limit,
            )
        except subprocess.TimeoutExpired:
            return f"hung past {limit} s"
        seconds = time.monotonic() - started
        stderr = r.stderr.decode(errors="replace")
        if r.returncode < 0:
            return f"killed by signal {-r.returncode}"
        if r.returncode in (101, 134) or "panicked" in stderr:
            return f"aborted or panicked (exit {r.returncode}): {stderr.strip()[-300:]}"
        kind, *texts = expect
        if kind == "refused":
            if r.returncode == 0:
                return "exited 0: accepted what it must refuse"
            if "error:" not in stderr:
                return f"refused without an `error:` line: {stderr.strip()[-300:]}"
        elif r.returncode != 0:
            return f"exit {r.returncode}: {stderr.strip()[-300:]}"
        missing = [t for t in texts if t not in stderr]
        if missing:
            return f"does not say {missing}: {stderr.strip()[-300:]}"
        return None, seconds, stderr


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--affcore", default=str(ROOT / "target" / "debug" / "affcore"))
    parser.add_argument("--only", default="")
    parser.add_argument("--limit", type=float, default=60.0, help="seconds a case may take")
    args = parser.parse_args()
    affcore = str(Path(args.affcore).resolve())
    failed = 0
    cases = [c for c in CASES if args.only in c[0]]
    for case in cases:
        result = run_case(affcore, case, args.limit)
        if isinstance(result, str):
            failed += 1
            print(f"FAIL {case[0]}: affcore {shlex.join(case[1])}: {result}")
        else:
            _, seconds, stderr = result
            said = next((l for l in stderr.splitlines() if l.startswith(("error:", "warning:"))), "")
            print(f"ok   {case[0]} ({seconds:.1f} s): {said[:140]}")
    print(f"hostile: {len(cases) - failed} of {len(cases)} cases as they must be")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
