"""The host side of the step API's processor-in-the-loop (:mod:`.pil_step`): the lines of
``pil_step_main.c`` and ``pil_step_host.c`` parsed, the instruction counter converted and
the target's closed loops compared with the host's replay.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .pil_compare import ulp_distance

__all__ = ["ICOUNT_SHIFT", "SYSTICK_NS", "LoopRun", "parse_target", "parse_host",
           "instructions", "compare_replay"]

#: QEMU ``-icount shift=N``: the virtual clock advances 2^N ns per instruction
ICOUNT_SHIFT = 8
#: ns per SysTick count on QEMU's MPS2 boards (the 25 MHz processor clock)
SYSTICK_NS = 40


def instructions(ticks, empty: int = 0):
    """SysTick counts -> instructions (exact while 2^shift / SYSTICK_NS > 2: each instruction
    is 6.4 counts, the rounding error below one count), minus the empty bracket's."""
    n = np.rint(np.asarray(ticks, dtype=np.float64) * SYSTICK_NS / 2.0**ICOUNT_SHIFT)
    return n.astype(np.int64) - empty


@dataclass
class LoopRun:
    """One closed loop (case, scenario) as printed: per sample k the status, u, y, r as
    bits and the SysTick counts of the step and of the reference."""

    init_status: int | None = None
    end_status: int | None = None
    k: list = field(default_factory=list)
    status: list = field(default_factory=list)
    u: list = field(default_factory=list)
    y: list = field(default_factory=list)
    r: list = field(default_factory=list)
    step_ticks: list = field(default_factory=list)
    ref_ticks: list = field(default_factory=list)
    checked_ticks: list = field(default_factory=list)  # the old sequence's law (0: not run)
    old_ref_ticks: list = field(default_factory=list)  # ... and its ref_sine
    libm_calls: int = 0
    overflow: bool = False

    def arrays(self) -> None:
        for n in ("k", "status", "step_ticks", "ref_ticks", "checked_ticks", "old_ref_ticks"):
            setattr(self, n, np.asarray(getattr(self, n), dtype=np.int64))
        for n in ("u", "y", "r"):
            setattr(self, n, np.asarray(getattr(self, n), dtype=np.uint32))


def _hex(p) -> list[int]:
    return [int(h, 16) for h in p]


def parse_target(text: str) -> dict:
    """The firmware's lines: ``loops`` {(case, scen): LoopRun}, ``calibration`` {n: ticks},
    ``grid`` / ``grid_checked`` {case: {status: (count, sum, max, argmax)}} (the step /
    the checked law), ``bad`` {(case, j): (status,
    ticks, untouched, same)}, ``begin``/``end``."""
    out = {"loops": {}, "calibration": {}, "grid": {}, "grid_checked": {}, "bad": {},
           "begin": False, "end": False}
    loops = out["loops"]
    for ln in text.splitlines():
        p = ln.split()
        if not p:
            continue
        tag = p[0]
        if tag in ("BEGIN", "END"):
            out[tag.lower()] = True
        elif tag == "C":
            out["calibration"][int(p[1])] = int(p[2])
        elif tag in ("I", "U", "R"):
            run = loops.setdefault((int(p[1]), int(p[2])), LoopRun())
            if tag == "I":
                run.init_status = int(p[3])
            elif tag == "R":
                run.end_status = int(p[3])
            else:
                run.k.append(int(p[3]))
                run.status.append(int(p[4]))
                run.u.append(int(p[5], 16))
                run.y.append(_hex(p[6:8]))
                run.r.append(_hex(p[8:12]))
                run.step_ticks.append(int(p[12]))
                run.ref_ticks.append(int(p[13]))
                run.checked_ticks.append(int(p[14]))
                run.old_ref_ticks.append(int(p[15]))
                run.libm_calls += (len(p) - 16) // 3
                run.overflow |= "overflow" in p
        elif tag in ("G", "K"):
            out["grid" if tag == "G" else "grid_checked"].setdefault(int(p[1]), {})[int(p[2])] = (
                int(p[3]), int(p[4], 16), int(p[5]), int(p[6]))
        elif tag == "O":
            out["bad"][(int(p[1]), int(p[2]))] = tuple(int(v) for v in p[3:7])
    for run in loops.values():
        run.arrays()
    return out


def parse_host(text: str) -> dict:
    """The replay's lines: ``samples`` {(case, scen): (k, status, u, r)} arrays, ``init``
    {(case, scen): status}, ``mismatches`` and ``unused`` (the M line; None if absent)."""
    rows: dict = {}
    out = {"samples": {}, "init": {}, "mismatches": None, "unused": None}
    for ln in text.splitlines():
        p = ln.split()
        if not p:
            continue
        if p[0] == "H":
            rows.setdefault((int(p[1]), int(p[2])), []).append(
                [int(p[3]), int(p[4])] + _hex(p[5:10]))
        elif p[0] == "J":
            out["init"][(int(p[1]), int(p[2]))] = int(p[3])
        elif p[0] == "M":
            out["mismatches"], out["unused"] = int(p[1]), int(p[2])
    for key, v in rows.items():
        a = np.array(v, dtype=np.int64)
        out["samples"][key] = (a[:, 0], a[:, 1], a[:, 2].astype(np.uint32),
                               a[:, 3:].astype(np.uint32))
    return out


def _as_float(bits: np.ndarray) -> np.ndarray:
    return np.asarray(bits, dtype=np.uint32).view(np.float32).astype(np.float64)


def compare_replay(run: LoopRun, host: tuple | None) -> dict:
    """The host's replay of one loop against the target: samples, bit-identical u, largest
    ulp and |du|, identical statuses and references, the first differing sample."""
    n = len(run.k)
    res = {"samples": n, "host_samples": 0 if host is None else len(host[0]),
           "u_identical": 0, "max_ulp": 0, "max_abs_du": 0.0, "status_identical": 0,
           "r_identical": 0, "first_difference": None}
    if host is None or len(host[0]) != n or n == 0 or not np.array_equal(host[0], run.k):
        return res
    _, hs, hu, hr = host
    ok = (run.status == 0) & (hs == 0)
    same = (hu == run.u) & (hs == run.status)  # u is 0 on both where the step refused
    res["u_identical"] = int(np.sum(same))
    res["status_identical"] = int(np.sum(hs == run.status))
    res["r_identical"] = int(np.sum(np.all(hr == run.r, axis=1)))
    if ok.any():
        ulp = ulp_distance(_as_float(hu[ok]).astype(np.float32),
                           _as_float(run.u[ok]).astype(np.float32))
        res["max_ulp"] = int(ulp.max())
        res["max_abs_du"] = float(np.max(np.abs(_as_float(hu[ok]) - _as_float(run.u[ok]))))
    diff = np.flatnonzero(~same)
    res["first_difference"] = int(run.k[diff[0]]) if diff.size else None
    return res
