"""Closed-loop PIL of the firmware step API (``maglev_sym.embedded.pil_step``, docs/EMBEDDED.md
section 4b): every plant and controller's float step on QEMU's Cortex-M4F against the host.
The QEMU tests skip, with the reason, when arm-none-eabi-gcc with newlib or qemu-system-arm
is missing (CI installs them and fails on a skip).

No wall-clock limit is asserted: the firmware runs a finite program and every bound is on
instruction counts, which QEMU's ``-icount`` makes deterministic.
"""

from __future__ import annotations

import math
import re
import subprocess

import numpy as np
import pytest

from maglev_sym.controllers import controllers
from maglev_sym.embedded.toolchain import have, newlib_installed
from maglev_sym.plants import plants

pytestmark = pytest.mark.slow  # compiles and runs harnesses: scheduled first

need_qemu = pytest.mark.skipif(
    not (newlib_installed() and have("qemu-system-arm")),
    reason="arm-none-eabi-gcc with newlib or qemu-system-arm not installed (apt-get install -y "
           "gcc-arm-none-eabi libnewlib-arm-none-eabi qemu-system-arm)")


def test_cases_are_the_registries_and_the_data_exact(tmp_path):
    """One case per plant x controller of the registries; the C data are the Python values
    bit for bit; the grid holds every corner of each plant's declared range.  Kills: a
    hand-kept case list, a decimal literal, a grid without its corners."""
    from maglev_sym.embedded.pil_step_cases import step_cases, write_cases

    sps, cases = write_cases(tmp_path / "pil_step_cases.c")
    assert [(sps[c.plant].plant.name, c.controller) for c in cases] == [
        (p, c) for p in plants() for c in controllers()]
    assert cases == step_cases()
    text = (tmp_path / "pil_step_cases.c").read_text()
    for i, s in enumerate(sps):
        m = re.search(rf"static const double p{i}_x0_0\[\d+\] = \{{(.*?)\}};", text)
        assert np.array_equal([float.fromhex(v) for v in m.group(1).split(",")], s.x0["sine"])
        m = re.search(rf"static const float p{i}_grid_x\[\d+\] = \{{(.*?)\}};", text)
        grid = np.array([float.fromhex(v.strip().rstrip("f")) for v in m.group(1).split(",")])
        assert np.array_equal(grid, s.grid_x.astype(np.float32).astype(float).ravel())
        lo, hi = np.array(s.plant.state_range, dtype=np.float32).T
        for corner in np.array(np.meshgrid(*zip(lo, hi, strict=True))).reshape(len(lo), -1).T:
            assert any(np.array_equal(g, corner) for g in s.grid_x.astype(np.float32))
        assert len(s.bad_status) == len(s.bad_y) > 0


def test_splice_inserts_then_replaces_the_section():
    """The section goes before section 5 with a summary row; a second splice replaces it
    (no duplicate, the rest untouched).  Kills a splice that appends a second copy."""
    from maglev_sym.embedded.pil_step_report import BEGIN, END, VERDICT, splice

    doc = ("# T\n\n## Summary\n\n| check | result |\n|---|---|\n| PIL cortex-m3 | PASS |\n"
           "| fuzzing | PASS |\n\n## 4. PIL\n\ntext\n\n## 5. Static analysis\n\nmore\n")
    one = splice(doc, f"{BEGIN}\nFIRST\n{END}", False)
    assert one.index("## 4.") < one.index("FIRST") < one.index("## 5.")
    assert f"| {VERDICT} | **FAIL** |" in one
    assert one.index(f"| {VERDICT}") < one.index("| fuzzing")  # after the PIL rows
    two = splice(one, f"{BEGIN}\nSECOND\n{END}", True)
    assert "FIRST" not in two and "SECOND" in two and two.count(BEGIN) == 1
    assert f"| {VERDICT} | PASS |" in two and two.count(f"| {VERDICT}") == 1
    assert two.endswith("more\n")


