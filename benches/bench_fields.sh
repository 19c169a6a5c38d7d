# Sourced by the bench scripts: `bench_fields BED STEPS THREADS FIELD...` runs
# `indentdem bench --bed BED` and prints the named fields of its JSON on one line
# (state_digest shortened to 12 hex digits).
bench_fields() {
  local bed=$1 steps=$2 threads=$3
  shift 3
  indentdem bench --bed "$bed" --steps "$steps" --threads "$threads" 2>/dev/null \
    | python3 -c '
import json, sys
d = json.loads(sys.stdin.read())
print(*(str(d[k])[:12] if k == "state_digest" else d[k] for k in sys.argv[1:]))' "$@"
}

# `peers_bed PEERS`: set BED to the peers' 29 000-particle bed (stop with a hint when it is
# missing) and have `indentdem bench` cache its relaxed state (untimed), so that no timed
# run pays for it.
peers_bed() {
  BED="$1/work/bed_dense.lig.data.gz"
  [ -f "$BED" ] || { echo "no bed at $BED (see $1/README.md)" >&2; exit 2; }
  indentdem bench --bed "$BED" --steps 10 --threads 1 >/dev/null 2>&1
}

# `rate THREADS`: "particle_steps_per_s state_digest" of a bench of $STEPS steps on $BED.
rate() { bench_fields "$BED" "$STEPS" "$1" particle_steps_per_s state_digest; }
