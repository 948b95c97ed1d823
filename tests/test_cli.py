"""The command line as a user runs it (subprocess): CSV contract, exit codes, messages."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

X0_OK = ["0.4", "0", "5.4655"]  # the equilibrium current at 0.4 rad, 4 digits


def run(*args):
    return subprocess.run([sys.executable, "-m", "maglev_sym", *args], capture_output=True,
                          text=True, timeout=600)


def test_simulate_writes_csv_with_contract_header_and_exit_0(tmp_path):
    csv, png = tmp_path / "run.csv", tmp_path / "run.png"
    p = run("simulate", "--controller", "nested", "--reference", "sine", "--x0", *X0_OK,
            "--t-final", "2", "--dt", "0.001", "--csv", str(csv), "--plot", str(png))
    assert p.returncode == 0, p.stderr
    lines = csv.read_text().splitlines()
    assert lines[0] == "t,x1,x2,x3,u,x1_ref"
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data.shape == (2001, 6)
    assert data[0, 0] == 0.0 and data[-1, 0] == pytest.approx(2.0)
    np.testing.assert_allclose(data[0, 1:4], [0.4, 0.0, 5.4655])
    assert png.stat().st_size > 10_000


def test_simulate_exit_3_with_reason_and_time_when_trajectory_leaves_admissible_set(tmp_path):
    csv = tmp_path / "paper.csv"
    p = run("simulate", "--controller", "nested", "--reference", "bezier", "--x0", "-0.1", "0",
            "0.5", "--t-final", "10", "--dt", "0.001", "--csv", str(csv))
    assert p.returncode == 3
    assert "zero_current" in p.stderr and "t = 1.15" in p.stderr
    data = np.loadtxt(csv, delimiter=",", skiprows=1)
    assert data[-1, 0] < 1.16  # nothing after the stop


@pytest.mark.parametrize("args", [
    ["--controller", "pid"],
    ["--dt", "-1"],
    ["--dt", "abc"],
    ["--x0", "0.1", "0"],
    ["--t-final", "1.0005"],
    ["--x0", "0.1", "nan", "1"],
])
def test_simulate_bad_arguments_exit_2_without_traceback(tmp_path, args):
    base = {"--controller": ["nested"], "--reference": ["sine"], "--x0": X0_OK,
            "--t-final": ["1"], "--dt": ["0.001"], "--csv": [str(tmp_path / "x.csv")]}
    given = {}
    key = None
    for a in args:
        if a.startswith("--"):
            key = a
            given[key] = []
        else:
            given[key].append(a)
    base.update(given)
    argv = ["simulate"] + [tok for k, v in base.items() for tok in [k, *v]]
    p = run(*argv)
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert "Traceback" not in p.stderr and "error" in p.stderr


def test_omega_option_changes_the_controller(tmp_path):
    a, b = tmp_path / "a.csv", tmp_path / "b.csv"
    base = ["simulate", "--reference", "bezier", "--x0", "-0.1", "0", "0.5", "--t-final", "10"]
    assert run(*base, "--csv", str(a)).returncode == 3
    p = run(*base, "--omega", "2", "--csv", str(b))
    assert p.returncode == 0, p.stderr


def test_simulate_choices_are_the_registries():
    from maglev_sym import cli
    from maglev_sym.controllers import controllers
    from maglev_sym.references import REFERENCES

    sim = cli.build_parser()._subparsers._group_actions[0].choices["simulate"]
    opts = {a.dest: a for a in sim._actions}
    assert list(opts["controller"].choices) == list(controllers())
    assert list(opts["reference"].choices) == list(REFERENCES)


def test_version_and_every_job_is_a_subcommand():
    import maglev_sym

    p = run("--version")
    assert p.returncode == 0 and p.stdout.strip() == f"maglev-sym {maglev_sym.__version__}"
    top = run("--help").stdout
    for cmd in ("codegen", "check-paper", "simulate", "tune-omega", "sweep", "sweeps",
                "embedded", "bench", "demo"):
        assert f"\n    {cmd}" in top, cmd


def _help(*cmd):
    return " ".join(run(*cmd, "--help").stdout.split())  # argparse wraps at the terminal width


def test_help_states_defaults_and_units():
    text = _help("simulate")
    assert "RK4 step, s (default: 0.001)" in text and "horizon, s (default: 10.0)" in text
    assert "(default: nested)" in text and "voltage limit, V (default: none)" in text
    assert "(dimensionless) (default: 20.0)" in _help("tune-omega")
    assert "fuzzing time, s (default: 30.0)" in _help("embedded", "fuzz")


def test_unknown_option_exit_2(tmp_path):
    p = run("codegen", "--out", str(tmp_path), "--bogus")
    assert p.returncode == 2 and "unrecognized arguments: --bogus" in p.stderr


def test_embedded_subcommand_calls_the_embedded_functions(monkeypatch):
    from maglev_sym import cli
    from maglev_sym.cli import embedded
    from maglev_sym.embedded.toolchain import ToolMissingError

    seen = []
    monkeypatch.setattr(embedded, "cmd_fuzz", lambda a: seen.append(a) or 1)
    assert cli.main(["embedded", "--build-dir", "/tmp/b", "fuzz", "--seconds", "3"]) == 1
    assert seen[0].seconds == 3.0 and seen[0].build_dir == "/tmp/b"

    def missing(args):
        raise ToolMissingError("no qemu")

    monkeypatch.setattr(embedded, "cmd_pil", missing)
    assert cli.main(["embedded", "pil", "--target", "cortex-m3"]) == 2


def test_sweeps_subcommand_calls_the_report(monkeypatch):
    from maglev_sym import cli
    from maglev_sym.cli import sweeps as sweeps_command

    seen = []
    monkeypatch.setattr(sweeps_command, "run", lambda a: seen.append(a) or 0)
    assert cli.main(["sweeps", "--full", "--figures", "f"]) == 0
    assert seen[0].full and seen[0].figures == "f" and seen[0].docs == "docs"


def test_bench_outside_a_checkout_is_a_clear_error(monkeypatch, tmp_path, capsys):
    from maglev_sym import cli
    from maglev_sym.cli import bench

    monkeypatch.setattr(bench, "bench_script", lambda: tmp_path / "benchmarks" / "run.py")
    assert cli.main(["bench", "--quick"]) == 2
    assert "source checkout" in capsys.readouterr().err


def test_bench_forwards_its_options(monkeypatch, tmp_path):
    from maglev_sym import cli
    from maglev_sym.cli import bench

    script = tmp_path / "run.py"
    out = tmp_path / "argv.txt"
    script.write_text(f"import sys; open({str(out)!r}, 'w').write(' '.join(sys.argv[1:]))\n")
    monkeypatch.setattr(bench, "bench_script", lambda: script)
    assert cli.main(["bench", "--quick", "--reps", "7"]) == 0
    assert out.read_text() == "--quick --reps 7"
