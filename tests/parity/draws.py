"""Random draws from the declarations: vectors around a centre and on the boundaries of
their declared constraints, invalid rows, and states of a plant in each region of its
singular set.

Nothing here names a plant or a controller: the scales come from the declared defaults
(the nominal state, the plant's default gains and references), the regions from the
declared gap and thresholds and from the plant's input gain p.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

from maglev_sym.spec.relations import REL_TOL

__all__ = ["signed", "candidates", "around", "on_boundaries", "invalid_rows", "regular_states",
           "states_at_gap", "gap_roots"]


def signed(rng, n, lo, hi):
    """Uniform magnitudes in [lo, hi] with random signs."""
    return rng.choice([-1.0, 1.0], n) * rng.uniform(lo, hi, n)


def candidates(vector, center, rng, n, spread):
    d = np.asarray(center, dtype=float)
    pos = np.array([f.positive for f in vector.fields])
    nonneg = np.array([f.nonnegative for f in vector.fields])
    z = rng.standard_normal((n, len(d)))
    base = np.where(np.isfinite(d), d, 1.0)
    cand = np.where(pos, base * np.exp(spread * z), base + spread * np.maximum(np.abs(base), 1) * z)
    return np.where(nonneg, np.abs(cand), cand)


def around(vector, center, rng, n, spread=0.7, boundary=0.1):
    """``n`` admissible rows around ``center`` (log-normal for positive fields), a fraction
    ``boundary`` of them on (or, for a strict relation, just inside) a declared constraint.

    Fields whose centre is +inf (a limit's "none") stay +inf.
    """
    out = np.empty((0, len(vector)))
    inf = ~np.isfinite(np.asarray(center, dtype=float))
    for _ in range(50):
        cand = candidates(vector, center, rng, 2 * n + 16, spread)
        cand[:, inf] = np.inf
        k = int(boundary * len(cand))
        cand[:k] = on_boundaries(vector, cand[:k], rng)
        cand = cand[vector.admissible(cand)]
        out = np.vstack([out, cand])
        if len(out) >= n:
            return out[rng.permutation(len(out))[:n]]
    raise RuntimeError(f"{vector.name}: could not draw {n} admissible rows")


def _relations(vector):
    """The declared relations between fields (not the sign or derived-constant ones)."""
    return [c for c in vector.constraints if vector.sign_field(c) is None
            and not c.reason.startswith("derived constant")]


def on_boundaries(vector, rows, rng, side="inside", nudge=1e-9):
    """``rows`` moved onto the boundary of a declared relation (one per row, at random): the
    relation's equality solved for its first field (with a tolerance REL_TOL of the
    declaration at 0: the nominal boundary).  ``side="inside"``: a strict relation's
    boundary nudged by a relative ``nudge`` to the admissible side (a non-strict one is
    admissible on it; ``nudge=0``: rows exactly on every boundary); ``"outside"``: every
    boundary nudged to the inadmissible side."""
    rels = _relations(vector)
    rows = rows.copy()
    real = [sp.Symbol(f.name, real=True) for f in vector.fields]  # the constraints' symbols
    which = rng.integers(0, max(len(rels), 1), len(rows))
    for j, c in enumerate(rels):
        sel = np.flatnonzero(which == j)
        rel = c.relation.subs(REL_TOL, 0)  # the nominal boundary (inside a tolerance)
        sym = min(rel.free_symbols, key=real.index)
        sol = sp.solve(sp.Eq(rel.lhs, rel.rhs), sym)
        if not sol or not len(sel):
            continue
        k = real.index(sym)
        with np.errstate(all="ignore"):
            value = np.broadcast_to(sp.lambdify([real], sol[0], "numpy")(rows[sel].T), len(sel))
        rows[sel, k] = value
        strict = isinstance(rel, (sp.StrictGreaterThan, sp.StrictLessThan))
        if side == "inside" and not strict:
            continue
        for f in (1 + nudge, 1 - nudge):
            moved = rows[sel].copy()
            moved[:, k] = value * f
            keep = vector.admissible(moved) == (side == "inside")
            rows[sel[keep], k] = moved[keep, k]
    return rows


def invalid_rows(vector, center, rng, n):
    """``n`` inadmissible rows near ``center``: fields of flipped sign, declared boundaries
    crossed by a relative 1e-6, NaN in a field that may be infinite."""
    inf = np.array([f.infinite for f in vector.fields])
    out = np.empty((0, len(vector)))
    for _ in range(50):
        cand = candidates(vector, center, rng, 4 * n + 16, 1.5)
        cand = np.where(rng.random(cand.shape) < 0.3, -cand, cand)
        half = len(cand) // 2
        cand[:half] = on_boundaries(vector, cand[:half], rng, "outside", 1e-6)
        cand[inf & (rng.random(cand.shape) < 0.2)] = np.nan
        out = np.vstack([out, cand[~vector.admissible(cand)]])
        if len(out) >= n:
            return out[rng.permutation(len(out))[:n]]
    raise RuntimeError(f"{vector.name}: could not draw {n} inadmissible rows")


def gap_roots(plant):
    """``[x1(s)]``: the first state as functions of the gap value s (gap(x1) = s solved)."""
    s = sp.Symbol("s", real=True)
    x1 = plant.state_symbols[0]
    return [sp.lambdify(s, r, "numpy") for r in sp.solve(sp.Eq(plant.gap, s), x1)]


def regular_states(plant, rng, n):
    """States around the nominal one: |x1| within a factor ~3 of it (either sign), the
    middle states up to 7.5 |x1| in size, the current within a factor ~20 (either sign)."""
    d = np.array([f.default for f in plant.state])
    x = np.empty((n, plant.n))
    x[:, 0] = signed(rng, n, 1, 1) * abs(d[0]) * 10.0 ** rng.uniform(-0.9, 0.55, n)
    for k in range(1, plant.n - 1):
        x[:, k] = rng.uniform(-1, 1, n) * max(abs(d[k]), 7.5 * abs(d[0]))
    x[:, -1] = signed(rng, n, 1, 1) * abs(d[-1]) * 10.0 ** rng.uniform(-1.3, 0.3, n)
    return x


def states_at_gap(plant, rng, x, s):
    """``x`` with its first state moved to where the gap is ``s`` (a random root, either
    sign of x1: for the beam x1 near 0 or near +-pi)."""
    roots = gap_roots(plant)
    k = rng.integers(0, len(roots), len(x))
    x = x.copy()
    for j, r in enumerate(roots):
        sel = k == j
        x[sel, 0] = rng.choice([-1.0, 1.0], sel.sum()) * r(s[sel])
    return x
