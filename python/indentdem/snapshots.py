"""ParaView snapshots of a simulation: the particles and the enabled walls at one time,
as two ``.vtp`` files, listed with their simulated times in a ``.pvd`` collection.

The die is drawn as far up as the highest particle plus one die radius; plane walls
(base, piston) as discs of the die's size; the indenter as a sphere.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from indentdem.io import vtk
from indentdem.simulation import Simulation


def wall_meshes(sim: Simulation, die_radius: float) -> list[tuple[str, np.ndarray, list[list[int]]]]:
    """Meshes of the enabled walls."""
    top = float((sim.positions[:, 2] + sim.radii).max()) + die_radius
    out = []
    for w in map(sim.wall, range(sim.n_walls)):
        if not w.enabled:
            continue
        if w.kind == "plane":
            pts, polys = vtk.plane_disc(w.point, w.normal, die_radius)
        elif w.kind == "cylinder":
            pts, polys = vtk.cylinder_side(w.point, w.radius, max(top - w.point[2], 1e-6))
        else:
            pts, polys = vtk.sphere(w.point, w.radius)
        out.append((w.name, pts, polys))
    return out


def write_snapshot(sim: Simulation, folder: Path, stem: str, die_radius: float) -> list[tuple[float, int, str]]:
    """Write ``stem_particles.vtp`` and ``stem_walls.vtp`` into ``folder``; returns their
    ``.pvd`` entries (time, part, file name)."""
    vtk.write_particles(
        folder / f"{stem}_particles.vtp", positions=sim.positions, ids=np.arange(sim.n_particles),
        radii=sim.radii, velocities=sim.velocities, angular_velocities=sim.angular_velocities,
        forces=sim.forces, contacts=sim.contacts_per_particle(),
    )
    vtk.write_walls(folder / f"{stem}_walls.vtp", wall_meshes(sim, die_radius))
    return [(sim.time, 0, f"{stem}_particles.vtp"), (sim.time, 1, f"{stem}_walls.vtp")]


def write_collection(folder: Path, name: str, entries: list) -> None:
    vtk.write_pvd(folder / f"{name}.pvd", [tuple(e) for e in entries])
