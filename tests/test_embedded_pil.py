"""Processor-in-the-loop (``maglev_sym.embedded.pil``): the generated C on QEMU's Cortex-M4F
against the host.  The QEMU test is skipped, with the reason, when arm-none-eabi-gcc with
newlib or qemu-system-arm is missing (CI installs them).

No wall-clock limit is asserted: the firmware runs a finite program (the recorded points
and two 2 s closed loops); QEMU's time depends on the machine's load.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from maglev_sym.embedded import api
from maglev_sym.embedded.precision import RATIO_BOUND
from maglev_sym.embedded.toolchain import have, newlib_installed

pytestmark = pytest.mark.slow  # compiles and runs harnesses: scheduled first

need_qemu = pytest.mark.skipif(
    not (newlib_installed() and have("qemu-system-arm")),
    reason="arm-none-eabi-gcc with newlib or qemu-system-arm not installed (apt-get install -y "
           "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)")


def test_pil_data_is_exact(tmp_path):
    """The firmware's data are the host's values bit for bit (hex literals; float arrays
    rounded once).  Kills a decimal or rounded literal in pil_data.c."""
    from maglev_sym.embedded.pil_data import record, write_data

    data = record(t_final=0.05)
    path = tmp_path / "pil_data.c"
    write_data(data, path)
    text = path.read_text()
    m = re.search(r"const double pil_xd\[\d+\] = \{(.*?)\};", text, re.S)
    vals = np.array([float.fromhex(v.strip()) for v in m.group(1).split(",")])
    assert np.array_equal(vals, data.x.reshape(-1))
    m = re.search(r"const float pil_xf\[\d+\] = \{(.*?)\};", text, re.S)
    vals = np.array([float.fromhex(v.strip().rstrip("f")) for v in m.group(1).split(",")])
    assert np.array_equal(vals, data.x.astype(np.float32).astype(float).reshape(-1))


def test_ulp_distance():
    from maglev_sym.embedded.pil_compare import ulp_distance

    a = np.float32(1.0)
    assert ulp_distance(a, np.nextafter(a, np.float32(2))) == 1
    assert ulp_distance(np.float32(-0.0), np.float32(0.0)) == 0
    assert ulp_distance(np.float32(-1e-45), np.float32(1e-45)) == 2


@need_qemu
def test_pil_on_qemu_cortex_m4f(tmp_path):
    """Kills: a target result that differs from the host's beyond libm (same variant), a
    float result outside the running-error bound, a wrong status or an output written on
    error on the target, a firmware that drops a manifest function, a closed loop on the
    target that departs from the host's."""
    from maglev_sym.embedded.pil import run_pil

    res = run_pil("cortex-m4f", tmp_path)
    assert res.passed, res.failures
    assert list(res.functions) == api.function_names()  # the firmware's X-macro list
    assert all(c.n == res.functions["nested"].n > 0 for c in res.functions.values())
    assert res.libm["f"]["u_differs_where_libm_agrees"] == 0
    assert res.nested_trajectory.max_ratio_vs_double <= RATIO_BOUND
    assert res.stack[("nested", "f")][1] > 0
