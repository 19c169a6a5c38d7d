"""The paper's figures re-drawn from a results folder (PNG at 150 dpi and SVG).

- Fig 1: the contact law's force–overlap loop (loading, unloading, adhesive branch,
  reloading) with the study's particle–particle parameters;
- Fig 3: H, σ_hyd and τ_D against h/r_i, one panel per strain rate (the sweep's runs
  nearest to γ* = 0.01, 0.23, 0.46 and 2.30);
- Fig 4: each of the three against h/r_i, those rates overlaid;
- Fig 5: window mean ± standard deviation of the three against γ* (log axis);
- Fig 6: the same for γ* < 1;
- Fig 7: the same against ζ at the time-step study's γ*.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from indentdem.analysis import sweep_of  # noqa: E402
from indentdem.config import StudyConfig  # noqa: E402
from indentdem.contact import PashaNormal  # noqa: E402
from indentdem.io import atomic  # noqa: E402

#: The rates of the paper's Figs 3–4.
FIG3_RATES = (0.01, 0.23, 0.46, 2.30)
STRESSES = (("H", "H_Pa", "hardness H"), ("sigma_hyd", "sigma_hyd_Pa", "σ_hyd"), ("tau_D", "tau_D_Pa", "τ_D"))
COLORS = {"H": "tab:red", "sigma_hyd": "tab:blue", "tau_D": "tab:green"}
DPI = 150


def read_csv(path: Path) -> list[dict]:
    """Rows of a CSV file with numbers as floats (empty fields as NaN)."""
    with open(path) as f:
        rows = list(csv.DictReader(f))
    out = []
    for r in rows:
        d = {}
        for k, v in r.items():
            try:
                d[k] = float(v) if v != "" else math.nan
            except ValueError:
                d[k] = v
        out.append(d)
    return out


def save(fig, folder: Path, stem: str) -> list[Path]:
    """Write ``stem.png`` (150 dpi) and ``stem.svg`` atomically, both cropped to the
    figure's tight bounding box; returns the paths.

    The box is computed once, from one layout pass without rendering, and given to both
    files: ``bbox_inches="tight"`` would lay the figure out twice more for each file. The
    quick preset's figures took 4.7–5.3 s that way, 3.5–3.7 s this way, the PNGs byte for
    byte the same."""
    fig.set_dpi(DPI)
    fig.draw_without_rendering()
    box = fig.get_tightbbox(fig.canvas.get_renderer()).padded(plt.rcParams["savefig.pad_inches"])
    paths = []
    for ext in ("png", "svg"):
        buf = io.BytesIO()
        fig.savefig(buf, format=ext, dpi=DPI, bbox_inches=box)
        path = folder / f"{stem}.{ext}"
        atomic.write_bytes(path, buf.getvalue())
        paths.append(path)
    plt.close(fig)
    return paths


def nearest_runs(rows: list[dict], targets=FIG3_RATES) -> list[dict]:
    """For each target γ*, the run nearest to it in log γ* (each run at most once)."""
    out: list[dict] = []
    for t in targets:
        best = min(rows, key=lambda r: abs(math.log(r["gamma_star"] / t)))
        if best not in out:
            out.append(best)
    return out


def fig1_contact_law(cfg: StudyConfig, folder: Path) -> list[Path]:
    i = cfg.interaction
    law = PashaNormal(k_e=i.k_e_N_m, k_p=i.k_p_N_m, k_cp=i.k_cp_N_m, surface_energy=i.surface_energy_J_m2)
    r = 0.5 * cfg.reference_diameter
    # δ_max where the plastic line carries ~8 f_ce, so the adhesive branches stay visible.
    f_ce = law.lines(0.0, radius_1=r, radius_2=r)["f_ce"]
    d1 = max(8.0 * f_ce / i.k_p_N_m, 1e-9)
    lines = law.lines(d1, radius_1=r, radius_2=r)
    d_lo = 0.5 * (lines["delta_p"] + lines["delta_cp"])  # partial unload into the adhesive branch
    path = np.concatenate([
        np.linspace(0.0, d1, 400),                   # loading (plastic)
        np.linspace(d1, d_lo, 300),                  # unloading (elastic) into adhesion
        np.linspace(d_lo, 1.3 * d1, 400),            # reloading, then plastic again
        np.linspace(1.3 * d1, -0.1 * d1, 600),      # unloading to detachment
    ])
    force = law.trace(path, radius_1=r, radius_2=r)
    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(path * 1e6, force * 1e3, color="k", lw=1.2)
    ax.axhline(0, color="0.6", lw=0.6)
    ax.axhline(-f_ce * 1e3, color="0.6", lw=0.6, ls=":", label=f"snap-in force −f_ce = {-f_ce * 1e3:.3g} mN")
    ax.set_xlabel("overlap δ [µm]")
    ax.set_ylabel("normal force f_n [mN]")
    ax.set_title(f"Contact law (Pasha 2014): k_e = {i.k_e_N_m:g}, k_p = {i.k_p_N_m:g}, k_cp = {i.k_cp_N_m:g} N/m, "
                 f"Γ = {i.surface_energy_J_m2:g} J/m²", fontsize=8)
    ax.legend(fontsize=8)
    return save(fig, folder, "fig1_contact_law")


def _series(out: Path, run_id: str) -> dict[str, np.ndarray]:
    rows = read_csv(out / "runs" / run_id / "timeseries.csv")
    return {k: np.array([r[k] for r in rows]) for k in rows[0]} if rows else {}


def _ylim(ax, series: list[dict[str, np.ndarray]], col: str, h_from: float) -> None:
    """Upper limit from the samples past ``h_from`` in h/r_i: H diverges as h → 0 (A → 0)."""
    vals = [s[col][(s["h_over_r"] >= h_from) & np.isfinite(s[col])] for s in series]
    top = max((float(v.max()) for v in vals if v.size), default=0.0)
    low = min((float(v.min()) for v in vals if v.size), default=0.0)
    if top > 0:
        ax.set_ylim(bottom=1.15 * min(0.0, low) / 1e3, top=1.15 * top / 1e3)


def fig3_per_rate(out: Path, runs: list[dict], folder: Path, h_from: float) -> list[Path]:
    fig, axes = plt.subplots(1, len(runs), figsize=(3.2 * len(runs), 3.4), sharey=True, squeeze=False)
    series = [_series(out, r["run_id"]) for r in runs]
    for ax, run, s in zip(axes[0], runs, series):
        for key, col, label in STRESSES:
            ax.plot(s["h_over_r"], s[col] / 1e3, color=COLORS[key], lw=1, label=label)
        ax.set_title(f"γ* = {run['gamma_star']:g}", fontsize=9)
        ax.set_xlabel("h/r_i [-]")
    _ylim(axes[0][0], series, "H_Pa", h_from)
    axes[0][0].set_ylabel("stress [kPa]")
    axes[0][0].legend(fontsize=7)
    return save(fig, folder, "fig3_stresses_per_rate")


def fig4_per_stress(out: Path, runs: list[dict], folder: Path, h_from: float) -> list[Path]:
    fig, axes = plt.subplots(1, 3, figsize=(10, 3.4))
    series = {r["run_id"]: _series(out, r["run_id"]) for r in runs}
    for ax, (key, col, label) in zip(axes, STRESSES):
        for run in runs:
            s = series[run["run_id"]]
            ax.plot(s["h_over_r"], s[col] / 1e3, lw=1, label=f"γ* = {run['gamma_star']:g}")
        ax.set_title(label, fontsize=9)
        ax.set_xlabel("h/r_i [-]")
        ax.set_ylabel(f"{label} [kPa]")
        _ylim(ax, list(series.values()), col, h_from)
    axes[0].legend(fontsize=7)
    return save(fig, folder, "fig4_rates_per_stress")


def _errorbars(ax, x, rows: list[dict]) -> None:
    for key, _, label in STRESSES:
        m = np.array([r[f"{key}_mean_Pa"] for r in rows]) / 1e3
        s = np.array([r[f"{key}_std_Pa"] for r in rows]) / 1e3
        ax.errorbar(x, m, yerr=s, fmt="o-", ms=3, lw=1, capsize=2, color=COLORS[key], label=label)
    ax.set_ylabel("window mean ± std [kPa]")
    ax.legend(fontsize=7)


def fig5_vs_rate(rows: list[dict], folder: Path) -> list[Path]:
    fig, ax = plt.subplots(figsize=(6, 4))
    _errorbars(ax, [r["gamma_star"] for r in rows], rows)
    ax.set_xscale("log")
    ax.axvline(1.0, color="0.6", lw=0.6, ls=":")
    ax.set_xlabel("dimensionless strain rate γ* [-]")
    return save(fig, folder, "fig5_stresses_vs_rate")


def fig6_quasi_static(rows: list[dict], folder: Path) -> list[Path] | None:
    low = [r for r in rows if r["gamma_star"] < 1.0]
    if not low:
        return None
    fig, ax = plt.subplots(figsize=(6, 4))
    _errorbars(ax, [r["gamma_star"] for r in low], low)
    ax.set_xlabel("dimensionless strain rate γ* [-] (γ* < 1)")
    return save(fig, folder, "fig6_quasi_static")


def fig7_vs_zeta(summary: list[dict], cfg: StudyConfig, folder: Path) -> list[Path] | None:
    g = cfg.timestep_study.gamma_star
    rows = sorted((r for r in summary if math.isclose(r["gamma_star"], g)), key=lambda r: r["zeta"])
    if len(rows) < 2:
        return None
    fig, ax = plt.subplots(figsize=(6, 4))
    _errorbars(ax, [r["zeta"] for r in rows], rows)
    ax.set_xscale("log")
    ax.set_xlabel(f"time-step factor ζ [-] (γ* = {g:g})")
    return save(fig, folder, "fig7_stresses_vs_zeta")


def make_all(out: str | Path, cfg: StudyConfig) -> dict[str, list[Path]]:
    """Every figure of a results folder into ``out/figures``; returns name -> files."""
    out = Path(out)
    folder = out / "figures"
    summary = read_csv(out / "summary.csv")
    sweep = sweep_of(summary, cfg.indent.zeta)
    figs = {"fig1": fig1_contact_law(cfg, folder)}
    if sweep:
        rates = nearest_runs(sweep)
        h_from = 0.5 * cfg.indent.window_h_over_r[0]  # y range from the samples past it
        figs["fig3"] = fig3_per_rate(out, rates, folder, h_from)
        figs["fig4"] = fig4_per_stress(out, rates, folder, h_from)
        figs["fig5"] = fig5_vs_rate(sweep, folder)
    for name, made in (("fig6", fig6_quasi_static(sweep, folder)), ("fig7", fig7_vs_zeta(summary, cfg, folder))):
        if made:
            figs[name] = made
    return figs
