#!/usr/bin/env bash
# A one-node Slurm cluster on this machine (Debian's slurm-wlm and munge)
# runs deploy/slurm-crowd.sh on the small crowd as a real cluster would: the
# job array and the merge its first task submits. One shard is made to fail
# (its output folder is a file), and the merge must name it and fail; the
# rerun of that shard alone (sbatch --array=1) must complete the crowd, and
# the merged results.json and sessions.csv must be byte-identical to one
# unsharded run. Then preemption: a shard of a longer crowd stopped with
# `scancel --signal=TERM` mid-crowd must exit 143 with its finished
# sessions kept, and once requeued (`scontrol requeue`) continue from them;
# the merged crowd must again be byte-identical to one unsharded run.
#
#   .ci/slurm.sh [AFFCORE-BINARY]      # default target/debug/affcore
#
# With AFFCORE_SLURM_CROWD="SCENARIO SESSIONS SHARDS" it runs no checks but
# one crowd of SCENARIO with SESSIONS sessions as a job array of SHARDS
# shards on the same cluster (one CPU each), merged by its merge job into
# AFFCORE_SLURM_OUT (default runs/slurm-crowd); each shard's wall time and
# peak memory (GNU time) are printed, then the merged crowd's summary.
# Not part of CI: a million sessions take a quarter of an hour here.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$PWD
affcore=$(realpath "${1:-target/debug/affcore}")
scenario=tests/data/crowd-small.toml
shards=3
limit=300   # seconds any wait may take

if ! command -v slurmctld >/dev/null || ! command -v munged >/dev/null; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends slurm-wlm munge
fi

work=$(mktemp -d)
export SLURM_CONF=$work/slurm.conf
mkdir -p "$work/state" "$work/spool" "$work/log"
cpus=$(nproc)
memory=$(($(awk '/MemTotal/ {print $2}' /proc/meminfo) / 1024 - 1024))
cat >"$SLURM_CONF" <<CONF
ClusterName=affcore-ci
SlurmctldHost=localhost
SlurmUser=root
SlurmdUser=root
AuthType=auth/munge
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
JobCompType=jobcomp/filetxt
JobCompLoc=$work/log/jobcomp.log
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_Core_Memory
ReturnToService=2
MpiDefault=none
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
NodeName=localhost NodeAddr=127.0.0.1 CPUs=$cpus RealMemory=$memory State=UNKNOWN
PartitionName=ci Nodes=localhost Default=YES MaxTime=INFINITE State=UP
CONF

stop() { # the daemons down (each given 10 s to save its state), the folder gone
  scontrol shutdown >/dev/null 2>&1 || true
  local pidfile pid
  for pidfile in "$work/slurmctld.pid" "$work/slurmd.pid" "$work/munged.pid"; do
    pid=$(cat "$pidfile" 2>/dev/null) || continue
    [ "$pidfile" = "$work/munged.pid" ] && kill "$pid" 2>/dev/null
    for _ in $(seq 20); do
      kill -0 "$pid" 2>/dev/null || break
      sleep 0.5
    done
    kill -9 "$pid" 2>/dev/null || true
  done
  rm -rf "$work"
}
trap stop EXIT
# munged as root, with a socket and a key of its own.
head -c 1024 /dev/urandom >"$work/munge.key"
chmod 600 "$work/munge.key"
munged --force --socket="$work/munge.socket" --key-file="$work/munge.key" \
  --pid-file="$work/munged.pid" --log-file="$work/log/munged.log" --seed-file="$work/munge.seed"
export MUNGE_SOCKET=$work/munge.socket
cat >>"$SLURM_CONF" <<CONF
AuthInfo=socket=$work/munge.socket
CONF
slurmctld -f "$SLURM_CONF"
slurmd -f "$SLURM_CONF" -N localhost

