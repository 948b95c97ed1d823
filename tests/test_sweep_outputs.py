"""Sweep outputs that lose nothing (issue 15 item 2, issue 14's sweep rows).

Outputs checked before the run, atomic table writes under concurrent writers, the
fallback after a failed write, oversize grids refused without allocating, unknown
extensions refused, per-chunk failure isolation (local threads and a dask cluster) and
``--resume``, whose result is compared row by row with an uninterrupted run's.
Each test names the bug (or mutant) it kills.
"""

from __future__ import annotations

import json
import os
import re
import socket
import subprocess
import sys
import textwrap
import tracemalloc

import numpy as np
import pytest

import maglev_sym.sweeps as sweep_mod
import maglev_sym.sweeps.blocks as sweep_blocks
import maglev_sym.sweeps.sizing as sizing
from maglev_sym.cli import main as cli_main
from maglev_sym.sweeps import (
    MAX_RUNS,
    NOT_RUN,
    Sweep,
    expand,
    grid,
    read_csv,
    read_table,
    run_sweep,
    uniform,
    values,
    write_csv,
    write_table,
)

#: 24 runs of 1 s: two controllers, random plant errors, ZOH (several per-call groups)
SW = dict(controller=["nested", "sliding"], t_final=1.0, samples=2, seed=5,
          axes={"x1_0": grid(0.2, 0.6, 3), "x3_0": "equilibrium",
                "plant.m": uniform(-0.1, 0.1), "Ts": values(0.0, 0.002)})
#: the same sweep on the command line
ARGS = ["--controller", "nested", "sliding", "--t-final", "1", "--vary", "x1_0=lin:0.2,0.6,3",
        "--vary", "x3_0=equilibrium", "--vary", "plant.m=uniform:-0.1,0.1", "--samples", "2",
        "--vary", "Ts=0,0.002", "--seed", "5", "--no-progress", "--workers", "2"]
#: a sweep that would take minutes if it ran: the checks must refuse it before any run
LONG = ["--t-final", "200", "--vary", "x1_0=lin:0.2,0.6,400", "--no-progress"]


def _same(a: dict, b: dict) -> bool:
    """Same columns in the same order, same values bit for bit (NaN == NaN)."""
    if list(a) != list(b):
        return False
    for k in a:
        x, y = np.asarray(a[k]), np.asarray(b[k])
        if x.shape != y.shape:
            return False
        if x.dtype.kind == "f":
            if not np.array_equal(x.astype(float).view(np.uint64), y.astype(float).view(np.uint64)):
                return False
        elif not np.array_equal(x, y):
            return False
    return True


@pytest.fixture(scope="module")
def reference():
    """The uninterrupted run of SW (one worker, one chunk)."""
    return run_sweep(Sweep(**SW), workers=1, chunk_size=10_000, progress=False)


def _cli(*args):
    """``python -m maglev_sym sweep ...`` in a fresh process, as a user runs it."""
    return subprocess.run([sys.executable, "-m", "maglev_sym", "sweep", *args],
                          capture_output=True, text=True, timeout=600)


def _one_line_error(p, code=2):
    assert p.returncode == code, (p.returncode, p.stderr)
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in p.stderr, p.stderr
    return lines[0]


# --------------------------------------------------------------------------- table files
def test_csv_and_parquet_round_trip_bit_for_bit(reference, tmp_path):
    """Kills: a rounding float format (%.12g, %.17e is fine but str(np.float32) is not),
    writing -0.0 as 0, a subnormal or a NaN/inf lost, strings or ints read back as floats;
    for Parquet, string columns written as categories or ints as floats."""
    t = dict(reference.table)
    n = len(t["run"])
    tricky = np.array([0.1 + 0.2, -0.0, 5e-324, 1e308, -np.inf, np.nan, 1 / 3, 2.0**-1074 * 3])
    t["final_error"] = np.resize(tricky, n)
    t["max_abs_u"] = np.resize(np.array([np.inf, 1e-310, -1.5e-300]), n)
    for name in ("t.csv", "t.parquet"):
        write_table(t, tmp_path / name)
        back = read_table(tmp_path / name)
        assert _same(back, t), name
        assert back["run"].dtype == np.int64 and back["controller"].dtype.kind == "U"
    assert _same(read_csv(tmp_path / "t.csv"), t)


