"""The status table, declared once.

Every status code of the generated C API and of the generated simulator is one row
here.  From this table the code generator prints the C macros, Python gets the
:class:`Status` enum and the simulator's stop-reason names and texts
(:data:`STOP_REASONS`), and the manifest lists them.  Thresholds are constants
printed into the texts, never typed in them.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

__all__ = ["StatusRow", "STATUS_TABLE", "Status", "BLOWUP", "status_name",
           "stop_reasons", "c_meanings"]

#: |x2|, |x3| or |u| above this ends a simulation with ``blowup``
BLOWUP = 1e6


@dataclass(frozen=True)
class StatusRow:
    """One status: code, C macro suffix, stop-reason name, C meaning, simulator text.

    ``text`` may contain ``{gap}`` and ``{p_min}``, filled with the plant's description
    of its air gap and its thresholds (see :func:`stop_reason`).
    """

    code: int
    macro: str
    reason: str
    meaning: str
    text: str
    simulator_only: bool = False


STATUS_TABLE: tuple[StatusRow, ...] = (
    StatusRow(0, "OK", "completed", "success; outputs written", "the run reached t_final"),
    StatusRow(1, "ERR_NONFINITE", "nonfinite", "an input is NaN or infinite",
              "a state or input became NaN/inf"),
    StatusRow(2, "ERR_PARAM", "invalid_parameter",
              "invalid parameter or gain vector (violates a declared constraint)",
              "invalid parameter or gain"),
    StatusRow(3, "ERR_SINGULAR", "zero_air_gap",
              "state in the singular set: {gap_c} (zero air gap)", "{gap}"),
    StatusRow(4, "ERR_LOW_GAIN", "zero_current",
              "input gain |p| < {prefix}P_MIN (current ~ 0): no linearizing input",
              "|p| < {p_min:g}: the current is ~0, the input has no effect on the jerk"),
    StatusRow(5, "ERR_DOMAIN", "no_real_current", "no real current: {domain} (flat inverse)",
              "{domain}"),
    StatusRow(6, "ERR_OVERFLOW", "overflow", "finite inputs gave a non-finite result (overflow)",
              "finite inputs gave a non-finite result"),
    StatusRow(7, "ERR_NULL", "null_pointer", "a pointer argument is NULL",
              "a NULL pointer was passed"),
    StatusRow(8, "SIM_BLOWUP", "blowup",
              f"|x2|, |x3| or |u| exceeded the blow-up bound {BLOWUP:g}",
              f"|x2|, |x3| or |u| exceeded {BLOWUP:g}", simulator_only=True),
    StatusRow(9, "SIM_BADARG", "bad_argument",
              "invalid simulator argument (dt <= 0, n_steps < 0, hold < 0, unknown id)",
              "invalid simulator argument", simulator_only=True),
    StatusRow(10, "ERR_RANGE", "out_of_range",
              "a measured or estimated state is outside the plant's declared physical range "
              "(the firmware step)", "the state left the plant's declared physical range"),
)

# the codes are the table's positions: a row cannot be inserted without renumbering
assert [r.code for r in STATUS_TABLE] == list(range(len(STATUS_TABLE)))

Status = enum.IntEnum("Status", {r.macro: r.code for r in STATUS_TABLE}, module=__name__)
Status.__doc__ = "Status codes of the generated C API and simulator (MAGLEV_<name>)."


def status_name(code: int, prefix: str = "MAGLEV_") -> str:
    """C macro of a status code, e.g. ``MAGLEV_ERR_SINGULAR``."""
    return prefix.upper() + STATUS_TABLE[code].macro


def stop_reasons(text_fields: dict) -> dict[int, tuple[str, str]]:
    """code -> (name, explanation) of every stop reason, texts filled from ``text_fields``.

    ``text_fields`` comes from the plant (:meth:`maglev_sym.plants.Plant.status_text_fields`):
    its air-gap condition, its thresholds and its flat-inverse domain.
    """
    return {r.code: (r.reason, r.text.format(**text_fields)) for r in STATUS_TABLE}


def c_meanings(text_fields: dict) -> dict[int, str]:
    """code -> meaning in the C API (header comments, manifest, Python error messages)."""
    return {r.code: r.meaning.format(**text_fields) for r in STATUS_TABLE}
