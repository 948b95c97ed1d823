"""The simulator's fixed C text: template files, filled in.

One job: read a template of ``maglev_sym/codegen/templates/`` (package data) and fill it
in.  A template is C with two devices:

* ``${NAME}`` placeholders (:class:`string.Template`; every one must be given, C itself
  has no ``$``), for the plant's prefixes, indices and sizes;
* vector statements: a line ``<indent>@<vec> <statement>`` stands for the statement once
  per component of the vector ``<vec>``, with ``@i`` replaced by the component's index.
  ``@x``: the plant's state (NX components), ``@r``: the reference vector (NREF), ``@xa``:
  the state with the controller's states, (x, z): the NX components of x, then for each
  possible component of z (``nz_max`` of them) the statement guarded by ``if (nz > j)``,
  ``nz`` being the loop's compile-time number of controller states.

Written out in the text (GCC at -O2 keeps short loops, with their counter and branch, as
loops), the statements of a vector cost no loop overhead in the RK4 step.
"""

from __future__ import annotations

from importlib.resources import files
from string import Template

__all__ = ["read_template", "fill", "expand_vectors"]


def read_template(name: str) -> str:
    """The text of the template ``name`` (e.g. ``"sim_loop.c.in"``), from package data."""
    return files("maglev_sym.codegen").joinpath("templates").joinpath(name).read_text(
        encoding="utf-8")


def expand_vectors(text: str, nx: int, nref: int, nz_max: int) -> str:
    """``text`` with its vector statements (module docstring) written out.

    Parameters
    ----------
    text : str
        Template text (placeholders already filled in or not).
    nx, nref : int
        Components of the plant's state and of the reference vector.
    nz_max : int
        The most controller states of a registered controller.

    Returns
    -------
    str
        The text without vector statements.

    Raises
    ------
    ValueError
        On an unknown vector or a statement without ``@i``.
    """
    out = []
    for line in text.split("\n"):
        body = line.lstrip(" ")
        if not body.startswith("@"):
            out.append(line)
            continue
        ind = line[:len(line) - len(body)]
        vec, _, stmt = body.partition(" ")
        if vec not in ("@x", "@xa", "@r") or "@i" not in stmt:
            raise ValueError(f"template: bad vector statement {line.strip()!r}")
        n = nref if vec == "@r" else nx
        out += [ind + stmt.replace("@i", str(i)) for i in range(n)]
        if vec == "@xa":
            for j in range(nz_max):
                out += [f"{ind}if (nz > {j}) {{", f"{ind}  {stmt.replace('@i', str(nx + j))}",
                        f"{ind}}}"]
    return "\n".join(out)


def fill(name: str, subs: dict, sizes: tuple[int, int, int] | None = None) -> list[str]:
    """The template ``name`` with its placeholders filled in from ``subs`` and, if
    ``sizes`` = (nx, nref, nz_max) is given, its vector statements written out.

    Returns
    -------
    list of str
        The C lines (without the template's final newline).

    Raises
    ------
    KeyError
        If a placeholder of the template is not in ``subs``.
    """
    text = Template(read_template(name)).substitute({k: str(v) for k, v in subs.items()})
    if sizes is not None:
        text = expand_vectors(text, *sizes)
    return text.rstrip("\n").split("\n")
