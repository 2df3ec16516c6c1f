#!/usr/bin/env bash
# ./run.sh test-cluster: `flarerig synth` as a real Slurm array. Starts a single-node cluster from Debian's
# slurm-wlm and munge in a temporary directory (munged on its own socket, slurmctld and slurmd on free
# loopback ports, a generated slurm.conf, no cgroups), submits scripts/synth_array.sbatch as
# `sbatch --array=0-3 --wait`, merges the shards with `flarerig synth merge`, and checks that the result
# equals one unsharded run byte for byte. Everything it starts is stopped at the end.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bin="$1"
work=$(mktemp -d /tmp/flarerig-cluster-XXXXXX)
pass=0; failed=0
check() { if eval "$2"; then pass=$((pass+1)); echo "ok: $1"; else echo "FAIL: $1"; failed=$((failed+1)); fi; }
stop_all() {
  for p in slurmd slurmctld munged; do
    [ -s "$work/run/$p.pid" ] && kill "$(cat "$work/run/$p.pid")" 2>/dev/null || true
  done
  sleep 1
  rm -rf "$work"
}
trap stop_all EXIT
free_port() { python3 -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'; }

mkdir -p "$work"/{run,log,spool/ctld,spool/d,munge}
mungekey --create --keyfile="$work/munge/munge.key" --force >/dev/null 2>&1
chmod 600 "$work/munge/munge.key"
munged --force -S "$work/munge/socket" --key-file="$work/munge/munge.key" --log-file="$work/log/munged.log" \
  --pid-file="$work/run/munged.pid" --seed-file="$work/munge/seed"
node=$(hostname -s)
cat > "$work/slurm.conf" <<CONF
ClusterName=flarerig-test
SlurmctldHost=$node(127.0.0.1)
SlurmUser=$(id -un)
SlurmdUser=$(id -un)
SlurmctldPort=$(free_port)
SlurmdPort=$(free_port)
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
StateSaveLocation=$work/spool/ctld
SlurmdSpoolDir=$work/spool/d
SlurmctldPidFile=$work/run/slurmctld.pid
SlurmdPidFile=$work/run/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
SelectType=select/cons_tres
SelectTypeParameters=CR_Core
SchedulerType=sched/builtin
ReturnToService=2
MpiDefault=none
JobAcctGatherType=jobacct_gather/none
AccountingStorageType=accounting_storage/none
NodeName=$node NodeAddr=127.0.0.1 CPUs=$(nproc) State=UNKNOWN
PartitionName=test Nodes=$node Default=YES MaxTime=INFINITE State=UP
CONF
export SLURM_CONF="$work/slurm.conf"
slurmctld -c
slurmd
for _ in $(seq 60); do sinfo -h -o %T 2>/dev/null | grep -q idle && break; sleep 0.5; done
check "single-node Slurm up: the node is idle" "sinfo -h -o %T | grep -q idle"

mkdir -p "$work/data/bg"
"$bin/flarerig" sim render --out "$work/data/bg/a.png" --lens clean --seed 4 --size 640x480 > /dev/null
"$bin/flarerig" sim render --out "$work/data/bg/b.png" --lens clean --seed 9 --size 640x480 > /dev/null
opts=(--backgrounds "$work/data/bg" --scattering sim --reflective sim --variant mrp --count 12 --size 256 --seed 11)
"$bin/flarerig" synth "${opts[@]}" --out "$work/data/one" --quiet > /dev/null
FLARERIG="$bin/flarerig" sbatch --array=0-3 --wait --chdir="$work/data" --output="$work/log/task-%a.out" \
  "$here/scripts/synth_array.sbatch" "$work/data/sharded" "${opts[@]}" > "$work/log/sbatch.out"
check "sbatch --array=0-3 --wait: four tasks, each its own shard manifest" \
  "[ \$(ls $work/data/sharded/manifest-shard-*-of-4.json | wc -l) -eq 4 ]"
check "the four tasks ran under Slurm (SLURM_ARRAY_TASK_ID 0..3, one job)" \
  "[ \$(ls $work/log/task-*.out | wc -l) -eq 4 ] && grep -q 'Submitted batch job' $work/log/sbatch.out"
"$bin/flarerig" synth merge "$work/data/sharded" > "$work/log/merge.out"
check "synth merge joins the shards: 4 shards, 12 items" "grep -q '4 shard(s), 12 item(s)' $work/log/merge.out"
check "the merged array run equals one unsharded run byte for byte (every image, meta and the manifest)" \
  "diff -r -x 'manifest-shard-*' $work/data/one $work/data/sharded"
echo "cluster: $pass passed, $failed failed"
[ "$failed" -eq 0 ]
