# Sourced by compare_peers.sh and peers_side_by_side.sh with PEERS set: checks the peers'
# folder, installs LIGGGHTS and LAMMPS from Debian's packages if missing (as root), checks
# that indentdem is installed, and copies the peers' folder somewhere writable.
# Sets BED (the peers' bed file) and WORK (holding the copy, WORK/peers); defines rate.
[ -d "$PEERS" ] || { echo "no peers folder at $PEERS (give it as the third argument)" >&2; exit 2; }
BED="$PEERS/work/bed_dense.lig.data.gz"
if ! command -v liggghts >/dev/null || ! command -v lmp >/dev/null; then
  echo "installing liggghts and lammps from Debian's packages" >&2
  apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq liggghts lammps >/dev/null
fi
command -v indentdem >/dev/null || { echo "indentdem is not installed: pip install ." >&2; exit 2; }
WORK=$(mktemp -d)
cp -r "$PEERS" "$WORK/" && chmod -R u+w "$WORK/peers"
# The rate a peer's run script prints last [particle-steps/s].
rate() { sed -n 's/^particle_steps_per_s=//p' | tail -n 1; }
