"""Every bad sweep input is one line and exit 2, and leaves no file (issue 26).

A generated attack table over every field of a sweep definition (``--spec``), every axis
of :data:`maglev_sym.sweeps.AXIS_NAMES` and every kind of axis specification, the
``--vary`` syntax, the JSON sidecar read by ``--resume`` (each field again) and the
resumed run table (each column, CSV and Parquet): malformed JSON, wrong types,
non-finite and huge numbers.  Each must give exit status 2, a single line on stderr that
names the input (the field, the axis, the option or the file), and no file: the output
goes to a folder that does not exist yet, which must still not exist afterwards; a
resumed table and its sidecar must be left byte-identical.

The tests call :func:`maglev_sym.cli.main` in this process (an uncaught exception fails
the test: that is the "no traceback" check); the inputs named in the issue also run as
the program (its exit status, its stderr).

Kills: on 09bbb63, ``lin:0,1,inf`` and ``lin:0,1,1e30``, ``{"controller": 5}``,
``{"samples": Infinity}``, ``{"seed": 1e400}``, ``{"axes": [1, 2]}`` and a linspace of
n = 1e300 (in a spec or a resumed sidecar) were tracebacks with exit 1, and a Parquet
table whose status holds a null was resumed as status -9223372036854775808 (counted as
finished); each check's removal brings one of them back.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from maglev_sym import cli
from maglev_sym.controllers import controllers
from maglev_sym.references import REFERENCES
from maglev_sym.spec.status import STATUS_TABLE
from maglev_sym.sweeps import AXIS_NAMES, Sweep, run_sweep, values
from maglev_sym.sweeps.tables import parquet_available

#: a valid definition of two runs of 10 steps (each attack changes one field of it)
BASE = {"controller": "nested", "reference": "sine", "t_final": 0.01, "dt": 0.001,
        "samples": 1, "seed": 0, "tol": 0.001, "tail": None, "axes": {"x1_0": values(0.3, 0.4)}}


class Raw:
    """A JSON literal that ``json.dumps`` cannot write (``1e400``)."""

    def __init__(self, text):
        self.text = text

    def __repr__(self):
        return self.text


def _dumps(obj) -> str:
    """JSON text of ``obj``; a :class:`Raw` is written as its literal text."""
    raws = []

    def enc(o):
        if isinstance(o, Raw):
            raws.append(o.text)
            return f"__raw{len(raws) - 1}__"
        raise TypeError(type(o))

    text = json.dumps(obj, default=enc)
    for k, r in enumerate(raws):
        text = text.replace(f'"__raw{k}__"', r)
    return text


# ------------------------------------------------------------------ the attack values
WRONG = ["x", [1], {}, True, None, [[1]]]
NONFINITE = [math.nan, math.inf, -math.inf, Raw("1e400"), Raw("-1e400")]
BIG_INT = Raw("1" + "0" * 400)  # a JSON integer beyond the float range
HUGE = [1e300, -1e300, 10**30, BIG_INT]
#: per field of a definition: values that must be refused
FIELD_ATTACKS = {
    "controller": ["x", 5, None, [], [5], {}, True, ["nested", 5], ["nested", "nested"],
                   [["nested"]], Raw("1e400")],
    "reference": ["x", 5, None, [], [5], {}, True, ["sine", None], [["sine"]]],
    "t_final": WRONG + NONFINITE + HUGE + [0, -1],
    "dt": WRONG + NONFINITE + HUGE + [0, -1, 0.003],
    "tol": WRONG + NONFINITE + [0, -1],
    "samples": WRONG + NONFINITE + HUGE + [0, -1, 0.5, 2],  # 2: no random axis
    "seed": WRONG + NONFINITE + HUGE + [-1, 0.5, 2**64],
    "tail": [v for v in WRONG if v is not None] + NONFINITE + HUGE + [0, -1, 0.01],
    "axes": ["x", [1, 2], 5, True, None, [[1]], {"x4_0": 1}, {"": 1}, {"plant.": 1},
             {"gain.W": 1.0}, {"ref.x_i": 0.1}],
}
#: axis specifications that are refused for every axis
AXIS_ATTACKS = [
    "x", True, [], {}, [[1]], ["x"], [True], [math.nan], {"values": []},
    {"values": "x"}, {"values": [math.nan]}, {"values": 1}, {"linspace": [0, 1, 1e300]},
    {"linspace": [0, 1, Raw("1e400")]}, {"linspace": [0, 1, 1e30]}, {"linspace": [0, 1, -1]},
    {"linspace": [0, 1, 2.5]}, {"linspace": [0, math.nan, 3]}, {"linspace": [0, 1]},
    {"linspace": "x"}, {"linspace": [0, 1, True]}, {"linspace": [0, 1, None]},
    {"linspace": [0, 1, 10**30]}, {"geomspace": [-1, 1, 3]}, {"geomspace": [1, 2, 1e300]},
    {"uniform": [1, 0]}, {"uniform": [0, math.inf]}, {"uniform": [0, 1, 2]},
    {"uniform": ["a", 1]}, {"normal": [0, -1]}, {"normal": [0, Raw("1e400")]},
    {"normal": [math.nan, 1]}, {"bogus": [1]}, {"values": [1], "uniform": [0, 1]},
    math.nan, -math.inf, {"linspace": [0, 1, BIG_INT]}, {"values": [0, BIG_INT]},
    {"uniform": [0, BIG_INT]},
]
#: axis specifications refused except for u_max (None, inf: no limit)
NOT_U_MAX = [None, [None], math.inf, Raw("1e400"), BIG_INT, {"values": [math.inf]}]
#: --vary texts that are refused
VARY_ATTACKS = [
    "x1_0=lin:0,1,inf", "x1_0=lin:0,1,1e30", "x1_0=lin:0,1,1e300", "x1_0=lin:0,1,nan",
    "x1_0=lin:0,1,1e400", "x1_0=lin:nan,1,3", "x1_0=lin:0,inf,3", "x1_0=lin:0,1,2.5",
    "x1_0=lin:0,1,-3", "x1_0=geom:0,1,3", "x1_0=geom:1,2,1e300", "x1_0=uniform:0,inf",
    "x1_0=normal:0,nan", "x1_0=uniform:0,1,2", "x1_0=nan", "x1_0=inf", "x1_0=1e400",
    "x1_0=", "=1", "x1_0", "x1_0=list:", "x1_0=bogus:1", "x1_0=1,nan", "Ts=1e300",
    "Ts=lin:0,1e300,2", "u_max=0", "u_max=lin:0,1,3", "plant.m=-1", "x3_0=equilibrium:1",
]


def _id(v) -> str:
    r = repr(v)
    return r if len(r) <= 40 else r[:37] + "..."


def _holder(axis: str) -> dict:
    """A controller and a reference that have ``axis``."""
    group, _, name = axis.partition(".")
    c = next(c for c, ctl in controllers().items() if group != "gain" or name in ctl.gains.names)
    r = next(r for r, ref in REFERENCES.items() if group != "ref" or name in ref.vector.names)
    return {"controller": c, "reference": r}


def _axis_cases():
    """Every attack on the first axis of each kind (state, x3_0 with its 'equilibrium',
    plant, gain, reference, Ts, u_max) and, on every other axis, every 6th attack in
    turn (the axes share the parsing; each axis still meets several kinds of attack)."""
    firsts = {n for n in AXIS_NAMES if n in ("x1_0", "x3_0", "Ts", "u_max")}
    firsts |= {next(n for n in AXIS_NAMES if n.startswith(g)) for g in ("plant.", "gain.", "ref.")}
    for i, axis in enumerate(AXIS_NAMES):
        attacks = AXIS_ATTACKS + ([] if axis == "u_max" else NOT_U_MAX)
        for k, spec in enumerate(attacks):
            if axis in firsts or (i + k) % 6 == 0:
                yield axis, spec


AXIS_CASES = list(_axis_cases())
FIELD_CASES = [(f, v) for f, vs in FIELD_ATTACKS.items() for v in vs]


# ------------------------------------------------------------------ running and checking
def _files(root: Path) -> dict:
    return {p.relative_to(root): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()} \
        | {p.relative_to(root): None for p in root.rglob("*") if p.is_dir()}


def _refused(capsys, tmp_path: Path, argv: list, names, out: Path | None = None) -> str:
    """Run ``sweep argv``; check exit 2, one line naming one of ``names``, no file left
    or changed under ``tmp_path``; return the line."""
    out = out or tmp_path / "new" / "o.csv"
    before = _files(tmp_path)
    code = cli.main(["sweep", "--no-progress", "--out", str(out), *argv])
    out_text, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1 and "sweep: error: " in lines[0], err
    assert any(str(n) in lines[0] for n in names), f"{lines[0]!r} names none of {names}"
    assert _files(tmp_path) == before, "a file was left or changed"
    return lines[0]


def _spec(tmp_path: Path, obj, name="spec.json") -> Path:
    p = tmp_path / name
    p.write_text(obj if isinstance(obj, str) else _dumps(obj))
    return p


# ------------------------------------------------------------------ the issue's inputs
ISSUE_VARY = ["x1_0=lin:0,1,inf", "x1_0=lin:0,1,1e30"]
ISSUE_SPECS = [('{"controller": 5}', "controller"), ("null", "spec.json"),
               ('{"samples": Infinity}', "samples"), ('{"seed": 1e400}', "seed"),
               ('{"axes": [1, 2]}', "axes"),
               ('{"axes": {"x1_0": {"linspace": [0, 1, 1e300]}}}', "x1_0")]


@pytest.mark.parametrize("vary", ISSUE_VARY)
def test_the_issues_vary_inputs_exit_2(capsys, tmp_path, vary):
    """Were OverflowError tracebacks (int(inf); len() of 1e30 points), exit 1."""
    _refused(capsys, tmp_path, ["--vary", vary], ["x1_0"])


@pytest.mark.parametrize("text,name", ISSUE_SPECS)
def test_the_issues_spec_inputs_exit_2(capsys, tmp_path, text, name):
    """Were TypeError/OverflowError tracebacks with exit 1."""
    _refused(capsys, tmp_path, ["--spec", str(_spec(tmp_path, text))], [name])


@pytest.mark.parametrize("argv", [["--vary", ISSUE_VARY[0]], ["--spec", ISSUE_SPECS[-1][0]]])
def test_the_issues_inputs_exit_2_as_a_program(tmp_path, argv):
    """The program itself: exit status 2, one line, no traceback, no file."""
    if argv[0] == "--spec":
        argv = ["--spec", str(_spec(tmp_path, argv[1]))]
    before = sorted(tmp_path.iterdir())
    p = subprocess.run([sys.executable, "-m", "maglev_sym", "sweep", "--no-progress", "--out",
                        str(tmp_path / "new" / "o.csv"), *argv], capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "x1_0" in p.stderr
    assert sorted(tmp_path.iterdir()) == before


# ------------------------------------------------------------------ the generated table
@pytest.mark.parametrize("field,value", FIELD_CASES,
                         ids=[f"{f}={_id(v)}" for f, v in FIELD_CASES])
def test_a_bad_field_of_a_spec_exits_2(capsys, tmp_path, field, value):
    """Every field of a definition, every wrong type, non-finite and huge number."""
    spec = _spec(tmp_path, dict(BASE, **{field: value}))
    names = [field] if field != "axes" or not isinstance(value, dict) else list(value) + ["axis"]
    _refused(capsys, tmp_path, ["--spec", str(spec)], names)


@pytest.mark.parametrize("axis,spec", AXIS_CASES, ids=[f"{a}={_id(s)}" for a, s in AXIS_CASES])
def test_a_bad_axis_specification_exits_2(capsys, tmp_path, axis, spec):
    """Every axis, every malformed kind, argument count, type, non-finite and huge number."""
    d = dict(BASE, **_holder(axis), axes={axis: spec})
    _refused(capsys, tmp_path, ["--spec", str(_spec(tmp_path, d))], [axis])


@pytest.mark.parametrize("vary", VARY_ATTACKS)
def test_a_bad_vary_exits_2(capsys, tmp_path, vary):
    name = vary.partition("=")[0] or "--vary"
    _refused(capsys, tmp_path, ["--vary", vary, "--t-final", "0.01"], [name, "--vary"])


@pytest.mark.parametrize("text", [
    "", "{", '{"samples": }', "[1, 2", "NaN", "null", "5", '"x"', "[]", "true",
    '{"sweep": null}', '{"sweep": 5}', '{"controller": "nested",}', "\ufeff{}",
    b"\xff\xfe{".decode("latin-1")])
def test_a_malformed_spec_file_exits_2_naming_it(capsys, tmp_path, text):
    """Malformed JSON, a non-object, a sidecar without a definition, bytes not UTF-8."""
    spec = tmp_path / "spec.json"
    spec.write_bytes(text.encode("latin-1") if text.startswith("\xff") else text.encode())
    _refused(capsys, tmp_path, ["--spec", str(spec)], [str(spec)])


def test_a_spec_folder_or_missing_spec_exits_2(capsys, tmp_path):
    _refused(capsys, tmp_path, ["--spec", str(tmp_path)], [str(tmp_path)])
    _refused(capsys, tmp_path, ["--spec", str(tmp_path / "no.json")], ["no.json"])


# ------------------------------------------------------------------ resume: sidecar and table
@pytest.fixture(scope="module")
def finished():
    """A finished output of BASE: (table text, sidecar text)."""
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        res = run_sweep(Sweep.from_dict(BASE), workers=1, progress=False)
        t, j = res.write(Path(tmp) / "o.csv")
        return t.read_bytes(), j.read_bytes()


def _output(tmp_path: Path, finished, table=None, sidecar=None, suffix=".csv") -> tuple:
    """The finished output in ``tmp_path`` (table, sidecar and the clean spec), optionally
    with a replaced table or sidecar text."""
    out = tmp_path / f"o{suffix}"
    if suffix == ".csv":
        out.write_bytes(finished[0] if table is None else table)
    js = out.with_suffix(".json")
    js.write_bytes(finished[1] if sidecar is None else sidecar)
    spec = _spec(tmp_path, BASE, "clean.json")
    return out, js, spec


RESUME_FIELDS = [(f, v) for f, vs in FIELD_ATTACKS.items() for v in vs[:4] + vs[-3:]]


@pytest.mark.parametrize("field,value", RESUME_FIELDS,
                         ids=[f"{f}={_id(v)}" for f, v in RESUME_FIELDS])
def test_a_bad_field_of_a_resumed_sidecar_exits_2(capsys, tmp_path, finished, field, value):
    """The stored definition is read like a spec: a bad field (a linspace of 1e300 points,
    an infinite seed...) was an OverflowError traceback, not refused."""
    meta = json.loads(finished[1])
    meta["sweep"][field] = value
    out, js, spec = _output(tmp_path, finished, sidecar=_dumps(meta).encode())
    _refused(capsys, tmp_path, ["--spec", str(spec), "--resume"], [str(js)], out=out)


#: a seventh of the axis attacks, and the issue's linspace of 1e300 points
RESUME_AXES = AXIS_CASES[::7] + [("x1_0", {"linspace": [0, 1, 1e300]})]


@pytest.mark.parametrize("axis,spec", RESUME_AXES, ids=[f"{a}={_id(s)}" for a, s in RESUME_AXES])
def test_a_bad_axis_of_a_resumed_sidecar_exits_2(capsys, tmp_path, finished, axis, spec):
    """A linspace of 1e300 points in the stored definition was an OverflowError traceback."""
    meta = json.loads(finished[1])
    meta["sweep"]["axes"] = {axis: spec}
    out, js, clean = _output(tmp_path, finished, sidecar=_dumps(meta).encode())
    _refused(capsys, tmp_path, ["--spec", str(clean), "--resume"], [str(js)], out=out)


@pytest.mark.parametrize("text", ["", "{", "null", "[]", '{"sweep": null}', '{"sweep": 5}',
                                  '{"sweep": {"axes": [1, 2]}}', "NaN"])
def test_a_malformed_resumed_sidecar_exits_2(capsys, tmp_path, finished, text):
    out, js, spec = _output(tmp_path, finished, sidecar=text.encode())
    _refused(capsys, tmp_path, ["--spec", str(spec), "--resume"], [str(js)], out=out)


def _cell(table: bytes, column: str, text: str, row: int = 0) -> bytes:
    lines = table.decode().splitlines()
    header = lines[0].split(",")
    cells = lines[1 + row].split(",")
    cells[header.index(column)] = text
    lines[1 + row] = ",".join(cells)
    return ("\n".join(lines) + "\n").encode()


#: bad cells of each kind of column: not a value of its type (or an extra field)
INT_CELLS = ["", "x", "1.5", "1e400", "99999999999999999999999", "nan"]
FLOAT_CELLS = ["", "x", "1,2"]


def _table_cases():
    """(column, cell text) for every column of BASE's output table."""
    from maglev_sym.sweeps.definition import INT_COLUMNS, STRING_COLUMNS

    header = list(run_sweep(Sweep.from_dict(BASE), workers=1, progress=False).table)
    for c in header:
        if c in INT_COLUMNS:
            cells = INT_CELLS
        elif c in STRING_COLUMNS:  # stop_reason, outcome: recomputed from the status
            cells = ["a,b"] + (["", "x"] if c in ("controller", "reference") else [])
        else:
            cells = FLOAT_CELLS
        for text in cells:
            yield c, text
    # not a status code (the table's next free code, and negatives)
    for text in ("-2", str(len(STATUS_TABLE)), "-9223372036854775808"):
        yield "status", text


