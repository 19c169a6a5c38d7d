"""The protocol of SPEC §3: generate, settle, consolidate (and relax), indent.

Each stage ends at its event, tested by the engine after every step
(:meth:`Simulation.run_until`). The protocol's own progress (stage, start steps, the
samples taken so far) is kept as JSON in the simulation's ``user_state``, which every
checkpoint saves together with the state: a checkpoint always holds a consistent pair,
and a stage or run resumed from it continues bitwise as if never stopped.

Files:
- ``bed/prepare.ckpt`` while the bed is prepared; ``bed/bed.ckpt`` and ``bed/bed.json``
  once it is (written last: their presence means the bed is finished);
- ``runs/<id>/run.ckpt`` while a run indents; ``timeseries.csv`` and ``run.json`` (last)
  once it is finished.
"""

from __future__ import annotations

import json
import math
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from indentdem import _core
from indentdem.config import StudyConfig
from indentdem.errors import InstabilityError, StudyError
from indentdem.io import atomic
from indentdem.measure import deviatoric, hardness, hydrostatic, principal_stresses, window_stats
from indentdem.progress import PROGRESS_FILE, ProgressFile
from indentdem.simulation import Simulation
from indentdem.snapshots import write_collection, write_snapshot

G = 9.81  # m/s², along −z (SPEC)
BASE, DIE = 0, 1  # wall ids of the prepared bed
TIMESERIES_COLUMNS = (
    "t_s", "h_m", "h_over_r", "F_N", "H_Pa", "sigma_xx_Pa", "sigma_yy_Pa", "sigma_zz_Pa", "sigma_xy_Pa",
    "sigma_xz_Pa", "sigma_yz_Pa", "sigma_1_Pa", "sigma_2_Pa", "sigma_3_Pa", "sigma_hyd_Pa", "tau_D_Pa",
    "n_in_bin", "ke_J", "contacts",
)


