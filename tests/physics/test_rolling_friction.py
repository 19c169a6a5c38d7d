"""Rolling friction (SPEC §2.4): a constant torque τ_r = −μ_r·|f_n|·R·ω̂_rel that may never
reverse the relative rotation within one step.

For a solid sphere (I = 2/5·m·R²) rolling without slip on a plane, the torque μ_r·m·g·R
decelerates it at a = μ_r·m·g·R / (R·(m + I/R²)) = (5/7)·μ_r·g until it stops.
"""

from __future__ import annotations

import numpy as np
import pytest

from indentdem import Interaction, WallMaterial

G = 9.81
RADIUS = 0.5e-3


def _sphere(make_sphere_on_plane, mu_r: float, *, velocity=(0.0, 0.0, 0.0), angular_velocity=(0.0, 0.0, 0.0)):
    inter = Interaction(k_e=1.0e4, k_p=1.0e4)
    wall = WallMaterial(stiffness=8.0e4, mu=0.5, mu_r=mu_r, restitution=0.5)
    sim, _ = make_sphere_on_plane(
        inter, wall, dt=1.0e-6, radius=RADIUS, velocity=velocity, angular_velocity=angular_velocity
    )
    sim.dt = 0.2 * sim.critical_time_step()
    return sim


def _sample(sim, until: float, every: int = 10):
    t, v, w = [], [], []
    while sim.time < until:
        sim.step(every)
        t.append(sim.time)
        v.append(sim.velocities[0].copy())
        w.append(sim.angular_velocities[0].copy())
    return np.array(t), np.array(v), np.array(w)


@pytest.mark.parametrize("mu_r", [0.05, 0.1])
def test_rolling_sphere_decelerates_at_five_sevenths_mu_r_g_and_stops_without_rolling_back(
    make_sphere_on_plane, mu_r
):
    v0 = 0.02
    sim = _sphere(make_sphere_on_plane, mu_r, velocity=(v0, 0.0, 0.0), angular_velocity=(0.0, v0 / RADIUS, 0.0))
    a = 5.0 / 7.0 * mu_r * G
    t_stop = v0 / a
    t, v, w = _sample(sim, 1.5 * t_stop)
    vx, wy = v[:, 0], w[:, 1]

    # Deceleration: a straight line v(t) = v0 − a·t over the rolling phase.
    rolling = (t > 0.05 * t_stop) & (t < 0.9 * t_stop)
    slope, intercept = np.polyfit(t[rolling], vx[rolling], 1)
    assert -slope == pytest.approx(a, rel=0.02)
    assert intercept == pytest.approx(v0, rel=0.01)
    # It rolls without slipping the whole time (static friction is enough: 5/7·μ_r < μ).
    np.testing.assert_allclose(wy[rolling] * RADIUS, vx[rolling], rtol=1e-3)

    # The angular velocity never reverses while it rolls, and it stops when predicted.
    stopped = np.flatnonzero(wy <= 1e-3 * v0 / RADIUS)
    assert stopped.size > 0, "the sphere never stopped"
    k = stopped[0]
    assert np.all(wy[:k] > 0.0)
    assert t[k] == pytest.approx(t_stop, rel=0.03)
    # Once stopped it stays stopped: no rolling back under the constant torque (what is
    # left is the elastic recoil of the tangential spring, orders of magnitude smaller).
    assert np.max(np.abs(wy[k:])) * RADIUS < 1e-3 * v0
    assert np.max(np.abs(vx[k:])) < 1e-3 * v0


def test_rolling_torque_stops_a_spin_without_reversing_it(make_sphere_on_plane):
    """A sphere spinning about the plane's normal (no tangential motion at the contact, so
    only the rolling torque acts) spins down at μ_r·m·g·R / I = (5/2)·μ_r·g/R, reaches
    exactly zero and never turns the other way (the torque is capped in the last step)."""
    mu_r, w0 = 0.05, 40.0
    sim = _sphere(make_sphere_on_plane, mu_r, angular_velocity=(0.0, 0.0, w0))
    alpha = 2.5 * mu_r * G / RADIUS
    t_stop = w0 / alpha
    t, _, w = _sample(sim, 1.3 * t_stop, every=3)
    wz = w[:, 2]
    spinning = t < 0.9 * t_stop
    slope, _ = np.polyfit(t[spinning], wz[spinning], 1)
    assert -slope == pytest.approx(alpha, rel=0.02)
    assert np.all(wz >= 0.0), f"the spin reversed: min ω_z = {wz.min():.3e} rad/s"
    assert abs(wz[-1]) <= 1e-12 * w0, "a stopped sphere stays stopped"
    k = np.flatnonzero(wz <= 1e-9 * w0)[0]
    assert t[k] == pytest.approx(t_stop, rel=0.01)
