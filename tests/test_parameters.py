"""Validation of the parameter and gain dataclasses (maglev_sym.runtime.parameters).

Every invalid field must raise ValueError whose message names the field; the
paper's values (Section 4) must construct and keep their documented order.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from sampling import PAPER_PLANT as PAPER_PLANT_ARRAY

from maglev_sym.paper.printed import SECTION4
from maglev_sym.runtime.parameters import (
    PAPER_NESTED,
    PAPER_PLANT,
    PAPER_SLIDING,
    BezierReference,
    NestedGains,
    PlantParams,
    SineReference,
    SlidingGains,
)

NON_POSITIVE = [0.0, -0.0, -1.0, -1e-300, -math.inf]
NON_FINITE = [math.nan, math.inf, -math.inf, np.float64("nan")]
NOT_A_NUMBER = ["1.0", "a", None, [1.0], 1 + 2j]

POSITIVE_CLASSES = [
    (PlantParams, ("Ce", "J", "l", "m", "g", "r", "L", "R")),
    (NestedGains, ("K", "alpha", "beta", "omega")),
    (SlidingGains, ("W", "lambda1", "lambda2")),
]


def _names_field(cls, name):
    """Regex matching a message that names ``cls.name`` (``l`` must not match ``lambda1``)."""
    return rf"{cls.__name__}\.{re.escape(name)}\b"


def _positive_cases():
    for cls, names in POSITIVE_CLASSES:
        for name in names:
            for bad in NON_POSITIVE + NON_FINITE + NOT_A_NUMBER + [True, False]:
                yield pytest.param(cls, name, bad, id=f"{cls.__name__}.{name}={bad!r}")


@pytest.mark.parametrize(("cls", "name", "bad"), list(_positive_cases()))
def test_invalid_positive_field_raises_naming_it(cls, name, bad):
    """Non-positive, NaN, infinite, non-numeric (or bool) values are rejected by field name."""
    kwargs = {name: bad}
    if cls is NestedGains and name == "K" and isinstance(bad, float) and bad > 0:
        kwargs["alpha"] = 1e9  # keep alpha*K >= 2*beta irrelevant to the check under test
    with pytest.raises(ValueError, match=_names_field(cls, name)):
        cls(**kwargs)


@pytest.mark.parametrize(("K", "alpha", "beta"), [
    (1.0, 2.9, 1.5),          # the paper's alpha = 3 lowered just below 2 beta
    (1.0, 3.0 * (1 - 1e-9), 1.5),
    (0.5, 3.0, 1.5),          # alpha > 2 beta (printed (26)) but alpha K < 2 beta
    (2.0, 1.0, 1.5),
])
def test_nested_gains_reject_alpha_K_below_2_beta(K, alpha, beta):
    """The corrected condition (26) alpha*K >= 2*beta: the message names alpha, K and beta."""
    with pytest.raises(ValueError) as info:
        NestedGains(K=K, alpha=alpha, beta=beta)
    msg = str(info.value)
    assert "alpha*K" in msg and "2*beta" in msg, msg


@pytest.mark.parametrize("seed", range(5))
def test_nested_gains_accept_the_boundary_alpha_K_equal_2_beta(seed):
    """alpha = 2 beta / K (rule (27) generalised) passes despite floating-point rounding."""
    rng = np.random.default_rng(seed)
    for K, beta in rng.uniform(0.01, 100.0, (200, 2)):
        g = NestedGains(K=float(K), alpha=float(2 * beta / K), beta=float(beta))
        assert g.alpha * g.K == pytest.approx(2 * g.beta, rel=1e-14)


def _reference_cases():
    for cls in (BezierReference, SineReference):
        for name in cls.field_names():
            for bad in NON_FINITE:
                yield pytest.param(cls, name, bad, id=f"{cls.__name__}.{name}={bad!r}")


@pytest.mark.parametrize(("cls", "name", "bad"), list(_reference_cases()))
def test_reference_non_finite_field_raises_naming_it(cls, name, bad):
    kwargs = {name: bad}
    if cls is BezierReference and name == "t_i":
        kwargs["t_f"] = math.inf if bad == -math.inf else 7.0
    with pytest.raises(ValueError, match=_names_field(cls, name)):
        cls(**kwargs)


# Regression: a non-numeric reference field (a string, None) used to reach
# math.isfinite() unchecked and raise TypeError without naming the field (found by
# this test; fixed in parameters.py by commit 5d43a1e, _check_finite).
@pytest.mark.parametrize(("cls", "name"), [
    (BezierReference, "x_i"), (BezierReference, "x_f"), (BezierReference, "t_i"),
    (BezierReference, "t_f"), (SineReference, "c"), (SineReference, "a"),
    (SineReference, "w"),
])
def test_reference_string_field_raises_value_error_naming_it(cls, name):
    with pytest.raises(ValueError, match=_names_field(cls, name)):
        cls(**{name: "a"})


@pytest.mark.parametrize(("t_i", "t_f"), [(0.0, 0.0), (7.0, 0.0), (1.0, 1.0 - 1e-12),
                                          (-1.0, -2.0), (5.0, 5.0)])
def test_bezier_rejects_t_f_not_after_t_i(t_i, t_f):
    with pytest.raises(ValueError, match=r"t_f\b.*t_i\b"):
        BezierReference(t_i=t_i, t_f=t_f)


def test_references_accept_any_finite_geometry():
    """No positivity is implied for references: negative angles, times, amplitude, frequency."""
    b = BezierReference(x_i=0.4, x_f=-0.3, t_i=-2.0, t_f=-1.0)
    assert tuple(b.as_array()) == (0.4, -0.3, -2.0, -1.0)
    s = SineReference(c=-0.2, a=-0.1, w=-3.0)
    assert tuple(s.as_array()) == (-0.2, -0.1, -3.0)
    assert tuple(SineReference(a=0.0, w=0.0).as_array()) == (0.4, 0.0, 0.0)


def test_paper_values_construct_in_documented_order():
    """Section 4: Ce = 9.9081e-6, J = 0.01, l = 0.2, m = 0.6, g = 9.81, r = 0.009,
    L = 0.2703, R = 4.5; alpha = 3, beta = 1.5, K = 1; W = 20, lambda1 = 36, lambda2 = 24;
    rest-to-rest -0.1 -> 0.4 in 7 s; sine 0.4 + 0.1 sin(pi t / 4)."""
    assert PlantParams.field_names() == ("Ce", "J", "l", "m", "g", "r", "L", "R")
    # by name against the transcription of Section 4: a swapped default or order fails
    np.testing.assert_array_equal(
        PlantParams().as_array(), [SECTION4[n] for n in PlantParams.field_names()])
    np.testing.assert_array_equal(PlantParams().as_array(), PAPER_PLANT_ARRAY)
    assert PAPER_PLANT == PlantParams()
    # the plant's declared start is the paper's x0 (the declaration may not import it)
    from maglev_sym.plants import default_plant

    assert default_plant().default_initial_state() == tuple(SECTION4["x0_rest_to_rest"])
    assert NestedGains.field_names() == ("K", "alpha", "beta", "omega")
    np.testing.assert_array_equal(PAPER_NESTED.as_array(), [1.0, 3.0, 1.5, 1.0])
    assert SlidingGains.field_names() == ("W", "lambda1", "lambda2")
    np.testing.assert_array_equal(PAPER_SLIDING.as_array(), [20.0, 36.0, 24.0])
    np.testing.assert_array_equal(BezierReference().as_array(), [-0.1, 0.4, 0.0, 7.0])
    np.testing.assert_array_equal(SineReference().as_array(), [0.4, 0.1, math.pi / 4])
    assert PlantParams().as_array().dtype == np.float64


def test_derived_plant_constants():
    """alpha1 = Ce/(J l^2), alpha2 = m g r / J, hand-computed from the paper's values."""
    p = PlantParams()
    assert p.alpha1 == pytest.approx(SECTION4["Ce"] / (0.01 * 0.04), rel=1e-15)
    assert p.alpha2 == pytest.approx(0.6 * 9.81 * 0.009 / 0.01, rel=1e-15)
    assert p.alpha1 == pytest.approx(0.02477025, rel=1e-12)
    assert p.alpha2 == pytest.approx(5.2974, rel=1e-12)


def test_numpy_scalars_are_accepted():
    p = PlantParams(l=np.float64(0.2), m=np.int64(1))
    assert p.l == 0.2 and p.m == 1
    NestedGains(K=np.float32(1.0))


def test_perturbed_validates_and_rejects_unknown_names():
    p = PlantParams().perturbed(R=0.1, L=-0.5)
    assert p.R == pytest.approx(4.95) and p.L == pytest.approx(0.13515)
    assert p.Ce == PlantParams().Ce
    with pytest.raises(ValueError, match="R"):
        PlantParams().perturbed(R=-1.0)  # R * 0 = 0
    with pytest.raises(ValueError, match="unknown"):
        PlantParams().perturbed(Q=0.1)


def test_dataclasses_are_frozen():
    with pytest.raises(AttributeError):
        PAPER_PLANT.R = 1.0  # type: ignore[misc]
