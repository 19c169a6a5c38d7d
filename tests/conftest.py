"""Shared factories for the indentdem test suite (SI units throughout).

The factories build small, fully specified simulations so that every test states its
physics in a few lines: two spheres on a line, one sphere on a plane wall, a column of
particles in a die.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import indentdem
from indentdem import Interaction, Simulation, WallMaterial
from indentdem.materials import PAPER_SIZE_DISTRIBUTION

#: Radius of the reference sphere (1 mm diameter, the paper's mean size) [m].
RADIUS = 0.5e-3
#: Particle density of the paper [kg/m³].
DENSITY = 2500.0


def two_spheres(
    interaction: Interaction,
    *,
    dt: float,
    radius: float = RADIUS,
    gap: float = 1.0e-7,
    speed: float = 0.1,
    tangential_speed: float = 0.0,
    offset: float = 0.0,
    gravity=(0.0, 0.0, 0.0),
    **kwargs,
) -> Simulation:
    """Two equal spheres on the x axis, ``gap`` [m] apart, approaching each other.

    Sphere 0 sits at the origin and moves at (+speed, +tangential_speed/2, 0); sphere 1
    moves at (−speed, −tangential_speed/2, 0). ``offset`` [m] shifts sphere 1 along y so
    that the impact is oblique (the line of centres is then not along x).
    """
    d = 2.0 * radius + gap
    x1 = math.sqrt(max(d * d - offset * offset, 0.0))
    positions = np.array([[0.0, 0.0, 0.0], [x1, offset, 0.0]])
    velocities = np.array(
        [[speed, 0.5 * tangential_speed, 0.0], [-speed, -0.5 * tangential_speed, 0.0]]
    )
    box = 20.0 * radius
    return Simulation(
        positions=positions,
        radii=radius,
        density=DENSITY,
        interactions=interaction,
        dt=dt,
        domain=((-box, -box, -box), (box, box, box)),
        velocities=velocities,
        gravity=gravity,
        **kwargs,
    )


def sphere_on_plane(
    interaction: Interaction,
    wall: WallMaterial,
    *,
    dt: float,
    radius: float = RADIUS,
    velocity=(0.0, 0.0, 0.0),
    angular_velocity=(0.0, 0.0, 0.0),
    inertia: float | None = None,
    length: float = 0.05,
) -> tuple[Simulation, int]:
    """One sphere resting (just touching, δ = 0) on the plane z = 0, normal +z, under
    gravity; it may move along +x for up to ``length`` [m]. Returns (simulation, wall id).
    """
    sim = Simulation(
        positions=[[0.0, 0.0, radius]],
        radii=radius,
        density=DENSITY,
        interactions=interaction,
        dt=dt,
        domain=((-length, -length, -length), (length, length, length)),
        velocities=[list(velocity)],
        angular_velocities=[list(angular_velocity)],
        inertias=None if inertia is None else [inertia],
    )
    wid = sim.add_plane("floor", point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0), material=wall)
    return sim, wid


def paper_column(seed: int, n: int, die_radius: float, packing: float = 0.3):
    """A seeded column of particles of the paper's size distribution in a die of radius
    ``die_radius`` [m] standing on z = 0: (positions (n, 3), radii (n,), top z)."""
    sd = PAPER_SIZE_DISTRIBUTION
    positions, radii, top, _fraction = indentdem._core.generate_column(
        seed, n, list(sd.diameters), list(sd.frequencies), [0.0, 0.0, 0.0], die_radius, 0.0, packing
    )
    return np.asarray(positions), np.asarray(radii), float(top)


def column_in_die(
    n: int,
    die_radius: float,
    interaction: Interaction,
    wall: WallMaterial,
    *,
    seed: int = 1,
    zeta: float = 0.5,
    threads: int | None = None,
    **kwargs,
) -> tuple[Simulation, int, int]:
    """A column of ``n`` particles in a die (cylinder + base plane at z = 0), with the
    time step ζ·sqrt(m*/k*). Returns (simulation, base id, die id)."""
    positions, radii, top = paper_column(seed, n, die_radius)
    margin = 2.0e-3
    sim = Simulation(
        positions=positions,
        radii=radii,
        density=DENSITY,
        interactions=interaction,
        dt=1.0e-6,
        domain=(
            (-die_radius - margin, -die_radius - margin, -margin),
            (die_radius + margin, die_radius + margin, top + margin),
        ),
        threads=threads,
        **kwargs,
    )
    base = sim.add_plane("base", point=(0.0, 0.0, 0.0), normal=(0.0, 0.0, 1.0), material=wall)
    die = sim.add_cylinder("die", center=(0.0, 0.0, 0.0), radius=die_radius, material=wall)
    sim.dt = zeta * sim.critical_time_step()
    return sim, base, die


@pytest.fixture
def paper_normal():
    """The paper's particle–particle normal law (CONTACT-MODEL.md parameters)."""
    from indentdem.contact import PashaNormal

    return PashaNormal(k_e=1.0e6, k_p=1.0e5, k_cp=1.0e4, surface_energy=2.0)


@pytest.fixture
def make_two_spheres():
    """Factory: :func:`two_spheres`."""
    return two_spheres


@pytest.fixture
def make_sphere_on_plane():
    """Factory: :func:`sphere_on_plane`."""
    return sphere_on_plane


@pytest.fixture
def make_column_in_die():
    """Factory: :func:`column_in_die`."""
    return column_in_die
