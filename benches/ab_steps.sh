#!/usr/bin/env bash
# Compare two builds of the step kernel on the same bed, both running at the same time,
# one on each core (single-threaded each), swapping cores every round, and print each
# round's times and the median ratio B/A.
#
# usage: benches/ab_steps.sh BIN_A BIN_B CHECKPOINT [ROUNDS=6] [STEPS=300] [DT=0.997e-7]
#
# BIN_A and BIN_B are copies of target/release/examples/step_checkpoint built from the two
# versions; CHECKPOINT is a bed, e.g. the bench's cached copy of the peers' bed
# (~/.cache/indentdem/bench-bed-*.ckpt, written by `indentdem bench --bed ...`).
#
# Why at the same time: on these VMs the speed of one core drifts by up to 2x within
# minutes, so runs taken one after the other differ by more than most changes. Two runs
# side by side see the same drift; swapping cores cancels a difference between the cores.
# An A/A run (the same binary twice) gives medians within about 1-3 % of 1.
#
# When the host slows one of the two processes for seconds at a time, that fails: on the
# AMD EPYC VM in December 2026 an A/A run gave 1.024 (40 rounds) with per-round ratios
# of 0.70-1.79, and the two orders of one A/B disagreed. What worked there: a trial build
# in which the changed code reads a static flag, and step_checkpoint switches it every
# 10-20 steps in one process and times each setting (both settings see the same core at
# the same time): A/A 1.000 over 12 runs, each run's ratio within 0.95-1.01. Such flags
# are not committed. Check such a trial build against the real one, though: a second copy
# of the pass in the binary can change how the compiler builds the first. In December
# 2026 a trial build whose second copy evaluated the law in two halves of four lanes ran
# its unchanged setting 1.17-1.28x slower than the production build (and its flag said
# the halves were 0.85x), while the halves alone, built for real, were no faster (0.96-
# 1.12x, more instructions). Time the trial build's unchanged setting against the
# production binary (one after the other on one core, several rounds) before trusting it.
set -euo pipefail
A=$1
B=$2
CKPT=$3
ROUNDS=${4:-6}
STEPS=${5:-300}
DT=${6:-0.997e-7}
OUT=$(mktemp -d)
field() { grep -o "$1 [0-9.]*" "$2" | grep -o '[0-9.]*$'; }
for k in $(seq 1 "$ROUNDS"); do
  if [ $((k % 2)) = 1 ]; then ca=0 cb=1; else ca=1 cb=0; fi
  RESORT=1 taskset -c $ca "$A" "$CKPT" "$STEPS" 1 "$DT" | tail -n 1 >"$OUT/a" &
  RESORT=1 taskset -c $cb "$B" "$CKPT" "$STEPS" 1 "$DT" | tail -n 1 >"$OUT/b"
  wait
  echo "$k $(field 'threads:' "$OUT/a") $(field 'threads:' "$OUT/b") $(field pairs "$OUT/a") $(field pairs "$OUT/b") $(field gather "$OUT/a") $(field gather "$OUT/b")"
done | python3 -c '
import statistics as st, sys
rows = [line.split() for line in sys.stdin]
print("round  A step [s]  B step [s]  A pairs [s]  B pairs [s]  A gather [s]  B gather [s]")
for r in rows:
    print("  ".join(r))
total = [float(r[2]) / float(r[1]) for r in rows]
pairs = [float(r[4]) / float(r[3]) for r in rows]
gather = [float(r[6]) / float(r[5]) for r in rows]
print(f"B/A step time: median {st.median(total):.3f} (min {min(total):.3f}, max {max(total):.3f}); "
      f"pair pass: median {st.median(pairs):.3f}; gather (step 7): median {st.median(gather):.3f}")
# Step 7 interleaves with the pair pass every step, so it sees the same drift of its core:
# where B changes the pair pass only, the pass over step 7 in each run cancels that drift.
norm = [p / g for p, g in zip(pairs, gather)]
print(f"B/A (pair pass / step 7), for changes of the pair pass only: median {st.median(norm):.3f} "
      f"(min {min(norm):.3f}, max {max(norm):.3f})")
'
rm -rf "$OUT"
