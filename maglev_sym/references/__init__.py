"""Reference trajectories of the flat output, declared once, with derivatives to the third.

Each :class:`Reference` has a parameter :class:`~maglev_sym.spec.vectors.Vector`, so the
generated C takes the reference's parameters as a runtime input instead of baking them
in.  :data:`REFERENCES` is the registry (its order is the C reference id).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from ..spec.values import make_dataclass
from ..spec.vectors import Constraint, Field, Vector

__all__ = ["DERIVATIVE_NAMES", "Reference", "REFERENCES", "get_reference", "reference_id",
           "BEZIER_SYMBOLS", "SINE_SYMBOLS", "bezier_psi", "bezier", "sine", "N_DERIVATIVES", "t", "TICK",
           "check_time_reduction"]

#: the names of y* and its time derivatives: the outputs of ``<prefix>ref_<name>`` and the
#: fields of the firmware API's ``<prefix>fw_ref_t`` (enough for a chain of order 5)
DERIVATIVE_NAMES = tuple(f"d{k}" for k in range(6))

#: the controllers need y*, y*', y*'', y*'''
N_DERIVATIVES = 4
t = sp.Symbol("t", real=True)
_tau = sp.Symbol("tau", real=True)

BEZIER = Vector("bezier", "refp", "Bezier reference parameters (x_i, x_f, t_i, t_f)", [
    Field("x_i", -0.1, "rad", "Initial value of the flat output"),
    Field("x_f", 0.4, "rad", "Final value of the flat output"),
    Field("t_i", 0.0, "s", "Start of the transition"),
    Field("t_f", 7.0, "s", "End of the transition (the paper: 'after 7 seconds')"),
], constraints=[Constraint(sp.Symbol("t_f", real=True) > sp.Symbol("t_i", real=True),
                           "the transition must end after it starts")])
x_i, x_f, t_i, t_f = BEZIER.symbols
BEZIER_SYMBOLS = BEZIER.symbols

SINE = Vector("sine", "refp", "sine reference parameters (c, a, w)", [
    Field("c", 0.4, "rad", "Offset"),
    Field("a", 0.1, "rad", "Amplitude"),
    Field("w", math.pi / 4, "rad/s", "Angular frequency (the paper: pi/4)"),
])
c_off, a_amp, w_freq = SINE.symbols
SINE_SYMBOLS = SINE.symbols


#: the tick period of the tick-count time of the ``*_ticks`` entry points: t = ticks * tick,
#: ticks a uint32 counter (49.7 days at 1 ms)
TICK = Vector("tick", "tick", "tick period [s]: t = ticks * tick (the *_ticks entry points)", [
    Field("tick", 1e-3, "s", "tick period: the time is t = ticks * tick", positive=True)])


def bezier_psi(tau: sp.Expr = _tau) -> sp.Expr:
    """psi(tau) = tau^5 (126 - 420 tau + 540 tau^2 - 315 tau^3 + 70 tau^4)."""
    return tau**5 * (126 - 420 * tau + 540 * tau**2 - 315 * tau**3 + 70 * tau**4)


def bezier() -> list[sp.Expr]:
    """Rest-to-rest reference and its first three time derivatives.

    tau = (t - t_i)/(t_f - t_i) is clipped to [0, 1].  Because psi^(k)(0) =
    psi^(k)(1) = 0 for k = 1..4, evaluating the derivatives of psi at the clipped
    tau gives the exact derivatives of the clipped reference for every t (zero
    outside the transition), without any piecewise definition.
    """
    T = t_f - t_i
    tau_clipped = sp.Min(sp.Max((t - t_i) / T, 0), 1)
    psi = bezier_psi(_tau)
    out = []
    for k in range(N_DERIVATIVES):
        dpsi = sp.diff(psi, _tau, k)
        out.append((x_i if k == 0 else 0) + (x_f - x_i) * dpsi.subs(_tau, tau_clipped) / T**k)
    return out


def sine() -> list[sp.Expr]:
    """y*(t) = c + a sin(w t) and its first three time derivatives."""
    ref = c_off + a_amp * sp.sin(w_freq * t)
    return [sp.diff(ref, t, k) for k in range(N_DERIVATIVES)]


@dataclass(frozen=True, eq=False)
class Reference:
    """A reference: name, parameter vector, y* and derivatives, dataclass name, doc."""

    name: str
    vector: Vector
    derivatives: Callable[[], list[sp.Expr]]
    class_name: str
    doc: str
    #: fields that are instants (shifted with the time origin; the first is the new
    #: origin of the ``*_ticks`` entry points' reduction); empty: none
    instants: tuple[str, ...] = ()
    #: the period in t of every derivative, as a function of the parameters (``None``: not
    #: periodic); the ``*_ticks`` entry points reduce t modulo it
    period: Callable[[], sp.Expr] | None = None

    @property
    def dataclass(self) -> type:
        cls = self.__dict__.get("_dataclass")
        if cls is None:
            cls = make_dataclass(self.vector, self.class_name, self.doc, module=__name__)
            object.__setattr__(self, "_dataclass", cls)
        return cls


REFERENCES: dict[str, Reference] = {
    "bezier": Reference(
        "bezier", BEZIER, bezier, "BezierReference",
        "Rest-to-rest reference y*(t) = x_i + (x_f - x_i) psi((t - t_i)/(t_f - t_i)).\n\n"
        "psi is the degree-9 polynomial with psi(0) = 0, psi(1) = 1 and vanishing\n"
        "derivatives of order 1..4 at both ends; tau is clipped to [0, 1].  The paper\n"
        "says only that the beam reaches x_f \"after 7 seconds\"; we take t_i = 0, t_f = 7 s.",
        instants=("t_i", "t_f")),
    "sine": Reference(
        "sine", SINE, sine, "SineReference",
        "Sinusoidal reference y*(t) = c + a sin(w t) (paper: 0.4 + 0.1 sin(pi t / 4)).",
        period=lambda: 2 * sp.pi / w_freq),
}


def check_time_reduction(ref: Reference) -> None:
    """Prove that the ``*_ticks`` reduction of ``ref``'s time leaves every derivative unchanged.

    The reduction moves the time origin to the first instant s (``t - s``, every instant
    ``- s``), then takes t modulo the period.  Both must be exact symmetries of the
    derivatives; SymPy checks ``d_k(t - s; instants - s) == d_k(t)`` and
    ``d_k(t + P) == d_k(t)``.

    Raises
    ------
    ValueError
        If a declared instant is not a field, or a symmetry does not hold.
    """
    ders = ref.derivatives()
    by_name = dict(zip(ref.vector.names, ref.vector.symbols))
    unknown = [n for n in ref.instants if n not in by_name]
    if unknown:
        raise ValueError(f"reference {ref.name}: instants {unknown} are not fields")
    moves = []
    if ref.instants:
        s = sp.Symbol("s_shift", real=True)
        moves.append(("time origin", {t: t - s, **{by_name[n]: by_name[n] - s
                                                    for n in ref.instants}}))
    if ref.period is not None:
        moves.append(("period", {t: t + ref.period()}))
    for what, sub in moves:
        for k, d in enumerate(ders):
            if sp.simplify(sp.expand_trig(d.xreplace(sub) - d)) != 0:
                raise ValueError(f"reference {ref.name}: derivative {k} is not invariant "
                                 f"under its declared {what}")


def get_reference(name: str | Reference) -> Reference:
    if isinstance(name, Reference):
        return name
    if not isinstance(name, str) or name not in REFERENCES:
        raise ValueError(f"reference must be one of {list(REFERENCES)}, got {name!r}")
    return REFERENCES[name]


def reference_id(name: str) -> int:
    """C id of a reference (``MAGLEV_REF_<NAME>``)."""
    return list(REFERENCES).index(get_reference(name).name)
