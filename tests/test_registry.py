"""One declaration per fact: the declarations, the generated C and the Python views agree.

* ABI: for every runtime vector, the dataclass's field order == the Vector's symbol
  order == the manifest's C index; and, numerically, the C evaluated on ``as_array()``
  equals SymPy evaluated with each value substituted *by name* (so a swap of two
  fields anywhere between the declaration and the C is caught).
* the status table generates the C macros, the Python enum and the stop reasons;
* the X-macro lists exactly the manifest's functions, with the manifest's kinds and
  lengths, and the nominal defaults are admissible for every function;
* controller and reference ids agree between the registry, the manifest and the
  simulator's header;
* a declared constraint gives the same verdict in Python and in C, on both sides of it.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
import sympy as sp

from maglev_sym.controllers import controller_id, controllers
from maglev_sym.plants import default_plant
from maglev_sym.references import REFERENCES, reference_id
from maglev_sym.runtime.parameters import PlantParams
from maglev_sym.runtime.simulation import STOP_REASONS
from maglev_sym.spec.status import STATUS_TABLE, Status

REPO = Path(__file__).resolve().parents[1]
GENERATED = REPO / "generated"
MANIFEST = json.loads((GENERATED / "manifest.json").read_text())
HEADER = (GENERATED / "maglev.h").read_text()
SIM_HEADER = (GENERATED / "maglev_sim.h").read_text()


def _declared_vectors():
    """(kind key, dataclass, Vector) of every declared parameter vector of the beam balance."""
    out = [("plant", PlantParams, default_plant().params)]
    out += [(c.name, c.gains_dataclass, c.gains) for c in controllers().values()]
    out += [(r.name, r.dataclass, r.vector) for r in REFERENCES.values()]
    return out


@pytest.mark.parametrize(("key", "cls", "vec"), _declared_vectors(), ids=lambda v: str(v)[:20])
def test_field_order_is_symbol_order_is_c_index(key, cls, vec):
    fields = MANIFEST["vectors"][key]["fields"]
    assert [f["index"] for f in fields] == list(range(len(fields)))
    names = [f["name"] for f in fields]
    assert list(cls.field_names()) == names
    assert [s.name for s in vec.symbols] == names
    assert [str(s) for s in vec.symbols] == [f["symbol"] for f in fields]
    assert MANIFEST["vectors"][key]["length"] == len(names)
    assert re.search(rf"#define {MANIFEST['vectors'][key]['size_macro']} {len(names)}\b", HEADER)
    # defaults: dataclass == declaration == manifest == the C initializer
    np.testing.assert_array_equal(cls().as_array(), [f["default"] for f in fields])
    init = re.search(rf"#define MAGLEV_DEFAULT_{key} \{{(.*)\}}", HEADER).group(1)
    c_values = [float(v.strip("() ")) for v in init.split(",")]
    np.testing.assert_array_equal(c_values, cls().as_array())


def _by_name(spec, values_by_kind):
    """SymPy outputs of ``spec`` with every input substituted by its *name*."""
    subs = {}
    for k in spec.arg_kinds():
        for sym, v in zip(k.symbols, values_by_kind[k.key]):
            subs[sym.name] = float(v)
    exprs = [e for _, e in spec.outputs]
    syms = sorted(set().union(*(e.free_symbols for e in exprs)), key=lambda s: s.name)
    fn = sp.lambdify(syms, exprs, modules="math")
    return fn(*[subs[s.name] for s in syms])


@pytest.mark.parametrize("name", ["plant_rhs", "h_p", "nested", "sliding", "stage_nested"])
def test_c_abi_matches_symbols_by_name(lib, specs, name, rng):
    """Distinct values in every slot (all fields of one vector differ), checked by name."""
    spec = specs[name]
    for _ in range(3):
        plant = PlantParams(**{n: v for n, v in zip(
            PlantParams.field_names(), default_plant().params.sample(rng, 1)[0])})
        values = {"x": [0.4 + 0.1 * rng.standard_normal(), 0.05, 5.0 + rng.uniform()],
                  "u": [3.0], "plant": plant.as_array(),
                  "plant_ctrl": plant.as_array() * rng.uniform(0.9, 1.1, 8),
                  "ref": [0.41, 0.02, -0.01, 0.003], "umax": [np.inf]}
        for c in controllers().values():
            values[c.name] = c.gains.sample(rng, 1)[0]
        expected = _by_name(spec, values)
        got = lib.call(name, *[values[k] for k in spec.args])
        np.testing.assert_allclose(got, expected, rtol=1e-9, atol=1e-12)


def test_status_table_generates_macros_enum_and_stop_reasons():
    for row in STATUS_TABLE:
        assert re.search(rf"#define MAGLEV_{row.macro} {row.code} ", HEADER), row.macro
        assert Status[row.macro] == row.code
        assert STOP_REASONS[row.code][0] == row.reason
        assert MANIFEST["status_codes"][f"MAGLEV_{row.macro}"]["value"] == row.code
    assert len(MANIFEST["status_codes"]) == len(STATUS_TABLE)
    # thresholds are printed into the texts from their constants, not typed there
    plant = default_plant()
    gap = plant.gap_threshold
    assert f"{gap.value:g}" in STOP_REASONS[Status.ERR_SINGULAR][1]
    assert f"{plant.p_threshold.value:g}" in STOP_REASONS[Status.ERR_LOW_GAIN][1]
    assert MANIFEST["thresholds"][f"MAGLEV_{gap.name}"] == gap.value


def _x_macro_rows(header: str, prefix: str = "MAGLEV_"):
    block = header.split(f"#define {prefix}FOR_EACH_FUNCTION(X)")[1].split("\n\n")[0]
    return [tuple(a.strip() for a in m.split(",")) for m in re.findall(r"X\(([^)]*)\)", block)]


def test_x_macro_is_the_manifest_function_list():
    rows = _x_macro_rows(HEADER)
    assert [r[0] for r in rows] == [f["name"][len("maglev_"):] for f in MANIFEST["functions"]]
    for row, f in zip(rows, MANIFEST["functions"]):
        n_args, n_out, kinds = int(row[1]), int(row[2]), row[3:]
        assert n_args == len(f["args"]) and n_out == len(f["outputs"])
        assert list(kinds[:n_args]) == f["args"] and set(kinds[n_args:]) <= {"none"}
        for k, inp in zip(f["args"], f["inputs"]):
            macro = re.search(rf"#define MAGLEV_LEN_{k} (\w+)", HEADER).group(1)
            assert re.search(rf"#define {macro} {inp['length']}\b", HEADER)
    assert re.search(rf"#define MAGLEV_NFUNCTIONS {len(rows)}\b", HEADER)


def test_nominal_defaults_are_admissible_for_every_function(lib):
    """Every function succeeds on the MAGLEV_DEFAULT_<kind> values of its arguments."""
    defaults = {}
    for k in MANIFEST["vectors"]:
        init = re.search(rf"#define MAGLEV_DEFAULT_{k} \{{(.*)\}}", HEADER).group(1)
        defaults[k] = [np.inf if v.strip().endswith("MAGLEV_NO_LIMIT") else float(v.strip("() "))
                       for v in init.split(",")]
    for f in MANIFEST["functions"]:
        short = f["name"][len("maglev_"):]
        out = lib.call(short, *[defaults[k] for k in f["args"]])  # raises on a nonzero status
        assert np.all(np.isfinite(out)), short


def test_controller_and_reference_ids_agree_everywhere():
    for i, (name, c) in enumerate(controllers().items()):
        assert controller_id(name) == i == MANIFEST["controllers"][i]["id"]
        assert MANIFEST["controllers"][i]["name"] == name == c.name
        assert re.search(rf"#define MAGLEV_CTRL_{name.upper()} {i}\b", SIM_HEADER)
    for i, name in enumerate(REFERENCES):
        assert reference_id(name) == i == MANIFEST["references"][i]["id"]
        assert re.search(rf"#define MAGLEV_REF_{name.upper()} {i}\b", SIM_HEADER)
    # the paper's controllers keep their C ids (a contract of maglev_simulate)
    assert controller_id("nested") == 0 and controller_id("sliding") == 1


def test_constraints_give_the_same_verdict_in_python_and_c(lib, rng):
    """Points straddling each declared constraint: Python's check and C's status agree."""
    gains_vec = controllers()["nested"].gains
    g = gains_vec.sample(rng, 400)
    # move half of the points to within 1e-11 (relative) of alpha K = 2 beta, both sides
    g[::2, 1] = 2 * g[::2, 2] / g[::2, 0] * (1 + rng.uniform(-1e-11, 1e-11, len(g[::2])))
    g[1::7, 3] *= -1  # some non-positive omega
    py_ok = gains_vec.admissible(g)
    assert 0 < py_ok.sum() < len(g)
    x = [0.4, 0.05, 5.4]
    ref = [0.4, 0.0, 0.0, 0.0]
    _, status = lib.batch("nested", x, ref, PlantParams().as_array(), g, check=False)
    assert np.array_equal(status == 2, ~py_ok) and set(np.unique(status)) <= {0, 2}
    bez = REFERENCES["bezier"].vector
    b = bez.sample(rng, 200)
    b[::3, 3] = b[::3, 2] - rng.uniform(0, 1, len(b[::3]))  # t_f <= t_i
    _, status = lib.batch("ref_bezier", [0.5], b, check=False)
    assert np.array_equal(status == 2, ~bez.admissible(b))
