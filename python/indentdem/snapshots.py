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
    for w in range(sim.n_walls):
        st = sim._w.wall_state(w)
        if not st["enabled"]:
            continue
        point = np.array(st["point"])
        if st["kind"] == "plane":
            pts, polys = vtk.plane_disc(point, st["shape"], die_radius)
        elif st["kind"] == "cylinder":
            pts, polys = vtk.cylinder_side(point, st["shape"][0], max(top - point[2], 1e-6))
        else:
            pts, polys = vtk.sphere(point, st["shape"][0])
        out.append((st["name"], pts, polys))
    return out


def write_snapshot(sim: Simulation, folder: Path, stem: str, die_radius: float) -> list[tuple[float, int, str]]:
    """Write ``stem_particles.vtp`` and ``stem_walls.vtp`` into ``folder``; returns their
    ``.pvd`` entries (time, part, file name)."""
    sim_contacts = sim.contacts_per_particle()
    vtk.write_particles(
        folder / f"{stem}_particles.vtp", positions=sim.positions, ids=np.arange(sim.n_particles),
        radii=sim.radii, velocities=sim.velocities, angular_velocities=sim.angular_velocities,
        forces=sim.forces, contacts=sim_contacts,
    )
    vtk.write_walls(folder / f"{stem}_walls.vtp", wall_meshes(sim, die_radius))
    return [(sim.time, 0, f"{stem}_particles.vtp"), (sim.time, 1, f"{stem}_walls.vtp")]


def write_collection(folder: Path, name: str, entries: list) -> None:
    vtk.write_pvd(folder / f"{name}.pvd", [tuple(e) for e in entries])
