"""`Simulation.bin_stress` is the paper's Eq 9: a sphere at rest on the base is compressed
by its weight, σ_zz = r·m·g / V, with compression positive."""

from __future__ import annotations

import numpy as np
import pytest

import indentdem as idm


def test_sphere_on_base_gives_its_weight_as_compression():
    r = 0.5e-3
    sim = idm.Simulation(positions=[[0.0, 0.0, r + 1e-9]], radii=r, density=2500.0,
                         interactions=idm.PAPER_INTERACTION, dt=1e-7,
                         domain=((-0.01, -0.01, -0.001), (0.01, 0.01, 0.01)))
    sim.add_plane("base", point=(0, 0, 0), normal=(0, 0, 1), material=idm.PAPER_WALL)
    sim.step(20_000)
    size = np.array([2e-3, 2e-3, 2e-3])
    sigma, n = sim.bin_stress((0.0, 0.0, r), size)
    assert n == 1 and sigma.shape == (3, 3)
    expected = r * sim.masses[0] * 9.81 / size.prod()
    assert sigma[2, 2] == pytest.approx(expected, rel=1e-5)
    assert np.abs(sigma - np.diag([0, 0, sigma[2, 2]])).max() < 1e-9 * expected


def test_bin_size_must_be_positive():
    sim = idm.Simulation(positions=[[0.0, 0.0, 0.0]], radii=1e-3, density=2500.0,
                         interactions=idm.PAPER_INTERACTION, dt=1e-7, domain=((-0.01,) * 3, (0.01,) * 3))
    with pytest.raises(idm.ConfigError, match=r"size\[2\]"):
        sim.bin_stress((0, 0, 0), (1e-3, 1e-3, 0.0))
