"""`indentdem bench` builds a settled bed of the paper's particles once, caches it, and
prints one JSON line with the figures the performance notes quote."""

from __future__ import annotations

import json

from click.testing import CliRunner

from indentdem.bench import die_diameter
from indentdem.cli import main


def _bench(tmp_path, *args):
    runner = CliRunner()
    result = runner.invoke(main, ["bench", "--particles", "100", "--steps", "50", "--warmup", "10", *args],
                           env={"INDENTDEM_CACHE": str(tmp_path)})
    assert result.exit_code == 0, result.output
    line = [ln for ln in result.stdout.splitlines() if ln.startswith("{")][-1]
    return json.loads(line)


def test_bench_settles_caches_and_reports(tmp_path):
    first = _bench(tmp_path, "--threads", "1")
    assert first["n_particles"] == 100 and first["steps"] == 50 and first["threads"] == 1
    # A settled cohesive bed: every particle rests on others (the bed is at rest).
    assert first["contacts_per_particle"] > 2.0
    assert first["ke_per_particle_J"] < 1e-9
    assert first["particle_steps_per_s"] > 0 and first["wall_seconds"] > 0
    assert len(first["state_digest"]) == 64
    assert list(tmp_path.glob("bench-bed-*.ckpt")), "the settled bed is cached"
    # The second run reuses the cached bed and, with 2 threads, gives the same state.
    second = _bench(tmp_path, "--threads", "2")
    assert second["threads"] == 2
    assert second["state_digest"] == first["state_digest"]


def test_die_scales_to_keep_the_bed_aspect_ratio():
    assert abs(die_diameter(29_000) - 0.045) < 1e-12
    assert abs(die_diameter(29_000 // 8) - 0.0225) < 1e-4
