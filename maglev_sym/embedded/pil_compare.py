"""The host side of the processor-in-the-loop run (:mod:`.pil`): the firmware's output
parsed, and each result compared with the host's (bits, ULP, the running-error bound).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..runtime.bindings import host_libm_sincos, load_library
from . import api, points
from .pil_data import PilData
from .precision import U_FLOAT, kernels, running_error

__all__ = ["ulp_distance", "parse_output", "FnComparison", "inputs_of_data", "compare_fn",
           "libm_explains", "loop_deviation"]


def _f32(hexstr: str) -> np.float32:
    return np.frombuffer(int(hexstr, 16).to_bytes(4, "little"), dtype=np.float32)[0]


def _f64(hexstr: str) -> float:
    return float(np.frombuffer(int(hexstr, 16).to_bytes(8, "little"), dtype=np.float64)[0])


def ulp_distance(a, b, dtype=np.float32) -> np.ndarray:
    """Number of representable values between a and b (0 = identical bits)."""
    it = np.int32 if dtype == np.float32 else np.int64
    ia = np.asarray(a, dtype=dtype).view(it).astype(np.int64)
    ib = np.asarray(b, dtype=dtype).view(it).astype(np.int64)
    lo = np.iinfo(it).min
    ia = np.where(ia < 0, lo - ia, ia)
    ib = np.where(ib < 0, lo - ib, ib)
    return np.abs(ia - ib)


def parse_output(text: str) -> dict:
    """Parse the firmware's lines into arrays."""
    out = {"N": {"f": {}, "d": {}}, "S": {}, "K": {}, "M": {}, "L": {"f": {}, "d": {}}, "R": {},
           "begin": False, "end": False}
    for ln in text.splitlines():
        p = ln.split()
        if not p:
            continue
        if p[0] == "BEGIN":
            out["begin"] = True
        elif p[0] == "END":
            out["end"] = True
        elif p[0] == "N":
            conv = _f32 if p[1] == "f" else _f64
            out["N"][p[1]][int(p[2])] = (int(p[3]), conv(p[4]))
        elif p[0] == "S":
            conv = _f32 if p[2] == "f" else _f64
            out["S"].setdefault((p[1], p[2]), {})[int(p[3])] = (int(p[4]),
                                                                 [conv(h) for h in p[5:]])
        elif p[0] == "K":
            out["K"][(p[1], p[2])] = (int(p[3]), int(p[4]))
        elif p[0] == "M":
            out["M"][int(p[1])] = (_f32(p[2]), _f32(p[3]), _f64(p[4]), _f64(p[5]))
        elif p[0] == "L":
            out["L"][p[1]][int(p[2])] = [_f64(h) for h in p[3:7]]
        elif p[0] == "R":
            out["R"][p[1]] = int(p[2])
        elif p[0] == "E":
            out.setdefault("E", {})[(p[1], int(p[2]))] = (int(p[3]), int(p[4]))
        elif p[0] == "T":
            conv = _f32 if p[1] == "f" else _f64
            out.setdefault("T", {})[(p[1], int(p[2]))] = (int(p[3]), int(p[4]),
                                                          [conv(h) for h in p[5:]])
    return out


@dataclass
class FnComparison:
    name: str
    n: int
    status_mismatch: int  # target vs host, same variant
    f_bit_exact: int  # points whose every output is bit-identical (float)
    f_max_ulp: int
    f_max_same_ratio: float  # |f_target - f_host| / (u m)
    d_bit_exact: int
    d_max_ulp: int
    max_ratio_vs_double: float  # |f_target - f_double| / (u m)
    max_rel_vs_double: float


def inputs_of_data(name: str, data: PilData, sub: bool):
    """Inputs of ``name`` on the subset, or (``sub`` False) of the recorded loop's
    controller on every recorded point."""
    f = api.function(name)
    if sub:
        return points.inputs_of(f, data.points, data.params)
    return points.inputs_of(f, {"x": data.x, "ref": data.r}, data.params)


