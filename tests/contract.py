"""The C API's contract, stated per function *family*: which functions a plant's library
has, the arguments each takes and the checks its wrapper makes, and which arguments are
validated.

Stated here by hand, independently of ``maglev_sym/codegen/functions.py`` (the tests
compare the two), but per family and instantiated by iterating the registries, so that a
controller or reference is covered the moment it is declared:

* ``plant_rhs``, ``flat_map``, ``h_p`` check the gap; ``flat_inverse`` the gap, then the
  domain (a real current exists);
* every reference ``ref_<r>`` makes no domain check;
* every controller ``<c>``, its certificate ``<c>_<suffix>`` and its stage
  ``stage_<c>`` check the gap, then the low gain; a controller with internal states
  takes the augmented state ``xa_<c>`` and, in ``<c>`` itself, the voltage limit;
* every ``<c>_limited`` checks the gap, then the current, then the low gain, against the
  runtime limits.
"""

from __future__ import annotations

from maglev_sym.codegen.kinds import state_key
from maglev_sym.controllers import controllers
from maglev_sym.references import REFERENCES

#: the status codes of the API (generated/maglev.h), stated here
OK, NONFINITE, PARAM, SINGULAR, LOW_GAIN, DOMAIN, OVERFLOW, NULL = range(8)
#: the rejection each check makes
REJECTS = {"gap": SINGULAR, "low_gain": LOW_GAIN, "min_current": LOW_GAIN, "domain": DOMAIN}
#: arguments always validated (ERR_PARAM): the plant vectors and the limits
ALWAYS_VALIDATED = {"plant", "plant_ctrl", "umax", "limits"}


def contract(plant) -> dict[str, tuple[tuple[str, ...], tuple[str, ...]]]:
    """``{function: (argument kinds, checks)}`` of ``plant``'s library, in generated order."""
    del plant  # the families are the same for every plant; their arguments are the plant's
    out = {"plant_rhs": (("x", "u", "plant"), ("gap",)),
           "flat_map": (("x", "plant"), ("gap",)),
           "flat_inverse": (("F", "plant"), ("gap", "domain")),
           "h_p": (("x", "plant"), ("gap",))}
    for r in REFERENCES:
        out[f"ref_{r}"] = (("t", r), ())
    cs = list(controllers().values())
    checked = ("gap", "low_gain")
    for c in cs:
        out[c.name] = ((state_key(c), "ref", "plant", c.name) + (("umax",) if c.states else ()),
                       checked)
    for c in cs:
        out[c.certificate_name] = ((state_key(c), "ref", "plant", c.name), checked)
    for c in cs:
        out[f"stage_{c.name}"] = ((state_key(c), "ref", "plant", "plant_ctrl", c.name, "umax"),
                                  checked)
    for c in cs:
        out[f"{c.name}_limited"] = ((state_key(c), "ref", "plant", c.name, "limits"),
                                    ("gap", "min_current", "low_gain"))
    return out


def validated(key: str) -> bool:
    """Whether an argument of kind ``key`` is validated (status 2 when invalid): the plant
    vectors and the limits always; a controller's gains and a reference's parameters when
    their declaration has constraints (the LQR's gains and the sine have none)."""
    if key in ALWAYS_VALIDATED:
        return True
    if key in controllers():
        return bool(controllers()[key].gains.constraints)
    if key in REFERENCES:
        return bool(REFERENCES[key].vector.constraints)
    return False


def controller_of(name: str):
    """The controller a function belongs to (``stage_lqr``, ``lqr_limited`` -> lqr), or None."""
    for c in controllers().values():
        if name in (c.name, c.certificate_name, f"stage_{c.name}", f"{c.name}_limited"):
            return c
    return None
