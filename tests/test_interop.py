"""Interop: pandas/xarray tables, python-control systems, CasADi functions and CasADi's
external-function ABI of the generated library.

Expected values come from elsewhere than the code under test: the simulation result's
own arrays (tables), the generated C through ``lib.call`` (CasADi), the C simulator
``simulate`` (python-control), CasADi's own code generator (the ABI's symbol names and
types), and the derivation's closed-form equilibrium (the rootfinder).
"""

from __future__ import annotations

import ctypes
import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
from sampling import flat_F, nested_gains, plants, signed, sliding_gains

from maglev_sym.codegen.casadi_abi import (
    CASADI_INT,
    CASADI_REAL,
    casadi_abi_file,
    casadi_name,
    render_casadi_abi,
)
from maglev_sym.runtime import interop
from maglev_sym.runtime.bindings import MaglevStatusError
from maglev_sym.runtime.build import STRICT_FLAGS, default_generated_dir, find_compiler
from maglev_sym.runtime.casadi_functions import vector_output_name
from maglev_sym.runtime.parameters import PlantParams
from maglev_sym.runtime.simulation import simulate

ca = pytest.importorskip("casadi")


def _equilibrium_current(angle: float, params: PlantParams) -> float:
    """The derivation's equilibrium current at ``angle``, evaluated numerically."""
    from maglev_sym.paper.names import equilibrium

    i_eq = equilibrium(angle)[0]
    values = {s: getattr(params, s.name) for s in i_eq.free_symbols}
    return float(sp.N(i_eq.subs(values), 17))


# ---------------------------------------------------------------- pandas / xarray
@pytest.fixture(scope="module")
def short_run():
    return simulate("nested", "sine", x0=(0.35, 0.0, 5.0), t_final=0.2, dt=1e-3)


def test_to_pandas_columns_and_values(short_run):
    pd = pytest.importorskip("pandas")
    df = interop.to_pandas(short_run)
    assert isinstance(df, pd.DataFrame)
    assert list(df.columns) == ["t", "x1", "x2", "x3", "u", "x1_ref", "energy"]
    assert len(df) == len(short_run.t) == 201
    np.testing.assert_array_equal(df["t"], short_run.t)
    for i in range(3):
        np.testing.assert_array_equal(df[f"x{i + 1}"], short_run.x[:, i])
    np.testing.assert_array_equal(df["u"], short_run.u)
    np.testing.assert_array_equal(df["x1_ref"], short_run.x1_ref)
    np.testing.assert_array_equal(df["energy"], short_run.energy)
    assert df.attrs["units"]["x3"] == "A" and df.attrs["units"]["t"] == "s"
    assert df.attrs["status"] == "completed" and df.attrs["controller"] == "nested"
    assert df.attrs["metrics"]["rms_error"] == short_run.metrics["rms_error"]


def test_to_pandas_names_follow_the_plant_declaration():
    pytest.importorskip("pandas")
    from maglev_sym.plants import get_plant

    ball = get_plant("levitated_ball")
    x0 = [f.default for f in ball.state]
    res = simulate("nested", "bezier", x0=x0, t_final=0.01, dt=1e-3, plant=ball)
    df = interop.to_pandas(res)
    names = [f.name for f in ball.state]
    assert list(df.columns) == ["t", *names, ball.input.name, f"{names[0]}_ref", "energy"]
    assert df.attrs["units"][names[0]] == ball.state[0].unit == "m"
    assert df.attrs["plant"] == "levitated_ball"


def test_to_xarray(short_run):
    xr = pytest.importorskip("xarray")
    ds = interop.to_xarray(short_run)
    assert isinstance(ds, xr.Dataset)
    assert set(ds.data_vars) == {"x1", "x2", "x3", "u", "x1_ref", "energy"}
    np.testing.assert_array_equal(ds["t"].values, short_run.t)
    np.testing.assert_array_equal(ds["x2"].values, short_run.x[:, 1])
    assert ds["x1"].dims == ("t",) and ds["x1"].attrs["units"] == "rad"
    assert ds.attrs["metric_max_abs_u"] == short_run.metrics["max_abs_u"]


