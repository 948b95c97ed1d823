"""Symbolic derivations on a declared plant (SymPy): flat coordinates by Lie derivatives, h,
p, the inverse map and the singular set (:mod:`.flatness`), the regular form through the
zero gap (:mod:`.regular_form`), the equilibria (:mod:`.equilibrium`)."""
