"""Reproducibility: results do not depend on the thread count, a checkpoint continues the
run bitwise, broken checkpoints are refused, and every array is in particle-id order
whatever order the engine keeps internally."""

from __future__ import annotations

import numpy as np
import pytest

import indentdem
from indentdem import Interaction, Simulation, WallMaterial

# Soft, adhesive, frictional contacts (every part of the law is exercised) and a wall
# stiffness 8× the particles' as in the paper.
INTER = Interaction(k_e=1.0e3, k_p=1.0e2, k_cp=10.0, surface_energy=0.02, mu=0.15, mu_r=0.01, restitution=0.5)
WALL = WallMaterial(stiffness=8.0e3, restitution=0.3, mu=0.1, mu_r=0.01)
N = 300
STEPS = 1200


def _agitated_column(make_column_in_die, threads: int, n: int = N, die_radius: float = 3.0e-3) -> Simulation:
    """Particles in a die with random initial velocities (seeded), a lid moving down:
    collisions, adhesive necks, sliding and rolling from the first steps."""
    sim, _, _ = make_column_in_die(n, die_radius, INTER, WALL, seed=11, zeta=0.5, threads=threads)
    rng = np.random.default_rng(5)
    sim.set_velocities(rng.normal(0.0, 0.1, (n, 3)), rng.normal(0.0, 100.0, (n, 3)))
    top = float(np.max(sim.positions[:, 2] + sim.radii))
    lid = sim.add_plane("lid", point=(0.0, 0.0, top + 1.0e-4), normal=(0.0, 0.0, -1.0), material=WALL)
    sim.set_wall_velocity(lid, (0.0, 0.0, -0.5))
    return sim


@pytest.mark.parametrize("n, die_radius", [(N, 3.0e-3), (2600, 6.0e-3)], ids=["300", "2600"])
def test_state_digest_is_identical_for_one_and_two_threads(make_column_in_die, n, die_radius):
    """300 particles, and 2600: enough that every parallel loop (which only splits its work
    above 256–1024 items) really runs on both threads."""
    digests = []
    for threads in (1, 2):
        sim = _agitated_column(make_column_in_die, threads, n, die_radius)
        assert sim.threads == threads
        start = sim.state_digest()
        sim.step(STEPS)
        assert sim.contact_count > 20 and sim.wall_contact_count > 10, "a run with many contacts"
        assert sim.wall(2).contacts > 0, "the moving lid is in play"
        assert sim.state_digest() != start
        digests.append(sim.state_digest())
    assert digests[0] == digests[1]


def test_state_digest_sees_a_one_ulp_change(make_column_in_die):
    """The digest must be able to tell two runs apart: nudge one velocity by one ulp."""
    a = _agitated_column(make_column_in_die, 2)
    b = _agitated_column(make_column_in_die, 2)
    assert a.state_digest() == b.state_digest()
    v = b.velocities
    v[17, 0] = np.nextafter(v[17, 0], np.inf)
    b.set_velocities(v)
    assert a.state_digest() != b.state_digest()


def test_checkpoint_round_trip_continues_the_run_bitwise(make_column_in_die, tmp_path):
    reference = _agitated_column(make_column_in_die, 2)
    reference.step(2 * STEPS)

    first = _agitated_column(make_column_in_die, 2)
    first.step(STEPS)
    assert first.contact_count > 20, "the checkpoint holds live contact histories"
    assert first.wall(2).contacts > 0
    path = tmp_path / "mid.ckpt"
    first.save_checkpoint(path)
    assert path.stat().st_size > 0
    assert not list(tmp_path.glob("*.tmp*")), "the temporary file was renamed away"

    resumed = Simulation.load(path, threads=1)
    assert resumed.state_digest() == first.state_digest()
    assert resumed.step_count == STEPS and resumed.time == first.time
    assert resumed.n_walls == 3 and resumed.wall(2).name == "lid"
    np.testing.assert_array_equal(resumed.wall(2).velocity, (0.0, 0.0, -0.5))
    resumed.step(STEPS)
    first.step(STEPS)
    assert resumed.state_digest() == reference.state_digest()
    assert first.state_digest() == reference.state_digest(), "saving does not disturb the run"
    np.testing.assert_array_equal(resumed.positions, reference.positions)
    np.testing.assert_array_equal(resumed.wall(0).force, reference.wall(0).force)


def _saved(tmp_path) -> bytes:
    sim = Simulation(positions=[[0.0, 0.0, 0.0], [3.0e-3, 0.0, 0.0]], radii=1.0e-3, density=2500.0,
                     interactions=INTER, dt=1.0e-6, domain=((-0.01,) * 3, (0.01,) * 3))
    sim.step(10)
    path = tmp_path / "good.ckpt"
    sim.save_checkpoint(path)
    Simulation.load(path)  # the intact file loads
    return path.read_bytes()


@pytest.mark.parametrize("keep", [0.0, 0.1, 0.5, 0.9, 0.999])
def test_truncated_checkpoint_is_refused(tmp_path, keep):
    data = _saved(tmp_path)
    bad = tmp_path / "truncated.ckpt"
    bad.write_bytes(data[: int(len(data) * keep)])
    with pytest.raises(indentdem.CheckpointError) as exc:
        Simulation.load(bad)
    assert "truncated.ckpt" in str(exc.value)


