#!/usr/bin/env bash
# The batched BMU search beside FAISS, in one run: FAISS's IndexFlatL2
# (faiss-cpu from PyPI, installed into a virtual environment) and
# `affcore gwr bench-bmu` on the same shapes, one and two threads, with
# bench-bmu's ratio column (affcore's GFLOP/s over FAISS's).
#
#   benches/faiss-compare.sh [VENV] [-- BENCH-BMU SIZES...]
#
# VENV (default target/faiss-venv) is created if it does not exist.
# Sizes default to 458 4000 16000 100000 1000000; 4,096 queries of 200 values,
# best of 3. scripts/benchmarks.py's `faiss` suite runs this and writes the
# tables into docs/benchmarks.md.
#
# FAISS's distances are a matrix product by the OpenBLAS its wheel ships,
# which picks its kernels for the CPU it finds (the peer line names them);
# on a CPU with AVX-512 that it does not know it falls back to AVX2 ones.
# There FAISS also runs with OPENBLAS_CORETYPE=SkylakeX, its AVX-512
# kernels, as a second peer.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${1:-target/faiss-venv}"
shift || true
[ "${1:-}" = "--" ] && shift
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(458 4000 16000 100000 1000000)
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/python" -c "import faiss, numpy" 2>/dev/null ||
  "$venv/bin/pip" install --quiet faiss-cpu numpy
cargo build --release --quiet
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT
list="$(IFS=,; echo "${sizes[*]}")"
cores=("")
grep -qw avx512f /proc/cpuinfo 2>/dev/null && cores+=(SkylakeX)
for threads in 1 2; do
  for core in "${cores[@]}"; do
    # Unset, not empty: OpenBLAS takes an empty OPENBLAS_CORETYPE for SSE3.
    env -u OPENBLAS_CORETYPE ${core:+OPENBLAS_CORETYPE=$core} \
      "$venv/bin/python" benches/reference/faiss_bmu.py \
      --sizes "${sizes[@]}" --dim 200 --queries 4096 --repeats 3 --threads "$threads" \
      >"$work/faiss-$threads.json"
    echo "$threads thread(s)${core:+, FAISS with OPENBLAS_CORETYPE=$core}:"
    target/release/affcore gwr bench-bmu --backend cpu --threads "$threads" \
      --sizes "$list" --dim 200 --queries 4096 --repeats 3 --peer "$work/faiss-$threads.json"
  done
done
