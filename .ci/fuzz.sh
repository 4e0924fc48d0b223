#!/usr/bin/env bash
# Fuzzing: every target of fuzz/ (cargo-fuzz, libFuzzer) for SECONDS
# (default 60) on its corpus in fuzz/corpus/, new inputs kept in a
# temporary folder. A crash, a hang (10 s on one input) or more than
# 2 GiB of memory fails the run, and libFuzzer leaves the input in
# fuzz/artifacts/TARGET/ (make it a test, then add it to the corpus).
#
#   .ci/fuzz.sh [SECONDS]
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
if ! command -v cargo-fuzz >/dev/null; then
  cargo install cargo-fuzz --locked --version 0.13.2
fi
# cargo-fuzz passes -Z flags to rustc; the machine's stable toolchain takes
# them with RUSTC_BOOTSTRAP. No sanitizer: the targets are safe Rust, and
# what they look for is a panic, an abort, a hang or runaway memory, which
# libFuzzer catches itself.
export RUSTC_BOOTSTRAP=1
cd fuzz
cargo fuzz build -s none -a
work="$(mktemp -d)"
for target in $(cargo fuzz list); do
  mkdir -p "$work/$target"
  echo "== $target: $(ls "corpus/$target" | wc -l) seeds, ${seconds} s"
  status=0
  cargo fuzz run -s none -a "$target" "$work/$target" "corpus/$target" -- \
    -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    >"$work/$target.log" 2>&1 || status=$?
  grep -E "^(stat::number_of_executed_units|stat::peak_rss_mb|#[0-9]+ +DONE)" "$work/$target.log" || true
  if [ "$status" -ne 0 ]; then
    grep -v "^[[:space:]]*\[" "$work/$target.log" | grep -v "^[[:space:]]*[0-9]*: " | tail -n 25 >&2
    echo "fuzz target $target failed; the input is in fuzz/artifacts/$target/" >&2
    exit 1
  fi
done