def compare_fn(name, inputs, tgt_f, tgt_d, n_out) -> FnComparison:
    ld, lf = load_library(), load_library(precision="float")
    n = len(tgt_f)
    xf = [np.asarray(a, dtype=np.float32) for a in inputs]
    hf, sf = lf.batch(name, *xf, check=False)
    hd, sd = ld.batch(name, *[np.asarray(a, dtype=float) for a in inputs], check=False)
    hdf, sdf = ld.batch(name, *[a.astype(np.float64) for a in xf], check=False)
    xdf = [a.astype(np.float64) if a.ndim > 1 else np.tile(a.astype(np.float64), (n, 1))
           for a in xf]
    _, m, amb = running_error(kernels()[name], xdf)  # amb: sign() within 4 u m of 0, not compared
    st_f = np.array([tgt_f[i][0] for i in range(n)])
    st_d = np.array([tgt_d[i][0] for i in range(n)])
    ok_f = st_f == 0
    ok_d = st_d == 0
    of = np.full((n, n_out), np.nan, dtype=np.float32)
    od = np.full((n, n_out), np.nan)
    for i in range(n):
        if ok_f[i]:
            of[i] = np.asarray(tgt_f[i][1], dtype=np.float32)
        if ok_d[i]:
            od[i] = np.asarray(tgt_d[i][1])
    mism = int((st_f != sf).sum() + (st_d != sd).sum())
    bf = ok_f & (sf == 0)
    bd, cf = ok_d & (sd == 0), bf & ~amb
    ulp_f = ulp_distance(of[bf], hf[bf]) if bf.any() else np.zeros((0, n_out), dtype=np.int64)
    ulp_d = ulp_distance(od[bd], hd[bd], np.float64) if bd.any() else np.zeros((0, n_out),
                                                                                 dtype=np.int64)
    with np.errstate(divide="ignore", invalid="ignore"):
        e_same = np.abs(of[cf].astype(float) - hf[cf].astype(float))
        r_same = np.where(e_same == 0, 0.0, e_same / (U_FLOAT * m[cf]))
        bdf = ok_f & (sdf == 0) & ~amb
        e_dd = np.abs(of[bdf].astype(float) - hdf[bdf])
        r_dd = np.where(e_dd == 0, 0.0, e_dd / (U_FLOAT * m[bdf]))
        bm = ok_f & (sd == 0) & ~amb
        den = np.abs(hd[bm])
        rel = np.where(den > 0, np.abs(of[bm].astype(float) - hd[bm]) / np.where(den > 0, den, 1),
                       0.0)

    def mx(a):
        return float(a.max()) if a.size else 0.0

    return FnComparison(name, n, mism, int((ulp_f == 0).all(axis=1).sum()), int(mx(ulp_f)),
                        mx(r_same), int((ulp_d == 0).all(axis=1).sum()), int(mx(ulp_d)), mx(r_dd),
                        mx(rel))


def libm_explains(data: PilData, parsed: dict) -> dict:
    """Where the target's and the host's libm agree on sin/cos of x1, is u bit-identical?

    The controller's only libm calls on the recorded loop are sin(x1) and cos(x1)
    (fmin/fmax are exact); everything else is IEEE + - * / with one rounding each,
    identical on both machines.  So u must be bit-identical at every point where the
    two libms return identical sin and cos.
    """

    ld, lf = load_library(), load_library(precision="float")
    p = data.params
    xf = data.x.astype(np.float32)
    hf, _ = lf.batch("nested", xf, data.r.astype(np.float32), p["plant"].astype(np.float32),
                     p["nested"].astype(np.float32), check=False)
    hd, _ = ld.batch("nested", data.x, data.r, p["plant"], p["nested"], check=False)
    libm = {"f": host_libm_sincos(xf[:, 0], "float"), "d": host_libm_sincos(data.x[:, 0])}
    out = {}
    for v, host_u in (("f", hf[:, 0]), ("d", hd[:, 0])):
        n = len(data.t)
        hs_all, hc_all = libm[v]
        agree = np.zeros(n, dtype=bool)
        same_u = np.zeros(n, dtype=bool)
        for i in range(n):
            tgt = parsed["M"][i]
            if v == "f":
                hs, hc = hs_all[i], hc_all[i]
                agree[i] = (hs.view(np.uint32) == np.float32(tgt[0]).view(np.uint32)
                            and hc.view(np.uint32) == np.float32(tgt[1]).view(np.uint32))
                same_u[i] = (np.float32(parsed["N"]["f"][i][1]).view(np.uint32)
                             == np.float32(host_u[i]).view(np.uint32))
            else:
                agree[i] = hs_all[i] == tgt[2] and hc_all[i] == tgt[3]
                same_u[i] = np.float64(parsed["N"]["d"][i][1]).view(np.uint64) == \
                    np.float64(host_u[i]).view(np.uint64)
        out[v] = {"points": n, "libm_agrees": int(agree.sum()),
                  "u_identical": int(same_u.sum()),
                  "u_differs_where_libm_agrees": int((agree & ~same_u).sum()),
                  "u_identical_where_libm_differs": int((~agree & same_u).sum())}
    return out


def loop_deviation(a: np.ndarray, b: np.ndarray) -> dict:
    """Deviation of trajectory ``a`` from ``b`` (columns x1, x2, x3, u), each column
    relative to the largest magnitude of that column in ``b`` (x2 crosses zero)."""
    n = min(len(a), len(b))
    a, b = a[:n], b[:n]
    scale = np.max(np.abs(b), axis=0)
    dev = np.abs(a - b)
    rel = dev / scale
    return {"rows": n, "rows_expected": len(b), "bit_exact_rows": int((dev == 0).all(axis=1).sum()),
            "max_abs": [float(v) for v in dev.max(axis=0)],
            "max_rel_state": float(rel[:, :3].max()), "max_rel_u": float(rel[:, 3].max())}
