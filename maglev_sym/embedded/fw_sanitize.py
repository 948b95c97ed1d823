"""The firmware step under ASan + UBSan on random measurements and references.

``python -m maglev_sym.embedded.fw_sanitize [--steps N]`` writes a C driver per plant and
precision, printed from the registries (every controller, the declared defaults), builds
it with the sanitizers (:mod:`.sanitize`) and runs it.  For each controller the driver
inits a context, then calls ``<p><C>_step`` ``N`` times on inputs drawn by a seeded
xorshift: a random walk inside the declared range (the normal case) mixed with values
beyond it, NaN, +-inf, +-1e30, the zero gap and zero current, and occasionally a reset.
It checks the contract after every call: a refusal leaves u and the context byte for byte
unchanged; a success gives a finite u within the voltage limit.  It prints the count of
each status; a contract failure or a sanitizer report is a nonzero exit.
"""

from __future__ import annotations

import argparse
import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ..controllers import controllers
from ..plants import plants
from ..runtime.build import default_generated_dir
from ..spec.status import STATUS_TABLE
from .compile_cache import compile_object, link
from .sanitize import SANITIZE_ENV, SANITIZE_FLAGS, sanitizer_compiler
from .toolchain import RUN_LIMIT, run

__all__ = ["FwSanitizeResult", "driver_source", "run_fw_sanitize"]

U_MAX = 30.0

_PRELUDE = r"""
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "%(header)s"

static unsigned long long rng_state = 0x9E3779B97F4A7C15ULL;
static double uniform(void) /* [0, 1) */
{
  rng_state ^= rng_state << 13;
  rng_state ^= rng_state >> 7;
  rng_state ^= rng_state << 17;
  return (double)(rng_state >> 11) * (1.0 / 9007199254740992.0);
}
/* a special value or nothing (returns 0: keep the normal one) */
static int special(double *v, double lo, double hi)
{
  const double r = uniform();
  if (r < 0.90) {
    return 0;
  } else if (r < 0.915) {
    *v = NAN;
  } else if (r < 0.93) {
    *v = (uniform() < 0.5) ? INFINITY : -INFINITY;
  } else if (r < 0.945) {
    *v = (uniform() < 0.5) ? 1e30 : -1e30;
  } else if (r < 0.97) {
    *v = 0.0;
  } else {
    *v = (uniform() < 0.5) ? lo - (hi - lo) * uniform() : hi + (hi - lo) * uniform();
  }
  return 1;
}
static long counts[%(nstatus)d];
static long failures = 0;
"""


def _lit(v: float) -> str:
    return repr(float(v))


def _controller_block(plant, c, T: str, p: str, steps: int) -> str:
    """The C function running one controller's random steps."""
    pl = plant
    idx = pl.measured_indices
    meas = [pl.state[i] for i in idx]
    lo = [pl.state_range[i][0] for i in idx]
    hi = [pl.state_range[i][1] for i in idx]
    nominal = [pl.state[i].default for i in idx]
    fill_plant = " ".join(f"plant.{f.name} = ({T}){_lit(v)};"
                          for f, v in zip(pl.params.fields, pl.params.defaults))
    fill_gains = " ".join(f"gains.{n} = ({T}){_lit(v)};"
                          for n, v in zip(c.gains.names, c.gains_for(pl).as_array()))
    walk = "\n".join(
        f"    walk[{k}] += 1e-3 * ({_lit(hi[k])} - {_lit(lo[k])}) * (uniform() - 0.5);\n"
        f"    if (walk[{k}] < {_lit(lo[k])} || walk[{k}] > {_lit(hi[k])}) walk[{k}] = {_lit(nominal[k])};\n"
        f"    v = walk[{k}]; (void)special(&v, {_lit(lo[k])}, {_lit(hi[k])}); y.{m.name} = ({T})v;"
        for k, m in enumerate(meas))
    refs = "\n".join(
        f"    v = {'walk[0]' if k == 0 else '0.1 * (uniform() - 0.5)'};"
        f" (void)special(&v, -1.0, 1.0); ref.d{k} = ({T})v;" for k in range(pl.n + 1))
    ctx = f"{p}{c.name}_ctx_t"
    return f"""
static void run_{c.name}(void)
{{
  {ctx} ctx, before;
  {p}fw_plant_t plant;
  {p}{c.name}_gains_t gains;
  {p}fw_limits_t limits;
  {p}fw_meas_t y;
  {p}fw_ref_t ref;
  double walk[{len(meas)}] = {{{", ".join(_lit(v) for v in nominal)}}};
  double v;
  long n;
  int s;
  {fill_plant}
  {fill_gains}
  limits.u_max = ({T}){_lit(U_MAX)};
  limits.observer_bandwidth = ({T}){_lit(pl.observer_bandwidth)};
  s = {p}{c.name}_init(&ctx, &plant, &gains, &limits, ({T})0.005);
  if (s != 0) {{ printf("init {c.name} %d\\n", s); ++failures; return; }}
  for (n = 0; n < {steps}L; ++n) {{
    {T} u = ({T})123.0;
{walk}
{refs}
    memcpy(&before, &ctx, sizeof(ctx));
    s = {p}{c.name}_step(&ctx, &y, &ref, &u);
    if (s < 0 || s >= {len(STATUS_TABLE)}) {{ ++failures; continue; }}
    ++counts[s];
    if (s != 0) {{
      if (u != ({T})123.0 || memcmp(&before, &ctx, sizeof(ctx)) != 0) {{
        printf("contract {c.name}: status %d wrote\\n", s); ++failures;
      }}
      if (uniform() < 0.5) {{ (void){p}{c.name}_reset(&ctx); }}
    }} else if (!(fabs((double)u) <= {_lit(U_MAX)})) {{
      printf("contract {c.name}: u = %g\\n", (double)u); ++failures;
    }}
  }}
}}
"""


