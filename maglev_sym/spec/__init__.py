"""Declarations: runtime vectors, the status table, the SymPy vocabulary of generated code
(one declaration per fact).

Plants (:mod:`maglev_sym.plants`), controllers (:mod:`maglev_sym.controllers`) and
references (:mod:`maglev_sym.references`) are built from these pieces; code generation,
the bindings, the simulator and the analyses iterate over them.
"""

from .status import BLOWUP, STATUS_TABLE, Status, StatusRow, c_meanings, status_name, stop_reasons
from .values import VectorValue, make_dataclass
from .vectors import REL_TOL, Constraint, Field, Vector

__all__ = ["Field", "Constraint", "Vector", "VectorValue", "make_dataclass", "REL_TOL",
           "STATUS_TABLE", "Status", "StatusRow", "BLOWUP", "status_name", "stop_reasons",
           "c_meanings"]
