#!/usr/bin/env bash
# The Kubernetes side of sharded crowds, checked without a cluster:
# - the Jobs in deploy/ validated against the Kubernetes API's schemas
#   (PyPI's kubernetes-validate, strict: unknown fields refused), and broken
#   copies shown to fail that validation;
# - the Jobs against the restricted Pod Security Standard and a batch
#   cluster's rules (limits, deadline, TTL, the image's fixed tag:
#   .ci/k8s_policy.py), and broken copies refused naming the control;
# - the image: deploy/image-root.sh's root file system built into
#   affcore:VERSION from deploy/Containerfile with Debian's buildah (no
#   registry: the image has no base), the builder's context shown to hold
#   that folder alone (.containerignore), and the image run as its own
#   user: `affcore check` of the crowd scenario and a shard of the small
#   crowd, which cannot write outside /tmp and /runs; then a pod's
#   preemption: the binary as PID 1 of a PID namespace, stopped with
#   SIGTERM, exits 143 and keeps its sessions, and the replacement resumes
#   to the shard an uninterrupted run writes;
# - deploy/k8s-wait.sh against Jobs that complete, fail, never finish or
#   are missing (kubectl's own JSONPath on Job objects in files, through a
#   stand-in for the cluster).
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
# broken EDIT: the Indexed Job with a sed edit applied, in $work/broken.yaml.
broken() {
  sed "$1" deploy/crowd-indexed-job.yaml >"$work/broken.yaml"
  if cmp -s "$work/broken.yaml" deploy/crowd-indexed-job.yaml; then
    echo "k8s: the edit '$1' changed nothing" >&2
    exit 1
  fi
}
for edit in "${breaks[@]}"; do
  broken "$edit"
  if validate "$work/broken.yaml" >"$work/out.txt" 2>&1; then
    echo "k8s: a broken manifest ($edit) passed validation" >&2
    exit 1
  fi
  echo "k8s: broken ($edit) is refused: $(grep -m1 -i 'fail\|error' "$work/out.txt")"
done

version=$(sed -n 's/^version = "\(.*\)"$/\1/p' Cargo.toml | head -1)
image=affcore:$version