def driver_source(plant, precision: str, steps: int) -> str:
    """The C driver of ``plant``'s firmware API in ``precision``."""
    T = "double" if precision == "double" else "float"
    p = plant.prefix if precision == "double" else plant.float_prefix
    header = f"{plant.file_stem}_fw.h" if precision == "double" else f"{plant.file_stem}_fw_f32.h"
    ctrls = list(controllers().values())
    body = "".join(_controller_block(plant, c, T, p, steps) for c in ctrls)
    calls = "\n".join(f"  run_{c.name}();" for c in ctrls)
    return (_PRELUDE % {"header": header, "nstatus": len(STATUS_TABLE)} + body
            + f"""
int main(void)
{{
  int i;
{calls}
  for (i = 0; i < {len(STATUS_TABLE)}; ++i) {{
    printf("status %d %ld\\n", i, counts[i]);
  }}
  printf("%ld contract failures\\n", failures);
  return failures == 0 ? 0 : 1;
}}
""")


@dataclass
class FwSanitizeResult:
    """One driver's run: exit code, the count of each status, stdout and stderr."""

    plant: str
    precision: str
    returncode: int
    counts: dict
    stdout: str
    stderr: str

    @property
    def passed(self) -> bool:
        return self.returncode == 0 and "contract failures" in self.stdout and \
            "0 contract failures" in self.stdout and "runtime error" not in self.stderr


def run_fw_sanitize(steps: int = 20_000, generated_dir: Path | None = None) -> list[FwSanitizeResult]:
    """Build and run the driver for every plant and precision (ValueError: no compiler
    with ASan + UBSan)."""
    cc = sanitizer_compiler()
    if cc is None:
        raise ValueError("no compiler builds an ASan + UBSan program (gcc or clang)")
    g = Path(generated_dir or default_generated_dir())
    out = []
    for plant in plants().values():
        for precision in ("double", "float"):
            stem = plant.file_stem if precision == "double" else f"{plant.file_stem}_f32"
            fw = f"{plant.file_stem}_fw" if precision == "double" else f"{plant.file_stem}_fw_f32"
            flags = [*SANITIZE_FLAGS, "-std=c99", f"-I{g}"]
            with tempfile.TemporaryDirectory(prefix="maglev_fwsan_") as work:
                src = Path(work) / f"fw_sanitize_{fw}.c"
                src.write_text(driver_source(plant, precision, steps))
                objs = [compile_object(cc, src, flags), compile_object(cc, g / f"{fw}.c", flags),
                        compile_object(cc, g / f"{stem}.c", flags)]
                exe = link(cc, objs, SANITIZE_FLAGS, f"fw_sanitize_{fw}").path
                p = run([exe], timeout=RUN_LIMIT, check=False, env=SANITIZE_ENV)
            counts = {int(a): int(b) for a, b in re.findall(r"^status (\d+) (\d+)$", p.stdout, re.M)}
            out.append(FwSanitizeResult(plant.name, precision, p.returncode, counts, p.stdout,
                                        p.stderr))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m maglev_sym.embedded.fw_sanitize",
                                 description="the firmware step under ASan + UBSan, random inputs")
    ap.add_argument("--steps", type=int, default=20_000, help="steps per controller")
    args = ap.parse_args(argv)
    ok = True
    for r in run_fw_sanitize(args.steps):
        names = {STATUS_TABLE[k].macro: v for k, v in r.counts.items() if v}
        print(f"{r.plant} {r.precision}: {'PASS' if r.passed else 'FAIL'} {names}")
        ok = ok and r.passed
        if not r.passed:
            print(r.stdout[-2000:], r.stderr[-2000:])
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
