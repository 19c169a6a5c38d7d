"""The whole study (SPEC §1, §3–§5): prepare the bed once, then every speed of the sweep
and the time-step study from that bed, in parallel processes, into a results folder.

Results folder::

    config.toml            the resolved configuration (a resume must match it)
    bed/                   bed.ckpt, bed.json (prepare.ckpt while preparing)
    runs/<id>/             timeseries.csv, run.json (run.ckpt while running)
    summary.csv            one row per run, in plan order
    study.json             timings and software versions

Runs go through any :class:`concurrent.futures.Executor`: a process pool by default
(``jobs`` processes), or a Dask cluster's executor. A run's result does not depend on
where it ran, on ``jobs`` or on the threads it used (the engine is bitwise reproducible).
"""

from __future__ import annotations

import concurrent.futures as cf
import math
import multiprocessing
import os
import platform
import signal
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from indentdem import protocol
from indentdem.config import StudyConfig, differences, load_resolved, parse_toml, validate
from indentdem.errors import StudyError
from indentdem.io import atomic
from indentdem.progress import hms
from indentdem.protocol import RunSpec

SUMMARY_COLUMNS = (
    "run_id", "speed_m_s", "gamma_star", "zeta", "H_mean_Pa", "H_std_Pa", "sigma_hyd_mean_Pa", "sigma_hyd_std_Pa",
    "tau_D_mean_Pa", "tau_D_std_Pa", "steps", "wall_s",
)


def plan_runs(cfg: StudyConfig) -> list[RunSpec]:
    """The sweep (every γ* at the sweep's ζ), then the time-step study (its γ* at each of its
    ζ, unless the sweep already holds that run)."""
    pairs = [(g, cfg.indent.zeta) for g in cfg.indent.gamma_star]
    for z in cfg.timestep_study.zeta:
        if (cfg.timestep_study.gamma_star, z) not in pairs:
            pairs.append((cfg.timestep_study.gamma_star, z))
    return [RunSpec(f"{k:02d}_gstar{g:g}_zeta{z:g}", g, z) for k, (g, z) in enumerate(pairs)]


def estimated_steps(cfg: StudyConfig, spec: RunSpec, dt_over_zeta: float) -> float:
    """Steps of a run: its travel (gap + h_max) over v·Δt."""
    travel = cfg.indent.start_gap_m + cfg.indent.max_h_over_r * cfg.indenter_radius
    return travel / spec.speed(cfg) / (spec.zeta * dt_over_zeta)


def longest_first(cfg: StudyConfig, specs: list[RunSpec]) -> list[RunSpec]:
    """The order in which a study starts its runs: by estimated steps, most first (ties in
    plan order), so that the last to finish is short."""
    return sorted(specs, key=lambda s: -estimated_steps(cfg, s, cfg.dt_over_zeta))


#: Parallel efficiency of a run on T threads relative to T single-thread runs (measured:
#: 1.85–1.95 from 1 to 2 threads on the 29 000-particle bed). Against two single-thread
#: runs going at once, which share the L3 cache and the memory bus
#: (benches/layout_two_cores.sh), one 2-thread run did 1.00–1.37x their work (median 1.20,
#: 8 rounds) in one sitting on an AMD EPYC VM and 0.69–1.15x (median 0.87, 18
#: rounds, the 29 000 bed and a paper run's state) in the next: no clear case for giving
#: up two jobs. On the quick preset's 3 000 particles two jobs were clearly faster (the
#: sweep 44–45 s against 55–60 s as one 2-thread job).
THREAD_EFFICIENCY = 0.93


def makespan(work: list[float], jobs: int, threads: int) -> float:
    """Wall time (in single-thread step units) of runs of ``work`` steps, longest first, on
    ``jobs`` processes of ``threads`` threads each (greedy: each run to the first free job)."""
    speed = threads * (THREAD_EFFICIENCY if threads > 1 else 1.0)
    free = [0.0] * jobs
    for w in sorted(work, reverse=True):
        k = free.index(min(free))
        free[k] += w / speed
    return max(free, default=0.0)


