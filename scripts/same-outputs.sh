#!/usr/bin/env bash
# Runs every scenario of scenarios/ and tests/data/ with two affcore binaries
# and compares their output folders file by file (byte for byte, and the
# list of files), apart from lines of wall-clock timings (seconds,
# throughput, GFLOP/s, the large-scale experiment's back-end rows, its
# training time and its sequential check's time). Both
# runs write to the same path, so the paths inside the outputs agree. A
# refactoring that changes no behaviour passes it.
#
#   scripts/same-outputs.sh BEFORE_BIN AFTER_BIN [SCENARIO.toml...]
#
# Without scenarios it runs all of them (about 10 minutes on 2 cores, release
# builds). Exit status 0 when every folder is the same, 1 otherwise.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -lt 2 ]; then
  echo "usage: $0 BEFORE_BIN AFTER_BIN [SCENARIO.toml...]" >&2
  exit 2
fi
before="$(realpath "$1")"
after="$(realpath "$2")"
shift 2
if [ $# -gt 0 ]; then
  scenarios=("$@")
else
  scenarios=(scenarios/*.toml tests/data/*.toml)
fi
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
status=0
for scenario in "${scenarios[@]}"; do
  name="$(basename "$scenario" .toml)"
  for side in before after; do
    bin="$before"
    [ "$side" = after ] && bin="$after"
    mkdir -p "$work/$side"
    if ! "$bin" run "$scenario" --out "$work/run/$name" >"$work/$side-$name.log" 2>&1; then
      echo "$scenario: the $side binary failed:" >&2
      tail -5 "$work/$side-$name.log" >&2
      status=1
      continue 2
    fi
    mv "$work/run/$name" "$work/$side/$name"
  done
  # A basic regular expression (GNU diff's -I): `\|` separates alternatives.
  timings='seconds"\|queries_per_second"\|"gflops"\|trained in this run in\|^| \(cpu\|wgpu\) |\|features in [0-9.]* s on the [a-z]* back-end\|of each other (relative); [0-9.]* s\.$'
  if diff -r -I "$timings" "$work/before/$name" "$work/after/$name" >"$work/$name.diff"; then
    echo "same  $scenario ($(find "$work/after/$name" -type f | wc -l) files)"
  else
    echo "DIFF  $scenario"
    head -20 "$work/$name.diff"
    status=1
  fi
done
exit "$status"
