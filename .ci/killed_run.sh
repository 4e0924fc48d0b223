#!/usr/bin/env bash
# A run killed while it records: the earlier run's results in the same
# folder stay byte for byte, and the interrupted recording, recovered with
# `affcore recover`, opens in the official Python reader's default mode.
#
#   .ci/killed_run.sh PYTHON    (a Python with the `mcap` package)
set -euo pipefail
cd "$(dirname "$0")/.."
python="$1"
bin=target/debug/affcore
work="$(mktemp -d)"
out="$work/out"
"$bin" run tests/data/study-small.toml --out "$out" --record "$out/study.mcap" >/dev/null
before="$(cd "$out" && find . -type f | sort | xargs sha256sum)"
# The same study with 300 participants a condition (about 9 MB of
# recording), killed once 4 MB of it are written.
sed -e 's/^patient-high-arousal = 4$/patient-high-arousal = 300/' \
    -e 's/^impatient-low-arousal = 3$/impatient-low-arousal = 300/' \
    tests/data/study-small.toml >"$work/long.toml"
"$bin" run "$work/long.toml" --out "$out" --record "$out/study.mcap" >/dev/null 2>&1 &
pid=$!
partial=""
for _ in $(seq 1 3000); do
  for f in "$out"/.affcore-partial-*/study.mcap.partial; do
    if [ -f "$f" ] && [ "$(stat -c %s "$f")" -gt 4000000 ]; then partial="$f"; fi
  done
  [ -n "$partial" ] && break
  sleep 0.05
done
kill -9 "$pid"
wait "$pid" 2>/dev/null || true
if [ -z "$partial" ]; then
  echo "the long run wrote no 4 MB of recording to kill it in" >&2
  exit 1
fi
echo "killed pid $pid with $(stat -c %s "$partial") bytes of recording in $partial"
after="$(cd "$out" && find . -path './.affcore-partial-*' -prune -o -type f -print | sort | xargs sha256sum)"
if [ "$before" != "$after" ]; then
  echo "the killed run changed the earlier results:" >&2
  diff <(echo "$before") <(echo "$after") >&2 || true
  exit 1
fi
echo "the earlier results: $(echo "$before" | wc -l) files, byte for byte as they were"
"$python" - "$partial" <<'PY'
import sys
from mcap.reader import make_reader
n = 0
try:
    for _ in make_reader(open(sys.argv[1], "rb")).iter_messages():
        n += 1
    print(f"the official reader's default mode reads {n} messages from the cut recording")
except Exception as e:
    print(f"the official reader's default mode stops on the cut recording after {n} messages ({type(e).__name__})")
PY
"$bin" recover "$partial" --out "$work/recovered.mcap"
"$python" .ci/read_recording.py "$work/recovered.mcap" --cut
