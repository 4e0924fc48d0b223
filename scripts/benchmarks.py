#!/usr/bin/env python3
"""Runs the benchmarks and writes their figures into docs/benchmarks.md.

    scripts/benchmarks.py [SUITE...]        # run suites, rewrite their blocks
    scripts/benchmarks.py --list            # the suites and their commands
    scripts/benchmarks.py --dry-run SUITE   # print the block, write nothing
    scripts/benchmarks.py --check           # every block there and well formed
    scripts/benchmarks.py --self-test       # the parsers on recorded output

Without suites it runs the default ones (all but `crowd-100000`, which
takes several minutes and about 17 GiB; `crowd-census`, two crowds of
10,000 and a 1 GiB read; `faiss`, which installs faiss-cpu
from PyPI into target/faiss-venv; `numpy`, which needs NumPy:
`--python` names an interpreter that has it; and `python`, which installs
the Python package from this checkout into target/python-venv). Each suite is one command;
its figures go between the `<!-- benchmarks.py: NAME -->` and
`<!-- /benchmarks.py: NAME -->` lines of docs/benchmarks.md, headed by the
command, the machine (CPU model, cores, memory), the build and the commit,
so that every figure in that file says where it came from. The prose
around the blocks says what they measure and carries no figures of its
own.

Divan's table is read by the columns of its header line: the name column
(its tree drawn with box characters) holds each benchmark's path, the
others its fastest, slowest, median and mean times, samples and
iterations. What a benchmark prints to standard error itself (throughput,
GFLOP/s, heap per session) is kept as printed, repeated lines once.

Needs only Python 3's standard library (NumPy for the `numpy` suite).
"""
import argparse
import datetime
import json
import os
import pathlib
import re
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "benchmarks.md"


def bench(name, *args):
    return ["cargo", "bench", "--bench", name, *(["--", *args] if args else [])]


# name -> (command, whether it runs by default, what parses its output)
SUITES = {
    "gwr": (bench("gwr", "stream_weights", "bmu_search", "train_step", "crowd_tick",
                  "--min-time", "2"), True, "divan"),
    "gwr-perception-size": (bench("gwr", "train_perception_size"), True, "divan"),
    "affect": (bench("affect", "--min-time", "2"), True, "divan"),
    "negotiation": (bench("negotiation"), True, "divan"),
    "mccnn": (bench("mccnn"), True, "divan"),
    "csv": (bench("csv"), True, "divan"),
    "live": (bench("live"), True, "divan"),
    "bmu": (bench("bmu"), True, "divan"),
    "crowd": (bench("crowd", "crowd_1_thread", "crowd_2_threads"), True, "crowd"),
    "crowd-100000": (bench("crowd", "crowd_100000"), False, "crowd"),
    "crowd-census": (bench("crowd", "crowd_census"), False, "divan"),
    "bench-bmu": (["cargo", "run", "--release", "--quiet", "--", "gwr", "bench-bmu",
                   "--queries", "256", "--repeats", "1"], True, "text"),
    "faiss": (["benches/faiss-compare.sh", "target/faiss-venv"], False, "text"),
    "python": (["benches/python-compare.sh", "target/python-venv"], False, "markdown"),
    "numpy": (None, False, "numpy"),
}

BUILD_NOISE = re.compile(
    r"^\s*(Compiling|Finished|Running|Blocking|Downloaded|Downloading|Updating|Locking|"
    r"Adding|Fresh|Checking|warning|Timer precision)\b"
)


def machine():
    """The CPU model, its cores and the memory, from /proc."""
    model = "unknown CPU"
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                model = re.sub(r"\s+", " ", line.split(":", 1)[1].strip())
                break
    except OSError:
        pass
    mem = ""
    try:
        for line in open("/proc/meminfo"):
            if line.startswith("MemTotal:"):
                mem = f", {int(line.split()[1]) / 1024 / 1024:.0f} GiB"
                break
    except OSError:
        pass
    return f"{model} ({os.cpu_count()} cores{mem})"


