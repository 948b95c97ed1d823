"""The C example in README.md compiles with the strict flags and runs against generated/."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np

from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.build import STRICT_FLAGS, default_generated_dir, find_compiler
from maglev_sym.runtime.parameters import PAPER_NESTED, PAPER_PLANT, SineReference

ROOT = Path(__file__).resolve().parents[1]

MAIN = r"""
#include <stdio.h>
int control_step(double t, const double x[3], double *u);
int main(void)
{
    const double x[3] = {0.4, 0.0, 5.0};
    const double bad[3] = {0.0, 0.0, 5.0};
    double u = 123.0;
    int s = control_step(0.0, x, &u);
    printf("%d %.17g\n", s, u);
    u = 123.0;
    s = control_step(0.0, bad, &u);
    printf("%d %.17g\n", s, u);
    return 0;
}
"""


def test_readme_c_example_compiles_and_matches_python(tmp_path):
    text = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```c\n(.*?)```", text, re.S)
    assert len(blocks) == 1
    (tmp_path / "example.c").write_text(blocks[0])
    (tmp_path / "main.c").write_text(MAIN)
    g = default_generated_dir()
    exe = tmp_path / "example"
    cmd = [find_compiler(), *STRICT_FLAGS, f"-I{g}", "-c", str(tmp_path / "example.c"), "-o",
           str(tmp_path / "example.o")]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    # main.c uses stdio (the test driver, not the library): compile it separately, not -pedantic
    subprocess.run([find_compiler(), "-std=c99", "-c", str(tmp_path / "main.c"), "-o",
                    str(tmp_path / "main.o")], check=True)
    subprocess.run([find_compiler(), "-std=c99", str(tmp_path / "main.o"),
                    str(tmp_path / "example.c"), str(g / "maglev.c"), f"-I{g}", "-o", str(exe),
                    "-lm"], check=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    lib = load_library()
    r = lib.call("ref_sine", [0.0], SineReference().as_array())
    u_py = lib.call("nested", [0.4, 0.0, 5.0], r, PAPER_PLANT.as_array(),
                    PAPER_NESTED.as_array())[0]
    assert out[0] == "0" and np.isclose(float(out[1]), u_py, rtol=1e-14)
    assert out[2] == "3" and float(out[3]) == 123.0  # singular: status 3, u untouched
