"""Measurements of an indentation (SPEC §4): hardness, the stress invariants of the
dynamic bin, and the per-run statistics.

Stress sign: compression positive, as the paper's Eq 9 gives it.
"""

from __future__ import annotations

import math

import numpy as np


def projected_area(h: float, d: float) -> float:
    """Projected contact area A = π(d·h − h²) [m²] of a sphere of diameter ``d`` [m] at
    penetration ``h`` [m] (paper Eq 3)."""
    return math.pi * (d * h - h * h)


def hardness(force: float, h: float, d: float) -> float:
    """H = F/A [Pa] (paper Eq 2); NaN while h ≤ 0 (no projected area yet)."""
    if h <= 0.0:
        return math.nan
    return force / projected_area(h, d)


def principal_stresses(sigma: np.ndarray) -> tuple[float, float, float]:
    """Eigenvalues σ1 ≥ σ2 ≥ σ3 [Pa] of the symmetric part of a 3×3 stress tensor."""
    s = 0.5 * (np.asarray(sigma, dtype=float) + np.asarray(sigma, dtype=float).T)
    ev = np.linalg.eigvalsh(s)[::-1]
    return float(ev[0]), float(ev[1]), float(ev[2])


def hydrostatic(s1: float, s2: float, s3: float) -> float:
    """σ_hyd = (σ1 + σ2 + σ3)/3 [Pa] (paper Eq 10)."""
    return (s1 + s2 + s3) / 3.0


def deviatoric(s1: float, s2: float, s3: float) -> float:
    """τ_D = sqrt(((σ1−σ2)² + (σ1−σ3)² + (σ2−σ3)²)/6) [Pa] (paper Eq 11)."""
    return math.sqrt(((s1 - s2) ** 2 + (s1 - s3) ** 2 + (s2 - s3) ** 2) / 6.0)


def window_stats(h_over_r: np.ndarray, values: np.ndarray, lo: float, hi: float) -> tuple[float, float]:
    """Mean and sample standard deviation (ddof = 1) of ``values`` over the samples with
    lo ≤ h/r_i ≤ hi; NaN where the window holds too few samples."""
    h = np.asarray(h_over_r, dtype=float)
    v = np.asarray(values, dtype=float)
    # A tolerance of 1e-9 in h/r_i keeps a sample taken at the window's edge inside it.
    sel = v[(h >= lo - 1e-9) & (h <= hi + 1e-9) & np.isfinite(v)]
    mean = float(sel.mean()) if sel.size else math.nan
    std = float(sel.std(ddof=1)) if sel.size > 1 else math.nan
    return mean, std
