"""SIGTERM and SIGINT stop every mode alike (issue 26, "Signals and partial files").

On 5b933b1, SIGTERM on ``sweep --mode processes`` left two workers and the resource
tracker running with parent 1 (holding the caller's pipes), lost every finished run in
thread mode, and left a ``.run.csv.*.tmp`` when it landed during a CSV write.  Each test
here sends a real signal to a real ``maglev-sym`` process; no test bounds a duration
(the timeouts only stop a hung test).

Mutants killed: no SIGTERM handler (the process dies by the signal: status -15, nothing
written, workers orphaned), a handler that exits without draining (no table), the
worker processes not ended (processes left in the session), the exit status not 128 +
signal, the stop signal not recorded in the sidecar, the temporary not removed.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from maglev_sym.sweeps import NOT_RUN, Sweep, expand
from maglev_sym.sweeps.resume import check_previous, load_previous
from maglev_sym.sweeps.tables import read_table

HANG = 600  # s: only a hung process reaches it (a sweep here is stopped within seconds)
N_RUNS = 20000
SWEEP_ARGS = ["--t-final", "16", "--vary", f"x1_0=lin:0.3,0.5,{N_RUNS}", "--vary",
              "x3_0=equilibrium", "--workers", "2"]
MODES = {"threads": [], "processes": ["--mode", "processes"], "dask": ["--backend", "dask"]}
SIGNALS = {"SIGINT": signal.SIGINT, "SIGTERM": signal.SIGTERM}


def _session_processes(sid: int) -> list[int]:
    """The live processes of session ``sid`` (the program and everything it started)."""
    pids = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            stat = (d / "stat").read_text()
        except OSError:
            continue
        fields = stat.rsplit(")", 1)[1].split()
        if fields[0] != "Z" and int(fields[3]) == sid:  # state, ppid, pgrp, session
            pids.append(int(d.name))
    return pids


def _start(args, err_path: Path) -> subprocess.Popen:
    """``python -m maglev_sym ARGS`` in a session of its own, SIGINT at its default (a
    runner that ignores SIGINT would pass the ignore on)."""
    def child():
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        os.setsid()

    # files, not pipes: a process left holding a pipe would hang the test's read (the
    # reader's hang of the issue); it is found in the session instead
    with err_path.open("w") as err, err_path.with_suffix(".out").open("w") as out:
        return subprocess.Popen([sys.executable, "-m", "maglev_sym", *args], stdout=out,
                                stderr=err, preexec_fn=child)


def _wait_for_progress(p: subprocess.Popen, err_path: Path) -> None:
    """Until the progress bar shows a finished run (so there is work to keep)."""
    deadline = time.monotonic() + HANG
    while time.monotonic() < deadline:
        done = [int(m) for m in re.findall(rf"(\d+)/{N_RUNS}", err_path.read_text())]
        if any(0 < d < N_RUNS for d in done):
            return
        assert p.poll() is None, f"ended before the signal: {err_path.read_text()[-2000:]}"
        time.sleep(0.05)
    pytest.fail("no run finished")


def _end(p: subprocess.Popen, sid: int) -> None:
    if p.poll() is None:
        p.kill()
        p.wait()
    for pid in _session_processes(sid):
        try:
            os.kill(pid, signal.SIGKILL)
        except ProcessLookupError:
            pass


@pytest.mark.slow
@pytest.mark.parametrize("mode", sorted(MODES))
@pytest.mark.parametrize("name", sorted(SIGNALS))
def test_a_signal_stops_a_sweep_keeps_its_finished_runs_and_leaves_no_process(
        tmp_path, mode, name):
    """SIGINT as a terminal sends it (to the whole process group), SIGTERM as ``kill`` or a
    process manager does (to the program alone): both end with 128 + signal, no
    traceback, the finished runs written as a table that ``--resume`` accepts, nothing
    left running in the program's session and no temporary file."""
    signum = SIGNALS[name]
    (tmp_path / "out").mkdir()
    out, err = tmp_path / "out" / "sweep.csv", tmp_path / "stderr.txt"
    p = _start(["sweep", *SWEEP_ARGS, *MODES[mode], "--out", str(out)], err)
    sid = p.pid
    try:
        _wait_for_progress(p, err)
        if signum == signal.SIGINT:
            os.killpg(sid, signum)
        else:
            p.send_signal(signum)
        p.wait(timeout=HANG)
        deadline = time.monotonic() + 60  # the workers' own exit after the parent's
        while _session_processes(sid) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = _session_processes(sid)
    finally:
        _end(p, sid)
    text = err.read_text()
    assert p.returncode == 128 + signum, text[-3000:]
    assert "Traceback" not in text, text[-3000:]
    assert f"interrupted ({name})" in text
    assert left == [], f"processes left running after the sweep ended: {left}"
    assert sorted(f.name for f in out.parent.iterdir()) == ["sweep.csv", "sweep.json"]
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["interrupted"] is True and meta["stop_signal"] == name
    table = read_table(out)
    n_not_run = int((table["status"] == NOT_RUN).sum())
    assert 0 < n_not_run < N_RUNS and meta["n_not_run"] == n_not_run
    sweep = Sweep.from_dict(meta["sweep"])
    previous = load_previous(out, out.with_suffix(".json"), sweep)
    check_previous(previous, expand(sweep), sweep)  # the table resumes this same sweep


def _signal_at_fsync(csv: Path, signum: int) -> str:
    """A program that runs ``simulate --csv CSV`` and sends itself ``signum`` while the
    CSV's temporary is flushed to disk (a real signal at a deterministic moment)."""
    return ("import os, sys; from maglev_sym import cli; from maglev_sym.files import "
            "atomic_io; real = atomic_io.os.fsync\n"
            "def fsync(fd):\n"
            f"    os.kill(os.getpid(), {int(signum)}); real(fd)\n"
            "atomic_io.os.fsync = fsync\n"
            "sys.argv = ['maglev-sym', 'simulate', '--reference', 'sine', '--t-final', '0.2', "
            f"'--csv', {str(csv)!r}]; sys.exit(cli.main())")


@pytest.mark.parametrize("name", sorted(SIGNALS))
def test_a_signal_during_a_csv_write_removes_the_temporary(tmp_path, name):
    """The signal is sent by the program to itself at the moment the CSV's temporary is
    being flushed to disk (deterministic timing, a real signal): the run ends with
    128 + signal and the folder holds neither the CSV nor a temporary."""
    signum = SIGNALS[name]
    csv = tmp_path / "run.csv"
    code = _signal_at_fsync(csv, signum)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=HANG, preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                      signal.SIG_DFL))
    assert p.returncode == 128 + signum, p.stderr[-3000:]
    assert "Traceback" not in p.stderr and "interrupted" in p.stderr
    assert list(tmp_path.iterdir()) == []


def test_an_ignored_sigterm_stays_ignored(tmp_path):
    """A SIGTERM its starter chose to ignore (as ``nohup`` does with SIGHUP) is not
    re-armed: the program finishes its run and exits 0."""
    csv = tmp_path / "run.csv"
    code = _signal_at_fsync(csv, signal.SIGTERM)
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=HANG, preexec_fn=lambda: signal.signal(signal.SIGTERM,
                                                                      signal.SIG_IGN))
    assert p.returncode == 0, p.stderr[-3000:]
    assert [f.name for f in tmp_path.iterdir()] == ["run.csv"]