def test_missing_optional_library_is_a_clear_import_error(short_run, monkeypatch):
    monkeypatch.setitem(sys.modules, "xarray", None)  # import xarray -> ImportError
    with pytest.raises(ImportError, match=r"to_xarray needs xarray.*pip install xarray"):
        interop.to_xarray(short_run)
    monkeypatch.setitem(sys.modules, "pandas", None)
    with pytest.raises(ImportError, match=r"to_pandas needs pandas"):
        interop.to_pandas(short_run)


# ---------------------------------------------------------------- python-control
control = pytest.importorskip("control")

T_FINAL, DT_LOG = 3.0, 0.01


@pytest.fixture(scope="module")
def closed_loop():
    plant, ctrl = interop.plant_nlsys(), interop.controller_nlsys("nested", "sine")
    return control.interconnect([plant, ctrl], inplist=[], outlist=["x1", "x2", "x3", "u"])


def _ivp(sys_, x0, rtol):
    t = np.linspace(0.0, T_FINAL, int(round(T_FINAL / DT_LOG)) + 1)
    resp = control.input_output_response(sys_, t, 0.0, x0, solve_ivp_method="DOP853",
                                         solve_ivp_kwargs={"rtol": rtol, "atol": rtol * 1e-2})
    return t, np.asarray(resp.outputs).T  # (N, 4): x1, x2, x3, u


def _rk4(x0, dt):
    res = simulate("nested", "sine", x0=x0, t_final=T_FINAL, dt=dt)
    assert res.completed
    k = int(round(DT_LOG / dt))
    return res.t[::k], np.column_stack([res.x[::k], res.u[::k]])


def test_nlsys_signals_are_named_states_first():
    plant, ctrl = interop.plant_nlsys(), interop.controller_nlsys()
    assert plant.state_labels == ["x1", "x2", "x3"] == plant.output_labels
    assert plant.input_labels == ["u"] and plant.nstates == 3
    assert ctrl.nstates == 0 and ctrl.input_labels == ["x1", "x2", "x3"]
    assert ctrl.output_labels == ["u"]


def test_interconnect_matches_the_c_simulator(closed_loop):
    """python-control (DOP853, adaptive) against the C simulator (fixed-step RK4), 3 s of
    sine tracking from the equilibrium current at x1 = 0.4.

    Neither is exact, so the tolerance is the sum of the two integrators' error
    bounds, each from a step-size study made here:

    * RK4 at dt = 1 ms: bounded by |x(2 ms) - x(1 ms)|, which is 16x the Richardson
      estimate of the 2 ms error for a 4th-order method, so >= 15x that of 1 ms
      (measured: 3.8e-14 rad in x1, 2.0e-12 V in u: at rounding level);
    * DOP853 at rtol = 1e-10: bounded by |x(rtol 1e-8) - x(rtol 1e-10)| (measured
      2.4e-9 rad in x1, 1.3e-7 V in u), valid because the error falls with rtol
      (measured: the 1e-10 and 1e-12 runs differ by 5.1e-11 rad, 48x less).

    Measured difference of the compared runs: 5.1e-11 rad in x1, 2.8e-9 V in u, i.e.
    the DOP853 error; the bound is ~50x above it.  A wrong gain or parameter vector
    changes the trajectories by ~1e-3 or more and fails.
    """
    x0 = [0.4, 0.0, _equilibrium_current(0.4, PlantParams())]
    t_a, rk4_coarse = _rk4(x0, 2e-3)
    t_b, rk4 = _rk4(x0, 1e-3)
    t, ivp = _ivp(closed_loop, x0, 1e-10)
    _, ivp_loose = _ivp(closed_loop, x0, 1e-8)
    np.testing.assert_allclose(t_a, t)
    np.testing.assert_allclose(t_b, t)
    rk4_bound = np.abs(rk4_coarse - rk4).max(axis=0)
    ivp_bound = np.abs(ivp_loose - ivp).max(axis=0)
    diff = np.abs(ivp - rk4).max(axis=0)
    assert np.all(diff <= rk4_bound + ivp_bound), (diff, rk4_bound, ivp_bound)
    # the bounds are small compared with the motion, so the test has teeth
    motion = np.ptp(rk4, axis=0)
    assert np.all(rk4_bound + ivp_bound < 1e-5 * motion)


