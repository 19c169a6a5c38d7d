"""The ``indentdem`` command line."""

from __future__ import annotations

import functools
import signal
import sys
import time
from pathlib import Path

import click

from indentdem import __version__
from indentdem.errors import IndentdemError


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
@click.option("--tiles", default=None, type=click.IntRange(min=1),
              help="Time this many copies of the bed side by side (without their dies), with their contacts.")
@click.option("--sizes", default=None, metavar="N1,N2,...",
              help="The scaling curve: time the bed tiled to each of these particle counts, one JSON line each.")
@click.option("--rounds", default=1, show_default=True, type=click.IntRange(min=1),
              help="With --sizes: time the sizes this many times, forwards and backwards in turn, and end with "
                   "each size's median and the largest median over the smallest.")
@click.option("--pair-kernel", default=None, type=click.Choice(["avx512", "avx2", "portable"]),
              help="Compilation of the particle-particle pass [default: the widest this CPU runs]; "
                   "all give the same bits.")
def bench(particles: int, steps: int, threads: int, seed: int, zeta: float, warmup: int, rebuild_bed: bool,
          bed_file: Path | None, tiles: int, sizes: str | None, rounds: int, pair_kernel: str | None) -> None:
    """Time the engine on a settled bed of the paper's particles; prints one JSON line.

    The bed is built (generated and settled with the full contact law) on first use and
    cached in $INDENTDEM_CACHE or ~/.cache/indentdem. Progress goes to stderr.
    """
    from indentdem.bench import main_bench, main_sizes

    if sizes:
        try:
            counts = [int(v) for v in sizes.split(",")]
        except ValueError:
            raise click.BadParameter(f"{sizes!r}: give particle counts separated by commas", param_hint="--sizes")
        main_sizes(counts, n_particles=particles, steps=steps, rounds=rounds, threads=threads, seed=seed, zeta=zeta,
                   warmup=warmup, bed_file=bed_file, pair_kernel=pair_kernel)
        return
    if rounds != 1:
        raise click.UsageError(f"--rounds {rounds}: rounds are of the --sizes curve; give --sizes too")
    main_bench(n_particles=particles, steps=steps, threads=threads, seed=seed, zeta=zeta, warmup=warmup,
               rebuild=rebuild_bed, bed_file=bed_file, tiles=tiles, pair_kernel=pair_kernel)


# ----- the study ----------------------------------------------------------------------


def config_options(f):
    """--preset, --config, --set: the configuration is the paper preset, overridden by them."""
    f = click.option("--set", "sets", multiple=True, metavar="KEY=VALUE",
                     help="Override one value, e.g. --set indent.zeta=0.25 (TOML syntax; repeatable).")(f)
    f = click.option("--config", "config_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
                     help="A TOML file overriding preset values (see docs/configuration.md).")(f)
    f = click.option("--preset", default=None, help="Start from this preset: paper (default), quick, smoke.")(f)
    return f


#: The results folder of the running command, for the resume hint after an interrupt.
_results: Path | None = None


def handled(f):
    """Turn indentdem errors into one clear message, and Ctrl-C/SIGTERM into a clean stop."""

    @functools.wraps(f)
    def wrapper(*args, **kwargs):
        signal.signal(signal.SIGTERM, signal.default_int_handler)
        try:
            return f(*args, **kwargs)
        except IndentdemError as e:
            click.echo(f"error: {e}", err=True)
            sys.exit(2)
        except KeyboardInterrupt:
            hint = f" Resume with: indentdem run --resume {_results}" if _results else ""
            click.echo(f"interrupted: the state of unfinished stages and runs is checkpointed.{hint}", err=True)
            _forget_the_interrupt()
            sys.exit(130)

    return wrapper


def _forget_the_interrupt() -> None:
    """Let the exit status be 130 even under ``python -m indentdem.cli``.

    CPython (3.8 and later) marks a KeyboardInterrupt as unhandled whenever one leaves code
    run from a string (``exec`` of source text, as ``dataclasses`` and ``namedtuple`` do
    while modules are imported), even if a caller catches it later; under ``-m`` the
    interpreter then ends by killing itself with SIGINT, so a scheduler sees the job die of
    a signal (status -2 to ``subprocess``) instead of exit 130. A signal that lands in such
    code is rare but real (a CI run saw it). The mark is cleared at the start of every
    evaluation of a string, so evaluating an empty one forgets it.
    """
    exec("")


def _resolve(preset, config_file, sets):
    from indentdem.config import load_config

    return load_config(preset or "paper", config_file, tuple(sets))


def _default_out(name: str) -> Path:
    return Path("indentdem-results") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"


def _print_summary(rows: list[dict]) -> None:
    head = ("run", "v [m/s]", "γ*", "ζ", "H [Pa]", "σ_hyd [Pa]", "τ_D [Pa]", "steps", "wall [s]")

    def pm(m, s):
        return f"{m:.4g} ± {s:.2g}" if m == m and s == s else f"{m:.4g}"

    body = [(r["run_id"], f"{r['speed_m_s']:.4g}", f"{r['gamma_star']:g}", f"{r['zeta']:g}",
             pm(r["H_mean_Pa"], r["H_std_Pa"]), pm(r["sigma_hyd_mean_Pa"], r["sigma_hyd_std_Pa"]),
             pm(r["tau_D_mean_Pa"], r["tau_D_std_Pa"]), str(r["steps"]), f"{r['wall_s']:.1f}") for r in rows]
    widths = [max(len(h), *(len(b[k]) for b in body)) for k, h in enumerate(head)]
    for line in (head, tuple("-" * w for w in widths), *body):
        click.echo("  ".join(c.rjust(w) for c, w in zip(line, widths)))


