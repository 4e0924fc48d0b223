#!/usr/bin/env bash
# Waits for a Kubernetes Job to finish, whichever way it ends:
# `kubectl wait --for=condition=complete` alone waits out its whole timeout
# when the Job fails. Reads the Job's conditions every few seconds.
#
#   deploy/k8s-wait.sh JOB [TIMEOUT]    # TIMEOUT: 90, 90s, 30m, 2h (default 2h)
#
# Exit status: 0 the Job completed; 1 it failed (its pods and their states
# are printed); 124 the timeout passed first; 69 (EX_UNAVAILABLE) kubectl
# could not read the Job. KUBECTL names the client (default kubectl),
# AFFCORE_WAIT_POLL the seconds between reads (default 5).
set -uo pipefail
if [ $# -lt 1 ] || [ $# -gt 2 ]; then
  echo "usage: $0 JOB [TIMEOUT]" >&2
  exit 64 # EX_USAGE
fi
job=$1
timeout=${2:-2h}
kubectl=${KUBECTL:-kubectl}
poll=${AFFCORE_WAIT_POLL:-5}
if ! [[ $timeout =~ ^([0-9]+)([smh]?)$ ]]; then
  echo "$0: TIMEOUT \`$timeout\` is not a number of seconds (s), minutes (m) or hours (h)" >&2
  exit 64
fi
case ${BASH_REMATCH[2]} in
  h) seconds=$((10#${BASH_REMATCH[1]} * 3600)) ;;
  m) seconds=$((10#${BASH_REMATCH[1]} * 60)) ;;
  *) seconds=$((10#${BASH_REMATCH[1]})) ;;
esac

deadline=$((SECONDS + seconds))
while :; do
  # The types of the Job's conditions that hold, e.g. "SuccessCriteriaMet Complete".
  if ! conditions=$("$kubectl" get "job/$job" \
    -o 'jsonpath={range .status.conditions[?(@.status=="True")]}{.type}{" "}{end}'); then
    echo "$0: cannot read job/$job" >&2
    exit 69
  fi
  case " $conditions " in
    *" Complete "*)
      echo "job/$job completed"
      exit 0
      ;;
    *" Failed "*)
      echo "job/$job failed:" >&2
      "$kubectl" get "job/$job" \
        -o 'jsonpath={range .status.conditions[?(@.type=="Failed")]}  {.reason}: {.message}{"\n"}{end}' >&2
      echo "  pod, completion index, phase, exit code:" >&2
      "$kubectl" get pods -l "job-name=$job" -o 'jsonpath={range .items[*]}  {.metadata.name} {.metadata.annotations.batch\.kubernetes\.io/job-completion-index} {.status.phase} {.status.containerStatuses[0].state.terminated.exitCode}{"\n"}{end}' >&2
      exit 1
      ;;
  esac
  if [ "$SECONDS" -ge "$deadline" ]; then
    echo "$0: job/$job neither completed nor failed within $timeout" >&2
    exit 124
  fi
  sleep "$poll"
done