def test_bad_state_raises_naming_the_c_function(closed_loop):
    plant = interop.plant_nlsys()
    with pytest.raises(ValueError, match=r"maglev_plant_rhs returned status 3"):
        plant.dynamics(0.0, [np.pi, 0.0, 1.0], [1.0])  # sin x1 = 0 (to rounding)
    ctrl = interop.controller_nlsys()
    with pytest.raises(MaglevStatusError, match=r"maglev_nested returned status 3") as exc:
        ctrl.output(0.0, [], [0.0, 0.1, 2.0])
    assert exc.value.status == 3
    # the closed loop started on the singular set fails in the C, never with NaN
    with pytest.raises(ValueError, match=r"maglev_nested returned status 3"):
        _ivp(closed_loop, [0.0, 0.0, 2.0], 1e-6)
    with pytest.raises(ValueError, match=r"maglev_plant_rhs returned status 3"):
        _ivp(closed_loop, [0.0, 0.0, 0.0], 1e-6)


def test_zero_seed_of_interconnect():
    """x = 0 exactly: 0 for python-control's seed pass by default, or an error."""
    np.testing.assert_array_equal(interop.controller_nlsys().output(0.0, [], [0.0, 0.0, 0.0]),
                                  [0.0])
    strict = interop.controller_nlsys(interconnect_seed=False)
    with pytest.raises(ValueError, match=r"maglev_nested returned status 3"):
        strict.output(0.0, [], [0.0, 0.0, 0.0])


def test_nlsys_rejects_bad_parameters():
    with pytest.raises(ValueError):
        interop.plant_nlsys(params=[1.0, 2.0])
    with pytest.raises(ValueError):
        interop.plant_nlsys(params=-PlantParams().as_array())
    with pytest.raises(ValueError):
        interop.controller_nlsys(reference="nope")


def _numpy_rhs(plant, values: dict):
    """The plant's vector field from its SymPy declaration (not the C), with ``values``
    for its parameters: an independent check of what the C computes."""
    from maglev_sym.plants import get_plant

    p = get_plant(plant)
    f = p.vector_field().subs({s: values[s.name] for s in p.params.symbols})
    fn = sp.lambdify([sp.Matrix(p.state_symbols), p.u], f, "numpy")
    return lambda t, x, u: np.asarray(fn(x, float(np.ravel(u)[0])), dtype=float).ravel()


@pytest.mark.parametrize("plant", ["beam_balance", "levitated_ball"])
def test_run_time_params_change_the_plant_as_its_equations_say(plant):
    """python-control's ``params`` (per call, and for a whole response) and a mapping
    given to ``plant_nlsys`` replace the named plant parameter; the result is the plant's
    declared vector field with that value.

    Kills: params ignored (the response would be the default one, 1e-2 away or more),
    applied to the wrong parameter, or only at construction.
    """
    from maglev_sym.plants import get_plant
    from maglev_sym.runtime.parameters import plant_params_class

    p = get_plant(plant)
    pcls = plant_params_class(p) if plant != "beam_balance" else PlantParams
    default = {n: getattr(pcls(), n) for n in pcls.field_names()}
    name = "m"  # both plants have a mass
    changed = dict(default, **{name: default[name] * 1.25})
    x0, u0 = np.array([f.default for f in p.state]), np.array([1.0])
    sys_ = interop.plant_nlsys(plant=p)
    for got in (sys_.dynamics(0.0, x0, u0, params={name: changed[name]}),
                interop.plant_nlsys({name: changed[name]}, plant=p).dynamics(0.0, x0, u0)):
        np.testing.assert_allclose(got, _numpy_rhs(p, changed)(0, x0, u0), rtol=1e-12)
    assert np.abs(sys_.dynamics(0.0, x0, u0) - _numpy_rhs(p, changed)(0, x0, u0)).max() > 1e-3
    # a whole open-loop response, against scipy on the declared equations
    from scipy.integrate import solve_ivp

    t = np.linspace(0.0, 0.05, 11)
    kw = {"rtol": 1e-11, "atol": 1e-13}
    resp = control.input_output_response(sys_, t, u0[0], x0, params={name: changed[name]},
                                         solve_ivp_method="DOP853", solve_ivp_kwargs=kw)
    ref = solve_ivp(lambda tt, x: _numpy_rhs(p, changed)(tt, x, u0), (0, t[-1]), x0,
                    t_eval=t, method="DOP853", **kw)
    scale = np.abs(ref.y).max(axis=1, keepdims=True) + 1e-12
    assert np.abs((np.asarray(resp.states) - ref.y) / scale).max() < 1e-8
    plain = control.input_output_response(sys_, t, u0[0], x0, solve_ivp_method="DOP853",
                                          solve_ivp_kwargs=kw)
    assert np.abs((np.asarray(plain.states) - ref.y) / scale).max() > 1e-6


