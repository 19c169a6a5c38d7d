"""A custom protocol: indent the prepared bed with a large sphere (nearly a flat punch
over the stress bin) and print force, hardness and bin stresses at a few depths.

    python examples/flat_punch.py --preset smoke [--out DIR]
"""

from __future__ import annotations

import argparse
import math
import tempfile
from pathlib import Path

from indentdem import Simulation
from indentdem.config import load_config
from indentdem.measure import deviatoric, hydrostatic, principal_stresses
from indentdem.study import Study


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="smoke")
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    cfg = load_config(args.preset)
    out = args.out or Path(tempfile.mkdtemp()) / "flat-punch"
    study = Study.open(out, cfg) if (out / "config.toml").exists() else Study.create(cfg, out)
    study.prepare()
    sim = Simulation.load(study.bed_dir / "bed.ckpt")
    sim.dt = cfg.indent.zeta * sim.critical_time_step()
    radius = 0.4 * cfg.die.diameter_m  # a big, blunt tool
    top = float((sim.positions[:, 2] + sim.radii).max())
    tool = sim.add_sphere("punch", center=(0, 0, top + radius + cfg.indent.start_gap_m), radius=radius,
                          material=cfg.walls.to_material())
    speed = 0.1  # m/s
    sim.set_wall_velocity(tool, (0, 0, -speed))
    steps, hit = sim.run_until([("wall_touched", tool)], max_steps=10_000_000)
    assert hit == 0, "the punch never touched the bed"
    z0 = float(sim.wall(tool).point[2])
    bx, by, bz = cfg.indent.bin_size_m
    print("depth_m, F_N, sigma_hyd_Pa, tau_D_Pa, n_in_bin")
    for k in range(1, 6):
        depth = k * 0.02 * radius
        sim.run_until([("wall_at_or_below", tool, z0 - depth)], max_steps=10_000_000)
        tip = float(sim.wall(tool).point[2]) - radius
        sigma, n = sim.bin_stress((0, 0, tip - bz / 2), (bx, by, bz))
        s = principal_stresses(sigma)
        print(f"{depth:.3e}, {sim.wall(tool).force[2]:.4e}, {hydrostatic(*s):.4e}, {deviatoric(*s):.4e}, {n}")
    assert math.isfinite(float(sim.wall(tool).force[2]))


if __name__ == "__main__":
    main()
