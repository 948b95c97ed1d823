"""Every option of every subcommand attacked (issue 26, "Every bad input: one line, exit 2").

The table is generated from the parser itself (:func:`maglev_sym.cli.build_parser`): each
option is attacked by what it is, its ``type`` (a number type: malformed, empty, NaN,
infinite, overflowing, out-of-range text), its ``choices``, its number of values, or, for
an option of free text, what it declares it ``holds`` (an output file or folder: missing
folder, a file where a folder is wanted and the reverse; an input file: missing, a folder,
not UTF-8, malformed JSON; names and assignments: unknown, malformed).  A new option is
attacked without editing this file; one that declares nothing fails
``test_every_option_is_attacked``.

Each attack must end with exit status 2 and exactly one line on stderr that names the
option, before any work: the command runs in this process with its work entry points
(simulation, sweeps, code generation, the paper check, compilers...) replaced by a
tripwire, so an input refused only after the work fails here at once instead of running
for minutes.  No attack may leave a file.

Mutants killed: argparse's usage block back in ``Parser.error``; a type function that
accepts NaN, infinity or a negative count; an output check moved after the work (the
tripwire); folders created before the last one is checked; a traceback on a malformed
spec file.
"""

from __future__ import annotations

import argparse
import importlib
import inspect
import pkgutil
import subprocess
from pathlib import Path

import pytest

import maglev_sym
from maglev_sym import cli
from maglev_sym.cli.common import HOLDS

#: attacks of an option by the name of its argparse type (none of these may be accepted)
BY_TYPE = {
    "positive_float": ["abc", "", "nan", "inf", "-inf", "0", "-1", "1e400", "0x10"],
    "finite_float": ["abc", "", "nan", "inf", "-inf", "1e400", "1,5"],
    "positive_int": ["abc", "", "1.5", "0", "-1", "1e3"],
    "nonnegative_int": ["abc", "", "1.5", "-1", "1e3"],
    "float": ["abc", "", "1,5"],
    "int": ["abc", "", "1.5", "1e3"],
}

#: attacks of a free-text option by what it holds (paths relative to the test's folder)
BY_HOLDS = {
    "output file": ["missing/x.csv", "a_file/x.csv", "a_folder", ""],
    "output folder": ["a_file", "missing/sub", ""],
    "input file": ["missing.json", "a_folder", "binary.json", "truncated.json",
                   "list.json", ""],
    "names": ["no_such_name"],
    "assignment": ["no-equals-sign", "=1", "no.such.name=1", "x1_0=abc", "x1_0="],
    # an address is valid only if something answers there: checked by connecting, which is
    # the work itself; not attacked here (a wrong one is one line: tests/test_sweep.py)
    "address": [],
}

#: a valid value for a required option that is not the one attacked
VALID_REQUIRED = {"output file": "ok.csv"}

#: the functions that do a command's work: an attack must be refused before any runs
WORK = ("generate", "run_checks", "simulate", "run_sweep", "load_library", "build_library",
        "smallest_omega", "smallest_omegas", "run_all", "run_experiments", "write_report",
        "run_pil", "run_step_pil", "region_of_attraction", "voltage_region")

SKIP_ACTIONS = (argparse._HelpAction, argparse._VersionAction, argparse._SubParsersAction,
                argparse._StoreTrueAction, argparse._StoreFalseAction)


class ReachedWork(BaseException):
    """Raised by a work entry point during an attack: the input was not refused first."""


def _commands(parser=None, path=()):
    """``(path, parser)`` of every (sub)command that takes options, e.g. ``("embedded",
    "report")``."""
    parser = parser or cli.build_parser()
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*path, name), sub
                yield from _commands(sub, (*path, name))


