"""The Python value of a runtime vector: a frozen dataclass generated from its declaration.

:func:`make_dataclass` turns a :class:`~maglev_sym.spec.vectors.Vector` into a frozen
dataclass (one float field per entry, its default, unit and doc in the class docstring)
whose construction runs :meth:`Vector.check <maglev_sym.spec.vectors.Vector.check>`; its
instances are :class:`VectorValue` (``as_array``: the C runtime vector).
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from .relations import REL_TOL
from .vectors import Vector

__all__ = ["VectorValue", "make_dataclass"]


class VectorValue:
    """Base of the generated dataclasses: conversion to the C runtime vector."""

    VECTOR: Vector

    def as_array(self) -> np.ndarray:
        """Return the fields, in C index order, as a float64 array."""
        return np.array([getattr(self, n) for n in self.VECTOR.names], dtype=float)

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        """Names of the fields, in the order of :meth:`as_array`."""
        return cls.VECTOR.names

    def replace(self, **changes):
        """A copy with some fields changed (checked again)."""
        return dataclasses.replace(self, **changes)


def make_dataclass(vec: Vector, cls_name: str, doc: str, namespace: dict | None = None,
                   module: str | None = None) -> type:
    """A frozen dataclass with one float field per entry of ``vec``, checked in
    ``__post_init__``.

    Parameters
    ----------
    vec : Vector
        The declaration.
    cls_name, doc : str
        The class's name and the first paragraph of its docstring; the Parameters
        section is generated from the fields, the Notes from the constraints.
    namespace : dict, optional
        Further class attributes (properties, methods).
    module : str, optional
        The module the class is published in (set as an attribute there if absent),
        so that instances pickle.

    Returns
    -------
    type
        A subclass of :class:`VectorValue` with ``VECTOR = vec``.
    """

    def __post_init__(obj):
        vec.check([getattr(obj, n) for n in vec.names], owner=cls_name)

    ns = {"__post_init__": __post_init__, "VECTOR": vec}
    ns.update(namespace or {})
    cls = dataclasses.make_dataclass(
        cls_name, [(f.name, float, dataclasses.field(default=f.default)) for f in vec.fields],
        bases=(VectorValue,), frozen=True, namespace=ns)
    params = "\n".join(f"{f.name} : float\n    {f.doc}, {f.unit} (default {f.default!r})."
                       for f in vec.fields)
    cons = "\n".join(f"* ``{c.relation.subs(REL_TOL, 0)}``: {c.reason}"
                     for c in vec.constraints)
    cls.__doc__ = (f"{doc}\n\nParameters\n----------\n{params}\n"
                   + (f"\nNotes\n-----\nConstraints (checked on construction):\n\n{cons}\n"
                      if cons else ""))
    if module:  # importable as module.cls_name, so that instances pickle (Dask workers)
        cls.__module__ = module
        if module in sys.modules and not hasattr(sys.modules[module], cls_name):
            setattr(sys.modules[module], cls_name, cls)
    return cls
