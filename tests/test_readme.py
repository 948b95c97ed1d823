"""The README shows before it tells, and its examples run: the Python example (no magic
number, its printed result as its comment says), the command line, the links; the C
example of docs/C_API.md compiles with the strict flags and runs against generated/."""

from __future__ import annotations

import ast
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from maglev_sym.runtime.bindings import load_library
from maglev_sym.runtime.build import STRICT_FLAGS, default_generated_dir, find_compiler
from maglev_sym.runtime.parameters import PAPER_NESTED, PAPER_PLANT, SineReference

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
#: the most words the README may have (issue 23, item 6), counted as ``wc -w`` counts
MAX_WORDS = 1200


def _blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.*?)^```", text, re.S | re.M)


def _section(text: str, heading: str) -> str:
    m = re.search(rf"^## {re.escape(heading)}\n(.*?)(?=^## |\Z)", text, re.S | re.M)
    assert m, f"README.md has no section '## {heading}'"
    return m.group(1)


def _env() -> dict[str, str]:
    path = os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))
    return {**os.environ, "PYTHONPATH": path, "MPLBACKEND": "Agg"}


def test_readme_shows_first_and_is_short():
    """A figure before any text, the two commands, Python, the command line, then the
    links; at most MAX_WORDS words, code included."""
    assert len(README.split()) <= MAX_WORDS, f"README.md: {len(README.split())} words"
    body = [ln for ln in README.splitlines() if ln.strip() and not ln.startswith("# ")]
    fig = re.fullmatch(r"!\[[^\]]+\]\((figures/[\w.-]+\.png)\)", body[0])
    assert fig, f"README.md does not start with a figure: {body[0]!r}"
    assert (ROOT / fig.group(1)).is_file()
    headings = re.findall(r"^## (.+)$", README, re.M)
    assert headings == ["Two commands", "Python", "Command line", "Documentation"], headings
    commands = _blocks(_section(README, "Two commands"), "sh")
    assert len(commands) == 1
    assert [ln.split()[:2] for ln in commands[0].splitlines()] == [["make", "demo"],
                                                                   ["make", "test"]]
    assert len(_blocks(_section(README, "Command line"), "sh")[0].splitlines()) <= 3
    assert "<!-- make bench" not in README     # the speed summary lives in docs/BENCHMARKS.md


def test_readme_python_example_runs_and_prints_what_it_says():
    """At most 6 lines, the initial state from the API (no number to copy), and its output
    equal to its comment to the digits the comment shows."""
    blocks = _blocks(README, "python")
    assert len(blocks) == 1
    code = blocks[0]
    assert len(code.rstrip("\n").splitlines()) <= 6
    assert "ms.equilibrium_state(" in code
    statements = "\n".join(ln.split("#")[0] for ln in code.splitlines())
    assert not re.search(r"\d\.\d{3,}", statements), "a magic number in the example"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          env=_env(), timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    status, _, printed = proc.stdout.strip().partition(" ")
    comment = code.rstrip().splitlines()[-1].split("#", 1)[1].strip()
    assert status == comment.split()[0] == "completed"
    got = ast.literal_eval(printed)
    shown = re.findall(r"'(\w+)': ([-+\d.e]+)", comment)
    assert shown and {"final_error", "rms_error", "max_abs_u", "energy"} <= got.keys()
    for key, value in shown:
        digits = len(re.sub(r"e.*|[-+.]", "", value).lstrip("0"))
        assert f"{got[key]:.{digits}g}" == f"{float(value):.{digits}g}", (key, got[key], value)


def _commands(block: str) -> list[list[str]]:
    """The commands of a shell block: continuation lines joined, comments dropped."""
    joined = block.replace("\\\n", " ")
    return [shlex.split(ln, comments=True) for ln in joined.splitlines()
            if shlex.split(ln, comments=True)]


def test_readme_command_line_runs(tmp_path):
    """Every command of the README's command-line block exits 0 (``.venv/bin/maglev-sym``
    run as ``python -m maglev_sym``); the run writes its CSV and plot and completes."""
    commands = _commands(_blocks(_section(README, "Command line"), "sh")[0])
    assert commands
    for argv in commands:
        assert Path(argv[0]).name == "maglev-sym", argv
        proc = subprocess.run([sys.executable, "-m", "maglev_sym", *argv[1:]], cwd=tmp_path,
                              capture_output=True, text=True, env=_env(), timeout=600,
                              check=False)
        assert proc.returncode == 0, (argv, proc.stderr)
        if "simulate" in argv:
            assert proc.stdout.startswith("completed"), proc.stdout
            for flag in ("--csv", "--plot"):
                assert (tmp_path / argv[argv.index(flag) + 1]).stat().st_size > 0


def test_readme_links_resolve():
    targets = re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", README)
    assert targets
    missing = [t for t in targets if not re.match(r"^[a-z]+:", t)
               and not (ROOT / t).exists()]
    assert not missing, missing


def test_python_api_page_example_runs():
    """The longer example of docs/PYTHON_API.md runs (pandas for its last line)."""
    pytest.importorskip("pandas")
    code = _blocks((ROOT / "docs" / "PYTHON_API.md").read_text(encoding="utf-8"), "python")[0]
    check = ("\nassert res.status == 'completed' and res.t_stop == 16.0, res.status"
             "\nassert len(res.to_pandas()) == len(res.t) == 16001\nprint('ok')\n")
    proc = subprocess.run([sys.executable, "-c", code + check], capture_output=True,
                          text=True, env=_env(), timeout=600, check=False)
    assert proc.returncode == 0 and proc.stdout.strip() == "ok", proc.stderr


MAIN = r"""
#include <stdio.h>
int control_step(double t, const double x[3], double *u);
int main(void)
{
    const double x[3] = {0.4, 0.0, 5.0};
    const double bad[3] = {0.0, 0.0, 5.0};
    double u = 123.0;
    int s = control_step(0.0, x, &u);
    printf("%d %.17g\n", s, u);
    u = 123.0;
    s = control_step(0.0, bad, &u);
    printf("%d %.17g\n", s, u);
    return 0;
}
"""


def test_c_api_page_example_compiles_and_matches_python(tmp_path):
    text = (ROOT / "docs" / "C_API.md").read_text(encoding="utf-8")
    blocks = _blocks(text, "c")
    assert len(blocks) == 1
    (tmp_path / "example.c").write_text(blocks[0])
    (tmp_path / "main.c").write_text(MAIN)
    g = default_generated_dir()
    exe = tmp_path / "example"
    cmd = [find_compiler(), *STRICT_FLAGS, f"-I{g}", "-c", str(tmp_path / "example.c"), "-o",
           str(tmp_path / "example.o")]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    # main.c uses stdio (the test driver, not the library): compile it separately, not -pedantic
    subprocess.run([find_compiler(), "-std=c99", "-c", str(tmp_path / "main.c"), "-o",
                    str(tmp_path / "main.o")], check=True)
    subprocess.run([find_compiler(), "-std=c99", str(tmp_path / "main.o"),
                    str(tmp_path / "example.c"), str(g / "maglev.c"), f"-I{g}", "-o", str(exe),
                    "-lm"], check=True)
    out = subprocess.run([str(exe)], check=True, capture_output=True, text=True).stdout.split()
    lib = load_library()
    r = lib.call("ref_sine", [0.0], SineReference().as_array())
    u_py = lib.call("nested", [0.4, 0.0, 5.0], r, PAPER_PLANT.as_array(),
                    PAPER_NESTED.as_array())[0]
    assert out[0] == "0" and np.isclose(float(out[1]), u_py, rtol=1e-14)
    assert out[2] == "3" and float(out[3]) == 123.0  # singular: status 3, u untouched


def _module_entry_points() -> set[str]:
    """Every ``python -m maglev_sym...`` module that runs as a program: a package with a
    ``__main__.py`` or a module with an ``if __name__ == "__main__"`` block."""
    found = set()
    for path in (ROOT / "maglev_sym").rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if path.name == "__main__.py":
            found.add(".".join(parts[:-1]))
        elif re.search(r'^if __name__ == "__main__":', path.read_text(), re.M):
            found.add(".".join(parts))
    return found


def _mentioned_modules(text: str) -> set[str]:
    return set(re.findall(r"python3? -m (maglev_sym(?:\.[a-z_]+)*)", text))


def test_every_python_dash_m_the_docs_mention_runs():
    """Kills a doc naming a module moved or without a program (``python -m
    maglev_sym.reports.sweeps`` after the report moved to ``maglev-sym sweeps``)."""
    runnable = _module_entry_points()
    assert {"maglev_sym", "maglev_sym.embedded"} <= runnable
    texts = [README, (ROOT / "Makefile").read_text()]
    texts += [p.read_text(encoding="utf-8") for p in (ROOT / "docs").rglob("*.md")]
    texts += [p.read_text() for p in (ROOT / "maglev_sym").rglob("*.py")]
    mentioned = set().union(*map(_mentioned_modules, texts))
    assert "maglev_sym" in mentioned
    assert mentioned - runnable == set()
    assert _mentioned_modules("see `python -m maglev_sym.reports.sweeps`") - runnable \
        == {"maglev_sym.reports.sweeps"}
