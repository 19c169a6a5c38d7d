#!/usr/bin/env bash
# Time indentdem beside the peer DEM codes (LIGGGHTS 3.8, LAMMPS) on the peers' settled
# 29 000-particle bed, one run after another in one sitting, and print the ratios.
#
# usage: benches/compare_peers.sh [STEPS=5000] [THREADS="1 2"] [PEERS=../shared/peers]
#
# The peers are installed from Debian's packages if missing (liggghts, lammps; as root).
# indentdem times the same bed (`indentdem bench --bed`), relaxed once under its own
# contact law (cached). Run nothing else meanwhile: the machine has 2 cores.
set -euo pipefail
STEPS=${1:-5000}
THREADS=${2:-"1 2"}
HERE=$(cd "$(dirname "$0")/.." && pwd)
PEERS=${3:-$HERE/../shared/peers}
source "$HERE/benches/peers_setup.sh"

source "$HERE/benches/bench_fields.sh"
ours() { bench_fields "$BED" "$STEPS" "$1" particle_steps_per_s contacts_per_particle state_digest; }

printf '%-8s %-14s %-14s %-14s %-10s %-10s %s\n' threads indentdem LIGGGHTS LAMMPS "x LIGGGHTS" "x LAMMPS" digest
for t in $THREADS; do
  lig=$(bash "$WORK/peers/run_liggghts.sh" "$t" "$STEPS" | rate)
  lmp=$(bash "$WORK/peers/run_lammps.sh" "$t" "$STEPS" | rate)
  read -r mine contacts digest < <(ours "$t")
  printf '%-8s %-14s %-14s %-14s %-10s %-10s %s\n' "$t" "$mine" "$lig" "$lmp" \
    "$(python3 -c "print(f'{$mine/$lig:.2f}')")" "$(python3 -c "print(f'{$mine/$lmp:.2f}')")" "$digest"
done
echo "(particle-steps/s; $STEPS steps of the 29 000-particle bed; indentdem contacts per particle: $contacts)"
