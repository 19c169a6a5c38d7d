"""Contact parameters and the paper's particles (SPEC §1; paper Tables 1–3).

All stiffnesses are in N/m, energies in J/m², diameters in m.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from indentdem.errors import ConfigError


@dataclass(frozen=True)
class Interaction:
    """Particle–particle interaction (Pasha 2014 normal law + friction + rolling + dashpot).

    Attributes:
        k_e: elastic unloading/reloading stiffness [N/m].
        k_p: plastic loading stiffness [N/m], 0 < k_p ≤ k_e.
        k_cp: plastic-adhesive stiffness [N/m], ≥ 0.
        surface_energy: interface energy Γ [J/m²], ≥ 0.
        mu: sliding friction coefficient [-].
        mu_r: rolling friction coefficient [-].
        restitution: coefficient of restitution e ∈ (0, 1]; 1 switches damping off.
        k_t: tangential stiffness [N/m]; defaults to k_e as in the paper.
    """

    k_e: float
    k_p: float
    k_cp: float = 0.0
    surface_energy: float = 0.0
    mu: float = 0.0
    mu_r: float = 0.0
    restitution: float = 1.0
    k_t: float | None = None

    def as_core(self, a: int, b: int) -> dict:
        d = dataclasses.asdict(self)
        d["k_t"] = self.k_e if self.k_t is None else self.k_t
        d.update(a=int(a), b=int(b))
        return {k: (float(v) if k not in ("a", "b") else v) for k, v in d.items()}


@dataclass(frozen=True)
class WallMaterial:
    """An elastic, non-adhesive wall (SPEC §2.5).

    Attributes:
        stiffness: wall stiffness k_wall [N/m], in series with the particle's.
        restitution: coefficient of restitution e ∈ (0, 1] of particle–wall impacts.
        mu: sliding friction coefficient [-].
        mu_r: rolling friction coefficient [-].
    """

    stiffness: float
    restitution: float = 1.0
    mu: float = 0.0
    mu_r: float = 0.0


@dataclass(frozen=True)
class SizeDistribution:
    """A discrete size distribution by number.

    Attributes:
        diameters: particle diameters [m].
        frequencies: number frequencies (any scale; normalised when used).
    """

    diameters: tuple[float, ...]
    frequencies: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.diameters) == 0 or len(self.diameters) != len(self.frequencies):
            raise ConfigError(
                f"invalid size distribution: {len(self.diameters)} diameters and "
                f"{len(self.frequencies)} frequencies; needs one frequency per diameter"
            )

    @property
    def fractions(self) -> np.ndarray:
        """Number fractions, summing to 1."""
        f = np.asarray(self.frequencies, dtype=float)
        return f / f.sum()

    @property
    def mean_diameter(self) -> float:
        """Number-mean diameter [m]."""
        return float(np.dot(self.fractions, self.diameters))

    @property
    def smallest_mass_per_density(self) -> float:
        """Volume of the smallest particle [m³]."""
        return math.pi / 6.0 * min(self.diameters) ** 3


#: The paper's particle–particle interaction (SPEC §1, paper Table 3).
PAPER_INTERACTION = Interaction(
    k_e=1.0e6, k_p=1.0e5, k_cp=1.0e4, surface_energy=2.0, mu=0.15, mu_r=0.01, restitution=0.5
)

#: The paper's walls: elastic, 8 MN/m, e = 0.3, frictionless (SPEC §1).
PAPER_WALL = WallMaterial(stiffness=8.0e6, restitution=0.3, mu=0.0, mu_r=0.0)

#: The paper's Table 1 (by number); the table governs over the text's d_min/d_max.
PAPER_SIZE_DISTRIBUTION = SizeDistribution(
    diameters=(0.724e-3, 0.814e-3, 0.896e-3, 1.000e-3, 1.104e-3, 1.188e-3, 1.278e-3),
    frequencies=(3.87, 11.31, 21.14, 27.92, 20.99, 11.02, 3.76),
)

#: Particle density of the paper [kg/m³].
PAPER_DENSITY = 2500.0
