#!/usr/bin/env python3
"""Checks that the Python extension shares the test build's dependencies.

Cargo enables a dependency's features by what the packages of one build
need, so `maturin develop` (the extension alone) would build burn, bevy,
wgpu and the rest again with fewer features than `cargo test --workspace`
did, unless python/Cargo.toml names the features that the test build adds.
This script compares the two builds' unit graphs (`cargo --unit-graph`,
offline, nothing built) and lists every unit of the extension's build that
the test build does not have, with the features that differ.

    python3 scripts/shared-build.py      # exit 1 when python/Cargo.toml falls behind
"""

import hashlib
import json
import os
import subprocess
import sys

# Built twice on purpose: the engine without its live view for Python,
# with it for the tests and the binary; and the extension itself.
EXPECTED = {"affcore", "affcore-python"}


def units(*args):
    """A build's units by index, each with its key, features and identity
    (a hash that covers its dependencies' identities, as Cargo's does)."""
    # --unit-graph is unstable: the stable toolchain shows it with
    # RUSTC_BOOTSTRAP, as the fuzzing script does for cargo-fuzz.
    env = dict(os.environ, RUSTC_BOOTSTRAP="1")
    out = subprocess.run(
        ["cargo", *args, "--locked", "--offline", "--unit-graph", "-Z", "unstable-options"],
        check=True, capture_output=True, text=True, env=env,
    ).stdout
    graph = json.loads(out)["units"]
    ids = {}

    def identity(i):
        if i not in ids:
            unit = graph[i]
            deps = sorted(identity(d["index"]) for d in unit["dependencies"])
            text = json.dumps([key(unit), sorted(unit["features"]), deps])
            ids[i] = hashlib.sha256(text.encode()).hexdigest()
        return ids[i]

    for i in range(len(graph)):
        identity(i)
    return graph, ids


def key(unit):
    # The test build's profile is named `test`; it is `dev`'s settings.
    profile = {k: v for k, v in unit["profile"].items() if k != "name"}
    return json.dumps([unit["pkg_id"].rsplit("#", 1)[-1], unit["target"]["name"],
                       unit["target"]["kind"], unit["mode"], unit["platform"], profile])


def describe(unit):
    profile = unit["profile"]
    return (f"{unit['pkg_id'].rsplit('#', 1)[-1]} ({unit['target']['name']}, {unit['mode']}, "
            f"features {sorted(unit['features'])}, opt-level {profile['opt_level']}, "
            f"debuginfo {profile['debuginfo']})")


def main():
    graph, ids = units("build", "-p", "affcore-python", "--lib")
    test_graph, test_ids = units("test", "--workspace", "--no-run")
    shared_ids = set(test_ids.values())
    test_keys = {}
    for unit in test_graph:
        test_keys.setdefault(key(unit), []).append(unit)
    # A unit is shared when the test build has it, dependencies and all. A
    # unit of a package the test build has, but not shared, would be built
    # twice, and so would everything above it: name the first of these
    # (those whose own dependencies are shared, or the extension's own).
    test_packages = {unit["pkg_id"] for unit in test_graph}
    rebuilt = {i for i, unit in enumerate(graph)
               if ids[i] not in shared_ids
               and unit["pkg_id"].rsplit("#", 1)[-1].rsplit("@", 1)[0] not in EXPECTED
               and unit["pkg_id"] in test_packages}
    behind = []
    for i in sorted(rebuilt):
        unit = graph[i]
        if any(d["index"] in rebuilt for d in unit["dependencies"]):
            continue
        theirs = test_keys.get(key(unit), [])
        why = [f"    the test build's: {describe(t)}" for t in theirs]
        for d in unit["dependencies"]:
            dep = graph[d["index"]]
            if ids[d["index"]] not in shared_ids:
                why.append(f"    its dependency {describe(dep)} is not the test build's")
        behind.append(f"  {describe(unit)}\n" + "\n".join(why))
    if behind:
        print("the Python extension would build these again, and everything above them, "
              "instead of sharing the test build's (python/Cargo.toml names the features "
              "that the test build adds):", file=sys.stderr)
        print("\n".join(behind), file=sys.stderr)
        return 1
    own = sum(1 for i in ids if ids[i] not in shared_ids)
    print(f"the Python extension shares {len(graph) - own} of its build's {len(graph)} units "
          f"with the test build; the others are {' and '.join(sorted(EXPECTED))} and the "
          f"extension's own dependencies (PyO3, numpy)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
