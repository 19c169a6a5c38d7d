"""``report.html``: one self-contained page (figures embedded) from a results folder:
configuration, bed, summary table, figures, regime analysis, the paper's findings
marked reproduced or not, software versions and timings. ``indentdem report DIR``
rebuilds it (and the figures) without simulating."""

from __future__ import annotations

import base64
import html
import json
import math
import time
from importlib.metadata import version
from pathlib import Path

from indentdem import analysis, figures
from indentdem.config import load_resolved
from indentdem.errors import StudyError
from indentdem.io import atomic

STYLE = """
body { font-family: system-ui, sans-serif; max-width: 1100px; margin: 2em auto; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1.5em; font-size: 0.9em; }
th, td { border: 1px solid #ccc; padding: 3px 8px; text-align: right; }
th { background: #f3f3f3; } td.l, th.l { text-align: left; }
img { max-width: 100%; } pre { background: #f7f7f7; padding: 1em; overflow-x: auto; font-size: 0.8em; }
.yes { color: #060; font-weight: bold; } .no { color: #a00; font-weight: bold; } .na { color: #777; }
"""


def _fmt(v) -> str:
    if isinstance(v, float):
        return "" if math.isnan(v) else f"{v:.5g}"
    return html.escape(str(v))


def _table(header, rows, left=0) -> str:
    th = "".join(f"<th{' class=l' if k < left else ''}>{html.escape(str(h))}</th>" for k, h in enumerate(header))
    body = "".join("<tr>" + "".join(f"<td{' class=l' if k < left else ''}>{_fmt(c)}</td>" for k, c in enumerate(r))
                   + "</tr>" for r in rows)
    return f"<table><tr>{th}</tr>{body}</table>"


def _img(path: Path, caption: str) -> str:
    data = base64.b64encode(path.read_bytes()).decode()
    return f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(caption)}"><figcaption>' \
           f"{html.escape(caption)}</figcaption></figure>"


CAPTIONS = {
    "fig1": "Fig 1 — the contact law's force–overlap loop with the study's parameters",
    "fig3": "Fig 3 — H, σ_hyd and τ_D against h/r_i, one panel per strain rate",
    "fig4": "Fig 4 — each stress against h/r_i, the rates overlaid",
    "fig5": "Fig 5 — window mean ± std against γ*",
    "fig6": "Fig 6 — the same for γ* < 1",
    "fig7": "Fig 7 — the same against ζ at the time-step study's γ*",
}


