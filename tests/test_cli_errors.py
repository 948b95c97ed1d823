"""``maglev-sym simulate`` outputs and errors (issue 15 items 1-2, issue 14 item 2): bad
arguments and unwritable outputs are one line on stderr with exit 2, checked before the
run; outputs are atomic; ``--csv -``, no ``--csv``, ``--set NAME=VALUE``; Ctrl-C exits 130
at once.

Most tests call :func:`maglev_sym.cli.main` in this process (an uncaught exception fails
the test: that is the "no traceback" check); the Ctrl-C and stdout tests run the program.
Each docstring names the bug or mutant the test kills.
"""

from __future__ import annotations

import io
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from maglev_sym import cli
from maglev_sym.reports import plots
from maglev_sym.runtime.parameters import PAPER_PLANT, NestedGains, SineReference
from maglev_sym.runtime.simulation import simulate

X0 = ["0.4", "0", "5.4655"]
BASE = ["simulate", "--reference", "sine", "--x0", *X0, "--t-final", "0.5"]


def _main(capsys, *args):
    code = cli.main([*BASE, *args])
    out, err = capsys.readouterr()
    return code, out, err


def _one_error_line(err):
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "simulate: error: " in lines[0], err
    return lines[0]


@pytest.mark.parametrize("args,message", [
    (["--t-final", "1e9"], r"1000000000000 steps.*bytes"),
    (["--t-final", "1e300", "--dt", "1e-300"], r"inf steps.*C long"),
    (["--sample-period", "9.3e15"], r"sample_period = .* longer than the run"),
    (["--set", "gain.Q=1"], r"unknown name 'gain.Q'; valid names: x1_0, .*plant.m.*gain.K.*ref.a.*Ts, u_max"),
    (["--set", "gain.K=lin:1,2,3"], r"one value only"),
    (["--set", "gain.K"], r"--set expects NAME=SPEC"),
    (["--set", "gain.W=1"], r"not a gain of the nested controller"),
    (["--set", "plant.m=-2"], r"perturbations must be > -1"),
    (["--set", "gain.K=1", "--set", "gain.K=2"], r"gain.K given twice"),
    (["--set", "x1_0=0.3"], r"--x0 and --set x1_0 both give the same input"),
    (["--omega", "2", "--set", "gain.omega=2"], r"--omega and --set gain.omega"),
    (["--controller", "sliding", "--omega", "2"], r"--omega applies to controllers with an"),
    (["--u-max", "1e-310"], r"u_max = 1e-310 V is subnormal"),  # was a stopped run, exit 3
    (["--t-final", "5e-10"], r"t_final = 5e-10 is not a multiple of dt"),  # was 0 steps
])
def test_bad_arguments_exit_2_with_one_line(capsys, args, message):
    """--t-final 1e9 was a MemoryError traceback, 1e300/1e-300 'Maximum allowed dimension
    exceeded', --sample-period 9.3e15 exit 3 'bad_argument' (wrapped C long); a --set
    check removed would run or raise.  Kills each of these checks' removal."""
    import re

    code, out, err = _main(capsys, *args)
    assert code == 2
    assert re.search(message, _one_error_line(err)), err


@pytest.mark.parametrize("where", ["dir", "device", "empty", "unwritable", "plot_ext",
                                   "missing_parent_unwritable"])
def test_unwritable_output_is_refused_before_the_run(capsys, tmp_path, monkeypatch, where):
    """A bad --csv/--plot was a traceback after the whole run; kills moving the path checks
    after simulate() (simulate is replaced by a function that fails the test)."""
    import maglev_sym.runtime.simulation as simulation

    monkeypatch.setattr(simulation, "simulate",
                        lambda **kw: pytest.fail("simulated before checking the outputs"))
    opt = {"dir": ["--csv", str(tmp_path)], "device": ["--csv", "/dev/full"],
           "empty": ["--csv", ""], "unwritable": ["--csv", "/proc/maglev_x.csv"],
           "plot_ext": ["--plot", str(tmp_path / "x.xyz")],
           "missing_parent_unwritable": ["--csv", "/proc/maglev_dir/x.csv"]}[where]
    code, out, err = _main(capsys, *opt)
    assert code == 2
    line = _one_error_line(err)
    assert ("--csv" in line) or ("--plot" in line and "'.xyz'" in line and ".png" in line)