def test_csv_reader_refuses_a_truncated_file(reference, tmp_path):
    """Kills: a reader that silently drops or pads the fields of a half-written last row
    (a resume from such a file would keep a wrong row)."""
    p = tmp_path / "t.csv"
    write_csv(reference.table, p)
    text = p.read_text()
    p.write_text(text[: len(text) - 40])
    with pytest.raises(ValueError, match="fields"):
        read_csv(p)


_WRITER = textwrap.dedent("""
    import os
    import sys
    import numpy as np
    from maglev_sym.sweeps.tables import write_csv
    path, k, stop = sys.argv[1], int(sys.argv[2]), sys.argv[3]
    n = 20000
    t = {"run": np.arange(n), "controller": np.array(["nested", "sliding"][k:k + 1] * n),
         "x1_0": np.full(n, 0.1 * (k + 1)), "final_error": np.linspace(0, 1, n) + k}
    for _ in range(100000):  # until the reader is done (a work bound, not a time bound)
        write_csv(t, path)
        if os.path.exists(stop):
            break
""")


def test_two_processes_writing_one_csv_never_leave_a_corrupt_file(tmp_path):
    """Kills: a non-atomic write_csv (open(path, 'w') then rows): a reader, or the loser
    of two concurrent sweeps, sees a truncated or interleaved table (issue 14: 1 in 8)."""
    path, stop = tmp_path / "same.csv", tmp_path / "stop"
    write_csv({"run": np.arange(1)}, path)
    procs = [subprocess.Popen([sys.executable, "-c", _WRITER, str(path), str(k), str(stop)])
             for k in (0, 1)]
    reads = 0
    # the writers keep writing until the reader has read 5 of their tables, so the reads
    # overlap the writes however fast or slow the machine is
    while reads < 5 and all(p.poll() is None for p in procs):
        t = read_csv(path)  # raises on a truncated row
        if len(t) > 1:
            n = len(t["run"])
            assert n == 20000, f"incomplete table: {n} rows"
            k = int(round(t["x1_0"][0] * 10)) - 1
            assert (t["x1_0"] == 0.1 * (k + 1)).all(), "rows of two writers mixed"
            assert (t["controller"] == ["nested", "sliding"][k]).all()
            np.testing.assert_array_equal(t["final_error"], np.linspace(0, 1, n) + k)
            reads += 1
    stop.touch()
    assert all(p.wait() == 0 for p in procs)
    assert reads == 5, "a writer ended before the reader overlapped it"
    stop.unlink()
    assert sorted(q.name for q in tmp_path.iterdir()) == ["same.csv"]  # no temporary left


# --------------------------------------------------------------------------- output paths
@pytest.mark.parametrize("out, extra, message", [
    ("r.json", [], "unsupported extension '.json'"),
    ("r.parquet.txt", [], "unsupported extension '.txt'"),
    ("r.csv", ["--json", "{tmp}/r.csv"], "must have the extension .json"),
    ("R.csv", ["--json", "{tmp}/link.json"], "same file"),
    ("/proc/maglev_r.csv", [], "cannot write in folder '/proc'"),
    ("", [], "empty file name"),
    ("dir.csv", [], "is a directory"),
    ("missing/r.csv", [], "--out: folder '{tmp}/missing' does not exist"),  # not created
    ("r.csv", ["--json", "{tmp}/gone/r.json"], "--json: folder '{tmp}/gone' does not exist"),
])
def test_conflicting_or_unwritable_outputs_are_refused_before_the_run(tmp_path, out, extra,
                                                                      message):
    """Kills: checking the outputs after the run (LONG would run for minutes: timeout), the
    sidecar silently replacing the table (--out r.json, --json == --out, by a symlink),
    writing CSV under any extension, the read-only-folder traceback after all runs."""
    (tmp_path / "dir.csv").mkdir()
    (tmp_path / "R.csv").write_text("old table\n")
    (tmp_path / "link.json").symlink_to(tmp_path / "R.csv")
    before = sorted(p.name for p in tmp_path.iterdir())
    out_path = out if out in ("", "/proc/maglev_r.csv") else str(tmp_path / out)
    p = _cli(*LONG, "--out", out_path, *[a.format(tmp=tmp_path) for a in extra])
    assert message.format(tmp=tmp_path) in _one_line_error(p)
    assert sorted(p.name for p in tmp_path.iterdir()) == before
    assert (tmp_path / "R.csv").read_text() == "old table\n"


