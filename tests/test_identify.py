"""Identification from rig data (maglev_sym/analysis/identify*.py, ``maglev-sym identify``).

* Coverage (the issue's target): for every registered plant, 20 seeded trials of 10 s of
  simulated rig data (hidden parameters U(+-10 %), one-LSB noise, 12-bit ADC): the
  hidden values lie in the simultaneous 95 % intervals in at least 19 of 20, and the
  normalised errors have an RMS near 1 (kills intervals too wide or too narrow: a
  missing sqrt, a sigma not scaled by the residuals, a doubled covariance).
* Every sign of every parameter term of every plant's vector field flipped: the fit of
  the mutant refuses the record or reports a misfit (kills a fit that absorbs any
  model into its parameters, and a misfit measure that cannot fail).
* Identifiability is derived from the declared vector field (the combinations rebuild
  f; parameters that enter only together are refused; the default set is identifiable).
* The command: a round trip through a CSV (the sets written, read back, usable by
  ``simulate`` and by the sweeps), and every bad record one line, exit 2, no file.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import sympy as sp

from maglev_sym import cli
from maglev_sym.analysis import identify_model as M
from maglev_sym.analysis.identify import check_record, identify
from maglev_sym.analysis.identify_data import (
    coverage,
    hidden_params,
    read_parameter_set,
    record_csv,
    rig_record,
)
from maglev_sym.plants import default_plant, plants

PLANTS = list(plants().values())
TRIALS = 20


def _truth(hidden, fit) -> dict:
    return {n: float(getattr(hidden, n)) for n in fit}


@pytest.mark.parametrize("plant", PLANTS, ids=[p.name for p in PLANTS])
def test_hidden_parameters_lie_in_the_95_percent_intervals_in_19_of_20_trials(plant):
    """The issue's target, per plant.  Kills: intervals too narrow (coverage), too wide
    (the RMS of the normalised errors (ln p_hat - ln p) / sigma would fall well below 1:
    3 sigma of its spread over 20 x k draws is about 0.35; the marginal intervals must
    hold in 80 % of the parameter-trials), and a model that does not fit (misfit)."""
    c = coverage(plant, TRIALS)
    assert c["covered"] >= 19, c
    assert 0.65 < c["z_rms"]["all"] < 1.35, c
    assert c["marginal"] >= 0.8 * c["parameter_trials"] and c["misfit"] < 1.2, c


def _flipped(plant, row, term):
    f = plant.vector_field()

    def vector_field():
        g = f.copy()
        g[row] = sp.expand(g[row]) - 2 * term
        return g
    return dataclasses.replace(plant, vector_field=vector_field)


@pytest.fixture(scope="module")
def short_records():
    """3 s of rig data per plant (seed 7)."""
    out = {}
    for plant in PLANTS:
        hidden = hidden_params(plant, 7)
        out[plant.name] = (hidden, *rig_record(plant, hidden, 7, t_final=3.0)[:3])
    return out


def test_every_flipped_sign_of_the_model_is_detected(short_records):
    """Each parameter term c(p) b(x, u) of each row of f replaced by -c b, in turn: the
    fit refuses the record (ValueError) or its residuals are well above the data's own
    noise (misfit > 1.5, where the true model gives 1.00 +- 0.02).  Kills: a fit that
    absorbs a sign error into its parameters unnoticed, a misfit measure that compares
    the residuals with themselves.  The true model passes the same check on the same
    records (so the check can pass)."""
    for plant in PLANTS:
        hidden, t, u, y = short_records[plant.name]
        res = identify(t, u, y, plant)
        assert max(res.misfit.values()) < 1.1 and res.covers(_truth(hidden, res.fit))
        for row, basis, coeff in M.combinations(plant):
            mutant = _flipped(plant, row, coeff * basis)
            try:
                bad = identify(t, u, y, mutant, fit=res.fit)
            except ValueError:
                continue
            assert max(bad.misfit.values()) > 1.5, (plant.name, row, coeff, bad.misfit)


@pytest.mark.parametrize("plant", PLANTS, ids=[p.name for p in PLANTS])
def test_identifiability_comes_from_the_declared_vector_field(plant):
    """The combinations rebuild f (kills a dropped or regrouped term), their exponents are
    integers (monomials), the default set is identifiable and contains a parameter of
    every combination it can (kills a default that leaves a combination unfitted), and
    two parameters whose exponent columns are proportional (they enter only together,
    as Ce and l in Ce/(J l^2)) are refused together and accepted apart."""
    f = plant.vector_field()
    params = set(plant.params.symbols)
    rebuilt = sp.zeros(plant.n, 1)
    for row, basis, coeff in M.combinations(plant):
        rebuilt[row] += coeff * basis
    for i in range(plant.n):
        rest = sp.expand(f[i] - rebuilt[i])
        assert not (rest.free_symbols & params), (i, rest)
    E = M.exponent_matrix(plant)
    assert np.array_equal(E, np.round(E)) and E.shape[0] == len(M.combinations(plant))
    fit = M.default_fit(plant)
    assert M.checked_fit(plant, fit) == fit
    names = plant.params.names
    cols = [names.index(n) for n in fit]
    assert np.linalg.matrix_rank(E[:, cols]) == len(fit)
    pairs = [(a, b) for a in range(len(names)) for b in range(a + 1, len(names))
             if E[:, a].any() and E[:, b].any()
             and np.linalg.matrix_rank(E[:, [a, b]]) == 1]
    assert pairs, "every plant here has parameters that enter only together"
    for a, b in pairs:
        with pytest.raises(ValueError, match="not separately identifiable"):
            M.checked_fit(plant, (names[a], names[b]))
        assert M.checked_fit(plant, (names[a],)) == (names[a],)
    with pytest.raises(ValueError, match="distinct names"):
        M.checked_fit(plant, ("no_such_parameter",))


@pytest.mark.parametrize("kind", ["shape", "few", "nan", "order", "uneven", "confidence"])
def test_bad_records_raise_value_error_saying_what(kind):
    """Kills a fit that runs on a record it cannot use (and fails later, or not at all)."""
    plant = default_plant()
    t = np.arange(200) * 1e-3
    u, y = np.ones(200), np.column_stack([np.full(200, 0.4), np.full(200, 5.0)])
    kw, match = {}, {"shape": "shapes", "few": "too few", "nan": "not finite",
                     "order": "does not increase", "uneven": "uniformly",
                     "confidence": "confidence"}[kind]
    if kind == "shape":
        y = y[:, :1]
    elif kind == "few":
        t, u, y = t[:20], u[:20], y[:20]
    elif kind == "nan":
        y[50, 1] = np.nan
    elif kind == "order":
        t[60] = t[58]
    elif kind == "uneven":
        t[100:] += 3e-4
    else:
        kw = {"confidence": 1.0}
    with pytest.raises(ValueError, match=match):
        if kind == "confidence":
            identify(t, u, y, plant, **kw)
        check_record(t, u, y, plant)


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    """A 10 s rig record per plant as CSV (seed 3), with its hidden parameters."""
    folder = tmp_path_factory.mktemp("records")
    out = {}
    for plant in PLANTS:
        hidden = hidden_params(plant, 3)
        t, u, y, _ = rig_record(plant, hidden, 3)
        path = folder / f"{plant.name}.csv"
        path.write_text(record_csv(plant, t, u, y))
        out[plant.name] = (path, hidden)
    return out


@pytest.mark.parametrize("plant", PLANTS, ids=[p.name for p in PLANTS])
def test_command_round_trip(plant, records, tmp_path, capsys):
    """``maglev-sym identify`` on a CSV: exit 0, the parameter set read back is the
    plant's dataclass with the printed estimates, the uncertainty set's simultaneous
    box holds the hidden values and its covariance is symmetric positive definite, and
    simulate runs with the set as the controller's model.  For the default plant the
    sweep definition is one the sweeps accept, drawing inside the box.  Kills: sets
    written from the declared values, a box not the one tested, a sweep axis relative to
    the estimate instead of the declared values."""
    from maglev_sym import simulate
    from maglev_sym.sweeps import Sweep
    from maglev_sym.sweeps.expand import expand

    path, hidden = records[plant.name]
    params, unc, sw = tmp_path / "p.json", tmp_path / "u.json", tmp_path / "s.json"
    argv = ["identify", str(path), "--plant", plant.name, "--params", str(params),
            "--uncertainty", str(unc)]
    if plant is default_plant():
        argv += ["--sweep-spec", str(sw)]
    assert cli.main(argv) == 0
    out = capsys.readouterr().out
    p = read_parameter_set(params)
    d = json.loads(unc.read_text())
    fit = d["fitted"]
    assert set(fit) == set(M.default_fit(plant)) and d["plant"] == plant.name
    for n in fit:
        lo, hi = d["simultaneous"][n]
        assert lo <= getattr(hidden, n) <= hi and lo <= getattr(p, n) <= hi
        assert getattr(p, n) == d["estimate"][n] and f"{getattr(p, n):.6g}" in out
        assert d["marginal"][n][0] > lo and d["marginal"][n][1] < hi
    for n, v in d["held"].items():
        assert getattr(p, n) == v == dict(zip(plant.params.names, plant.params.defaults))[n]
    cov = np.array(d["covariance_log"])
    assert np.allclose(cov, cov.T) and np.linalg.eigvalsh(cov).min() > 0
    r = simulate("lqi", "sine", t_final=0.2, plant=plant, params=hidden, controller_params=p)
    assert r.completed
    if plant is default_plant():
        spec = json.loads(sw.read_text())
        rows = expand(Sweep(t_final=0.01, **spec))
        declared = dict(zip(plant.params.names, plant.params.defaults))
        for n in fit:
            values = declared[n] * (1 + np.asarray(rows[f"plant.{n}"]))
            lo, hi = d["simultaneous"][n]
            assert len(values) == spec["samples"] and lo <= values.min() <= values.max() <= hi


BAD = {
    "missing column": "t,u,x1\n" + "0,1,0.4\n" * 60,
    "not a number": "t,u,x1,x3\n0,1,0.4,abc\n",
    "nan": "t,u,x1,x3\n" + "".join(f"{k * 1e-3},1,0.4,{'nan' if k == 30 else 5}\n"
                                   for k in range(60)),
    "too few rows": "t,u,x1,x3\n" + "".join(f"{k * 1e-3},1,0.4,5\n" for k in range(10)),
    "non-monotonic t": "t,u,x1,x3\n" + "".join(f"{(k if k != 30 else 5) * 1e-3},1,0.4,5\n"
                                               for k in range(60)),
    "short row": "t,u,x1,x3\n0,1,0.4\n",
    "empty": "",
}


@pytest.mark.parametrize("case", [*BAD, "not UTF-8", "missing file", "no DATA",
                                  "not identifiable", "sweep of another plant"])
def test_a_bad_record_is_one_line_exit_2_and_no_file(case, tmp_path, monkeypatch, capsys):
    """Kills a traceback, a usage block, a zero exit, or a set written before the record
    was refused."""
    monkeypatch.chdir(tmp_path)
    data = tmp_path / "rec.csv"
    if case in BAD:
        data.write_text(BAD[case])
    elif case == "not UTF-8":
        data.write_bytes(b"t,u,x1,x3\n\xff\xfe\n")
    argv = ["identify", str(data)] if case not in ("missing file", "no DATA") else \
        ["identify"] + ([str(tmp_path / "nope.csv")] if case == "missing file" else [])
    if case == "not identifiable":
        data.write_text(BAD["nan"])
        argv += ["--fit", "Ce", "l"]
    if case == "sweep of another plant":
        data.write_text(BAD["nan"])
        other = next(p for p in PLANTS if p is not default_plant())
        argv += ["--plant", other.name, "--sweep-spec", "s.json"]
    before = sorted(tmp_path.iterdir())
    assert cli.main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and len(err.strip().splitlines()) == 1, err
    assert "identify: error:" in err and "Traceback" not in err
    assert sorted(tmp_path.iterdir()) == before
