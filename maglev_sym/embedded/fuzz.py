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
The final corpus is replayed by a non-fuzzer build that counts the statuses reached; it
links the sanitizer driver's objects of the two API sources (:mod:`.compile_cache`).
"""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from . import api
from .compile_cache import CompileError, compile_object, link
from .sanitize import SANITIZE_FLAGS
from .toolchain import EMBEDDED_DIR, FLOAT_STRICT, RUN_LIMIT, build_dir, run

__all__ = ["FuzzResult", "fuzz_compiler", "run_fuzz", "counted_names", "build_harnesses",
           "write_seeds", "replay_counts"]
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


_PROBE = ("#include <stdint.h>\n#include <stddef.h>\n"
          "int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n);\n"
          "int LLVMFuzzerTestOneInput(const uint8_t *d, size_t n)"
          "{ (void)d; (void)n; return 0; }\n")


def fuzz_compiler(out: Path | None = None) -> str | None:
    """clang if it can build a libFuzzer binary, else None (``out``: where the probe goes;
    its build is cached)."""
    out = Path(out) if out is not None else build_dir("fuzzprobe")
    for cc in ("clang", "clang-14"):
        path = shutil.which(cc)
        if not path:
            continue
        src = out / "probe_fuzz.c"
        src.write_text(_PROBE)
        flags = ["-fsanitize=fuzzer,address"]
        try:
            link(path, [compile_object(path, src, flags)], flags, "probe_fuzz")
        except CompileError:
            continue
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


#: the replay's flags for the API sources: the sanitizer driver's, so that it links the
#: driver's cached objects
REPLAY_FLAGS = [*FLOAT_STRICT, *SANITIZE_FLAGS]
#: the fuzzer's flags for every source (coverage instrumentation; libFuzzer at the link)
FUZZ_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-g", "-O1",
              "-fsanitize=fuzzer-no-link,address,undefined", "-fno-sanitize-recover=all"]


def build_harnesses(cc: str, source_dir: Path | None = None) -> tuple[Path, Path]:
    """(fuzzer, replay): ``fuzz_harness.c`` and the two API sources as cached objects."""
    src = api.sources(source_dir)
    g = src["double"].parent
    inc = [f"-I{g}", f"-I{EMBEDDED_DIR}"]
    lib = [src["double"], src["float"]]
    harness = EMBEDDED_DIR / "fuzz_harness.c"
    fobjs = [compile_object(cc, s, [*FUZZ_FLAGS, *inc]) for s in [harness, *lib]]
    exe = link(cc, fobjs, ["-fsanitize=fuzzer,address,undefined"], "fuzz").path
    robjs = [compile_object(cc, harness, ["-std=c99", "-Wall", "-Wextra", "-Werror",
                                          "-DMAGLEV_FUZZ_REPLAY", *SANITIZE_FLAGS, *inc],
                            "fuzz_replay")]
    robjs += [compile_object(cc, s, [*REPLAY_FLAGS, f"-I{g}"]) for s in lib]
    return exe, link(cc, robjs, SANITIZE_FLAGS, "replay").path


def write_seeds(corpus: Path) -> None:
    """The seed corpus: for every function and mode (double, float, their 4-row batches) the
    nominal point, a NaN variant and a NULL argument; for the tick-count entry points, in
    both variants, the nominal point, the largest tick count, a NaN and a NULL argument.
    So the replay reaches the success path, the non-finite rejection and the NULL check of
    every counted entry from the seeds alone, however few runs the fuzzer gets."""
    # an input that ends early takes the nominal (valid) value for every remaining slot, so
    # [function, mode] alone is a valid point of that function (MAGLEV_DEFAULT_<kind>)
    for f in range(len(api.functions())):
        for mode in SEED_MODES:
            (corpus / f"seed{f}_{mode}").write_bytes(bytes([f, mode]))
            (corpus / f"seed{f}_{mode}_nan").write_bytes(bytes([f, mode]) + _NAN_SLOT)
            # a NULL first argument in every mode (bits 4-6 = 7): the NULL check of each
            # variant and form is reached by a seed, not left to the mutations' luck
            (corpus / f"seed{f}_{mode}_null").write_bytes(bytes([f, 0x70 | mode, 0]))
    nf = len(api.functions())
    for f in range(nf, nf + len(api.tick_function_names())):  # the *_ticks entry points
        for mode in (0, 1):
            (corpus / f"seed{f}_{mode}").write_bytes(bytes([f, mode]))
            (corpus / f"seed{f}_{mode}_max").write_bytes(bytes([f, mode, 1, 255, 255, 255, 255]))
            (corpus / f"seed{f}_{mode}_nan").write_bytes(bytes([f, mode, 0]) + _NAN_SLOT)
            # both variants' NULL checks from a seed: the float one was left to the
            # mutations, which a loaded machine (fewer runs in the time) did not always find
            (corpus / f"seed{f}_{mode}_null").write_bytes(bytes([f, 0x70 | mode, 0]))


def replay_counts(replay: Path, files: list[Path]) -> tuple[list[str], dict]:
    """(entries in the replay's order, ``{entry: [count per status 0..7]}``) of ``files``."""
    counts, order = {}, []
    rp = run([replay, *files], timeout=RUN_LIMIT, check=False)
    for ln in rp.stdout.splitlines():
        mm = re.match(r"function (\d+) (\w+): (.*)", ln)
        if mm:
            order.append(mm.group(2))
            counts[mm.group(2)] = [int(c) for c in mm.group(3).split()]
    return order, counts


def run_fuzz(seconds: float = 20.0, base: Path | None = None, seed: int = 1) -> FuzzResult:
    """Build the harness and fuzz for ``seconds``; raise RuntimeError without libFuzzer."""
    out = build_dir("fuzz", base)
    cc = fuzz_compiler(out)
    if cc is None:
        raise RuntimeError("clang with libFuzzer not found (apt-get install -y clang "
                           "libclang-rt-14-dev)")
    exe, replay = build_harnesses(cc)
    corpus = out / "corpus"
    corpus.mkdir()
    write_seeds(corpus)
    p = run([exe, f"-max_total_time={int(seconds)}", f"-seed={seed}", "-print_final_stats=1",
             f"-artifact_prefix={out}/", "-close_fd_mask=1", corpus],
            timeout=seconds + RUN_LIMIT, check=False, cwd=out)
    log = p.stderr
    m = re.search(r"stat::number_of_executed_units:\s*(\d+)", log)
    runs = int(m.group(1)) if m else 0
    m = re.search(r"Done \d+ runs in (\d+) second", log)
    secs = float(m.group(1)) if m else seconds
    crashed = bool(re.search(r"ERROR: (libFuzzer|AddressSanitizer)|runtime error|deadly signal",
                             log)) or any(out.glob("crash-*"))
    files = sorted(corpus.iterdir())
    order, counts = replay_counts(replay, files)
    expected = counted_names()
    if order != expected:
        raise RuntimeError(f"the fuzz replay counts {order}, the manifest has {expected}")
    return FuzzResult(Path(cc).name, secs, runs, crashed, p.returncode, len(files), counts,
                      order, "\n".join(log.splitlines()[-15:]))