def test_parquet_without_pyarrow_is_refused_with_the_install_hint(monkeypatch, tmp_path, capsys):
    """Kills: --out x.parquet silently writing CSV (issue 14), or a late ImportError."""
    monkeypatch.setitem(sys.modules, "pyarrow", None)  # find_spec -> None: not installed
    assert cli_main(["sweep", *LONG, "--out", str(tmp_path / "x.parquet")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pip install pyarrow" in err[0]
    assert list(tmp_path.iterdir()) == []


def test_parquet_output_with_pyarrow_equals_the_api_table(reference, tmp_path, capsys):
    """Kills: the .parquet branch writing CSV bytes, or a lossy Parquet table."""
    pytest.importorskip("pyarrow")
    out = tmp_path / "r.parquet"
    assert cli_main(["sweep", *ARGS, "--out", str(out)]) == 0
    assert out.read_bytes()[:4] == b"PAR1"
    assert _same(read_table(out), reference.table)


def test_a_write_failing_after_the_run_keeps_the_results_in_the_temporary_folder(
        reference, monkeypatch, tmp_path, capsys):
    """Kills: losing every run when the output folder disappears (or the disk fills) during
    the sweep: the table must go to a printed fallback path, exit 3, one error line."""
    folder = tmp_path / "out"
    folder.mkdir()
    fallback_dir = tmp_path / "tmp"
    fallback_dir.mkdir()
    monkeypatch.setattr("tempfile.tempdir", str(fallback_dir))
    real = sweep_mod.run_sweep

    def run_then_break_the_folder(*a, **kw):
        res = real(*a, **kw)
        folder.rmdir()
        folder.write_text("a file now, not a folder")
        return res

    monkeypatch.setattr(sweep_mod, "run_sweep", run_then_break_the_folder)
    assert cli_main(["sweep", *ARGS, "--out", str(folder / "r.csv")]) == 3
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "results are saved in" in err[0]
    saved = sorted(fallback_dir.glob("maglev-sweep-r-*.csv"))
    assert len(saved) == 1 and str(saved[0]) in err[0]
    assert _same(read_csv(saved[0]), reference.table)
    meta = json.loads(saved[0].with_suffix(".json").read_text())
    assert meta["n_done"] == 24 and meta["sweep"] == Sweep(**SW).to_dict()


# --------------------------------------------------------------------------- size
def test_an_oversize_grid_is_refused_from_its_size_without_allocating():
    """Kills: materialising linspace(..., 1e12) before counting (MemoryError, issue 14)."""
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match=r"1000000000000 runs .*x1_0 1000000000000.*MAX_RUNS"):
            Sweep(axes={"x1_0": grid(0.1, 0.5, 10**12)})
        with pytest.raises(ValueError, match="MAX_RUNS"):
            Sweep(axes={"x1_0": grid(0.1, 0.5, 10**5), "x3_0": grid(0, 1, 10**5)})
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2e6, f"{peak} bytes allocated to refuse a sweep"
    assert Sweep(axes={"x1_0": grid(0.1, 0.5, MAX_RUNS)}).n_runs == MAX_RUNS  # limit included


def test_a_table_larger_than_the_memory_is_refused_before_expansion(monkeypatch):
    """Kills: no memory check (a 1e8-run grid under MAX_RUNS would be expanded, ~70 GB),
    or a check placed after the expansion (the allocation it should prevent)."""
    sw = Sweep(axes={"x1_0": grid(0.1, 0.5, 200_000)})
    assert sizing.table_bytes(sw) > 200_000 * 8 * 30  # > 30 float columns
    monkeypatch.setattr(sizing, "available_memory", lambda: 10_000_000)
    tracemalloc.start()
    try:
        with pytest.raises(ValueError, match=r"200000 runs; its run table needs about"):
            expand(sw)
        with pytest.raises(ValueError, match="memory available"):
            run_sweep(sw, progress=False)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2e6
    monkeypatch.setattr(sizing, "available_memory", lambda: None)  # unknown: no check
    assert len(expand(Sweep(axes={"x1_0": grid(0.1, 0.5, 7)}))["run"]) == 7


@pytest.mark.parametrize("vary, message", [("x1_0=lin:0.1,0.5,1e12", "MAX_RUNS"),
                                           ("x1_0=lin:0.1,0.5,1e8", "memory available")])
def test_cli_dry_run_and_real_run_refuse_oversize_grids(tmp_path, vary, message):
    """Kills: the dry run (or the run) expanding the grid first (a MemoryError traceback,
    or no answer before the subprocess's timeout)."""
    for dry in (["--dry-run"], []):
        p = _cli("--vary", vary, "--out", str(tmp_path / "a.csv"), *dry)
        assert message in _one_line_error(p)
    assert list(tmp_path.iterdir()) == []


# --------------------------------------------------------------------------- failures, resume
def _failing_chunk(monkeypatch, bad_row, rows_run):
    """simulate_block raising on the chunk that starts at run ``bad_row`` of SW (as a worker
    without the C sources does; None: no failure); every simulated row is counted in
    ``rows_run``.  The chunk is recognised by its first simulated plant (plant.m is random:
    unique per row)."""
    real = sweep_blocks.simulate_block
    bad = None
    if bad_row is not None:
        sw = Sweep(**SW)
        bad = sweep_mod.c_block(expand(sw), bad_row, bad_row + 1, sw)["plant_sim"][0]

    def fake(block):
        if bad is not None and np.array_equal(block["plant_sim"][0], bad):
            raise FileNotFoundError("missing C sources ['maglev.c']; run `make codegen` first")
        rows_run.append(len(block["x0"]))
        return real(block)

    monkeypatch.setattr(sweep_blocks, "simulate_block", fake)


def test_a_failed_chunk_is_isolated_recorded_and_resumed(reference, monkeypatch, tmp_path):
    """Kills: one failing chunk failing the whole sweep (no partial output), a failure
    without the worker's name or error, a resume that re-runs finished rows (row count)
    or merges them wrongly (row-by-row comparison with the uninterrupted run)."""
    sw = Sweep(**SW)
    rows_run = []
    _failing_chunk(monkeypatch, 10, rows_run)
    res = run_sweep(sw, workers=2, chunk_size=5, progress=False)
    assert len(res.failures) == 1 and not res.interrupted and not res.complete
    f = res.failures[0]
    assert (f["chunk"], f["first_run"], f["last_run"], f["n_runs"]) == (2, 10, 14, 5)
    assert "FileNotFoundError: missing C sources" in f["error"]
    assert socket.gethostname() in f["worker"] and f"pid {os.getpid()}" in f["worker"]
    failed = np.zeros(len(res), bool)
    failed[10:15] = True
    assert (res.table["status"][failed] == NOT_RUN).all()
    assert (res.table["outcome"][failed] == "not_run").all()
    for k, col in res.table.items():  # every other row is the uninterrupted run's
        assert _same({k: col[~failed]}, {k: reference.table[k][~failed]}), k
    csv, js = res.write(tmp_path / "r.csv")
    meta = json.loads(js.read_text())
    assert meta["failures"] == [f] and meta["n_not_run"] == 5 and meta["n_done"] == 19
    monkeypatch.undo()
    rows_run.clear()
    _failing_chunk(monkeypatch, None, rows_run)  # counts rows, fails nothing
    again = run_sweep(sw, workers=2, chunk_size=3, progress=False, previous=read_table(csv))
    assert sum(rows_run) == 5 and again.resumed == 19 and again.complete
    assert _same(again.table, reference.table)


def test_ctrl_c_then_resume_equals_the_uninterrupted_run(reference):
    """Kills: a resume that keeps the interrupted rows' nan metrics or re-simulates kept rows
    with other inputs (the resumed table must equal the uninterrupted one row by row)."""
    def interrupt(n_done, n):
        if n_done >= 8:
            raise KeyboardInterrupt

    sw = Sweep(**SW)
    part = run_sweep(sw, workers=1, chunk_size=4, progress=False, on_chunk=interrupt)
    assert part.interrupted and 8 <= part.n_done < 24
    rest = run_sweep(sw, workers=2, chunk_size=7, progress=False, previous=part.table)
    assert rest.resumed == part.n_done and _same(rest.table, reference.table)


def test_resume_refuses_a_table_of_another_sweep(reference):
    """Kills: resuming without checking the rows (an edited input, a shorter table, a
    missing status column): finished rows of another sweep would be kept as this one's."""
    sw = Sweep(**SW)
    edited = {k: v.copy() for k, v in reference.table.items()}
    edited["plant.m"][7] += 1e-12
    for prev, message in [(edited, "column 'plant.m' differs from this sweep's at run 7"),
                          ({k: v[:-1] for k, v in reference.table.items()}, "23 rows"),
                          ({k: v for k, v in reference.table.items() if k != "status"},
                           "'status'")]:
        with pytest.raises(ValueError, match=re.escape(message)):
            run_sweep(sw, progress=False, previous=prev)


def test_cli_failed_chunk_exits_1_then_resume_gives_the_uninterrupted_table(
        monkeypatch, tmp_path, capsys):
    """Kills: exit 0 (or a traceback) when a chunk failed, a failure line without the worker
    or the runs, --resume accepting another definition, --resume re-running all rows."""
    out, full = tmp_path / "r.csv", tmp_path / "full.csv"
    assert cli_main(["sweep", *ARGS, "--out", str(full)]) == 0
    rows_run = []
    _failing_chunk(monkeypatch, 6, rows_run)
    capsys.readouterr()
    assert cli_main(["sweep", *ARGS, "--chunk-size", "3", "--out", str(out)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "1 chunk(s) failed" in err[0] and "runs 6-8" in err[0]
    assert f"{socket.gethostname()}, pid {os.getpid()}" in err[0] and "missing C sources" in err[0]
    assert "--resume" in err[0]
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["n_done"] == 21 and meta["failures"][0]["first_run"] == 6
    # another definition: refused, nothing rewritten
    before = out.read_bytes()
    assert cli_main(["sweep", *ARGS, "--seed", "6", "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "differs from the one stored" in err[0] and "seed" in err[0]
    assert out.read_bytes() == before
    monkeypatch.undo()
    rows_run.clear()
    _failing_chunk(monkeypatch, None, rows_run)
    assert cli_main(["sweep", *ARGS, "--out", str(out), "--resume"]) == 0
    assert sum(rows_run) == 3
    assert out.read_text() == full.read_text()  # byte for byte the uninterrupted table
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["resumed_runs"] == 21 and meta["failures"] == [] and meta["n_done"] == 24


def test_cli_resume_without_an_earlier_output_exits_2(tmp_path):
    """Kills: --resume starting from scratch (or a traceback) when there is nothing to resume."""
    p = _cli(*LONG, "--out", str(tmp_path / "none.csv"), "--resume")
    assert "no table" in _one_line_error(p)


def test_dask_worker_failure_is_isolated_and_names_the_worker(reference, monkeypatch):
    """Kills: a failing dask task failing the whole sweep with no partial output and no
    worker name (issue 14), on a real LocalCluster (threads, so the fake failure applies)."""
    from distributed import Client, LocalCluster

    rows_run = []
    _failing_chunk(monkeypatch, 4, rows_run)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        res = run_sweep(Sweep(**SW), backend="dask", client=client, chunk_size=4,
                        progress=False)
        addresses = set(client.scheduler_info()["workers"])
    assert [(f["first_run"], f["last_run"]) for f in res.failures] == [(4, 7)]
    worker = res.failures[0]["worker"]
    assert worker.startswith("dask worker") and any(a in worker for a in addresses)
    ok = res.table["status"] != NOT_RUN
    assert ok.sum() == 20 and not ok[4:8].any()
    for k, col in res.table.items():
        assert _same({k: col[ok]}, {k: reference.table[k][ok]}), k


@pytest.mark.slow
def test_a_dask_worker_without_the_c_sources_fails_only_its_chunks(reference, tmp_path):
    """Issue 14's scenario end to end: a real worker process whose generated/ folder is
    empty.  Kills: its failure failing the whole sweep, losing the good worker's runs, or
    recording no (or the wrong) worker address; the resumed table equals the reference."""
    from distributed import Client, LocalCluster

    empty = tmp_path / "no_sources"
    empty.mkdir()
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True,
                      dashboard_address=None) as cluster, Client(cluster) as client:
        good = set(client.scheduler_info()["workers"])
        env = {**os.environ, "MAGLEV_SYM_GENERATED": str(empty)}
        bad_proc = subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_worker", cluster.scheduler_address,
             "--nthreads", "1", "--nworkers", "1", "--no-dashboard", "--name", "nosources"],
            env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            client.wait_for_workers(2, timeout=120)
            bad = set(client.scheduler_info()["workers"]) - good
            res = run_sweep(Sweep(**SW), backend="dask", client=client, chunk_size=2,
                            progress=False)
        finally:
            bad_proc.terminate()
            bad_proc.wait(timeout=60)
    assert res.failures, "the worker without sources got no chunk"
    for f in res.failures:
        assert "missing C sources" in f["error"] and "nosources" in f["worker"]
        assert any(a in f["worker"] for a in bad)
    ok = res.table["status"] != NOT_RUN
    assert ok.sum() == 24 - sum(f["n_runs"] for f in res.failures) > 0
    for k, col in res.table.items():
        assert _same({k: col[ok]}, {k: reference.table[k][ok]}), k
    again = run_sweep(Sweep(**SW), workers=2, progress=False, previous=res.table)
    assert _same(again.table, reference.table)
