"""Results: outcome of each run, :class:`SweepResult` (table + metadata), versions."""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..files.atomic_io import atomic_write_text
from ..files.signals import signal_name
from ..runtime.bindings import load_library
from ..runtime.build import default_generated_dir
from ..runtime.simulation import STOP_REASONS
from ..spec.version import __version__
from .definition import COLUMN_DOC, NOT_RUN, Sweep
from .tables import write_table

__all__ = ["SweepResult", "outcome_of", "reason_name", "versions"]


def reason_name(code: int) -> str:
    if code == NOT_RUN:
        return "not_run"
    return STOP_REASONS.get(int(code), (f"status_{int(code)}",))[0]


def outcome_of(status: np.ndarray, final_error: np.ndarray, tol: float) -> np.ndarray:
    """``tracked`` / ``large_error`` / stop-reason name / ``not_run`` for each run."""
    names = np.array([reason_name(s) for s in status.tolist()], dtype=object)
    ok = status == 0
    names[ok & (final_error < tol)] = "tracked"
    names[ok & ~(final_error < tol)] = "large_error"
    return names.astype(str) if len(names) else np.array([], dtype=str)


@dataclass
class SweepResult:
    """A finished (or interrupted) sweep: the run table with its metrics.

    Attributes
    ----------
    sweep : Sweep
    table : dict
        ``{column: array}``: the inputs (those of :data:`INPUT_COLUMNS` that apply to this
        sweep's controllers and references), then :data:`OUTPUT_COLUMNS` (the tail column
        only with a tail); described in :data:`COLUMN_DOC`.
    interrupted : bool
        Ctrl-C or SIGTERM stopped the sweep; unfinished runs have ``status = -1`` (``not_run``).
    elapsed : float
        Wall time of the simulations, s.
    backend : dict
        Backend, workers, chunking.
    failures : list of dict
        One entry per failed chunk: ``chunk``, ``first_run``, ``last_run``, ``n_runs``,
        ``worker`` (dask worker address or host/pid/thread) and ``error``; its rows
        are ``not_run``.  Empty if every chunk ran.
    resumed : int
        Runs kept from an earlier table (``run_sweep(previous=...)``), not re-run.
    stop_signal : int or None
        The signal that interrupted the sweep (2 SIGINT, 15 SIGTERM); None if it was not.
    """

    sweep: Sweep
    table: dict
    interrupted: bool = False
    elapsed: float = 0.0
    backend: dict = field(default_factory=dict)
    failures: list = field(default_factory=list)
    resumed: int = 0
    stop_signal: int | None = None

    def __len__(self) -> int:
        return len(self.table["run"])

    @property
    def n_done(self) -> int:
        return int(np.count_nonzero(self.table["status"] != NOT_RUN))

    @property
    def runs_per_second(self) -> float:
        """Runs simulated by this call per second of wall time (kept runs not counted)."""
        return (self.n_done - self.resumed) / self.elapsed if self.elapsed > 0 else math.nan

    def outcomes(self) -> dict:
        """``{outcome: count}``."""
        return dict(sorted(Counter(self.table["outcome"].tolist()).items()))

    @property
    def complete(self) -> bool:
        """Every run ran (not interrupted, no failed chunk)."""
        return self.n_done == len(self)

    def write(self, csv_path, json_path=None) -> tuple[Path, Path]:
        """Write the table (CSV, or Parquet for a ``.parquet`` name) and the JSON sidecar.

        ``json_path`` defaults to ``csv_path`` with the suffix ``.json``.  Both files are
        written atomically (temporary + rename: never a truncated or mixed file); the
        table first, so a sidecar always describes a table that exists.

        Raises
        ------
        ValueError
            An unsupported table extension, or a JSON path equal to the table's.
        OSError
            The folder cannot be written (the files keep their old content).
        """
        csv_path = Path(csv_path)
        json_path = Path(json_path) if json_path else csv_path.with_suffix(".json")
        if json_path.resolve() == csv_path.resolve():
            raise ValueError(f"json_path {str(json_path)!r} is the table's path: the sidecar "
                             "would replace the table")
        csv_path.parent.mkdir(parents=True, exist_ok=True)
        write_table(self.table, csv_path)
        json_path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(json_path, json.dumps(self.metadata(csv_path), indent=2) + "\n")
        return csv_path, json_path

    def metadata(self, csv_path=None) -> dict:
        return {
            "sweep": self.sweep.to_dict(),
            "csv": str(csv_path) if csv_path else None,
            "n_runs": len(self),
            "n_done": self.n_done,
            "interrupted": self.interrupted,
            "stop_signal": None if self.stop_signal is None else signal_name(self.stop_signal),
            "n_not_run": len(self) - self.n_done,
            "failures": list(self.failures),
            "resumed_runs": self.resumed,
            "outcomes": self.outcomes(),
            "backend": self.backend,
            "elapsed_s": self.elapsed,
            "runs_per_second": self.runs_per_second,
            "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
            "versions": versions(self.backend.get("name") == "dask"),
            "columns": {c: COLUMN_DOC[c] for c in self.table},
        }


def versions(with_dask: bool = False) -> dict:
    """Versions of everything that determines the results."""
    v = {"maglev_sym": __version__, "python": sys.version.split()[0], "numpy": np.__version__,
         "platform": platform.platform()}
    try:
        man = json.loads((default_generated_dir() / "manifest.json").read_text())
        v["derivation_sha256"] = man.get("derivation_sha256")
        v["codegen_tools"] = man.get("tools")
    except (OSError, ValueError):
        pass
    try:
        v["library"] = load_library().path.name
    except Exception:  # noqa: BLE001 - versions are informative only
        pass
    if with_dask:
        import dask
        import distributed

        v["dask"], v["distributed"] = dask.__version__, distributed.__version__
    return v

