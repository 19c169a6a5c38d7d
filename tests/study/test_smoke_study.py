"""The study end to end on the smoke preset (SPEC §3–§5): the prepared bed, the
measurements, the results folder, and reproducibility across --jobs and interruptions."""

from __future__ import annotations

import csv
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from indentdem.config import load_config
from indentdem.measure import projected_area
from indentdem.simulation import Simulation
from indentdem.study import SUMMARY_COLUMNS, Study, longest_first, plan_runs

# Checkpoint often, so that interruptions land mid-stage with a checkpoint behind them.
SETS = ("output.checkpoint_interval_s=0.3",)
CLI = [sys.executable, "-m", "indentdem.cli"]


def smoke():
    return load_config("smoke", sets=SETS)


@pytest.fixture(scope="module")
def study(tmp_path_factory) -> Study:
    s = Study.create(smoke(), tmp_path_factory.mktemp("smoke") / "results")
    s.run(jobs=1, threads=1, log=lambda m: None)
    return s


def read_csv(path: Path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


def physics_columns(rows: list[dict]) -> list[dict]:
    """Summary rows without the wall-clock column (the one column that cannot repeat)."""
    return [{k: v for k, v in r.items() if k != "wall_s"} for r in rows]


def test_results_folder_holds_every_file(study: Study):
    out = study.out
    for f in ("config.toml", "bed/bed.ckpt", "bed/bed.json", "summary.csv", "study.json"):
        assert (out / f).is_file(), f
    for spec in plan_runs(study.cfg):
        for f in ("timeseries.csv", "run.json"):
            assert (out / "runs" / spec.run_id / f).is_file()
        assert not (out / "runs" / spec.run_id / "run.ckpt").exists()  # removed when finished
    rows = read_csv(out / "summary.csv")
    assert list(rows[0]) == list(SUMMARY_COLUMNS)
    assert [r["run_id"] for r in rows] == [s.run_id for s in plan_runs(study.cfg)]


def test_prepared_bed_carries_its_weight_on_the_base_within_1_percent(study: Study):
    bed = json.loads((study.bed_dir / "bed.json").read_text())
    assert bed["particles"] == study.cfg.particles.count
    assert abs(bed["base_force_over_weight"] - 1.0) < 0.01
    sim = Simulation.load(study.bed_dir / "bed.ckpt")
    weight = float(np.sum(sim.masses)) * 9.81
    assert bed["total_weight_N"] == pytest.approx(weight, rel=1e-12)
    assert -sim.wall(0).force[2] == pytest.approx(bed["base_force_now_N"], rel=1e-12)


def test_piston_reaches_the_target_stress_within_2_percent_and_unloads_to_zero(study: Study):
    bed = json.loads((study.bed_dir / "bed.json").read_text())
    c = bed["stages"]["consolidate"]
    target = study.cfg.consolidate.target_stress_Pa
    assert target <= bed["peak_piston_stress_Pa"] <= 1.02 * target
    assert c["piston_final_force_N"] == 0.0
    assert bed["piston_travel_m"] > 0.0
    sim = Simulation.load(study.bed_dir / "bed.ckpt")
    piston = sim.wall(2)
    assert piston.name == "piston" and not piston.enabled  # removed after unloading


def test_hardness_is_exactly_force_over_projected_area(study: Study):
    d = study.cfg.indent.diameter_m
    for spec in plan_runs(study.cfg):
        rows = read_csv(study.run_dir(spec) / "timeseries.csv")
        assert rows[0]["h_m"] == "0.0" and rows[0]["H_Pa"] == ""  # no area yet at first contact
        for r in rows[1:]:
            h, f = float(r["h_m"]), float(r["F_N"])
            assert float(r["H_Pa"]) == f / projected_area(h, d)
            assert float(r["H_Pa"]) == pytest.approx(f / (math.pi * (d * h - h * h)), rel=1e-14)


def test_samples_are_taken_every_interval_of_h_over_r(study: Study):
    every = study.cfg.indent.sample_every_h_over_r
    v_dt = max(study.cfg.speed_of(g) for g in study.cfg.indent.gamma_star)
    for spec in plan_runs(study.cfg):
        rows = read_csv(study.run_dir(spec) / "timeseries.csv")
        run = json.loads((study.run_dir(spec) / "run.json").read_text())
        hr = np.array([float(r["h_over_r"]) for r in rows])
        k = np.arange(len(hr))
        # Each sample is the first step at or past k·Δ(h/r_i): past it by less than one step.
        step_hr = spec.speed(study.cfg) * run["dt_s"] / study.cfg.indenter_radius
        assert np.all(hr >= k * every - 1e-12) and np.all(hr < k * every + step_hr + 1e-12)
        assert hr[-1] >= study.cfg.indent.max_h_over_r - 1e-9
        assert v_dt > 0


def test_summary_statistics_are_the_window_mean_and_std_of_the_time_series(study: Study):
    lo, hi = study.cfg.indent.window_h_over_r
    for row in read_csv(study.out / "summary.csv"):
        ts = read_csv(study.out / "runs" / row["run_id"] / "timeseries.csv")
        for col, key in (("H_Pa", "H"), ("sigma_hyd_Pa", "sigma_hyd"), ("tau_D_Pa", "tau_D")):
            vals = np.array([float(r[col]) for r in ts if lo - 1e-9 <= float(r["h_over_r"]) <= hi + 1e-9])
            assert float(row[f"{key}_mean_Pa"]) == pytest.approx(vals.mean(), rel=1e-12)
            assert float(row[f"{key}_std_Pa"]) == pytest.approx(vals.std(ddof=1), rel=1e-12)


def test_principal_stresses_and_invariants_follow_eqs_10_and_11(study: Study):
    spec = plan_runs(study.cfg)[0]
    for r in read_csv(study.run_dir(spec) / "timeseries.csv"):
        s = {k: float(r[f"sigma_{k}_Pa"]) for k in ("xx", "yy", "zz", "xy", "xz", "yz")}
        m = np.array([[s["xx"], s["xy"], s["xz"]], [s["xy"], s["yy"], s["yz"]], [s["xz"], s["yz"], s["zz"]]])
        ev = np.sort(np.linalg.eigvalsh(m))[::-1]
        s1, s2, s3 = (float(r[f"sigma_{k}_Pa"]) for k in (1, 2, 3))
        assert s1 >= s2 >= s3
        assert np.allclose([s1, s2, s3], ev, rtol=1e-10, atol=1e-9 * max(1.0, abs(ev).max()))
        assert float(r["sigma_hyd_Pa"]) == pytest.approx((s1 + s2 + s3) / 3, rel=1e-12, abs=1e-9)
        tau = math.sqrt(((s1 - s2) ** 2 + (s1 - s3) ** 2 + (s2 - s3) ** 2) / 6)
        assert float(r["tau_D_Pa"]) == pytest.approx(tau, rel=1e-12, abs=1e-9)


def test_bin_stress_of_the_bed_at_rest_matches_the_weight_above(study: Study):
    """Eq 9's sign and normalisation. In a frictionless die at rest the vertical stress at
    height z is the weight above z over the die's area, W(z)/A; its integral over the bed,
    ∫ A·W(z)/A dz, is Σ_p m_p·g·z_p. A bin holding the whole bed must give exactly that over
    its volume (contact forces between particles cancel pairwise, the base's act at z = 0
    and the frictionless die's are horizontal), whatever stresses consolidation and
    cohesion locked into the bed. The bed's residual vibration (Σ m·a·z) makes single steps
    differ by about 2 %; it averages out over a few hundred steps."""
    sim = Simulation.load(study.bed_dir / "bed.ckpt")
    x, m = sim.positions, sim.masses
    radius = 0.5 * study.cfg.die.diameter_m
    top = float(np.max(x[:, 2] + sim.radii))
    size = (2.2 * radius, 2.2 * radius, top + 1e-3)
    expected = float(np.sum(m * x[:, 2])) * 9.81 / (size[0] * size[1] * size[2])
    szz = []
    for _ in range(400):
        sim.step(1)
        sigma, n = sim.bin_stress((0.0, 0.0, 0.5 * size[2] - 0.5e-3), size)
        assert n == sim.n_particles
        szz.append(sigma[2, 2])
    assert min(szz) > 0  # compression positive
    assert float(np.mean(szz)) == pytest.approx(expected, rel=0.005)
    # A bin around the lower half alone carries more than its share of the weight per volume.
    half, n_half = sim.bin_stress((0.0, 0.0, 0.25 * top), (1.3 * radius, 1.3 * radius, 0.5 * top))
    assert n_half > 0 and half[2, 2] > 0


def test_same_summary_for_jobs_1_and_jobs_2(study: Study, tmp_path):
    other = Study.create(smoke(), tmp_path / "jobs2")
    lines: list[str] = []
    other.run(jobs=2, threads=1, log=lines.append)
    a, b = read_csv(study.out / "summary.csv"), read_csv(other.out / "summary.csv")
    assert physics_columns(a) == physics_columns(b)
    # One line per run as it finishes, counting up to the whole study.
    done = [line for line in lines if "runs finished" in line]
    specs = plan_runs(study.cfg)
    n = len(specs)
    assert sorted(line.split("] ")[1].split(":")[0] for line in done) == sorted(s.run_id for s in specs)
    assert [f"({k} of {n} runs finished" in line for k, line in enumerate(done, 1)] == [True] * n
    assert done[-1].endswith("100 % of the study's estimated steps)")
    r0 = json.loads((other.run_dir(specs[0]) / "run.json").read_text())
    assert f"H = {r0['stats']['H']['mean_Pa']:.4g} ± " in next(x for x in done if r0["run_id"] in x)
    for spec in plan_runs(study.cfg):
        ra = json.loads((study.run_dir(spec) / "run.json").read_text())
        rb = json.loads((other.run_dir(spec) / "run.json").read_text())
        assert ra["state_digest"] == rb["state_digest"]
        assert (study.run_dir(spec) / "timeseries.csv").read_bytes() == (other.run_dir(spec) /
                                                                          "timeseries.csv").read_bytes()


def _start(out: Path, *extra: str, sets: tuple[str, ...] = SETS, **popen) -> subprocess.Popen:
    args = [*CLI, "run", "--preset", "smoke", *(f"--set={s}" for s in sets), "--out", str(out), *extra]
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, **popen)