@main.command()
@config_options
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Results folder (default ./indentdem-results/<preset>-<timestamp>).")
@click.option("--resume", type=click.Path(file_okay=False, exists=True, path_type=Path), default=None,
              help="Continue the interrupted study in this results folder.")
@click.option("--jobs", type=click.IntRange(min=1), default=None, help="Runs in parallel (default: the layout with the shortest estimated wall time).")
@click.option("--threads", type=click.IntRange(min=1), default=None,
              help="Threads per run (default: cores / jobs). Results do not depend on it.")
@click.option("--dask", "dask_address", default=None, metavar="ADDRESS",
              help="Run the sweep on this Dask scheduler (needs the [dask] extra and a shared folder).")
@handled
def run(preset, config_file, sets, out, resume, jobs, threads, dask_address):
    """Run the whole study: prepare the bed, indent at every speed, write the results."""
    from indentdem.progress import Monitor
    from indentdem.study import Study

    given = preset or config_file or sets
    if resume is not None:
        study = Study.open(resume, _resolve(preset, config_file, sets) if given else None)
    else:
        cfg = _resolve(preset, config_file, sets)
        study = Study.create(cfg, out or _default_out(cfg.name))
    global _results
    _results = study.out
    click.echo(f"results folder: {study.out}", err=True)
    executor = _dask_executor(dask_address) if dask_address else None
    with Monitor(study.out):
        rows = study.run(jobs=jobs, threads=threads, executor=executor)
    _print_summary(rows)
    click.echo(f"summary: {study.out / 'summary.csv'}", err=True)
    _report(study.out)


def _report(out: Path) -> None:
    from indentdem.report import build

    t0 = time.perf_counter()
    path = build(out)
    click.echo(f"report: {path} (figures in {out / 'figures'}; built in {time.perf_counter() - t0:.1f} s)", err=True)


@main.command()
@click.argument("results", type=click.Path(file_okay=False, exists=True, path_type=Path))
@handled
def report(results):
    """Rebuild the figures and report.html of a finished results folder (no simulation)."""
    _report(results)


def _dask_executor(address: str):
    try:
        from distributed import Client
    except ImportError:
        raise IndentdemError("--dask needs Dask: pip install 'indentdem[dask]'") from None
    return Client(address).get_executor()


@main.command()
@config_options
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Results folder for the bed (default ./indentdem-results/<preset>-<timestamp>).")
@click.option("--threads", type=click.IntRange(min=0), default=0, show_default=True, help="Threads (0 = all cores).")
@handled
def prepare(preset, config_file, sets, out, threads):
    """Prepare the bed only (generate, settle, consolidate); `indentdem indent` or `run --resume` use it."""
    import json

    from indentdem.progress import Monitor
    from indentdem.study import Study

    cfg = _resolve(preset, config_file, sets)
    out = out or _default_out(cfg.name)
    study = Study.open(out, cfg) if (out / "config.toml").exists() else Study.create(cfg, out)
    global _results
    _results = study.out
    with Monitor(study.out):
        bed = study.prepare(threads=threads)
    click.echo(json.dumps({k: v for k, v in bed.items() if k != "stages"}, indent=2))


@main.command()
@click.option("--bed", "bed", type=click.Path(file_okay=False, exists=True, path_type=Path), required=True,
              help="A results folder holding a prepared bed (from `indentdem prepare`).")
@click.option("--speed", type=click.FloatRange(min=0, min_open=True), required=True, help="Indenter speed [m/s].")
@click.option("--zeta", type=click.FloatRange(min=0, min_open=True, max=1.0), default=None,
              help="Time-step factor ζ (default: the configuration's indent.zeta).")
@click.option("--threads", type=click.IntRange(min=0), default=0, show_default=True, help="Threads (0 = all cores).")
@handled
def indent(bed, speed, zeta, threads):
    """One indentation run at SPEED from a prepared bed, into BED/runs/."""
    import json
    import math

    from indentdem.protocol import RunSpec, run_indentation
    from indentdem.study import Study

    root = bed if (bed / "config.toml").exists() else bed.parent
    study = Study.open(root)
    if not (study.bed_dir / "bed.json").exists():
        raise IndentdemError(f"{study.bed_dir} holds no prepared bed; run `indentdem prepare --out {root}` first")
    cfg = study.cfg
    zeta = cfg.indent.zeta if zeta is None else zeta
    gamma_star = speed / cfg.indenter_radius * math.sqrt(cfg.reference_diameter / 9.81)
    spec = RunSpec(f"single_v{speed:g}_zeta{zeta:g}", gamma_star, zeta, speed)
    from indentdem.progress import Monitor

    with Monitor(study.out / "runs" / spec.run_id):
        r = run_indentation(cfg, spec, study.bed_dir, study.run_dir(spec), threads=threads)
    click.echo(json.dumps(r, indent=2))


@main.group()
def config() -> None:
    """Inspect configurations."""


@config.command("show")
@config_options
@handled
def config_show(preset, config_file, sets):
    """Print the resolved configuration as TOML."""
    click.echo(_resolve(preset, config_file, sets).to_toml(), nl=False)


if __name__ == "__main__":
    main()
