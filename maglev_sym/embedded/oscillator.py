"""The error of the firmware's sine oscillator (``<prefix>fw_sine_osc_*``), measured on the
host over a run of samples: ``python -m maglev_sym.embedded.oscillator [--samples N]``.

The harness ``oscillator_error.c`` runs the double and the float oscillator of the default
plant (the paper's sine, 0.4 + 0.1 sin(pi t / 4), Ts = 1 ms) and compares every sample with
the exact reference in long double, at t = k Ts with Ts as the firmware's type holds it,
and, for y*, at t = k * 1 ms exactly (the float 0.001f is 4.7e-8 too long: that clock
error is the firmware's, not the oscillator's).  docs/FIRMWARE_STEP.md quotes a day.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

from ..plants import default_plant
from ..runtime.build import default_generated_dir, find_compiler

__all__ = ["oscillator_error", "DAY_SAMPLES"]

#: a day of samples at 1 kHz
DAY_SAMPLES = 86_400_000
_HERE = Path(__file__).parent


def oscillator_error(precision: str, samples: int, generated_dir: Path | None = None) -> dict:
    """The largest error of each derivative over ``samples`` samples.

    Returns
    -------
    dict
        ``{"samples": n, "d0".."d3": worst |error| at t = k Ts(T), "d0_nominal": worst
        |error| of y* at t = k * 1 ms}``.
    """
    if precision not in ("double", "float"):
        raise ValueError(f"precision must be 'double' or 'float', got {precision!r}")
    g = Path(generated_dir or default_generated_dir())
    plant = default_plant()
    stem = plant.file_stem if precision == "double" else f"{plant.file_stem}_f32"
    fw = f"{plant.file_stem}_fw" if precision == "double" else f"{plant.file_stem}_fw_f32"
    p = plant.prefix if precision == "double" else plant.float_prefix
    defs = [f'-DFW_HEADER="{fw}.h"', f"-DT={precision}", f"-DP(n)={p}##n",
            f"-DFW(n)={p}fw_##n"]
    with tempfile.TemporaryDirectory(prefix="maglev_osc_") as work:
        exe = Path(work) / "osc"
        cmd = [find_compiler(), "-std=c99", "-O2", "-ffp-contract=off", f"-I{g}", *defs,
               str(_HERE / "oscillator_error.c"), str(g / f"{fw}.c"), str(g / f"{stem}.c"),
               "-lm", "-o", str(exe)]
        subprocess.run(cmd, check=True, capture_output=True, text=True)
        out = subprocess.run([str(exe), str(int(samples))], check=True, capture_output=True,
                             text=True).stdout.split()
    keys = ["samples", "d0", "d1", "d2", "d3", "d0_nominal"]
    return {k: (int(v) if k == "samples" else float(v)) for k, v in zip(keys, out)}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m maglev_sym.embedded.oscillator",
                                 description="error of the firmware's sine oscillator")
    ap.add_argument("--samples", type=int, default=DAY_SAMPLES, help="default: a day at 1 kHz")
    args = ap.parse_args(argv)
    for prec in ("double", "float"):
        r = oscillator_error(prec, args.samples)
        print(f"{prec}: {r['samples']} samples: max |error| y* {r['d0']:.3g}, y*' {r['d1']:.3g}, "
              f"y*'' {r['d2']:.3g}, y*''' {r['d3']:.3g}; y* against t = k * 1 ms exactly "
              f"{r['d0_nominal']:.3g}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
