"""`indentdem prepare`, `indentdem indent` and the progress display."""

from __future__ import annotations

import io
import json
import math
import subprocess
import sys
import time

from indentdem.progress import Monitor, ProgressFile

CLI = [sys.executable, "-m", "indentdem.cli"]


def test_prepare_then_one_indent_run_then_resume_the_sweep_on_that_bed(tmp_path):
    out = tmp_path / "bed"
    r = subprocess.run([*CLI, "prepare", "--preset", "smoke", "--out", str(out)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    bed = json.loads(r.stdout)
    assert bed["particles"] == 300 and (out / "bed" / "bed.ckpt").is_file()
    r = subprocess.run([*CLI, "indent", "--bed", str(out), "--speed", "0.3"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    run = json.loads(r.stdout)
    assert run["speed_m_s"] == 0.3 and run["zeta"] == 0.5
    assert (out / "runs" / run["run_id"] / "timeseries.csv").is_file()
    r = subprocess.run([*CLI, "run", "--resume", str(out), "--jobs", "1"], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0, r.stderr
    assert (out / "summary.csv").read_text().count("\n") == 1 + 4  # header + the plan's four runs
    assert "00_gstar0.5_zeta0.5" in r.stdout  # the summary table


def test_indent_without_a_prepared_bed_says_what_to_do(tmp_path):
    r = subprocess.run([*CLI, "indent", "--bed", str(tmp_path), "--speed", "0.3"], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and "holds no study" in r.stderr and "Traceback" not in r.stderr


def test_a_new_study_refuses_a_folder_that_holds_one(tmp_path):
    (tmp_path / "config.toml").write_text("name = 'x'\n")
    r = subprocess.run([*CLI, "run", "--preset", "smoke", "--out", str(tmp_path)], capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 2 and "--resume" in r.stderr


def test_heartbeat_lines_name_stage_time_rate_and_eta(tmp_path):
    p = ProgressFile(tmp_path / "runs" / "a" / "progress.json", "a", every=0.0)
    p.update(stage="indent", steps=0, t_s=0.0, fraction=0.0, h_over_r=0.0)
    time.sleep(0.05)
    p.update(stage="indent", steps=1000, t_s=1e-3, fraction=0.5, h_over_r=0.125)
    ProgressFile(tmp_path / "runs" / "b" / "progress.json", "b").update(
        stage="done", steps=1, t_s=0.0, finished=True, force=True)
    # A run stopped by an earlier invocation, not yet resumed: its file is old.
    stale = tmp_path / "runs" / "c" / "progress.json"
    ProgressFile(stale, "c").update(stage="indent", steps=7, t_s=0.0, fraction=0.1, force=True)
    stale.write_text(json.dumps({**json.loads(stale.read_text()), "updated": time.time() - 600.0}))
    log = io.StringIO()
    with Monitor(tmp_path, live=False, heartbeat_s=0.1, stream=log):
        time.sleep(0.35)
    lines = log.getvalue().splitlines()
    assert lines and all("a: indent" in line for line in lines)  # finished and stale runs are not shown
    assert "h/r_i = 0.125" in lines[0] and "steps/s" in lines[0] and "50 %" in lines[0] and "ETA in 0:00:00" in lines[0]


def test_rate_and_eta_are_measured_over_the_current_stage_only(tmp_path):
    # The bed's one progress file goes from settle (no fraction, fast) to consolidate
    # (a fraction, slower): its rate and ETA must not start from the settle.
    path = tmp_path / "bed" / "progress.json"
    p = ProgressFile(path, "bed", every=0.0)
    p.update(stage="settle", steps=0, t_s=0.0)
    time.sleep(0.05)
    p.update(stage="settle", steps=1_000_000, t_s=0.1)
    p.update(stage="consolidate (loading)", steps=1_000_000, t_s=0.1, fraction=0.2)
    time.sleep(0.1)
    p.update(stage="consolidate (loading)", steps=1_000_100, t_s=0.1, fraction=0.6)
    d = json.loads(path.read_text())
    assert d["steps_per_s"] < 100 / 0.1  # 100 steps in the stage's 0.1 s or more, not the settle's million
    assert d["eta_s"] is not None and d["eta_s"] < 1.0  # 0.4 of the stage in ≥ 0.1 s, 0.4 left


def test_eta_follows_the_last_minutes_of_an_uneven_stage(tmp_path, monkeypatch):
    # A fraction that grows slowly for 1000 s, then ten times as fast: the ETA is that of the
    # last window_s = 300 s (0.3 gained in 300 s, 0.4 left: 400 s), not of the whole stage
    # (0.6 in 1500 s: 1000 s).
    clock = [0.0]
    monkeypatch.setattr("indentdem.progress.time.monotonic", lambda: clock[0])
    path = tmp_path / "bed" / "progress.json"
    p = ProgressFile(path, "bed", window_s=300.0)
    for t in range(0, 1600, 100):
        clock[0] = float(t)
        f = 0.0001 * t if t <= 1000 else 0.1 + 0.001 * (t - 1000)
        p.update(stage="consolidate (loading)", steps=10 * t, t_s=0.0, fraction=f)
    d = json.loads(path.read_text())
    assert math.isclose(d["fraction"], 0.6) and math.isclose(d["eta_s"], 0.4 / 0.001)
    assert math.isclose(d["steps_per_s"], 10.0)


def test_live_display_renders_on_a_terminal_like_stream(tmp_path):
    ProgressFile(tmp_path / "bed" / "progress.json", "bed").update(stage="settle", steps=5, t_s=1e-3, force=True)
    out = io.StringIO()
    with Monitor(tmp_path, live=True, stream=out):
        time.sleep(1.2)
    assert "bed (settle)" in out.getvalue()
