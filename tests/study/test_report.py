"""Figures, report and ParaView files of a smoke study, built headless."""

from __future__ import annotations

import re
import subprocess
import sys
import xml.etree.ElementTree as ET

import pytest

from indentdem.config import load_config
from indentdem.study import Study, plan_runs

CLI = [sys.executable, "-m", "indentdem.cli"]


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "smoke"
    r = subprocess.run([*CLI, "run", "--preset", "smoke", "--out", str(out), "--jobs", "1"], capture_output=True,
                       text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "report:" in r.stderr  # `indentdem run` builds the report at the end
    return out


def test_every_figure_is_written_as_png_and_svg(results):
    for stem in ("fig1_contact_law", "fig3_stresses_per_rate", "fig4_rates_per_stress", "fig5_stresses_vs_rate",
                 "fig6_quasi_static", "fig7_stresses_vs_zeta"):
        png = results / "figures" / f"{stem}.png"
        svg = results / "figures" / f"{stem}.svg"
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", stem
        assert ET.parse(svg).getroot().tag.endswith("svg"), stem


def test_figures_are_at_least_150_dpi(results):
    data = (results / "figures" / "fig5_stresses_vs_rate.png").read_bytes()
    # pHYs chunk: pixels per metre; 150 dpi = 5906 px/m.
    k = data.index(b"pHYs")
    ppm = int.from_bytes(data[k + 4:k + 8], "big")
    assert ppm >= 5900


def test_report_is_self_contained_and_holds_every_section(results):
    page = (results / "report.html").read_text()
    for title in ("Paper's findings", "Regime analysis", "Summary", "Figures", "Bed", "Software and timings",
                  "Configuration"):
        assert f"<h2>{title}</h2>" in page
    assert page.count("data:image/png;base64,") == 6
    assert not re.search(r'src="(?!data:)', page)  # nothing loaded from elsewhere
    for spec in plan_runs(load_config("smoke")):
        assert spec.run_id in page
    for word in ("reproduced", "γ*_c", "H / σ_hyd"):
        assert word in page


def test_report_command_rebuilds_without_simulating(results):
    (results / "report.html").unlink()
    r = subprocess.run([*CLI, "report", str(results)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert (results / "report.html").is_file()


def test_report_of_an_unfinished_folder_says_so(tmp_path):
    Study.create(load_config("smoke"), tmp_path / "empty")
    r = subprocess.run([*CLI, "report", str(tmp_path / "empty")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "no finished study" in r.stderr


def test_paraview_files_parse_and_hold_every_particle(results):
    n = load_config("smoke").particles.count
    bed = ET.parse(results / "bed" / "vtk" / "bed.pvd").getroot()
    files = [d.get("file") for d in bed.iter("DataSet")]
    assert files == [f"{s}_{p}.vtp" for s in ("settle", "consolidate", "relax") for p in ("particles", "walls")]
    for f in files:
        root = ET.parse(results / "bed" / "vtk" / f).getroot()
        piece = root.find("PolyData/Piece")
        if f.endswith("particles.vtp"):
            assert int(piece.get("NumberOfPoints")) == n
            names = {a.get("Name") for a in piece.find("PointData")}
            assert names == {"id", "radius", "velocity", "angular_velocity", "force", "contacts"}
        else:
            assert int(piece.get("NumberOfPolys")) > 0
    spec = next(s for s in plan_runs(load_config("smoke")) if s.gamma_star == 4.0 and s.zeta == 0.5)
    run = ET.parse(results / "runs" / spec.run_id / "vtk" / f"{spec.run_id}.pvd").getroot()
    times = [float(d.get("timestep")) for d in run.iter("DataSet")]
    assert len(times) >= 4 and times == sorted(times)


def test_the_custom_protocol_example_runs_on_the_smoke_preset(tmp_path):
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "examples" / "flat_punch.py"
    r = subprocess.run([sys.executable, str(script), "--preset", "smoke", "--out", str(tmp_path / "punch")],
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    lines = r.stdout.strip().splitlines()
    assert lines[0].startswith("depth_m") and len(lines) == 6


def test_parquet_time_series_equal_the_csv_where_pyarrow_is_installed(results):
    pq = pytest.importorskip("pyarrow.parquet")
    import csv
    import math

    spec = plan_runs(load_config("smoke"))[0]
    folder = results / "runs" / spec.run_id
    table = pq.read_table(folder / "timeseries.parquet").to_pydict()
    with open(folder / "timeseries.csv") as f:
        rows = list(csv.DictReader(f))
    assert list(table) == list(rows[0])
    for k, r in enumerate(rows):
        for c, v in r.items():
            got = table[c][k]
            assert (v == "" and math.isnan(got)) or float(v) == got, (c, k)
