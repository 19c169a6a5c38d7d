"""A bed settled in a frictionless die: the base carries the whole weight."""

from __future__ import annotations

import numpy as np
import pytest

from indentdem import Interaction, WallMaterial

G = 9.81
# Softened contact law (see the test docstring); friction, rolling friction and
# restitution as in the paper.
SOFT = Interaction(k_e=1.0e3, k_p=1.0e2, k_cp=1.0, surface_energy=0.002, mu=0.15, mu_r=0.01, restitution=0.5)
SOFT_WALL = WallMaterial(stiffness=8.0e3, restitution=0.3, mu=0.0, mu_r=0.0)
STIFF = Interaction(k_e=1.0e4, k_p=1.0e3, k_cp=10.0, surface_energy=0.02, mu=0.15, mu_r=0.01, restitution=0.5)
STIFF_WALL = WallMaterial(stiffness=8.0e4, restitution=0.3, mu=0.0, mu_r=0.0)

KE_AT_REST = 1.0e-12  # J per particle: a typical speed of ~1 mm/s, m·g·d ≈ 1e-8 J


def _settle_and_weigh(make_column_in_die, n, die_radius, inter, wall, zeta, max_time):
    sim, base, die = make_column_in_die(n, die_radius, inter, wall, seed=3, zeta=zeta)
    weight = float(sim.masses.sum()) * G
    initial_top = float(np.max(sim.positions[:, 2] + sim.radii))
    chunk = max(1, int(round(1.0e-3 / sim.dt)))
    while sim.kinetic_energy() / n > KE_AT_REST or sim.time < 0.05:
        assert sim.time < max_time, (
            f"the bed is not at rest after {sim.time:.3f} s "
            f"(kinetic energy {sim.kinetic_energy() / n:.3e} J per particle)"
        )
        sim.step(chunk)
    # At rest: average the base load over a short window (1 ms, 10 samples).
    loads, die_z = [], []
    for _ in range(10):
        sim.step(max(1, chunk // 10))
        loads.append(-sim.wall(base).force[2])
        die_z.append(sim.wall(die).force[2])
    assert sim.wall(base).contacts > 0 and sim.contact_count > n, "a packed bed on the base"
    top = float(np.max(sim.positions[:, 2] + sim.radii))
    assert top < 0.8 * initial_top, f"the column compacted (top {initial_top:.4f} m -> {top:.4f} m)"
    return weight, np.array(loads), np.array(die_z)


def test_base_of_a_frictionless_die_carries_the_whole_weight_of_a_settled_bed(make_column_in_die):
    """1500 particles of the paper's sizes fall and settle under gravity in a die whose
    cylinder is frictionless (μ = 0); at rest, the vertical force on the base equals
    Σ m·g within 1 %, and the die carries no vertical load at all.

    The contact stiffnesses are softened 1000× from the paper's (k_e = 1 kN/m, k_p = 0.1
    kN/m, k_wall = 8 kN/m, Γ = 0.002 J/m²) so that the larger time step settles the bed in
    a few seconds. That cannot change the claim: it is the force balance of the whole bed
    at rest (a frictionless cylinder can only push horizontally, so only the base can hold
    the bed up), which involves no stiffness; softening only changes the overlaps (a few
    per mille of a diameter here, 3 % at most) and how fast the bed comes to rest. The step is ζ = 1
    (the paper's settling ζ) of sqrt(m*/k*) computed with k_wall, the largest stiffness.
    """
    weight, loads, die_z = _settle_and_weigh(make_column_in_die, 1500, 8.0e-3, SOFT, SOFT_WALL, 1.0, 0.6)
    assert loads.mean() == pytest.approx(weight, rel=0.01)
    assert np.all(np.abs(die_z) <= 1e-12 * weight), "a frictionless die wall carries no vertical force"


@pytest.mark.slow
def test_base_carries_the_whole_weight_with_stiffer_contacts(make_column_in_die):
    """The same claim with 10× stiffer contacts (k_e = 10 kN/m, k_wall = 80 kN/m), 2000
    particles and ζ = 0.5: the balance does not depend on the stiffness."""
    weight, loads, die_z = _settle_and_weigh(make_column_in_die, 2000, 8.0e-3, STIFF, STIFF_WALL, 0.5, 1.0)
    assert loads.mean() == pytest.approx(weight, rel=0.01)
    assert np.all(np.abs(die_z) <= 1e-12 * weight)
