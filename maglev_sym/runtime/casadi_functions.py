"""The derivation of a generated function as a ``casadi.Function``, cached on disk.

:func:`casadi_function` translates the SymPy expressions that the C kernels are printed
from into CasADi SX (:func:`maglev_sym.codegen.sympy_to_casadi.build_casadi_function`:
seconds, because the derivation runs first).  The result is serialized with CasADi's own
format into the build cache (:func:`maglev_sym.runtime.build.cache_dir`), so that a later
process loads it in milliseconds.  The cache file is trusted the way a cached library is
(:mod:`maglev_sym.runtime.cache_trust`): a folder or file another user could write is
refused, the file is written atomically, and its SHA-256 is recorded beside it and checked
before it is loaded; a damaged or foreign file is rebuilt, never loaded.

The file's name and record hold a hash of everything the function is built from: the
package's version and Python sources, the plant (name, prefix, and the source of its
module when it is declared outside the package), the function's name, the output layout
and the CasADi version.
"""

from __future__ import annotations

import hashlib
import re
import sys
import warnings
from functools import cache
from pathlib import Path

import casadi as ca

from ..codegen.functions import function_specs
from ..codegen.sympy_to_casadi import build_casadi_function
from ..files.atomic_io import atomic_writer
from ..plants import get_plant
from ..spec.version import __version__
from . import build, resources

__all__ = ["casadi_function", "vector_output_name", "cache_key"]

#: this process's functions: cache key -> casadi.Function
_LOADED: dict = {}


def vector_output_name(names: list[str], inputs: list[str]) -> str:
    """The name of the one column output that holds the declared outputs ``names``.

    One output: its own name (``u``).  Names that are one stem and consecutive indices from
    0 or 1 (``xdot1, xdot2, xdot3``; ``d0 ... d3``): the stem (``xdot``, ``d``).  Else, or
    if that name is an input's: ``out`` (the C API's output argument).
    """
    if len(names) == 1:
        stem = names[0]
    else:
        parts = [re.fullmatch(r"(.*?[^\d])(\d+)", n) for n in names]
        stem = "out"
        if all(parts) and len({m.group(1) for m in parts}) == 1:
            idx = [int(m.group(2)) for m in parts]
            if idx[0] in (0, 1) and idx == list(range(idx[0], idx[0] + len(idx))):
                stem = parts[0].group(1)
    return "out" if stem in inputs else stem


@cache
def _package_digest() -> str:
    """SHA-256 of the package's Python sources (relative path and content of each)."""
    h = hashlib.sha256()
    for path in sorted(resources.PACKAGE_DIR.rglob("*.py")):
        h.update(path.relative_to(resources.PACKAGE_DIR).as_posix().encode() + b"\0")
        h.update(hashlib.sha256(path.read_bytes()).digest())
    return h.hexdigest()


def _plant_digest(plant) -> str:
    """SHA-256 of the source of the module that declares ``plant``, if it is outside the
    package (the package's own sources are in :func:`_package_digest`); else ``""``."""
    module = sys.modules.get(getattr(plant.vector_field, "__module__", ""), None)
    source = getattr(module, "__file__", None)
    if not source or resources.PACKAGE_DIR in Path(source).resolve().parents:
        return ""
    return hashlib.sha256(Path(source).read_bytes()).hexdigest()


def cache_key(name: str, plant=None, split: bool = False) -> dict:
    """The fields that identify a cached CasADi function (its record holds them).

    Parameters
    ----------
    name : str
        A generated function without the plant prefix.
    plant : str or Plant, optional
    split : bool
        The output layout (see :func:`casadi_function`).

    Returns
    -------
    dict
        ``library`` (the cache file's name, which holds a hash of the other fields),
        ``function``, ``plant``, ``prefix``, ``split``, ``maglev_sym`` (version),
        ``sources_sha256`` (the package's Python sources), ``plant_sha256`` and
        ``casadi`` (version).
    """
    p = get_plant(plant)
    key = {"function": name, "plant": p.name, "prefix": p.prefix, "split": bool(split),
           "maglev_sym": __version__, "sources_sha256": _package_digest(),
           "plant_sha256": _plant_digest(p), "casadi": ca.__version__}
    digest = hashlib.sha256(repr(sorted(key.items())).encode()).hexdigest()[:20]
    layout = "-split" if split else ""
    return dict(key, library=f"casadi-{p.prefix}{name}{layout}-{digest}.casadi")


