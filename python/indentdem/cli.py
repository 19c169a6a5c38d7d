"""The ``indentdem`` command line."""

from __future__ import annotations

from pathlib import Path

import click

from indentdem import __version__


@click.group()
@click.version_option(__version__, prog_name="indentdem")
def main() -> None:
    """indentdem: DEM engine and virtual ball-indentation tester for cohesive powders."""


@main.command()
@click.option("--particles", default=29_000, show_default=True, type=click.IntRange(min=10),
              help="Particles in the bed; the die scales as N^(1/3) to keep the bed's height-to-diameter ratio.")
@click.option("--steps", default=2000, show_default=True, type=click.IntRange(min=1), help="Timed steps.")
@click.option("--threads", default=0, show_default=True, type=click.IntRange(min=0),
              help="Worker threads (0 = all cores).")
@click.option("--seed", default=1, show_default=True, type=int, help="Seed of the bed's generation.")
@click.option("--zeta", default=0.4, show_default=True, type=click.FloatRange(min=0, min_open=True, max=1.0),
              help="Time step as a fraction of sqrt(m*/k*) (paper Eq 15); 0.4 gives the peers' 1e-7 s.")
@click.option("--warmup", default=200, show_default=True, type=click.IntRange(min=0), help="Untimed steps first.")
@click.option("--rebuild-bed", is_flag=True, help="Settle a new bed even if one is cached.")
@click.option("--bed", "bed_file", type=click.Path(exists=True, dir_okay=False, path_type=Path), default=None,
              help="Time a bed read from a granular LAMMPS data file (e.g. the peers' bed_dense.lig.data.gz) "
                   "instead of a generated one; it is first relaxed under the paper's law.")
def bench(particles: int, steps: int, threads: int, seed: int, zeta: float, warmup: int, rebuild_bed: bool,
          bed_file: Path | None) -> None:
    """Time the engine on a settled bed of the paper's particles; prints one JSON line.

    The bed is built (generated and settled with the full contact law) on first use and
    cached in $INDENTDEM_CACHE or ~/.cache/indentdem. Progress goes to stderr.
    """
    from indentdem.bench import main_bench

    main_bench(n_particles=particles, steps=steps, threads=threads, seed=seed, zeta=zeta, warmup=warmup,
               rebuild=rebuild_bed, bed_file=bed_file)


if __name__ == "__main__":
    main()
