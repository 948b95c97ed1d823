"""Float-versus-double error of the generated C, measured against a justified scale.

The scale
---------
Both variants evaluate *the same algorithm*: the CasADi SX instruction list that
``maglev_sym.codegen`` prints once with ``double`` and once with ``float``.  For
that algorithm and a given input we compute, in double precision, the first-order
**running error scale** ``m`` of every instruction (Higham, *Accuracy and Stability
of Numerical Algorithms*, 2nd ed., sec. 3.3): a computed value ``v^`` satisfies
``|v^ - v| <= u m + O(u^2)`` with ``u`` the unit roundoff, where

* input: ``m = 0`` (both variants get the *same* float-representable inputs);
  constant: ``0`` if exactly representable in float, else ``|c|``;
* ``a +- b``: ``m_a + m_b + |v|``;  ``a * b``: ``|b| m_a + |a| m_b + |v|``;
* ``a / b``: ``(m_a + |v| m_b) / |b| + |v|``;  ``a * a``: ``2 |a| m_a + |v|``;
* ``-a``, ``|a|``: ``m_a``;  ``a + a``: ``2 m_a`` (exact);
* ``sqrt a``: ``m_a / (2 |v|) + |v|`` (correctly rounded);
* ``sin a``, ``cos a``: ``|a'| m_a + 2 |v|`` (libm within 1 ulp <= 2 u |v|);
* ``fmin``, ``fmax``: ``max(m_a, m_b)`` (continuous, 1-Lipschitz);
* ``sign a``: 0, *unless* ``|a| <= 4 u m_a``: then the two variants may take
  different branches of the discontinuity and the point is reported as
  *branch-ambiguous* (not an error: the function itself jumps there);
* ``a < b``, ``a <= b``, ``a == b``, ``a != b``, ``!a``: a 0/1 flag with ``m = 0``,
  branch-ambiguous when ``|a - b| <= 4 u (m_a + m_b)`` (and ``m_a + m_b > 0``: on
  inputs both variants see the same values, so the same branch);
* ``c ? a : 0`` (CasADi ``if_else_zero``, the voltage limit of the fused stage
  functions ``stage_*``, ``umax > 0``): ``m_a`` where ``c`` holds, else 0 (the stages now
  clip with fmin/fmax, umax = +inf for none).

So ``m`` is the size of everything the algorithm rounds, weighted by how much each
rounding moves the result.  Where nothing cancels ``m`` is a small multiple of
``|f|``; where terms cancel (``u = (v_bar - h) / p``, the Lyapunov derivatives, the
tracking errors) ``m`` stays the size of the cancelling terms while ``|f|`` can be
0, and dividing by ``p`` multiplies both by ``1 / |p|``.  The float error is
therefore stated as

    ratio = |f_float - f_double| / (u_float * m),     u_float = 2^-24,

and the documented bound is ``ratio <= 1`` (the first-order bound itself; the
double result's own error, ``2^-53 m``, is negligible).  The condition number
``kappa = m / |f|`` converts it to an ordinary relative error
``|f_float - f_double| / |f_double| <= kappa 2^-24``; the report gives ``kappa``
along the paper's closed-loop trajectories, where it is small.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import numpy as np

from . import api, realisable

__all__ = ["U_FLOAT", "RATIO_BOUND", "Kernel", "kernels", "running_error", "compare",
           "admissible_sets", "trajectory_sets", "closed_loop_runs", "inputs_for", "SETS",
           "trajectory_inputs", "explain_status", "depends_on_state"]

#: unit roundoff of IEEE single precision
U_FLOAT = 2.0**-24
#: documented bound of |f_float - f_double| / (U_FLOAT m)
RATIO_BOUND = 1.0
#: a sign() argument within this many u m of zero is branch-ambiguous
SIGN_GUARD = 4.0
#: libm error in units of u |v| (1 ulp <= 2 u |v|)
LIBM = {"SIN": 2.0, "COS": 2.0}



@dataclass
class Kernel:
    """The CasADi algorithm printed into ``maglev_k_<name>`` (both precisions)."""

    name: str
    fn: object  # casadi.Function
    n_out: int
    arg_lengths: list[int]
    outputs: list[str]
    aux: list[str]
    checks: list[str]


@cache
def kernels() -> dict[str, Kernel]:
    """``{name: Kernel}`` of every generated function (runs the derivation, ~4 s)."""
    from ..codegen.functions import function_specs
    from ..codegen.sympy_to_casadi import build_casadi_function

    out = {}
    for s in function_specs():
        f = build_casadi_function(s)
        out[s.name] = Kernel(s.name, f, s.n_out, [len(k.symbols) for k in s.arg_kinds()],
                             [n for n, _ in s.outputs], [n for n, _ in s.aux], list(s.checks))
    return out


@cache
def _ops():
    import casadi as ca

    return {getattr(ca, n): n[3:] for n in dir(ca) if n.startswith("OP_")}


def running_error(kernel: Kernel, inputs: list[np.ndarray], with_aux: bool = False):
    """Evaluate the kernel's algorithm in double at n points with its running error scale.

    Parameters
    ----------
    inputs : list of (n, len) arrays, one per argument (float-representable values).

    Returns
    -------
    value, m : (n, n_out) arrays (the public outputs; with ``with_aux`` also the
        wrapper-only outputs p / Wm after them)
    ambiguous : (n,) bool, a ``sign`` argument is within rounding of 0
    """
    f = kernel.fn
    ops = _ops()
    u = U_FLOAT
    n = inputs[0].shape[0]
    nw = f.sz_w()
    w = [None] * nw
    mw = [None] * nw
    n_all = f.size1_out(0)
    val = np.zeros((n, n_all))
    mm = np.zeros((n, n_all))
    amb = np.zeros(n, dtype=bool)
    with np.errstate(all="ignore"):
        for k in range(f.n_instructions()):
            op = ops[f.instruction_id(k)]
            i_in = f.instruction_input(k)
            i_out = f.instruction_output(k)
            if op == "INPUT":
                w[i_out[0]] = np.asarray(inputs[i_in[0]][:, i_in[1]], dtype=float)
                mw[i_out[0]] = np.zeros(n)
                continue
            if op == "OUTPUT":
                val[:, i_out[1]] = w[i_in[0]]
                mm[:, i_out[1]] = mw[i_in[0]]
                continue
            if op == "CONST":
                c = f.instruction_constant(k)
                v = np.full(n, c)
                m = np.full(n, 0.0 if float(np.float32(c)) == c else abs(c))
            else:
                a, ma = w[i_in[0]], mw[i_in[0]]
                if len(i_in) > 1:
                    b, mb = w[i_in[1]], mw[i_in[1]]
                if op == "ASSIGN":
                    v, m = a, ma
                elif op == "ADD":
                    v = a + b
                    m = ma + mb + np.abs(v)
                elif op == "SUB":
                    v = a - b
                    m = ma + mb + np.abs(v)
                elif op == "MUL":
                    v = a * b
                    m = np.abs(b) * ma + np.abs(a) * mb + u * ma * mb + np.abs(v)
                elif op == "DIV":
                    v = a / b
                    m = (ma + np.abs(v) * mb) / np.maximum(np.abs(b) - u * mb, 0.0) + np.abs(v)
                elif op == "SQ":
                    v = a * a
                    m = 2.0 * np.abs(a) * ma + u * ma * ma + np.abs(v)
                elif op == "TWICE":
                    v, m = a + a, 2.0 * ma
                elif op == "NEG":
                    v, m = -a, ma
                elif op == "FABS":
                    v, m = np.abs(a), ma
                elif op == "INV":
                    v = 1.0 / a
                    m = np.abs(v) * ma / np.maximum(np.abs(a) - u * ma, 0.0) + np.abs(v)
                elif op == "SQRT":
                    v = np.sqrt(a)
                    lo = np.sqrt(np.maximum(a - u * ma, 0.0))
                    m = np.where(ma == 0, 0.0, ma / (np.abs(v) + lo)) + np.abs(v)
                elif op == "SIN":
                    v = np.sin(a)
                    m = np.abs(np.cos(a)) * ma + 0.5 * u * ma * ma + LIBM["SIN"] * np.abs(v)
                elif op == "COS":
                    v = np.cos(a)
                    m = np.abs(np.sin(a)) * ma + 0.5 * u * ma * ma + LIBM["COS"] * np.abs(v)
                elif op in ("FMIN", "FMAX"):
                    v = np.minimum(a, b) if op == "FMIN" else np.maximum(a, b)
                    m = np.maximum(ma, mb)
                elif op == "SIGN":
                    v = np.sign(a)
                    amb |= np.abs(a) <= SIGN_GUARD * U_FLOAT * ma
                    m = np.zeros(n)
                elif op in ("LT", "LE", "EQ", "NE"):
                    v = {"LT": np.less, "LE": np.less_equal, "EQ": np.equal,
                         "NE": np.not_equal}[op](a, b).astype(float)
                    mab = ma + mb
                    amb |= (mab > 0) & (np.abs(a - b) <= SIGN_GUARD * U_FLOAT * mab)
                    m = np.zeros(n)
                elif op == "NOT":
                    v, m = (a == 0).astype(float), np.zeros(n)
                elif op == "IF_ELSE_ZERO":
                    v = np.where(a != 0, b, 0.0)
                    m = np.where(a != 0, mb, 0.0)
                else:
                    raise NotImplementedError(f"running error of OP_{op}")
            w[i_out[0]], mw[i_out[0]] = v, m
    k = n_all if with_aux else kernel.n_out
    return val[:, :k], mm[:, :k], amb


@cache
def _libraries():
    from ..runtime.bindings import load_library

    return load_library(precision="double"), load_library(precision="float")


@dataclass
class Comparison:
    """Float-versus-double comparison of one function on one point set."""

    name: str
    set_name: str
    n: int
    n_ok: int  # both variants returned MAGLEV_OK and no branch ambiguity
    n_status_differs: int  # float and double statuses differ
    n_status_unexplained: int  # ... and not at a threshold within rounding (see explain_status)
    n_ambiguous: int
    max_ratio: float  # max |f32 - f64| / (u m)
    p99_ratio: float
    max_rel: float  # max |f32 - f64| / |f64| over outputs with |f64| > 0
    max_kappa: float  # max m / |f64| (condition number) over the same outputs
    max_abs: float
    evaluator_dev: float  # max |value - f64| / (2^-50 m + tiny): sanity of the evaluator
    ratios: np.ndarray | None = None


THRESHOLD_GUARD = 4.0


def explain_status(k: Kernel, xd, st_f, st_d, val_all, m_all) -> np.ndarray:
    """Status differences that are decisions on a quantity within rounding of its threshold.

    * SINGULAR: ``| |gap| - <PREFIX>SIN_MIN |`` within 4 u max(m, |gap|) of the kernel's
      gap output (sinf is within 1 ulp);
    * LOW_GAIN: ``| |p| - <PREFIX>P_MIN |`` within 4 u m_p;
    * DOMAIN: the radicand ``Wm`` within 4 u m_Wm of 0;
    * OVERFLOW: a public output or aux within 4 u m of the float overflow threshold.

    The thresholds are the plant's (``Plant.thresholds``), the codes the status table's.
    """
    from ..spec.status import Status

    gap_min, p_min = (t.value for t in api.plant().thresholds())
    n = len(st_f)
    out = np.zeros(n, dtype=bool)
    pair = np.stack([st_f, st_d], axis=1)
    g = THRESHOLD_GUARD * U_FLOAT
    with np.errstate(all="ignore"):
        for i, name in enumerate(k.aux):
            v, m = val_all[:, k.n_out + i], m_all[:, k.n_out + i]
            if name == "gap":
                out |= (pair == Status.ERR_SINGULAR).any(axis=1) & (
                    np.abs(np.abs(v) - gap_min) <= g * np.maximum(m, np.abs(v)))
            if name == "p":
                out |= (pair == Status.ERR_LOW_GAIN).any(axis=1) & (
                    np.abs(np.abs(v) - p_min) <= g * m)
            if name == "Wm":
                out |= (pair == Status.ERR_DOMAIN).any(axis=1) & (np.abs(v) <= g * m)
        big = np.max(np.abs(val_all) + g * m_all, axis=1) >= float(np.finfo(np.float32).max)
        out |= (pair == Status.ERR_OVERFLOW).any(axis=1) & big
    return out


def to_float_inputs(inputs):
    """Round every input to float32 (the values both variants then see exactly)."""
    return [np.asarray(a, dtype=np.float32) for a in inputs]


def compare(name: str, inputs, set_name: str = "", keep: bool = False) -> Comparison:
    """Evaluate ``maglev_<name>`` and ``maglevf_<name>`` on the same float inputs."""
    ld, lf = _libraries()
    xf = to_float_inputs(inputs)
    xd = [a.astype(np.float64) for a in xf]
    out_f, st_f = lf.batch(name, *xf, check=False)
    out_d, st_d = ld.batch(name, *xd, check=False)
    k = kernels()[name]
    n = max(a.shape[0] for a in xd)
    xd = [np.broadcast_to(a, (n, a.shape[1])) if a.shape[0] == 1 else a for a in xd]
    val_all, m_all, amb = running_error(k, xd, with_aux=True)
    val, m = val_all[:, :k.n_out], m_all[:, :k.n_out]
    differs = st_f != st_d
    explained = explain_status(k, xd, st_f, st_d, val_all, m_all)
    ok = (st_f == 0) & (st_d == 0) & ~amb
    of, od = out_f[ok].astype(np.float64), out_d[ok]
    mo, vo = m[ok], val[ok]
    err = np.abs(of - od)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(err == 0, 0.0, err / (U_FLOAT * mo))
        nz = np.abs(od) > 0
        rel = np.where(nz, err / np.where(nz, np.abs(od), 1.0), 0.0)
        kappa = np.where(nz, mo / np.where(nz, np.abs(od), 1.0), 0.0)
        dev = np.abs(vo - od) / (2.0**-50 * mo + 1e-300)
    flat = ratio.reshape(-1)
    return Comparison(
        name=name, set_name=set_name, n=n, n_ok=int(ok.sum()),
        n_status_differs=int(differs.sum()),
        n_status_unexplained=int((differs & ~explained).sum()), n_ambiguous=int(amb.sum()),
        max_ratio=float(flat.max()) if flat.size else 0.0,
        p99_ratio=float(np.quantile(flat, 0.99)) if flat.size else 0.0,
        max_rel=float(rel.max()) if rel.size else 0.0,
        max_kappa=float(kappa.max()) if kappa.size else 0.0,
        max_abs=float(err.max()) if err.size else 0.0,
        evaluator_dev=float(dev.max()) if dev.size else 0.0,
        ratios=ratio if keep else None,
    )


# ---------------------------------------------------------------- admissible point sets
#
# Every function's inputs are built argument kind by argument kind (the manifest's
# "args"): no table of functions.  Parameter vectors come from their declarations
# (defaults and Vector.sample), the flat coordinates from the flat map.

#: spread of Vector.sample for the plant's parameters and for the gains ('general')
PLANT_SPREAD = 0.35
GAIN_SPREAD = 0.8
#: spread of Vector.sample for the reference parameters (every set)
REF_SPREAD = 0.5
#: the voltage limit on the closed-loop trajectories (stage functions, second copy)
TRAJECTORY_UMAX = 30.0


def _signed(rng, n, lo, hi):
    return rng.choice([-1.0, 1.0], n) * rng.uniform(lo, hi, n)


def _states(rng, n, near_singular=False):
    if near_singular:
        s = 10.0 ** rng.uniform(-5, -3, n)
        base = rng.choice([0.0, np.pi, -np.pi], n)
        x1 = np.where(base == 0.0, rng.choice([-1.0, 1.0], n) * np.arcsin(s),
                      base - np.sign(base) * np.arcsin(s))
        x3 = rng.choice([-1.0, 1.0], n) * 10.0 ** rng.uniform(-6, -2, n)
        return np.stack([x1, rng.uniform(-3, 3, n), x3], axis=1)
    return np.stack([_signed(rng, n, 0.05, 1.4), rng.uniform(-3, 3, n),
                     _signed(rng, n, 0.05, 10.0)], axis=1)


def _refs(rng, n):
    return np.stack([_signed(rng, n, 0.05, 1.4), rng.uniform(-1, 1, n), rng.uniform(-3, 3, n),
                     rng.uniform(-10, 10, n)], axis=1)


def _float_admissible(vec, rng, n, spread):
    """``n`` points of ``vec.sample`` that stay admissible for the double check once rounded
    to float (both variants see the rounded values)."""
    out = np.empty((0, len(vec)))
    while len(out) < n:
        g32 = vec.sample(rng, 2 * n, spread).astype(np.float32).astype(float)
        out = np.vstack([out, g32[vec.admissible(g32)]])
    return out[:n]


def _times(rng, n, vec, refp):
    """Times over a reference's transition: its fields in seconds span [-1, 1.1 max] (plus
    U(-1, 1)); a reference without such fields is sampled over [0, 100] s."""
    cols = [i for i, f in enumerate(vec.fields) if f.unit == "s"]
    if not cols:
        return rng.uniform(0, 100, (n, 1))
    tmax = np.max(refp[:, cols], axis=1)
    return (rng.uniform(-1, 1, n) + rng.uniform(0, 1.1, n) * tmax)[:, None]


def inputs_for(name, rng, n, general, near_singular):
    """Random admissible inputs of ``name``, kind by kind (``general``: sampled plants and
    gains; ``near_singular``: states near the singular set)."""
    from ..codegen.kinds import arg_kinds
    from ..controllers import get_controller
    from ..references import REFERENCES
    from ..runtime.bindings import load_library
    from . import points

    plant = api.plant()
    kinds = arg_kinds(plant)
    f = api.function(name)
    nominal = points.parameter_values()
    ctrl, refs = set(api.controller_kinds()), set(api.reference_kinds())
    v: dict = {}
    for k in f.args:  # parameters first: the per-point kinds may depend on them
        if kinds[k].vector is plant.params:
            v[k] = (plant.params.sample(rng, n, PLANT_SPREAD) if general
                    else np.tile(nominal[k], (n, 1)))
        elif k in ctrl:
            v[k] = (_float_admissible(get_controller(k).gains, rng, n, GAIN_SPREAD) if general
                    else np.tile(nominal[k], (n, 1)))
        elif k in refs:
            v[k] = REFERENCES[k].vector.sample(rng, n, REF_SPREAD)
        elif not getattr(kinds[k].vector, "finite_required", True):  # umax, limits
            v[k] = points.limit_samples(kinds[k].vector, nominal[k], rng, n)
    x = _states(rng, n, near_singular)
    for k in f.args:
        if k == "x":
            v[k] = x
        elif k.startswith("xa_"):  # a controller's (x, z): the state, then z
            nz = api.vector_kinds()[k]["length"] - x.shape[1]
            v[k] = np.column_stack([x, rng.normal(0.0, 0.1, (n, nz))])
        elif k == "u":
            v[k] = rng.uniform(-50, 50, (n, 1))
        elif k == "ref":
            v[k] = _refs(rng, n)
        elif k == "t":
            r = next(a for a in f.args if a in refs)
            v[k] = _times(rng, n, REFERENCES[r].vector, v[r])
        elif k not in v:  # computed from others: the flat coordinates of x
            prod = points.producer(k)
            pk = next(a for a in prod.args if kinds[a].vector is plant.params)
            src = {"x": x, pk: v.get(pk, np.tile(nominal[pk], (n, 1)))}
            v[k] = load_library().batch(prod.name, *[src[a] for a in prod.args],
                                        check=False)[0]
    if "ref" in f.args:  # only references at which the algorithm is real (realisable.py)
        realisable.redraw(lambda: running_error(kernels()[name], [v[a] for a in f.args], True)[0],
                          v["ref"], lambda m: _refs(rng, m))
    return [v[k] for k in f.args]


#: name -> (general plants/gains, near-singular states, description)
SETS = {
    "paper": (False, False, "paper's plant and gains (the declared defaults); |x1| in "
              "[0.05, 1.4] rad, x2 in [-3, 3] rad/s, |x3| in [0.05, 10] A, |x1*| in [0.05, 1.4], "
              "x1*' in [-1, 1], x1*'' in [-3, 3], x1*''' in [-10, 10]; the reference "
              f"parameters drawn by `Vector.sample` (spread {REF_SPREAD}) around the declared "
              "defaults (times: U(-1, 1) + U(0, 1.1) max(t_i, t_f) for the Bezier reference, "
              "U(0, 100) s for the sine)"),
    "general": (True, False, "as 'paper', with the plant's parameters and every controller's "
                "gains drawn by `Vector.sample` (log-normal around the declared defaults, "
                f"spread {PLANT_SPREAD} and {GAIN_SPREAD}; gains kept only if admissible after "
                "rounding to float)"),
    "near_singular": (True, True, "as 'general' but |sin x1| in [1e-5, 1e-3] (near 0 and +-pi) "
                      "and |x3| in [1e-6, 1e-2] A"),
}


def depends_on_state(name) -> bool:
    """The function takes the state or the flat coordinates (not a reference alone)."""
    return any(k in ("x", "F") or k.startswith("xa_") for k in api.function(name).args)


def admissible_sets(n: int = 20000, seed: int = 20261213):
    """``{(function, set): inputs}`` of random admissible points (seeded); the
    near-singular set only for functions of the state (not the references)."""
    out = {}
    for j, (set_name, (general, near, _)) in enumerate(SETS.items()):
        for i, name in enumerate(api.function_names()):
            if near and not depends_on_state(name):
                continue
            rng = np.random.default_rng([seed, j, i])
            out[(name, set_name)] = inputs_for(name, rng, n, general, near)
    return out


# ---------------------------------------------------------------- closed-loop trajectories

def closed_loop_runs():
    """The paper's closed-loop scenarios (Section 4, as in ``experiments.run_demo``)."""
    from ..runtime.simulation import simulate
    from ..studies.experiments import PAPER_X0, T_BEZIER, T_SINE, equilibrium_current

    x0_wp = (-0.1, 0.0, equilibrium_current(-0.1))
    x0_04 = (0.4, 0.0, equilibrium_current(0.4))
    runs = {
        "nested sine, x0 = (0.4, 0, i_eq)": ("nested", "sine", x0_04, T_SINE),
        "nested sine, paper x0": ("nested", "sine", PAPER_X0, T_SINE),
        "nested sine, x0 = (-0.1, 0, i_eq)": ("nested", "sine", x0_wp, T_SINE),
        "nested bezier, paper x0": ("nested", "bezier", PAPER_X0, T_BEZIER),
        "nested bezier, x0 = (-0.1, 0, i_eq)": ("nested", "bezier", x0_wp, T_BEZIER),
        "sliding sine, paper x0": ("sliding", "sine", PAPER_X0, T_SINE),
        "sliding sine, x0 = (-0.1, 0, i_eq)": ("sliding", "sine", x0_wp, T_SINE),
        "sliding bezier, paper x0": ("sliding", "bezier", PAPER_X0, T_BEZIER),
    }
    return {k: (v, simulate(v[0], v[1], v[2], t_final=v[3])) for k, v in runs.items()}


