"""The mutant catalogue of ``make mutation``: systematic, seeded, each mutant one edit.

Two generators:

* :func:`python_mutants`: AST-level edits inside selected functions of the derivation,
  the controllers and the code generator -- arithmetic operator swaps (+ -, * /, ** *),
  a dropped unary minus, comparison swaps (< <=, > >=, == !=), integer constants +1,
  float constants x 1.5 and the first two positional arguments of a call swapped.
  Applied to a copy of the package, followed by ``maglev-sym codegen`` into the copy.
* :func:`c_mutants`: text edits of the committed generated C -- the plant and controller
  parameter vectors swapped at each call site of the simulator, the nominal-model test
  forced, binary operators of the printed kernels flipped, the RK4 weights and stage
  times of the loops perturbed, comparisons of the loops made non-strict.

Every candidate of a generator is enumerated in source order; :func:`select` draws a
seeded sample per group, so a run is reproducible from its seed.  A mutant is stored
as an edit of the *original* text (offsets and replacement), never as a patched file.
"""

from __future__ import annotations

import ast
import random
import re
from dataclasses import dataclass
from pathlib import Path

__all__ = ["Mutant", "PY_TARGETS", "C_TARGETS", "python_mutants", "c_mutants", "select"]


@dataclass(frozen=True)
class Mutant:
    """One edit of one file.

    Attributes
    ----------
    group : str
        Report group (``derivation``, ``controllers``, ``codegen``, ``simulator C`` (the
    generated closed-loop simulator), ``controller C`` (the generated checked API)).
    path : str
        File, relative to the repository root.
    where : str
        Function (Python) or C function containing the edit, and its line.
    start, end : int
        Character offsets of the replaced text in the original file.
    replacement : str
        The new text.
    what : str
        Human-readable description (``a - b -> a + b``).
    regenerate : bool
        True for Python mutants: the C is regenerated from the mutated package.
    """

    group: str
    path: str
    where: str
    start: int
    end: int
    replacement: str
    what: str
    regenerate: bool

    @property
    def ident(self) -> str:
        return f"{self.path}:{self.where}: {self.what}"

    def apply(self, text: str) -> str:
        """The mutated text of the file whose original text is ``text``."""
        return text[:self.start] + self.replacement + text[self.end:]


#: group -> (file, functions or classes whose bodies are mutated)
PY_TARGETS = {
    "derivation": [("maglev_sym/symbolic/flatness.py",
                    ("lie_derivative", "derive", "PlantDerivation.to_flat",
                     "PlantDerivation.flat_dynamics", "PlantDerivation.equilibrium",
                     "PlantDerivation.closed_loop_flat_derivative"))],
    "controllers": [("maglev_sym/controllers/nested.py",
                     ("scaled_coordinates", "virtual_input", "law", "lyapunov", "T_MATRIX")),
                    ("maglev_sym/controllers/sliding.py", ("surface", "law", "sliding_surface")),
                    ("maglev_sym/controllers/base.py",
                     ("sat", "tracking_errors", "error_derivatives"))],
    "codegen": [("maglev_sym/codegen/function_spec.py", ("stage_outputs",)),
                ("maglev_sym/codegen/functions.py", ("function_specs",)),
                ("maglev_sym/codegen/simulator/split.py", ("split_kernel", "split_function")),
                ("maglev_sym/references/__init__.py", ("bezier_psi", "bezier", "sine"))],
}

#: group -> (generated file, C functions whose bodies are mutated)
C_TARGETS = {
    "simulator C": [("generated/maglev_sim.c",
                     ("maglev_sim_pre_nested", "maglev_sim_stage_nested", "maglev_sim_pre_sliding",
                      "maglev_sim_stage_sliding", "maglev_sim_ct_loop", "maglev_sim_held",
                      "maglev_simulate"))],
    "controller C": [("generated/maglev.c", ("maglev_k_sliding", "maglev_k_sliding_surface",
                                             "maglev_k_nested"))],
}

_BINOP = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult,
          ast.Pow: ast.Mult}
_CMP = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt, ast.Eq: ast.NotEq,
        ast.NotEq: ast.Eq}


def _offsets(text: str) -> list[int]:
    """Character offset of the start of each line (index 0 = line 1)."""
    out, pos = [], 0
    for line in text.splitlines(keepends=True):
        out.append(pos)
        pos += len(line)
    return out


def _char(text_lines: list[str], starts: list[int], lineno: int, col_bytes: int) -> int:
    line = text_lines[lineno - 1]
    return starts[lineno - 1] + len(line.encode()[:col_bytes].decode())


def _named_nodes(tree: ast.Module, names) -> list[tuple[str, ast.AST]]:
    """Top-level functions/assignments and class methods called ``names`` (``Cls.meth``)."""
    found = []
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)) and node.name in names:
            found.append((node.name, node))
        elif isinstance(node, ast.Assign) and any(
                isinstance(t, ast.Name) and t.id in names for t in node.targets):
            found.append((node.targets[0].id, node.value))
        elif isinstance(node, ast.ClassDef):
            for sub in node.body:
                q = f"{node.name}.{getattr(sub, 'name', '')}"
                if isinstance(sub, ast.FunctionDef) and q in names:
                    found.append((q, sub))
    return found


