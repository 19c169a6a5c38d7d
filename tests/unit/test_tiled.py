"""Simulation.tiled: copies side by side, with their contact histories, evolve as the original."""

from __future__ import annotations

import numpy as np

from indentdem import Simulation
from indentdem.materials import PAPER_INTERACTION, PAPER_WALL


def stack() -> Simulation:
    r = 0.5e-3
    sim = Simulation(positions=[[0, 0, r], [0, 0, 3 * r + 1e-7], [0.3e-3, 0, 5 * r + 1e-6]], radii=r, density=2500.0,
                     interactions=PAPER_INTERACTION, dt=1e-7, domain=((-0.01, -0.01, -0.001), (0.01, 0.01, 0.01)),
                     threads=1)
    sim.add_plane("base", point=(0, 0, 0), normal=(0, 0, 1), material=PAPER_WALL)
    sim.step(3000)  # contacts formed, histories non-trivial
    return sim


def test_copies_keep_their_contact_histories_and_evolve_as_the_original():
    sim = stack()
    offsets = np.array([[0.0, 0.0, 0.0], [0.005, 0.0, 0.0], [0.0, 0.007, 0.0]])
    tiled = sim.tiled(offsets, threads=1)
    assert tiled.n_particles == 3 * sim.n_particles
    assert tiled.contact_count == 3 * sim.contact_count and tiled.wall_contact_count == 3 * sim.wall_contact_count
    c0, ct = sim.contacts(), tiled.contacts()
    assert sorted(ct["delta_max"]) == sorted(np.tile(c0["delta_max"], 3))
    sim.step(500)
    tiled.step(500)
    n = sim.n_particles
    for k, o in enumerate(offsets):
        part = slice(k * n, (k + 1) * n)
        assert np.allclose(tiled.positions[part] - o, sim.positions, rtol=0, atol=1e-15)
        assert np.allclose(tiled.velocities[part], sim.velocities, rtol=1e-9, atol=1e-15)


def test_tiling_needs_an_offset():
    import pytest

    from indentdem.errors import ConfigError

    with pytest.raises(ConfigError, match="offsets"):
        stack().tiled(np.zeros((0, 3)))
