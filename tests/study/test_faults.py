"""Faults lose nothing already computed: SIGKILL at random moments, a failing writer,
an unstable run."""

from __future__ import annotations

import csv
import errno
import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from indentdem import Simulation
from indentdem.config import load_config
from indentdem.errors import OutputError
from indentdem.io import atomic
from indentdem.study import Study

CLI = [sys.executable, "-m", "indentdem.cli"]
SETS = ("output.checkpoint_interval_s=0.3",)


def physics(out: Path) -> list[dict]:
    with open(out / "summary.csv") as f:
        return [{k: v for k, v in r.items() if k != "wall_s"} for r in csv.DictReader(f)]


@pytest.fixture(scope="module")
def reference(tmp_path_factory) -> Path:
    s = Study.create(load_config("smoke", sets=SETS), tmp_path_factory.mktemp("ref") / "results")
    s.run(jobs=1, threads=1, log=lambda m: None)
    return s.out


@pytest.fixture(scope="module")
def cli_timing(tmp_path_factory) -> tuple[float, float]:
    """Wall times (s) of starting the command line (importing it) and of the uninterrupted
    smoke study through it, as the kill test runs it; the kill moments are drawn from them,
    so they fall throughout the study on a fast machine and a slow one alike."""
    t0 = time.monotonic()
    subprocess.run([sys.executable, "-c", "import indentdem.cli"], check=True, timeout=120)
    startup = time.monotonic() - t0
    t0 = time.monotonic()
    out = tmp_path_factory.mktemp("timed") / "results"
    subprocess.run([*CLI, "run", "--preset", "smoke", *(f"--set={s}" for s in SETS), "--out", str(out),
                    "--jobs", "2"], check=True, capture_output=True, timeout=300)
    return startup, time.monotonic() - t0


def assert_every_file_whole(out: Path) -> None:
    """Each results file parses completely (temporary files of an interrupted write aside)."""
    for f in out.rglob("*"):
        if not f.is_file() or f.name.startswith(".") or f.name.endswith(".tmp"):
            continue
        if f.suffix == ".json":
            json.loads(f.read_text())
        elif f.suffix == ".csv":
            with open(f) as fh:
                rows = list(csv.reader(fh))
            assert rows and all(len(r) == len(rows[0]) for r in rows), f
        elif f.suffix == ".ckpt":
            Simulation.load(f)
        elif f.suffix in (".vtp", ".pvd", ".svg"):
            import xml.etree.ElementTree as ET

            ET.parse(f)


