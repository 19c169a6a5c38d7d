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