def trajectory_inputs(controller: str, reference: str, res):
    """``{function: inputs}``: every manifest function on the logged trajectory ``res``
    (those of another reference left out), parameters at their declared defaults (the
    values ``simulate`` used); functions with a limit ``umax`` twice, without one and with
    :data:`TRAJECTORY_UMAX`."""
    from . import points

    ld, _ = _libraries()
    n = len(res.t)
    params = points.parameter_values()
    pts = points.trajectory_points(res, reference, params, ld)
    other_refs = set(api.reference_kinds()) - {reference}
    out = {}
    for f in api.functions():
        if other_refs & set(f.args):
            continue
        inputs = points.inputs_of(f, pts, params, n)
        if "umax" in f.args:
            i = f.arg("umax")
            inputs = [np.vstack([a, a]) for a in inputs]
            inputs[i] = np.repeat([[np.inf], [TRAJECTORY_UMAX]], n, axis=0)  # none, then 30 V
        out[f.name] = inputs
    return out


def trajectory_sets():
    """``{(function, run label): inputs}`` over the closed-loop runs, and the runs."""
    runs = closed_loop_runs()
    out = {}
    for label, ((ctrl, ref, _, _), res) in runs.items():
        for name, inputs in trajectory_inputs(ctrl, ref, res).items():
            out[(name, label)] = inputs
    return out, runs
