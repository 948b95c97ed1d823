"""Run-table files: CSV (exact float round trip) and Parquet (with pyarrow), written atomically.

Every write goes through :func:`maglev_sym.files.atomic_io.atomic_writer` (temporary file in
the target folder, then rename): a reader, or a second sweep writing the same path,
sees either the old table or a complete new one, never a mixture.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

from ..files.atomic_io import atomic_writer
from .definition import INT_COLUMNS, STRING_COLUMNS

__all__ = ["write_csv", "read_csv", "write_table", "read_table", "table_suffixes",
           "check_table_suffix", "parquet_available"]

_BLOCK = 5_000  # rows formatted at a time: the CSV text of a huge table is never in memory


def parquet_available() -> bool:
    """True if pyarrow can be imported (Parquet output is then supported)."""
    return importlib.util.find_spec("pyarrow") is not None


def table_suffixes() -> tuple[str, ...]:
    """Extensions of the run-table formats supported here (``.csv``; ``.parquet`` with pyarrow)."""
    return (".csv", ".parquet") if parquet_available() else (".csv",)


def check_table_suffix(path, what: str = "run table") -> str:
    """The format (``"csv"``/``"parquet"``) of ``path``; ValueError naming ``what`` if unsupported."""
    suffix = Path(path).suffix.lower()
    if suffix == ".csv":
        return "csv"
    if suffix == ".parquet":
        if not parquet_available():
            raise ValueError(f"{what} {str(path)!r}: Parquet needs pyarrow, which is not "
                             "installed (pip install pyarrow), or use a .csv name")
        return "parquet"
    raise ValueError(f"{what} {str(path)!r}: unsupported extension {suffix or '(none)'!r}; "
                     f"use {' or '.join(table_suffixes())}")


def _fmt_col(name, arr):
    if name in STRING_COLUMNS:
        return [str(a) for a in arr.tolist()]
    if name in INT_COLUMNS:
        return [str(int(a)) for a in arr.tolist()]
    return [repr(float(a)) for a in arr.tolist()]  # shortest round-trip repr: exact


def write_csv(table: dict, path) -> None:
    """Write ``{column: array}`` as CSV (header, one row per run, exact float repr), atomically."""
    n = len(next(iter(table.values()))) if table else 0
    with atomic_writer(path, "w") as f:
        f.write(",".join(table) + "\n")
        for lo in range(0, n, _BLOCK):
            cols = [_fmt_col(c, a[lo:lo + _BLOCK]) for c, a in table.items()]
            f.writelines(",".join(row) + "\n" for row in zip(*cols))


def _typed(name, vals):
    """The column ``name`` of text cells ``vals`` as an array of its dtype; ValueError
    naming the column and the first bad cell (not a number, or an integer beyond int64)."""
    if name in STRING_COLUMNS:
        return np.array(vals, dtype=str)
    kind, dtype = (int, np.int64) if name in INT_COLUMNS else (float, float)
    try:
        return np.array([kind(v) for v in vals], dtype=dtype)
    except (ValueError, OverflowError):
        for i, v in enumerate(vals):
            try:
                np.array([kind(v)], dtype=dtype)
            except (ValueError, OverflowError):
                what = "an int64 integer" if kind is int else "a number"
                raise ValueError(f"column {name!r}, row {i}: {v!r} is not {what}") from None
        raise


def _csv_rows(path) -> tuple[list, list]:
    """The header and the rows (lists of cell texts) of a CSV table."""
    with open(path, encoding="utf-8") as f:
        header = f.readline().rstrip("\n").split(",")
        rows = []
        for k, line in enumerate(f, start=2):
            if not line.strip():
                continue
            row = line.rstrip("\n").split(",")
            if len(row) != len(header):
                raise ValueError(f"{path}: line {k} has {len(row)} fields, the header "
                                 f"{len(header)} (truncated or edited file)")
            rows.append(row)
    return header, rows


def read_csv(path) -> dict:
    """Read a sweep CSV back into ``{column: array}`` (same dtypes as a result's table).

    Raises
    ------
    ValueError
        A row with a different number of fields than the header (a truncated or
        hand-edited file), or a cell that is not a number in a numeric column.
    """
    try:
        header, rows = _csv_rows(path)
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: not a sweep table: not UTF-8 text ({exc.reason} at byte "
                         f"{exc.start})") from None
    cols = list(zip(*rows)) if rows else [()] * len(header)
    try:
        return {name: _typed(name, vals) for name, vals in zip(header, cols)}
    except ValueError as exc:
        raise ValueError(f"{path}: not a sweep table: {exc}") from None


def _write_parquet(table: dict, path) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    arrow = pa.table({c: pa.array(np.asarray(a).tolist() if c in STRING_COLUMNS else a)
                      for c, a in table.items()})
    with atomic_writer(path, "wb") as f:
        pq.write_table(arrow, f)


def _read_parquet(path) -> dict:
    """A Parquet run table; ValueError if a column holds a null (never written here: a
    null read as a number would be NaN, or as an int64 status -2**63, a silent error)."""
    import pyarrow.parquet as pq

    arrow = pq.read_table(path)
    for name, col in zip(arrow.column_names, arrow.columns):
        if col.null_count:
            i = next(i for i, v in enumerate(col.to_pylist()) if v is None)
            raise ValueError(f"{path}: not a sweep table: column {name!r} holds "
                             f"{col.null_count} null(s) (first at row {i})")
    return {name: _typed(name, col.to_pylist()) if name in STRING_COLUMNS
            else np.asarray(col.to_numpy(zero_copy_only=False),
                            dtype=np.int64 if name in INT_COLUMNS else float)
            for name, col in zip(arrow.column_names, arrow.columns)}


def write_table(table: dict, path) -> None:
    """Write a run table as CSV or Parquet, from the extension of ``path`` (atomically)."""
    (write_csv if check_table_suffix(path) == "csv" else _write_parquet)(table, path)


def read_table(path) -> dict:
    """Read a run table written by :func:`write_table` (CSV or Parquet, from the extension)."""
    return (read_csv if check_table_suffix(path) == "csv" else _read_parquet)(path)
