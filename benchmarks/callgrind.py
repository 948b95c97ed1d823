"""Instruction counts with valgrind --tool=callgrind (repeatable, unlike wall time).

``cg_driver.c`` is compiled with the library's flags against generated/maglev.c,
maglev_sym/csrc/maglev_sim.c and benchmarks/handwritten.c; each count is the
difference of two runs (so process start-up and set-up cancel), and a run's
profile is parsed into self cost per function and call counts per callee.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Profile", "available", "build_driver", "run_profile", "parse_profile"]


@dataclass
class Profile:
    """One callgrind run: total Ir, self Ir per function, calls per callee."""

    total: int
    self_ir: dict = field(default_factory=dict)
    objects: dict = field(default_factory=dict)  # function -> object file (ELF) it is in
    calls: dict = field(default_factory=dict)  # callee -> number of calls (from any caller)
    status: int = 0


def available() -> bool:
    return shutil.which("valgrind") is not None


def build_driver(cc: str, flags: list[str], out: Path, root: Path, extra: list[str] | None = None
                 ) -> Path:
    """Compile cg_driver.c + handwritten.c + generated/maglev.c + maglev_sim.c into ``out``."""
    bench, gen, csrc = root / "benchmarks", root / "generated", root / "maglev_sym" / "csrc"
    srcs = [bench / "cg_driver.c", bench / "handwritten.c", gen / "maglev.c", csrc / "maglev_sim.c"]
    cmd = [cc, *flags, *(extra or []), f"-I{gen}", f"-I{csrc}", f"-I{bench}",
           *map(str, srcs), "-o", str(out), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"driver build failed:\n{' '.join(cmd)}\n{proc.stderr}")
    return out


def parse_profile(path: Path) -> Profile:
    """Self Ir per function (summed over files and inlined pieces) and calls per callee.

    Needs an uncompressed profile (``--compress-strings=no --compress-pos=no``).
    """
    self_ir: dict = defaultdict(int)
    calls: dict = defaultdict(int)
    objects: dict = {}
    total = 0
    fn = cfn = ob = None
    call_cost_next = False
    for line in Path(path).read_text().splitlines():
        if not line:
            continue
        if line.startswith("ob="):
            ob = line[3:]
        elif line.startswith("fn="):
            fn = line[3:]
            objects.setdefault(fn, ob)
        elif line.startswith("cfn="):
            cfn = line[4:]
        elif line.startswith("calls="):
            calls[cfn] += int(line[6:].split()[0])
            call_cost_next = True
        elif line.startswith(("summary:", "totals:")):
            total = int(line.split()[1])
        elif line[0].isdigit() or line[0] in "+-*":
            parts = line.split()
            cost = int(parts[1]) if len(parts) > 1 else 0
            if call_cost_next:  # inclusive cost of the call just declared: not self cost
                call_cost_next = False
            else:
                self_ir[fn] += cost
    return Profile(total, dict(self_ir), objects, dict(calls))


def run_profile(driver: Path, args: list[str], workdir: Path) -> Profile:
    """Run ``driver args`` under callgrind and parse its profile."""
    name = "cg." + "_".join(args)
    out = workdir / name
    cmd = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={out}", "--compress-strings=no",
           "--compress-pos=no", str(driver), *args]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    m = re.search(r"Collected : (\d+)", proc.stderr)
    if not m:
        raise RuntimeError(f"callgrind failed: {' '.join(cmd)}\n{proc.stderr[-2000:]}")
    prof = parse_profile(out)
    prof.status = proc.returncode
    if prof.total != int(m.group(1)):
        raise RuntimeError(f"profile total {prof.total} != collected {m.group(1)}")
    return prof
