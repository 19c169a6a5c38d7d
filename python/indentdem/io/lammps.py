"""Read granular LAMMPS/LIGGGHTS data files (``atom_style sphere``: ``id type diameter
density x y z [ix iy iz]`` in the Atoms section, ``id vx vy vz [wx wy wz]`` in
Velocities), such as the peer codes' settled bed, so that indentdem can time the very
same bed.
"""

from __future__ import annotations

import gzip
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from indentdem.errors import ConfigError


@dataclass(frozen=True)
class SphereData:
    """Particles of a data file, sorted by id.

    Attributes:
        ids: (N,) int, the file's atom ids.
        positions: (N, 3) [m].
        radii: (N,) [m].
        densities: (N,) [kg/m³].
        velocities: (N, 3) [m/s] (zero if the file has none).
        box: ((xlo, ylo, zlo), (xhi, yhi, zhi)) [m].
    """

    ids: np.ndarray
    positions: np.ndarray
    radii: np.ndarray
    densities: np.ndarray
    velocities: np.ndarray
    box: tuple[tuple[float, float, float], tuple[float, float, float]]


def read_data(path: str | Path) -> SphereData:
    """Read a (optionally gzipped) granular data file. SI units are assumed."""
    path = Path(path)
    opener = gzip.open if path.suffix == ".gz" else open
    with opener(path, "rt") as fh:
        lines = fh.read().splitlines()
    n = None
    lo, hi = [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]
    sections: dict[str, int] = {}
    for k, line in enumerate(lines):
        words = line.split("#")[0].split()
        if len(words) == 2 and words[1] == "atoms":
            n = int(words[0])
        elif len(words) == 4 and words[2][1:] == "lo" and words[3][1:] == "hi":
            axis = "xyz".index(words[2][0])
            lo[axis], hi[axis] = float(words[0]), float(words[1])
        elif len(words) == 1 and words[0] in ("Atoms", "Velocities"):
            sections[words[0]] = k
    if n is None or "Atoms" not in sections:
        raise ConfigError(f"invalid LAMMPS data file {path}: no 'N atoms' header or no Atoms section")

    def block(name: str, width: int) -> np.ndarray:
        start = sections[name] + 1
        rows = []
        for line in lines[start:]:
            words = line.split("#")[0].split()
            if not words:
                if rows:
                    break
                continue
            rows.append([float(w) for w in words[:width]])
            if len(rows) == n:
                break
        a = np.array(rows)
        if a.shape != (n, width):
            raise ConfigError(f"invalid LAMMPS data file {path}: {name} has shape {a.shape}, expected ({n}, {width})")
        return a[np.argsort(a[:, 0], kind="stable")]

    atoms = block("Atoms", 7)
    vel = block("Velocities", 4)[:, 1:4] if "Velocities" in sections else np.zeros((n, 3))
    return SphereData(
        ids=atoms[:, 0].astype(np.int64),
        positions=np.ascontiguousarray(atoms[:, 4:7]),
        radii=0.5 * atoms[:, 2],
        densities=atoms[:, 3],
        velocities=np.ascontiguousarray(vel),
        box=(tuple(lo), tuple(hi)),  # type: ignore[arg-type]
    )