def test_run_time_params_of_the_controllers(lib, specs):
    """Every static controller: a gain named in python-control's ``params`` (and a plant
    parameter of its model) reaches the C call; an unknown name is refused.

    Kills: controller params ignored, or given to the wrong vector.
    """
    from maglev_sym.controllers import controllers, default_gains

    x = [0.4, 0.1, 5.4]
    pv = PlantParams().as_array()
    r = lib.call("ref_sine", [0.0], [0.4, 0.1, 0.8])
    for c in controllers().values():
        if specs[c.name].args != ["x", "ref", "plant", "gains"]:
            continue
        g = default_gains(c)
        gname = type(g).field_names()[-1]
        gv = g.as_array().copy()
        gv[-1] *= 1.1
        sys_ = interop.controller_nlsys(c.name, reference_params=[0.4, 0.1, 0.8])
        np.testing.assert_array_equal(sys_.output(0.0, [], x, params={gname: gv[-1]}),
                                      lib.call(c.name, x, r, pv, gv))
        pm = pv.copy()
        pm[3] *= 1.25  # m
        np.testing.assert_array_equal(sys_.output(0.0, [], x, params={"m": pm[3]}),
                                      lib.call(c.name, x, r, pm, g.as_array()))
        with pytest.raises(ValueError, match=r"unknown parameter name\(s\) \['gain'\]"):
            sys_.output(0.0, [], x, params={"gain": 1.0})


def test_unknown_param_names_are_refused(closed_loop):
    """An unknown name is a ValueError naming it: at construction, per call, and through
    an interconnection; a name another system of the loop uses is not refused.

    Kills: unknown names silently ignored (the state of main before this change).
    """
    with pytest.raises(ValueError, match=r"unknown parameter name\(s\) \['mass'\]"):
        interop.plant_nlsys(params={"mass": 0.7})
    with pytest.raises(ValueError, match=r"gains: unknown parameter name\(s\) \['m'\]"):
        interop.controller_nlsys(gains={"m": 0.7})
    plant = interop.plant_nlsys()
    x, u = [0.4, 0.1, 5.4], [20.0]
    with pytest.raises(ValueError, match=r"plant_nlsys: unknown parameter name\(s\) \['mass'\]"):
        plant.dynamics(0.0, x, u, params={"mass": 0.7})
    np.testing.assert_array_equal(plant.dynamics(0.0, x, u, params={"omega": 3.0}),
                                  plant.dynamics(0.0, x, u))  # the controller's gain
    for bad in ("heavy", [0.7]):
        with pytest.raises(ValueError, match=r"plant_nlsys: parameter values must be numbers"):
            plant.dynamics(0.0, x, u, params={"m": bad})
    with pytest.raises(ValueError, match=r"m must be > 0"):
        plant.dynamics(0.0, x, u, params={"m": -0.7})
    x0 = [0.4, 0.0, _equilibrium_current(0.4, PlantParams())]
    with pytest.raises(ValueError, match=r"\['mass'\]"):
        control.input_output_response(closed_loop, [0.0, 0.01], 0.0, x0, params={"mass": 1})


