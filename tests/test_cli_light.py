"""A light start and a clean command line (issue 24, items 5 and 7).

* ``import maglev_sym``, ``maglev-sym --version`` and ``--help`` import neither SymPy nor
  CasADi (checked on the modules the interpreter imported, never on a time);
* ``check-paper`` prints its report and writes a file only with ``--out``;
* a missing parent folder of an output file is an error (exit 2, one line), never
  created;
* a reader that closes the standard output early (``| head -1``) ends the program quietly
  with status 141 (128 + SIGPIPE, what a shell reports for a C tool in the same place).

Each docstring names the bug or mutant the test kills.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import maglev_sym
from maglev_sym import cli

#: the libraries only derivation and code generation need
HEAVY = ("sympy", "casadi")
#: the console script of this interpreter's environment (absent when run from a bare checkout)
SCRIPT = Path(sys.executable).with_name("maglev-sym")


def _imported(*argv) -> tuple[subprocess.CompletedProcess, set[str]]:
    """Run ``python -X importtime ARGV``; the process and every module it imported."""
    p = subprocess.run([sys.executable, "-X", "importtime", *argv], capture_output=True,
                       text=True, timeout=300)
    names = {ln.rsplit("|", 1)[1].strip() for ln in p.stderr.splitlines()
             if ln.startswith("import time:") and "|" in ln}
    return p, names


def _heavy(names: set[str]) -> list[str]:
    return sorted(n for n in names if n.split(".")[0] in HEAVY)


def test_the_import_check_sees_a_heavy_import():
    """Control: the reader of ``-X importtime`` finds SymPy where it is imported (kills
    a parser that sees no module, which would pass every test below)."""
    p, names = _imported("-c", "import maglev_sym.runtime.simulation")
    assert p.returncode == 0, p.stderr[-2000:]
    assert "sympy" in names and "maglev_sym.runtime.simulation" in names


def test_import_maglev_sym_loads_neither_sympy_nor_casadi():
    """Kills an eager import of the public API in ``maglev_sym/__init__.py`` (it loaded
    SymPy and CasADi: about 1 s, 2 s at load)."""
    code = ("import sys, maglev_sym; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('sympy', 'casadi')))")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=300)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == "[]"


@pytest.mark.parametrize("call", [
    "maglev_sym.simulate('nested', 'sine', (0.4, 0.0, 5.4655), t_final=0.05)",
    "maglev_sym.simulate('nested_integral', 'sine', (0.4, 0.0, 5.4655), t_final=0.05, "
    "backend='python')",
    "__import__('maglev_sym.sweeps', fromlist=['run_sweep']).run_sweep("
    "{'t_final': 0.05}, workers=1, progress=False)",
    "maglev_sym.simulate('nested', 'sine', (0.4, 0.0, 5.4655), t_final=0.05).to_pandas()",
], ids=["simulate", "python-twin", "sweep", "to_pandas"])
def test_simulating_never_loads_casadi(call):
    """The runtime needs CasADi only to generate code or to build a casadi.Function
    (issue 24 item 5): simulate (C and the Python twin), sweeps and the tables run without
    it.  Kills an eager codegen package (its __init__ loaded the C printers and CasADi
    for any codegen stage the twin imports) and simulation importing the CasADi interop
    for to_pandas."""
    code = f"import sys, maglev_sym; {call}; print('casadi' in sys.modules)"
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    assert p.stdout.strip().splitlines()[-1] == "False"


PROGRAMS = {"python -m maglev_sym": ["-m", "maglev_sym"]}
if SCRIPT.is_file():
    PROGRAMS["maglev-sym"] = [str(SCRIPT)]
COMMANDS = {f"{name} {opt}": [*argv, opt] for name, argv in PROGRAMS.items()
            for opt in ("--version", "--help")}


@pytest.mark.parametrize("argv", list(COMMANDS.values()), ids=list(COMMANDS))
def test_version_and_help_load_neither_sympy_nor_casadi(argv):
    """Kills a subcommand module that imports its implementation at module level, or a
    top-level parser that builds every subcommand (their options list the registries,
    which load SymPy)."""
    p, names = _imported(*argv)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "maglev_sym.cli" in names
    assert _heavy(names) == []


def test_the_version_is_the_declared_one():
    """Kills a version string read from anywhere but ``maglev_sym/spec/version.py``."""
    from maglev_sym.spec.version import __version__

    p = subprocess.run([sys.executable, "-m", "maglev_sym", "--version"],
                       capture_output=True, text=True, timeout=300)
    assert p.stdout.strip() == f"maglev-sym {__version__}"
    assert maglev_sym.__version__ == __version__


def test_every_public_name_is_its_defining_modules_object():
    """The lazy ``__getattr__`` of the package: kills a name mapped to the wrong module or
    object, a name missing from ``dir()``, or an unknown name that does not raise."""
    import maglev_sym.runtime.firmware_bindings as firmware_bindings
    import maglev_sym.runtime.parameters as parameters
    import maglev_sym.runtime.sensor as sensor
    import maglev_sym.runtime.simulation as simulation
    import maglev_sym.symbolic.equilibrium as equilibrium

    home = {"simulate": simulation, "SimulationResult": simulation,
            "equilibrium_state": equilibrium, "SensorModel": sensor,
            "FirmwareController": firmware_bindings}
    for name in maglev_sym.__all__:
        if name == "__version__":
            continue
        module = home.get(name, parameters)
        assert getattr(maglev_sym, name) is getattr(module, name), name
        assert name in dir(maglev_sym)
    ns: dict = {}
    exec("from maglev_sym import *", ns)
    assert set(maglev_sym.__all__) - {"__version__"} <= set(ns)
    with pytest.raises(AttributeError, match="no attribute 'simulat'"):
        maglev_sym.simulat  # noqa: B018


def _subcommands(parser):
    action = parser._subparsers._group_actions[0]
    return {c.dest: c.help for c in action._choices_actions}


def test_the_light_parser_lists_every_subcommand_with_its_help():
    """``--help`` is built without the subcommands' options; kills a light listing that
    drops, renames or re-words a subcommand of the full parser."""
    full, light = _subcommands(cli.build_parser()), _subcommands(cli.build_parser(""))
    assert list(light) == list(full) and light == full
    assert len(full) == len(cli.COMMANDS)
    p = subprocess.run([sys.executable, "-m", "maglev_sym", "--help"], capture_output=True,
                       text=True, timeout=300, env={**os.environ, "COLUMNS": "1000"})
    text = " ".join(p.stdout.split())  # one line per subcommand: argparse wraps at COLUMNS
    for name, text_help in full.items():
        assert f"{name} {' '.join(text_help.split())}" in text, name


@pytest.mark.parametrize("argv,message", [(["bogus"], "invalid choice: 'bogus'"),
                                          ([], "required: COMMAND")])
def test_an_unknown_or_missing_subcommand_is_exit_2(capsys, argv, message):
    """Kills a light parser that accepts a name it has no subcommand for."""
    with pytest.raises(SystemExit) as e:
        cli.main(argv)
    assert e.value.code == 2 and message in capsys.readouterr().err


# ------------------------------------------------------------------------ check-paper
class _Fake:
    """run_checks, report_table, report_markdown replaced (the real checks take minutes)."""

    def __init__(self, monkeypatch):
        import maglev_sym.paper.check as check
        import maglev_sym.paper.check_report as report

        self.calls = 0
        monkeypatch.setattr(check, "run_checks", self.run_checks)
        monkeypatch.setattr(report, "report_table", lambda r: "TABLE " + r[0])
        monkeypatch.setattr(report, "report_markdown", lambda r: "# MARKDOWN " + r[0] + "\n")

    def run_checks(self):
        self.calls += 1
        return ["ok"]


def test_check_paper_prints_and_writes_nothing(capsys, tmp_path, monkeypatch):
    """It wrote docs/paper-check.md into the current folder (a docs/ folder there tempts
    it); kills any default report file."""
    fake = _Fake(monkeypatch)
    (tmp_path / "docs").mkdir()
    monkeypatch.chdir(tmp_path)
    assert cli.main(["check-paper"]) == 0
    out = capsys.readouterr().out
    assert fake.calls == 1 and "TABLE ok" in out and "wrote" not in out
    assert [p.name for p in tmp_path.rglob("*")] == ["docs"]


@pytest.mark.parametrize("option", ["--out", "--write"])
def test_check_paper_out_writes_the_markdown_report(capsys, tmp_path, monkeypatch, option):
    """Kills an --out that is ignored or writes the table instead of the report; --write
    (its old name) still works."""
    _Fake(monkeypatch)
    out = tmp_path / "check.md"
    assert cli.main(["check-paper", option, str(out)]) == 0
    assert out.read_text() == "# MARKDOWN ok\n"
    assert f"wrote {out}" in capsys.readouterr().out


# ------------------------------------------------------------------------ parent folders
SIM = ["simulate", "--t-final", "0.1"]


@pytest.mark.parametrize("argv", [
    SIM + ["--csv", "{missing}/x.csv"],
    SIM + ["--plot", "{missing}/x.png"],
    ["check-paper", "--out", "{missing}/check.md"],
    ["compare", "--docs", "{missing}/C.md", "--figures", "{tmp}"],
    ["compare", "--docs", "{tmp}/C.md", "--figures", "{missing}"],
    ["codegen", "--out", "{missing}"],
    ["embedded", "report", "--out", "{missing}/E.md"],
], ids=["csv", "plot", "check-paper", "compare-docs", "compare-figures", "codegen",
        "embedded-report"])
def test_a_missing_parent_folder_is_exit_2_and_not_created(capsys, tmp_path, monkeypatch,
                                                           argv):
    """``--csv /nonexistent/x.csv`` silently created the folder; kills any
    ``create_parent`` left in an output check (the work is replaced by a failure: the
    check comes first)."""
    import maglev_sym.analysis.compare as compare
    import maglev_sym.codegen as codegen
    import maglev_sym.embedded.report as embedded_report
    import maglev_sym.runtime.simulation as simulation

    fake = _Fake(monkeypatch)
    monkeypatch.setattr(simulation, "simulate", lambda **kw: pytest.fail("ran"))
    monkeypatch.setattr(compare, "run_all", lambda *a, **k: pytest.fail("ran"))
    monkeypatch.setattr(codegen, "generate", lambda *a, **k: pytest.fail("ran"))
    monkeypatch.setattr(embedded_report, "write_report", lambda *a, **k: pytest.fail("ran"))
    missing = tmp_path / "missing" / "deeper"
    argv = [a.format(missing=missing, tmp=tmp_path) for a in argv]
    assert cli.main(argv) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and "error:" in lines[0] and "does not exist" in lines[0], lines
    assert not (tmp_path / "missing").exists() and fake.calls == 0


def test_a_folder_option_makes_one_folder_as_mkdir_does(tmp_path):
    """Kills an ``mkdir -p`` (parents made silently) and a refusal of a new folder whose
    parent exists (``--figures new`` in the current folder must work)."""
    from maglev_sym.cli.common import output_folder
    from maglev_sym.files.atomic_io import OutputPathError

    assert output_folder(tmp_path / "new", "--figures") == tmp_path / "new"
    assert (tmp_path / "new").is_dir()
    assert output_folder(tmp_path / "new", "--figures") == tmp_path / "new"  # exists: fine
    with pytest.raises(OutputPathError, match="--docs: folder .* does not exist"):
        output_folder(tmp_path / "a" / "b", "--docs")
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputPathError, match="not a folder"):
        output_folder(tmp_path / "file", "--tables")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["file", "new"]


# ------------------------------------------------------------------------ closed stdout
@pytest.mark.skipif(shutil.which("bash") is None or shutil.which("head") is None,
                    reason="needs bash and head")
def test_a_closed_stdout_ends_quietly_with_status_141(tmp_path):
    """``simulate --csv - | head -1`` printed 'Broken pipe' and exited 2.  The CSV (10,001
    rows, about 0.8 MB) is far larger than a pipe's buffer, so the writer is still writing
    when head exits.  Kills a BrokenPipeError reported as an error, a traceback or the
    interpreter's 'Exception ignored' at exit, and any status but 141."""
    err = tmp_path / "err.txt"
    script = (f'"{sys.executable}" -m maglev_sym simulate --csv - 2>"{err}" | head -1; '
              'echo "status ${PIPESTATUS[0]}"')
    p = subprocess.run(["bash", "-c", script], capture_output=True, text=True, timeout=300,
                       cwd=tmp_path)
    assert p.stdout.splitlines() == ["t,x1,x2,x3,u,x1_ref", "status 141"], (p.stdout,
                                                                             err.read_text())
    assert err.read_text() == ""


def test_codegen_without_casadi_is_one_line_exit_2(tmp_path):
    """CasADi is the ``codegen`` extra (issue 24 item 5): without it, ``maglev-sym
    codegen`` says what to install in one line, exit 2, before writing anything (an
    ImportError traceback otherwise)."""
    code = ("import sys; sys.modules['casadi'] = None; from maglev_sym.cli import main; "
            f"sys.argv = ['maglev-sym', 'codegen', '--out', {str(tmp_path / 'gen')!r}]; "
            "sys.exit(main())")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 2, p.stderr[-2000:]
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1 and "pip install 'maglev_sym[codegen]'" in lines[0], p.stderr
    assert list(tmp_path.iterdir()) == []