def test_a_failing_plot_leaves_the_old_csv_and_no_temporary(capsys, tmp_path, monkeypatch):
    """The CSV was overwritten before the plot failed; kills a non-atomic CSV write or a
    CSV renamed into place before the plot is written."""
    csv = tmp_path / "run.csv"
    csv.write_text("old\n")

    def broken_plot(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(plots, "plot_run", broken_plot)
    code, out, err = _main(capsys, "--csv", str(csv), "--plot", str(tmp_path / "run.png"))
    assert code == 2 and "No space left on device" in _one_error_line(err)
    assert csv.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.csv"]


def test_csv_and_plot_are_written(capsys, tmp_path):
    """Kills a writer that drops the rename (atomic_writer) or the plot: both files exist,
    the CSV has the contract header and one row per step, the summary names both."""
    csv, pdf = tmp_path / "sub" / "run.csv", tmp_path / "run.pdf"
    csv.parent.mkdir()  # an output's folder must exist (tests/test_cli_light.py)
    code, out, err = _main(capsys, "--csv", str(csv), "--plot", str(pdf))
    assert code == 0, err
    assert csv.read_text().splitlines()[0] == "t,x1,x2,x3,u,x1_ref"
    assert np.loadtxt(csv, delimiter=",", skiprows=1).shape == (501, 6)
    assert pdf.read_bytes().startswith(b"%PDF")
    assert str(csv) in out and str(pdf) in out
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.pdf", "sub"]


def test_without_csv_or_plot_prints_a_one_line_summary(capsys, tmp_path, monkeypatch):
    """--csv was required; kills a default output file (nothing may be written)."""
    monkeypatch.chdir(tmp_path)
    code, out, err = _main(capsys)
    assert code == 0 and err == ""
    assert len(out.strip().splitlines()) == 1 and out.startswith("completed: ")
    assert "501 rows (not written" in out
    assert list(tmp_path.iterdir()) == []


def test_csv_dash_writes_the_csv_to_stdout_and_the_summary_to_stderr(capsys):
    """Kills '-' taken as a file name, or the summary mixed into the CSV on stdout; the
    values are the API's (same run, independent writer)."""
    code, out, err = _main(capsys, "--csv", "-")
    assert code == 0
    data = np.loadtxt(io.StringIO(out), delimiter=",", skiprows=1)
    assert out.splitlines()[0] == "t,x1,x2,x3,u,x1_ref" and data.shape == (501, 6)
    ref = simulate("nested", "sine", (0.4, 0.0, 5.4655), t_final=0.5)
    np.testing.assert_allclose(data[:, 1:4], ref.x, rtol=1e-11, atol=1e-12)
    assert err.startswith("completed: ") and "-> stdout" in err


def _csv(capsys, tmp_path, name, *args):
    path = tmp_path / name
    code, out, err = _main(capsys, "--csv", str(path), *args)
    assert code in (0, 3), err
    return np.loadtxt(path, delimiter=",", skiprows=1)


def test_set_gain_and_plant_mean_what_the_api_means(capsys, tmp_path):
    """Kills --set applied to the wrong vector, absolute instead of relative plant values,
    or the perturbation applied to the controller's model too: the CSV equals the API
    run with the same inputs stated explicitly."""
    got = _csv(capsys, tmp_path, "a.csv", "--set", "gain.K=1.2", "--set", "plant.m=0.1",
               "--set", "ref.a=0.05", "--set", "Ts=0.005", "--set", "u_max=40")
    ref = simulate("nested", "sine", (0.4, 0.0, 5.4655), t_final=0.5,
                   gains=NestedGains(K=1.2), params=PAPER_PLANT.replace(m=PAPER_PLANT.m * (1 + 0.1)),
                   controller_params=PAPER_PLANT, reference_params=SineReference(a=0.05),
                   sample_period=0.005, u_max=40.0)
    assert got.shape == (len(ref.t), 6)
    np.testing.assert_allclose(got[:, 1:5], np.column_stack([ref.x, ref.u]), rtol=1e-11,
                               atol=1e-12)


def test_set_omega_equals_the_omega_option(capsys, tmp_path):
    """Kills --set gain.omega being ignored (the default omega = 1 would be used)."""
    a = _csv(capsys, tmp_path, "a.csv", "--set", "gain.omega=2")
    b = _csv(capsys, tmp_path, "b.csv", "--omega", "2")
    c = _csv(capsys, tmp_path, "c.csv")
    assert np.array_equal(a, b) and not np.array_equal(a, c)


def test_set_equilibrium_current(capsys, tmp_path):
    """x3_0=equilibrium must start at the current holding the beam at x1_0 (formula of
    eq. (1) at rest: alpha1 x3^2 / sin^2 x1 = alpha2 cos x1, written here); kills a
    --set that drops x3_0 or computes it at the default x1_0."""
    code = cli.main(["simulate", "--reference", "sine", "--t-final", "0.01", "--set",
                     "x1_0=0.3", "--set", "x2_0=0", "--set", "x3_0=equilibrium", "--csv",
                     str(tmp_path / "e.csv")])
    assert code == 0, capsys.readouterr().err
    row0 = np.loadtxt(tmp_path / "e.csv", delimiter=",", skiprows=1)[0]
    p = PAPER_PLANT
    x3 = math.sin(0.3) * math.sqrt(p.alpha2 * math.cos(0.3) / p.alpha1)
    assert row0[1] == pytest.approx(0.3) and row0[3] == pytest.approx(x3, rel=1e-11)


def _options(parser):
    return [a for a in parser._actions if a.option_strings and a.dest != "help"]


@pytest.mark.parametrize("command", ["simulate", "tune-omega", "codegen", "check-paper",
                                     "sweep", "sweeps"])
def test_every_option_help_states_its_default(command):
    """Issue 14.2: kills an option added without a default in its --help (on/off flags and
    required options have none)."""
    sub = cli.build_parser()._subparsers._group_actions[0].choices[command]
    text = sub.format_help()
    for a in _options(sub):
        if a.nargs == 0 or a.required:
            continue
        h = sub._get_formatter()._expand_help(a) if a.help else ""
        assert "default" in h, (command, a.dest, h)
    assert command != "simulate" or "--set NAME=VALUE" in text


def test_simulate_help_states_units():
    """Kills a unit dropped from the help of a dimensional option."""
    sub = cli.build_parser()._subparsers._group_actions[0].choices["simulate"]
    helps = {a.dest: a.help for a in _options(sub)}
    assert "rad, rad/s, A" in helps["x0"] and "horizon, s" in helps["t_final"]
    assert "RK4 step, s" in helps["dt"] and "period, s" in helps["sample_period"]
    assert "limit, V" in helps["u_max"] and "dimensionless" in helps["omega"]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_ctrl_c_stops_a_long_run_at_once(tmp_path, signum):
    """Ctrl-C during a long run was a KeyboardInterrupt traceback once the C call returned
    (6 s later).  The program is started on a 10,000-s run (10 million steps, several
    seconds of C); SIGINT 1 s after it is ready must end it with 130, no traceback, no
    CSV and no temporary, at once: within 2 s (0.06 s measured idle; 2 s is 30 times that,
    so a loaded machine passes, while waiting for the C call costs the run's remaining
    seconds).  Kills the worker thread (the signal would wait for the C call), the 130
    handler, or the immediate exit.  SIGTERM (a process manager's stop) is handled alike
    and ends with 143 (issue 26): without its handler the process dies by the signal."""
    csv = tmp_path / "never.csv"
    # everything main() imports is imported before 'ready' (on a loaded machine the imports
    # alone can take a second), so that the signal lands in the run
    code = ("import sys; from maglev_sym import cli; from maglev_sym.runtime import simulation; "
            "from maglev_sym.reports import plots; from maglev_sym.runtime.bindings "
            "import load_library; load_library(); cli.build_parser(); print('ready', flush=True); "
            f"sys.argv = ['maglev-sym', 'simulate', '--reference', 'sine', '--x0', '0.4', "
            f"'0', '5.4655', '--t-final', '10000', '--csv', {str(csv)!r}]; sys.exit(cli.main())")
    # the default SIGINT disposition in the child, even under a runner that ignores SIGINT
    # (an ignored SIGINT is inherited, and Python then installs no KeyboardInterrupt handler)
    p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        assert p.stdout.readline().strip() == "ready"
        time.sleep(1.0)
        t0 = time.monotonic()
        p.send_signal(signum)
        rc = p.wait(timeout=30)
        elapsed = time.monotonic() - t0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    err = p.stderr.read()
    assert rc == 128 + signum, err
    assert "Traceback" not in err and "interrupted" in err
    assert elapsed < 2.0, f"exited {elapsed:.3f} s after signal {signum}"
    assert os.listdir(tmp_path) == []


def test_no_compiler_and_no_library_is_one_line_exit_2(tmp_path):
    """Kills a CompilerNotFoundError (a RuntimeError) that reaches the user as a traceback:
    with no C compiler on PATH and an empty library cache, ``simulate`` says so in one
    line and exits 2 (issue 26)."""
    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env["PATH"] = str(tmp_path / "bin")  # no cc, gcc or clang there
    env["MAGLEV_SYM_BUILD_DIR"] = str(tmp_path / "cache")
    p = subprocess.run([sys.executable, "-m", "maglev_sym", *BASE], env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "simulate: error: no C compiler found" in lines[0], p.stderr


def test_a_generated_folder_without_sources_is_one_line_exit_2(tmp_path):
    """``$MAGLEV_SYM_GENERATED`` pointing at a folder without the C sources was a
    FileNotFoundError traceback, exit 1 (issue 26): one line naming the missing files and
    what to do, exit 2.  Kills MissingSourcesError not being a LibraryUnavailableError."""
    (tmp_path / "gen").mkdir()
    env = dict(os.environ, MAGLEV_SYM_GENERATED=str(tmp_path / "gen"),
               MAGLEV_SYM_BUILD_DIR=str(tmp_path / "cache"))
    p = subprocess.run([sys.executable, "-m", "maglev_sym", *BASE], env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "simulate: error: missing C sources" in lines[0], p.stderr
    assert str(tmp_path / "gen") in lines[0] and "make codegen" in lines[0]


@pytest.fixture
def full_disk(tmp_path):
    """A folder on a 256 kB tmpfs: a disk too small for the library (about 1 MB)."""
    disk = tmp_path / "disk"
    disk.mkdir()
    p = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=256k", "tmpfs", str(disk)],
                       capture_output=True, text=True)
    if p.returncode != 0:
        pytest.skip(f"cannot mount a small tmpfs here (needs root): {p.stderr.strip()}")
    try:
        yield disk
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True)


def test_a_build_cache_on_a_full_disk_is_one_line_exit_2(full_disk):
    """The cache on a full disk: the linker's "No space left on device" came out as a
    RuntimeError traceback with the whole compiler command (issue 26).  Now one line
    naming the folder and the way out, exit 2, and nothing left in the cache but its lock
    (no partial library, no .build.* folder).  Kills the ENOSPC translation."""
    cache = full_disk / "cache"
    env = dict(os.environ, MAGLEV_SYM_BUILD_DIR=str(cache))
    p = subprocess.run([sys.executable, "-m", "maglev_sym", *BASE], env=env,
                       capture_output=True, text=True, timeout=600)
    assert p.returncode == 2, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "simulate: error: no space left" in lines[0], p.stderr
    assert str(cache) in lines[0] and "MAGLEV_SYM_BUILD_DIR" in lines[0]
    assert sorted(f.name for f in cache.iterdir()) == [".lock"]


@pytest.mark.parametrize("plot", ["./x.png", "sub/../x.png", "link.png"])
def test_csv_and_plot_naming_one_file_are_refused(capsys, tmp_path, monkeypatch, plot):
    """``--csv x.png --plot ./x.png`` was not seen as one file (a string compare): the plot
    replaced the table (issue 26).  Kills the string compare."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sub").mkdir()
    (tmp_path / "x.png").write_bytes(b"")
    (tmp_path / "link.png").symlink_to(tmp_path / "x.png")
    code, out, err = _main(capsys, "--csv", "x.png", "--plot", plot)
    assert code == 2 and "name the same file" in _one_error_line(err)


@pytest.mark.parametrize("seconds", ["-1", "0", "inf", "nan"])
def test_fuzz_seconds_must_be_positive_and_finite(capsys, seconds):
    """``embedded fuzz --seconds -1`` started an unlimited fuzz (libFuzzer's -max_total_time
    <= 0 is no limit); refused by the parser now (exit 2, before any build)."""
    with pytest.raises(SystemExit) as e:
        cli.main(["embedded", "fuzz", "--seconds", seconds])
    assert e.value.code == 2
    assert "--seconds: must be a finite number > 0" in capsys.readouterr().err
