"""libFuzzer over the whole public C API: every function of ``generated/manifest.json`` (the
header's ``MAGLEV_FOR_EACH_FUNCTION``, nominal values ``MAGLEV_DEFAULT_<kind>``) in
both variants (``maglev_*`` double, ``maglevf_*`` float) and their ``_batch`` forms (1..4
rows). ``fuzz_harness.c`` is built with ``clang -fsanitize=fuzzer,address,undefined`` and run
for a bounded time from a seed corpus of valid points. Byte 0 selects the function, byte 1
the variant / batch / row count / a NULL pointer argument; the rest is decoded slot by slot
into nominal (valid) values, scaled nominal values, special values (NaN, +-Inf, +-0,
subnormals, huge, +-pi, the thresholds, float limits) or raw doubles. The harness aborts on
a status out of 0..7, an output written on error, a non-finite output on success, a write
past the outputs, (stages) ``|u| > umax`` on success with ``umax > 0``, or a batch that
disagrees with the single-point call or miscounts its failures.
The final corpus is replayed by a non-fuzzer build that counts the statuses reached.
"""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from . import api
from .toolchain import EMBEDDED_DIR, build_dir, run

__all__ = ["FuzzResult", "fuzz_compiler", "run_fuzz", "counted_names"]
#: mode bytes of the seeds: double, float, double batch of 4 rows, float batch of 4 rows
SEED_MODES = [0, 1, 2 | (3 << 2), 3 | (3 << 2)]
#: (special-value tag, index into the harness's SPECIAL table: NaN) -- one non-finite slot
_NAN_SLOT = bytes([4, 0])


def counted_names(g: Path | None = None) -> list[str]:
    """The replay's counted entries, index 4 * function + 2 * float + batch, functions in the
    manifest's order (the harness's byte-0 selector)."""
    m = api.manifest(g)
    pre, fpre = m["prefix"], m["float_prefix"]
    return [name for n in api.function_names(g)
            for name in (f"{pre}{n}", f"{pre}{n}_batch", f"{fpre}{n}", f"{fpre}{n}_batch")] + [
        name for n in api.tick_function_names(g) for name in (f"{pre}{n}", f"{fpre}{n}")]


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
    replay_names: list = field(default_factory=list)  # the replay's entries, in its order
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
    src = api.sources()
    g = src["double"].parent
    srcs = [EMBEDDED_DIR / "fuzz_harness.c", src["double"], src["float"]]
    common = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-g", "-O1", f"-I{g}",
              f"-I{EMBEDDED_DIR}"]
    exe = out / "fuzz"
    run([cc, *common, "-fsanitize=fuzzer,address,undefined", "-fno-sanitize-recover=all",
         *srcs, "-lm", "-o", exe], timeout=300)
    replay = out / "replay"
    run([cc, *common, "-DMAGLEV_FUZZ_REPLAY", "-fsanitize=address,undefined",
         "-fno-sanitize-recover=all", *srcs, "-lm", "-o", replay], timeout=300)
    corpus = out / "corpus"
    corpus.mkdir()
    # an input that ends early takes the nominal (valid) value for every remaining slot, so
    # [function, mode] alone is a valid point of that function (MAGLEV_DEFAULT_<kind>)
    for f in range(len(api.functions())):
        for mode in SEED_MODES:
            (corpus / f"seed{f}_{mode}").write_bytes(bytes([f, mode]))
            (corpus / f"seed{f}_{mode}_nan").write_bytes(bytes([f, mode]) + _NAN_SLOT)
        for mode in (0x70, 0x71, 0x72, 0x73):  # a NULL argument: each variant and form seeded
            (corpus / f"seed{f}_null{mode:x}").write_bytes(bytes([f, mode, 0]))
    nf = len(api.functions())
    for f in range(nf, nf + len(api.tick_function_names())):  # the *_ticks entry points
        for mode in (0, 1):
            (corpus / f"seed{f}_{mode}").write_bytes(bytes([f, mode]))
            (corpus / f"seed{f}_{mode}_max").write_bytes(bytes([f, mode, 1, 255, 255, 255, 255]))
            (corpus / f"seed{f}_{mode}_nan").write_bytes(bytes([f, mode, 0]) + _NAN_SLOT)
        (corpus / f"seed{f}_null").write_bytes(bytes([f, 0x70, 0]))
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
    counts, order = {}, []
    rp = run([replay, *files], timeout=300, check=False)
    for ln in rp.stdout.splitlines():
        mm = re.match(r"function (\d+) (\w+): (.*)", ln)
        if mm:
            order.append(mm.group(2))
            counts[mm.group(2)] = [int(c) for c in mm.group(3).split()]
    expected = counted_names()
    if order != expected:
        raise RuntimeError(f"the fuzz replay counts {order}, the manifest has {expected}")
    return FuzzResult(Path(cc).name, secs, runs, crashed, p.returncode, len(files), counts,
                      order, "\n".join(log.splitlines()[-15:]))