def test_host_twin_runs_every_closed_loop(tmp_path):
    """The host twin (the same C, natively) runs each case's loops: the sine scenario of
    every case completes, every sample's u within the limit.  Kills a glue that mixes up
    measurements, references or the plant of a case."""
    from maglev_sym.embedded.pil_step import build_host
    from maglev_sym.embedded.pil_step_cases import U_MAX, write_cases

    sps, cases = write_cases(tmp_path / "pil_step_cases.c")
    out = subprocess.run([build_host(tmp_path / "pil_step_cases.c"), "loop"],
                         capture_output=True, text=True, check=True).stdout
    ends = {(int(p[1]), int(p[2])): int(p[3]) for p in map(str.split, out.splitlines())
            if p[0] == "R"}
    assert {k for k, v in ends.items() if k[1] == 0 and v == 0} == {
        (j, 0) for j in range(len(cases))}
    u = [np.frombuffer(bytes.fromhex(p[5]), ">f4")[0] for p in map(str.split, out.splitlines())
         if p[0] == "U" and p[4] == "0"]
    assert len(u) > 3200 * len(cases) and max(abs(v) for v in u) <= U_MAX


@pytest.fixture(scope="module")
def step_pil(tmp_path_factory):
    from maglev_sym.embedded.pil_step import run_step_pil

    base = tmp_path_factory.mktemp("pil_step")
    return run_step_pil("cortex-m4f", base), base


@need_qemu
def test_target_equals_host_bit_for_bit(step_pil):
    """With the target's libm results, the host's float step gives every u, status and
    reference the target gave, over every case and both scenarios; the timing build equals
    the trace build.  Kills: any difference of the step's arithmetic between the target and
    the host (contraction, a flag, an uninitialised context field), a libm call the log
    misses, a logging build that changes results."""
    res, _ = step_pil
    assert res.passed, res.failures
    assert res.mismatches == 0 and res.trace_is_timing
    assert len(res.cases) == len(plants()) * len(controllers())
    for cr in res.cases:
        for scen, lp in cr.loops.items():
            rp = lp["replay"]
            assert lp["samples"] > 0 and lp["init_status"] == 0, (cr.controller, scen)
            assert rp["u_identical"] == rp["r_identical"] == rp["status_identical"] \
                == lp["samples"], (cr.plant, cr.controller, scen, rp)
    # the sine scenario completes everywhere; the beam's steps call sinf/cosf
    assert all(cr.loops["sine"]["end_status"] == 0 for cr in res.cases)
    assert any(lp["libm_calls"] > lp["samples"] for cr in res.cases for lp in cr.loops.values())


@need_qemu
def test_replay_detects_a_changed_measurement(step_pil):
    """The comparison can fail: one measurement bit flipped in the target's trace makes
    the host's u differ from that sample on.  Kills a replay that echoes the target."""
    from maglev_sym.embedded.pil_step import build_host
    from maglev_sym.embedded.pil_step_compare import compare_replay, parse_host, parse_target

    _, base = step_pil
    d = base / "pil_step_cortex-m4f"
    text = (d / "qemu_trace.txt").read_text()
    lines = text.splitlines()
    i = next(n for n, ln in enumerate(lines) if ln.startswith("U 0 0 100 "))
    p = lines[i].split()
    p[6] = f"{int(p[6], 16) ^ 1:08x}"  # the angle's last bit
    lines[i] = " ".join(p)
    host = build_host(d / "pil_step_cases.c")
    rep = parse_host(subprocess.run([host, "replay"], input="\n".join(lines) + "\n",
                                    capture_output=True, text=True, check=True).stdout)
    cmp = compare_replay(parse_target(text)["loops"][(0, 0)], rep["samples"][(0, 0)])
    assert cmp["first_difference"] == 100 and cmp["u_identical"] < cmp["samples"]


