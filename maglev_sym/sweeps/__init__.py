"""Sweeps at scale: many closed-loop runs on the C batch simulator, locally or on Dask.

A :class:`Sweep` is a declarative definition: the controller(s), the reference(s),
the horizon and step, and *axes* -- what varies and how.  :func:`expand` turns it,
deterministically, into a run table (one row per closed-loop run, every input
explicit); :func:`run_sweep` cuts that table into chunks, simulates each chunk with
``maglev_simulate_batch`` on a backend and returns a :class:`SweepResult` (the table
with the metrics filled in), which writes a CSV and a JSON sidecar.

Because every run's result depends only on its own row (the C batch runs each row
independently, and a chunk is split into C calls by the per-call arguments only),
the same sweep gives bit-identical tables on every backend and for every chunking.

Axis names (column names of the table):

==============  ==================================================================
``x1_0``        initial beam angle x1(0), rad
``x2_0``        initial angular velocity x2(0), rad/s
``x3_0``        initial current x3(0), A; ``"equilibrium"``: the current that holds
                the beam at rest at x1(0) (nominal plant)
``plant.NAME``  relative perturbation of the *simulated* plant's parameter NAME
                (Ce, J, l, m, g, r, L, R): value = nominal * (1 + perturbation); the
                controller always uses the nominal parameters
``gain.NAME``   controller gain (nested: K, alpha, beta, omega; sliding: W,
                lambda1, lambda2), absolute
``ref.NAME``    reference parameter (bezier: x_i, x_f, t_i, t_f; sine: c, a, w)
``Ts``          zero-order-hold sample period, s (a multiple of dt; 0 = continuous)
``u_max``       voltage limit, V (``None``/``"none"``/inf = no limit)
==============  ==================================================================

Axis specifications: a number (fixed), a list of values, or one of
``{"values": [...]}``, ``{"linspace": [lo, hi, n]}``, ``{"geomspace": [lo, hi, n]}``
(grid axes: the run table is their Cartesian product) and ``{"uniform": [lo, hi]}``,
``{"normal": [mean, std]}`` (random axes: ``samples`` independent draws per grid
point, from a NumPy generator of its own, ``numpy.random.default_rng([seed,
zlib.crc32(axis name)])``: an axis's draws depend on the seed and its name only).  Helpers:
:func:`grid`, :func:`geom`, :func:`values`, :func:`uniform`, :func:`normal`.

Each run's metrics: final |e|, RMS e, max |u|, int u^2, t_stop (the C batch metrics),
and with ``Sweep(tail=T)`` the RMS e over the last T seconds, a steady-state measure.

Example::

    from maglev_sym.sweeps import Sweep, grid, run_sweep
    sw = Sweep(controller=["nested", "sliding"], reference="sine", t_final=16.0,
               axes={"x1_0": grid(-0.6, 1.0, 41), "x3_0": grid(0.0, 10.0, 41)})
    res = run_sweep(sw, backend="local", workers=2)
    res.write("roa.csv")            # + roa.json

Modules, one job each: :mod:`.definition` (axis names, helpers, :class:`Sweep`, the
table schema), :mod:`.expand` (definition -> run table), :mod:`.blocks` (the C inputs of
a block of rows, and its simulation), :mod:`.backends` (local pool, dask), :mod:`.run`
(:func:`run_sweep`), :mod:`.results` (:class:`SweepResult`, outcomes, versions),
:mod:`.tables` (CSV and Parquet I/O, atomic), :mod:`.resume` (an earlier output table, checked
for resuming), :mod:`.sizing` (memory needed, checked before expansion).

Nothing is lost: every file is written atomically (temporary + rename); a chunk that
fails on its worker leaves its rows ``not_run`` and is recorded (worker, error) in
``result.failures`` while the other chunks run; ``run_sweep(sw, previous=read_table(...))``
then runs only the rows not yet run, and the table equals an uninterrupted run's.
"""

from __future__ import annotations

from .blocks import c_block, simulate_block
from .definition import (
    AXIS_NAMES,
    COLUMN_DOC,
    GAIN_DEFAULTS,
    GAIN_NAMES,
    INPUT_COLUMNS,
    MAX_RUNS,
    NOT_RUN,
    OUTPUT_COLUMNS,
    PLANT_NAMES,
    REF_DEFAULTS,
    REF_NAMES,
    STATE_NAMES,
    Sweep,
    geom,
    grid,
    normal,
    uniform,
    values,
)
from .expand import expand
from .results import SweepResult, outcome_of, versions
from .resume import load_previous
from .run import run_sweep
from .sizing import check_memory, table_bytes
from .tables import read_csv, read_table, table_suffixes, write_csv, write_table

__all__ = ["Sweep", "SweepResult", "expand", "run_sweep", "read_csv", "write_csv", "read_table",
           "write_table", "table_suffixes", "load_previous", "check_memory", "table_bytes",
           "grid", "geom",
           "values", "uniform", "normal", "AXIS_NAMES", "INPUT_COLUMNS", "OUTPUT_COLUMNS",
           "COLUMN_DOC", "NOT_RUN", "MAX_RUNS", "outcome_of", "versions", "simulate_block", "c_block",
           "PLANT_NAMES", "GAIN_NAMES", "GAIN_DEFAULTS", "REF_NAMES", "REF_DEFAULTS",
           "STATE_NAMES"]
