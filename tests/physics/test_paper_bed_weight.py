"""A bed of 2000 of the paper's particles, settled with the paper's own contact law and
stiffnesses (no softening) in its frictionless die, carries its whole weight on the base:
the die walls are frictionless, so at rest nothing else can hold the particles up. The
fast default test (test_bed_weight.py) checks the same claim on a softened bed."""

from __future__ import annotations

import numpy as np
import pytest

from indentdem.bench import build_bed


@pytest.mark.slow
def test_paper_bed_at_rest_puts_its_weight_on_the_base():
    sim = build_bed(2000, seed=3, log=lambda msg: None)
    weight = float(sim.masses.sum()) * 9.81
    # Average the base load over a few hundred steps of the bed at rest.
    loads = []
    for _ in range(20):
        sim.step(50)
        loads.append(-sim.wall(0).force[2])
    base = float(np.mean(loads))
    assert base == pytest.approx(weight, rel=0.01), f"base {base} N vs weight {weight} N"
    assert abs(sim.wall(1).force[2]) < 1e-12 * weight, "the frictionless die carries no vertical force"
