"""What a controller declares: the :class:`Controller` record and shared helpers.

A controller is one module of this package defining ``CONTROLLER``.  Its ``law``
turns a plant's derivation (flat map, h, p) into the input in state form; its
``certificate`` gives the Lyapunov function or sliding surface whose decrease the
tests check through the generated C.  Code generation, the simulator, ``simulate``,
the CLI, sweeps, the Python twin and the embedded harnesses all iterate over the
registry (:func:`maglev_sym.controllers.controllers`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import sympy as sp

from ..spec.values import make_dataclass
from ..spec.vectors import Vector
from ..spec.vocabulary import check_vocabulary

__all__ = ["Controller", "ControlLaw", "ControllerState", "REF", "sat", "tracking_errors",
           "error_derivatives"]

#: reference derivatives (y*, y*', y*'', y*''') of the flat output
REF = sp.Matrix(sp.symbols("r0 r1 r2 r3", real=True))


def sat(s: sp.Expr, level: sp.Expr) -> sp.Expr:
    """Linear saturation sigma_m(s) of (15): s clipped to [-level, level].

    For a symbolic ``s`` the ``Min``/``Max`` are built unevaluated (arguments in SymPy's
    canonical order, as evaluation stores them): evaluating them compares ``s`` with
    ``-level`` and ``level`` through ``factor_terms`` of the whole argument, seconds per
    law, and for the laws here finds nothing to drop.  A number ``s``, or an ``s`` that is
    itself a ``Min``/``Max`` (which evaluation would flatten), is evaluated.
    """
    s, level = sp.sympify(s), sp.sympify(level)
    if s.is_number or isinstance(s, (sp.Min, sp.Max)):
        return sp.Min(sp.Max(s, -level), level)
    return sp.Min(sp.Max(s, -level, evaluate=False), level, evaluate=False)


def tracking_errors(derivation) -> sp.Matrix:
    """Flat output errors e = F(x) - (y*, y*', y*'')."""
    n = derivation.plant.n
    return derivation.flat_map - REF[:n, 0]


def error_derivatives(derivation, u_expr: sp.Expr) -> sp.Matrix:
    """e' along the true closed loop (plant with input ``u_expr``), unsimplified."""
    n = derivation.plant.n
    return derivation.closed_loop_flat_derivative(u_expr) - REF[1:n + 1, 0]


@dataclass(frozen=True)
class ControlLaw:
    """A derived control law: the input ``u`` and the named intermediate expressions."""

    u: sp.Expr
    p: sp.Expr
    parts: dict


@dataclass(frozen=True)
class ControllerState:
    """One internal state z of a controller (an integrator, an observer state...).

    Parameters
    ----------
    name : str
        Its name (also the SymPy symbol the law uses, ``sp.Symbol(name, real=True)``).
    unit : str
        Its unit.
    doc : str
        One line: what it is.
    """

    name: str
    unit: str
    doc: str

    @property
    def symbol(self) -> sp.Symbol:
        return sp.Symbol(self.name, real=True)


@dataclass(frozen=True, eq=False)
class Controller:
    """Declaration of one controller.

    Parameters
    ----------
    name : str
        Registry name; also the C function ``<prefix><name>`` and ``stage_<name>``.
    order : int
        Position in the registry (the C controller id follows the sorted (order, name)).
    title : str
        One line for headers, ``--help`` and reports.
    gains : Vector
        The gain vector (its fields, defaults, constraints).
    gains_class : str
        Name of the generated dataclass (``NestedGains``).
    law : callable
        ``law(derivation, h, p)`` -> :class:`ControlLaw`, with h, p in state form.
    certificate : callable
        ``certificate(derivation, law)`` -> ``{name: expr}``, evaluated by the generated
        ``<name>_<certificate_suffix>`` function (Lyapunov function, sliding surface).
    certificate_suffix : str
        ``lyapunov`` or ``surface``.
    certificate_doc : str
        Header comment of the certificate function.
    doc : str
        Header comment of the control function.
    states : tuple of ControllerState, optional
        The controller's internal states z (empty: a static law).  The law may use their
        symbols; ``dynamics`` gives z'.  Every generated function of such a controller
        takes the augmented state (x, z) (argument kind ``xa_<name>``), the simulator
        integrates it with z(0) = 0 and logs the plant's columns only.
    dynamics : callable, optional
        ``dynamics(derivation, law, u_applied, u_max)`` -> list of z' (one per state), in
        the state, the reference, the gains, the law's unclipped ``law.u``, the applied
        (clipped) input ``u_applied`` and the limit ``u_max`` (+inf: none).
    """

    name: str
    order: int
    title: str
    gains: Vector
    gains_class: str
    law: Callable
    certificate: Callable
    certificate_suffix: str
    certificate_doc: str
    doc: str
    module: str = ""
    states: tuple = ()
    dynamics: Callable | None = None

    def __post_init__(self):
        if bool(self.states) != (self.dynamics is not None):
            raise ValueError(f"controller {self.name!r}: states and dynamics go together")
        # the gain vector's C names (validator, size macro) follow the registered name
        object.__setattr__(self, "gains", self.gains.renamed(self.name))

    @property
    def gains_dataclass(self) -> type:
        """The frozen dataclass of this controller's gains (built once)."""
        cls = self.__dict__.get("_gains_dataclass")
        if cls is None:
            cls = make_dataclass(self.gains, self.gains_class, f"Gains of the {self.title}.",
                                 module=self.module or None)
            object.__setattr__(self, "_gains_dataclass", cls)
        return cls

    def gains_for(self, plant):
        """Default gains of this controller for ``plant``.

        Returns
        -------
        VectorValue
            An instance of :attr:`gains_dataclass`: the plant's ``gain_defaults`` entry
            for this controller if it has one, else the declared defaults.
        """
        values = plant.gain_defaults.get(self.name)
        return self.gains_dataclass() if values is None else self.gains_dataclass(*values)

    @property
    def state_symbols(self) -> tuple[sp.Symbol, ...]:
        """The symbols of the internal states z (empty for a static law)."""
        return tuple(s.symbol for s in self.states)

    @property
    def certificate_name(self) -> str:
        return f"{self.name}_{self.certificate_suffix}"

    def derive(self, derivation, h: sp.Expr | None = None, p: sp.Expr | None = None) -> ControlLaw:
        """The law on ``derivation`` with h, p (default: the derived state forms).

        Raises
        ------
        maglev_sym.spec.vocabulary.UnsupportedExpressionError
            If ``u`` or ``p`` use a SymPy construct the generated code cannot have
            (Heaviside from differentiating a Max, ...), naming this controller.
        """
        h = derivation.h_state if h is None else h
        p = derivation.p_state if p is None else p
        law = self.law(derivation, h, p)
        check_vocabulary([law.u, law.p], f"controller {self.name!r}")
        return law