def best_layout(work: list[float], cores: int, threads: int | None = None) -> tuple[int, int]:
    """The (jobs, threads per run) that finishes ``work`` soonest on ``cores`` cores: many
    short runs favour parallel processes, one dominant run (the paper's slowest speed)
    favours giving it every thread."""
    options = [(j, threads or max(1, cores // j)) for j in range(1, max(1, len(work)) + 1) if j <= cores]
    return min(options or [(1, threads or cores)], key=lambda jt: (makespan(work, *jt), jt[0]))


#: In a worker of the study's own process pool: set once the study is stopping.
_STOP = None


def _worker_init(stop=None) -> None:
    global _STOP
    _STOP = stop
    # SIGTERM (a scheduler's warning) checkpoints and stops a run as Ctrl-C does. SIGINT,
    # which the main process sends its workers to stop them, too: a process started in
    # the background by a script (`indentdem run ... &`, nohup) starts with SIGINT
    # ignored, and the workers would inherit that and run on.
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    signal.signal(signal.SIGINT, signal.default_int_handler)


def _indent_task(config_toml: str, spec: tuple, bed_dir: str, run_dir: str, threads: int) -> dict:
    """One run, in whatever process or machine the executor chose (picklable arguments)."""
    if _STOP is not None and _STOP.is_set():
        # A worker stopped in one run goes on to the next it was sent: start none.
        raise KeyboardInterrupt
    cfg = validate(parse_toml(config_toml, "config.toml"), "config.toml")
    return protocol.run_indentation(cfg, RunSpec(*spec), bed_dir, run_dir, threads=threads)


@dataclass
class Study:
    """A study in a results folder."""

    cfg: StudyConfig
    out: Path

    @classmethod
    def create(cls, cfg: StudyConfig, out: str | Path) -> Study:
        """A new results folder (refuses one that already holds a study)."""
        out = Path(out)
        if (out / "config.toml").exists():
            raise StudyError(f"{out} already holds a study; continue it with `indentdem run --resume {out}` "
                             "or choose another --out")
        try:
            out.mkdir(parents=True, exist_ok=True)
            probe = out / ".write-test"
            probe.write_text("")
            probe.unlink()
        except OSError as e:
            raise StudyError(f"cannot write the results folder {out}: {e.strerror or e}") from None
        atomic.write_text(out / "config.toml", cfg.to_toml())
        return cls(cfg, out)

    @classmethod
    def open(cls, out: str | Path, expected: StudyConfig | None = None) -> Study:
        """An existing results folder; with ``expected``, refuse if its configuration differs."""
        out = Path(out)
        if not (out / "config.toml").exists():
            raise StudyError(f"{out} holds no study (no config.toml); start one with `indentdem run --out {out}`")
        cfg = load_resolved(out / "config.toml")
        if expected is not None:
            diff = differences(cfg, expected)
            if diff:
                raise StudyError(f"{out} was made with a different configuration; refusing to resume. "
                                 "Differing keys (results folder -> given):\n  " + "\n  ".join(diff))
        return cls(cfg, out)

    @property
    def bed_dir(self) -> Path:
        return self.out / "bed"

    def run_dir(self, spec: RunSpec) -> Path:
        return self.out / "runs" / spec.run_id

    def prepare(self, threads: int = 0) -> dict:
        return protocol.prepare_bed(self.cfg, self.bed_dir, threads=threads)

    def finished(self, spec: RunSpec) -> bool:
        return (self.run_dir(spec) / "run.json").exists()

    def run(self, *, jobs: int | None = None, threads: int | None = None, executor: cf.Executor | None = None,
            log: Callable[[str], None] | None = None) -> list[dict]:
        """Prepare the bed (or reuse it) and run every unfinished run; write the summary."""
        log = log or (lambda m: print(m, file=sys.stderr, flush=True))
        t0 = time.monotonic()
        cores = os.cpu_count() or 1
        specs = plan_runs(self.cfg)
        todo = [s for s in specs if not self.finished(s)]
        bed = self.prepare(threads=threads or 0)  # the bed alone: all cores unless told
        protocol.check_bin_fits(self.cfg, bed)
        log(f"bed: {bed['particles']} particles, height {1e3 * bed['bed_height_m']:.2f} mm, packing "
            f"{bed['packing_fraction']:.3f}, base force / weight {bed['base_force_over_weight']:.5f}")
        todo = longest_first(self.cfg, todo)
        est = {s.run_id: estimated_steps(self.cfg, s, self.cfg.dt_over_zeta) for s in specs}
        work = [est[s.run_id] for s in todo]
        if jobs is None and executor is None:
            jobs = best_layout(work, cores, threads)[0]
        jobs = min(max(1, jobs or cores), max(1, len(todo)))
        threads = threads or max(1, cores // jobs)
        if todo:
            log(f"{len(todo)} runs to do ({len(specs) - len(todo)} already finished), {jobs} at a time, "
                f"{threads} thread(s) each")
        toml = self.cfg.to_toml()
        args = [(toml, (s.run_id, s.gamma_star, s.zeta), str(self.bed_dir), str(self.run_dir(s)), threads)
                for s in todo]
        done = {s.run_id for s in specs} - {s.run_id for s in todo}

        def log_finished(run: dict) -> None:
            done.add(run["run_id"])
            share = sum(est[i] for i in done) / sum(est.values())
            log(f"[{time.strftime('%H:%M:%S')}] {finished_line(run)} ({len(done)} of {len(specs)} runs finished, "
                f"{100 * share:.0f} % of the study's estimated steps)")

        if executor is None and jobs == 1:
            for a in args:
                log_finished(_indent_task(*a))
        else:
            own = executor is None
            spawn = multiprocessing.get_context("spawn")
            stop = spawn.Event() if own else None
            ex = executor or cf.ProcessPoolExecutor(
                max_workers=jobs, mp_context=spawn, initializer=_worker_init, initargs=(stop,)
            )
            try:
                futures = [ex.submit(_indent_task, *a) for a in args]
                for f in cf.as_completed(futures):
                    log_finished(f.result())
            except BaseException:
                if own:
                    stop.set()  # before the SIGINT, so that no worker starts another run
                    _interrupt_workers(ex)
                    ex.shutdown(wait=True, cancel_futures=True)
                raise
            if own:
                ex.shutdown(wait=True)
        rows = self.write_summary(specs)
        self._write_study_json(bed, time.monotonic() - t0, jobs, threads)
        return rows

    def write_summary(self, specs: list[RunSpec]) -> list[dict]:
        rows = []
        for s in specs:
            r = protocol.read_run(self.run_dir(s))
            st = r["stats"]
            rows.append({
                "run_id": r["run_id"], "speed_m_s": r["speed_m_s"], "gamma_star": r["gamma_star"],
                "zeta": r["zeta"], "H_mean_Pa": st["H"]["mean_Pa"], "H_std_Pa": st["H"]["std_Pa"],
                "sigma_hyd_mean_Pa": st["sigma_hyd"]["mean_Pa"], "sigma_hyd_std_Pa": st["sigma_hyd"]["std_Pa"],
                "tau_D_mean_Pa": st["tau_D"]["mean_Pa"], "tau_D_std_Pa": st["tau_D"]["std_Pa"],
                "steps": r["steps"], "wall_s": r["wall_s"],
            })
        rows = [{c: _num(r[c]) for c in SUMMARY_COLUMNS} for r in rows]
        atomic.write_csv(self.out / "summary.csv", SUMMARY_COLUMNS, [[r[c] for c in SUMMARY_COLUMNS] for r in rows])
        return rows

    def _write_study_json(self, bed: dict, wall_s: float, jobs: int, threads: int) -> None:
        from importlib.metadata import version

        atomic.write_json(self.out / "study.json", {
            "config": self.cfg.name,
            "last_session_wall_s": wall_s,
            "bed_wall_s": bed.get("wall_s"),
            "jobs": jobs,
            "threads_per_run": threads,
            "cores": os.cpu_count(),
            "versions": {"indentdem": version("indentdem"), "python": platform.python_version(),
                         "platform": platform.platform()},
        })


def finished_line(run: dict) -> str:
    """One line on a finished run (its run.json): the window's hardness, its length and speed."""
    h = run["stats"]["H"]
    rate = run.get("particle_steps_per_s")
    return (f"{run['run_id']}: H = {h['mean_Pa']:.4g} ± {h['std_Pa']:.3g} Pa, {run['steps']:,} steps in "
            f"{hms(run['wall_s'])}" + (f" ({rate / 1e6:.2f} M particle-steps/s)" if rate else ""))


def _num(x):
    return float("nan") if x is None else x


def _interrupt_workers(ex: cf.Executor) -> None:
    """Ask a process pool's workers to checkpoint and stop (SIGINT), as Ctrl-C on a terminal does."""
    for p in list(getattr(ex, "_processes", {}).values() or []):
        try:
            os.kill(p.pid, signal.SIGINT)
        except (OSError, AttributeError):
            pass
