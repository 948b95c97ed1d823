"""Processor-in-the-loop: the generated C on an emulated Cortex-M (QEMU), compared with the host.

``python -m maglev_sym.embedded pil``:

1. runs the paper's closed loop on the host (``simulate("nested", "sine", (0.4, 0,
   i_eq(0.4)), t_final=16)``) and writes its states and references, and a subset of
   points with the value of every per-point argument kind (``x``, ``u``, ``F``, ``t``,
   ``ref``: :func:`.points.trajectory_points`) and of every parameter kind, into
   ``pil_data.c`` / ``pil_data.h`` as exact hex floating literals, one ``pil_arg_<kind>``
   per kind of the manifest;
2. builds a bare-metal firmware (``startup.c``, ``semihost.c``, ``pil_main.c`` -- which
   calls every function of the header's ``MAGLEV_FOR_EACH_FUNCTION`` on those kinds --,
   ``pil_loop.c``, the generated ``maglev.c``, ``maglev_f32.c`` and the generated
   simulator ``maglev_sim.c``, newlib's libm) for the Cortex-M4F (``mps2-an386``) and
   the Cortex-M3 (``mps2-an385``, soft-float);
3. runs it on ``qemu-system-arm -M mps2-an38x -nographic -semihosting-config
   enable=on,target=native -kernel fw.elf`` (with a timeout); the firmware prints
   every result as hex bit patterns;
4. compares: target float vs host float (bits, ULP), target double vs host double,
   target float vs the double model (running-error ratio, :mod:`.precision`), the
   peak stack measured by painting, and two closed loops run on the target (the
   double simulator ``maglev_simulate``, and ``pil_loop_float``: double plant, float
   controller) against the host (``simulate`` and the same ``pil_loop.c`` compiled
   natively).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import api, pil_errors, pil_ticks, points
from .precision import U_FLOAT, kernels, running_error
from .toolchain import EMBEDDED_DIR, FLOAT_STRICT, TARGETS, build_dir, run, tool

__all__ = ["PIL_BOARDS", "PilResult", "write_data", "build_firmware", "run_pil", "PIL_CRITERIA"]

#: target -> QEMU machine
PIL_BOARDS = {"cortex-m4f": "mps2-an386", "cortex-m3": "mps2-an385"}
SUBSET_STRIDE = 16
LOOP_T = 2.0
LOOP_DT = 1e-3
QEMU_TIMEOUT = 120.0
FW_FLAGS = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-O2", "-ffunction-sections",
            "-fdata-sections"]
#: the fused stages on the subset: the controller's model plant_ctrl differs from the
#: plant (:func:`.cases.model_mismatch`, an admissible random model within about 10 %),
#: and the limit is active at part of the recorded loop
PIL_UMAX = 25.0

#: pass criteria of `make pil` (documented in docs/EMBEDDED.md)
PIL_CRITERIA = {
    "status": "every status code equals the host's (same variant, same inputs)",
    "bit_exact_up_to_libm": "on the recorded loop, u is bit-identical to the host's (same "
                            "variant) at every point where the target's and the host's libm "
                            "return bit-identical sin(x1) and cos(x1)",
    "float_vs_double": "target float within the running-error bound of the double model: "
                       "|f_target - f_double| <= 1 * 2^-24 * m",
    "same_variant": "target vs host of the same variant: |f_target - f_host| <= 2 u m "
                    "(both satisfy the running-error bound; u = 2^-24 float, 2^-53 double)",
    "loop_double": "maglev_simulate on the target vs on the host: relative state deviation "
                   "<= 1e-9 over 2 s",
    "loop_float": "pil_loop_float on the target vs its host twin: relative state deviation "
                  "<= 1e-5 over 2 s",
    "error_paths": "every function on the adversarial inputs of cases.adversarial_calls (NaN, "
                   "+-inf, subnormal and constraint-violating parameters, bad voltage limits, "
                   "singular x1, zero current, negative radicand), both variants: the "
                   "documented status and the outputs (pre-filled with a sentinel) untouched",
}


def _lit_d(v: float) -> str:
    v = float(v)
    if not math.isfinite(v) and v != math.inf:  # +inf: a limit's "none" (NO_LIMIT)
        raise ValueError(f"non-finite value {v} in PIL data")
    return v.hex() if v != math.inf else "(double)INFINITY"


def _lit_f(v: float) -> str:
    return float(np.float32(v)).hex() + "f" if v != math.inf else "INFINITY"


def _array(ctype: str, name: str, values, lit) -> str:
    vals = np.asarray(values, dtype=float).reshape(-1)
    body = ",\n".join(", ".join(lit(v) for v in vals[i:i + 4]) for i in range(0, len(vals), 4))
    return f"const {ctype} {name}[{len(vals)}] = {{\n{body}\n}};\n"


@dataclass
class PilData:
    t: np.ndarray
    x: np.ndarray
    r: np.ndarray
    sub: np.ndarray  # indices of the subset
    points: dict  # per-point kind -> (m, len) values on the subset
    params: dict  # parameter kind -> value
    x0: np.ndarray
    loop_steps: int


def record(t_final: float = 16.0) -> PilData:
    """The host closed loop whose states and references the firmware replays."""
    from ..runtime.bindings import load_library
    from ..runtime.simulation import simulate
    from ..studies.experiments import equilibrium_current
    from .cases import model_mismatch

    x0 = np.array([0.4, 0.0, equilibrium_current(0.4)])
    res = simulate("nested", "sine", tuple(x0), t_final=t_final)
    if not res.completed:
        raise RuntimeError(f"host closed loop did not complete: {res.status}")
    ld = load_library()
    params = points.parameter_values(plant_ctrl=model_mismatch(), umax=[PIL_UMAX])
    pts = points.trajectory_points(res, "sine", params, ld)
    sub = np.arange(0, len(res.t), SUBSET_STRIDE)
    return PilData(res.t, res.x, pts["ref"], sub, {k: v[sub] for k, v in pts.items()}, params,
                   x0, int(round(LOOP_T / LOOP_DT)))


def write_data(data: PilData, path: Path) -> Path:
    """``pil_data.c`` and ``pil_data.h`` next to it: every value as an exact hex literal
    (float arrays pre-rounded), and one ``pil_arg_<kind>`` (double and float values, row
    stride: the kind's length per point, 0 for a parameter) per kind of the manifest."""
    kinds = api.vector_kinds()
    L = ['/* Written by maglev_sym.embedded.pil -- do not edit. */', "#include <math.h>",
         '#include "maglev.h"', '#include "pil_data.h"', ""]
    H = ["/* Data of the processor-in-the-loop run, written by maglev_sym.embedded.pil from a",
         " * host closed-loop run (hex floating literals: exact) -- do not edit. */",
         "#ifndef MAGLEV_PIL_DATA_H", "#define MAGLEV_PIL_DATA_H", "",
         "/* the recorded closed loop: n states and references (double, and rounded to float);",
         " * a subset of m points with the value of every argument kind */",
         "extern const long pil_n, pil_m;",
         "extern const double pil_xd[], pil_rd[];", "extern const float pil_xf[], pil_rf[];", "",
         "/* one argument kind: values (double, float); stride per point (0: a parameter) */",
         "typedef struct { const double *d; const float *f; long stride; } PilArg;",
         "extern const PilArg pil_arg_none;"]
    L.append(f"const long pil_n = {len(data.t)};")
    L.append(f"const long pil_m = {len(data.sub)};")
    L.append(_array("double", "pil_xd", data.x, _lit_d))
    L.append(_array("double", "pil_rd", data.r, _lit_d))
    L.append(_array("float", "pil_xf", data.x, _lit_f))
    L.append(_array("float", "pil_rf", data.r, _lit_f))
    L.append("const PilArg pil_arg_none = {0, 0, 0};")
    for k, meta in kinds.items():
        per_point = k in data.points
        arr = data.points[k] if per_point else data.params[k]
        if np.asarray(arr).size != (len(data.sub) if per_point else 1) * meta["length"]:
            raise ValueError(f"PIL data of kind {k} has the wrong size")
        pre = "pil_s_" if per_point else "pil_p_"
        L.append(_array("double", f"{pre}{k}", arr, _lit_d))
        L.append(_array("float", f"{pre}{k}f", arr, _lit_f))
        L.append(f"const PilArg pil_arg_{k} = {{{pre}{k}, {pre}{k}f, "
                 f"{meta['length'] if per_point else 0}}};")
        H.append(f"extern const double {pre}{k}[];")
        H.append(f"extern const float {pre}{k}f[];")
        H.append(f"extern const PilArg pil_arg_{k};")
    pil_errors.write_tables(L, H)
    pil_ticks.write_tables(L, H)
    L.append(_array("double", "pil_x0", data.x0, _lit_d))
    L.append(f"const double pil_dt = {_lit_d(LOOP_DT)};")
    L.append(f"const long pil_loop_steps = {data.loop_steps};")
    H += ["", "/* closed loops run on the target: initial state, step, number of steps */",
          "extern const double pil_x0[], pil_dt;", "extern const long pil_loop_steps;", "",
          "#endif", ""]
    path = Path(path)
    path.write_text("\n".join(L) + "\n")
    path.with_name("pil_data.h").write_text("\n".join(H))
    return path


def _fw_sources(data_c: Path):
    src = api.sources()
    glue = [EMBEDDED_DIR / n for n in ("startup.c", "semihost.c", "pil_main.c", "pil_loop.c")]
    lib = [src["double"], src["float"]]
    return glue + [data_c, src["sim"]], lib


def build_firmware(target: str, out: Path, data_c: Path) -> Path:
    """Compile and link ``fw.elf`` for ``target``; the generated C with the strict flags."""
    gcc = tool("arm-none-eabi-gcc")
    g = api.sources()["double"].parent
    tflags = TARGETS[target][0]
    inc = [f"-I{data_c.parent}", f"-I{g}", f"-I{EMBEDDED_DIR}"]
    glue, lib = _fw_sources(data_c)
    objs = []
    for src in glue + lib:
        obj = out / (src.stem + ".o")
        flags = [*FLOAT_STRICT, "-O2", "-ffunction-sections", "-fdata-sections"] if src in lib \
            else FW_FLAGS
        run([gcc, *flags, *tflags, *inc, "-c", src, "-o", obj])
        objs.append(obj)
    elf = out / "fw.elf"
    run([gcc, *tflags, "-nostartfiles", "-T", EMBEDDED_DIR / "mps2.ld", "-Wl,--gc-sections",
         f"-Wl,-Map={out / 'fw.map'}", "--specs=nano.specs", "--specs=nosys.specs", *objs,
         "-lm", "-o", elf])
    return elf


def build_host_twin(out: Path, data_c: Path) -> Path:
    """``pil_loop.c`` + ``pil_host.c`` compiled natively (the float loop's host twin)."""
    from ..runtime.build import find_compiler

    cc = find_compiler()
    src = api.sources()
    exe = out / "pil_host"
    run([cc, *FLOAT_STRICT, "-O2", f"-I{data_c.parent}", f"-I{src['double'].parent}",
         f"-I{EMBEDDED_DIR}", EMBEDDED_DIR / "pil_host.c", EMBEDDED_DIR / "pil_loop.c", data_c,
         src["double"], src["float"], "-lm", "-o", exe])
    return exe


def run_qemu(elf: Path, machine: str, timeout: float = QEMU_TIMEOUT):
    """Boot ``elf`` on QEMU with semihosting; return (exit code, output, seconds, stderr).

    QEMU writes the semihosting console (SYS_WRITE0) to stderr with ``-nographic``;
    the output returned is stdout followed by stderr.
    """
    qemu = tool("qemu-system-arm")
    t0 = time.monotonic()
    p = run([qemu, "-M", machine, "-nographic", "-monitor", "none", "-serial", "null",
             "-semihosting-config", "enable=on,target=native", "-kernel", elf],
            timeout=timeout, check=False)
    return p.returncode, p.stdout + p.stderr, time.monotonic() - t0, p.stderr


# ---------------------------------------------------------------- comparison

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


@dataclass
class PilResult:
    target: str
    machine: str
    exit_code: int
    seconds: float
    complete: bool
    functions: dict = field(default_factory=dict)  # name -> FnComparison (subset)
    nested_trajectory: FnComparison | None = None
    stack: dict = field(default_factory=dict)  # (fn, variant) -> (typical, worst) bytes
    libm: dict = field(default_factory=dict)  # bit-exactness explained by libm
    loop_double: dict = field(default_factory=dict)
    loop_float: dict = field(default_factory=dict)
    text_size: dict = field(default_factory=dict)
    error_paths: dict = field(default_factory=dict)  # variant -> {calls, wrong_status, written}
    tick_paths: dict = field(default_factory=dict)  # the *_ticks entry points (pil_ticks)
    failures: list = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return not self.failures


def _inputs(name: str, data: PilData, sub: bool):
    """Inputs of ``name`` on the subset, or (``sub`` False) of the recorded loop's
    controller on every recorded point."""
    f = api.function(name)
    if sub:
        return points.inputs_of(f, data.points, data.params)
    return points.inputs_of(f, {"x": data.x, "ref": data.r}, data.params)


def _compare_fn(name, inputs, tgt_f, tgt_d, n_out) -> FnComparison:
    from ..runtime.bindings import load_library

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


def _libm_explains(data: PilData, parsed: dict) -> dict:
    """Where the target's and the host's libm agree on sin/cos of x1, is u bit-identical?

    The controller's only libm calls on the recorded loop are sin(x1) and cos(x1)
    (fmin/fmax are exact); everything else is IEEE + - * / with one rounding each,
    identical on both machines.  So u must be bit-identical at every point where the
    two libms return identical sin and cos.
    """
    from ..runtime.bindings import host_libm_sincos, load_library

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


def _loop_deviation(a: np.ndarray, b: np.ndarray) -> dict:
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


def run_pil(target: str = "cortex-m4f", base: Path | None = None, data: PilData | None = None,
            timeout: float = QEMU_TIMEOUT) -> PilResult:
    """Build, run and compare one target. Never raises on a mismatch: see ``.failures``."""
    from ..runtime.simulation import simulate

    data = data or record()
    out = build_dir(f"pil_{target}", base)
    data_c = out / "pil_data.c"
    write_data(data, data_c)
    elf = build_firmware(target, out, data_c)
    size = run([tool("arm-none-eabi-size"), "-A", elf]).stdout
    sizes = {ln.split()[0]: int(ln.split()[1]) for ln in size.splitlines()[2:]
             if len(ln.split()) >= 3 and ln.split()[0].startswith(".")}
    machine = PIL_BOARDS[target]
    code, text, secs, err = run_qemu(elf, machine, timeout)
    (out / "qemu_stdout.txt").write_text(text)
    res = PilResult(target, machine, code, secs, False, text_size=sizes)
    parsed = parse_output(text)
    res.complete = parsed["begin"] and parsed["end"] and code == 0
    if not res.complete:
        res.failures.append(f"firmware did not complete (exit {code}): {text[-800:]}")
        return res
    # 1. the recorded closed loop
    res.nested_trajectory = _compare_fn(
        "nested", _inputs("nested", data, False),
        {i: (s, [v]) for i, (s, v) in parsed["N"]["f"].items()},
        {i: (s, [v]) for i, (s, v) in parsed["N"]["d"].items()}, 1)
    # 2. every function on the subset
    for f in api.functions():
        res.functions[f.name] = _compare_fn(f.name, _inputs(f.name, data, True),
                                            parsed["S"][(f.name, "f")], parsed["S"][(f.name, "d")],
                                            f.n_out)
    res.libm = _libm_explains(data, parsed)
    res.stack = parsed["K"]
    # 3. closed loops
    host = simulate("nested", "sine", tuple(data.x0), t_final=LOOP_T, dt=LOOP_DT)
    tgt_d = np.array([parsed["L"]["d"][i] for i in sorted(parsed["L"]["d"])])
    host_d = np.column_stack([host.x, host.u])
    res.loop_double = _loop_deviation(tgt_d, host_d)
    res.loop_double["status"] = parsed["R"].get("d")
    twin = build_host_twin(out, data_c)
    twin_out = parse_output(run([twin], timeout=60).stdout)
    tgt_f = np.array([parsed["L"]["f"][i] for i in sorted(parsed["L"]["f"])])
    host_f = np.array([twin_out["L"]["f"][i] for i in sorted(twin_out["L"]["f"])])
    res.loop_float = _loop_deviation(tgt_f, host_f)
    res.loop_float["status"] = parsed["R"].get("f")
    res.loop_float["host_status"] = twin_out["R"].get("f")
    vs = _loop_deviation(tgt_f, host_d)
    res.loop_float["vs_double_max_abs"] = vs["max_abs"]
    res.loop_float["vs_double_max_rel_state"] = vs["max_rel_state"]
    res.error_paths = pil_errors.judge(parsed)
    res.tick_paths = pil_ticks.judge(parsed)
    _judge(res)
    return res



def _judge(res: PilResult) -> None:
    for v, d in res.libm.items():
        if d["u_differs_where_libm_agrees"]:
            res.failures.append(f"variant {v}: u differs from the host at "
                                f"{d['u_differs_where_libm_agrees']} points where libm agrees")
    comps = [("nested (trajectory)", res.nested_trajectory)] + list(res.functions.items())
    for name, c in comps:
        if c.status_mismatch:
            res.failures.append(f"{name}: {c.status_mismatch} status codes differ from the host")
        if c.max_ratio_vs_double > 1.0:
            res.failures.append(f"{name}: float vs double ratio {c.max_ratio_vs_double:.3g} > 1")
        if c.f_max_same_ratio > 2.0:
            res.failures.append(f"{name}: target vs host float ratio {c.f_max_same_ratio:.3g} > 2")
    for lp in (res.loop_double, res.loop_float):
        if lp["rows"] != lp["rows_expected"]:
            res.failures.append(f"closed loop: {lp['rows']} rows, expected {lp['rows_expected']}")
    if res.loop_double.get("status") != 0 or res.loop_double["max_rel_state"] > 1e-9:
        res.failures.append(f"double closed loop: {res.loop_double}")
    if res.loop_float.get("status") != 0 or res.loop_float["max_rel_state"] > 1e-5:
        res.failures.append(f"float closed loop: {res.loop_float}")
    for v, e in res.error_paths.items():
        if e["missing"] or e["wrong_status"] or e["written"]:
            res.failures.append(f"error paths ({v}): {e['missing']} missing, "
                                f"{e['wrong_status']} wrong statuses, {e['written']} wrote "
                                f"outputs: {e['examples']}")
    for v, e in res.tick_paths.items():
        if e["missing"] or e["wrong_status"] or e["written"] or e.get("accuracy_ratio", 0) > 1:
            res.failures.append(f"tick entry points ({v}): {e}")
    for (fn, v), (_, b) in res.stack.items():
        if not 0 < b < 16384:
            res.failures.append(f"stack probe of {fn} ({v}) gave {b} bytes")
