"""Trajectories of the generated simulator against a baseline commit's (issue 12's
"equal to today's" check); writes a one-paragraph summary to compare_builds.txt.

    .venv/bin/python benchmarks/compare_builds.py [--baseline COMMIT]

Both builds' ``maglev_simulate`` run the same closed loops: every registered controller,
the sine and Bezier references, five initial states, the nominal and a mismatched
controller model (m 10 % off), continuous-time control, a voltage limit of 30 V and a
5-step zero-order hold; 8 s at dt = 1 ms.  Compared: status, row count, t_stop and the
largest |dx| over each run, and whether the two runs are identical bit for bit.  A run's
own rounding sensitivity is measured on the baseline: the same run with one controller
parameter (Ce) changed by one ulp; a run whose difference is of the order of that
sensitivity differs by rounding only (runs through x1 = 0, sliding modes and the voltage
limit amplify rounding).
"""

from __future__ import annotations

import argparse
import ctypes
import math
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(ROOT))

from harness import compile_shared  # noqa: E402

from maglev_sym.controllers import controller_id, controllers  # noqa: E402
from maglev_sym.files.atomic_io import atomic_write_text  # noqa: E402
from maglev_sym.references import reference_id  # noqa: E402
from maglev_sym.runtime.simulation import resolve_inputs  # noqa: E402
from maglev_sym.studies.experiments import equilibrium_current  # noqa: E402

N = 8000
DT = 1e-3
CLEAR = 0.05


def load(gen: Path, out: Path):
    lib = ctypes.CDLL(str(compile_shared([gen / "maglev.c", gen / "maglev_sim.c"], [gen], out)))
    vp = ctypes.c_void_p
    lib.maglev_simulate.argtypes = [ctypes.c_int, ctypes.c_int] + [vp] * 5 + [
        ctypes.c_double, ctypes.c_long, ctypes.c_long, ctypes.c_double] + [vp] * 7
    return lib


def run(lib, c, r, x0, mismatch, hold, umax, ulp=False):
    _, p, pc, g, rp = resolve_inputs(c, r, x0, None, None, None, None, None)
    arrs = [np.array(x0, float), p.as_array().copy(), pc.as_array().copy(),
            g.as_array().copy(), rp.as_array().copy()]
    if mismatch:
        arrs[2][3] *= 1.1
    if ulp:
        arrs[2][0] = np.nextafter(arrs[2][0], np.inf)
    logs = [np.empty(N + 1), np.empty(3 * (N + 1)), np.empty(N + 1), np.empty(N + 1),
            np.empty(N + 1)]
    rows, m = ctypes.c_long(0), np.empty(5)
    st = lib.maglev_simulate(controller_id(c), reference_id(r), *[a.ctypes.data for a in arrs],
                             DT, N, hold, umax, *[a.ctypes.data for a in logs],
                             ctypes.addressof(rows), m.ctypes.data)
    k = rows.value
    return st, k, m[4], logs[1][:3 * k].reshape(k, 3)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--baseline", default="088966b", help="commit to compare with")
    ap.add_argument("--out", type=Path, default=HERE / "compare_builds.txt")
    a = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        wt = tmp / "base"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(wt),
                        a.baseline], check=True, capture_output=True)
        try:
            base = load(wt / "generated", tmp / "base.so")
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(wt)],
                           capture_output=True)
        new = load(ROOT / "generated", tmp / "new.so")
        x0s = [(0.4, 0.0, 6.5), (0.4, 0.0, equilibrium_current(0.4)),
               (-0.1, 0.0, equilibrium_current(-0.1)), (0.3, 0.1, 5.0), (-0.1, 0.0, 0.5)]
        total = same = identical = 0
        worst, worst_ratio, worst_well, rows = 0.0, 0.0, 0.0, []
        # runs that stay clear of the zero gap (|sin x1| >= CLEAR in both builds): the
        # regular form of the crossing must move them at rounding level only
        clear, n_clear = {}, 0
        for c in controllers():
            for r in ("sine", "bezier"):
                for x0 in x0s:
                    for mismatch in (False, True):
                        for hold, umax in ((0, math.inf), (0, 30.0), (5, math.inf)):
                            total += 1
                            A = run(base, c, r, x0, mismatch, hold, umax)
                            B = run(new, c, r, x0, mismatch, hold, umax)
                            if A[0] != B[0] or A[1] != B[1] or abs(A[2] - B[2]) > 1e-12:
                                rows.append(f"{c}/{r} x0={x0} mismatch={mismatch} hold={hold} "
                                            f"u_max={umax}: status {A[0]} -> {B[0]}, rows "
                                            f"{A[1]} -> {B[1]}, t_stop {float(A[2])!r} -> {float(B[2])!r}")
                                continue
                            same += 1
                            # bit for bit: status, rows, t_stop and every logged state
                            identical += (A[0] == B[0] and A[1] == B[1]
                                          and float(A[2]).hex() == float(B[2]).hex()
                                          and A[3].tobytes() == B[3].tobytes())
                            if not A[1]:
                                continue
                            dx = float(np.max(np.abs(A[3] - B[3])))
                            S = run(base, c, r, x0, mismatch, hold, umax, ulp=True)
                            k = min(S[1], A[1])
                            sens = float(np.max(np.abs(S[3][:k] - A[3][:k]))) if k else 0.0
                            worst = max(worst, dx)
                            if min(np.min(np.abs(np.sin(A[3][:, 0]))),
                                   np.min(np.abs(np.sin(B[3][:, 0])))) >= CLEAR:
                                n_clear += 1
                                clear[c] = max(clear.get(c, 0.0), dx)
                            if sens <= 1e-13:
                                worst_well = max(worst_well, dx)
                            worst_ratio = max(worst_ratio, dx / max(sens, 1e-15))
        text = (f"{total} runs: {same} with the same status, row count and t_stop (to 1e-12 s), "
                f"{identical} identical bit for bit (status, rows, t_stop and every logged state)"
                + (f"; different: {'; '.join(rows)}" if rows else "")
                + f"; max |dx| = {worst:.1e} over all runs; over the runs whose own change under "
                f"a 1-ulp change of the controller's Ce is at most 1e-13 (well conditioned), "
                f"max |dx| = {worst_well:.1e}; the largest ratio of a run's |dx| to that "
                f"sensitivity is {worst_ratio:.3g}; over the {n_clear} runs that stay clear of "
                f"the zero gap (|sin x1| >= {CLEAR:g} in both builds), max |dx| per "
                "controller: " + ", ".join(f"{k} {v:.1e}" for k, v in clear.items())
                + f" (baseline {a.baseline}).")
    atomic_write_text(a.out, text + "\n")
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