def commit():
    def git(*args):
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout
    sha = git("rev-parse", "--short", "HEAD").strip() or "unknown"
    # Changes to the docs and CI scripts do not change what is measured.
    dirty = git("status", "--porcelain", "--untracked-files=no", "--", ".", ":!docs",
                ":!*.md", ":!.ci").strip()
    return sha + (" with uncommitted changes" if dirty else "")


def parse_divan(text):
    """Divan's table as rows of (path, fastest, slowest, median, mean,
    samples, iters); group lines (no figures) give their name to the path."""
    lines = text.splitlines()
    header = next((i for i, l in enumerate(lines) if "fastest" in l and "median" in l), None)
    if header is None:
        return []
    head = lines[header]
    cols = [head.index(c) for c in ("fastest", "slowest", "median", "mean", "samples", "iters")]
    rows, stack = [], []
    for line in lines[header + 1:]:
        branch = re.search(r"[├╰]─ ", line)
        if not branch or branch.start() >= cols[0]:
            continue
        depth = branch.start() // 3
        name = line[branch.end():cols[0]].strip()
        cells = [line[a:b] for a, b in zip(cols, cols[1:] + [len(line)])]
        cells = [c.replace("│", "").strip() for c in cells]
        del stack[depth:]
        stack.append(name)
        if not cells[0]:
            continue
        rows.append(("/".join(stack), *cells))
    return rows


CROWD = re.compile(
    r"crowd (\d+) sessions, (\d+) thread\(s\): (\d+) session-chunks in ([0-9.]+) s = "
    r"(\d+) session-chunks/s; heap per session ([0-9.]+) KiB built, ([0-9.]+) KiB at peak"
)


def crowd_table(printed):
    """Session-chunks per second by crowd size and threads, the speed-up and
    the heap per session, from the crowd benchmark's lines."""
    runs = {}
    for line in printed:
        m = CROWD.search(line)
        if m:
            sessions, threads = int(m.group(1)), int(m.group(2))
            runs[(sessions, threads)] = (int(m.group(5)), float(m.group(4)),
                                         float(m.group(6)), float(m.group(7)))
    if not runs:
        return []
    out = ["| sessions | 1 thread | 2 threads | speed-up | heap per session (built / peak) |",
           "|---|---|---|---|---|"]
    for sessions in sorted({s for s, _ in runs}):
        one, two = runs.get((sessions, 1)), runs.get((sessions, 2))
        cell = lambda r: f"{r[0]:,} session-chunks/s ({r[1]:.1f} s)" if r else ""
        speed = f"{two[0] / one[0]:.2f}x" if one and two else ""
        heap = (two or one)
        out.append(f"| {sessions:,} | {cell(one)} | {cell(two)} | {speed} | "
                   f"{heap[2]:.1f} / {heap[3]:.1f} KiB |")
    return out


def printed_lines(stderr):
    """What the benchmark printed itself: build noise dropped, repeats once."""
    seen, out = set(), []
    for line in stderr.splitlines():
        if not line.strip() or BUILD_NOISE.match(line) or line in seen:
            continue
        seen.add(line)
        out.append(line)
    return out


def divan_block(rows):
    out = ["| benchmark | median | fastest | slowest | samples x iterations |",
           "|---|---|---|---|---|"]
    for path, fastest, slowest, median, _mean, samples, iters in rows:
        out.append(f"| `{path}` | {median} | {fastest} | {slowest} | {samples} x {iters} |")
    return out


def run(cmd, env=None):
    print("$ " + " ".join(cmd), file=sys.stderr)
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True,
                       env={**os.environ, **(env or {})})
    if p.returncode != 0:
        sys.exit(f"{' '.join(cmd)}: exit status {p.returncode}\n{p.stderr[-3000:]}")
    return p.stdout, p.stderr


