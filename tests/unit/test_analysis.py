"""The study analysis (indentdem.analysis): plateau, threshold fit, and the paper's findings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from indentdem import analysis
from indentdem.analysis import Finding, findings, fit_threshold, plateau, ratio

# Synthetic threshold: plateau 1e4 Pa, γ_c = 1.2, n = 0.8, 15 γ* log-spaced over 0.01..7.
P_PA, GAMMA_C, EXPONENT = 1.0e4, 1.2, 0.8
GAMMA = np.geomspace(0.01, 7.0, 15)


def model(g, p=P_PA, gc=GAMMA_C, n=EXPONENT):
    g = np.asarray(g, float)
    return p * np.where(g <= gc, 1.0, (g / gc) ** n)


# ---------------------------------------------------------------------------- plateau / ratio

def test_plateau_known_numbers():
    g = [0.1, 0.5, 0.9, 1.0, 2.0]
    v = [1.0, 2.0, 3.0, 10.0, 20.0]
    assert plateau(g, v) == pytest.approx((2.0, 1.0, 3))  # γ* = 1 itself is not below 1
    mean, std, n = plateau(g, v, below=0.6)
    assert (mean, std, n) == pytest.approx((1.5, math.sqrt(0.5), 2))
    mean, std, n = plateau(g, v, below=0.2)
    assert mean == 1.0 and math.isnan(std) and n == 1


def test_ratio():
    assert ratio([4.0, 9.0], [2.0, 3.0]) == pytest.approx([2.0, 3.0])


# ---------------------------------------------------------------------------- threshold fit

def test_fit_exact_data_recovers_threshold():
    fit = fit_threshold(GAMMA, model(GAMMA), n_boot=50)
    assert fit.has_threshold
    assert fit.gamma_c == pytest.approx(GAMMA_C, rel=1e-3)
    assert fit.n == pytest.approx(EXPONENT, rel=1e-3)
    assert fit.plateau_Pa == pytest.approx(P_PA, rel=1e-3)
    assert fit.rss_log < 1e-10 and fit.n_boot_ok == 50


def test_fit_noisy_data_within_bootstrap_uncertainty():
    """Multiplicative log-normal noise σ = 0.05: |fit − truth| ≤ 2 bootstrap standard errors
    for γ_c and for n. Five noise seeds; at most one of them may miss (a ±2 SE band covers
    ~95 %; over 200 seeds this fit's coverage was ~93 % for γ_c and ~95 % for n)."""
    misses = 0
    for seed in range(5):
        noise = np.random.default_rng(100 + seed).normal(0.0, 0.05, GAMMA.size)
        fit = fit_threshold(GAMMA, model(GAMMA) * np.exp(noise), n_boot=1000, seed=seed)
        assert fit.has_threshold and fit.n_boot_ok > 900
        assert fit.gamma_c_ci68[0] < fit.gamma_c < fit.gamma_c_ci68[1]
        assert 0 < fit.gamma_c_se < 0.5 and 0 < fit.n_se < 0.3
        ok = abs(fit.gamma_c - GAMMA_C) <= 2 * fit.gamma_c_se and abs(fit.n - EXPONENT) <= 2 * fit.n_se
        misses += not ok
    assert misses <= 1


def test_fit_is_reproducible_with_seed():
    noise = np.random.default_rng(7).normal(0.0, 0.05, GAMMA.size)
    v = model(GAMMA) * np.exp(noise)
    assert fit_threshold(GAMMA, v, n_boot=100, seed=3) == fit_threshold(GAMMA, v, n_boot=100, seed=3)


@pytest.mark.parametrize("seed", [None, 0, 1, 2])
def test_fit_flat_data_has_no_threshold(seed):
    v = np.full(GAMMA.size, P_PA)
    if seed is not None:
        v = v * np.exp(np.random.default_rng(seed).normal(0.0, 0.05, GAMMA.size))
    fit = fit_threshold(GAMMA, v, n_boot=100)
    assert not fit.has_threshold and math.isnan(fit.gamma_c) and fit.n == 0.0
    assert fit.plateau_Pa == pytest.approx(P_PA, rel=0.05)


def test_fit_falling_data_has_no_threshold():
    fit = fit_threshold(GAMMA, model(GAMMA, n=-0.5), n_boot=10)
    assert not fit.has_threshold


def test_fit_rejects_bad_input():
    with pytest.raises(ValueError):
        fit_threshold([0.1, 1.0, 2.0], [1.0, -1.0, 2.0])
    with pytest.raises(ValueError):
        fit_threshold([0.1, 0.1, 2.0], [1.0, 1.0, 2.0])
    with pytest.raises(ValueError):
        fit_threshold([0.1, 1.0], [1.0, 1.0, 2.0])


# ---------------------------------------------------------------------------- findings

SWEEP_ZETA = 0.1
SWEEP_GAMMA = [0.01, 0.05, 0.1, 0.23, 0.46, 0.7, 0.9, 1.5, 2.3, 4.0, 7.0]
ZETA_GAMMA = 2.3
PLATEAUS = {"H": 20e3, "sigma_hyd": 8e3, "tau_D": 5e3}
RISES = {"H": 1.0, "sigma_hyd": 0.5, "tau_D": 0.4}  # exponents above γ_c = 1.2


def row(k, g, zeta, means, rel_std):
    r = {"run_id": float(k), "speed_m_s": g * 0.01, "gamma_star": g, "zeta": zeta, "steps": 1e5, "wall_s": 10.0}
    for q, m in means.items():
        r[f"{q}_mean_Pa"], r[f"{q}_std_Pa"] = m, rel_std * m
    return r


def study(rises=RISES, rel_std_lo=0.03, rel_std_hi=0.10, zeta_shift=0.0, extra_zeta=(0.01, 1.0)):
    """A paper-like study: flat up to γ_c = 1.2 (1 % deterministic scatter), then power laws;
    relative std 3 % below γ* = 0.5, 10 % from there; ζ runs at γ* = 2.3 (ζ = 1 shifted by
    ``zeta_shift`` of its std in H)."""
    rows = []
    for k, g in enumerate(SWEEP_GAMMA):
        wobble = 1.0 + 0.01 * math.sin(3.0 * k)
        means = {q: float(model(g, p, 1.2, rises[q])) * wobble for q, p in PLATEAUS.items()}
        rows.append(row(k, g, SWEEP_ZETA, means, rel_std_lo if g < 0.5 else rel_std_hi))
    base = next(r for r in rows if r["gamma_star"] == ZETA_GAMMA)
    for j, z in enumerate(extra_zeta):
        means = {q: base[f"{q}_mean_Pa"] * (1.0 + 0.02 * (-1) ** j) for q in PLATEAUS}
        if z == 1.0:
            means["H"] *= 1.0 + zeta_shift * rel_std_hi
        rows.append(row(len(rows), ZETA_GAMMA, z, means, rel_std_hi))
    return rows


def by_name(fs: list[Finding]) -> dict[str, Finding]:
    return {f.name: f for f in fs}


def test_findings_paper_like_study_reproduces_all():
    rows = study()
    fs = by_name(findings(rows, SWEEP_ZETA))
    assert list(fs) == ["constant_up_to_1", "fluctuations_from_0.5", "rise_above_1", "H_gt_hyd_gt_dev",
                        "ratio_changes_above_1", "no_zeta_dependence"]
    for f in fs.values():
        assert f.reproduced is True, (f.name, f.evidence)
        assert f.claim and f.evidence
    # the evidence holds the numbers that decided it
    sweep = [r for r in rows if r["zeta"] == SWEEP_ZETA]
    g = [r["gamma_star"] for r in sweep]
    p, ps, _ = plateau(g, [r["H_mean_Pa"] for r in sweep])
    assert f"{p:.4g}" in fs["constant_up_to_1"].evidence and f"{ps:.4g}" in fs["constant_up_to_1"].evidence
    fit = fit_threshold(g, [r["H_mean_Pa"] for r in sweep], n_boot=200, seed=0)
    assert f"{fit.gamma_c:.4g}" in fs["constant_up_to_1"].evidence
    assert f"{sweep[-1]['H_mean_Pa']:.4g}" in fs["rise_above_1"].evidence
    assert "largest relative rise: H" in fs["rise_above_1"].evidence
    assert f"{len(sweep)} of {len(sweep)} runs" in fs["H_gt_hyd_gt_dev"].evidence
    assert "0.01, 0.1, 1" in fs["no_zeta_dependence"].evidence
    lo = np.mean([r["H_std_Pa"] / r["H_mean_Pa"] for r in sweep if r["gamma_star"] < 0.5])
    assert f"{lo:.4g}" in fs["fluctuations_from_0.5"].evidence


def test_constant_violated_by_an_outlier_below_1():
    rows = study()
    r = next(r for r in rows if r["gamma_star"] == 0.23)
    r["tau_D_mean_Pa"] += 5 * r["tau_D_std_Pa"]
    f = by_name(findings(rows, SWEEP_ZETA))["constant_up_to_1"]
    assert f.reproduced is False and "limit 2" in f.evidence


def test_constant_violated_by_an_early_threshold():
    rows = study()
    for r in rows:  # H rises from γ* = 0.2 on, well within its (large) own std below 1
        r["H_mean_Pa"] = float(model(r["gamma_star"], 20e3, 0.2, 0.3))
        r["H_std_Pa"] = 0.5 * r["H_mean_Pa"]
    f = by_name(findings(rows, SWEEP_ZETA))["constant_up_to_1"]
    assert f.reproduced is False
    assert "γ_c = 0.2" in f.evidence and "limit ≥ 0.5" in f.evidence


def test_fluctuations_violated_when_not_growing():
    f = by_name(findings(study(rel_std_lo=0.10, rel_std_hi=0.05), SWEEP_ZETA))["fluctuations_from_0.5"]
    assert f.reproduced is False and "0.1 (γ* < 0.5) vs 0.05 (≥)" in f.evidence


def test_rise_violated_when_hydrostatic_rises_most():
    f = by_name(findings(study(rises={"H": 0.5, "sigma_hyd": 1.0, "tau_D": 0.4}), SWEEP_ZETA))["rise_above_1"]
    assert f.reproduced is False and "largest relative rise: σ_hyd" in f.evidence


def test_rise_and_constant_on_flat_study():
    fs = by_name(findings(study(rises={"H": 0.0, "sigma_hyd": 0.0, "tau_D": 0.0}), SWEEP_ZETA))
    assert fs["rise_above_1"].reproduced is False
    assert fs["constant_up_to_1"].reproduced is True and "no threshold (flat)" in fs["constant_up_to_1"].evidence


def test_ordering_violated_by_one_run():
    rows = study()
    rows[3]["sigma_hyd_mean_Pa"] = rows[3]["H_mean_Pa"] * 1.1
    f = by_name(findings(rows, SWEEP_ZETA))["H_gt_hyd_gt_dev"]
    assert f.reproduced is False and f"{len(SWEEP_GAMMA) - 1} of {len(SWEEP_GAMMA)} runs" in f.evidence
    assert "min H/σ_hyd = 0.9091" in f.evidence


def test_zeta_dependence_detected_and_undecidable():
    f = by_name(findings(study(zeta_shift=5.0), SWEEP_ZETA))["no_zeta_dependence"]
    assert f.reproduced is False and "limit 2" in f.evidence
    f = by_name(findings(study(extra_zeta=()), SWEEP_ZETA))["no_zeta_dependence"]
    assert f.reproduced is None


def test_constants_are_the_papers():
    assert (analysis.N_STD, analysis.GAMMA_FLUCTUATION, analysis.GAMMA_QUASI_STATIC) == (2.0, 0.5, 1.0)


def test_ratio_finding_fails_when_h_over_sigma_hyd_does_not_change_above_1():
    rows = study()
    for r in rows:  # make σ_hyd exactly H/4 everywhere: the ratio never changes
        r["sigma_hyd_mean_Pa"] = r["H_mean_Pa"] / 4.0
    f = by_name(findings(rows, SWEEP_ZETA))["ratio_changes_above_1"]
    assert f.reproduced is False and "spread 0" in f.evidence