@need_qemu
def test_instruction_counts_are_counted_and_bounded(step_pil):
    """The counter counts instructions (a loop of n two-instruction iterations: 2 n + 2);
    every accepted step is counted and within STEP_BOUND; a refused sample costs at most
    REFUSED_BOUND and less than the cheapest accepted step of its case, with its status, u
    untouched and the context unchanged.  Kills: a counter that reads 0 or wall time, a
    refused sample that runs the law, a context written on refusal."""
    from maglev_sym.embedded.pil_step import REFUSED_BOUND, STEP_BOUND

    res, _ = step_pil
    assert res.calibration and all(v == 2 * n + 2 for n, v in res.calibration.items())
    for cr in res.cases:
        ok = cr.grid[0]
        assert 100 < ok["max"] <= STEP_BOUND and ok["count"] > 0
        low = min(lp["step_mean_max"][0] for lp in cr.loops.values())
        assert all(lp["step_mean_max"][1] <= STEP_BOUND for lp in cr.loops.values())
        for status, want, n, untouched, same in cr.bad:
            assert status == want and untouched and same, (cr.controller, status, want)
            assert 0 < n <= REFUSED_BOUND and n < low, (cr.controller, n, low)
        assert all(math.isfinite(g["mean"]) for g in cr.grid.values())


@need_qemu
def test_docs_section_is_this_run(step_pil):
    """docs/EMBEDDED.md holds this run's section 4b (every number deterministic) and its
    summary row.  Kills a stale document: rerun `python -m maglev_sym embedded pil-step`."""
    from maglev_sym.embedded.pil_step_report import VERDICT, section_lines
    from maglev_sym.embedded.toolchain import REPO

    res, _ = step_pil
    doc = (REPO / "docs" / "EMBEDDED.md").read_text()
    assert "\n".join(section_lines(res)) in doc, (
        "docs/EMBEDDED.md section 4b is stale: run `python -m maglev_sym embedded pil-step`")
    assert f"| {VERDICT} | PASS |" in doc


def test_cycle_classes_of_the_cortex_m4_timings():
    """The classifier and the weights of pil_step_mix (the Cortex-M4 TRM's table).  Kills:
    a bic or bfi taken for a branch, a vpush of d registers counted by registers, a taken
    branch without its refill, a division at one cycle."""
    from maglev_sym.embedded.pil_step_mix import P_REFILL, classify, cycles

    assert [classify(m, o) for m, o in [
        ("bne.n", "1a4"), ("bic.w", "r4, r4, #1"), ("bfi", "r0, r1, #0, #8"),
        ("vdiv.f32", "s0, s1, s2"), ("vfma.f32", "s0, s1, s2"), ("vldr", "s0, [r0]"),
        ("vpush", "{d8-d12}"), ("ldrd", "r0, r1, [sp]"), ("ldr.w", "r5, [r0, #208]"),
        ("pop", "{r4, pc}"), ("itt", "eq"), ("sdiv", "r0, r1, r2"), ("vmov", "r0, r1, d0"),
        ("vmov", "s0, r0"), ("cbz", "r0, 1b0")]] == [
        "branch", "alu", "alu", "fp_div", "fp_mac", "fp_mem", "fp_multi", "mem_double", "mem",
        "multi", "it", "div", "fp_mov2", "fp", "branch"]
    assert cycles("fp_multi", "{d8-d12}", False, False) == (11, 11)
    assert cycles("branch", "1a4", True, False) == (1 + P_REFILL[0], 1 + P_REFILL[1])
    assert cycles("branch", "1a4", False, False) == (1, 1)
    assert cycles("multi", "{r4, r5, pc}", True, False) == (4 + P_REFILL[0], 4 + P_REFILL[1])
    assert cycles("mem", "r0, [r1]", False, True) == (1, 2)
    assert cycles("div", "r0, r1, r2", False, False) == (2, 12)


@need_qemu
def test_trace_weighs_the_counted_steps(step_pil):
    """The instruction trace finds each case's typical and worst step: the worst counts
    the counter's grid maximum less the call, and the cycle bounds lie between one and
    three cycles per instruction.  Kills a trace that mis-segments the calls."""
    res, _ = step_pil
    for cr in res.cases:
        w, t = cr.mix["worst"], cr.mix["typical"]
        assert w["instructions"] + 1 == cr.grid[0]["max"]
        assert sum(w["mix"].values()) == w["instructions"]
        for m in (w, t):
            lo, hi = m["cycles"]
            assert m["instructions"] <= lo <= hi <= 3 * m["instructions"], (cr.controller, m)
        lp = cr.loops["sine"]
        assert abs(t["instructions"] + 1 - lp["step_mean_max"][0]) < 0.05 * t["instructions"]
