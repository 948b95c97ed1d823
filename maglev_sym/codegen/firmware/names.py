"""The C names of the firmware API and its named structs (one field per declared quantity).

Every struct is printed from a declaration: the plant's parameter vector, a controller's
gain vector, the plant's measured states, the reference's derivatives; so the header has
no positional magic numbers, and a firmware writes ``plant.Ce = ...``, never ``p[0]``.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...controllers import controllers
from ...plants.base import Plant
from ...references import DERIVATIVE_NAMES, REFERENCES
from ..c_printer import DOUBLE, Precision

__all__ = ["FwNames", "fw_names", "struct_lines", "STEP_FIELDS", "READY"]

#: the value of ``ctx->ready`` after a successful init (any other value: not initialised)
READY = 0x4D4C  # "ML"

#: the ``ref`` struct's fields: y* and its derivatives (the controller's ``ref`` vector)
STEP_FIELDS = DERIVATIVE_NAMES


@dataclass(frozen=True)
class FwNames:
    """The names of one plant's firmware API in one precision."""

    plant: Plant
    prec: Precision

    @property
    def T(self) -> str:  # noqa: N802 (the C scalar type)
        return self.prec.ctype

    @property
    def p(self) -> str:
        """Function prefix: ``maglev_`` (double) or ``maglevf_`` (float)."""
        return self.plant.prefix if self.prec is DOUBLE else self.plant.float_prefix

    @property
    def mp(self) -> str:
        """Macro prefix (status codes, sizes): shared by both precisions."""
        return self.plant.macro_prefix

    @property
    def tp(self) -> str:
        """Threshold macro prefix (per precision: the literal's type differs)."""
        return self.p.upper()

    @property
    def h(self) -> str:
        """Prefix of the translation unit's static helpers (unique: MISRA C:2012 5.9)."""
        return f"{self.p}fw_"

    @property
    def H(self) -> str:  # noqa: N802 (a macro prefix)
        """Prefix of the firmware API's own macros (sizes, ranges): ``MAGLEV_FW_`` or
        ``MAGLEVF_FW_`` (per precision: the float file's literals differ)."""
        return self.h.upper()

    @property
    def nchain(self) -> str:
        """The macro of the observed chain's size (the header's observer arrays)."""
        return f"{self.H}NCHAIN"

    @property
    def ready(self) -> str:
        """The macro of ``ctx->ready`` after a successful init (the source's)."""
        return f"{self.H}READY"

    def nq(self, controller) -> str:
        """The macro of the length of a controller's parameter-only terms ``ctx->q``."""
        return f"{self.H}NQ_{controller.name.upper()}"

    def nout(self, controller) -> str:
        """The macro of the length of a controller's law kernel buffer (outputs, aux)."""
        return f"{self.H}NOUT_{controller.name.upper()}"

    def t(self, what: str) -> str:
        """A type name: ``<prefix>fw_<what>_t``."""
        return f"{self.p}fw_{what}_t"

    def ctx(self, controller) -> str:
        return f"{self.p}{controller.name}_ctx_t"

    def gains(self, controller) -> str:
        return f"{self.p}{controller.name}_gains_t"

    @property
    def stem(self) -> str:
        s = self.plant.file_stem
        return f"{s}_fw" if self.prec is DOUBLE else f"{s}_fw_f32"

    @property
    def api_header(self) -> str:
        """The plant's checked-API header (sizes, status codes, thresholds)."""
        s = self.plant.file_stem
        return f"{s}.h" if self.prec is DOUBLE else f"{s}_f32.h"

    @property
    def n_ref(self) -> int:
        return self.plant.n + 1

    @property
    def measured(self) -> tuple[int, ...]:
        return self.plant.measured_indices


def fw_names(plant: Plant, prec: Precision) -> FwNames:
    """The :class:`FwNames` of ``plant`` in ``prec``."""
    return FwNames(plant, prec)


def _struct(name: str, doc: str, fields) -> list[str]:
    """A typedef'd struct; ``fields`` are (C declaration, comment)."""
    L = [f"/* {doc} */", "typedef struct {"]
    L += [f"  {decl}; /* {comment} */" for decl, comment in fields]
    return L + [f"}} {name};", ""]


def struct_lines(n: FwNames) -> list[str]:
    """The header's named structs: plant, measurements, reference, limits, sine, gains."""
    T, pl = n.T, n.plant
    L = _struct(n.t("plant"), pl.params.doc, [
        (f"{T} {f.name}", f"{f.doc} [{f.unit}]") for f in pl.params.fields])
    L += _struct(n.t("meas"), "what the rig measures, sampled once per period", [
        (f"{T} {pl.state[i].name}", f"{pl.state[i].doc} [{pl.state[i].unit}]")
        for i in n.measured])
    L += _struct(n.t("ref"), "the reference y* and its first derivatives", [
        (f"{T} {STEP_FIELDS[k]}", f"y*, time derivative {k}") for k in range(n.n_ref)])
    L += _struct(n.t("limits"), "the amplifier's limit and the observer's bandwidth", [
        (f"{T} u_max", f"voltage limit |u| <= u_max [V] (> 0; {n.mp}NO_LIMIT: none)"),
        (f"{T} observer_bandwidth", "observer bandwidth [rad/s] (> 0): its poles are "
         "exp(-bandwidth Ts)")])
    sine = REFERENCES["sine"].vector
    L += _struct(n.t("sine"), sine.doc, [(f"{T} {f.name}", f"{f.doc} [{f.unit}]")
                                          for f in sine.fields])
    for c in controllers().values():
        L += _struct(n.gains(c), f"{c.title}: gains", [
            (f"{T} {f.name}", f"{f.doc} [{f.unit}]" if f.unit else f.doc)
            for f in c.gains.fields])
    return L
