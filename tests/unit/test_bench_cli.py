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


def test_tiles_multiply_the_bed_and_keep_its_contacts(tmp_path):
    one = _bench(tmp_path, "--threads", "1")
    four = _bench(tmp_path, "--threads", "1", "--tiles", "4")
    assert four["n_particles"] == 4 * one["n_particles"]
    # Every tile is the same bed with its contact histories: the same contacts per particle.
    assert abs(four["contacts_per_particle"] - one["contacts_per_particle"]) < 0.02 * one["contacts_per_particle"]
    assert "4 tiles" in four["bed"]


def test_sizes_print_one_line_per_size(tmp_path):
    import os
    import subprocess
    import sys

    env = {**os.environ, "INDENTDEM_CACHE": str(tmp_path)}
    r = subprocess.run([sys.executable, "-m", "indentdem.cli", "bench", "--particles", "100", "--steps", "20",
                        "--warmup", "10", "--sizes", "100,250"], capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    lines = [json.loads(ln) for ln in r.stdout.splitlines() if ln.startswith("{")]
    assert [ln["n_particles"] for ln in lines] == [100, 300]


def test_sizes_in_rounds_alternate_their_order_and_end_with_the_medians(tmp_path):
    import os
    import subprocess
    import sys

    env = {**os.environ, "INDENTDEM_CACHE": str(tmp_path)}
    r = subprocess.run([sys.executable, "-m", "indentdem.cli", "bench", "--particles", "100", "--steps", "20",
                        "--warmup", "10", "--threads", "1", "--sizes", "100,250", "--rounds", "3"],
                       capture_output=True, text=True, env=env, timeout=600)
    assert r.returncode == 0, r.stderr
    lines = [json.loads(ln) for ln in r.stdout.splitlines() if ln.startswith("{")]
    runs, summary = lines[:-1], lines[-1]["scaling"]
    assert [(ln["round"], ln["n_particles"]) for ln in runs] == [(1, 100), (1, 300), (2, 300), (2, 100), (3, 100),
                                                                 (3, 300)]
    # The same state in every round, at each size.
    for n in (100, 300):
        assert len({ln["state_digest"] for ln in runs if ln["n_particles"] == n}) == 1
    assert [s["n_particles"] for s in summary["per_size"]] == [100, 300] and summary["threads"] == 1
    for s in summary["per_size"]:
        rates = sorted(ln["particle_steps_per_s"] for ln in runs if ln["n_particles"] == s["n_particles"])
        assert s["rounds"] == 3 and s["median_particle_steps_per_s"] == rates[1]
        assert (s["min_particle_steps_per_s"], s["max_particle_steps_per_s"]) == (rates[0], rates[2])
    medians = [s["median_particle_steps_per_s"] for s in summary["per_size"]]
    assert summary["max_over_min_of_medians"] == round(max(medians) / min(medians), 4)


def test_rounds_without_sizes_are_refused(tmp_path):
    result = CliRunner().invoke(main, ["bench", "--rounds", "3"], env={"INDENTDEM_CACHE": str(tmp_path)})
    assert result.exit_code == 2 and "--sizes" in result.output


def test_every_pair_kernel_gives_the_same_state(tmp_path):
    """The portable build of the particle-particle pass and the vector builds this CPU has
    reach the same state bit for bit; an unknown kernel name is refused."""
    portable = _bench(tmp_path, "--threads", "1", "--pair-kernel", "portable")
    assert portable["pair_kernel"] == "portable"
    best = _bench(tmp_path, "--threads", "2")
    assert best["pair_kernel"] in ("avx512", "avx2", "portable")
    assert best["state_digest"] == portable["state_digest"]
    result = CliRunner().invoke(main, ["bench", "--pair-kernel", "sse9"], env={"INDENTDEM_CACHE": str(tmp_path)})
    assert result.exit_code == 2 and "sse9" in result.output
