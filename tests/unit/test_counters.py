"""The stage counters report what the engine did (used by the benchmark and the live
progress display)."""

from __future__ import annotations

import numpy as np

from indentdem import Interaction, Simulation


def test_counters_count_the_steps_and_the_neighbour_list_rebuilds():
    """One sphere moving 5 µm per step with a skin of 20 µm: the list is rebuilt as soon as it
    has moved more than half the skin (10 µm) since the last build, i.e. every 2 or 3 steps
    (2 steps are 10 µm up to round-off), so between 1000/3 and 1000/2 rebuilds."""
    sim = Simulation(positions=[[0.0, 0.0, 0.0], [0.02, 0.0, 0.0]], radii=0.5e-3, density=2500.0,
                     interactions=Interaction(k_e=1.0e3, k_p=1.0e2), dt=1.0e-5,
                     domain=((-0.03,) * 3, (0.03,) * 3), velocities=[[0.5, 0.0, 0.0], [0.0, 0.0, 0.0]],
                     gravity=(0.0, 0.0, 0.0), skin=2.0e-5)
    sim.reset_counters()
    sim.step(1000)
    c = sim.counters()
    assert c["steps"] == 1000
    assert np.isclose(sim.positions[0, 0], 5.0e-3)
    assert c["neighbor_s"] > 0.0
    assert 1000 // 3 <= c["rebuilds"] <= 500, f"rebuilds = {c['rebuilds']}"
    sim.reset_counters()
    assert sim.counters()["steps"] == 0 and sim.counters()["rebuilds"] == 0
