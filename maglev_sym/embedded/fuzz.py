"""libFuzzer over the byte-decoded inputs of maglev_nested / maglev_flat_inverse and the
fused RK4 stages maglev_stage_nested / maglev_stage_sliding (both variants):
``fuzz_harness.c`` built with ``clang -fsanitize=fuzzer,address,undefined``, run for a
bounded time from a seed corpus of valid points; the harness aborts on a
status out of range, an output written on error, a non-finite output on success, or
(stages) ``|u| > umax`` on success with ``umax > 0``.
The final corpus is replayed by a non-fuzzer build that counts the statuses reached.
"""

from __future__ import annotations

import re
import shutil
import struct
from dataclasses import dataclass, field
from pathlib import Path

from .toolchain import EMBEDDED_DIR, build_dir, generated_dir, run

__all__ = ["FuzzResult", "fuzz_compiler", "run_fuzz", "FUNCTION_NAMES"]

FUNCTION_NAMES = ["maglev_nested", "maglev_flat_inverse", "maglevf_nested", "maglevf_flat_inverse",
                  "maglev_stage_nested", "maglev_stage_sliding", "maglevf_stage_nested",
                  "maglevf_stage_sliding"]
_PLANT = [9.9081e-6, 0.01, 0.2, 0.6, 9.81, 0.009, 0.2703, 4.5]
_X_REF = [0.4, 0.1, 5.46, 0.4, 0.05, -0.02, 0.01]
#: function selector byte -> a valid point of that function (limit 20 V: active)
SEEDS = {
    0: [*_X_REF, *_PLANT, 1.0, 3.0, 1.5, 1.0],
    1: [0.4, 0.1, 1.0, *_PLANT],
    4: [*_X_REF, *_PLANT, *_PLANT, 1.0, 3.0, 1.5, 1.0, 20.0],
    5: [*_X_REF, *_PLANT, *_PLANT, 20.0, 36.0, 24.0, 20.0],
}


def fuzz_compiler(out: Path) -> str | None:
    """clang if it can build a libFuzzer binary, else None."""
    for cc in ("clang", "clang-14"):
        path = shutil.which(cc)
        if not path:
            continue
        src = out / "probe_fuzz.c"
        src.write_text("#include <stdint.h>\n#include <stddef.h>\n"
                       "int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n);\n"
                       "int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n)"
                       "{ (void)d; (void)n; return 0; }\n")
        p = run([path, "-fsanitize=fuzzer,address", src, "-o", out / "probe_fuzz"], check=False,
                timeout=120)
        if p.returncode == 0:
            return path
    return None


@dataclass
class FuzzResult:
    compiler: str
    seconds: float
    runs: int
    crashed: bool
    returncode: int
    corpus_size: int
    status_counts: dict = field(default_factory=dict)  # function -> [count per status 0..7]
    log_tail: str = ""

    @property
    def passed(self) -> bool:
        return not self.crashed and self.returncode == 0 and self.runs > 0


def run_fuzz(seconds: float = 20.0, base: Path | None = None, seed: int = 1) -> FuzzResult:
    """Build the harness and fuzz for ``seconds``; raise RuntimeError without libFuzzer."""
    out = build_dir("fuzz", base)
    cc = fuzz_compiler(out)
    if cc is None:
        raise RuntimeError("clang with libFuzzer not found (apt-get install -y clang "
                           "libclang-rt-14-dev)")
    g = generated_dir()
    srcs = [EMBEDDED_DIR / "fuzz_harness.c", g / "maglev.c", g / "maglev_f32.c"]
    common = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-g", "-O1", f"-I{g}"]
    exe = out / "fuzz"
    run([cc, *common, "-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all",
         *srcs, "-lm", "-o", exe], timeout=300)
    replay = out / "replay"
    run([cc, *common, "-DMAGLEV_FUZZ_REPLAY", "-fsanitize=address,undefined",
         "-fno-sanitize-recover=all", *srcs, "-lm", "-o", replay], timeout=300)
    corpus = out / "corpus"
    corpus.mkdir()
    for w in range(len(FUNCTION_NAMES)):
        vals = SEEDS[w - 2 if w in (2, 3, 6, 7) else w]  # the float twins: the same values
        (corpus / f"seed{w}").write_bytes(bytes([w]) + struct.pack(f"<{len(vals)}d", *vals))
    p = run([exe, f"-max_total_time={int(seconds)}", f"-seed={seed}", "-print_final_stats=1",
             f"-artifact_prefix={out}/", "-close_fd_mask=1", corpus],
            timeout=seconds + 120, check=False, cwd=out)
    log = p.stderr
    m = re.search(r"stat::number_of_executed_units:\s*(\d+)", log)
    runs = int(m.group(1)) if m else 0
    m = re.search(r"Done \d+ runs in (\d+) second", log)
    secs = float(m.group(1)) if m else seconds
    crashed = bool(re.search(r"ERROR: (libFuzzer|AddressSanitizer)|runtime error|deadly signal",
                             log)) or any(out.glob("crash-*"))
    files = sorted(corpus.iterdir())
    counts = {}
    rp = run([replay, *files], timeout=300, check=False)
    for ln in rp.stdout.splitlines():
        mm = re.match(r"function (\d+): (.*)", ln)
        if mm:
            counts[FUNCTION_NAMES[int(mm.group(1))]] = [int(c) for c in mm.group(2).split()]
    return FuzzResult(Path(cc).name, secs, runs, crashed, p.returncode, len(files), counts,
                      "\n".join(log.splitlines()[-15:]))