def _edits(node: ast.AST):
    """(replacement node or text, description) of every mutation of ``node`` itself."""
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOP:
        new = ast.BinOp(node.left, _BINOP[type(node.op)](), node.right)
        yield "(" + ast.unparse(new) + ")", f"{ast.unparse(node)} -> {ast.unparse(new)}"
    elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        yield "(" + ast.unparse(node.operand) + ")", f"{ast.unparse(node)} -> drop the minus"
    elif isinstance(node, ast.Compare) and len(node.ops) == 1 and type(node.ops[0]) in _CMP:
        new = ast.Compare(node.left, [_CMP[type(node.ops[0])]()], node.comparators)
        yield "(" + ast.unparse(new) + ")", f"{ast.unparse(node)} -> {ast.unparse(new)}"
    elif isinstance(node, ast.Constant) and type(node.value) in (int, float):
        new = node.value + 1 if isinstance(node.value, int) else node.value * 1.5
        yield repr(new), f"constant {node.value!r} -> {new!r}"
    elif (isinstance(node, ast.Call) and len(node.args) >= 2
          and not any(isinstance(a, ast.Starred) for a in node.args[:2])
          and ast.unparse(node.args[0]) != ast.unparse(node.args[1])):
        new = ast.Call(node.func, [node.args[1], node.args[0], *node.args[2:]], node.keywords)
        yield ast.unparse(new), f"{ast.unparse(node.func)}(...): first two arguments swapped"


def python_mutants(root: Path, targets=None) -> list[Mutant]:
    """Every AST mutant of the target functions, in source order."""
    out = []
    for group, files in (targets or PY_TARGETS).items():
        for rel, names in files:
            text = (root / rel).read_text()
            lines, starts = text.splitlines(keepends=True), _offsets(text)
            tree = ast.parse(text)
            for qual, fn in _named_nodes(tree, names):
                body = fn.body if isinstance(fn, ast.FunctionDef) else [fn]
                for stmt in body:
                    # docstrings are not code
                    if isinstance(stmt, ast.Expr) and isinstance(stmt.value, ast.Constant):
                        continue
                    parents = {c: n for n in ast.walk(stmt) for c in ast.iter_child_nodes(n)}
                    # messages are not behaviour: skip f-strings and raise statements
                    quiet = {id(d) for n in ast.walk(stmt) if isinstance(n, (ast.JoinedStr,
                                                                             ast.Raise))
                             for d in ast.walk(n)}
                    for node in ast.walk(stmt):
                        if not hasattr(node, "end_lineno") or id(node) in quiet:
                            continue
                        for rep, what in _edits(node):
                            if isinstance(node, ast.Constant) and node in parents:
                                what = f"in {ast.unparse(parents[node])[:60]}: {what}"
                            a = _char(lines, starts, node.lineno, node.col_offset)
                            b = _char(lines, starts, node.end_lineno, node.end_col_offset)
                            out.append(Mutant(group, rel, f"{qual} line {node.lineno}", a, b,
                                              rep, what, True))
    # f-string pieces and the like are walked too; drop duplicates of the same edit
    seen, unique = set(), []
    for m in out:
        key = (m.path, m.start, m.end, m.replacement)
        if key not in seen:
            seen.add(key)
            unique.append(m)
    return _numbered(unique)


def _numbered(mutants: list[Mutant]) -> list[Mutant]:
    """The same edit at two places of one line (x[:-1], F[:-1]): number the twins, so that
    every ident is unique (the first keeps its plain ident)."""
    names: dict[str, int] = {}
    out = []
    for m in mutants:
        k = names[m.ident] = names.get(m.ident, 0) + 1
        out.append(m if k == 1 else Mutant(m.group, m.path, m.where, m.start, m.end,
                                           m.replacement, f"{m.what} (#{k})", m.regenerate))
    return out


#: a C function definition's head (``<P>SIM_INLINE``: the simulator's always-inline macro)
_C_FUNC = re.compile(r"^(?:static |inline |[A-Z]+_SIM_INLINE )*(?:int|void|long|double) (\w+)\(",
                     re.M)
_KERNEL_OP = re.compile(r"^(\s+w\d+ = )(\w+(?:\[\d+\])?) ([-+*/]) (\w+(?:\[\d+\])?);$", re.M)
_FLIP = {"+": "-", "-": "+", "*": "/", "/": "*"}
_LITERALS = {"0.5": "0.25", "2.0": "1.0", "6.0": "5.0", "1.0": "2.0"}


def _c_bodies(text: str) -> dict[str, tuple[int, int]]:
    """C function name -> (start, end) offsets of its definition (up to the next one)."""
    heads = [(m.group(1), m.start()) for m in _C_FUNC.finditer(text)]
    out = {}
    for k, (name, a) in enumerate(heads):
        b = heads[k + 1][1] if k + 1 < len(heads) else len(text)
        if text.find("{", a, b) >= 0 and text.find(";", a, text.find("{", a, b)) < 0:
            out[name] = (a, b)
    return out