def _subcommand_of(parser) -> list[str]:
    """A subcommand to name after ``parser``'s options, if it needs one (embedded CHECK)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction) and action.required:
            return [sorted(action.choices)[0]]
    return []


def _attacks(action) -> list[list[str]]:
    """The values (one list of words per attack) that ``action`` must refuse."""
    n = action.nargs if isinstance(action.nargs, int) else 1
    if action.choices is not None:
        base = ["no_such_choice"]
    elif action.type is not None:
        base = BY_TYPE[getattr(action.type, "__name__", repr(action.type))]
    else:
        base = BY_HOLDS[action.holds]
    out = [[v, *["0"] * (n - 1)] for v in base]
    if n > 1:
        out.append(["0"] * (n - 1))  # one value too few
    return out


def _cases():
    cases = []
    for path, parser in _commands():
        for action in parser._actions:
            if isinstance(action, SKIP_ACTIONS) or not action.option_strings:
                continue
            for values in _attacks(action):
                cases.append(pytest.param(path, action.option_strings[0], values,
                                          id=f"{' '.join(path)} {action.option_strings[0]} "
                                             f"{' '.join(values)!r}"))
    return cases


def test_every_option_is_attacked():
    """An option with no type, no choices and no declared ``holds`` (or a type with no
    attacks above) would escape the table: say what it holds in its add_argument."""
    unattacked = []
    for path, parser in _commands():
        for action in parser._actions:
            if isinstance(action, SKIP_ACTIONS) or not action.option_strings:
                continue
            typed = action.type is not None and getattr(action.type, "__name__", "") in BY_TYPE
            declared = getattr(action, "holds", None) in HOLDS
            if action.choices is None and not typed and not declared:
                unattacked.append(f"{' '.join(path)} {action.option_strings[0]}")
    assert unattacked == [], f"options without an attack table: {unattacked}"
    assert len(_cases()) > 150


@pytest.fixture(scope="module")
def every_module():
    """Every module of the package imported, so that the tripwires replace the work
    functions where the commands will look them up."""
    for info in pkgutil.walk_packages(maglev_sym.__path__, "maglev_sym."):
        if not info.name.endswith("__main__"):
            importlib.import_module(info.name)


@pytest.fixture
def tripwires(monkeypatch, every_module):
    import sys

    def tripwire(name):
        def reached(*args, **kwargs):
            raise ReachedWork(name)
        return reached

    for mod_name, mod in list(sys.modules.items()):
        if not mod_name.startswith("maglev_sym") or mod is None:
            continue
        for name in WORK:
            obj = getattr(mod, name, None)
            if inspect.isfunction(obj):
                monkeypatch.setattr(mod, name, tripwire(f"{mod_name}.{name}"))
    monkeypatch.setattr(subprocess, "Popen", tripwire("subprocess.Popen"))


@pytest.mark.parametrize("path,option,values", _cases())
def test_a_bad_value_is_one_line_exit_2_before_any_work(path, option, values, tmp_path,
                                                        monkeypatch, capsys, tripwires):
    (tmp_path / "a_file").write_text("x\n")
    (tmp_path / "a_folder").mkdir()
    (tmp_path / "binary.json").write_bytes(b"\xff\xfe{\x00")
    (tmp_path / "truncated.json").write_text('{"controller": ["nes')
    (tmp_path / "list.json").write_text("[1, 2]")
    for default in ("docs", "figures"):  # the default folders of the other options exist
        (tmp_path / default).mkdir()
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    monkeypatch.chdir(tmp_path)
    parser = dict(_commands())[path]
    argv = [*path, option, *values]
    for action in parser._actions:  # the other required options, valid
        if action.required and action.option_strings and option not in action.option_strings:
            argv += [action.option_strings[0], VALID_REQUIRED[action.holds]]
    argv += _subcommand_of(parser)
    try:
        status = cli.main(argv)
    except SystemExit as exc:
        status = exc.code
    except ReachedWork as exc:
        pytest.fail(f"{argv} was not refused before the work: it reached {exc}")
    out, err = capsys.readouterr()
    lines = err.strip().splitlines()
    assert status == 2, f"{argv}: exit {status}; stderr: {err[-2000:]}"
    assert len(lines) == 1, f"{argv}: stderr is not one line:\n{err}"
    names = {option, *(o for o in parser._option_string_actions if
                       parser._option_string_actions[o] is parser._option_string_actions[option])}
    dest = parser._option_string_actions[option].dest
    assert "error:" in lines[0] and (any(n in lines[0] for n in names) or dest in lines[0]), (
        f"{argv}: the line does not name {option}: {lines[0]}")
    assert "Traceback" not in err and out == "", out
    assert sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*")) == before
    assert Path.cwd() == tmp_path
