"""The disk cache of :func:`maglev_sym.runtime.casadi_functions.casadi_function`.

Every test uses its own cache folder ($MAGLEV_SYM_BUILD_DIR) and an empty in-process memo,
and counts the calls of the translator (``build_casadi_function``, the slow SymPy ->
CasADi step), so "loaded from the cache" means "built without translating".  Expected
values come from the generated C (``lib.call``).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from types import SimpleNamespace

import numpy as np
import pytest

from maglev_sym.runtime import casadi_functions as cf
from maglev_sym.runtime.cache_trust import UntrustedCacheError, record_path
from maglev_sym.runtime.parameters import PlantParams

ca = pytest.importorskip("casadi")

X, U = [0.4, 0.1, 5.4], [20.0]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """An empty cache folder and memo; ``cache.calls``: the translator's calls so far."""
    d = tmp_path / "cache"
    monkeypatch.setenv("MAGLEV_SYM_BUILD_DIR", str(d))
    monkeypatch.setattr(cf, "_LOADED", {})
    calls = []
    real = cf.build_casadi_function

    def counting(spec):
        calls.append(spec.name)
        return real(spec)

    monkeypatch.setattr(cf, "build_casadi_function", counting)
    return SimpleNamespace(dir=d, calls=calls)


def _rhs(f):
    return np.asarray(f(X, U, PlantParams().as_array())).ravel()


def _file(name="plant_rhs", split=False):
    return cf.cache_key(name, split=split)["library"]


def test_built_once_then_loaded_in_a_new_process(cache, lib):
    """The first call writes the file and its record; a second process (the translator and
    the derivation replaced by functions that fail) loads it and computes the C's values.

    Kills: a cache that is not read, a key that differs between processes (an id, a time),
    a file written but not recorded.
    """
    f = cf.casadi_function("plant_rhs")
    assert cache.calls == ["plant_rhs"]
    path = cache.dir / _file()
    record = json.loads(record_path(path).read_text())
    assert record["library"] == path.name and record["size"] == path.stat().st_size
    script = textwrap.dedent(f"""
        import numpy as np
        from maglev_sym.runtime import casadi_functions as cf
        from maglev_sym.runtime.parameters import PlantParams

        def boom(*a, **k):
            raise AssertionError("translated again")

        cf.build_casadi_function = cf.function_specs = boom
        f = cf.casadi_function("plant_rhs")
        print(f.name_out(), repr(np.asarray(f({X}, {U}, PlantParams().as_array())).ravel().tolist()))
    """)
    env = dict(os.environ, MAGLEV_SYM_BUILD_DIR=str(cache.dir))
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env=env, cwd=os.getcwd(), timeout=600)
    assert proc.returncode == 0, proc.stderr
    want = lib.call("plant_rhs", X, U, PlantParams().as_array())
    assert proc.stdout.split("]", 1)[0] == "['xdot'"
    np.testing.assert_array_equal(eval(proc.stdout.split("] ", 1)[1]), want)
    np.testing.assert_array_equal(_rhs(f), want)


def test_memoised_in_the_process(cache):
    """Kills: a memo that is not consulted (the file is read and deserialized each time)."""
    f = cf.casadi_function("nested")
    (cache.dir / _file("nested")).write_bytes(b"not read again")
    assert cf.casadi_function("nested") is f and cache.calls == ["nested"]


@pytest.mark.parametrize("damage", ["garbage", "truncated", "another function"])
def test_a_damaged_file_is_rebuilt_not_loaded(cache, lib, monkeypatch, damage):
    """The file is replaced by garbage, cut short, or by a valid serialized function that
    computes something else (2 * x): each is refused by its recorded SHA-256, translated
    again and rewritten.

    Kills: loading a cache file without checking its hash against the record.
    """
    cf.casadi_function("plant_rhs")
    path = cache.dir / _file()
    x, u, p = ca.SX.sym("x", 3), ca.SX.sym("u"), ca.SX.sym("plant", 8)
    other = ca.Function("maglev_plant_rhs", [x, u, p], [2 * x], ["x", "u", "plant"], ["xdot"])
    data = {"garbage": b"x" * path.stat().st_size, "truncated": path.read_bytes()[:-40],
            "another function": other.serialize().encode()}[damage]
    path.write_bytes(data)
    monkeypatch.setattr(cf, "_LOADED", {})
    f = cf.casadi_function("plant_rhs")
    assert cache.calls == ["plant_rhs", "plant_rhs"]
    np.testing.assert_array_equal(_rhs(f), lib.call("plant_rhs", X, U,
                                                    PlantParams().as_array()))
    monkeypatch.setattr(cf, "_LOADED", {})
    cf.casadi_function("plant_rhs")  # the rewritten file is good again
    assert cache.calls == ["plant_rhs", "plant_rhs"]


def test_a_record_for_other_sources_is_rebuilt(cache, monkeypatch):
    """Kills: a record whose key fields (here the package sources' hash) are not compared."""
    cf.casadi_function("ref_sine")
    rec = record_path(cache.dir / _file("ref_sine"))
    record = json.loads(rec.read_text())
    rec.write_text(json.dumps(dict(record, sources_sha256="0" * 64)))
    monkeypatch.setattr(cf, "_LOADED", {})
    cf.casadi_function("ref_sine")
    assert cache.calls == ["ref_sine", "ref_sine"]


def test_the_key_separates_what_the_function_is_built_from(cache, monkeypatch):
    """Function, layout and plant each give their own file; the package sources are in it.

    Kills: a key without the layout (split=True would load the column layout), the plant,
    or the sources.
    """
    names = {cf.cache_key(n, plant=p, split=s)["library"]
             for n in ("plant_rhs", "flat_map") for p in ("beam_balance", "levitated_ball")
             for s in (False, True)}
    assert len(names) == 8
    before = cf.cache_key("plant_rhs")
    monkeypatch.setattr(cf, "_package_digest", lambda: "f" * 64)
    assert cf.cache_key("plant_rhs")["library"] != before["library"]
    assert cf.casadi_function("plant_rhs", split=True).n_out() == 3
    assert cf.casadi_function("plant_rhs").n_out() == 1


def test_an_untrusted_folder_is_refused(cache):
    """A cache folder others can write is refused, as for the libraries (ValueError).

    Kills: a cache that does not reuse the build cache's trust checks.
    """
    cache.dir.mkdir(mode=0o700)
    os.chmod(cache.dir, 0o777)
    with pytest.raises(UntrustedCacheError, match="writable by group and others"):
        cf.casadi_function("plant_rhs")
    assert cache.calls == [] and not (cache.dir / _file()).exists()


def test_cache_false_neither_reads_nor_writes(cache):
    f = cf.casadi_function("plant_rhs", cache=False)
    assert f.n_out() == 1 and cache.calls == ["plant_rhs"]
    assert not cache.dir.exists() or not any(cache.dir.glob("casadi-*"))


def test_an_unknown_name_writes_nothing(cache):
    with pytest.raises(ValueError, match="no generated function 'nope'"):
        cf.casadi_function("nope")
    assert not cache.dir.exists() or not any(cache.dir.glob("casadi-*"))