@pytest.mark.parametrize("kind", ["random", "text", "flipped"])
def test_garbage_checkpoint_is_refused(tmp_path, kind):
    data = _saved(tmp_path)
    if kind == "random":
        content = np.random.default_rng(0).bytes(len(data))
    elif kind == "text":
        content = b"this is not a checkpoint\n" * 20
    else:  # the header intact, the body scrambled
        body = bytearray(data)
        for k in range(len(body) // 2, len(body), 7):
            body[k] ^= 0xFF
        content = bytes(body)
    bad = tmp_path / "garbage.ckpt"
    bad.write_bytes(content)
    with pytest.raises(indentdem.CheckpointError) as exc:
        Simulation.load(bad)
    assert "garbage.ckpt" in str(exc.value)


def test_missing_checkpoint_is_refused(tmp_path):
    with pytest.raises(indentdem.CheckpointError) as exc:
        Simulation.load(tmp_path / "nowhere.ckpt")
    assert "nowhere.ckpt" in str(exc.value)


def test_rows_stay_in_id_order_while_the_engine_resorts_particles():
    """64 free-falling particles, far apart, with ids assigned in a shuffled order and a
    tiny skin, so the neighbour list is rebuilt (and the particles spatially re-sorted)
    every few steps. Row k of every array must still be particle k: its position follows
    x0 + v0·t + ½·g·t² (exact for Verlet under a constant force), its radius and mass stay
    its own."""
    rng = np.random.default_rng(3)
    grid = np.stack(np.meshgrid(*[np.arange(4) * 5.0e-3] * 3, indexing="ij"), -1).reshape(-1, 3)
    order = rng.permutation(len(grid))
    x0 = grid[order]
    v0 = rng.uniform(-0.05, 0.05, x0.shape)
    radii = rng.uniform(0.3e-3, 0.5e-3, len(x0))
    masses = rng.uniform(1.0e-7, 1.0e-6, len(x0))
    g = np.array([0.0, 0.0, -9.81])
    sim = Simulation(positions=x0, radii=radii, masses=masses, interactions=INTER, dt=1.0e-5,
                     domain=((-0.03,) * 3, (0.05,) * 3), velocities=v0, skin=2.0e-5, sort_every=1)
    np.testing.assert_array_equal(sim.positions, x0)
    sim.reset_counters()
    for _ in range(10):
        sim.step(100)
        t = sim.time
        np.testing.assert_allclose(sim.positions, x0 + v0 * t + 0.5 * g * t**2, rtol=0, atol=1e-12)
        np.testing.assert_allclose(sim.velocities, v0 + g * t, rtol=0, atol=1e-12)
    assert sim.counters()["neighbor_s"] > 0.0, "the neighbour list was rebuilt (and re-sorted)"
    assert sim.contact_count == 0
    np.testing.assert_array_equal(sim.radii, radii)
    np.testing.assert_array_equal(sim.masses, masses)


def test_contact_ids_and_forces_follow_the_particles_not_the_storage_order():
    """Two pairs in contact at opposite ends of the box, given with interleaved ids: each
    contact record names its own pair, and the force on each particle is the contact force
    that record reports (Newton's third law between the two)."""
    r = 0.5e-3
    x = np.array([[0.0, 0.0, 0.0], [9.0e-3, 0.0, 0.0], [2 * r + 1e-7, 0.0, 0.0], [9.0e-3, 2 * r + 1e-7, 0.0]])
    v = np.array([[0.05, 0, 0], [0, 0.05, 0], [-0.05, 0, 0], [0, -0.05, 0]])
    sim = Simulation(positions=x, radii=r, density=2500.0, interactions=Interaction(k_e=1e6, k_p=1e6),
                     dt=1.0e-8, domain=((-0.01,) * 3, (0.02,) * 3), velocities=v, gravity=(0, 0, 0))
    sim.step(200)
    c = sim.contacts()
    pairs = {tuple(sorted((int(i), int(j)))) for i, j in zip(c["id_i"], c["id_j"])}
    assert pairs == {(0, 2), (1, 3)}
    f = sim.forces
    for i, j, fi in zip(c["id_i"], c["id_j"], c["force_i"]):
        np.testing.assert_allclose(f[i], fi, rtol=1e-12)
        np.testing.assert_allclose(f[j], -fi, rtol=1e-12)
    assert f[0, 0] < 0 < f[2, 0] and f[1, 1] < 0 < f[3, 1], "each pair pushes itself apart"


def test_mean_wall_force_is_the_mean_of_the_force_after_each_step(make_column_in_die):
    """The engine's average of a wall's load (the bed summary's base force) is, bit for bit,
    the mean of the force read after each single step, in step order; and it leaves the
    same state as stepping, on 1 and 2 threads, whole or in chunks."""
    steps = 150
    ref = _agitated_column(make_column_in_die, 1)
    forces = []
    for _ in range(steps):
        ref.step(1)
        forces.append(ref.wall(2).force)  # the moving lid
    total = np.zeros(3)
    for f in forces:
        total = total + f
    expected = total / steps
    assert np.all(expected != 0.0) and ref.wall(2).contacts > 0, "the lid is loaded"
    for threads, chunk in ((1, 500), (2, 500), (2, 7)):
        sim = _agitated_column(make_column_in_die, threads)
        mean = sim.mean_wall_force(2, steps, chunk=chunk)
        assert mean.tobytes() == expected.tobytes(), (threads, chunk, mean, expected)
        assert sim.state_digest() == ref.state_digest() and sim.step_count == ref.step_count
    with pytest.raises(indentdem.ConfigError, match="steps = 0"):
        ref.mean_wall_force(2, 0)
    with pytest.raises(Exception, match="wall"):
        ref.mean_wall_force(9, 10)