class Driver:
    """Advances a simulation to events in chunks: reports progress after each chunk and
    checkpoints (with the protocol state) every ``interval_s`` wall seconds and on
    Ctrl-C/SIGTERM."""

    def __init__(self, sim: Simulation, state: dict, ckpt: Path, interval_s: float, progress: ProgressFile):
        self.sim, self.state, self.ckpt, self.interval_s, self.progress = sim, state, ckpt, interval_s, progress
        self._last_save = time.monotonic()
        self._t_start = time.monotonic()
        self.wall_s0 = float(state.get("wall_s", 0.0))
        # Steps per outer chunk: about 2·10⁶ particle-steps (well under a second).
        self.chunk = max(200, 2_000_000 // max(1, sim.n_particles))

    def wall_s(self) -> float:
        """Compute seconds spent on this stage or run, over all sessions."""
        return self.wall_s0 + time.monotonic() - self._t_start

    def save(self) -> None:
        self.state["wall_s"] = self.wall_s()
        self.sim.user_state = json.dumps(self.state)
        self.sim.save_checkpoint(self.ckpt)
        self._last_save = time.monotonic()

    def maybe_save(self) -> None:
        """Checkpoint if the interval has passed (call only where no event is pending)."""
        if time.monotonic() - self._last_save > self.interval_s:
            self.save()

    def advance(self, conditions, max_steps: int, report) -> tuple[int, int | None]:
        """Step until a condition holds or ``max_steps``; ``report()`` gives the progress fields."""
        taken = 0
        try:
            while True:
                n = min(self.chunk, max_steps - taken)
                steps, hit = self.sim.run_until(conditions, max_steps=n)
                taken += steps
                self.progress.update(steps=self.sim.step_count, t_s=self.sim.time, **report())
                if hit is not None or taken >= max_steps:
                    return taken, hit
                self.maybe_save()
        except InstabilityError as e:
            raise InstabilityError(
                f"{self.progress.label}: {e}. Nothing is saved after the last good checkpoint ({self.ckpt}, if any; "
                "earlier stages and runs are intact). The run is deterministic, so the same configuration fails "
                "the same way: change it (e.g. a smaller ζ) and start a new study."
            ) from None
        except KeyboardInterrupt:
            # The engine stops only at step boundaries. Save for a resume unless an event is
            # pending (met but not acted on: the interrupt can arrive just as the engine
            # returns it), asking the engine itself, which tests without stepping.
            if self.sim.run_until(conditions, max_steps=0)[1] is None:
                self.save()
            raise


# ----- building ----------------------------------------------------------------------


def _die_radius(cfg: StudyConfig) -> float:
    return 0.5 * cfg.die.diameter_m


def generate(cfg: StudyConfig, threads: int = 0) -> tuple[Simulation, dict]:
    """Stage 1: particles in a loose column in the die (packing ≤ cfg.generate), at rest."""
    d = cfg.particles.size_distribution
    radius = _die_radius(cfg)
    pos, radii, top, phi = _core.generate_column(
        cfg.seed, cfg.particles.count, list(d.diameters_m), list(d.frequencies_percent), [0.0, 0.0, 0.0], radius,
        0.0, cfg.generate.packing_fraction,
    )
    margin = 2.0 * max(d.diameters_m)
    sim = Simulation(
        positions=pos, radii=radii, density=cfg.particles.density_kg_m3,
        interactions=cfg.interaction.to_interaction(), dt=1.0,
        domain=((-radius - margin, -radius - margin, -margin), (radius + margin, radius + margin, top + margin)),
        skin=cfg.engine.skin_m, sort_every=cfg.engine.sort_every, seed=cfg.seed, threads=threads,
    )
    wall = cfg.walls.to_material()
    sim.add_plane("base", point=(0, 0, 0), normal=(0, 0, 1), material=wall)
    sim.add_cylinder("die", center=(0, 0, 0), radius=radius, material=wall)
    return sim, {"column_height_m": float(top), "column_packing_fraction": float(phi)}


def top_of_bed(sim: Simulation) -> float:
    """Highest point of any particle [m]."""
    return float(np.max(sim.positions[:, 2] + sim.radii))


def surface_height(sim: Simulation, die_radius: float) -> float:
    """Height of the bed surface [m]: the mean over a grid of square cells (edge two
    largest diameters) inside the die of the highest particle top in each cell."""
    x, r = sim.positions, sim.radii
    cell = 4.0 * float(r.max())
    inside = np.hypot(x[:, 0], x[:, 1]) < die_radius - cell
    if not inside.any():
        return top_of_bed(sim)
    keys = np.floor(x[inside, :2] / cell).astype(np.int64)
    tops = x[inside, 2] + r[inside]
    best: dict[tuple[int, int], float] = {}
    for k, t in zip(map(tuple, keys), tops):
        if t > best.get(k, -math.inf):
            best[k] = float(t)
    return float(np.mean(sorted(best.values())))


#: Steps over which the base force of a bed at rest is averaged (on a copy of the bed).
BASE_FORCE_STEPS = 2000


def mean_base_force(sim: Simulation, steps: int = BASE_FORCE_STEPS) -> float:
    """Mean upward force on the base over the next ``steps`` steps of a copy of ``sim`` [N].

    A bed at rest by the rest criteria still vibrates a little, so the force on the base at
    one step differs from the weight by Σ m·a_z (about 1 % for the smoke bed); its mean over
    a couple of thousand steps is the weight the base carries. ``sim`` is not advanced."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "copy.ckpt"
        sim.save_checkpoint(path)
        copy = Simulation.load(path, threads=sim.threads)
    return -float(copy.mean_wall_force(BASE, steps)[2])


def bed_summary(sim: Simulation, cfg: StudyConfig) -> dict:
    radius = _die_radius(cfg)
    h = surface_height(sim, radius)
    volume = float(np.sum(4.0 / 3.0 * math.pi * sim.radii**3))
    weight = float(np.sum(sim.masses)) * G
    base_force = mean_base_force(sim)
    return {
        "particles": sim.n_particles,
        "bed_height_m": h,
        "top_of_bed_m": top_of_bed(sim),
        "packing_fraction": volume / (math.pi * radius**2 * h),
        "total_weight_N": weight,
        "base_force_N": base_force,
        "base_force_over_weight": base_force / weight,
        "base_force_now_N": -float(sim.wall(BASE).force[2]),
        "kinetic_energy_J": sim.kinetic_energy(),
        "max_speed_m_s": sim.max_speed(),
        "contacts_per_particle": 2.0 * sim.contact_count / sim.n_particles,
    }


# ----- preparing the bed (stages 1–3) ------------------------------------------------


def _rest(cfg: StudyConfig) -> tuple:
    return ("at_rest", cfg.settle.ke_per_particle_J, cfg.settle.max_speed_m_s)


def _settle_to_rest(drv: Driver, cfg: StudyConfig, stage: str) -> None:
    """Run until at rest (after a minimum time), within settle.max_time_s of this stage."""
    sim, st = drv.sim, drv.state
    start = st["stage_start_step"]
    t_start = st["stage_start_time_s"]
    min_steps = int(math.ceil(st.get("min_time_s", 0.0) / sim.dt))
    max_steps = int(math.ceil(cfg.settle.max_time_s / sim.dt))
    report = lambda: {"stage": stage, "ke_per_particle_J": sim.kinetic_energy() / sim.n_particles,  # noqa: E731
                      "max_speed_m_s": sim.max_speed()}
    done = sim.step_count - start
    if done < min_steps:
        drv.advance([], min_steps - done, report)
    done = sim.step_count - start
    _, hit = drv.advance([_rest(cfg)], max(0, max_steps - done), report)
    if hit is None:
        drv.save()
        raise StudyError(
            f"{stage}: the bed is not at rest after {sim.time - t_start:.4f} s simulated (settle.max_time_s = "
            f"{cfg.settle.max_time_s} s): kinetic energy per particle {sim.kinetic_energy() / sim.n_particles:.3e} J "
            f"(limit {cfg.settle.ke_per_particle_J:g}), largest speed {sim.max_speed():.3e} m/s (limit "
            f"{cfg.settle.max_speed_m_s:g}). Raise settle.max_time_s or the thresholds; the state is saved in "
            f"{drv.ckpt}"
        )


def _stage_snapshot(cfg: StudyConfig, sim: Simulation, st: dict, bed_dir: Path, stage: str) -> None:
    """ParaView files of the bed at the end of ``stage`` (if configured), and the collection."""
    if not cfg.output.vtk_stages:
        return
    folder = bed_dir / "vtk"
    entries = [e for e in st.setdefault("vtk", []) if not e[2].startswith(f"{stage}_")]
    entries += write_snapshot(sim, folder, stage, _die_radius(cfg))
    st["vtk"] = entries
    write_collection(folder, "bed", entries)


def _begin(st: dict, sim: Simulation, stage: str, **extra) -> None:
    st.update(stage=stage, stage_start_step=sim.step_count, stage_start_time_s=sim.time, **extra)


def prepare_bed(cfg: StudyConfig, bed_dir: str | Path, *, threads: int = 0) -> dict:
    """Stages 1–3 (or continue them from ``bed/prepare.ckpt``). Returns ``bed.json``'s content."""
    bed_dir = Path(bed_dir)
    if (bed_dir / "bed.json").exists() and (bed_dir / "bed.ckpt").exists():
        return json.loads((bed_dir / "bed.json").read_text())
    bed_dir.mkdir(parents=True, exist_ok=True)
    ckpt = bed_dir / "prepare.ckpt"
    progress = ProgressFile(bed_dir / PROGRESS_FILE, "bed")
    if ckpt.exists():
        sim = Simulation.load(ckpt, threads=threads)
        st = json.loads(sim.user_state)
    else:
        t0 = time.monotonic()
        sim, info = generate(cfg, threads)
        st = {"report": {"generate": {**info, "wall_s": time.monotonic() - t0}}}
        sim.dt = cfg.settle.zeta * sim.critical_time_step()
        _begin(st, sim, "settle", min_time_s=math.sqrt(2.0 * info["column_height_m"] / G))
    drv = Driver(sim, st, ckpt, cfg.output.checkpoint_interval_s, progress)
    rep = st["report"]
    radius = _die_radius(cfg)
    area = math.pi * radius**2

    if st["stage"] == "settle":
        _settle_to_rest(drv, cfg, "settle")
        rep["settle"] = {**_stage_numbers(drv, sim), **bed_summary(sim, cfg)}
        _stage_snapshot(cfg, sim, st, bed_dir, "settle")
        if cfg.consolidate.enabled:
            sim.dt = cfg.consolidate.zeta * sim.critical_time_step()
            z0 = top_of_bed(sim) + cfg.consolidate.start_gap_m
            piston = sim.add_plane("piston", point=(0, 0, z0), normal=(0, 0, -1), material=cfg.walls.to_material())
            window = max(1, math.ceil(cfg.consolidate.window_s / sim.dt))
            sim.set_piston_servo(piston, speed=cfg.consolidate.speed_m_s,
                                 target_force=cfg.consolidate.target_stress_Pa * area, window_steps=window)
            _begin(st, sim, "consolidate", piston=piston, piston_start_z_m=z0, wall_s=0.0)
        else:
            _begin(st, sim, "done", wall_s=0.0)
        drv = Driver(sim, st, ckpt, cfg.output.checkpoint_interval_s, progress)
        drv.save()

    if st["stage"] == "consolidate":
        piston = st["piston"]
        # Bound: ten round trips of the piston from its start height to the base.
        bound = int(math.ceil(20.0 * st["piston_start_z_m"] / cfg.consolidate.speed_m_s / sim.dt))

        def report() -> dict:
            s = sim.servo(piston)
            return {"stage": f"consolidate ({s['phase']})", "piston_stress_Pa": s["mean_force"] / area,
                    "fraction": min(1.0, max(0.0, s["mean_force"] / s["target_force"]))
                    if s["phase"] == "loading" else None}

        _, hit = drv.advance([("servo_done", piston)], bound - (sim.step_count - st["stage_start_step"]), report)
        s = sim.servo(piston)
        if hit is None:
            drv.save()
            raise StudyError(f"consolidate: the piston did not finish within {bound} steps (phase {s['phase']}, "
                             f"mean stress {s['mean_force'] / area:.4g} Pa); the state is saved in {ckpt}")
        rep["consolidate"] = {
            **_stage_numbers(drv, sim),
            "target_stress_Pa": cfg.consolidate.target_stress_Pa,
            "peak_piston_stress_Pa": s["peak_mean_force"] / area,
            "piston_travel_m": s["travel_at_peak"],
            "piston_final_force_N": float(sim.wall(piston).force[2]),
            "window_steps": s["window"],
        }
        _stage_snapshot(cfg, sim, st, bed_dir, "consolidate")
        sim.clear_servo(piston)
        sim.set_wall_velocity(piston, (0, 0, 0))
        sim.set_wall_enabled(piston, False)  # removed
        _begin(st, sim, "relax", min_time_s=0.0, wall_s=0.0)
        drv = Driver(sim, st, ckpt, cfg.output.checkpoint_interval_s, progress)
        drv.save()

    if st["stage"] == "relax":
        _settle_to_rest(drv, cfg, "relax")
        rep["relax"] = _stage_numbers(drv, sim)
        _stage_snapshot(cfg, sim, st, bed_dir, "relax")
        _begin(st, sim, "done", wall_s=0.0)

    summary = bed_summary(sim, cfg)
    stages = {k: rep[k] for k in ("generate", "settle", "consolidate", "relax") if k in rep}
    bed = {
        **summary,
        "peak_piston_stress_Pa": rep.get("consolidate", {}).get("peak_piston_stress_Pa"),
        "piston_travel_m": rep.get("consolidate", {}).get("piston_travel_m"),
        "simulated_time_s": sim.time,
        "steps": sim.step_count,
        "wall_s": sum(float(v.get("wall_s", 0.0)) for v in stages.values()),
        "stages": stages,
        "state_digest": sim.state_digest(),
    }
    sim.user_state = json.dumps({"stage": "done"})
    sim.save_checkpoint(bed_dir / "bed.ckpt")
    atomic.write_json(bed_dir / "bed.json", bed)
    progress.update(stage="done", steps=sim.step_count, t_s=sim.time, force=True, finished=True)
    ckpt.unlink(missing_ok=True)
    return bed


def _stage_numbers(drv: Driver, sim: Simulation) -> dict:
    st = drv.state
    return {"steps": sim.step_count - st["stage_start_step"], "simulated_time_s": sim.time - st["stage_start_time_s"],
            "dt_s": sim.dt, "wall_s": drv.wall_s()}


# ----- indentation (stage 4) ---------------------------------------------------------


@dataclass(frozen=True)
class RunSpec:
    """One indentation run of a study."""

    run_id: str
    gamma_star: float
    zeta: float
    #: An exact speed [m/s] (a run asked for by speed); otherwise it follows from γ*.
    speed_m_s: float | None = None

    def speed(self, cfg: StudyConfig) -> float:
        return self.speed_m_s if self.speed_m_s is not None else cfg.speed_of(self.gamma_star, G)


def indenter_start_height(sim: Simulation, r_i: float, gap: float) -> float:
    """Height of the indenter's centre [m] that leaves ``gap`` [m] between the sphere on the
    axis and the nearest particle below it."""
    x, r = sim.positions, sim.radii
    rho = np.hypot(x[:, 0], x[:, 1])
    reach = r_i + r
    under = rho < reach
    if not under.any():
        return top_of_bed(sim) + r_i + gap
    return float(np.max(x[under, 2] + np.sqrt(reach[under] ** 2 - rho[under] ** 2))) + gap


def sample(sim: Simulation, cfg: StudyConfig, indenter: int, z_contact: float) -> list[float]:
    """One row of the time series (SPEC §4), in TIMESERIES_COLUMNS order."""
    r_i = cfg.indenter_radius
    w = sim.wall(indenter)
    tip = float(w.point[2]) - r_i
    h = max(0.0, z_contact - float(w.point[2]))
    force = float(w.force[2])  # particles push the indenter up
    bx, by, bz = cfg.indent.bin_size_m
    sig, n_in = sim.bin_stress((0.0, 0.0, tip - 0.5 * bz), (bx, by, bz))
    s1, s2, s3 = principal_stresses(sig)
    sym = [[float(v) for v in row] for row in 0.5 * (sig + sig.T)]
    return [sim.time, h, h / r_i, force, hardness(force, h, cfg.indent.diameter_m),
            sym[0][0], sym[1][1], sym[2][2], sym[0][1], sym[0][2], sym[1][2], s1, s2, s3,
            hydrostatic(s1, s2, s3), deviatoric(s1, s2, s3), float(n_in), sim.kinetic_energy(),
            float(sim.contact_count + sim.wall_contact_count)]


def check_bin_fits(cfg: StudyConfig, bed: dict) -> None:
    """The stress bin must be shallower than the prepared bed (it starts at the bed's surface)."""
    depth = cfg.indent.bin_size_m[2]
    if depth >= bed["bed_height_m"]:
        raise StudyError(
            f"indent.bin_size_m = {list(cfg.indent.bin_size_m)}: the bin is {depth:g} m deep, not less than the "
            f"prepared bed's height {bed['bed_height_m']:.4g} m; use a shallower bin or more particles"
        )


def read_run(run_dir: str | Path) -> dict:
    """``run.json`` of a finished run."""
    path = Path(run_dir) / "run.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError) as e:
        raise StudyError(f"cannot read the result of run {Path(run_dir).name} ({path}): {e}") from None


def _vtk_every(cfg: StudyConfig, spec: RunSpec) -> int:
    """Samples between ParaView snapshots of this run (0: none)."""
    chosen = spec.speed_m_s is None and spec.zeta == cfg.indent.zeta and any(
        math.isclose(spec.gamma_star, g) for g in cfg.output.vtk_runs_gamma_star)
    if not chosen:
        return 0
    return max(1, round(cfg.output.vtk_every_h_over_r / cfg.indent.sample_every_h_over_r))


def run_indentation(cfg: StudyConfig, spec: RunSpec, bed_dir: str | Path, run_dir: str | Path, *,
                    threads: int = 0) -> dict:
    """Stage 4 for one speed and ζ (or continue it from ``run.ckpt``). Returns ``run.json``'s content."""
    run_dir = Path(run_dir)
    if (run_dir / "run.json").exists():
        return json.loads((run_dir / "run.json").read_text())
    run_dir.mkdir(parents=True, exist_ok=True)
    ckpt = run_dir / "run.ckpt"
    progress = ProgressFile(run_dir / PROGRESS_FILE, spec.run_id)
    v = spec.speed(cfg)
    r_i = cfg.indenter_radius
    if ckpt.exists():
        sim = Simulation.load(ckpt, threads=threads)
        st = json.loads(sim.user_state)
    else:
        check_bin_fits(cfg, json.loads((Path(bed_dir) / "bed.json").read_text()))
        sim = Simulation.load(Path(bed_dir) / "bed.ckpt", threads=threads)
        sim.dt = spec.zeta * sim.critical_time_step()
        z0 = indenter_start_height(sim, r_i, cfg.indent.start_gap_m)
        ind = sim.add_sphere("indenter", center=(0, 0, z0), radius=r_i, material=cfg.walls.to_material())
        sim.set_wall_velocity(ind, (0, 0, -v))
        st = {"phase": "approach", "indenter": ind, "z_start_m": z0, "start_step": sim.step_count,
              "start_time_s": sim.time, "samples": [], "next_k": 0, "z_contact_m": None, "wall_s": 0.0}
    drv = Driver(sim, st, ckpt, cfg.output.checkpoint_interval_s, progress)
    ind = st["indenter"]
    dh = cfg.indent.sample_every_h_over_r * r_i
    h_max = cfg.indent.max_h_over_r * r_i
    n_samples = int(math.floor(cfg.indent.max_h_over_r / cfg.indent.sample_every_h_over_r + 1e-9))
    travel_total = cfg.indent.start_gap_m + h_max
    vtk_every = _vtk_every(cfg, spec)

    def report() -> dict:
        z = float(sim.wall(ind).point[2])
        zc = st["z_contact_m"]
        return {"stage": st["phase"], "fraction": min(1.0, (st["z_start_m"] - z) / travel_total),
                "h_over_r": None if zc is None else max(0.0, zc - z) / r_i}

    if st["phase"] == "approach":
        bound = int(math.ceil(10.0 * (cfg.indent.start_gap_m + 2 * max(cfg.particles.size_distribution.diameters_m))
                              / v / sim.dt))
        _, hit = drv.advance([("wall_touched", ind)], bound - (sim.step_count - st["start_step"]), report)
        if hit is None:
            drv.save()
            raise StudyError(f"{spec.run_id}: the indenter did not touch the bed within {bound} steps")
        st["z_contact_m"] = float(sim.wall(ind).point[2])
        st["phase"] = "indent"
    while st["next_k"] <= n_samples:
        k = st["next_k"]
        target = st["z_contact_m"] - k * dh
        if k > 0:
            bound = int(math.ceil(10.0 * dh / v / sim.dt)) + 10
            _, hit = drv.advance([("wall_at_or_below", ind, target)], bound, report)
            if hit is None:
                drv.save()
                raise StudyError(f"{spec.run_id}: the indenter did not reach h/r_i = {k * dh / r_i:.4f} "
                                 f"within {bound} steps (is it moving?)")
        st["samples"].append(sample(sim, cfg, ind, st["z_contact_m"]))
        if vtk_every and (k % vtk_every == 0 or k == n_samples):
            entries = st.setdefault("vtk", [])
            entries += write_snapshot(sim, run_dir / "vtk", f"h{k:04d}", _die_radius(cfg))
            write_collection(run_dir / "vtk", spec.run_id, entries)
        st["next_k"] = k + 1
        drv.maybe_save()  # the sample is taken: state and protocol state agree
    st["phase"] = "done"

    rows = st["samples"]
    arr = np.array(rows, dtype=float)
    col = {c: arr[:, i] for i, c in enumerate(TIMESERIES_COLUMNS)}
    lo, hi = cfg.indent.window_h_over_r
    stats = {}
    for key, c in (("H", "H_Pa"), ("sigma_hyd", "sigma_hyd_Pa"), ("tau_D", "tau_D_Pa")):
        m, s = window_stats(col["h_over_r"], col[c], lo, hi)
        stats[key] = {"mean_Pa": m, "std_Pa": s}
    steps = sim.step_count - st["start_step"]
    wall = drv.wall_s()
    result = {
        "run_id": spec.run_id,
        "speed_m_s": v,
        "gamma_s": v / r_i,
        "gamma_star": spec.gamma_star,
        "zeta": spec.zeta,
        "dt_s": sim.dt,
        "steps": steps,
        "simulated_time_s": sim.time - st["start_time_s"],
        "wall_s": wall,
        "particle_steps_per_s": steps * sim.n_particles / wall if wall > 0 else None,
        "n_samples": len(rows),
        "indenter_start_z_m": st["z_start_m"],
        "contact_z_m": st["z_contact_m"],
        "window_h_over_r": [lo, hi],
        "stats": stats,
        "state_digest": sim.state_digest(),
    }
    table = [[int(x) if c in ("n_in_bin", "contacts") else x for c, x in zip(TIMESERIES_COLUMNS, r)] for r in rows]
    atomic.write_csv(run_dir / "timeseries.csv", TIMESERIES_COLUMNS, table)
    atomic.write_parquet(run_dir / "timeseries.parquet", TIMESERIES_COLUMNS, table)  # with the [parquet] extra
    atomic.write_json(run_dir / "run.json", result)  # last: its presence marks the run finished
    progress.update(stage="done", steps=sim.step_count, t_s=sim.time, fraction=1.0, force=True, finished=True)
    ckpt.unlink(missing_ok=True)
    return result
