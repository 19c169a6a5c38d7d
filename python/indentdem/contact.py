"""The contact model as a standalone object: replay overlap paths through the engine's
own normal law (Pasha et al. 2014; paper Fig 1, Eqs 4–6; docs/theory/contact-model.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from indentdem import _core


@dataclass(frozen=True)
class PashaNormal:
    """Linear elasto-plastic adhesive normal law.

    Attributes:
        k_e: elastic unloading/reloading stiffness [N/m].
        k_p: plastic loading stiffness [N/m], 0 < k_p ≤ k_e.
        k_cp: plastic-adhesive stiffness [N/m], ≥ 0.
        surface_energy: interface energy Γ [J/m²], ≥ 0.

    Every parameter is checked when the law is used; a violation raises
    :class:`indentdem.ConfigError` naming it.
    """

    k_e: float
    k_p: float
    k_cp: float = 0.0
    surface_energy: float = 0.0

    def _args(self, radius_1: float, radius_2: float) -> tuple:
        return (float(self.k_e), float(self.k_p), float(self.k_cp), float(self.surface_energy),
                float(radius_1), float(radius_2))

    def trace(self, overlaps, *, radius_1: float, radius_2: float = math.inf) -> np.ndarray:
        """Normal force [N] along a prescribed overlap path.

        Args:
            overlaps: (M,) float64 [m], the overlap δ at each point (δ < 0 is a gap).
            radius_1: radius of the first sphere [m].
            radius_2: radius of the second sphere [m]; ``math.inf`` for a flat surface.

        Returns:
            (M,) float64 [N], the elasto-plastic normal force (positive repulsive, no
            damping), starting with no contact record and applying the creation (δ ≥ 0)
            and deletion (δ < min(δ_fp, 0)) rules, exactly as the simulation does.
        """
        path = np.ascontiguousarray(overlaps, dtype=np.float64)
        if path.ndim != 1:
            raise _core.ConfigError(f"invalid overlaps: shape {path.shape}, must be one-dimensional (M,)")
        return _core.pasha_trace(*self._args(radius_1, radius_2), path)

    def lines(self, delta_max: float, *, radius_1: float, radius_2: float = math.inf) -> dict[str, float]:
        """The lines of Fig 1 for a contact that has reached ``delta_max`` [m]:
        ``f_ce, f_max, f_cp`` [N] and ``delta_p, delta_cp, delta_fp`` [m]."""
        return dict(_core.pasha_lines(*self._args(radius_1, radius_2), float(delta_max)))
