"""A run whose time step is far above the critical one stops with
:class:`indentdem.InstabilityError` naming the step, the particle and the likely cause
(the time step), and leaves the simulation readable."""

from __future__ import annotations

import re

import numpy as np
import pytest

import indentdem
from indentdem import Interaction, Simulation, WallMaterial

R = 0.5e-3
INTER = Interaction(k_e=1.0e6, k_p=1.0e5, restitution=0.5)
WALL = WallMaterial(stiffness=8.0e6, restitution=0.3)


def _bystanders_and_one_impact():
    """Particles 0–2 float far from everything; particle 3 is about to hit the base."""
    x = np.array([[-5e-3, 0, 5e-3], [0, 5e-3, 5e-3], [5e-3, 0, 5e-3], [0, 0, R + 1e-6]])
    v = np.zeros((4, 3))
    v[3, 2] = -0.5
    sim = Simulation(positions=x, radii=R, density=2500.0, interactions=INTER, dt=1.0e-7,
                     domain=((-0.01, -0.01, -0.001), (0.01, 0.01, 0.02)), velocities=v)
    sim.add_plane("base", point=(0, 0, 0), normal=(0, 0, 1), material=WALL)
    return sim


def _two_pairs():
    """Particles 1 and 3 collide head-on; 0 and 2 float apart."""
    x = np.array([[-6e-3, 0, 0], [0, 0, 0], [6e-3, 0, 0], [2 * R + 1e-6, 0, 0]])
    v = np.zeros((4, 3))
    v[1, 0], v[3, 0] = 0.5, -0.5
    return Simulation(positions=x, radii=R, density=2500.0, interactions=INTER, dt=1.0e-7,
                      domain=((-0.01,) * 3, (0.01,) * 3), velocities=v, gravity=(0, 0, 0))


@pytest.mark.parametrize("build, culprits", [(_bystanders_and_one_impact, {3}), (_two_pairs, {1, 3})],
                         ids=["particle_on_wall", "particle_pair"])
def test_fifty_times_the_critical_time_step_raises_instability_naming_step_particle_and_cause(build, culprits):
    sim = build()
    sim.dt = 50.0 * sim.critical_time_step()
    with pytest.raises(indentdem.InstabilityError) as exc:
        sim.step(10_000)
    assert not isinstance(exc.value, indentdem.ConfigError)
    assert isinstance(exc.value, indentdem.IndentdemError)
    msg = str(exc.value)
    assert sim.step_count < 10_000, "the run stopped at the blow-up"
    assert re.search(rf"\bstep {sim.step_count}\b", msg), msg
    named = {int(m) for m in re.findall(r"particle (\d+)", msg)}
    assert named and named <= culprits, msg
    assert "time step" in msg
    # ... and gives the offending step size, to the printed precision.
    values = [float(t) for t in re.findall(r"\bdt = ([-+0-9.eE]+)", msg)]
    assert values and values[0] == pytest.approx(sim.dt, rel=1e-3), msg


def test_simulation_stays_readable_after_an_instability(tmp_path):
    sim = _bystanders_and_one_impact()
    sim.dt = 50.0 * sim.critical_time_step()
    with pytest.raises(indentdem.InstabilityError):
        sim.step(10_000)
    steps = sim.step_count
    x, v, w = sim.positions, sim.velocities, sim.angular_velocities
    assert x.shape == v.shape == w.shape == (4, 3)
    # The bystanders are untouched and still free-falling; only particle 3 blew up.
    t = sim.time
    assert t == pytest.approx(steps * sim.dt, rel=1e-12)
    np.testing.assert_allclose(v[:3, 2], -9.81 * t, rtol=1e-9)
    np.testing.assert_allclose(x[:3, :2], [[-5e-3, 0], [0, 5e-3], [5e-3, 0]], atol=0)
    assert np.isfinite(sim.kinetic_energy())
    assert sim.forces.shape == (4, 3) and sim.radii.shape == (4,)
    assert sim.wall(0).name == "base"
    assert isinstance(sim.state_digest(), str) and len(sim.state_digest()) == 64
    assert isinstance(sim.contacts(), dict)
    # Reading does not change anything.
    np.testing.assert_array_equal(sim.positions, x)
    assert sim.step_count == steps


def test_contact_forces_of_a_failed_step_are_reported_unknown_not_stale():
    """A step that is to be followed by another does not keep the pair contact forces (a
    speed-up); if it fails, contacts() and bin_stress() say so instead of returning old ones."""
    ok = _two_pairs()
    ok.step(30)  # at the normal time step the pair is pressed together at the end
    c = ok.contacts()
    assert len(c["force_i"]) == 1 and np.all(np.isfinite(c["force_i"])) and np.any(c["force_i"] != 0)
    sig, _ = ok.bin_stress((0, 0, 0), (0.02, 0.02, 0.02))
    assert np.any(sig != 0)

    sim = _two_pairs()
    sim.dt = 50.0 * sim.critical_time_step()
    with pytest.raises(indentdem.InstabilityError):
        sim.step(10_000)
    assert sim.contact_count == 1
    for read in (sim.contacts, lambda: sim.bin_stress((0, 0, 0), (0.02, 0.02, 0.02))):
        with pytest.raises(indentdem.InstabilityError, match=rf"contact forces of step {sim.step_count} are unknown"):
            read()
