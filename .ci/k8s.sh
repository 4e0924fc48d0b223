#!/usr/bin/env bash
# The Kubernetes side of sharded crowds, checked without a cluster:
# - the Jobs in deploy/ validated against the Kubernetes API's schemas
#   (PyPI's kubernetes-validate, strict: unknown fields refused), and broken
#   copies shown to fail that validation;
# - the image's run-time layer: the binary the Containerfile copies, with
#   the scenarios, in a root file system that holds nothing but the
#   libraries it links (read from ldd), runs a shard of the small crowd and
#   checks the crowd scenario under chroot.
#
#   .ci/k8s.sh VENV [AFFCORE-BINARY]
set -euo pipefail
cd "$(dirname "$0")/.."
venv=$1
affcore=$(realpath "${2:-target/debug/affcore}")
"$venv/bin/pip" install --quiet -c .ci/constraints.txt kubernetes-validate
validate() { "$venv/bin/kubernetes-validate" --strict --quiet "$@"; }

validate deploy/crowd-indexed-job.yaml deploy/crowd-merge-job.yaml
echo "k8s: deploy/crowd-indexed-job.yaml and deploy/crowd-merge-job.yaml pass the API schemas"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
breaks=(
  's/parallelism: 8/parallelizm: 8/'             # an unknown field
  's/completions: 8/completions: "eight"/'        # a string for an integer
  's/restartPolicy: Never/restartPolicy: [Never]/' # a list for a string
  's/- name: shard/- nam: shard/'                 # a container without its (required) name
)
for edit in "${breaks[@]}"; do
  sed "$edit" deploy/crowd-indexed-job.yaml >"$work/broken.yaml"
  if cmp -s "$work/broken.yaml" deploy/crowd-indexed-job.yaml; then
    echo "k8s: the edit '$edit' changed nothing" >&2
    exit 1
  fi
  if validate "$work/broken.yaml" >"$work/out.txt" 2>&1; then
    echo "k8s: a broken manifest ($edit) passed validation" >&2
    exit 1
  fi
  echo "k8s: broken ($edit) is refused: $(grep -m1 -i 'fail\|error' "$work/out.txt")"
done

root=$work/root
mkdir -p "$root/usr/local/bin" "$root/opt/affcore" "$root/tmp" "$root/runs"
cp "$affcore" "$root/usr/local/bin/affcore"
cp -r scenarios config "$root/opt/affcore/"
cp tests/data/crowd-small.toml "$root/opt/affcore/scenarios/"
for lib in $(ldd "$affcore" | grep -o '/[^ ]*'); do
  mkdir -p "$root$(dirname "$lib")"
  cp -L "$lib" "$root$lib"
done
echo "k8s: a root file system of $(find "$root" -type f | wc -l) files: the binary, the scenarios, and"
ldd "$affcore" | grep -o '/[^ ]*' | sed 's/^/k8s:   /'
chroot "$root" /usr/local/bin/affcore check /opt/affcore/scenarios/crowd.toml
chroot "$root" /usr/local/bin/affcore run /opt/affcore/scenarios/crowd-small.toml --threads 1 \
  --shard 0/8 --out /runs/shard-0 >/dev/null
test -s "$root/runs/shard-0/crowd-shard.json"
echo "k8s: shard 0 of the small crowd ran in it"
