#!/usr/bin/env bash
# Which layout of a study's runs gets more work done on 2 cores: two single-thread runs at
# once, or one run on 2 threads. Each round times both, right after each other (the order
# alternating), on the peers' 29 000-particle bed: the two single-thread runs' rates added,
# against the 2-thread run's rate. Their ratio is what the study's layout model calls the
# thread efficiency (`THREAD_EFFICIENCY` in python/indentdem/study.py): above 1, one run
# on 2 threads at a time gets more done; below, two single-thread runs.
#
# usage: benches/layout_two_cores.sh [ROUNDS=6] [STEPS=1000] [PEERS=../shared/peers]
#
# Unlike benches/thread_scaling.sh (1 thread alone against 2 threads), this compares with
# what two runs at once really get: they share the L3 cache and the memory bus. Run
# nothing else meanwhile.
set -euo pipefail
ROUNDS=${1:-6}
STEPS=${2:-1000}
HERE=$(cd "$(dirname "$0")/.." && pwd)
source "$HERE/benches/bench_fields.sh"
peers_bed "${3:-$HERE/../shared/peers}"
pair() { # two single-thread runs at once, one per core: "rate_a rate_b digest_a digest_b"
  local a b
  a=$(mktemp) b=$(mktemp)
  taskset -c 0 bash -c "source '$HERE/benches/bench_fields.sh'; BED='$BED' STEPS=$STEPS rate 1" >"$a" &
  taskset -c 1 bash -c "source '$HERE/benches/bench_fields.sh'; BED='$BED' STEPS=$STEPS rate 1" >"$b" &
  wait
  read -r ra da <"$a"; read -r rb db <"$b"; rm -f "$a" "$b"
  echo "$ra $rb $da $db"
}
for k in $(seq 1 "$ROUNDS"); do
  if [ $((k % 2)) = 1 ]; then
    read -r ra rb da db < <(pair)
    read -r two d2 < <(rate 2)
  else
    read -r two d2 < <(rate 2)
    read -r ra rb da db < <(pair)
  fi
  [ "$da" = "$d2" ] && [ "$db" = "$d2" ] || { echo "round $k: the runs differ ($da, $db, $d2)" >&2; exit 1; }
  echo "$k $ra $rb $two"
done | python3 -c '
import statistics as st, sys
rows = [[int(x) for x in line.split()] for line in sys.stdin]
print("round  1 thread, core 0  1 thread, core 1  both [particle-steps/s]  2 threads  2 threads / both")
for k, a, b, two in rows:
    print(f"{k:>5}  {a:>16,}  {b:>16,}  {a + b:>23,}  {two:>9,}  {two / (a + b):.3f}")
r = [two / (a + b) for _, a, b, two in rows]
print(f"one 2-thread run / two 1-thread runs at once: median {st.median(r):.3f} (min {min(r):.3f}, max {max(r):.3f}) over {len(r)} rounds")
'