TABLE_CASES = list(_table_cases())


@pytest.mark.parametrize("column,text", TABLE_CASES, ids=[f"{c}={t!r}" for c, t in TABLE_CASES])
def test_a_bad_cell_of_a_resumed_csv_table_exits_2(capsys, tmp_path, finished, column, text):
    """A cell that is not a value of its column (an int of 10^23 was an OverflowError
    traceback), or a status that is no stop reason, is refused naming the table."""
    out, js, spec = _output(tmp_path, finished, table=_cell(finished[0], column, text))
    line = _refused(capsys, tmp_path, ["--spec", str(spec), "--resume"], [str(out)], out=out)
    assert column in line or "fields" in line, line


def test_a_resumed_table_not_utf8_or_empty_exits_2(capsys, tmp_path, finished):
    for data in (b"", b"\xff\xfe\n", finished[0].split(b"\n")[0] + b"\n", b"run\n0\n"):
        out, js, spec = _output(tmp_path, finished, table=data)
        _refused(capsys, tmp_path, ["--spec", str(spec), "--resume"], [str(out)], out=out)


@pytest.mark.skipif(not parquet_available(), reason="needs pyarrow")
@pytest.mark.parametrize("column", ["status", "run", "final_error", "controller", "x1_0"])
def test_a_null_in_a_resumed_parquet_table_is_refused(capsys, tmp_path, finished, column):
    """A null status was read as -9223372036854775808 (an int64 cast of NaN) and the row
    counted as finished: the resumed table was silently wrong.  Kills reading a null of
    any column as a value."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    from maglev_sym.sweeps import read_csv

    t = read_csv(_output(tmp_path, finished)[0])
    (tmp_path / "o.csv").unlink()
    cols = {c: pa.array([None if (c == column and i == 0) else v
                         for i, v in enumerate(a.tolist())]) for c, a in t.items()}
    out = tmp_path / "o.parquet"
    pq.write_table(pa.table(cols), out)
    meta = json.loads(finished[1])
    (tmp_path / "o.json").write_text(json.dumps(meta))
    line = _refused(capsys, tmp_path, ["--spec", str(tmp_path / "clean.json"), "--resume"],
                    [str(out)], out=out)
    assert column in line and "null" in line, line
