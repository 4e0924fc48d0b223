#!/usr/bin/env bash
# affcore.GWR.fit from Python beside `affcore gwr train` and the vectorised
# NumPy reference, on the same data and settings, in one run.
#
#   benches/python-compare.sh [VENV] [-- gwr_python.py ARGS...]
#
# VENV (default target/python-venv) is created if it does not exist; the
# package is installed into it from this checkout (`pip install ./python`,
# a release build) with NumPy. scripts/benchmarks.py's `python` suite runs
# this and writes the table into docs/benchmarks.md.
set -euo pipefail
cd "$(dirname "$0")/.."
venv="${1:-target/python-venv}"
shift || true
[ "${1:-}" = "--" ] && shift
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv"
fi
"$venv/bin/pip" install --quiet ./python numpy
cargo build --release --quiet
"$venv/bin/python" benches/reference/gwr_python.py --affcore target/release/affcore "$@"
