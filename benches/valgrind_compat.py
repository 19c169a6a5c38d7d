#!/usr/bin/env python3
"""Copy a binary so that valgrind 3.19 can run its AVX2 pair pass, for callgrind counts.

usage: benches/valgrind_compat.py BIN OUT

Valgrind 3.19 stops ("unhandled instruction bytes: 0xC5 0x79 0xD6 ...") at the
register-to-register form of `vmovq xmm, xmm` that LLVM emits in some builds of the AVX2
pass (VEX.128.66.0F D6 with a register operand). The copy has each of those rewritten as
`vmovapd xmm, xmm` (opcode 29, the same VEX prefix and operands, so the same length). That
is not the same instruction: vmovq clears bits 64-127 of its destination, vmovapd copies
them. So the copy is for counting only, and its counts are to be trusted only if it prints
the same state digest as the original binary for the same run (step_checkpoint prints it).
Prints how many instructions it rewrote.
"""

import re
import subprocess
import sys
from pathlib import Path

# In `objdump -d` output: an instruction whose bytes are the VEX 2-byte prefix C5, then
# R̄vvvvLpp = 0x79 (source xmm8-15) or 0xF9 (vvvv = 1111, L = 0, pp = 01: 66), opcode D6, and
# a ModRM byte with mod = 11 (a register destination).
VMOVQ_REG = re.compile(r"^\s*([0-9a-f]+):\s+c5 (?:79|f9) d6 [c-f][0-9a-f]\s+vmovq", re.M)
# `objdump -h`: index, name, size, VMA, LMA, file offset.
SECTION = re.compile(r"^\s*\d+\s+(\S+)\s+([0-9a-f]+)\s+([0-9a-f]+)\s+[0-9a-f]+\s+([0-9a-f]+)", re.M)


def main() -> None:
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    src, out = Path(sys.argv[1]), Path(sys.argv[2])
    sections = {m[1]: (int(m[3], 16), int(m[2], 16), int(m[4], 16))
                for m in SECTION.finditer(subprocess.run(["objdump", "-h", str(src)], capture_output=True,
                                                         text=True, check=True).stdout)}
    vma, size, offset = sections[".text"]
    listing = subprocess.run(["objdump", "-d", "--section=.text", str(src)], capture_output=True, text=True,
                             check=True).stdout
    code = bytearray(src.read_bytes())
    found = [int(m[1], 16) for m in VMOVQ_REG.finditer(listing)]
    for address in found:
        at = offset + address - vma
        assert vma <= address < vma + size and code[at:at + 3] in (b"\xc5\x79\xd6", b"\xc5\xf9\xd6"), hex(address)
        code[at + 2] = 0x29
    out.write_bytes(bytes(code))
    out.chmod(0o755)
    print(f"{len(found)} vmovq rewritten; {out}")


if __name__ == "__main__":
    main()