def numpy_suite(python):
    """`affcore gwr train` against the vectorised NumPy reference on the same
    20,000 x 200 blobs (the reference writes them)."""
    with tempfile.TemporaryDirectory() as tmp:
        data = pathlib.Path(tmp) / "blobs.csv"
        ref = [python, "benches/reference/gwr_numpy.py", "--perception-size"]
        out, _ = run(ref + ["--save-data", str(data)])
        numpy = json.loads(out.strip().splitlines()[-1])
        run(["cargo", "build", "--release", "--quiet"])
        rows = []
        for precision in ("f32", "f64"):
            cmd = ["target/release/affcore", "gwr", "train", "--data", str(data), "--preset",
                   "paper", "--epochs", "50", "--precision", precision, "--threads", "1",
                   "--json"]
            start = time.perf_counter()
            out, _ = run(cmd)
            seconds = time.perf_counter() - start
            r = json.loads(out.strip().splitlines()[-1])
            rows.append((f"`affcore gwr train --preset paper --epochs 50 --precision {precision} "
                         f"--threads 1` (CSV reading included)", seconds, r))
        rows.append(("`benches/reference/gwr_numpy.py --perception-size` (vectorised NumPy)",
                     numpy["seconds"], numpy))
    command = ("python benches/reference/gwr_numpy.py --perception-size --save-data blobs.csv; "
               "target/release/affcore gwr train --data blobs.csv --preset paper --epochs 50 "
               "--precision f32 (and f64) --threads 1 --json")
    table = ["| implementation | time | neurons | edges | qe |", "|---|---|---|---|---|"]
    for what, seconds, r in rows:
        table.append(f"| {what} | {seconds:.1f} s | {r['neurons']} | {r['edges']} | "
                     f"{r['qe']:.6f} |")
    return command, table


def measure(name, python):
    cmd, _default, kind = SUITES[name]
    # What is measured is the tree as it is when the suite starts.
    measured = f"commit {commit()}, {datetime.date.today().isoformat()}"
    if kind == "numpy":
        command, body = numpy_suite(python)
    else:
        command = " ".join(cmd)
        out, err = run(cmd)
        printed = printed_lines(err)
        if kind == "text":
            body = ["```text", *out.rstrip().splitlines(), "```"]
        elif kind == "markdown":
            body = out.rstrip().splitlines()
        else:
            rows = parse_divan(out)
            if not rows:
                sys.exit(f"{command}: no divan table in its output")
            body = divan_block(rows)
            if kind == "crowd":
                body += [""] + crowd_table(printed)
            elif printed:
                body += ["", "Printed by the benchmark:", "", "```text", *printed, "```"]
    build = "bench profile" if cmd and cmd[:2] == ["cargo", "bench"] else "release build"
    head = f"`{command}` on {machine()}; {build}, {measured}:"
    return [head, ""] + body


def marker(name, end=False):
    return f"<!-- {'/' if end else ''}benchmarks.py: {name} -->"


def replace_block(text, name, body):
    start, end = marker(name), marker(name, end=True)
    if start not in text or end not in text:
        sys.exit(f"{DOC}: no `{start}` ... `{end}` block for suite {name}")
    a = text.index(start) + len(start)
    b = text.index(end)
    return text[:a] + "\n" + "\n".join(body) + "\n" + text[b:]


def check(text):
    """Every suite has one block, each block its command line and figures."""
    problems = []
    for name in SUITES:
        start, end = marker(name), marker(name, end=True)
        if text.count(start) != 1 or text.count(end) != 1:
            problems.append(f"suite {name}: needs one `{start}` and one `{end}` line")
            continue
        block = text[text.index(start) + len(start):text.index(end)].strip()
        if not block.startswith("`") or " on " not in block.splitlines()[0] \
                or "commit " not in block.splitlines()[0]:
            problems.append(f"suite {name}: its block does not start with the command, "
                            "the machine and the commit")
        if "|" not in block and "```" not in block:
            problems.append(f"suite {name}: its block has no figures")
    return problems


