"""``indentdem bench``: time the engine on a settled bed of the paper's particles.

The bed: the paper's size distribution, density and contact law (SPEC §1) in a die of
45 mm for 29 000 particles (a smaller count scales the die so that the bed keeps the
same height-to-diameter ratio, D ∝ N^(1/3)), generated as a loose column, settled under
gravity with the full contact law at ζ = 1 until at rest, and cached on disk. The timed
part steps that bed at rest, with all its contacts active, at Δt = ζ·sqrt(m*/k*)
(ζ = 0.4 by default, 1.0e-7 s, the step the peer codes are timed with).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import resource
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from indentdem import _core
from indentdem.io.lammps import read_data
from indentdem.materials import PAPER_DENSITY, PAPER_INTERACTION, PAPER_SIZE_DISTRIBUTION, PAPER_WALL
from indentdem.simulation import Simulation

#: Bump when the bed recipe changes, so stale cached beds are not reused.
BED_RECIPE = 2  # 2: columns placed at random (was a jittered lattice)
PAPER_PARTICLES = 29_000
PAPER_DIE_DIAMETER = 0.045  # m


@dataclass(frozen=True)
class RestCriteria:
    """When a bed counts as settled.

    Attributes:
        ke_per_particle: mean kinetic energy per particle below this [J].
        max_speed: largest particle speed below this [m/s].
        max_time: give up settling after this much simulated time [s].
    """

    ke_per_particle: float = 1.0e-12
    max_speed: float = 5.0e-2
    max_time: float = 1.0


def die_diameter(n_particles: int) -> float:
    """Die diameter [m] that keeps the paper's bed height-to-diameter ratio for N particles."""
    return PAPER_DIE_DIAMETER * (n_particles / PAPER_PARTICLES) ** (1.0 / 3.0)


def cache_dir() -> Path:
    """Where settled beds are cached: ``$INDENTDEM_CACHE`` or ``~/.cache/indentdem``."""
    return Path(os.environ.get("INDENTDEM_CACHE", Path.home() / ".cache" / "indentdem"))


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _paper_simulation(positions, radii, die_radius: float, top: float, seed: int, threads: int,
                      allow_overlap: bool = False) -> Simulation:
    """The paper's particles and walls (base plane at z = 0, die of radius ``die_radius``)."""
    margin = 2.0e-3
    sim = Simulation(
        positions=positions, radii=radii, density=PAPER_DENSITY, interactions=PAPER_INTERACTION, dt=1.0,
        domain=((-die_radius - margin, -die_radius - margin, -margin),
                (die_radius + margin, die_radius + margin, 2.0 * top + margin)),
        seed=seed, threads=threads, allow_overlap=allow_overlap,
    )
    sim.add_plane("base", point=(0, 0, 0), normal=(0, 0, 1), material=PAPER_WALL)
    sim.add_cylinder("die", center=(0, 0, 0), radius=die_radius, material=PAPER_WALL)
    sim.dt = 1.0 * sim.critical_time_step()  # ζ = 1, as the paper settles
    return sim


def settle(sim: Simulation, rest: RestCriteria = RestCriteria(), log: Callable[[str], None] = _log,
           chunk: int = 2000) -> None:
    """Step until the bed is at rest by ``rest`` (or its time limit), logging progress."""
    n = sim.n_particles
    t0 = last = time.perf_counter()
    steps0 = sim.step_count
    while True:
        sim.step(chunk)
        ke = sim.kinetic_energy() / n
        vmax = sim.max_speed()
        if ke < rest.ke_per_particle and vmax < rest.max_speed:
            break
        if sim.time > rest.max_time:
            log(f"bench bed: not at rest after {sim.time:.3f} s simulated (KE/particle {ke:.2e} J, "
                f"v_max {vmax:.2e} m/s); using it as it is")
            break
        now = time.perf_counter()
        if now - last > 10.0:
            rate = (sim.step_count - steps0) * n / (now - t0)
            log(f"  settling: t = {sim.time * 1e3:.1f} ms, KE/particle = {ke:.2e} J, v_max = {vmax:.2e} m/s, "
                f"{rate / 1e6:.1f} M particle-steps/s")
            last = now
    log(f"bench bed: at rest after {sim.time * 1e3:.1f} ms simulated, {sim.step_count - steps0} steps, "
        f"{time.perf_counter() - t0:.0f} s; {2 * sim.contact_count / n:.2f} contacts per particle")


