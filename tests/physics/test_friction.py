"""Sliding friction (SPEC §2.2): the tangential force is capped at μ(|f_n| + 2|f_cp|), with
f_n the elasto-plastic normal force (no damping) and f_cp the current pull-off force; a
sphere sliding on a plane wall obeys Coulomb's law.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from indentdem import Interaction, WallMaterial
from indentdem.contact import PashaNormal

G = 9.81
MU = 0.15
# The paper's particle–particle law (adhesive, Γ = 2 J/m²).
K_E, K_P, K_CP, GAMMA = 1.0e6, 1.0e5, 1.0e4, 2.0
LAW = PashaNormal(k_e=K_E, k_p=K_P, k_cp=K_CP, surface_energy=GAMMA)


def _elasto_plastic_force(delta: float, delta_max: float, radius: float) -> tuple[float, float]:
    """(f_n, f_cp) [N] of the Pasha law at overlap δ for a contact that has reached δ_max,
    from the lines of CONTACT-MODEL.md (branches 1–3)."""
    lines = LAW.lines(delta_max, radius_1=radius, radius_2=radius)
    if delta >= delta_max:
        f = lines["f_max"]
    elif delta >= lines["delta_cp"]:
        f = K_E * (delta - lines["delta_p"])
    elif delta >= lines["delta_fp"]:
        f = -lines["f_cp"] - K_E * (delta - lines["delta_cp"])
    else:
        f = 0.0
    return f, lines["f_cp"]


@pytest.mark.parametrize("restitution", [1.0, 0.5], ids=["undamped", "damped"])
def test_tangential_force_never_exceeds_the_adhesive_coulomb_limit(make_two_spheres, restitution):
    """Oblique impact of two adhesive spheres: every step, |f_t| ≤ μ(|f_n| + 2|f_cp|); the
    contact slides for part of the impact, so the limit is reached (with the 2|f_cp| term,
    which a limit of μ|f_n| alone would never reach)."""
    inter = Interaction(k_e=K_E, k_p=K_P, k_cp=K_CP, surface_energy=GAMMA, mu=MU, restitution=restitution)
    # Centres offset by one radius across the approach direction: a strongly oblique impact.
    sim = make_two_spheres(inter, dt=1.0e-8, gap=1.0e-7, speed=0.2, offset=0.5e-3)
    radius = float(sim.radii[0])
    ratios = []
    seen = False
    for _ in range(20000):
        sim.step(1)
        c = sim.contacts()
        if len(c["id_i"]) == 0:
            if seen:
                break
            continue
        seen = True
        x = sim.positions
        i, j = int(c["id_i"][0]), int(c["id_j"][0])
        d = x[i] - x[j]
        dist = float(np.linalg.norm(d))
        n = d / dist
        f = c["force_i"][0]
        f_normal = float(f @ n)
        f_t = np.linalg.norm(f - f_normal * n)
        f_n, f_cp = _elasto_plastic_force(2 * radius - dist, float(c["delta_max"][0]), radius)
        if restitution == 1.0:
            # No dashpot: the normal component is the elasto-plastic force itself.
            assert f_normal == pytest.approx(f_n, rel=1e-9, abs=1e-12)
        limit = MU * (abs(f_n) + 2.0 * abs(f_cp))
        assert f_t <= limit * (1.0 + 1e-9) + 1e-15, (
            f"step {sim.step_count}: |f_t| = {f_t:.6e} N > μ(|f_n| + 2|f_cp|) = {limit:.6e} N"
        )
        ratios.append(f_t / limit)
    assert seen and sim.contact_count == 0, "the spheres touched and separated again"
    ratios = np.array(ratios)
    assert len(ratios) > 100
    sliding = ratios > 1.0 - 1e-9
    assert sliding.sum() > 10, f"the contact never slid (max |f_t|/limit = {ratios.max():.6f})"
    assert not sliding.all(), "the contact also sticks for part of the impact"


def _sliding_sphere(make_sphere_on_plane, *, v0: float, mu: float, locked: bool):
    inter = Interaction(k_e=1.0e4, k_p=1.0e4)
    wall = WallMaterial(stiffness=8.0e4, mu=mu, restitution=0.5)
    radius = 0.5e-3
    mass = 2500.0 * 4.0 / 3.0 * math.pi * radius**3
    inertia = 0.4 * mass * radius**2
    sim, _ = make_sphere_on_plane(
        inter, wall, dt=1.0e-6, radius=radius, velocity=(v0, 0.0, 0.0),
        inertia=inertia * 1.0e9 if locked else None,
    )
    sim.dt = 0.2 * sim.critical_time_step()
    return sim


def test_sliding_block_stops_in_the_coulomb_distance(make_sphere_on_plane):
    """A sphere whose rotation is locked (a huge moment of inertia) slides on a plane with
    μ = 0.3 from v0 and stops after v0²/(2μg), in the time v0/(μg).

    It starts just touching the plane (δ = 0: walls refuse particles that penetrate them);
    its weight compresses the contact by only m·g/k ≈ 1 nm, and the dashpot of the wall
    (e = 0.5) damps that first settling at once."""
    v0, mu = 0.05, 0.3
    sim = _sliding_sphere(make_sphere_on_plane, v0=v0, mu=mu, locked=True)
    t_stop = v0 / (mu * G)
    # Half-way through, it is still sliding at the Coulomb deceleration.
    sim.step(int(round(0.5 * t_stop / sim.dt)))
    assert sim.velocities[0, 0] == pytest.approx(v0 - mu * G * sim.time, rel=0.02)
    sim.step(int(round(0.8 * t_stop / sim.dt)))
    v = sim.velocities[0]
    assert abs(v[0]) < 1e-3 * v0, f"still moving at {v[0]:.3e} m/s"
    distance = sim.positions[0, 0]
    assert distance == pytest.approx(v0**2 / (2.0 * mu * G), rel=0.02)
    assert abs(sim.angular_velocities[0, 1]) * 0.5e-3 < 1e-3 * v0, "rotation was locked"


def test_sliding_sphere_ends_rolling_without_slip_at_five_sevenths_of_v0(make_sphere_on_plane):
    """A solid sphere launched sliding without spin: friction slows it and spins it up until
    v = ω·R, at t = 2v0/(7μg); from then it rolls at 5/7·v0 (no rolling friction)."""
    v0, mu = 0.05, 0.3
    sim = _sliding_sphere(make_sphere_on_plane, v0=v0, mu=mu, locked=False)
    radius = float(sim.radii[0])
    t_slip = 2.0 * v0 / (7.0 * mu * G)
    sim.step(int(round(0.5 * t_slip / sim.dt)))
    v, w = sim.velocities[0, 0], sim.angular_velocities[0, 1]
    assert v == pytest.approx(v0 - mu * G * sim.time, rel=0.02), "sliding at the Coulomb deceleration"
    assert w * radius < 0.9 * v, "still slipping half-way through the sliding phase"
    sim.step(int(round(2.5 * t_slip / sim.dt)))
    v, w = sim.velocities[0, 0], sim.angular_velocities[0, 1]
    assert v == pytest.approx(5.0 / 7.0 * v0, rel=0.02)
    assert w * radius == pytest.approx(v, rel=0.01), "rolls without slipping: v = ω·R"
    # Rolling without slip and without rolling friction: the speed stays constant.
    sim.step(int(round(t_slip / sim.dt)))
    assert sim.velocities[0, 0] == pytest.approx(v, rel=1e-3)
