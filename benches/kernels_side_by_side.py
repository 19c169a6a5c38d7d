#!/usr/bin/env python3
"""Time the pair kernels against each other in one process, on one bed.

usage: benches/kernels_side_by_side.py CHECKPOINT [--kernels avx2,avx512] [--runs 8]
                                        [--chunk 20] [--threads 1]

The kernels take turns every CHUNK steps on the same simulation (10 turns each per run,
their order reversed every other run), so both see the same state and the same drift of
the VM's core speed. Each run prints every kernel's step time over the first kernel's;
the last line gives the medians. The kernels give the same bits (docs/engine.md), so the
run's physics does not depend on the turns. CHECKPOINT: any checkpoint, e.g. the bench bed
that `indentdem bench` caches (~/.cache/indentdem/bench-bed-*.ckpt).
"""
import argparse
import statistics
import time

from indentdem import IndentdemError, Simulation


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--kernels", default="avx2,avx512", help="comma-separated, the first is the reference")
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--chunk", type=int, default=20, help="steps per turn")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()
    kernels = a.kernels.split(",")
    sim = Simulation.load(a.checkpoint, threads=a.threads)
    for k in kernels:  # a kernel this CPU cannot run is refused before anything is timed
        try:
            sim.pair_kernel = k
        except IndentdemError as e:
            raise SystemExit(f"--kernels: {e}") from None
    sim.step(20)  # the checkpoint's list rebuild, untimed
    ratios = []
    for run in range(a.runs):
        spent = dict.fromkeys(kernels, 0.0)
        order = kernels if run % 2 == 0 else kernels[::-1]
        for _ in range(10):
            for k in order:
                sim.pair_kernel = k
                t0 = time.perf_counter()
                sim.step(a.chunk, chunk=a.chunk)
                spent[k] += time.perf_counter() - t0
        ratios.append({k: spent[k] / spent[kernels[0]] for k in kernels})
        print(f"run {run + 1}: " + ", ".join(f"{k} {r:.4f}" for k, r in ratios[-1].items()), flush=True)
    medians = {k: statistics.median(r[k] for r in ratios) for k in kernels}
    print("median step time over " + kernels[0] + ": " + ", ".join(f"{k} {m:.4f}" for k, m in medians.items()))


if __name__ == "__main__":
    main()