SAMPLE = """\
gwr                fastest       │ slowest       │ median        │ mean          │ samples │ iters
├─ bmu_search                    │               │               │               │         │
│  ├─ 100x2_K5     289.5 ns      │ 62.72 µs      │ 369.5 ns      │ 376.9 ns      │ 577009  │ 577009
│  ╰─ 458x200_K0   11.02 µs      │ 59.08 µs      │ 13.26 µs      │ 13.67 µs      │ 21382   │ 21382
├─ crowd_1_thread                │               │               │               │         │
│  ╰─ 10000        47.7 s        │ 47.7 s        │ 47.7 s        │ 47.7 s        │ 1       │ 1
╰─ stream_weights  4.467 µs      │ 57.1 µs       │ 5.68 µs       │ 5.829 µs      │ 49119   │ 49119
"""


def self_test():
    rows = parse_divan(SAMPLE)
    assert [r[0] for r in rows] == ["bmu_search/100x2_K5", "bmu_search/458x200_K0",
                                     "crowd_1_thread/10000", "stream_weights"], rows
    assert rows[0][1:] == ("289.5 ns", "62.72 µs", "369.5 ns", "376.9 ns", "577009",
                           "577009"), rows[0]
    assert rows[2][1:4] == ("47.7 s", "47.7 s", "47.7 s"), rows[2]
    assert rows[3][3] == "5.68 µs", rows[3]
    printed = printed_lines(
        "   Compiling affcore v0.1.0\n"
        "crowd 1000 sessions, 1 thread(s): 58000 session-chunks in 4.10 s = 14146 "
        "session-chunks/s; heap per session 9.8 KiB built, 177.0 KiB at peak\n"
        "crowd 1000 sessions, 2 thread(s): 58000 session-chunks in 2.30 s = 25217 "
        "session-chunks/s; heap per session 9.8 KiB built, 178.0 KiB at peak\n"
        "crowd 1000 sessions, 2 thread(s): 58000 session-chunks in 2.30 s = 25217 "
        "session-chunks/s; heap per session 9.8 KiB built, 178.0 KiB at peak\n"
        "Timer precision: 20 ns\n")
    assert len(printed) == 2, printed
    table = crowd_table(printed)
    assert table[2] == ("| 1,000 | 14,146 session-chunks/s (4.1 s) | 25,217 session-chunks/s "
                        "(2.3 s) | 1.78x | 9.8 / 178.0 KiB |"), table
    text = "x\n" + "\n".join(f"{marker(n)}\nold\n{marker(n, True)}" for n in SUITES) + "\n"
    new = replace_block(text, "gwr", ["`cmd` on a CPU; bench profile, commit abc, 2026:", "",
                                      "| a | b |"])
    assert "old" in new and new.count("| a | b |") == 1
    assert any("gwr:" in p for p in check(text)) and not any("suite gwr:" in p
                                                            for p in check(new))
    print("benchmarks.py: self-test passed")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("suites", nargs="*")
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--dry-run", action="store_true")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--self-test", action="store_true")
    ap.add_argument("--python", default=sys.executable,
                    help="an interpreter with NumPy, for the numpy suite")
    a = ap.parse_args()
    if a.self_test:
        return self_test()
    text = DOC.read_text()
    if a.check:
        problems = check(text)
        for p in problems:
            print(f"{DOC}: {p}", file=sys.stderr)
        sys.exit(1 if problems else 0)
    if a.list:
        for name, (cmd, default, _) in SUITES.items():
            what = " ".join(cmd) if cmd else "affcore gwr train against benches/reference/gwr_numpy.py"
            print(f"{name:20} {'default ' if default else 'opt-in  '} {what}")
        return
    names = a.suites or [n for n, (_, default, _) in SUITES.items() if default]
    for name in names:
        if name not in SUITES:
            sys.exit(f"no suite {name!r}; --list shows them")
    for name in names:
        block = measure(name, a.python)
        if a.dry_run:
            print("\n".join(block))
            continue
        text = replace_block(DOC.read_text(), name, block)
        DOC.write_text(text)
        print(f"{DOC.relative_to(ROOT)}: wrote {name}", file=sys.stderr)


if __name__ == "__main__":
    main()
