"""The closed loop as a user would otherwise run it from Python (benchmark comparisons).

Every fixed-step loop here follows ``maglev_simulate`` (generated/maglev_sim.c):
classic RK4, the controller evaluated at every stage, the zero-current crossing
monitor at every stage and at the step end, the blow-up bound on the state and on u,
the status of every evaluation checked.  Each returns the logged states ``X``
(one row per step) so the benchmark can compare trajectories with the generated C.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

from maglev_sym.runtime.twin import BLOWUP, P_MIN, SIN_MIN

__all__ = ["Stop", "CappedError", "rk4_loop", "ctypes_stage", "casadi_stage",
           "casadi_buffer_stage", "lambdified_rhs", "solve_ivp_run", "control_run"]

C_STAGE = (0.5, 0.5, 1.0)


class Stop(Exception):
    """The loop stopped: ``code`` is the C status (maglev.h / maglev_sim.h)."""

    def __init__(self, code: int):
        super().__init__(code)
        self.code = code


class CappedError(Exception):
    """An adaptive solver used up its budget of right-hand-side evaluations."""

    def __init__(self, t: float, n: int):
        super().__init__(t, n)
        self.t, self.n = t, n


def rk4_loop(stage, x0, dt: float, n_steps: int):
    """RK4 as in maglev_simulate; ``stage(x, t) -> (u, xdot, x1_ref)`` raises Stop.

    Returns (status, X) with X of shape (rows, 3).
    """
    x = [float(v) for v in x0]
    X = []
    status = 0
    sin = math.sin
    for step in range(n_steps + 1):
        t = step * dt
        try:
            if not (math.isfinite(x[0]) and abs(x[1]) <= BLOWUP and abs(x[2]) <= BLOWUP):
                raise Stop(8 if math.isfinite(x[1]) and math.isfinite(x[2]) else 1)
            _, k1, _ = stage(x, t)
        except Stop as s:
            status = s.code
            break
        X.append(x)
        if step == n_steps:
            break
        ks = [k1]
        try:
            for c in C_STAGE:
                kp = ks[-1]
                cdt = c * dt
                xs = [x[0] + cdt * kp[0], x[1] + cdt * kp[1], x[2] + cdt * kp[2]]
                if ((x[2] > 0.0) != (xs[2] > 0.0)) and ((sin(x[0]) > 0.0) == (sin(xs[0]) > 0.0)):
                    raise Stop(4)
                ks.append(stage(xs, t + cdt)[1])
        except Stop as s:
            status = s.code
            break
        k0, k1, k2, k3 = ks
        h6 = dt / 6.0
        xn = [x[i] + h6 * (k0[i] + 2.0 * k1[i] + 2.0 * k2[i] + k3[i]) for i in range(3)]
        if ((x[2] > 0.0) != (xn[2] > 0.0)) and ((sin(x[0]) > 0.0) == (sin(xn[0]) > 0.0)):
            status = 4
            break
        x = xn
    return status, np.array(X).reshape(-1, 3)


def ctypes_stage(lib, controller: str, plant, gains, refp):
    """Stage evaluation by three ctypes calls into the generated C (preallocated buffers)."""
    raw = lib.raw
    ref_f, rhs_f = raw.maglev_ref_sine, raw.maglev_plant_rhs
    ctrl_f = getattr(raw, f"maglev_{controller}")
    D = ctypes.c_double
    P, G, RP = (D * 8)(*plant), (D * len(gains))(*gains), (D * 3)(*refp)
    tt, u = D(), D()
    r, xs, k = (D * 4)(), (D * 3)(), (D * 3)()
    pt, pu = ctypes.byref(tt), ctypes.byref(u)

    def stage(x, t):
        tt.value = t
        xs[0], xs[1], xs[2] = x
        s = ref_f(pt, RP, r) or ctrl_f(xs, r, P, G, pu)
        if s:
            raise Stop(s)
        if not abs(u.value) <= BLOWUP:
            raise Stop(8)
        s = rhs_f(xs, pu, P, k)
        if s:
            raise Stop(s)
        return u.value, (k[0], k[1], k[2]), r[0]

    return stage


def _checks(x, uu, p):
    if not abs(p) >= P_MIN:
        raise Stop(4)
    if not (math.isfinite(uu) and math.isfinite(p)):
        raise Stop(6)
    if not abs(uu) <= BLOWUP:
        raise Stop(8)


def casadi_stage(funcs: dict, controller: str, plant, gains, refp):
    """Stage evaluation by casadi.Function calls on DM arguments (the usual casadi idiom).

    ``funcs["layout"][name]`` names the entries of each function's output (the generated
    kernels' outputs, then their aux values such as p).
    """
    import casadi as ca

    f_ref, f_ctrl, f_rhs = funcs["ref_sine"], funcs[controller], funcs["plant_rhs"]
    iu, ip = funcs["layout"][controller].index("u"), funcs["layout"][controller].index("p")
    P, G, RP = ca.DM(list(plant)), ca.DM(list(gains)), ca.DM(list(refp))

    def stage(x, t):
        if not all(math.isfinite(v) for v in x):
            raise Stop(1)
        if abs(math.sin(x[0])) < SIN_MIN:
            raise Stop(3)
        xd = ca.DM(x)
        r = f_ref(t, RP)[:4]
        up = f_ctrl(xd, r, P, G).nonzeros()
        uu = up[iu]
        _checks(x, uu, up[ip])
        k = f_rhs(xd, uu, P).nonzeros()
        if not all(math.isfinite(v) for v in k):
            raise Stop(6)
        return uu, k[:3], float(r[0])

    return stage


def casadi_buffer_stage(funcs: dict, controller: str, plant, gains, refp):
    """Stage evaluation through casadi.Function.buffer(): no DM conversion per call."""
    bufs = {}
    lay = funcs["layout"]
    iu, ip = lay[controller].index("u"), lay[controller].index("p")
    arrays = {"t": np.zeros(1), "x": np.zeros(3), "u": np.zeros(1),
              "r": np.zeros(len(lay["ref_sine"])), "P": np.array(plant, dtype=float),
              "G": np.array(gains, dtype=float), "RP": np.array(refp, dtype=float),
              "up": np.zeros(len(lay[controller])), "k": np.zeros(len(lay["plant_rhs"]))}
    wiring = {"ref_sine": (["t", "RP"], "r"), controller: (["x", "r", "P", "G"], "up"),
              "plant_rhs": (["x", "u", "P"], "k")}
    for name, (ins, out) in wiring.items():
        b, ev = funcs[name].buffer()
        for i, a in enumerate(ins):
            b.set_arg(i, memoryview(arrays[a]))
        b.set_res(0, memoryview(arrays[out]))
        bufs[name] = (b, ev)
    ev_ref, ev_ctrl, ev_rhs = (bufs[n][1] for n in ("ref_sine", controller, "plant_rhs"))
    ta, xa, ua, ra, upa, ka = (arrays[n] for n in ("t", "x", "u", "r", "up", "k"))
    keep_alive = (bufs, arrays)  # the buffers hold raw pointers into these arrays

    def stage(x, t):
        assert keep_alive
        if not all(math.isfinite(v) for v in x):
            raise Stop(1)
        if abs(math.sin(x[0])) < SIN_MIN:
            raise Stop(3)
        ta[0] = t
        xa[0], xa[1], xa[2] = x
        ev_ref()
        ev_ctrl()
        uu, p = float(upa[iu]), float(upa[ip])
        _checks(x, uu, p)
        ua[0] = uu
        ev_rhs()
        k = ka.tolist()[:3]
        if not all(math.isfinite(v) for v in k):
            raise Stop(6)
        return uu, k, float(ra[0])

    return stage


def lambdified_rhs(controller: str, plant, gains, refp, cap: int):
    """Closed-loop right-hand side f(t, x) on the lambdified SymPy expressions.

    Raises CappedError after ``cap`` evaluations; ``counter[0]`` counts them.
    """
    from maglev_sym.runtime.twin import lambdified

    fns = lambdified()
    ctrl, ref, rhs = fns[controller], fns["sine"], fns["plant"]
    P, G, R = list(map(float, plant)), list(map(float, gains)), list(map(float, refp))
    counter = [0]

    def f(t, x):
        counter[0] += 1
        if counter[0] > cap:
            raise CappedError(t, counter[0] - 1)
        uu = ctrl(x, ref([t], R), P, G)[0]
        return rhs(x, [uu], P)

    return f, counter


def solve_ivp_run(controller, x0, plant, gains, refp, t_final, method, rtol, atol, cap):
    """scipy.integrate.solve_ivp on the lambdified closed loop.

    Returns dict(final=state or None, nfev, t_reached, completed).
    """
    from scipy.integrate import solve_ivp

    f, counter = lambdified_rhs(controller, plant, gains, refp, cap)
    try:
        sol = solve_ivp(f, (0.0, t_final), list(x0), method=method, rtol=rtol, atol=atol)
    except CappedError as e:
        return {"final": None, "nfev": e.n, "t_reached": e.t, "completed": False}
    ok = sol.status == 0
    return {"final": sol.y[:, -1] if ok else None, "nfev": counter[0],
            "t_reached": float(sol.t[-1]), "completed": ok}


def control_system(controller, plant, gains, refp, cap):
    """python-control: plant and controller as ct.nlsys, closed by ct.interconnect.

    The controller computes the reference from t.  python-control evaluates the
    static controller once with zero inputs while it resolves the interconnection
    (a fixed-point pass); at x1 = 0 the linearizing input divides by zero, so that
    pass returns 0 (the next pass gets the plant's outputs).
    """
    import control as ct

    from maglev_sym.runtime.twin import lambdified

    fns = lambdified()
    ctrl, ref, rhs = fns[controller], fns["sine"], fns["plant"]
    P, G, R = list(map(float, plant)), list(map(float, gains)), list(map(float, refp))
    counter = [0]

    def plant_update(t, x, u, params):
        counter[0] += 1
        if counter[0] > cap:
            raise CappedError(t, counter[0] - 1)
        return rhs(x, [u[0]], P)

    def control_output(t, x, u, params):
        try:
            return ctrl(u, ref([t], R), P, G)[0]
        except ZeroDivisionError:  # the interconnection's pass with zero inputs
            return 0.0

    sys_p = ct.nlsys(plant_update, lambda t, x, u, params: x, inputs=["u"],
                     outputs=["x1", "x2", "x3"], states=3, name="plant")
    sys_c = ct.nlsys(None, control_output, inputs=["x1", "x2", "x3"], outputs=["u"],
                     name="controller")
    closed = ct.interconnect([sys_p, sys_c], inputs=[], outputs=["x1", "x2", "x3"],
                             name="closed_loop")
    return closed, counter


def control_run(controller, x0, plant, gains, refp, t_final, dt, rtol, atol, cap):
    """control.input_output_response of the interconnected closed loop (RK45)."""
    import control as ct

    closed, counter = control_system(controller, plant, gains, refp, cap)
    T = np.linspace(0.0, t_final, int(round(t_final / dt)) + 1)
    try:
        resp = ct.input_output_response(closed, T, 0, X0=list(x0), solve_ivp_method="RK45",
                                        solve_ivp_kwargs={"rtol": rtol, "atol": atol})
    except CappedError as e:
        return {"final": None, "nfev": e.n, "t_reached": e.t, "completed": False}
    ok = bool(resp.success)
    return {"final": resp.states[:, -1] if ok else None, "nfev": counter[0],
            "t_reached": float(T[-1]) if ok else math.nan, "completed": ok}