# ---------------------------------------------------------------- CasADi
def _point(kind, rng, x, plant):
    """One admissible value of an argument kind (shared state and plant per point)."""
    key = kind.key
    if key == "x":
        return x
    if key in ("plant", "plant_ctrl"):
        return plant if key == "plant" else plants(rng, 1)[0]
    if key == "u":
        return rng.uniform(-30.0, 30.0, 1)
    if key == "F":
        return flat_F(x, plant)
    if key == "t":
        return rng.uniform(0.0, 10.0, 1)
    if key == "ref":
        return np.concatenate([[x[0] + rng.uniform(-0.1, 0.1)], rng.uniform(-1.0, 1.0, 3)])
    if key == "umax":
        return np.array([rng.choice([np.inf, rng.uniform(5.0, 50.0)])])  # inf: no limit
    if key == "nested":
        return nested_gains(rng, 1)[0]
    if key == "sliding":
        return sliding_gains(rng, 1)[0]
    if key == "bezier":
        t_i = rng.uniform(0.0, 3.0)
        return np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), t_i,
                         t_i + rng.uniform(1.0, 8.0)])
    if key == "sine":
        return np.array([rng.uniform(0.2, 0.6), rng.uniform(0.0, 0.2), rng.uniform(0.1, 3.0)])
    return np.array(kind.vector.defaults, dtype=float)  # a kind added later: its defaults


def _points(spec, rng, n):
    for _ in range(n):
        x = np.array([signed(rng, 1, 0.1, 1.2)[0], rng.uniform(-2.0, 2.0),
                      signed(rng, 1, 0.5, 8.0)[0]])
        plant = plants(rng, 1)[0]
        yield [_point(k, rng, x, plant) for k in spec.arg_kinds()]


def test_casadi_function_signature(specs):
    f = interop.casadi_function("nested")
    assert isinstance(f, ca.Function) and f.name() == "maglev_nested"
    assert f.name_in() == ["x", "ref", "plant", "gains"] and f.name_out() == ["u"]
    assert [f.size1_in(i) for i in range(4)] == [3, 4, 8, 4]
    assert interop.casadi_function("plant_rhs").name_out() == ["xdot"]
    assert interop.casadi_function("ref_sine").name_out() == ["d"]
    g = interop.casadi_function("stage_nested")
    assert g.name_out() == ["out"] and g.size_out(0) == (4, 1)  # aux (gap, p) dropped
    s = interop.casadi_function("stage_nested", split=True)
    assert s.name_out() == ["xdot1", "xdot2", "xdot3", "u"]
    assert all(s.size_out(i) == (1, 1) for i in range(4))
    with pytest.raises(ValueError, match="no generated function 'nope'"):
        interop.casadi_function("nope")
    ball = interop.casadi_function("plant_rhs", plant="levitated_ball")
    assert ball.name() == "ball_plant_rhs"


def test_every_function_has_one_column_output(specs):
    """Default layout: one output, a column of all declared outputs in order, named so that
    it is not an input's name (CasADi refuses duplicate IO names).

    Kills: a layout that drops an output, reorders them, or names the column after an input.
    """
    for name, spec in specs.items():
        f = interop.casadi_function(name)
        assert f.n_out() == 1 and f.size_out(0) == (spec.n_out, 1), name
        assert f.name_out()[0] not in f.name_in(), name
        s = interop.casadi_function(name, split=True)
        assert s.name_out() == [n for n, _ in spec.outputs], name


