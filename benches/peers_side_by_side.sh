#!/usr/bin/env bash
# Time indentdem on one thread at the same time as a peer on one process, each on its own
# core, and print the ratio per round: the one-thread comparison of compare_peers.sh
# without the drift of runs taken one after the other.
#
# usage: benches/peers_side_by_side.sh [STEPS=3000] [ROUNDS=2] [PEERS=../shared/peers]
#
# Each round runs LIGGGHTS (then LAMMPS) for STEPS steps pinned to one core while
# `indentdem bench --bed` runs again and again on the other core, 1000 steps at a time; the
# cores swap every round. Only the indentdem runs that ended while the peer was still
# running count (their median), so every number is taken with both cores busy. Both
# programs share the caches and memory then, as two jobs of a study do.
#
# Why: on these VMs one core's speed drifts by up to 2x within minutes, so a ratio of two
# runs taken one after the other is as much drift as code (compare_peers.sh measured the
# same indentdem binary at 2.2x and 2.6x LIGGGHTS in two sittings). Run nothing else
# meanwhile. Needs what compare_peers.sh needs (it installs the peers if missing).
set -euo pipefail
STEPS=${1:-3000}
ROUNDS=${2:-2}
HERE=$(cd "$(dirname "$0")/.." && pwd)
PEERS=${3:-$HERE/../shared/peers}
source "$HERE/benches/peers_setup.sh"
command -v taskset >/dev/null || { echo "taskset (util-linux) is needed" >&2; exit 2; }
# Before any timing: the bed relaxed under indentdem's law (cached on first use) and the
# peers' restart files (rebuilt on first use, by 2 MPI ranks that OpenMPI binds to both
# cores, whatever taskset says).
echo "preparing the beds (untimed)" >&2
indentdem bench --bed "$BED" --steps 10 --threads 1 >/dev/null 2>&1
bash "$WORK/peers/run_liggghts.sh" 1 10 >/dev/null
bash "$WORK/peers/run_lammps.sh" 1 10 >/dev/null

# ours CORE OUT: bench runs on CORE, one JSON rate per line in OUT, until killed.
ours() {
  while true; do
    taskset -c "$1" indentdem bench --bed "$BED" --steps 1000 --threads 1 2>/dev/null \
      | python3 -c 'import json,sys; print(json.loads(sys.stdin.read())["particle_steps_per_s"])' >>"$2" 2>/dev/null \
      || true  # a run killed at the end prints nothing
  done
}

set -m  # each background loop in a process group of its own, so that it can be stopped whole
printf '%-6s %-9s %-6s %-14s %-14s %-10s %s\n' round peer cores indentdem peer ratio "runs counted"
for k in $(seq 1 "$ROUNDS"); do
  if [ $((k % 2)) = 1 ]; then mine=0 theirs=1; else mine=1 theirs=0; fi
  for peer in LIGGGHTS LAMMPS; do
    out=$(mktemp)
    ours "$mine" "$out" &
    loop=$!
    sleep 2  # the first indentdem run is under way before the peer starts
    n0=$(wc -l <"$out")
    if [ "$peer" = LIGGGHTS ]; then
      theirs_rate=$(taskset -c "$theirs" bash "$WORK/peers/run_liggghts.sh" 1 "$STEPS" | rate)
    else
      theirs_rate=$(taskset -c "$theirs" bash "$WORK/peers/run_lammps.sh" 1 "$STEPS" | rate)
    fi
    n1=$(wc -l <"$out")
    # The loop and its running bench, and nothing else: the loop is a process group of its
    # own (set -m above). A `pkill -f` of the bench's command line also killed a caller whose
    # own command line held the same text.
    kill -- "-$loop" 2>/dev/null || true
    wait "$loop" 2>/dev/null || true
    # Runs that ended while the peer ran, less the first (it may have started before).
    counted=$(sed -n "$((n0 + 2)),${n1}p" "$out")
    read -r med cnt < <(echo "$counted" | python3 -c '
import statistics as st, sys
v = [float(x) for x in sys.stdin.read().split()]
print(f"{st.median(v):.0f} {len(v)}" if v else "nan 0")')
    printf '%-6s %-9s %-6s %-14s %-14s %-10s %s\n' "$k" "$peer" "$mine/$theirs" "$med" "$theirs_rate" \
      "$(python3 -c "print(f'{$med/$theirs_rate:.2f}')" 2>/dev/null || echo nan)" "$cnt"
    rm -f "$out"
  done
done
echo "(particle-steps/s on one thread each, at the same time on the two cores; $STEPS peer steps of the 29 000-particle bed)"