def _wait_for(path: Path, timeout: float = 120.0) -> None:
    deadline = time.monotonic() + timeout
    while not path.exists():
        assert time.monotonic() < deadline, f"{path} never appeared"
        time.sleep(0.05)


def _resume(out: Path) -> None:
    r = subprocess.run([*CLI, "run", "--resume", str(out), "--jobs", "2"], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr


def test_study_interrupted_by_sigint_resumes_to_the_same_summary(study: Study, tmp_path):
    out = tmp_path / "sigint"
    # SIGINT handled as at a terminal, whatever this test runner inherited: started in the
    # background by a script (`.ci/run &`), it has SIGINT ignored, and so would the study.
    p = _start(out, "--jobs", "1", preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    _wait_for(out / "bed" / "progress.json")  # the bed's preparation has begun (it takes about 5 s)
    time.sleep(1.0)
    os.killpg(p.pid, signal.SIGINT)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err.decode()
    assert b"resume" in err
    assert not (out / "summary.csv").exists()
    _resume(out)
    assert physics_columns(read_csv(out / "summary.csv")) == physics_columns(read_csv(study.out / "summary.csv"))


def test_study_killed_with_sigkill_resumes_to_the_same_summary(study: Study, tmp_path):
    """SIGKILL at three moments (during the bed, around the first runs, late), resuming
    in between; no file is ever half-written, so every resume succeeds."""
    out = tmp_path / "sigkill"
    args = [*CLI, "run", "--preset", "smoke", *(f"--set={s}" for s in SETS), "--out", str(out), "--jobs", "2"]
    for delay in (2.5, 2.0, 1.5):
        p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        time.sleep(delay)
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
        p.wait()
        args = [*CLI, "run", "--resume", str(out), "--jobs", "2"]
    _resume(out)
    assert physics_columns(read_csv(out / "summary.csv")) == physics_columns(read_csv(study.out / "summary.csv"))


def test_resume_refuses_a_different_configuration(study: Study, tmp_path):
    r = subprocess.run([*CLI, "run", "--resume", str(study.out), "--preset", "smoke", "--set", "seed=99"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert "seed: 1 -> 99" in r.stderr and "Traceback" not in r.stderr


def test_sigterm_to_the_main_process_checkpoints_the_workers_and_resumes_to_the_same_summary(study: Study,
                                                                                             tmp_path):
    """What a batch scheduler does: SIGTERM to the job's main process only. The smoke runs
    are short (a fast machine ran all four in 0.3 s), so the signal is sent as the longest
    has begun; wherever it lands, from the runs to the report, the exit is 130 and the
    resumed study's summary the same."""
    out = tmp_path / "sigterm"
    p = _start(out, "--jobs", "2")
    first = longest_first(study.cfg, plan_runs(study.cfg))[0]
    _wait_for(out / "runs" / first.run_id / "progress.json")  # written as the run begins
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err.decode()
    _resume(out)
    assert physics_columns(read_csv(out / "summary.csv")) == physics_columns(read_csv(study.out / "summary.csv"))


def test_sigterm_stops_the_workers_of_a_study_started_with_sigint_ignored(tmp_path):
    """A study started in the background by a script (`indentdem run ... &`, nohup) starts
    with SIGINT ignored, and so would its workers: SIGTERM to the main process must still
    stop the two runs under way, checkpointed, rather than wait for them to finish, and
    no worker may go on to a run it was sent but had not begun."""
    out = tmp_path / "background"
    sets = (*SETS, "indent.zeta=0.002")  # each run now takes 10 s or more
    p = _start(out, "--jobs", "2", sets=sets, preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_IGN))
    cfg = load_config("smoke", sets=sets)
    first_two = longest_first(cfg, plan_runs(cfg))[:2]
    for s in first_two:
        _wait_for(out / "runs" / s.run_id / "progress.json")
    time.sleep(0.5)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err.decode()
    runs = {r.name: sorted(f.name for f in r.iterdir()) for r in (out / "runs").iterdir()}
    assert sorted(runs) == sorted(s.run_id for s in first_two), runs  # no other run began
    for name, files in runs.items():
        assert "run.ckpt" in files and "run.json" not in files, (name, files)  # stopped mid-way


def test_an_interrupt_caught_from_string_code_still_exits_130_under_python_m(tmp_path):
    """CPython kills a ``python -m`` process with SIGINT at exit when a KeyboardInterrupt
    left code run from a string, even one caught since (a dataclass being created while a
    module imports, when the SIGTERM lands): the CLI must still exit 130."""
    (tmp_path / "interrupted_in_exec.py").write_text(
        "from indentdem.cli import handled\n"
        "@handled\n"
        "def command():\n"
        "    exec('raise KeyboardInterrupt')\n"
        "command()\n"
    )
    r = subprocess.run([sys.executable, "-m", "interrupted_in_exec"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=60)
    assert r.returncode == 130, (r.returncode, r.stderr)
    assert "interrupted" in r.stderr and "Traceback" not in r.stderr
