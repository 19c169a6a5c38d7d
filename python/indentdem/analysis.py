"""Analysis of a study (SPEC §4 "Per study"): the quasi-static plateau, the rate threshold
γ*_c from a plateau joined to a power law, and the paper's findings checked one by one.

Input: the rows of a study's ``summary.csv`` (:data:`indentdem.study.SUMMARY_COLUMNS`) as
dicts of floats. The runs at the sweep's ζ form the γ* sweep (paper Figs 5–6); the runs at
the time-step study's γ* (the one γ* of the runs at any other ζ) form the ζ study (Fig 7).

Stresses are in Pa, γ* and ζ are dimensionless. numpy only (the fit is done here).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import permutations

import numpy as np

N_STD = 2.0
"""Agreement band: two values "agree within the fluctuations" when they differ by at most
``N_STD`` standard deviations; a rise is "significant" when it exceeds ``N_STD`` of them."""

GAMMA_FLUCTUATION = 0.5
"""γ* from which the paper sees the fluctuations grow; also the least γ*_c accepted as
"constant up to γ* ≈ 1" (the paper's "about unity", with fluctuations from 0.5)."""

GAMMA_QUASI_STATIC = 1.0
"""γ* below which the paper's quasi-static regime lies (the plateau is the mean below it)."""

QUANTITIES = (("H", "H"), ("sigma_hyd", "σ_hyd"), ("tau_D", "τ_D"))
"""(summary column prefix, printed name) of the three stresses, in the paper's order."""


# ---------------------------------------------------------------------------- plateau

def plateau(gamma_star: Sequence[float], values: Sequence[float],
            below: float = GAMMA_QUASI_STATIC) -> tuple[float, float, int]:
    """Quasi-static plateau: (mean, sample std with ddof=1, count) of the run means
    ``values`` whose γ* < ``below``. Std is NaN for fewer than 2 runs, mean too for none."""
    g, v = np.asarray(gamma_star, float), np.asarray(values, float)
    sel = v[g < below]
    n = int(sel.size)
    mean = float(sel.mean()) if n else math.nan
    std = float(sel.std(ddof=1)) if n > 1 else math.nan
    return mean, std, n


def ratio(a_means: Sequence[float], b_means: Sequence[float]) -> np.ndarray:
    """Element-wise ratio a/b of two series of run means (e.g. H/σ_hyd)."""
    return np.asarray(a_means, float) / np.asarray(b_means, float)


# ---------------------------------------------------------------------------- threshold fit

@dataclass(frozen=True)
class ThresholdFit:
    """Plateau joined to a power law, f(γ*) = P for γ* ≤ γ_c, P·(γ*/γ_c)^n above.

    ``gamma_c`` is NaN (and ``n`` 0, ``plateau_Pa`` the geometric mean) when no threshold is
    found: the best fit has no rise (n ≤ 0) or the rise does not beat a constant by the AICc
    (see :func:`fit_threshold`). Uncertainties: standard errors (``*_se``, sample std of the
    bootstrap replicates) and 68 % percentile intervals (``*_ci68``, 16th–84th percentiles)
    from ``n_boot`` residual-bootstrap refits, of which ``n_boot_ok`` found a threshold (only
    those count). ``rss_log``: residual sum of squares of ln f (dimensionless)."""

    plateau_Pa: float
    gamma_c: float
    n: float
    plateau_se_Pa: float
    gamma_c_se: float
    n_se: float
    plateau_ci68_Pa: tuple[float, float]
    gamma_c_ci68: tuple[float, float]
    n_ci68: tuple[float, float]
    n_boot: int
    n_boot_ok: int
    rss_log: float

    @property
    def has_threshold(self) -> bool:
        """Whether a threshold (a rise with n > 0) was found."""
        return math.isfinite(self.gamma_c)


_GRID = 201  # γ_c grid points (log-spaced) of the first scan
_REFINE = (41, 41, 41, 41)  # points of each finer local scan (±1 spacing around the best)


def _hinge(x: np.ndarray, y: np.ndarray, c: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form least squares of y = a + n·max(x − c, 0), batched: y (B, m) data sets,
    c (B, G) hinges per data set. n ≥ 0 is enforced (where the free n would be ≤ 0 the fit is
    the constant a = mean y). Returns a, n, rss, each (B, G)."""
    z = np.maximum(x[None, None, :] - c[:, :, None], 0.0)
    zm, ym = z.mean(axis=2), y.mean(axis=1)
    dz, dy = z - zm[:, :, None], (y - ym[:, None])[:, None, :]
    szz, szy, syy = (dz * dz).sum(axis=2), (dz * dy).sum(axis=2), (dy * dy).sum(axis=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.where((szz > 0) & (szy > 0), szy / szz, 0.0)
    return ym[:, None] - n * zm, n, np.maximum(syy - n * szy, 0.0)


def _fit_log(x: np.ndarray, y: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, ...]:
    """Best hinge for each row of y (B, m) with c in [lo, hi]: a grid scan, then finer local
    scans between the grid neighbours of the best point (each shrinks the step 20-fold, to
    ~1e-7 in ln γ_c overall). Returns a, n, c, rss (each (B,)); c = NaN where no threshold."""
    i = np.arange(y.shape[0])
    c = np.broadcast_to(np.linspace(lo, hi, _GRID), (i.size, _GRID))
    step = (hi - lo) / (_GRID - 1)
    a, n, rss = _hinge(x, y, c)
    k = np.argmin(rss, axis=1)
    for pts in _REFINE:
        c = np.clip(c[i, k][:, None] + np.linspace(-step, step, pts)[None, :], lo, hi)
        step *= 2.0 / (pts - 1)
        a, n, rss = _hinge(x, y, c)
        k = np.argmin(rss, axis=1)
    best, a, n, rss = c[i, k], a[i, k], n[i, k], rss[i, k]
    rss_const = ((y - y.mean(axis=1, keepdims=True)) ** 2).sum(axis=1)
    none = ~(n > 0) | ~_beats_constant(x.size, rss, rss_const)
    return (np.where(none, y.mean(axis=1), a), np.where(none, 0.0, n), np.where(none, np.nan, best),
            np.where(none, rss_const, rss))


def _beats_constant(m: int, rss_hinge: np.ndarray, rss_const: np.ndarray) -> np.ndarray:
    """Model choice: the hinge (3 parameters: P, γ_c, n) is kept only where its corrected
    Akaike criterion AICc = m·ln(RSS/m) + 2k + 2k(k+1)/(m−k−1) is below the constant's (k=1);
    never for m ≤ 4 points. An exact fit (RSS = 0) of data that are not constant always wins."""
    if m <= 4:
        return np.zeros_like(rss_hinge, dtype=bool)

    def aicc(rss: np.ndarray, k: int) -> np.ndarray:
        with np.errstate(divide="ignore"):
            return m * np.log(rss / m) + 2 * k + 2 * k * (k + 1) / (m - k - 1)
    return (rss_const > 0) & (aicc(rss_hinge, 3) < aicc(rss_const, 1))


def fit_threshold(gamma_star: Sequence[float], values: Sequence[float], *, n_boot: int = 1000,
                  seed: int = 0) -> ThresholdFit:
    """Fit f(γ*) = P (γ* ≤ γ_c), P·(γ*/γ_c)^n (γ* > γ_c), continuous, n > 0, to run means.

    Least squares in log space (x = ln γ*, y = ln f, so multiplicative noise is uniform):
    for a given c = ln γ_c the model y = ln P + n·max(x − c, 0) is linear and solved in closed
    form; c is scanned on a fine grid between the 2nd smallest and 2nd largest distinct γ*
    (so each branch holds at least two points) and refined by finer local scans around the
    best point; the least residual sum of squares wins. No threshold (γ_c = NaN, n = 0, P the
    geometric mean) when the best n ≤ 0 or the hinge does not beat a constant by the AICc
    (:func:`_beats_constant`).

    Uncertainty: bootstrap by resampling residuals (keeps the γ* design, which cases would
    not: a resample may lose every point above the threshold): y* = ŷ + r*, r* drawn with
    replacement from the residuals scaled by sqrt(m/(m−3)) for the 3 fitted parameters,
    with ``np.random.default_rng(seed)``; each y* is refitted the same way.
    """
    g, v = np.asarray(gamma_star, float), np.asarray(values, float)
    if g.shape != v.shape or g.ndim != 1:
        raise ValueError("gamma_star and values must be 1-D and of equal length")
    if np.any(g <= 0) or np.any(v <= 0) or not (np.all(np.isfinite(g)) and np.all(np.isfinite(v))):
        raise ValueError("gamma_star and values must be finite and positive (fitted in log space)")
    xs = np.unique(np.log(g))
    if xs.size < 3:
        raise ValueError("need at least 3 distinct γ* to fit a threshold")
    x, y, lo, hi = np.log(g), np.log(v), float(xs[1]), float(xs[-2])
    a, n, c, rss = (float(t[0]) for t in _fit_log(x, y[None, :], lo, hi))
    nan2 = (math.nan, math.nan)
    if not math.isfinite(c):
        return ThresholdFit(math.exp(a), math.nan, 0.0, math.nan, math.nan, math.nan, nan2, nan2, nan2,
                            n_boot, 0, rss)
    yhat = a + n * np.maximum(x - c, 0.0)
    m = x.size
    res = (y - yhat) * math.sqrt(m / (m - 3))
    rng = np.random.default_rng(seed)
    ystar = yhat[None, :] + rng.choice(res, size=(n_boot, m), replace=True)
    reps = []
    for chunk in range(0, n_boot, 250):  # bounded memory: 250 × grid × m per batch
        ab, nb, cb, _ = _fit_log(x, ystar[chunk:chunk + 250], lo, hi)
        ok = np.isfinite(cb)
        reps.append(np.column_stack([np.exp(ab[ok]), np.exp(cb[ok]), nb[ok]]))
    arr = np.concatenate(reps) if reps else np.empty((0, 3))

    def se(j: int) -> float:
        return float(arr[:, j].std(ddof=1)) if len(arr) > 1 else math.nan

    def ci(j: int) -> tuple[float, float]:
        return (float(np.percentile(arr[:, j], 16)), float(np.percentile(arr[:, j], 84))) if len(arr) else nan2

    return ThresholdFit(math.exp(a), math.exp(c), n, se(0), se(1), se(2), ci(0), ci(1), ci(2),
                        n_boot, len(arr), rss)


# ---------------------------------------------------------------------------- findings

@dataclass
class Finding:
    """One claim of the paper, and whether this study reproduces it (None: not decidable
    from these runs), with the numbers that decided it."""

    name: str
    claim: str
    reproduced: bool | None
    evidence: str


def _col(rows: Sequence[dict], key: str) -> np.ndarray:
    return np.array([float(r[key]) for r in rows])


def _g(x: float) -> str:
    return f"{x:.4g}"


def _constant(sweep: Sequence[dict], fits: dict) -> Finding:
    """Rule: for each of H, σ_hyd, τ_D, every run with γ* < GAMMA_QUASI_STATIC lies within
    N_STD of its own std of the plateau mean, and the fitted γ_c ≥ GAMMA_FLUCTUATION (0.5,
    not 1: the paper's "about unity"), or no threshold at all (flat over the whole sweep).
    None with fewer than 2 runs below 1, or when the scatter passes but a fit was impossible."""
    claim = "stresses almost constant up to γ* ≈ 1"
    g = _col(sweep, "gamma_star")
    sel = g < GAMMA_QUASI_STATIC
    if np.count_nonzero(sel) < 2:
        return Finding("constant_up_to_1", claim, None, "fewer than 2 runs with γ* < 1")
    scatter_ok, gc_ok, parts = True, True, []
    for key, name in QUANTITIES:
        mean, std = _col(sweep, f"{key}_mean_Pa"), _col(sweep, f"{key}_std_Pa")
        p, ps, pn = plateau(g, mean)
        dev = float((np.abs(mean[sel] - p) / std[sel]).max())
        scatter_ok &= dev <= N_STD
        fit = fits[key]
        if fit is None:
            gc_ok, gc = None if gc_ok is not False else False, "γ_c not fitted"
        elif not fit.has_threshold:
            gc = "no threshold (flat)"
        else:
            gc_ok = gc_ok if fit.gamma_c >= GAMMA_FLUCTUATION else False
            gc = f"γ_c = {_g(fit.gamma_c)} ± {_g(fit.gamma_c_se)}"
        parts.append(f"{name}: plateau {_g(p)} ± {_g(ps)} Pa ({pn} runs), max |run − plateau| = "
                     f"{_g(dev)} own std (limit {N_STD:g}); {gc} (limit ≥ {GAMMA_FLUCTUATION:g})")
    ok = False if not scatter_ok or gc_ok is False else gc_ok
    return Finding("constant_up_to_1", claim, ok, "; ".join(parts))


def _fluctuations(sweep: Sequence[dict]) -> Finding:
    """Rule: for each of H, σ_hyd, τ_D, the mean relative std (std/mean) of the runs with
    γ* ≥ GAMMA_FLUCTUATION exceeds that of the runs below. None if either group is empty."""
    claim = "fluctuations begin to increase from γ* ≈ 0.5"
    g = _col(sweep, "gamma_star")
    hi = g >= GAMMA_FLUCTUATION
    if hi.all() or not hi.any():
        return Finding("fluctuations_from_0.5", claim, None, "no runs on one side of γ* = 0.5")
    ok, parts = True, []
    for key, name in QUANTITIES:
        rel = _col(sweep, f"{key}_std_Pa") / _col(sweep, f"{key}_mean_Pa")
        lo_m, hi_m = float(rel[~hi].mean()), float(rel[hi].mean())
        ok &= hi_m > lo_m
        parts.append(f"{name}: std/mean {_g(lo_m)} (γ* < {GAMMA_FLUCTUATION:g}) vs {_g(hi_m)} (≥)")
    return Finding("fluctuations_from_0.5", claim, ok, "; ".join(parts))


def _rise(sweep: Sequence[dict]) -> Finding:
    """Rule: at the sweep's largest γ* (> GAMMA_QUASI_STATIC), each of H, σ_hyd, τ_D exceeds
    its plateau by more than N_STD plateau stds, and H's value/plateau is the largest of the
    three. None without a run above 1 or with fewer than 2 plateau runs."""
    claim = "above γ* ≈ 1 the stresses increase, hardness most"
    g = _col(sweep, "gamma_star")
    k = int(np.argmax(g))
    if g[k] <= GAMMA_QUASI_STATIC or np.count_nonzero(g < GAMMA_QUASI_STATIC) < 2:
        return Finding("rise_above_1", claim, None, "no run above γ* = 1 or fewer than 2 plateau runs")
    ok, parts, rises = True, [], {}
    for key, name in QUANTITIES:
        mean = _col(sweep, f"{key}_mean_Pa")
        p, ps, _ = plateau(g, mean)
        rises[key] = float(ratio([mean[k]], [p])[0])
        ok &= bool(mean[k] - p > N_STD * ps)
        parts.append(f"{name}: {_g(mean[k])} Pa at γ* = {_g(g[k])} vs plateau {_g(p)} ± {_g(ps)} Pa "
                     f"(rise {_g(rises[key])}×, {_g((mean[k] - p) / ps)} plateau std, limit > {N_STD:g})")
    ok &= rises["H"] > max(rises["sigma_hyd"], rises["tau_D"])
    parts.append("largest relative rise: " + max(QUANTITIES, key=lambda q: rises[q[0]])[1])
    return Finding("rise_above_1", claim, ok, "; ".join(parts))


def _ordering(sweep: Sequence[dict]) -> Finding:
    """Rule: H > σ_hyd > τ_D (run means) in every run of the sweep."""
    claim = "hardness > hydrostatic > deviatoric stress"
    h, s, t = (_col(sweep, f"{q}_mean_Pa") for q, _ in QUANTITIES)
    good = (h > s) & (s > t)
    ev = (f"{int(good.sum())} of {good.size} runs; min H/σ_hyd = {_g(float(ratio(h, s).min()))}, "
          f"min σ_hyd/τ_D = {_g(float(ratio(s, t).min()))}")
    return Finding("H_gt_hyd_gt_dev", claim, bool(good.all()), ev)


def _ratio_change(sweep: Sequence[dict]) -> Finding:
    """Rule: the ratio H/σ_hyd of the runs with γ* < GAMMA_QUASI_STATIC stays within its own
    spread (max − min), and at the largest γ* (> GAMMA_QUASI_STATIC) it lies outside that
    range by more than the spread. None without ≥ 2 runs below 1 and one above."""
    claim = "H/σ_hyd constant for γ* < 1, changing above (the flow stress becomes rate dependent)"
    g = _col(sweep, "gamma_star")
    r = ratio(_col(sweep, "H_mean_Pa"), _col(sweep, "sigma_hyd_mean_Pa"))
    low = r[g < GAMMA_QUASI_STATIC]
    k = int(np.argmax(g))
    if low.size < 2 or g[k] <= GAMMA_QUASI_STATIC:
        return Finding("ratio_changes_above_1", claim, None, "needs 2 runs below γ* = 1 and one above")
    lo, hi = float(low.min()), float(low.max())
    spread = hi - lo
    outside = max(lo - r[k], r[k] - hi, 0.0)
    ok = bool(outside > spread)
    ev = (f"H/σ_hyd for γ* < 1: {_g(lo)} … {_g(hi)} (spread {_g(spread)}, {_g(100 * spread / low.mean())} %); "
          f"at γ* = {_g(g[k])}: {_g(float(r[k]))}, {_g(outside)} outside that range (limit > the spread)")
    return Finding("ratio_changes_above_1", claim, ok, ev)


def _zeta(rows: Sequence[dict], sweep_zeta: float) -> Finding:
    """Rule: at the ζ study's γ* (that of the runs at ζ ≠ the sweep's), for every ordered pair
    of runs (i, j) and each of H, σ_hyd, τ_D: |mean_i − mean_j| ≤ N_STD·std_i. None with fewer
    than 2 distinct ζ there."""
    claim = "no dependence on the time step ζ within the fluctuations"
    other = [r for r in rows if not math.isclose(r["zeta"], sweep_zeta)]
    gs = sorted({r["gamma_star"] for r in other})
    if len(gs) > 1 and not all(math.isclose(x, gs[0]) for x in gs):
        raise ValueError(f"runs at ζ ≠ {sweep_zeta:g} have several γ*: {gs}")
    runs = [r for r in rows if gs and math.isclose(r["gamma_star"], gs[0])]
    zetas = sorted({r["zeta"] for r in runs})
    if len(zetas) < 2:
        return Finding("no_zeta_dependence", claim, None, f"fewer than 2 ζ values ({len(zetas)})")
    ok, parts = True, [f"γ* = {_g(gs[0])}, ζ = {', '.join(_g(z) for z in zetas)}"]
    for key, name in QUANTITIES:
        worst = max(abs(i[f"{key}_mean_Pa"] - j[f"{key}_mean_Pa"]) / i[f"{key}_std_Pa"]
                    for i, j in permutations(runs, 2))
        ok &= worst <= N_STD
        means = ", ".join(f"{_g(r[f'{key}_mean_Pa'])} ± {_g(r[f'{key}_std_Pa'])}" for r in runs)
        parts.append(f"{name}: {means} Pa, max |Δ| = {_g(worst)} own std (limit {N_STD:g})")
    return Finding("no_zeta_dependence", claim, ok, "; ".join(parts))


def sweep_of(rows: Sequence[dict], sweep_zeta: float) -> list[dict]:
    """The runs at the sweep's ζ, by increasing γ*."""
    return sorted((r for r in rows if math.isclose(r["zeta"], sweep_zeta)), key=lambda r: r["gamma_star"])


def fit_all(sweep: Sequence[dict], *, n_boot: int = 200, seed: int = 0) -> dict[str, ThresholdFit | None]:
    """The threshold fit of each of H, σ_hyd, τ_D over the sweep (None where no fit is
    possible: too few γ* or non-positive means)."""
    g = _col(sweep, "gamma_star")
    fits: dict[str, ThresholdFit | None] = {}
    for key, _ in QUANTITIES:
        try:
            fits[key] = fit_threshold(g, _col(sweep, f"{key}_mean_Pa"), n_boot=n_boot, seed=seed)
        except ValueError:
            fits[key] = None
    return fits


def findings(rows: Sequence[dict], sweep_zeta: float, *, n_boot: int = 200, seed: int = 0,
             fits: dict[str, ThresholdFit | None] | None = None) -> list[Finding]:
    """The paper's findings (Figs 5–7), each decided by the rule in its helper's docstring:
    constant up to γ* ≈ 1, fluctuations from 0.5, rise above 1 (hardness most),
    H > σ_hyd > τ_D, H/σ_hyd constant below 1 and changing above, no ζ dependence. ``rows``:
    summary.csv rows as dicts of floats; ``sweep_zeta``: the ζ of the γ* sweep; ``fits``:
    the sweep's threshold fits if already made (:func:`fit_all`), else made here with
    ``n_boot``/``seed``."""
    sweep = sweep_of(rows, sweep_zeta)
    if not sweep:
        raise ValueError(f"no runs at the sweep's ζ = {sweep_zeta:g}")
    if fits is None:
        fits = fit_all(sweep, n_boot=n_boot, seed=seed)
    return [_constant(sweep, fits), _fluctuations(sweep), _rise(sweep), _ordering(sweep), _ratio_change(sweep),
            _zeta(rows, sweep_zeta)]
