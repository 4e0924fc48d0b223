#!/usr/bin/env python3
"""Counts the Rust functions over a length and the files over a length.

    scripts/code-size.py [--fn-lines 100] [--file-lines 600] [DIR...]

Default folders: src components/src systems/src. A function's length runs
from its `fn` line to its closing brace (strings, characters and comments
skipped when matching braces). Prints every long function and file and the
counts; exit status 0.
"""
import argparse
import pathlib
import re

FN = re.compile(r"^\s*(pub(\([^)]*\))?\s+)?(const\s+)?(async\s+)?(unsafe\s+)?(extern\s+\"[^\"]*\"\s+)?fn\s+(\w+)")


def strip(line, state):
    """The line without string, char and comment contents; state carries a
    block comment or a string across lines."""
    out = []
    i = 0
    while i < len(line):
        c = line[i]
        if state == "block":
            if line.startswith("*/", i):
                state = None
                i += 2
                continue
            i += 1
            continue
        if state == "str":
            if c == "\\":
                i += 2
                continue
            if c == '"':
                state = None
            i += 1
            continue
        if line.startswith("//", i):
            break
        if line.startswith("/*", i):
            state = "block"
            i += 2
            continue
        if c == '"':
            state = "str"
            i += 1
            continue
        if c == "'":
            m = re.match(r"'(\\.|[^\\'])'", line[i:])
            if m:
                i += len(m.group(0))
                continue
        out.append(c)
        i += 1
    return "".join(out), state


def functions(path):
    lines = path.read_text().splitlines()
    found = []
    state = None
    stack = []  # (name, start line, depth at open) of open functions
    depth = 0
    pending = None
    for n, raw in enumerate(lines, 1):
        if state is None:
            m = FN.match(raw)
            if m:
                pending = (m.group(7), n)
        code, state = strip(raw, state)
        for c in code:
            if c == "{":
                if pending is not None:
                    stack.append((pending[0], pending[1], depth))
                    pending = None
                depth += 1
            elif c == "}":
                depth -= 1
                if stack and stack[-1][2] == depth:
                    name, start, _ = stack.pop()
                    found.append((name, start, n - start + 1))
            elif c == ";" and pending is not None:
                pending = None  # a declaration without a body
    return found, len(lines)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--fn-lines", type=int, default=100)
    p.add_argument("--file-lines", type=int, default=600)
    p.add_argument("dirs", nargs="*", default=["src", "components/src", "systems/src"])
    a = p.parse_args()
    long_fns, long_files, total = [], [], 0
    for d in a.dirs:
        for path in sorted(pathlib.Path(d).rglob("*.rs")):
            fns, n = functions(path)
            total += n
            if n > a.file_lines:
                long_files.append((n, str(path)))
            long_fns += [(length, f"{path}:{start} {name}") for name, start, length in fns if length > a.fn_lines]
    for length, where in sorted(long_fns, reverse=True):
        print(f"fn   {length:5} {where}")
    for n, where in sorted(long_files, reverse=True):
        print(f"file {n:5} {where}")
    print(f"{len(long_fns)} functions over {a.fn_lines} lines, "
          f"{len(long_files)} files over {a.file_lines} lines, {total} lines in all")


if __name__ == "__main__":
    main()
