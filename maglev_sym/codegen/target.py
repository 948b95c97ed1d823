"""One generated file's target (a plant in one precision) and the plant's status and threshold tables."""

from __future__ import annotations

from ..plants import default_plant
from ..spec.status import STATUS_TABLE, c_meanings, status_name
from .c_printer import DOUBLE, Precision
from .kinds import arg_kinds

#: arguments of the widest function (the fused stages); the X-macro pads to it
MAX_ARGS = 6


def status_codes(plant=None) -> list[tuple[str, int, str]]:
    """(C macro, value, meaning) of every status of ``plant``'s API, from the status table."""
    plant = plant or default_plant()
    meaning = c_meanings(plant.status_text_fields())
    return [(status_name(r.code, plant.macro_prefix), r.code, meaning[r.code]) for r in STATUS_TABLE]


def thresholds(plant=None) -> dict[str, tuple[float, str]]:
    """Documented thresholds of the singular set: ``{C macro: (value, doc)}``."""
    plant = plant or default_plant()
    return {f"{plant.macro_prefix}{th.name}": (th.value, th.doc) for th in plant.thresholds()}


class Target:
    """What one generated file is for: a plant in one precision (names and types)."""

    def __init__(self, plant, prec: Precision):
        self.plant, self.prec = plant, prec
        self.T = prec.ctype
        self.prefix = plant.prefix if prec is DOUBLE else plant.float_prefix  # functions
        self.mp = plant.macro_prefix  # sizes and status codes (shared by both variants)
        self.tp = self.prefix.upper()  # thresholds (per variant: their literal type differs)
        self.kinds = arg_kinds(plant)

    def st(self, macro: str) -> str:
        return f"{self.mp}{macro}"

    def size(self, key: str) -> str:
        return self.kinds[key].size_macro


def arg_names(spec):
    return [k.name for k in spec.arg_kinds()]


def prototype(spec, tg: Target):
    args = ", ".join(f"const {tg.T} *{n}" for n in arg_names(spec))
    return f"int {tg.prefix}{spec.name}({args}, {tg.T} *out)"


def batch_prototype(spec, tg: Target):
    args = ", ".join(f"const {tg.T} *{n}" for n in arg_names(spec))
    return f"long {tg.prefix}{spec.name}_batch(long n, {args}, {tg.T} *out, int *status)"


def used_kinds(specs) -> list:
    seen = {}
    for s in specs:
        for a, k in zip(s.args, s.arg_kinds()):
            seen.setdefault(a, k)
    return list(seen.items())
