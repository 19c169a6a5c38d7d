"""Head-on impact of two equal spheres with the linear limit of the contact law.

With k_p = k_e, Γ = 0 and k_cp = 0 the Pasha law is a plain linear spring (δ_p = δ_cp =
δ_fp = 0), so the only dissipation is the dashpot of SPEC §2.3, which is set from the
restitution coefficient e so that a linear spring–dashpot rebounds with exactly e.
Gravity is off; the spheres start 0.1 µm apart so that almost every step is spent in
contact.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from indentdem import Interaction

K = 1.0e6  # N/m
GAP = 1.0e-7  # m
SPEED = 0.1  # m/s, each sphere, towards the other


def _contact_duration(sim) -> float:
    """Duration of an undamped linear contact, π·sqrt(m*/k) [s] (an upper bound with damping)."""
    m = sim.masses
    m_eff = m[0] * m[1] / (m[0] + m[1])
    return math.pi * math.sqrt(m_eff / K)


def _collide(make_two_spheres, e: float, dt: float):
    """Run one head-on impact to completion; returns (simulation, v_rel before, v_rel after)
    as the normal (x) component of v_1 − v_0."""
    sim = make_two_spheres(Interaction(k_e=K, k_p=K, restitution=e), dt=dt, gap=GAP, speed=SPEED)
    v_before = sim.velocities
    approach_time = GAP / (2.0 * SPEED)
    sim.step(int(math.ceil((approach_time + 2.0 * _contact_duration(sim)) / dt)))
    assert sim.contact_count == 0, "the spheres must have separated"
    v_after = sim.velocities
    return sim, v_before[1, 0] - v_before[0, 0], v_after[1, 0] - v_after[0, 0]


@pytest.mark.parametrize("e", [0.3, 0.5, 0.9])
def test_measured_restitution_equals_the_set_coefficient(make_two_spheres, e):
    sim, before, after = _collide(make_two_spheres, e, dt=1.0e-9)
    assert before < 0 < after, "the spheres approach, then separate"
    measured = -after / before
    assert measured == pytest.approx(e, rel=0.01)
    # Head-on: the impulse is along the line of centres, momentum is conserved.
    v = sim.velocities
    np.testing.assert_allclose(v[0] + v[1], 0.0, atol=1e-12)
    np.testing.assert_allclose(v[:, 1:], 0.0, atol=1e-12)
    np.testing.assert_allclose(sim.angular_velocities, 0.0, atol=1e-9)


def test_undamped_elastic_impact_conserves_kinetic_energy(make_two_spheres):
    sim = make_two_spheres(Interaction(k_e=K, k_p=K, restitution=1.0), dt=1.0e-9, gap=GAP, speed=SPEED)
    ke_before = sim.kinetic_energy()
    assert ke_before == pytest.approx(2 * 0.5 * sim.masses[0] * SPEED**2, rel=1e-12)
    approach_time = GAP / (2.0 * SPEED)
    sim.step(int(math.ceil((approach_time + 2.0 * _contact_duration(sim)) / sim.dt)))
    assert sim.contact_count == 0
    v = sim.velocities
    assert v[0, 0] < 0 < v[1, 0], "the spheres bounced back"
    assert sim.kinetic_energy() == pytest.approx(ke_before, rel=1e-6)


def test_energy_error_of_an_elastic_impact_shrinks_with_the_time_step(make_two_spheres):
    """Velocity Verlet is second order: the energy error after an elastic impact must fall
    when the step does (at least in proportion to Δt; expected Δt²)."""
    errors = []
    for dt in (8.0e-9, 2.0e-9):
        sim, _, _ = _collide(make_two_spheres, 1.0, dt)
        ke0 = 2 * 0.5 * sim.masses[0] * SPEED**2
        errors.append(abs(sim.kinetic_energy() / ke0 - 1.0))
    assert errors[0] > 0.0, "a finite step must leave a measurable energy error"
    assert errors[1] < errors[0] / 4.0, f"errors {errors} for dt = 8 ns, 2 ns"
