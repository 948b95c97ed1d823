"""The Python twin of the generated simulator: the same spec, lambdified.

It evaluates the very expressions the C is generated from (the ``FunctionSpec``
outputs of :func:`maglev_sym.codegen.functions.function_specs`: ``plant_rhs``, the
references and each controller with its ``p``) and applies the same checks, in the
same order, with the same thresholds and stop reasons as the generated loop
(:mod:`maglev_sym.codegen.simulator`), so tests can compare the two step by step
(SIL).  It is slow and meant for verification, not for production runs.

Continuous-time control (``hold=0``, the derived form) integrates k = x_n / G for the
current, as the C loop does, with the regular-form stages of
:mod:`maglev_sym.codegen.simulator.stages` (lambdified; their guards checked in the kernel's
order), so that a crossing of the zero gap is a regular point; the logs hold x_n = k G.
Sampled data and the printed form keep x_n.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import sympy as sp

from ..codegen.function_spec import clip, state_outputs
from ..codegen.functions import function_specs
from ..codegen.simulator.stages import regular_stage, select_model
from ..controllers import controllers, get_controller
from ..paper.names import h_p
from ..plants import default_plant, get_plant
from ..references import REFERENCES
from ..spec.status import BLOWUP, Status
from ..symbolic.flatness import derive

__all__ = ["lambdified", "regular_stages", "simulate_python", "crossed_zero_current", "BLOWUP"]


class _Stop(Exception):
    def __init__(self, code):
        self.code = int(code)


def _spec_function(spec):
    """A callable ``(*vectors) -> [outputs..., aux...]`` of one FunctionSpec."""
    args = [list(k.symbols) for k in spec.arg_kinds()]
    return sp.lambdify(args, spec.all_exprs(), modules="math", cse=True)


@cache
def lambdified(form: str = "derived", plant=None) -> dict:
    """Scalar callables of the plant, references and controllers, from the spec (built once).

    ``form="printed"`` replaces h and p by the paper's printed (7) (beam balance only).
    """
    plant = get_plant(plant)
    specs = {s.name: s for s in function_specs(plant)}
    fns = {"plant": _spec_function(specs["plant_rhs"]), "gap": sp.lambdify(
        [list(plant.state_symbols)], plant.gap, modules="math")}

    for r in REFERENCES.values():
        fns[r.name] = _spec_function(specs[f"ref_{r.name}"])
    if form == "derived":
        for c in controllers().values():
            fns[c.name] = _spec_function(specs[c.name])
    else:
        if plant is not default_plant():
            raise ValueError("form='printed' exists for the paper's plant only")
        h, p = h_p(form)
        for c in controllers().values():
            law = c.derive(derive(plant), h, p)
            args = [list(k.symbols) for k in specs[c.name].arg_kinds()]
            # same outputs as the spec function: u (clipped and z' if it has states), then
            # the aux (gap, p)
            outs = [law.u]
            if c.states:
                outs = [e for _, e in state_outputs(c, derive(plant), law)] + [clip(law.u)]
            fns[c.name] = sp.lambdify(args, outs + [plant.gap, law.p], modules="math", cse=True)
    return fns


@cache
def regular_stages(controller: str, model: str, plant=None) -> tuple:
    """The regular-form stage of ``controller`` lambdified: ``(guards, outputs)``,
    callables of the stage's arguments giving ``[G, gap_l, p]`` (gap_l: 1 if the
    crossing is singular, 0 if absent) and the outputs (x' with k', z', clipped u) then
    clip(u) - u; the second is evaluated only after the first's checks passed (the C
    kernel's guard order)."""
    spec = regular_stage(get_plant(plant), controller, model)
    args = [list(k.symbols) for k in spec.arg_kinds()]
    aux = dict(spec.aux)

    def fn(exprs):
        return sp.lambdify(args, exprs, modules="math", cse=True)

    return (fn([aux["gap"], aux.get("gap_l", sp.S.Zero), aux["p"]]),
            fn([e for _, e in spec.outputs] + [aux["excess"]]))


def crossed_zero_current(x_from, x_to, gap=None) -> bool:
    """True if the current (the sign of p) flipped while the gap did not: p passed through 0.

    Continuous-time control only; see ``crossed_zero_current`` in the generated simulator.
    """
    gap = gap or lambdified()["gap"]
    current_flip = (x_from[-1] > 0.0) != (x_to[-1] > 0.0)
    gap_flip = (gap(x_from) > 0.0) != (gap(x_to) > 0.0)
    return current_flip and not gap_flip


def _finite(v):
    return all(math.isfinite(a) for a in v)


def simulate_python(controller, reference, x0, plant_sim, plant_ctrl, gains, refp, dt, n_steps,
                    hold=0, u_max=None, form="derived", plant=None):
    """Python twin of ``<prefix>simulate``; returns (status, t, x, u, xref, energy, t_stop)."""
    twin = _Twin(controller, reference, plant_sim, plant_ctrl, gains, refp, dt, hold, u_max,
                 form, get_plant(plant))
    return twin.run(x0, n_steps)


class _Twin:
    """One closed loop of :func:`simulate_python`: its evaluations (``control``, ``rhs``,
    ``stage``: the checks of the generated kernels, in their order) and its RK4 step."""

    def __init__(self, controller, reference, plant_sim, plant_ctrl, gains, refp, dt, hold,
                 u_max, form, plant):
        fns = lambdified(form, plant)
        self.plant_rhs = fns["plant"]
        self.ctrl, self.ref, self.gap = fns[controller], fns[reference], fns["gap"]
        # a controller with internal states z: its function takes (x, z) and the limit and
        # returns z', then the clipped u (the C's order of outputs)
        self.nz = len(get_controller(controller).states)
        self.umax_arg = [u_max if u_max is not None else math.inf]
        self.gap_min, self.p_min = plant.gap_threshold.value, plant.p_threshold.value
        self.nx, self.dt, self.hold = plant.n, dt, hold
        self.plant_sim, self.plant_ctrl = list(map(float, plant_sim)), list(map(float, plant_ctrl))
        self.gains, self.refp = list(map(float, gains)), list(map(float, refp))
        self.limit = u_max if (u_max is not None and u_max > 0 and math.isfinite(u_max)) else None
        self.ic, self.kform = plant.current_index, hold == 0 and form == "derived"
        if self.kform:
            model = select_model(plant, controller, self.plant_sim, self.plant_ctrl)
            self.g_fn, self.out_fn = regular_stages(controller, model, plant.name)
        self.singular = False  # gap_l: a parameter-only flag, known after the first evaluation
        self.u_held = 0.0  # sampled data: the input held over the period
        self.t_stop = 0.0  # the time of the last evaluation

    def reference_at(self, tt):
        return self.ref([tt], self.refp)

    def control(self, x, tt, z=()):
        """(u, y*, z') at (x, z) and time tt."""
        r = self.reference_at(tt)[:self.nx + 1]
        if not _finite(x) or not _finite(r):
            raise _Stop(Status.ERR_NONFINITE)
        if abs(self.gap(x)) < self.gap_min:
            raise _Stop(Status.ERR_SINGULAR)
        try:
            if self.nz:
                *zd, uu, _gap, p = self.ctrl(list(x) + list(z), r, self.plant_ctrl, self.gains,
                                             self.umax_arg)
            else:
                (uu, _gap, p), zd = self.ctrl(x, r, self.plant_ctrl, self.gains), []
        except (ValueError, ZeroDivisionError):  # math domain error: only the printed p of (7)
            raise _Stop(Status.ERR_NONFINITE) from None
        if not abs(p) >= self.p_min:
            raise _Stop(Status.ERR_LOW_GAIN)
        if not (math.isfinite(uu) and math.isfinite(p) and _finite(zd)):
            raise _Stop(Status.ERR_OVERFLOW)
        if self.limit is not None:
            uu = min(max(uu, -self.limit), self.limit)
        if not abs(uu) <= BLOWUP:
            raise _Stop(Status.SIM_BLOWUP)
        return uu, r[0], [float(v) for v in zd]

    def rhs(self, x, uu):
        if not _finite(x):
            raise _Stop(Status.ERR_NONFINITE)
        if abs(self.gap(x)) < self.gap_min:
            raise _Stop(Status.ERR_SINGULAR)
        out = self.plant_rhs(x, [uu], self.plant_sim)[:self.nx]
        if not _finite(out):
            raise _Stop(Status.ERR_OVERFLOW)
        return out

    def gap_value(self, s):
        """G(s), NaN where math raises (sin of an infinity), as the C's sin gives it."""
        try:
            return self.gap(s)
        except ValueError:
            return math.nan

    def gap_crossed(self, s, start):
        """A singular crossing at the gap, or over it since ``start`` (the C's gap_crossed)."""
        g = self.gap_value(s)
        return self.singular and ((g > 0.0) != (self.gap_value(start) > 0.0)
                                  or not abs(g) >= self.gap_min)

    def stage(self, s, tt, z=(), start=None):
        """(s', u, y*, z') of the regular stage at (s, z) (s: the state with k), time tt;
        ``start``: the step's start (the crossing checks), None at the start itself."""
        nx, nz, ic = self.nx, self.nz, self.ic
        r = self.reference_at(tt)[:nx + 1]
        a = (list(s) + list(z) if nz else list(s), r, self.plant_sim, self.plant_ctrl,
             self.gains, self.umax_arg)
        if start is not None:
            if self.gap_crossed(s, start):
                raise _Stop(Status.ERR_SINGULAR)
            if (s[ic] > 0.0) != (start[ic] > 0.0):  # k changed sign: p passed 0
                raise _Stop(Status.ERR_LOW_GAIN)
        if not _finite(s) or not _finite(r):
            raise _Stop(Status.ERR_NONFINITE)
        g, g_l, p = self.g_fn(*a)
        self.singular = g_l > 0.5
        at_gap = not abs(g) >= self.gap_min
        if at_gap and g_l > 0.5:  # a singular crossing: mismatched L, or not linearizing
            raise _Stop(Status.ERR_SINGULAR)
        if not abs(p) >= self.p_min:
            raise _Stop(Status.ERR_LOW_GAIN)
        *out, excess = self.out_fn(*a)
        if at_gap and (excess < 0.0 or excess > 0.0):  # the voltage clipped at the gap
            raise _Stop(Status.ERR_SINGULAR)
        if not (_finite(out) and math.isfinite(p)):
            raise _Stop(Status.ERR_OVERFLOW)
        if not abs(out[-1]) <= BLOWUP:
            raise _Stop(Status.SIM_BLOWUP)
        return out[:nx], out[-1], r[0], [float(v) for v in out[nx:nx + nz]]

    def physical(self, s):
        """The state with the current x_n = k G (continuous time; else s itself)."""
        xp = list(s)
        if self.kform:
            xp[self.ic] = s[self.ic] * self.gap(s)
        return xp

    def initial(self, x0) -> tuple[list, bool]:
        """The integrated state at t = 0 (with k = x_n / G in continuous time) and whether
        it could be formed (False: x0 on the gap)."""
        x = [float(v) for v in x0]
        formed = True
        if self.kform:
            g0 = self.gap(x) if math.isfinite(x[0]) else 0.0
            formed = abs(g0) >= self.gap_min
            if formed:
                x[self.ic] = x[self.ic] / g0
        return x, formed

    def logged(self, x, formed: bool) -> list:
        """The state logged at the step's start, checked (blow-up, non-finite, x0 on the
        gap)."""
        xp = self.physical(x) if formed else list(x)
        if not math.isfinite(xp[0]) or not all(abs(v) <= BLOWUP for v in xp[1:]):
            raise _Stop(Status.SIM_BLOWUP if _finite(xp) else Status.ERR_NONFINITE)
        if not formed:  # x0 on the gap: k = x_n / G cannot be formed
            raise _Stop(Status.ERR_SINGULAR)
        return xp

    def first_stage(self, x, z, tk, step) -> tuple:
        """``(k1, u, y*, z', z)`` at the step's start: the regular stage (continuous time),
        else the control (held between samples; sampled data: z += Ts z') and the plant."""
        hold = self.hold
        if self.kform:
            k1, u0, xr, zd0 = self.stage(x, tk, z)
            return k1, u0, xr, zd0, z
        zd0 = None
        if hold == 0 or step % hold == 0:
            u0, xr, zd0 = self.control(x, tk, z)
            self.u_held = u0
            if hold != 0:  # sampled data: forward Euler over the hold, z += Ts z'
                z = [z[i] + (hold * self.dt) * zd0[i] for i in range(self.nz)]
        else:
            u0, xr = self.u_held, self.reference_at(tk)[0]
        return self.rhs(x, u0), u0, xr, zd0, z

    def later_stages(self, x, z, tk, k1, u0, zd0) -> tuple[list, list, list]:
        """The slopes, inputs and z' of the four RK4 stages (``self.t_stop``: the time of
        the last one evaluated)."""
        nx, nz, dt, hold = self.nx, self.nz, self.dt, self.hold
        ks, us_all, kz = [k1], [u0], [zd0 if hold == 0 else []]
        for c in (0.5, 0.5, 1.0):
            xs = [x[i] + c * dt * ks[-1][i] for i in range(nx)]
            self.t_stop = tk + c * dt
            if self.kform:
                zs = [z[i] + c * dt * kz[-1][i] for i in range(nz)]
                kx, us, _xr, zds = self.stage(xs, tk + c * dt, zs, start=x)
                ks.append(kx)
                kz.append(zds)
                us_all.append(us)
                continue
            if hold == 0 and crossed_zero_current(x, xs, self.gap):
                raise _Stop(Status.ERR_LOW_GAIN)
            if hold == 0:
                zs = [z[i] + c * dt * kz[-1][i] for i in range(nz)]
                us, _xr, zds = self.control(xs, tk + c * dt, zs)
                kz.append(zds)
            else:
                us = self.u_held
            ks.append(self.rhs(xs, us))
            us_all.append(us)
        return ks, us_all, kz

    def crossing(self, x, xn) -> int:
        """The status of a crossing over the whole step from ``x`` to ``xn`` (0: none)."""
        if self.kform and self.gap_crossed(xn, x):
            return int(Status.ERR_SINGULAR)
        if self.kform and (xn[self.ic] > 0.0) != (x[self.ic] > 0.0):
            return int(Status.ERR_LOW_GAIN)
        if self.hold == 0 and not self.kform and crossed_zero_current(x, xn, self.gap):
            return int(Status.ERR_LOW_GAIN)
        return 0

    def run(self, x0, n_steps) -> tuple:
        """The closed loop from ``x0`` over ``n_steps`` RK4 steps (the C loop's order)."""
        nx, nz, dt, hold = self.nx, self.nz, self.dt, self.hold
        T, Xs, U, XR, E = [], [], [], [], []
        x, formed = self.initial(x0)
        z = [0.0] * nz  # the controller's states, z(0) = 0
        energy, status = 0.0, 0
        for step in range(n_steps + 1):
            tk = step * dt
            self.t_stop = tk
            try:
                xp = self.logged(x, formed)
                k1, u0, xr, zd0, z = self.first_stage(x, z, tk, step)
            except _Stop as s:
                status = s.code
                break
            T.append(tk)
            Xs.append(xp)
            U.append(u0)
            XR.append(xr)
            E.append(energy)
            if step == n_steps:
                break
            try:
                ks, us_all, kz = self.later_stages(x, z, tk, k1, u0, zd0)
            except _Stop as s:
                status = s.code
                break
            e_sum = 0.0  # the step's energy counts only if the whole step succeeds
            for wi, ui in zip((1.0, 2.0, 2.0, 1.0), us_all):
                e_sum += wi * ui * ui  # the RK4-weighted sum of u^2 (the C's order)
            e_step = dt / 6.0 * e_sum
            xn = [x[i] + dt / 6.0 * (ks[0][i] + 2.0 * ks[1][i] + 2.0 * ks[2][i] + ks[3][i])
                  for i in range(nx)]
            status = self.crossing(x, xn)
            if status:
                self.t_stop = tk + dt
                break
            if hold == 0:
                z = [z[i] + dt / 6.0 * (kz[0][i] + 2.0 * kz[1][i] + 2.0 * kz[2][i] + kz[3][i])
                     for i in range(nz)]
            x = xn
            energy += e_step
        if self.kform and Xs:
            Xs[0][self.ic] = float(x0[self.ic])  # row 0 is x0 itself, as the C logs it
        return (status, np.array(T), np.array(Xs).reshape(-1, nx), np.array(U), np.array(XR),
                np.array(E), self.t_stop)