def test_vector_output_name():
    """Kills: a stem taken from names that are not consecutive indices of one stem."""
    name = vector_output_name
    assert name(["u"], ["x"]) == "u"
    assert name(["xdot1", "xdot2", "xdot3"], ["x", "u"]) == "xdot"
    assert name(["d0", "d1", "d2", "d3"], ["t"]) == "d"
    assert name(["x1", "x2", "x3"], ["x"]) == "out"  # the stem is an input's name
    assert name(["x1", "x3"], []) == "out" and name(["q1", "V1"], []) == "out"
    assert name(["x2", "x3"], []) == "out" and name(["h", "p"], []) == "out"


@pytest.mark.parametrize("sym", ["DM", "SX", "MX"])
def test_casadi_functions_compose(lib, sym):
    """``x + dt * f(x, u, p)`` (an explicit Euler step) works on DM, SX and MX and equals
    the same step from the C's right-hand side.

    Kills: a tuple of scalars (TypeError), a row instead of a column (shape error), an
    output in the wrong order.
    """
    f = interop.casadi_function("plant_rhs")
    p = PlantParams().as_array()
    x0, u0, dt = np.array([0.4, 0.1, 5.4]), 20.0, 1e-3
    want = x0 + dt * lib.call("plant_rhs", x0, [u0], p)
    if sym == "DM":
        got = ca.DM(x0) + dt * f(ca.DM(x0), u0, p)
    else:
        x, u = getattr(ca, sym).sym("x", 3), getattr(ca, sym).sym("u")
        step = ca.Function("euler", [x, u], [x + dt * f(x, u, p)])
        got = step(x0, u0)
    assert got.shape == (3, 1)
    np.testing.assert_allclose(np.asarray(got).ravel(), want, rtol=1e-15, atol=0)


def test_casadi_function_matches_the_c(lib, specs, rng):
    """Every function, 200 random admissible points (those where the C accepts)."""
    worst = 0.0
    for name, spec in specs.items():
        f = interop.casadi_function(name)
        accepted = 0
        for args in _points(spec, rng, 200):
            status, c = lib.call_status(name, *args)
            if status != 0:
                continue
            accepted += 1
            s = np.asarray(f.call(args)[0]).ravel()
            err = np.abs(s - c) / np.maximum(np.abs(c), 1.0)
            worst = max(worst, float(err.max()))
            assert err.max() <= 1e-13, (name, args, s, c)  # measured: 0 (bitwise equal)
        assert accepted >= 100, (name, accepted)
    print(f"largest |casadi - C| / max(|C|, 1): {worst:.3g}")


# ---------------------------------------------------------------- CasADi ABI
def _casadi_codegen_text() -> str:
    """C that the installed CasADi generates for a small function (in the cwd)."""
    x = ca.SX.sym("x", 2)
    f = ca.Function("probe", [x], [ca.sin(x)], ["x"], ["y"])
    f.generate("probe.c", {"with_header": False})
    with open("probe.c") as fh:
        return fh.read()