def build_bed(n_particles: int, seed: int, *, rest: RestCriteria = RestCriteria(),
              log: Callable[[str], None] = _log, threads: int = 0) -> Simulation:
    """Generate and settle a bed of the paper's particles (see the module docstring)."""
    d = PAPER_SIZE_DISTRIBUTION
    radius = 0.5 * die_diameter(n_particles)
    pos, radii, top, phi = _core.generate_column(
        seed, n_particles, list(d.diameters), list(d.frequencies), [0.0, 0.0, 0.0], radius, 0.0, 0.3
    )
    sim = _paper_simulation(pos, radii, radius, top, seed, threads)
    log(f"bench bed: {n_particles} particles, die {2e3 * radius:.2f} mm, column {1e3 * top:.1f} mm "
        f"(packing {phi:.3f}), settling at dt = {sim.dt:.3e} s")
    settle(sim, rest, log)
    return sim


def bed_from_file(path: Path, *, rest: RestCriteria = RestCriteria(), log: Callable[[str], None] = _log,
                  threads: int = 0) -> Simulation:
    """A bed read from a granular LAMMPS data file (e.g. the peers' settled bed), given the
    paper's contact law and walls (die radius from the file's box less 1 mm, as the peers
    use), and brought to rest under that law."""
    data = read_data(path)
    radius = PAPER_DIE_DIAMETER / 2 if np.isclose(data.box[1][0], 0.0235) else data.box[1][0] - 1.0e-3
    top = float((data.positions[:, 2] + data.radii).max())
    sim = _paper_simulation(data.positions, data.radii, radius, top, seed=0, threads=threads, allow_overlap=True)
    log(f"bench bed: {sim.n_particles} particles from {path}, relaxing under the paper's law at dt = {sim.dt:.3e} s")
    settle(sim, rest, log)
    return sim


def settled_bed(n_particles: int, seed: int, *, rebuild: bool = False, threads: int = 0,
                bed_file: Path | None = None, log: Callable[[str], None] = _log) -> Simulation:
    """The cached settled bed, built on first use."""
    if bed_file is not None:
        digest = hashlib.sha256(Path(bed_file).read_bytes()).hexdigest()[:16]
        path = cache_dir() / f"bench-bed-r{BED_RECIPE}-file-{digest}.ckpt"
    else:
        path = cache_dir() / f"bench-bed-r{BED_RECIPE}-n{n_particles}-s{seed}.ckpt"
    if path.exists() and not rebuild:
        log(f"bench bed: {path}")
        return Simulation.load(path, threads=threads)
    if bed_file is not None:
        sim = bed_from_file(Path(bed_file), log=log, threads=threads)
    else:
        sim = build_bed(n_particles, seed, log=log, threads=threads)
    path.parent.mkdir(parents=True, exist_ok=True)
    sim.save_checkpoint(path)
    log(f"bench bed: cached as {path}")
    return sim