def build(out: str | Path) -> Path:
    """Figures and ``report.html`` of a finished results folder; returns the report's path."""
    t0 = time.perf_counter()
    out = Path(out)
    if not (out / "summary.csv").exists():
        raise StudyError(f"{out} holds no finished study (no summary.csv); run or resume it first")
    cfg = load_resolved(out / "config.toml")
    figs = figures.make_all(out, cfg)
    summary = figures.read_csv(out / "summary.csv")
    bed = json.loads((out / "bed" / "bed.json").read_text())
    study = json.loads((out / "study.json").read_text()) if (out / "study.json").exists() else {}
    sweep = analysis.sweep_of(summary, cfg.indent.zeta)
    # One set of threshold fits for the findings and the regime table, so both quote the same numbers.
    fits = analysis.fit_all(sweep, n_boot=1000) if sweep else {}
    parts = [f"<h1>indentdem study “{html.escape(cfg.name)}”</h1>",
             f"<p>Results folder <code>{html.escape(str(out.resolve()))}</code>. Ball indentation of a cohesive "
             "powder bed after Pasha, Hare, Hassanpour &amp; Ghadiri (2015).</p>"]

    parts.append("<h2>Paper's findings</h2>")
    try:
        found = analysis.findings(summary, cfg.indent.zeta, fits=fits)
    except ValueError as e:
        found = [analysis.Finding("all", "the paper's findings", None, f"cannot be evaluated: {e}")]
    mark = {True: "<span class=yes>reproduced</span>", False: "<span class=no>not reproduced</span>",
            None: "<span class=na>not decidable</span>"}
    parts.append("<table><tr><th class=l>finding</th><th class=l>verdict</th><th class=l>evidence</th></tr>" + "".join(
        f"<tr><td class=l>{html.escape(f.claim)}</td><td class=l>{mark[f.reproduced]}</td>"
        f"<td class=l>{html.escape(f.evidence)}</td></tr>" for f in found) + "</table>")

    parts.append("<h2>Regime analysis</h2>")
    parts.append(_regime(sweep, fits))

    parts.append("<h2>Summary</h2>")
    cols = ["run_id", "speed_m_s", "gamma_star", "zeta", "H_mean_Pa", "H_std_Pa", "sigma_hyd_mean_Pa",
            "sigma_hyd_std_Pa", "tau_D_mean_Pa", "tau_D_std_Pa", "steps", "wall_s"]
    parts.append(_table(cols, [[r[c] for c in cols] for r in summary], left=1))

    parts.append("<h2>Figures</h2>")
    for name, paths in figs.items():
        parts.append(_img(next(p for p in paths if p.suffix == ".png"), CAPTIONS[name]))

    parts.append("<h2>Bed</h2>")
    keys = ["particles", "bed_height_m", "top_of_bed_m", "packing_fraction", "total_weight_N", "base_force_N",
            "base_force_over_weight", "peak_piston_stress_Pa", "piston_travel_m", "contacts_per_particle",
            "steps", "simulated_time_s", "wall_s"]
    parts.append(_table(["quantity", "value"], [[k, bed.get(k)] for k in keys], left=1))
    stages = bed.get("stages", {})
    parts.append(_table(["stage", "steps", "simulated time [s]", "Δt [s]", "wall [s]"],
                        [[k, v.get("steps", ""), v.get("simulated_time_s", ""), v.get("dt_s", ""), v.get("wall_s")]
                         for k, v in stages.items()], left=1))

    parts.append("<h2>Software and timings</h2>")
    versions = {"indentdem": version("indentdem"), **study.get("versions", {})}
    run_wall = sum(r["wall_s"] for r in summary)
    rows = [[k, v] for k, v in versions.items()] + [
        ["bed preparation wall time [s]", bed.get("wall_s")],
        ["runs, summed wall time [s]", run_wall],
        ["jobs × threads per run", f"{study.get('jobs')} × {study.get('threads_per_run')}"],
        ["report built in [s]", f"{time.perf_counter() - t0:.1f}"],
    ]
    parts.append(_table(["", ""], rows, left=2))
    parts.append("<h2>Configuration</h2><pre>" + html.escape((out / "config.toml").read_text()) + "</pre>")

    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>indentdem — {html.escape(cfg.name)}</title>"
            f"<style>{STYLE}</style></head><body>{''.join(parts)}</body></html>\n")
    path = out / "report.html"
    atomic.write_text(path, page)
    return path


def _regime(sweep: list[dict], fits: dict) -> str:
    if not sweep:
        return "<p>No sweep runs.</p>"
    g = [r["gamma_star"] for r in sweep]
    rows = []
    for key, _, label in figures.STRESSES:
        p_mean, p_std, n = analysis.plateau(g, [r[f"{key}_mean_Pa"] for r in sweep])
        fit = fits[key]
        if fit is None:
            rows.append([label, p_mean, p_std, n, "no fit (too few γ* or non-positive means)", "", "", ""])
        else:
            rows.append([label, p_mean, p_std, n, fit.gamma_c, fit.gamma_c_se, fit.n, fit.n_se])
    out = _table(["stress", "plateau mean (γ* < 1) [Pa]", "std [Pa]", "runs", "γ*_c", "± (bootstrap)",
                  "exponent n", "± (bootstrap)"], rows, left=1)
    ratio = [[r["gamma_star"], r["H_mean_Pa"] / r["sigma_hyd_mean_Pa"]] for r in sweep]
    out += "<p>Fit: f(γ*) = P for γ* ≤ γ*_c, P·(γ*/γ*_c)^n above, least squares in log f; uncertainties from " \
           "a bootstrap.</p>"
    return out + _table(["γ*", "H / σ_hyd"], ratio)