@pytest.fixture(scope="module")
def abi_library(tmp_path_factory):
    """generated/maglev.c + the rendered ABI file, compiled with the strict flags."""
    d = tmp_path_factory.mktemp("casadi_abi")
    files = render_casadi_abi()
    for name, text in files.items():
        (d / name).write_text(text)
    g = default_generated_dir()
    out = d / "libmaglev_casadi_test.so"
    cmd = [find_compiler(), *STRICT_FLAGS, "-Wmissing-prototypes", "-fPIC", "-shared",
           f"-I{g}", str(g / "maglev.c"), str(d / casadi_abi_file()), "-o", str(out), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    return out


def test_abi_file_banner_and_determinism():
    (name, text), = render_casadi_abi().items()
    assert name == "maglev_casadi.c"
    assert "DO NOT EDIT" in text.splitlines()[0]
    assert not re.search(r"\b(19|20)\d\d-\d\d-\d\d\b", text)  # no date stamp
    assert render_casadi_abi() == {name: text}
    for banned in ("malloc", "free(", "printf", "stdio.h", "stdlib.h"):
        assert banned not in text
    # every file-scope object is const
    for line in text.splitlines():
        if line.startswith("static "):
            assert line.startswith("static const "), line


def test_abi_follows_casadis_own_code_generator(tmp_path, monkeypatch):
    """Symbol names, eval signature and casadi_int/real defaults of the installed CasADi."""
    monkeypatch.chdir(tmp_path)
    gen = _casadi_codegen_text()
    assert f"#define casadi_int {CASADI_INT}" in gen
    assert f"#define casadi_real {CASADI_REAL}" in gen
    norm = re.sub(r"\s+", "", gen)
    eval_sig = "intprobe(constcasadi_real**arg,casadi_real**res,casadi_int*iw,casadi_real*w,intmem)"
    assert eval_sig in norm
    for suffix in ("n_in", "n_out", "name_in", "name_out", "sparsity_in", "sparsity_out",
                   "work"):
        assert f"probe_{suffix}(" in norm
    ours = re.sub(r"\s+", "", next(iter(render_casadi_abi().values())))
    assert eval_sig.replace("probe", "maglev_casadi_nested") in ours
    assert "intmaglev_casadi_nested_work(casadi_int*sz_arg,casadi_int*sz_res," \
           "casadi_int*sz_iw,casadi_int*sz_w)" in ours


def test_external_equals_lib_call(lib, specs, abi_library, rng):
    """casadi.external of every function == lib.call, bitwise (same C, same flags)."""
    dll = ctypes.CDLL(str(abi_library))
    for name, spec in specs.items():
        cname = casadi_name(name)
        assert cname == f"maglev_casadi_{name}"
        for suffix in ("", "_n_in", "_n_out", "_name_in", "_name_out", "_sparsity_in",
                       "_sparsity_out", "_work"):
            assert hasattr(dll, cname + suffix), cname + suffix
        ext = ca.external(cname, str(abi_library))
        ref = interop.casadi_function(name, split=True)
        assert ext.name_in() == ref.name_in() and ext.name_out() == ref.name_out()
        assert [ext.size_in(i) for i in range(ext.n_in())] == \
               [ref.size_in(i) for i in range(ref.n_in())]
        assert all(ext.size_out(i) == (1, 1) for i in range(ext.n_out()))
        accepted = 0
        for args in _points(spec, rng, 30):
            status, c = lib.call_status(name, *args)
            if status != 0:
                with pytest.raises(RuntimeError, match="Evaluation failed"):
                    ext(*args)
                continue
            accepted += 1
            got = np.array([float(v) for v in ext.call(args)])
            np.testing.assert_array_equal(got, c)
        assert accepted >= 15, (name, accepted)


def test_external_reports_status_as_failure(lib, abi_library):
    ext = ca.external("maglev_casadi_nested", str(abi_library))
    p = PlantParams().as_array()
    ref = lib.call("ref_sine", [0.0], [0.4, 0.1, 0.8])
    with pytest.raises(RuntimeError, match="Evaluation failed"):
        ext([np.pi, 0.0, 1.0], ref, p, [1.0, 3.0, 1.5, 1.0])  # sin x1 = 0: status 3
    # the raw eval returns the C status itself
    dll = ctypes.CDLL(str(abi_library))
    fn = dll.maglev_casadi_nested
    dp = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [ctypes.POINTER(dp), ctypes.POINTER(dp), ctypes.c_void_p, ctypes.c_void_p,
                   ctypes.c_int]
    x = np.array([np.pi, 0.0, 1.0])
    g = np.array([1.0, 3.0, 1.5, 1.0])
    out = np.array([123.0])
    args = (dp * 4)(*[a.ctypes.data_as(dp) for a in (x, ref, p, g)])
    res = (dp * 1)(out.ctypes.data_as(dp))
    assert fn(args, res, None, None, 0) == 3
    assert out[0] == 123.0  # nothing written on failure


def test_external_null_arguments(lib, abi_library):
    """A NULL input is all zeros (CasADi's convention); a NULL output is skipped."""
    dll = ctypes.CDLL(str(abi_library))
    fn = dll.maglev_casadi_ref_sine
    dp = ctypes.POINTER(ctypes.c_double)
    fn.argtypes = [ctypes.POINTER(dp), ctypes.POINTER(dp), ctypes.c_void_p, ctypes.c_void_p,
                   ctypes.c_int]
    t = np.array([1.25])
    out = np.full(4, -7.0)
    args = (dp * 2)(t.ctypes.data_as(dp), None)
    res = (dp * 4)(*[out[i:].ctypes.data_as(dp) if i != 2 else None for i in range(4)])
    assert fn(args, res, None, None, 0) == 0
    want = lib.call("ref_sine", t, np.zeros(3))
    np.testing.assert_array_equal(out[[0, 1, 3]], want[[0, 1, 3]])
    assert out[2] == -7.0


def test_rootfinder_and_nlp_through_the_external_find_the_equilibrium(abi_library):
    """CasADi's Newton rootfinder and IPOPT on maglev_plant_rhs as an external (finite-
    difference derivatives): the current and voltage that hold the beam at x1 = 0.4,
    against the derivation's closed form.

    Forward differences: reverse mode differentiates every input of the external,
    and a central step on Ce = 9.9e-6 makes it negative, which the C refuses
    (ERR_PARAM), so CasADi would report a failed evaluation.
    """
    params = PlantParams()
    rhs = ca.external("maglev_casadi_plant_rhs", str(abi_library),
                      {"enable_fd": True, "fd_method": "forward"})
    z = ca.MX.sym("z", 2)  # (x3, u)
    out = rhs(ca.vertcat(0.4, 0.0, z[0]), z[1], params.as_array())
    residual = ca.vertcat(out[1], out[2])  # xdot1 = x2 = 0 already
    i_eq = _equilibrium_current(0.4, params)
    u_eq = params.R * i_eq
    rf = ca.rootfinder("equilibrium", "newton", ca.Function("g", [z], [residual]),
                       {"abstol": 1e-12})
    sol = np.array(rf([4.0, 20.0])).ravel()
    np.testing.assert_allclose(sol, [i_eq, u_eq], rtol=1e-10)
    # the smallest voltage subject to rest at x1 = 0.4 (one feasible point)
    solver = ca.nlpsol("eq_nlp", "ipopt", {"x": z, "f": z[1] ** 2, "g": residual}, {
        "ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-12,
        "ipopt.hessian_approximation": "limited-memory"})
    opt = solver(x0=[4.0, 20.0], lbg=0.0, ubg=0.0)
    assert solver.stats()["success"]
    np.testing.assert_allclose(np.array(opt["x"]).ravel(), [i_eq, u_eq], rtol=1e-8)


# ---------------------------------------------------------------- docs/INTEROP.md examples
def _casadi_examples():
    """(python, expected output) of every example in the CasADi sections of
    docs/INTEROP.md (the headings that start with ``## CasADi``)."""
    text = (Path(__file__).resolve().parent.parent / "docs" / "INTEROP.md").read_text()
    sections = re.split(r"^## ", text, flags=re.M)
    found = []
    for sec in sections:
        if sec.startswith("CasADi"):
            found += re.findall(r"```python\n(.*?)```\n\n```text\n(.*?)```", sec, re.S)
    return found


def test_the_casadi_examples_of_the_docs_run_as_shown(tmp_path):
    """Each CasADi example of docs/INTEROP.md, the ``casadi.external`` one included, run
    in a fresh process from an empty folder (no hand compile, no file of the checkout in
    the current folder), prints exactly the output the page shows.

    Kills: an example that needs a file the package does not provide (the
    FileNotFoundError of a hand-compiled library), or a page that is not the code's
    behaviour (a changed layout, name or value).
    """
    examples = _casadi_examples()
    assert len(examples) == 2 and any("ca.external" in code for code, _ in examples)
    package_root = str(Path(interop.__file__).resolve().parents[2])
    env = dict(os.environ, PYTHONPATH=package_root)
    for code, want in examples:
        proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                              cwd=tmp_path, env=env, timeout=900)
        assert proc.returncode == 0, proc.stderr
        assert proc.stdout == want, (code, proc.stdout)
    assert list(tmp_path.iterdir()) == []  # nothing written to the current folder
