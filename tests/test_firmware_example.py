"""The firmware control loop of docs/FIRMWARE_STEP.md compiles with the strict flags and,
in closed loop with the generated plant on the host, tracks as the Python firmware loop."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np

import maglev_sym as ms
from maglev_sym.runtime.build import STRICT_FLAGS, default_generated_dir, find_compiler

ROOT = Path(__file__).resolve().parents[1]

#: the host's rig: the double plant (generated RK4, 1 ms steps) around the doc's loop
RIG = r"""
#include <math.h>
#include <stdio.h>
#include "maglev_fw.h"
#include "maglev_fw_f32.h"

int control_init(maglevf_nested_integral_ctx_t *ctx, maglevf_fw_sine_osc_t *osc);
int control_tick(maglevf_nested_integral_ctx_t *ctx, maglevf_fw_sine_osc_t *osc,
                 float angle, float current, float *u);

int main(void)
{
  maglevf_nested_integral_ctx_t ctx;
  maglevf_fw_sine_osc_t osc;
  maglev_fw_plant_t plant = {9.9081e-6, 0.01, 0.2, 0.6, 9.81, 0.009, 0.2703, 4.5};
  double x[3] = {0.4, 0.0, 5.465460850770263};
  double sum = 0.0;
  long k;
  int s = control_init(&ctx, &osc);
  for (k = 0; k < 2000 && s == 0; ++k) { /* 10 s at 200 Hz */
    float u = 123.0f;
    const double t = (double)k * 0.005;
    s = control_tick(&ctx, &osc, (float)x[0], (float)x[2], &u);
    if (s == 0) {
      s = maglev_fw_plant_advance(x, (double)u, &plant, 0.001, 5L, x);
    }
    if (k >= 1600) {
      const double e = x[0] - (0.4 + 0.1 * sin(0.7853981633974483 * (t + 0.005)));
      sum += e * e;
    }
  }
  printf("%d %ld %.17g\n", s, k, sqrt(sum / 400.0));
  return 0;
}
"""


def test_the_documented_control_loop_compiles_and_tracks(tmp_path):
    """Kills: a doc example that no longer compiles against the generated header (a
    renamed field or function), or one whose loop does not track (a wrong period, the
    measurements swapped)."""
    text = (ROOT / "docs" / "FIRMWARE_STEP.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```c\n(.*?)```", text, re.S)
    assert len(blocks) == 2  # the prototypes, then the loop
    (tmp_path / "loop.c").write_text(blocks[-1])
    (tmp_path / "rig.c").write_text(RIG)
    g = default_generated_dir()
    cc = find_compiler()
    subprocess.run([cc, *STRICT_FLAGS, f"-I{g}", "-c", str(tmp_path / "loop.c"), "-o",
                    str(tmp_path / "loop.o")], check=True, capture_output=True, text=True)
    exe = tmp_path / "rig"
    subprocess.run([cc, "-std=c99", "-O2", f"-I{g}", str(tmp_path / "rig.c"),
                    str(tmp_path / "loop.c"), *(str(g / f) for f in (
                        "maglev_fw.c", "maglev_fw_f32.c", "maglev.c", "maglev_f32.c")),
                    "-lm", "-o", str(exe)], check=True, capture_output=True, text=True)
    status, steps, rms = subprocess.run([str(exe)], check=True, capture_output=True,
                                        text=True).stdout.split()
    assert status == "0" and steps == "2000"
    py = ms.simulate("nested_integral", "sine", sample_period=5e-3, u_max=30.0,
                     backend="firmware_f32")
    e = py.x[-2000:, 0] - py.x1_ref[-2000:]
    py_rms = float(np.sqrt(np.mean(e ** 2)))
    assert float(rms) <= 1e-3  # docs/CONTROLLERS.md's criterion
    assert abs(float(rms) - py_rms) <= 0.1 * py_rms, (rms, py_rms)
