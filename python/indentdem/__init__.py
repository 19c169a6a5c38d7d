"""indentdem: a DEM engine and virtual ball-indentation tester for cohesive powders.

The engine (Rust, ``indentdem._core``) implements the elasto-plastic adhesive contact
model of Pasha et al. (2014) as used by Pasha, Hare, Hassanpour & Ghadiri (2015).
Units are SI everywhere (m, kg, s, N, Pa).

Public API:

- :class:`Simulation` — build particles and walls from numpy arrays, step, read state,
  checkpoint, digest;
- :class:`Interaction`, :class:`WallMaterial` — contact parameters;
- :mod:`indentdem.contact` — :class:`~indentdem.contact.PashaNormal` and its ``trace``;
- :func:`time_step` — Δt = ζ·sqrt(m*/k*) (paper Eqs 12–15);
- the exception classes in :mod:`indentdem.errors`.
"""

from indentdem import contact
from indentdem.errors import (
    CheckpointError,
    ConfigError,
    IndentdemError,
    InstabilityError,
    OverlapError,
)
from indentdem.materials import (
    PAPER_INTERACTION,
    PAPER_SIZE_DISTRIBUTION,
    PAPER_WALL,
    Interaction,
    SizeDistribution,
    WallMaterial,
)
from indentdem.simulation import Simulation, WallState, time_step

__version__ = "0.1.0"

__all__ = [
    "CheckpointError",
    "ConfigError",
    "IndentdemError",
    "InstabilityError",
    "Interaction",
    "OverlapError",
    "PAPER_INTERACTION",
    "PAPER_SIZE_DISTRIBUTION",
    "PAPER_WALL",
    "Simulation",
    "SizeDistribution",
    "WallMaterial",
    "WallState",
    "contact",
    "time_step",
]