def tiled_bed(bed: Simulation, copies: int, *, threads: int = 0) -> Simulation:
    """``copies`` of a settled bed side by side on the shared base, 2 mm apart, with every
    contact history: the same bed at ``copies``·N particles, for the scaling curve. The
    copies stand without their dies (an inner cylinder would hold every copy's particles);
    the cohesive bed keeps its shape over a benchmark's steps (``ke_per_particle_J`` of the
    result shows it)."""
    pitch = 2.0 * float(bed.wall(1).radius) + 2.0e-3
    k = math.ceil(math.sqrt(copies))
    offsets = [((i % k) * pitch, (i // k) * pitch, 0.0) for i in range(copies)]
    return bed.tiled(offsets, threads=threads)


def peak_rss_bytes() -> int:
    """Peak resident set size of this process [bytes] (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024


def run_bench(n_particles: int = PAPER_PARTICLES, steps: int = 2000, threads: int = 0, seed: int = 1,
              zeta: float = 0.4, warmup: int = 200, rebuild: bool = False, bed_file: Path | None = None,
              tiles: int | None = None, pair_kernel: str | None = None) -> dict:
    """Time ``steps`` steps of the settled bed, or of ``tiles`` copies of it side by side
    (with their contact histories); returns the JSON-able result."""
    sim = settled_bed(n_particles, seed, rebuild=rebuild, threads=threads, bed_file=bed_file)
    if tiles is not None:
        sim = tiled_bed(sim, tiles, threads=threads)
    sim.threads = threads
    if pair_kernel is not None:
        sim.pair_kernel = pair_kernel
    sim.dt = zeta * sim.critical_time_step()
    sim.request_rebuild()  # time the bed in this build's memory order
    sim.step(max(warmup, 1))
    sim.reset_counters()
    t0 = time.perf_counter()
    sim.step(steps, chunk=steps)
    wall = time.perf_counter() - t0
    c = sim.counters()
    n = sim.n_particles
    stages = {k[:-2]: round(v / wall, 4) for k, v in c.items() if k.endswith("_s")}
    return {
        "n_particles": n,
        "steps": steps,
        "threads": sim.threads,
        "pair_kernel": sim.pair_kernel,
        "dt_s": sim.dt,
        "contacts_per_particle": round(2 * sim.contact_count / n, 4),
        "wall_contacts_per_particle": round(sim.wall_contact_count / n, 4),
        "neighbor_pairs_per_particle": round(c["neighbor_pairs"] / n, 4),
        "rebuilds": int(c["rebuilds"]),
        "wall_seconds": round(wall, 4),
        "particle_steps_per_s": round(n * steps / wall),
        "stage_fraction": stages,
        "peak_rss_bytes_per_particle": round(peak_rss_bytes() / n),
        "ke_per_particle_J": sim.kinetic_energy() / n,
        "bed": (str(bed_file) if bed_file else f"generated (seed {seed})") + (f", {tiles} tiles" if tiles else ""),
        "state_digest": sim.state_digest(),
    }


def main_bench(**kw) -> None:
    print(json.dumps(run_bench(**kw)), flush=True)


def main_sizes(sizes: list[int], *, n_particles: int, steps: int, rounds: int = 1, **kw) -> None:
    """The scaling curve: for each size, the settled bed of ``n_particles`` tiled to at least
    that many particles, timed in its own process (so each peak memory is its own) for about
    the same work (``steps`` steps of 29 000 particles); one JSON line per size. With
    ``rounds`` > 1 the sizes are timed that many times, in turn forwards and backwards (so
    that the speed of a core drifting over minutes, as on shared VMs, falls on every size
    alike), each line with its ``round``, and a last line gives each size's median rate and
    the largest median over the smallest (``scaling_summary``)."""
    import subprocess

    settled_bed(n_particles, kw.get("seed", 1), threads=kw.get("threads", 0), bed_file=kw.get("bed_file"))
    rates: dict[int, list[float]] = {}
    for r in range(rounds):
        for size in sizes if r % 2 == 0 else sizes[::-1]:
            tiles = max(1, math.ceil(size / n_particles))
            n = tiles * n_particles
            args = [sys.executable, "-m", "indentdem.cli", "bench", "--particles", str(n_particles), "--tiles",
                    str(tiles), "--steps", str(max(20, round(steps * PAPER_PARTICLES / n))), "--threads",
                    str(kw.get("threads", 0)), "--seed", str(kw.get("seed", 1)), "--zeta", str(kw.get("zeta", 0.4)),
                    "--warmup", str(kw.get("warmup", 200))]
            if kw.get("bed_file"):
                args += ["--bed", str(kw["bed_file"])]
            if kw.get("pair_kernel"):
                args += ["--pair-kernel", kw["pair_kernel"]]
            out = subprocess.run(args, capture_output=True, text=True)
            if out.returncode != 0:
                raise SystemExit(f"bench at {n} particles failed:\n{out.stderr}")
            if rounds == 1:
                print(out.stdout.strip(), flush=True)
                continue
            line = json.loads([ln for ln in out.stdout.splitlines() if ln.startswith("{")][-1])
            rates.setdefault(line["n_particles"], []).append(line["particle_steps_per_s"])
            print(json.dumps({"round": r + 1, **line}), flush=True)
    if rounds > 1:
        print(json.dumps(scaling_summary(rates, threads=kw.get("threads", 0))), flush=True)


def scaling_summary(rates: dict[int, list[float]], *, threads: int) -> dict:
    """Each size's median, lowest and highest rate [particle-steps/s] over its rounds, and
    the largest median over the smallest: the flatness of the cost per particle-step
    (1.0 is flat)."""
    per_size = [{"n_particles": n, "rounds": len(v), "median_particle_steps_per_s": round(float(np.median(v))),
                 "min_particle_steps_per_s": round(min(v)), "max_particle_steps_per_s": round(max(v))}
                for n, v in sorted(rates.items())]
    medians = [s["median_particle_steps_per_s"] for s in per_size]
    return {"scaling": {"threads": threads, "per_size": per_size,
                        "max_over_min_of_medians": round(max(medians) / min(medians), 4) if medians else None}}


__all__ = ["RestCriteria", "bed_from_file", "build_bed", "die_diameter", "run_bench", "scaling_summary", "settle",
           "settled_bed", "tiled_bed"]