def test_sigkill_at_ten_random_moments_loses_nothing(reference, cli_timing, tmp_path):
    """Ten kills at random moments (seeded), each followed by a resume that is killed
    again, five while the bed is prepared and five after it; every file is whole after
    every kill, and the final summary equals the uninterrupted one."""
    rng = random.Random(2026)
    out = tmp_path / "killed"
    bed_done = out / "bed" / "bed.json"
    args = [*CLI, "run", "--preset", "smoke", *(f"--set={s}" for s in SETS), "--out", str(out), "--jobs", "2"]
    startup, study = cli_timing
    kills = {"bed": 0, "after the bed": 0}
    for trial in range(10):
        p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
        if trial < 5:
            # past the start-up, a little of the bed's preparation (a third of the study)
            time.sleep(startup + rng.uniform(0.0, 0.08) * study)
        else:
            deadline = time.monotonic() + 300
            while not bed_done.exists() and p.poll() is None:
                assert time.monotonic() < deadline, "the bed was never prepared"
                time.sleep(0.02)
            time.sleep(rng.uniform(0.0, 0.1) * study)
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
            kills["after the bed" if bed_done.exists() else "bed"] += 1
        p.wait()
        if (out / "config.toml").exists():
            assert_every_file_whole(out)
            args = [*CLI, "run", "--resume", str(out), "--jobs", "2"]
    assert kills["bed"] >= 2 and kills["after the bed"] >= 2, kills  # kills really fell throughout the study
    r = subprocess.run(args, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    assert physics(out) == physics(reference)
    assert_every_file_whole(out)


def test_a_failing_writer_loses_no_earlier_result_and_says_what_happened(reference, tmp_path, monkeypatch):
    cfg = load_config("smoke", sets=SETS)
    study = Study.create(cfg, tmp_path / "disk-full")
    real = atomic.write_bytes

    def full(path, data):
        if Path(path).name == "timeseries.csv" and "gstar4_zeta0.25" in str(path):
            raise OutputError(f"could not write {path}: {os.strerror(errno.ENOSPC)}; files written before are intact")
        real(path, data)

    monkeypatch.setattr(atomic, "write_bytes", full)
    with pytest.raises(OutputError, match="No space left on device"):
        study.run(jobs=1, threads=1, log=lambda m: None)
    done = sorted(p.parent.name for p in (study.out / "runs").glob("*/run.json"))
    # Longest runs first: the two slower ones ran before the failing one and are intact.
    assert done == ["00_gstar0.5_zeta0.5", "01_gstar1.5_zeta0.5"]
    assert_every_file_whole(study.out)
    monkeypatch.setattr(atomic, "write_bytes", real)
    study.run(jobs=1, threads=1, log=lambda m: None)  # space again: resume finishes it
    assert physics(study.out) == physics(reference)


def test_the_atomic_writer_reports_the_os_error_and_keeps_the_old_file(tmp_path):
    target = tmp_path / "a.json"
    atomic.write_json(target, {"v": 1})
    with pytest.raises(OutputError, match="could not write .*a.json/x"):
        atomic.write_bytes(tmp_path / "a.json" / "x", b"")  # a file where a folder should be
    assert json.loads(target.read_text()) == {"v": 1}


def test_an_instability_stops_the_run_keeps_its_last_checkpoint_and_a_resume_finishes(reference, tmp_path,
                                                                                    monkeypatch):
    """The engine's guard (tested on its own in tests/unit/test_instability.py) raises
    InstabilityError; here one is injected in the middle of a run: the run stops with it,
    its last checkpoint stays good, and a resume gives the uninterrupted result."""
    from indentdem.errors import InstabilityError

    study = Study.create(load_config("smoke", sets=("output.checkpoint_interval_s=1e-9",)), tmp_path / "unstable")
    real = Simulation.run_until
    calls = {"n": 0}

    def flaky(self, conditions, *, max_steps, chunk=500):
        if self.n_walls == 4:  # a run (base, die, piston, indenter)
            calls["n"] += 1
            if calls["n"] == 6:
                raise InstabilityError("particle 7 moves 1e-3 m in one step at step 123 (injected)")
        return real(self, conditions, max_steps=max_steps, chunk=chunk)

    monkeypatch.setattr(Simulation, "run_until", flaky)
    with pytest.raises(InstabilityError, match=r"00_gstar0.5_zeta0.5: particle 7 .*injected.*run\.ckpt"):
        study.run(jobs=1, threads=1, log=lambda m: None)
    ckpt = next((study.out / "runs").glob("*/run.ckpt"))
    state = json.loads(Simulation.load(ckpt).user_state)
    assert 0 < state["next_k"] < 16  # saved part way through the run
    monkeypatch.setattr(Simulation, "run_until", real)
    study.run(jobs=1, threads=1, log=lambda m: None)
    assert physics(study.out) == physics(reference)


def test_an_interrupt_arriving_as_an_event_is_met_saves_no_inconsistent_checkpoint(reference, tmp_path,
                                                                                  monkeypatch):
    """Ctrl-C can land just as the engine returns "the sample depth is reached", before
    the protocol sees it. A checkpoint saved there would resume with the event already
    met and no contact forces of a last step (a loaded checkpoint has none), so the bin
    stress of that sample would read zero. The driver must ask the engine and not save."""
    study = Study.create(load_config("smoke", sets=("output.checkpoint_interval_s=1e-9",)), tmp_path / "race")
    real = Simulation.run_until
    calls = {"n": 0}

    def interrupted_on_return(self, conditions, *, max_steps, chunk=500):
        out = real(self, conditions, max_steps=max_steps, chunk=chunk)
        if self.n_walls == 4 and out[1] is not None and max_steps > 0:
            calls["n"] += 1
            if calls["n"] == 8:
                raise KeyboardInterrupt  # as the signal handler would, right after the call
        return out

    monkeypatch.setattr(Simulation, "run_until", interrupted_on_return)
    with pytest.raises(KeyboardInterrupt):
        study.run(jobs=1, threads=1, log=lambda m: None)
    monkeypatch.setattr(Simulation, "run_until", real)
    study.run(jobs=1, threads=1, log=lambda m: None)
    assert physics(study.out) == physics(reference)
    for spec_dir in (study.out / "runs").iterdir():
        ref = (reference / "runs" / spec_dir.name / "timeseries.csv").read_bytes()
        assert (spec_dir / "timeseries.csv").read_bytes() == ref
