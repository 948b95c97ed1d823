"""The ``sweeps`` group of ``make mutation``: the block builder and the Monte Carlo sampler.

Two generators, both over ``maglev_sym/sweeps`` and without code generation (the C is
not touched: the mutants change which numbers reach it):

* :func:`axis_swaps`: one axis made to take another axis's value, for every ordered pair
  of axes of one group, from the declarations (the state components; the plant's
  parameters; the gains of each registered controller; the parameters of each
  registered reference; Ts and u_max) -- at every place a column is looked up by its
  name: in the block builder (``c_block``: "plant.L reads plant.R's column", the mutant
  of issue 26) and in the expansion's lookups of the drawn or gridded values; and in the
  sampler: an axis drawing from another axis's stream, or its draw stored as another
  axis's ("plant.R's draw stored as plant.L").
* the AST edits of :func:`mutants.python_mutants` (operators, comparisons, constants,
  swapped call arguments) inside the same functions.
"""

from __future__ import annotations

import ast
import re
import sys
from itertools import permutations
from pathlib import Path

from mutants import Mutant, _numbered, python_mutants

__all__ = ["SWEEP_TARGETS", "sweep_mutants", "axis_groups", "axis_swaps"]

GROUP = "sweeps"
BLOCKS = "maglev_sym/sweeps/blocks.py"
EXPAND = "maglev_sym/sweeps/expand.py"
#: the functions whose bodies are mutated (AST edits and axis swaps)
SWEEP_TARGETS = {GROUP: [(BLOCKS, ("c_block",)),
                         (EXPAND, ("_grid_and_draws", "_initial_state", "_plant_errors",
                                   "_gains", "_reference_parameters",
                                   "_sampling_and_limit"))]}


def axis_groups(root: Path) -> dict[str, list[tuple[str, ...]]]:
    """Prefix -> the name tuples within which an axis can be swapped (from the package at
    ``root``: its registries and Vector declarations)."""
    sys.path.insert(0, str(root))
    from maglev_sym.sweeps.definition import GAIN_NAMES, PLANT_NAMES, REF_NAMES, STATE_NAMES

    return {"": [STATE_NAMES, ("Ts", "u_max")], "plant.": [PLANT_NAMES],
            "gain.": list(GAIN_NAMES.values()), "ref.": list(REF_NAMES.values())}


def _pairs(names_lists) -> list[tuple[str, str]]:
    """Ordered pairs (a, b), a != b, within each tuple; each pair once."""
    return list(dict.fromkeys(p for names in names_lists for p in permutations(names, 2)))


def _body(text: str, name: str) -> tuple[int, int]:
    """Offsets of the top-level function ``name`` (up to the next top-level statement)."""
    m = re.search(rf"^def {name}\(", text, re.M)
    if m is None:
        raise KeyError(f"no function {name}")
    nxt = re.compile(r"^\S", re.M).search(text, text.index("\n", m.start()) + 1)
    return m.start(), nxt.start() if nxt else len(text)


#: a column looked up by a name built in an f-string: table[f"plant.{p}"],
#: given.get(f"gain.{g_name}", ...); group 1: the prefix, group 2: the variable
_FSTRING = re.compile(r'(?<=[\[(])f"(plant|gain|ref)\.\{(\w+)\}"')
#: a state column looked up by a variable in c_block: table[s]
_STATE = re.compile(r"\btable\[(s)\]")
#: a state or limit column looked up by its literal name: given.get("x1_0", ...)
_LITERAL = re.compile(r'\bgiven\.get\("(x[123]_0|Ts|u_max)"')
#: the sampler: the stream of a random axis, and where its draw is stored
_STREAM = re.compile(r"_rng\(sweep\.seed, (name)\)")
_STORE = re.compile(r"\bgiven\[(name)\] = g\.")


def _raise_spans(text: str) -> list[tuple[int, int]]:
    """Offsets of the raise statements of ``text``: their messages are not behaviour."""
    starts = [0]
    for line in text.splitlines(keepends=True):
        starts.append(starts[-1] + len(line))
    return [(starts[n.lineno - 1] + n.col_offset, starts[n.end_lineno - 1] + n.end_col_offset)
            for n in ast.walk(ast.parse(text)) if isinstance(n, ast.Raise)]


def _swap(a: str, b: str, var: str) -> str:
    return f"{{{a!r}: {b!r}}}.get({var}, {var})"


def axis_swaps(root: Path) -> list[Mutant]:
    """Every axis-swap mutant of the block builder, the expansion and the sampler."""
    groups = axis_groups(root)
    out = []
    for rel, names in SWEEP_TARGETS[GROUP]:
        text = (root / rel).read_text()
        quiet = _raise_spans(text)
        for fn in names:
            a0, b0 = _body(text, fn)

            def add(i, j, rep, what, fn=fn, text=text, rel=rel, quiet=quiet):
                if any(a <= i < b for a, b in quiet):
                    return
                line = text.count("\n", 0, i) + 1
                out.append(Mutant(GROUP, rel, f"{fn} line {line}", i, j, rep, what, False))

            place = "block builder" if rel == BLOCKS else "expansion"
            for m in _FSTRING.finditer(text, a0, b0):
                prefix, var = m.group(1) + ".", m.group(2)
                store = text.startswith("] = ", m.end())
                for a, b in _pairs(groups[prefix]):
                    what = (f"{prefix}{a}'s value written as {prefix}{b}'s column" if store
                            else f"{prefix}{a} reads {prefix}{b}'s column")
                    add(m.start(), m.end(), f'f"{prefix}{{ {_swap(a, b, var)} }}"',
                        f"{what} ({place})")
            for m in _STATE.finditer(text, a0, b0):
                for a, b in _pairs(groups[""][:1]):
                    add(m.start(1), m.end(1), _swap(a, b, "s"),
                        f"{a} reads {b}'s column ({place})")
            for m in _LITERAL.finditer(text, a0, b0):
                a = m.group(1)
                for b in next(t for t in groups[""] if a in t):
                    if b != a:
                        add(m.start(1), m.end(1), b, f"{a} reads {b}'s column ({place})")
            every = [tuple(p + n for n in t) for p, ts in groups.items() for t in ts]
            for m in _STREAM.finditer(text, a0, b0):
                for a, b in _pairs(every):
                    add(m.start(1), m.end(1), _swap(a, b, "name"),
                        f"{a} draws from {b}'s stream (sampler)")
            for m in _STORE.finditer(text, a0, b0):
                for a, b in _pairs(every):
                    add(m.start(1), m.end(1), _swap(a, b, "name"),
                        f"{a}'s draw stored as {b}'s (sampler)")
    if not any("plant.L reads plant.R's column (block builder)" in m.what for m in out):
        raise LookupError("sweep mutants: the block builder's plant lookup was not found")
    return out


def sweep_mutants(root: Path) -> list[Mutant]:
    """The group's catalogue: the axis swaps, then the AST edits (no code generation)."""
    ast_edits = [Mutant(m.group, m.path, m.where, m.start, m.end, m.replacement, m.what, False)
                 for m in python_mutants(root, SWEEP_TARGETS)]
    return _numbered(axis_swaps(root) + ast_edits)
