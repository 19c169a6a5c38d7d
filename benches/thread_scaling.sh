#!/usr/bin/env bash
# The speed-up from 1 to 2 threads on the peers' 29 000-particle bed, measured in rounds
# that each time one run on 1 thread and one on 2 threads right after each other (the
# order alternating), and the median of the rounds' ratios.
#
# usage: benches/thread_scaling.sh [ROUNDS=6] [STEPS=1000] [PEERS=../shared/peers]
#
# Why rounds: on these VMs the speed of a core drifts by up to 2x within minutes, so one
# 1-thread run and one 2-thread run taken minutes apart give a ratio that is as much drift
# as scaling (session 15: 1.67x and 2.31x in two such pairs). Runs next to each other see
# about the same drift, and the alternating order cancels a steady trend. Run nothing else
# meanwhile: the 2-thread runs need both cores.
#
# Each round also prints how long a cache line takes between the two cores and back
# (`core_round_trip`, just before the 2-thread run): on these VMs it switches within minutes
# between about 100 ns and about 450 ns, and the 2-thread speed-up with it (session 23: about
# 2.05x and 1.5x; since each thread keeps its blocks from pass to pass, `parallel.rs`, medians
# of 2.12x and 1.75x), so a 2-thread figure means little without it.
set -euo pipefail
ROUNDS=${1:-6}
STEPS=${2:-1000}
HERE=$(cd "$(dirname "$0")/.." && pwd)
source "$HERE/benches/bench_fields.sh"
peers_bed "${3:-$HERE/../shared/peers}"
cargo build --release --quiet --manifest-path "$HERE/Cargo.toml" -p indentdem-core --example core_round_trip
TRIP="${CARGO_TARGET_DIR:-$HERE/target}/release/examples/core_round_trip"
for k in $(seq 1 "$ROUNDS"); do
  if [ $((k % 2)) = 1 ]; then
    read -r one d1 < <(rate 1)
    trip=$("$TRIP")
    read -r two d2 < <(rate 2)
  else
    trip=$("$TRIP")
    read -r two d2 < <(rate 2)
    read -r one d1 < <(rate 1)
  fi
  [ "$d1" = "$d2" ] || { echo "round $k: the 1- and 2-thread runs differ ($d1, $d2)" >&2; exit 1; }
  echo "$k $one $two $trip"
done | python3 -c '
import statistics as st, sys
rows = [line.split() for line in sys.stdin]
print("round  1 thread [particle-steps/s]  2 threads  speed-up  core round trip [ns]")
for k, one, two, trip in rows:
    print(f"{k:>5}  {int(one):>26,}  {int(two):>9,}  {int(two) / int(one):.3f}  {trip:>20}")
r = [int(two) / int(one) for _, one, two, _ in rows]
print(f"speed-up 1 -> 2 threads: median {st.median(r):.3f} (min {min(r):.3f}, max {max(r):.3f}) over {len(r)} rounds; "
      f"median rates {int(st.median(int(x[1]) for x in rows)):,} and {int(st.median(int(x[2]) for x in rows)):,} particle-steps/s")
'
