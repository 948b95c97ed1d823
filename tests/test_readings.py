"""The readings of the ambiguous Section 4 data are what they claim to be."""

from __future__ import annotations

import math

import pytest

from maglev_sym.paper.printed import SECTION4
from maglev_sym.studies.readings import READINGS, Reading, assess, markdown

BY_KEY = {r.key: r for r in READINGS}


def test_ce_readings_scale_the_printed_value():
    assert BY_KEY["printed"].params().Ce == SECTION4["Ce"]
    assert BY_KEY["ce_e5"].params().Ce == pytest.approx(10 * SECTION4["Ce"], rel=1e-15)
    assert BY_KEY["lever_arm"].params().Ce == pytest.approx(SECTION4["Ce"] * SECTION4["l"],
                                                            rel=1e-15)


@pytest.mark.parametrize("key", ["flat_x0", "ce_e5_flat_x0"])
def test_flat_reading_starts_with_f3_equal_to_one_half(lib, key):
    reading = BY_KEY[key]
    x0 = reading.x0(-0.1)
    F = lib.call("flat_map", x0, reading.params().as_array())
    assert F[0] == -0.1 and F[1] == 0.0 and F[2] == pytest.approx(0.5, rel=1e-12)
    assert reading.x0(0.0) is None  # sin x1 = 0: on the singular set


def test_current_reading_keeps_the_printed_current():
    assert BY_KEY["printed"].x0(0.3) == (0.3, 0.0, 0.5)


def test_a_reading_that_stops_is_not_reproduced():
    # Ce x 1e-3 leaves 0.5 A far from any equilibrium current: the nested runs must stop
    weak = Reading("weak", "weak", "test only", ce_factor=1e-3)
    res = assess(weak)
    assert not res.runs["fig2_nested_rest_to_rest"].completed
    assert not res.reproduces and not res.verdicts["Fig. 2-4"][0]
    table = markdown([res])
    assert "| weak |" in table and "not reproduced" in table
    assert math.isfinite(res.runs["fig2_nested_rest_to_rest"].t_stop)
