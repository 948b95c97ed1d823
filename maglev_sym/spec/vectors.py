"""Runtime vectors, declared once.

A :class:`Vector` is one runtime vector of the generated C API (the plant's
parameters, one controller's gains, one reference's parameters, the state...).
Each :class:`Field` carries its SymPy symbol, unit, doc and default; the C index
of a field is its position.  Constraints are SymPy relations between the symbols.

From that one declaration the toolkit derives everything that used to be typed by
hand: the frozen dataclass with its checks (:func:`maglev_sym.spec.values.make_dataclass`), the
Python check (:meth:`Vector.check`), the vectorised check used by sweeps
(:meth:`Vector.violations`), the C validator (:meth:`Vector.c_validator`) and the
samplers of admissible points for tests, precision and fuzzing (:meth:`Vector.sample`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence

import numpy as np
import sympy as sp

from .relations import (
    C_LIMITS,
    PRECISION_SYMBOLS,
    REAL_LIMITS,
    REAL_MAX,
    REAL_MIN,
    REL_TOL,
    REL_TOL_FLOAT,
    REL_TOL_VALUE,
    c_doc,
    c_range_helpers,
    c_relation,
    is_nonnegativity,
    is_positivity,
    sign_relation,
)

__all__ = ["Field", "Constraint", "Vector", "REL_TOL", "REL_TOL_FLOAT",
           "REL_TOL_VALUE", "REAL_MIN", "REAL_MAX", "c_range_helpers"]


@dataclasses.dataclass(frozen=True)
class Field:
    """One entry of a runtime vector.

    Parameters
    ----------
    name : str
        Python and manifest name (also the SymPy symbol's name unless ``symbol`` is given).
    default : float
        Default value (the paper's, or a nominal test point for non-parameter vectors).
    unit : str
        SI unit, as text.
    doc : str
        One-line meaning.
    positive : bool
        Declares the symbol positive (and adds the constraint ``symbol > 0``, checked as
        "a positive *normal* number of the precision": a subnormal value is rejected,
        as it would make the kernels divide by ~0).
    nonnegative : bool
        0 or a positive normal number (a bound whose 0 means "none": the constraint
        ``symbol >= 0``, checked as ``symbol == 0 or symbol >= REAL_MIN``; NaN, negative
        and subnormal values are rejected).  Exclusive with ``positive``.
    symbol : sympy.Symbol, optional
        The symbol, when it must be shared with another declaration.
    infinite : bool
        ``+inf`` is an admissible value (a limit's "no limit"); NaN never is.  The C API
        then checks this vector's NaN in its validator (status ``ERR_PARAM``) instead of
        its finiteness check.
    """

    name: str
    default: float
    unit: str
    doc: str
    positive: bool = False
    symbol: sp.Symbol | None = None
    infinite: bool = False
    nonnegative: bool = False

    def __post_init__(self):
        if self.positive and self.nonnegative:
            raise ValueError(f"field {self.name}: positive and nonnegative are exclusive")
        if self.symbol is None:
            sym = (sp.Symbol(self.name, positive=True) if self.positive else
                   sp.Symbol(self.name, nonnegative=True) if self.nonnegative else
                   sp.Symbol(self.name, real=True))
            object.__setattr__(self, "symbol", sym)


@dataclasses.dataclass(frozen=True)
class Constraint:
    """A relation the vector must satisfy, and why (shown in errors)."""

    relation: sp.Basic
    reason: str


class Vector:
    """A named runtime vector: fields in C index order, and constraints.

    Parameters
    ----------
    name : str
        Kind name used in function signatures and the manifest (``plant``, ``nested``...).
    c_arg : str
        Name of the C argument (``plant``, ``gains``, ``refp``...).
    doc : str
        One-line description (header comment).
    fields : sequence of Field
    constraints : sequence of Constraint
        Besides ``> 0`` for positive fields; may use :data:`REL_TOL`.
    validated : bool
        Whether the C API checks this vector with a validator (``MAGLEV_ERR_PARAM``).
    """

    def __init__(self, name: str, c_arg: str, doc: str, fields: Sequence[Field],
                 constraints: Sequence[Constraint] = (), validated: bool = True):
        self.name, self.c_arg, self.doc = name, c_arg, doc
        self.fields = tuple(fields)
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"vector {name}: duplicate field names {names}")
        # constraints are kept in real twins of the symbols: with the declared (positive)
        # symbols, SymPy would evaluate `K > 0` to True and the check would vanish
        self._real = tuple(sp.Symbol(f.name, real=True) for f in self.fields)
        to_real = dict(zip(self.symbols, self._real))
        positive = [Constraint(sp.StrictGreaterThan(r, 0), f"{f.name} must be > 0 ({f.doc})")
                    for f, r in zip(self.fields, self._real) if f.positive]
        positive += [Constraint(sp.GreaterThan(r, 0), f"{f.name} must be 0 (none) or a "
                                f"positive normal number ({f.doc})")
                     for f, r in zip(self.fields, self._real) if f.nonnegative]
        user = [Constraint(c.relation.xreplace(to_real), c.reason) for c in constraints]
        for c in user:
            if not isinstance(c.relation, sp.core.relational.Relational):
                raise ValueError(f"vector {name}: constraint {c.relation} is not a relation "
                                 "(it evaluated to a constant)")
        self.constraints = tuple(positive) + tuple(user)
        self.validated = validated and bool(self.constraints)
        free = set().union(*(c.relation.free_symbols for c in self.constraints)) - PRECISION_SYMBOLS
        undeclared = free - set(self._real)
        if undeclared:
            raise ValueError(f"vector {name}: constraints use undeclared {sorted(map(str, undeclared))}")
        self._np_checks = None
        self._math_checks = None
        self.derived: dict[str, sp.Expr] = {}
        #: whether every field must be finite (no field declared ``infinite``)
        self.finite_required = not any(f.infinite for f in self.fields)

    def declare_derived(self, derived: dict) -> None:
        """Require named combinations of the fields (``alpha2 = m g r / J``) to be normal.

        Each becomes a constraint: its numerator and denominator (products of fields),
        then the quotient, in ``[REAL_MIN, REAL_MAX]`` of the precision (the C validator
        tests them in that order, so it never divides by 0 nor by a subnormal number, and
        a constant that overflows or underflows is an invalid parameter, not a kernel
        failure later).  Call it before the vector is used (the plant declarations do).

        Parameters
        ----------
        derived : dict
            ``{name: SymPy expression in the fields' symbols}``.
        """
        to_real = dict(zip(self.symbols, self._real))
        added = []
        for name, expr in derived.items():
            if name in self.derived:
                continue
            e = sp.sympify(expr).xreplace(to_real)
            if not e.free_symbols <= set(self._real):
                raise ValueError(f"vector {self.name}: derived {name} uses undeclared symbols")
            num, den = sp.fraction(sp.factor_terms(e))
            parts = [x for x in (num, den) if not (x.is_Number or x.is_Symbol or x == e)]
            why = (f"derived constant {name} = {expr} must be a finite normal number (no "
                   "overflow or underflow)")
            # one relation per bound, in this order: the C && chain and the Python check
            # test the numerator and denominator before the quotient
            added += [Constraint(r, why) for x in parts + [e]
                      for r in (x >= REAL_MIN, x <= REAL_MAX)]
            self.derived[name] = e
        self.constraints = self.constraints + tuple(added)
        self._np_checks = self._math_checks = None

    def renamed(self, name: str) -> Vector:
        """The same vector under another kind name (a controller's gains take its name)."""
        if name == self.name:
            return self
        v = Vector.__new__(Vector)
        v.__dict__.update(self.__dict__)
        v.name = name
        return v

    # ---------------------------------------------------------------- the layout
    @property
    def symbols(self) -> tuple[sp.Symbol, ...]:
        """The SymPy symbols in C index order."""
        return tuple(f.symbol for f in self.fields)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(f.name for f in self.fields)

    @property
    def defaults(self) -> np.ndarray:
        return np.array([f.default for f in self.fields], dtype=float)

    def __len__(self) -> int:
        return len(self.fields)

    def __repr__(self) -> str:
        return f"Vector({self.name!r}, {list(self.names)})"

    def index(self, name: str) -> int:
        return self.names.index(name)

    def sign_field(self, c: Constraint) -> tuple[str, int] | None:
        """``("positive" | "nonnegative", field index)`` if ``c`` is a field's sign
        constraint (declared by ``Field.positive`` / ``Field.nonnegative``), else None."""
        for kind, test in (("positive", is_positivity), ("nonnegative", is_nonnegativity)):
            if test(c.relation, self._real):
                return kind, self._real.index(c.relation.lhs)
        return None

    # ---------------------------------------------------------------- Python checks
    def relation_fn(self, c: Constraint, precision: str = "double", modules: str = "math"):
        """``fn(values) -> bool`` (or a boolean array): the constraint ``c`` as evaluated in
        ``precision`` (its tolerance and normal-number limits; positivity means a positive
        normal number).

        The limits are passed as arguments, not printed: a printed DBL_MAX rounds to inf.
        """
        rel = sign_relation(c.relation, self._real)  # positive: a positive normal number
        lo, hi = REAL_LIMITS[precision]
        fn = sp.lambdify([self._real, (REAL_MIN, REAL_MAX)],
                         rel.subs(REL_TOL, REL_TOL_VALUE[precision]), modules=modules)
        return lambda values: fn(values, (lo, hi))

    def check(self, values: Sequence[float], owner: str | None = None) -> None:
        """Raise ValueError naming the field and the reason if ``values`` is not admissible."""
        owner = owner or self.name
        values = list(values)
        if len(values) != len(self.fields):
            raise ValueError(f"{owner}: expected {len(self.fields)} values {list(self.names)}, "
                             f"got {len(values)}")
        for f, v in zip(self.fields, values):
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
                raise ValueError(f"{owner}.{f.name} must be a real number, got {v!r}")
            if not math.isfinite(v) and not (f.infinite and v == math.inf):
                raise ValueError(f"{owner}.{f.name} must be finite, got {v!r}")
        if self._math_checks is None:  # compiled once: a check costs microseconds
            self._math_checks = [self.relation_fn(c, "double", "math")
                                 for c in self.constraints]
        floats = [float(v) for v in values]
        for c, fn in zip(self.constraints, self._math_checks):
            try:
                ok = fn(floats)
            except OverflowError:  # math's ** of a huge field: out of range, as in the C
                ok = False
            if not ok:
                used = sorted(c.relation.free_symbols - PRECISION_SYMBOLS, key=self._real.index)
                shown = ", ".join(f"{owner}.{s} = {floats[self._real.index(s)]!r}" for s in used)
                rel = c.relation.subs(REL_TOL, 0)
                extra = (" (a normal number)" if is_positivity(c.relation, self._real) else
                         " (0 or a normal number)" if is_nonnegativity(c.relation, self._real)
                         else "")
                raise ValueError(f"{shown} violates {rel}{extra}: {c.reason}")

    def violations(self, values: np.ndarray) -> list[tuple[Constraint, np.ndarray]]:
        """Vectorised check of an (n, len) array: ``[(constraint, bad_row_mask)]``.

        Non-finite values fail every constraint that involves them.
        """
        if self._np_checks is None:
            self._np_checks = [self.relation_fn(c, "double", "numpy")
                               for c in self.constraints]
        a = np.asarray(values, dtype=float).reshape(-1, len(self.fields))
        cols = [a[:, i] for i in range(a.shape[1])]
        out = []
        inf_ok = np.array([f.infinite for f in self.fields])
        finite = np.all(np.isfinite(a) | (inf_ok & (a == np.inf)), axis=1)
        for c, fn in zip(self.constraints, self._np_checks):
            with np.errstate(invalid="ignore", over="ignore", divide="ignore", under="ignore"):
                ok = np.broadcast_to(np.asarray(fn(cols), dtype=bool), (a.shape[0],))
            out.append((c, ~(ok & finite)))
        return out

    def admissible(self, values: np.ndarray) -> np.ndarray:
        """Boolean mask of the rows of ``values`` that pass every constraint."""
        a = np.asarray(values, dtype=float).reshape(-1, len(self.fields))
        ok = np.ones(a.shape[0], dtype=bool)
        for _, bad in self.violations(a):
            ok &= ~bad
        return ok

    # ---------------------------------------------------------------- samplers
    def sample(self, rng: np.random.Generator, n: int, spread: float = 0.5) -> np.ndarray:
        """``n`` admissible random points around the defaults (rejection sampling).

        Each field is drawn as ``default * exp(spread * N(0, 1))`` for positive fields and
        ``default + spread * max(|default|, 1) * N(0, 1)`` otherwise (its absolute value
        for a nonnegative field); rows violating a constraint are redrawn.
        """
        d = self.defaults
        pos = np.array([f.positive for f in self.fields])
        nonneg = np.array([f.nonnegative for f in self.fields])
        out = np.empty((0, len(d)))
        for _ in range(100):
            z = rng.standard_normal((2 * n + 8, len(d)))
            cand = np.where(pos, d * np.exp(spread * z), d + spread * np.maximum(np.abs(d), 1) * z)
            cand = np.where(nonneg, np.abs(cand), cand)
            out = np.vstack([out, cand[self.admissible(cand)]])
            if len(out) >= n:
                return out[:n]
        raise RuntimeError(f"vector {self.name}: could not sample {n} admissible points")

    # ---------------------------------------------------------------- C
    def c_validator(self, prec, prefix: str, size_macro: str) -> str:
        """C source of ``static int <prefix>valid_<name>(const T *v)`` from the constraints.

        Positivity is "a positive normal number" (``>= DBL_MIN`` / ``FLT_MIN``, one loop
        when every field is positive), nonnegativity "0 or a positive normal number"
        (``(v >= 0 && v <= 0) || v >= DBL_MIN``: no ``==`` on floats, -Wfloat-equal);
        the other relations follow in declaration order,
        joined by ``&&``, so a relation is evaluated only on fields that passed the
        earlier ones (the derived constants divide only by a normal denominator).
        """
        T = prec.ctype
        precision = "double" if T == "double" else "float"
        tol = REL_TOL_VALUE[precision]
        lo, hi = C_LIMITS[precision]
        pos = [c for c in self.constraints if is_positivity(c.relation, self._real)]
        terms = [c_relation(sign_relation(c.relation.subs(REL_TOL, tol), self._real),
                             self._real, "v", prec, (lo, hi))
                 for c in self.constraints if not is_positivity(c.relation, self._real)]
        # positivity of every field is checked with one loop (smaller code)
        all_pos = len(pos) == len(self.fields) and pos and self.finite_required
        if pos and not all_pos:
            terms = [c_relation(sign_relation(c.relation, self._real), self._real, "v",
                                 prec, (lo, hi)) for c in pos] + terms
        if not self.finite_required:  # the wrapper's finiteness check skips this vector
            terms = [f"(isnan(v[{i}]) == 0)" if f.infinite else f"(isfinite(v[{i}]) != 0)"
                     for i, f in enumerate(self.fields)] + terms
        parts = ([f"({prefix}all_positive(v, {size_macro}) != 0)"] if all_pos else []) + terms
        doc = "; ".join(c_doc(c.relation.subs(REL_TOL, 0), self._real, lo)
                        for c in self.constraints
                        if not c.reason.startswith("derived constant"))
        doc += "".join(f"; {n} in [{lo}, {hi}]" for n in self.derived)
        doc += "".join(f"; {f.name} may be +inf, not NaN" for f in self.fields if f.infinite)
        # an int from the essentially Boolean conjunction through ?: (MISRA C:2012 10.3:
        # no Boolean expression returned as int)
        body = ("(" + " &&\n          ".join(parts) + ") ? 1 : 0") if parts else "1"
        return (f"/* {self.name}: {doc} */\n"
                f"static int {prefix}valid_{self.name}(const {T} *v)\n{{\n  return {body};\n}}\n")

    def c_initializer(self, prec) -> str:
        """``{d0, d1, ...}``: the defaults as a C initializer."""
        return "{" + ", ".join(prec.lit(f.default) for f in self.fields) + "}"
