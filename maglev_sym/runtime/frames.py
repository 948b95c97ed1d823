"""A simulation result as a pandas DataFrame or an xarray Dataset (optional libraries).

Here and not in :mod:`.interop` so that :mod:`.simulation` (whose results have
``to_pandas``/``to_xarray`` methods) does not import python-control or CasADi glue.
"""

from __future__ import annotations

import importlib

import numpy as np

from ..plants import get_plant

__all__ = ["require", "to_pandas", "to_xarray"]


def require(module: str, feature: str, pip_name: str | None = None):
    """The optional library ``module``, or an ImportError that says what to install."""
    try:
        return importlib.import_module(module)
    except ImportError as exc:
        raise ImportError(f"{feature} needs {module}, which is not installed: "
                          f"pip install {pip_name or module}") from exc


# ---------------------------------------------------------------- pandas / xarray
def _columns(result):
    plant = get_plant(result.plant)
    n_rows = len(result.t)
    x = np.asarray(result.x, dtype=float).reshape(n_rows, plant.n)
    names = [f.name for f in plant.state]
    ref_name = f"{names[0]}_ref"
    cols = {"t": (np.asarray(result.t, dtype=float), "s", "time")}
    for i, f in enumerate(plant.state):
        cols[f.name] = (x[:, i], f.unit, f.doc)
    cols[plant.input.name] = (np.asarray(result.u, dtype=float), plant.input.unit,
                              f"{plant.input.doc} at the step start")
    cols[ref_name] = (np.asarray(result.x1_ref, dtype=float), plant.state[0].unit,
                      f"reference of {names[0]} (the flat output)")
    cols["energy"] = (np.asarray(result.energy, dtype=float), f"{plant.input.unit}^2 s",
                      f"cumulative integral of {plant.input.name}^2 dt")
    return cols


def _meta(result) -> dict:
    return {"plant": result.plant, "controller": result.controller,
            "reference": result.reference, "status": result.status,
            "status_code": int(result.status_code), "t_stop": float(result.t_stop),
            "metrics": dict(result.metrics)}


def to_pandas(result):
    """A simulation result as a ``pandas.DataFrame``, one row per logged step.

    Parameters
    ----------
    result : SimulationResult
        From :func:`maglev_sym.runtime.simulation.simulate`.

    Returns
    -------
    pandas.DataFrame
        Columns ``t``, the state names of the plant's declaration (``x1``, ``x2``,
        ``x3`` for the beam balance), the input (``u``), ``<first state>_ref``
        (``x1_ref``) and ``energy``.  ``df.attrs`` holds ``units`` and ``doc`` (by
        column), and the run's ``plant``, ``controller``, ``reference``, ``status``,
        ``status_code``, ``t_stop`` and ``metrics``.

    Raises
    ------
    ImportError
        If pandas is not installed.

    Examples
    --------
    >>> from maglev_sym.runtime.simulation import simulate
    >>> df = to_pandas(simulate(t_final=1.0))
    >>> list(df.columns)
    ['t', 'x1', 'x2', 'x3', 'u', 'x1_ref', 'energy']
    """
    pd = require("pandas", "to_pandas")
    cols = _columns(result)
    df = pd.DataFrame({k: v for k, (v, _, _) in cols.items()})
    df.attrs.update(_meta(result), units={k: u for k, (_, u, _) in cols.items()},
                    doc={k: d for k, (_, _, d) in cols.items()})
    return df


def to_xarray(result):
    """A simulation result as an ``xarray.Dataset`` on the time coordinate ``t``.

    Parameters
    ----------
    result : SimulationResult

    Returns
    -------
    xarray.Dataset
        Data variables named as the columns of :func:`to_pandas` (except ``t``, the
        coordinate), each with ``units`` and ``long_name`` attributes; the dataset's
        attributes are the run's ``plant``, ``controller``, ``reference``, ``status``,
        ``status_code``, ``t_stop`` and the metrics (``metric_<name>``).

    Raises
    ------
    ImportError
        If xarray is not installed.
    """
    xr = require("xarray", "to_xarray")
    cols = _columns(result)
    t, t_unit, t_doc = cols.pop("t")
    data = {k: ("t", v, {"units": u, "long_name": d}) for k, (v, u, d) in cols.items()}
    meta = _meta(result)
    metrics = meta.pop("metrics")
    meta.update({f"metric_{k}": float(v) for k, v in metrics.items()})
    return xr.Dataset(data, coords={"t": ("t", t, {"units": t_unit, "long_name": t_doc})},
                      attrs=meta)
