"""Resuming a sweep: an earlier output table of the same sweep, checked, and its finished runs.

A row is identified by its run index and its inputs: the earlier table must hold
exactly the rows of this sweep's expansion (same columns, same values, bit for bit),
and its JSON sidecar must hold the same definition.  Its finished rows are kept, its
``not_run`` rows (interrupted, or in a failed chunk) are simulated again.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..runtime.simulation import STOP_REASONS
from .definition import METRICS, NOT_RUN, Sweep
from .tables import read_table

__all__ = ["check_previous", "previous_results", "load_previous"]


def _equal(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Element-wise equality; NaN equals NaN in float columns."""
    if a.dtype.kind == "f" or b.dtype.kind == "f":
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        return (a == b) | (np.isnan(a) & np.isnan(b))
    return np.asarray(a == b, dtype=bool).reshape(a.shape)


def check_previous(previous: dict, table: dict, sweep: Sweep) -> None:
    """Refuse (ValueError) a ``previous`` table that is not a run table of this sweep.

    ``table`` is this sweep's expansion: every one of its input columns must be in
    ``previous`` with the same values row by row; the status and metric columns must
    be there too.
    """
    n = len(table["run"])
    if not isinstance(previous, dict) or "run" not in previous:
        raise ValueError("previous: expected a run table {column: array} with a 'run' column")
    if len(previous["run"]) != n:
        raise ValueError(f"previous: the table has {len(previous['run'])} rows, this sweep "
                         f"{n}; it is the output of another sweep")
    need = ["status"] + list(METRICS) + (["tail_rms_error"] if sweep.tail is not None else [])
    missing = [c for c in list(table) + need if c not in previous]
    if missing:
        raise ValueError(f"previous: column(s) {missing} missing; not an output table of "
                         "this sweep")
    status = np.asarray(previous["status"])
    valid = np.isin(status, [NOT_RUN, *STOP_REASONS]) if status.dtype.kind in "iu" else \
        np.zeros(len(status), dtype=bool)
    if not valid.all():
        i = int(np.flatnonzero(~valid)[0])
        raise ValueError(f"previous: column 'status' holds {status[i]!r} at run {i}, not a stop "
                         f"reason code ({NOT_RUN} not run, {', '.join(map(str, STOP_REASONS))})")
    for c, col in table.items():
        same = _equal(np.asarray(previous[c]), np.asarray(col))
        if not same.all():
            i = int(np.flatnonzero(~same)[0])
            raise ValueError(f"previous: column {c!r} differs from this sweep's at run {i} "
                             f"({previous[c][i]!r} != {col[i]!r}); it is the output of "
                             "another sweep (or was edited)")


def previous_results(previous: dict, sweep: Sweep) -> tuple[np.ndarray, np.ndarray]:
    """``(metrics (n, 6), status (n,))`` of ``previous`` in the layout of ``run_sweep``;
    the not-run rows get nan and :data:`NOT_RUN`."""
    status = np.asarray(previous["status"], dtype=np.int64)
    cols = list(METRICS) + ["tail_rms_error"]
    metrics = np.column_stack([
        np.asarray(previous[c], dtype=float) if c in previous
        else np.full(len(status), np.nan) for c in cols])
    metrics[status == NOT_RUN] = np.nan
    return metrics, status


def load_previous(table_path, json_path, sweep: Sweep) -> dict:
    """The output table at ``table_path`` of an earlier run of ``sweep``, for resuming.

    Raises
    ------
    ValueError
        A missing or unreadable table or sidecar, or a sidecar whose sweep definition
        differs from ``sweep`` (the message names the first differing field).
    """
    table_path, json_path = Path(table_path), Path(json_path)
    for p, what in ((table_path, "table"), (json_path, "JSON sidecar")):
        if not p.is_file():
            raise ValueError(f"--resume: no {what} {str(p)!r} to resume from")
    try:
        meta = json.loads(json_path.read_text())
        stored = Sweep.from_dict(meta["sweep"]).to_dict()
    except (OSError, ValueError, KeyError, TypeError) as exc:
        why = f"no {exc}" if isinstance(exc, KeyError) else str(exc)
        raise ValueError(f"--resume: {str(json_path)!r} is not a sweep's JSON sidecar: "
                         f"{why}") from None
    mine = sweep.to_dict()
    if stored != mine:
        diff = [k for k in mine if stored.get(k) != mine[k]]
        shown = "; ".join(f"{k}: stored {stored.get(k)!r}, now {mine[k]!r}" for k in diff[:3])
        raise ValueError(f"--resume: the sweep definition differs from the one stored in "
                         f"{str(json_path)!r} ({shown}); resume with the same options, or "
                         f"--spec {json_path}")
    try:
        return read_table(table_path)
    except OSError as exc:
        raise ValueError(f"--resume: cannot read {str(table_path)!r}: {exc.strerror}") from None