def c_mutants(root: Path, targets=None) -> list[Mutant]:
    """Every text mutant of the target C functions, in source order."""
    out = []
    for group, files in (targets or C_TARGETS).items():
        for rel, names in files:
            text = (root / rel).read_text()
            bodies = _c_bodies(text)
            for name in names:
                if name not in bodies:
                    raise KeyError(f"{rel}: no C function {name}")
                a0, b0 = bodies[name]
                body = text[a0:b0]

                def add(i, j, rep, what, a0=a0, name=name, text=text, group=group, rel=rel):
                    line = text.count("\n", 0, a0 + i) + 1
                    out.append(Mutant(group, rel, f"{name} line {line}", a0 + i, a0 + j, rep,
                                      what, False))

                for m in re.finditer(r"plant_sim, plant_ctrl", body):
                    if body.rfind("(", 0, m.start()) > body.rfind(";", 0, m.start()):
                        add(m.start(), m.end(), "plant_ctrl, plant_sim",
                            "plant_sim and plant_ctrl swapped in a call")
                for m in re.finditer(r"\b(plant_ctrl|plant_sim)(?=, (?:gains|k\[|&u))", body):
                    other = "plant_sim" if m.group(1) == "plant_ctrl" else "plant_ctrl"
                    add(m.start(), m.end(), other, f"{m.group(1)} -> {other} in a call")
                for m in re.finditer(r"nominal = maglev_sim_same\([^;]*\);", body):
                    add(m.start(), m.end(), "nominal = 1;", "nominal kernel forced")
                for m in re.finditer(r"\(maglev_sim_same\(plant_sim \+ \d+, plant_ctrl \+ \d+, 1\) "
                                     r"!= 0\)", body):
                    add(m.start(), m.end(), "(1)", "exact_l kernel forced")
                for m in _KERNEL_OP.finditer(body):
                    i = m.start(3)
                    add(i, i + 1, _FLIP[m.group(3)],
                        f"{m.group(0).strip()} -> operator {_FLIP[m.group(3)]}")
                if name in ("maglev_sim_ct_loop", "maglev_sim_held"):
                    for m in re.finditer(r"(?<![\w.])(0\.5|2\.0|6\.0)(?![\w.])", body):
                        add(m.start(), m.end(), _LITERALS[m.group(1)],
                            f"literal {m.group(1)} -> {_LITERALS[m.group(1)]}")
                    for m in re.finditer(r" (<|>) (?!=)", body):
                        line_start = body.rfind("\n", 0, m.start()) + 1
                        if body.startswith("for (", len(body[line_start:m.start()]) -
                                           len(body[line_start:m.start()].lstrip()) + line_start):
                            continue  # loop bounds: out-of-bounds access, not a semantic edit
                        add(m.start(1), m.end(1), m.group(1) + "=",
                            f"comparison {m.group(1)} -> {m.group(1)}=")
    return _numbered(out)


def select(mutants: list[Mutant], per_group: dict[str, int], seed: int,
           always: bool = True) -> list[Mutant]:
    """A seeded sample of at most ``per_group[group]`` mutants of each group, in run order
    (round robin over the groups).

    Mutants matching :data:`ALWAYS` (the holes of issue 15) are included first unless
    ``always`` is False (a purely random, held-out sample).
    """
    rng = random.Random(seed)
    queues = []
    groups = sorted({m.group for m in mutants})
    for g in groups:
        ms = [m for m in mutants if m.group == g]
        must = [m for m in ms if always and any(p in m.path and w in m.what
                                                for p, w in ALWAYS)]
        rest = [m for m in ms if m not in must]
        k = max(0, min(len(rest), per_group.get(g, 0) - len(must)))
        queues.append(must + rng.sample(rest, k))
    # round robin over the groups, each in its drawn order: a run stopped by its time
    # budget has then run about as many mutants of every group, each a seeded sample
    out = []
    for k in range(max((len(q) for q in queues), default=0)):
        out.extend(q[k] for q in queues if k < len(q))
    return out


#: (path, description) substrings of mutants always selected: the holes named in issues 15
#: and 26
ALWAYS = (
    ("sliding.py", "- lam1 * e[1] -> REF[3] - lam2 * e[2] + lam1 * e[1]"),  # v_sm's lambda1
    ("sliding.py", "+ lam1 * e[0] -> e[2] + lam2 * e[1] - lam1 * e[0]"),  # the surface's
    ("maglev_sim.c", "plant_sim and plant_ctrl swapped in a call"),
    # issue 26: R's perturbation applied to L in the sweep's block builder, R's draw to L
    ("blocks.py", "plant.L reads plant.R's column (block builder)"),
    ("expand.py", "plant.L draws from plant.R's stream (sampler)"),
    ("expand.py", "plant.R's draw stored as plant.L's (sampler)"),
)
