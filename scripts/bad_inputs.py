"""The table of bad inputs: each row is a command a user might type, and what the error
must name. `tests/unit/test_bad_input_table.py` runs every row; this script, run by hand,
pastes the messages they produce into docs/errors.md:

    python scripts/bad_inputs.py > docs/errors.md
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

CLI = [sys.executable, "-m", "indentdem.cli"]


@dataclass(frozen=True)
class Case:
    what: str
    args: tuple[str, ...]  # after `indentdem`; {dir} is a scratch folder, {bed} a prepared smoke bed
    expect: tuple[str, ...]  # fragments the message must contain
    files: dict = field(default_factory=dict)  # name -> bytes, written into {dir} first


def _show(*sets: str) -> tuple[str, ...]:
    return ("config", "show", *(f"--set={s}" for s in sets))


OTHER_VERSION = bytes([0x82, 0xA6]) + b"format" + bytes([0xB4]) + b"indentdem-checkpoint" + bytes([0xA7]) + \
    b"version" + bytes([0x02])

CASES = [
    Case("malformed TOML", ("config", "show", "--config", "{dir}/bad.toml"), ("malformed TOML", "line 1", "column"),
         {"bad.toml": b"[die\ndiameter_m = 0.045\n"}),
    Case("unknown key", _show("indent.diamter_m=0.01"), ("indent.diamter_m", "did you mean 'diameter_m'")),
    Case("wrong type", _show('die.diameter_m="wide"'), ("die.diameter_m", "'wide'", "valid number")),
    Case("zero", _show("die.diameter_m=0"), ("die.diameter_m = 0", "greater than 0")),
    Case("negative", _show("consolidate.speed_m_s=-1.0"), ("consolidate.speed_m_s = -1.0", "greater than 0")),
    Case("NaN", _show("interaction.k_e_N_m=nan"), ("interaction.k_e_N_m = nan", "finite")),
    Case("infinite", _show("walls.stiffness_N_m=inf"), ("walls.stiffness_N_m = inf", "finite")),
    Case("k_p > k_e", _show("interaction.k_p_N_m=2e6"), ("k_p_N_m = 2e+06 exceeds k_e_N_m = 1e+06",)),
    Case("restitution 0", _show("interaction.restitution=0.0"), ("interaction.restitution = 0.0", "greater than 0")),
    Case("restitution > 1", _show("walls.restitution=1.5"), ("walls.restitution = 1.5", "less than or equal to 1")),
    Case("empty size distribution",
         _show("particles.size_distribution.diameters_m=[]", "particles.size_distribution.frequencies_percent=[]"),
         ("particles.size_distribution.diameters_m", "at least 1")),
    Case("frequencies not summing to 100 %",
         _show("particles.size_distribution.frequencies_percent=[10.0, 10.0, 10.0, 10.0, 10.0, 10.0, 10.0]"),
         ("sum to 70 %", "within 1 %")),
    Case("too many particles for the die", _show("particles.count=200000"),
         ("particles.count = 200000", "die.height_m")),
    Case("indenter wider than the die", _show("indent.diameter_m=0.05"),
         ("indent.diameter_m = 0.05 m is not smaller than die.diameter_m = 0.045 m",)),
    Case("stress bin wider than the die", _show("indent.bin_size_m=[0.04, 0.04, 0.0042]"),
         ("indent.bin_size_m", "must fit inside the die")),
    Case("stress bin deeper than the bed",
         ("indent", "--bed", "{deepbin}", "--speed", "0.3"), ("indent.bin_size_m", "prepared bed's height")),
    Case("speed <= 0", _show("indent.gamma_star=[0.1, -1.0]"), ("indent.gamma_star", "must be > 0")),
    Case("ζ above the stability limit", _show("indent.zeta=1.5"), ("indent.zeta = 1.5", "stability limit ζ <= 1")),
    Case("h/r_i not in (0, 1)", _show("indent.max_h_over_r=1.2"), ("indent.max_h_over_r = 1.2", "less than 1")),
    Case("h/r_i = 0", _show("indent.max_h_over_r=0.0"), ("indent.max_h_over_r = 0.0", "greater than 0")),
    Case("unknown preset", ("config", "show", "--preset", "quik"), ("unknown preset 'quik'", "did you mean 'quick'")),
    Case("output folder that cannot be written", ("run", "--preset", "smoke", "--out", "{dir}/file/results"),
         ("cannot write the results folder",), {"file": b"not a folder"}),
    Case("corrupt checkpoint", ("indent", "--bed", "{corrupt}", "--speed", "0.3"), ("bed.ckpt", "corrupt")),
    Case("truncated checkpoint", ("indent", "--bed", "{truncated}", "--speed", "0.3"), ("bed.ckpt", "truncated")),
    Case("checkpoint of another format version", ("indent", "--bed", "{version}", "--speed", "0.3"),
         ("format version 2 is not supported", "version 1")),
    Case("--resume with another configuration", ("run", "--resume", "{bed}", "--preset", "smoke", "--set", "seed=5"),
         ("different configuration", "seed: 1 -> 5")),
]


def prepared_beds(root: Path) -> dict[str, str]:
    """A prepared smoke bed, and copies of it broken in the ways the table needs."""
    import shutil

    bed = root / "bed"
    r = subprocess.run([*CLI, "prepare", "--preset", "smoke", "--out", str(bed)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    out = {"bed": str(bed)}
    for name, damage in (("corrupt", lambda b: b[:100] + bytes(len(b) - 200) + b[-100:]),
                         ("truncated", lambda b: b[: len(b) // 2]), ("version", lambda b: OTHER_VERSION)):
        copy = root / name
        shutil.copytree(bed, copy)
        ck = copy / "bed" / "bed.ckpt"
        ck.write_bytes(damage(ck.read_bytes()))
        out[name] = str(copy)
    deep = root / "deepbin"
    shutil.copytree(bed, deep)
    cfg = (deep / "config.toml").read_text()
    (deep / "config.toml").write_text(cfg.replace("bin_size_m = [\n    0.002,\n    0.002,\n    0.0015,\n]",
                                                  "bin_size_m = [\n    0.002,\n    0.002,\n    0.008,\n]"))
    out["deepbin"] = str(deep)
    return out


def run_case(case: Case, scratch: Path, beds: dict[str, str]) -> subprocess.CompletedProcess:
    for name, data in case.files.items():
        (scratch / name).write_bytes(data)
    args = [a.format(dir=scratch, **beds) for a in case.args]
    return subprocess.run([*CLI, *args], capture_output=True, text=True, timeout=120)


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        beds = prepared_beds(root)
        print("# Bad input: what each mistake reports\n")
        print("Every row is run by `tests/unit/test_bad_input_table.py`; the messages are pasted by")
        print("`python scripts/bad_inputs.py > docs/errors.md`. Every error exits with code 2, names")
        print("the key (or file), the value and what is allowed, and leaves earlier results intact.\n")
        for case in CASES:
            scratch = root / "scratch"
            scratch.mkdir(exist_ok=True)
            r = run_case(case, scratch, beds)
            msg = r.stderr.strip().replace(tmp, "…")
            print(f"## {case.what}\n\n`indentdem {' '.join(case.args)}`\n\n```\n{msg}\n```\n")


if __name__ == "__main__":
    main()
