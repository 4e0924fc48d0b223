#!/usr/bin/env bash
# Fuzzing: every target of fuzz/ (cargo-fuzz, libFuzzer, under
# AddressSanitizer) for SECONDS (default 60) on its corpus in
# fuzz/corpus/, new inputs kept in a
# temporary folder. A crash, a hang (10 s on one input) or more than
# 2 GiB of memory, or a memory error the sanitizer finds, fails the run,
# and libFuzzer leaves the input in
# fuzz/artifacts/TARGET/ (make it a test, then add it to the corpus).
#
#   .ci/fuzz.sh [SECONDS]
#   .ci/fuzz.sh build       # only build the targets (CI does it ahead)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
if ! command -v cargo-fuzz >/dev/null; then
  cargo install cargo-fuzz --locked --version 0.13.2
fi
# cargo-fuzz passes -Z flags to rustc; the machine's stable toolchain takes
# them with RUSTC_BOOTSTRAP (and ships AddressSanitizer's runtime). Under
# AddressSanitizer: the engine's GWR kernels have `unsafe` SIMD blocks
# (components/src/gwr/), and an out-of-bounds read or write there would
# not panic. libFuzzer itself catches panics, aborts, hangs and runaway
# memory.
export RUSTC_BOOTSTRAP=1
# The targets are built in fuzz/'s dev profile (opt-level 1, line tables,
# debug assertions), not cargo-fuzz's default release build (opt-level 3,
# one codegen unit, full debug information): on two cores the release
# build was most of this step, and the targets' slower pace is absorbed
# by the time each gets (docs/robustness.md has both builds' figures).
cd fuzz
cargo fuzz build -s address --dev
if [ "$seconds" = build ]; then
  exit 0
fi
triple="$(rustc -vV | sed -n 's/^host: //p')"
bin="target/$triple/debug"
work="$(mktemp -d)"
# Each target is one process on one core, so the targets run side by side,
# as many at a time as there are cores: every target still gets SECONDS.
# libFuzzer is run as `cargo fuzz run` runs it, with the artifact folder
# that cargo-fuzz names.
jobs="$(nproc)"
fuzz_one() {
  local target="$1"
  mkdir -p "$work/$target" "artifacts/$target"
  local status=0
  "$bin/$target" -artifact_prefix="artifacts/$target/" "$work/$target" "corpus/$target" \
    -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
    >"$work/$target.log" 2>&1 || status=$?
  echo "$status" >"$work/$target.status"
}
targets=$(cargo fuzz list)
running=0
for target in $targets; do
  fuzz_one "$target" &
  running=$((running + 1))
  if [ "$running" -ge "$jobs" ]; then
    wait -n || true
    running=$((running - 1))
  fi
done
wait
failed=0
for target in $targets; do
  echo "== $target: $(ls "corpus/$target" | wc -l) seeds, ${seconds} s"
  grep -E "^(stat::number_of_executed_units|stat::peak_rss_mb|#[0-9]+ +DONE)" "$work/$target.log" || true
  if [ "$(cat "$work/$target.status")" -ne 0 ]; then
    grep -v "^[[:space:]]*\[" "$work/$target.log" | grep -v "^[[:space:]]*[0-9]*: " | tail -n 25 >&2
    echo "fuzz target $target failed; the input is in fuzz/artifacts/$target/" >&2
    failed=1
  fi
done
exit "$failed"