# The restricted Pod Security Standard and the batch rules.
policy() { "$venv/bin/python" .ci/k8s_policy.py --image "$image" "$@"; }
policy deploy/crowd-indexed-job.yaml deploy/crowd-merge-job.yaml | sed 's/^/k8s: /'
policy_breaks=(
  's/runAsNonRoot: true/runAsNonRoot: false/|runAsNonRoot'
  's/allowPrivilegeEscalation: false/allowPrivilegeEscalation: true/|allowPrivilegeEscalation'
  's/drop: \[ALL\]/drop: [NET_RAW]/|capabilities_restricted'
  's/type: RuntimeDefault/type: Unconfined/|seccompProfile'
  's/runAsUser: 65532/runAsUser: 0/|runAsUser'
  's/restartPolicy: Never/restartPolicy: Never\n      hostNetwork: true/|hostNamespaces'
  's/emptyDir: { sizeLimit: 1Gi }/hostPath: { path: \/tmp }/|restrictedVolumes'
  's/limits: { cpu: "4", memory: 8Gi }/limits: { cpu: "4" }/|limits'
  '/activeDeadlineSeconds/d|deadline'
  '/ttlSecondsAfterFinished/d|ttl'
  "s/image: $image/image: affcore:latest/|image"
)
for entry in "${policy_breaks[@]}"; do
  edit=${entry%|*}
  control=${entry##*|}
  broken "$edit"
  if policy "$work/broken.yaml" >"$work/out.txt" 2>&1; then
    echo "k8s: a manifest broken for $control ($edit) passed the policy" >&2
    exit 1
  fi
  if ! grep -q ": $control: " "$work/out.txt"; then
    echo "k8s: a manifest broken for $control ($edit) was refused for something else:" >&2
    cat "$work/out.txt" >&2
    exit 1
  fi
  echo "k8s: broken for $control is refused: $(grep -m1 ": $control: " "$work/out.txt" | sed 's/^[^:]*: //')"
done

# The image, built with buildah into storage of its own (vfs: no overlay
# mounts needed inside a container).
command -v buildah >/dev/null || {
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends buildah
}
buildah=(buildah --root "$work/storage" --runroot "$work/run" --storage-driver vfs)
cleanup() {
  "${buildah[@]}" rm --all >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT
deploy/image-root.sh "$affcore" target/image-root | sed 's/^/k8s: /'
"${buildah[@]}" build --quiet --timestamp 0 --build-arg "VERSION=$version" \
  -f deploy/Containerfile -t "$image" . >/dev/null
config() { "${buildah[@]}" inspect --type image --format "{{.OCIv1.Config.$1}}" "$image"; }
user=$(config User)
echo "k8s: $image built: $("${buildah[@]}" images --format '{{.Size}}' "$image"), user $user," \
  "entrypoint $(config Entrypoint), workdir $(config WorkingDir)"
case $user in
  "" | 0 | 0:* | root | root:*)
    echo "k8s: the image runs as root ($user)" >&2
    exit 1
    ;;
esac
grep -q "^image: $image$" <(grep -ho 'image: [^ ]*' deploy/crowd-*-job.yaml | sort -u) || {
  echo "k8s: the Jobs do not name $image" >&2
  exit 1
}

# What the builder was sent: target/image-root and nothing else.
printf 'FROM scratch\nCOPY . /context/\n' >"$work/Probe.Containerfile"
"${buildah[@]}" build --quiet -f "$work/Probe.Containerfile" -t context-probe . >/dev/null
probe=$("${buildah[@]}" from --quiet context-probe)
sent=$(cd "$("${buildah[@]}" mount "$probe")/context" && find . -mindepth 1 -maxdepth 2 | sort | tr '\n' ' ')
if [ "$sent" != "./target ./target/image-root " ]; then
  echo "k8s: the builder's context holds more than target/image-root: $sent" >&2
  exit 1
fi
echo "k8s: the builder's context is target/image-root alone (.containerignore)"

# The image run as its user (its configured User, WorkingDir, Entrypoint).
container=$("${buildah[@]}" from --quiet "$image")
mount=$("${buildah[@]}" mount "$container")
if [ -e "$mount/bin/sh" ] || [ -e "$mount/usr/bin/sh" ]; then
  echo "k8s: the image holds a shell" >&2
  exit 1
fi
cp tests/data/crowd-small.toml "$mount/tmp/"
in_image() { "${buildah[@]}" run --isolation chroot "$container" -- /usr/local/bin/affcore "$@"; }
in_image check scenarios/crowd.toml | sed 's/^/k8s: /'
in_image run /tmp/crowd-small.toml --threads 1 --shard 0/8 --out /runs/shard-0 >/dev/null 2>"$work/run.txt" || {
  cat "$work/run.txt" >&2
  exit 1
}
test -s "$mount/runs/shard-0/crowd-shard.json"
owner=$(stat -c %u:%g "$mount/runs/shard-0/crowd-shard.json")
if [ "$owner:" != "${user%%:*}:${user##*:}:" ] && [ "$owner" != "$user" ]; then
  echo "k8s: the shard's files belong to $owner, not the image's user $user" >&2
  exit 1
fi
if in_image run /tmp/crowd-small.toml --threads 1 --shard 1/8 --out /opt/affcore/out \
  >/dev/null 2>"$work/denied.txt"; then
  echo "k8s: the image's user could write into /opt/affcore" >&2
  exit 1
fi
if ! grep -q 'Permission denied' "$work/denied.txt"; then
  echo "k8s: writing into /opt/affcore failed for another reason:" >&2
  cat "$work/denied.txt" >&2
  exit 1
fi
echo "k8s: shard 0 of the small crowd ran in the image as $owner; writing into /opt/affcore is refused:"
grep -m1 'Permission denied' "$work/denied.txt" | sed 's/^/k8s:   /'

# A pod preempted, as far as it can be shown without a cluster: the
# image's binary as the container's process (PID 1 of its own PID
# namespace, where a signal without a handler would be ignored), as the
# image's user, given the Job's arguments for shard 1 of 2 of a longer
# crowd; SIGTERM once it has finished sessions (what the kubelet sends),
# then the replacement pod with the same arguments. The stopped one must
# exit 143 and keep its sessions, the replacement resume from them, and
# the shard must be the one an uninterrupted run writes.
sed 's/^sessions = 60$/sessions = 3000/' tests/data/crowd-small.toml >"$mount/tmp/crowd-long.toml"
grep -q '^sessions = 3000$' "$mount/tmp/crowd-long.toml"
pod() {
  AFFCORE_PROGRESS_SECONDS=0 unshare --pid --fork --kill-child \
    chroot --userspec="$user" "$mount" /usr/local/bin/affcore run /tmp/crowd-long.toml \
    --threads=1 --shard=1/2 --out=/runs/long-1 --resume
}
pod >/dev/null 2>"$work/pod.txt" &
unshared=$!
for _ in $(seq 1 600); do
  grep -qE '^progress: [1-9][0-9]*/[0-9]+ sessions' "$work/pod.txt" && break
  sleep 0.5
done
# The pod's process: affcore, the child of unshare (run by the subshell).
pid1=$(pgrep -P "$(pgrep -P "$unshared" -x unshare || echo 0)" -x affcore || true)
if [ -z "$pid1" ] || ! grep -qE '^progress: [1-9][0-9]*/[0-9]+ sessions' "$work/pod.txt"; then
  echo "k8s: the pod never finished sessions:" >&2
  cat "$work/pod.txt" >&2
  exit 1
fi
kill -TERM "$pid1"
rc=0
wait "$unshared" || rc=$?
if [ "$rc" != 143 ] || ! grep -q "stopped by SIGTERM at a chunk boundary" "$work/pod.txt" ||
  [ ! -s "$mount/runs/long-1/crowd-progress.json" ]; then
  echo "k8s: the pod stopped by SIGTERM exited $rc (not 143), or kept no progress:" >&2
  cat "$work/pod.txt" >&2
  exit 1
fi
pod >/dev/null 2>"$work/pod-resumed.txt" || {
  cat "$work/pod-resumed.txt" >&2
  exit 1
}
grep -h "sessions finished before the run was stopped" "$work/pod-resumed.txt" | sed 's/^/k8s:   /'
test ! -e "$mount/runs/long-1/crowd-progress.json"
"$affcore" run "$mount/tmp/crowd-long.toml" --threads 1 --shard 1/2 --out "$work/long-1" \
  >/dev/null 2>&1
cmp "$work/long-1/crowd-shard.json" "$mount/runs/long-1/crowd-shard.json"
echo "k8s: the pod as PID 1 stopped by SIGTERM exited 143 and kept its sessions; its replacement resumed to the shard an uninterrupted run writes, byte for byte"

# deploy/k8s-wait.sh: a stand-in for the cluster answers `kubectl get` from
# files with kubectl's own output (kubectl annotate --local evaluates the
# same JSONPath on objects it reads from a file).
cat >"$work/kubectl" <<'STUB'
#!/bin/sh
case "$2" in
  job/*) [ -f "$JOB_STATE" ] || { echo "Error from server (NotFound): jobs \"${2#job/}\" not found" >&2; exit 1; }
         exec kubectl annotate --local -f "$JOB_STATE" stand-in=1 "$3" "$4" ;;
  # A List is printed item by item: the range over .items becomes the
  # template each item is printed with.
  pods) template=${6#'jsonpath={range .items[*]}'}
        exec kubectl annotate --local -f "$PODS_STATE" stand-in=1 -o "jsonpath=${template%'{end}'}" ;;
esac
exit 2
STUB
chmod +x "$work/kubectl"
job_state() { # CONDITION...: a Job whose conditions of these types hold
  printf 'apiVersion: batch/v1\nkind: Job\nmetadata: {name: affcore-crowd}\n'
  printf 'spec: {template: {spec: {restartPolicy: Never, containers: [{name: shard, image: %s}]}}}\n' "$image"
  printf 'status:\n  conditions:\n'
  printf '    - {type: Suspended, status: "False"}\n'
  for type in "$@"; do
    printf '    - {type: %s, status: "True", reason: BackoffLimitExceeded, message: "Job has reached the specified backoff limit"}\n' "$type"
  done
}
cat >"$work/pods.yaml" <<PODS
apiVersion: v1
kind: List
items:
  - apiVersion: v1
    kind: Pod
    metadata: {name: affcore-crowd-3-x7k2p, annotations: {batch.kubernetes.io/job-completion-index: "3"}}
    spec: {containers: [{name: shard, image: $image}]}
    status: {phase: Failed, containerStatuses: [{name: shard, image: $image, imageID: "", ready: false, restartCount: 0, state: {terminated: {exitCode: 70}}}]}
PODS
wait_for() { # EXPECTED-STATUS TIMEOUT
  local rc=0
  KUBECTL=$work/kubectl PODS_STATE=$work/pods.yaml AFFCORE_WAIT_POLL=1 \
    deploy/k8s-wait.sh affcore-crowd "$2" >"$work/wait.txt" 2>&1 || rc=$?
  if [ "$rc" != "$1" ]; then
    echo "k8s: deploy/k8s-wait.sh exited $rc, not $1:" >&2
    cat "$work/wait.txt" >&2
    exit 1
  fi
}
export JOB_STATE=$work/job.yaml
job_state SuccessCriteriaMet Complete >"$JOB_STATE"
wait_for 0 2h
job_state FailureTarget Failed >"$JOB_STATE"
started=$SECONDS
wait_for 1 2h
grep -q 'BackoffLimitExceeded' "$work/wait.txt" && grep -q 'affcore-crowd-3-x7k2p 3 Failed 70' "$work/wait.txt" || {
  echo "k8s: deploy/k8s-wait.sh on a failed Job did not show its reason and pods:" >&2
  cat "$work/wait.txt" >&2
  exit 1
}
[ $((SECONDS - started)) -lt 10 ] || { echo "k8s: a failed Job was waited on for $((SECONDS - started)) s" >&2; exit 1; }
job_state >"$JOB_STATE"
wait_for 124 2s
(sleep 2 && job_state SuccessCriteriaMet Complete >"$JOB_STATE.new" && mv "$JOB_STATE.new" "$JOB_STATE") &
wait_for 0 60s
wait
rm "$JOB_STATE"
wait_for 69 60s
echo "k8s: deploy/k8s-wait.sh ends 0 on a completed Job, 1 at once on a failed one (naming its failed pods), 124 at its timeout, 69 on a missing Job"