wait_until() { # wait_until WHAT COMMAND...: polls COMMAND until it succeeds
  local what=$1 waited=0
  shift
  until "$@"; do
    if [ "$waited" -ge "$limit" ]; then
      echo "slurm: $what: not after $limit s" >&2
      tail -n 20 "$work"/log/*.log >&2
      exit 1
    fi
    sleep 2
    waited=$((waited + 2))
  done
}
node_idle() { [ "$(sinfo -h -N -o %T 2>/dev/null)" = idle ]; }
queue_empty() { [ -z "$(squeue -h 2>/dev/null)" ] && [ -n "$(sinfo -h 2>/dev/null)" ]; }
wait_until "the node to come up" node_idle
sinfo

submit() { # submit ARRAY: the array (and, through its first task, the merge)
  AFFCORE=$affcore AFFCORE_DEPLOY=$root/deploy sbatch --parsable --array="$1" \
    --cpus-per-task=1 --mem=1G --time=00:10:00 --output="$work/log/crowd-%A_%a.out" \
    deploy/slurm-crowd.sh "$scenario" "$shards" "$out"
}
states() { # every job's final state, from Slurm's job completion log
  awk '{ delete f
         for (i = 1; i <= NF; i++) { n = index($i, "="); f[substr($i, 1, n - 1)] = substr($i, n + 1) }
         what = f["ArrayJobId"] == "" ? "" : " array " f["ArrayJobId"] " task " f["ArrayTaskId"]
         printf "slurm: job %s %s%s: %s (exit %s)\n", f["JobId"], f["Name"], what, f["JobState"], f["ExitCode"] }' \
    "$work/log/jobcomp.log" | sort -n -k3
}
expect() { # expect STATE PATTERN: the job whose completion record matches PATTERN ended so
  grep -E "$2" "$work/log/jobcomp.log" | grep -q "JobState=$1 " ||
    { echo "slurm: no job matching '$2' ended $1" >&2; states >&2; exit 1; }
}
merge_of() { # merge_of ARRAYJOB: the merge job its first task submitted
  grep -ho "merge job [0-9]* runs after array job $1\b" "$work"/log/crowd-"$1"_*.out | awk '{print $3}'
}

if [ -n "${AFFCORE_SLURM_CROWD:-}" ]; then
  read -r big sessions parts <<<"$AFFCORE_SLURM_CROWD"
  [[ "$sessions" =~ ^[0-9]+$ && "$parts" =~ ^[0-9]+$ ]] ||
    { echo "AFFCORE_SLURM_CROWD: \"$AFFCORE_SLURM_CROWD\" is not SCENARIO SESSIONS SHARDS" >&2; exit 2; }
  dest=$(realpath -m "${AFFCORE_SLURM_OUT:-runs/slurm-crowd}")
  rm -rf "$dest" && mkdir -p "$dest"
  scenario_big=$dest/crowd.toml
  awk -v n="$sessions" '/^\[crowd\]/ {c = 1} /^\[/ && !/^\[crowd\]/ {c = 0}
       c && /^sessions *=/ {$0 = "sessions = " n} {print}' "$big" >"$scenario_big"
  grep -q "^sessions = $sessions$" "$scenario_big" ||
    { echo "$big: no sessions field in its [crowd] section" >&2; exit 2; }
  timed=$work/timed-affcore
  printf '#!/bin/sh\nexec /usr/bin/time -f "affcore took %%e s wall, %%M KiB peak" %s "$@"\n' \
    "$affcore" >"$timed"
  chmod +x "$timed"
  limit=7200
  array=$(AFFCORE=$timed AFFCORE_DEPLOY=$root/deploy sbatch --parsable --array="0-$((parts - 1))" \
    --cpus-per-task=1 --mem=$((memory / cpus))M --time=02:00:00 \
    --output="$dest/shard-%a.out" deploy/slurm-crowd.sh "$scenario_big" "$parts" "$dest")
  echo "slurm: array job $array, $sessions sessions in $parts shards"
  wait_until "array job $array and its merge to end" queue_empty
  states
  for ((i = 0; i < parts; i++)); do
    echo "slurm: shard $i: $(grep -h "^affcore took" "$dest/shard-$i.out")"
  done
  cat "$dest"/merge-*.out
  expect COMPLETED "^JobId=[0-9]+ .*Name=affcore-merge "
  exit 0
fi

# The unsharded run the merge must reproduce.
"$affcore" run "$scenario" --threads 1 --out "$work/single" >/dev/null

out=$work/crowd
mkdir -p "$out"
touch "$out/shard-1" # a file where shard 1's folder goes: that shard fails
first=$(submit "0-$((shards - 1))")
echo "slurm: array job $first (tasks 0-$((shards - 1)))"
wait_until "array job $first and its merge to end" queue_empty
states
merge=$(merge_of "$first")
expect COMPLETED "ArrayJobId=$first ArrayTaskId=0 "
expect FAILED "ArrayJobId=$first ArrayTaskId=1 "
expect COMPLETED "ArrayJobId=$first ArrayTaskId=2 "
expect FAILED "^JobId=$merge .*Name=affcore-merge "
[ ! -e "$out/merged" ] || { echo "slurm: a merged crowd although shard 1 failed" >&2; exit 1; }
grep -h "shard(s) 1 of $shards did not finish" "$out/merge-$merge.out" ||
  { echo "slurm: merge job $merge did not name the failed shard" >&2; cat "$out/merge-$merge.out" >&2; exit 1; }

rm "$out/shard-1"
again=$(submit 1)
echo "slurm: array job $again (task 1 again)"
wait_until "array job $again and its merge to end" queue_empty
states
merge=$(merge_of "$again")
expect COMPLETED "ArrayJobId=$again ArrayTaskId=1 "
expect COMPLETED "^JobId=$merge .*Name=affcore-merge "
cat "$out/merge-$merge.out"
for file in results.json sessions.csv; do
  cmp "$work/single/$file" "$out/merged/$file"
  echo "slurm: merged $file is byte-identical to the unsharded run's"
done

# Preemption: shard 1 of a longer crowd gets SIGTERM once its log shows
# finished sessions (progress lines every update), is requeued, and
# resumes.
long=$work/crowd-long.toml
sed 's/^sessions = 60$/sessions = 3000/' "$scenario" >"$long"
grep -q '^sessions = 3000$' "$long"
"$affcore" run "$long" --threads 1 --out "$work/single-long" >/dev/null
preempt=$work/preempt
mkdir -p "$preempt"
job=$(AFFCORE=$affcore AFFCORE_DEPLOY=$root/deploy AFFCORE_PROGRESS_SECONDS=0 sbatch --parsable \
  --array=0-1 --cpus-per-task=1 --mem=1G --time=00:10:00 --output="$work/log/long-%A_%a.out" \
  deploy/slurm-crowd.sh "$long" 2 "$preempt")
echo "slurm: array job $job (the longer crowd, tasks 0-1)"
log=$work/log/long-${job}_1.out
finished_sessions() { grep -qE '^progress: [1-9][0-9]*/[0-9]+ sessions' "$log" 2>/dev/null; }
# The shard's sessions finish within a second or two of each other, so a
# 2 s poll can miss them all: the first finished sessions are caught in a
# 20 ms poll and the shard's process frozen (SIGSTOP) on the spot, Slurm's
# SIGTERM is sent to it, and it goes on (SIGCONT) only to meet it.
shard_process() { pgrep -f -- "--shard 1/2 --out $preempt/shard-1 " | head -n 1; }
for ((polls = 0; ; polls++)); do
  finished_sessions && break
  [ "$polls" -lt $((limit * 50)) ] ||
    { echo "slurm: task 1 of $job finished no sessions in $limit s" >&2; cat "$log" >&2; exit 1; }
  sleep 0.02
done
pid=$(shard_process)
[ -n "$pid" ] && kill -STOP "$pid" ||
  { echo "slurm: task 1 of $job ended before it could be stopped" >&2; cat "$log" >&2; exit 1; }
echo "slurm: task 1 of $job frozen (pid $pid) once it had finished sessions"
scancel --signal=TERM --full "${job}_1"
# scancel returns once slurmctld has the request; the signal reaches the
# frozen process through slurmd.
signalled() { # SIGTERM (15: bit 14) pending on the process
  local pending
  pending=$(awk '/^ShdPnd:/ {print $2}' /proc/"$pid"/status 2>/dev/null) || return 1
  [ -n "$pending" ] && (((16#$pending >> 14) & 1))
}
wait_until "Slurm's SIGTERM to reach task 1 of $job" signalled
kill -CONT "$pid"
wait_until "array job $job and its merge to end" queue_empty
states
expect FAILED "ArrayJobId=$job ArrayTaskId=1 "
grep -q "ArrayJobId=$job ArrayTaskId=1 .*ExitCode=143" "$work/log/jobcomp.log" ||
  { echo "slurm: task 1 did not exit 143 on SIGTERM" >&2; cat "$log" >&2; exit 1; }
grep -h "stopped by SIGTERM at a chunk boundary" "$log" ||
  { echo "slurm: task 1 did not say it was stopped" >&2; cat "$log" >&2; exit 1; }
test -s "$preempt/shard-1/crowd-progress.json"
scontrol requeue "${job}_1"
# A requeued job waits out a begin time Slurm sets (minutes); the test
# need not.
scontrol update JobId="${job}_1" StartTime=now
echo "slurm: task 1 of $job requeued"
requeued_done() {
  grep "ArrayJobId=$job ArrayTaskId=1 " "$work/log/jobcomp.log" | grep -q "JobState=COMPLETED "
}
wait_until "the requeued task 1 of $job to complete" requeued_done
wait_until "the queue to empty" queue_empty
grep -h "sessions finished before the run was stopped" "$log" ||
  { echo "slurm: the requeued task 1 did not resume" >&2; cat "$log" >&2; exit 1; }
test ! -e "$preempt/shard-1/crowd-progress.json"
AFFCORE=$affcore sbatch --wait --parsable --cpus-per-task=1 --mem=1G --time=00:10:00 \
  --output="$work/log/long-merge.out" deploy/slurm-merge.sh "$long" 2 "$preempt" >/dev/null
cat "$work/log/long-merge.out"
for file in results.json sessions.csv; do
  cmp "$work/single-long/$file" "$preempt/merged/$file"
  echo "slurm: after SIGTERM and requeue, merged $file is byte-identical to the unsharded run's"
done