def _translate(name: str, plant, split: bool):
    """Build the function from the derivation (the slow step)."""
    specs = {s.name: s for s in function_specs(plant)}
    if name not in specs:
        raise ValueError(f"no generated function {name!r} for plant {plant.name!r}; "
                         f"choose one of {list(specs)}")
    spec = specs[name]
    kinds = spec.arg_kinds()
    in_names = [k.name for k in kinds]
    full = build_casadi_function(spec)
    inputs = [ca.SX.sym(k.name, len(k)) for k in kinds]
    out = full(*inputs)
    names = [n for n, _ in spec.outputs]
    if split:
        return ca.Function(f"{plant.prefix}{name}", inputs, [out[i] for i in range(spec.n_out)],
                           in_names, names)
    return ca.Function(f"{plant.prefix}{name}", inputs, [out[:spec.n_out]], in_names,
                       [vector_output_name(names, in_names)])


def _write(function, path: Path) -> str:
    """Write ``function`` serialized to ``path`` atomically; return the bytes' SHA-256."""
    data = function.serialize().encode("ascii")
    with atomic_writer(path, "wb", file_mode=0o644) as fh:
        fh.write(data)
    return hashlib.sha256(data).hexdigest()


def _from_cache(key: dict, name: str, plant, split: bool, force: bool):
    """The function from the cache file (rebuilt and rewritten if missing or damaged)."""
    built = []

    def write(path: Path) -> str:
        built.append(_translate(name, plant, split))
        return _write(built[0], path)

    path, _ = build.cached_file(key["library"], key, force, write)
    if built:
        return built[0]
    try:
        return ca.Function.deserialize(path.read_bytes().decode("ascii"))
    except (RuntimeError, UnicodeDecodeError):  # recorded, but not readable by this CasADi
        if force:
            raise
        return _from_cache(key, name, plant, split, force=True)


def casadi_function(name: str, plant=None, *, split: bool = False, cache: bool = True):
    """The derivation of generated function ``name`` as a ``casadi.Function`` (SX).

    The expressions are the ones the C kernels are printed from
    (:func:`maglev_sym.codegen.sympy_to_casadi.build_casadi_function`); the C wrapper's
    checks are *not* applied, so at a singular point the function returns inf or NaN where
    the C API returns a status.  The built function is cached on disk (see the module's
    documentation) and in the process.

    Parameters
    ----------
    name : str
        A generated function without the plant prefix: ``"plant_rhs"``, ``"nested"``,
        ``"ref_sine"``, ``"flat_inverse"``... (``load_library().functions`` lists them).
    plant : str or Plant, optional
        A registered plant (default: the beam balance).
    split : bool
        False (default): one dense column output holding the declared outputs in the
        manifest's order (what the C API writes to ``out``), so that the function composes
        (``x + dt * f(x, u, p)``); it is named by :func:`vector_output_name` (``xdot`` for
        ``plant_rhs``, ``u`` for a controller, ``d`` for a reference, ``out`` for a mixed
        list).  True: one scalar output per declared output, named as in the manifest
        (``xdot1``, ``xdot2``, ``xdot3``), the layout before this option existed, and
        that of the library's ``casadi.external`` ABI.  A function with one declared output
        (the controllers) is the same either way.
    cache : bool
        False: translate again and neither read nor write the disk cache.

    Returns
    -------
    casadi.Function
        Named ``<prefix><name>`` (``maglev_nested``); one dense column input per C
        argument, named as in the C API (``x``, ``ref``, ``plant``, ``gains``...).  The
        wrapper's auxiliary values (``gap``, ``p``, ``Wm``) are dropped.

    Raises
    ------
    ValueError
        If ``name`` is not a generated function of the plant, or the cache folder could
        have been written by another user (``UntrustedCacheError``).
    """
    p = get_plant(plant)
    if not cache:
        return _translate(name, p, split)
    key = cache_key(name, p, split)
    hit = _LOADED.get(key["library"])
    if hit is None:
        try:
            hit = _from_cache(key, name, p, split, force=False)
        except OSError as err:  # e.g. a full disk: the function, without the cache
            warnings.warn(f"maglev_sym: the CasADi function cache could not be written "
                          f"({err}); building {name!r} without it", RuntimeWarning,
                          stacklevel=2)
            hit = _translate(name, p, split)
        _LOADED[key["library"]] = hit
    return hit
