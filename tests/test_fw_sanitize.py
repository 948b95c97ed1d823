"""The firmware step under ASan + UBSan on random inputs (maglev_sym/embedded/fw_sanitize.py):
no sanitizer report, the error contract after every call, every refusal class reached."""

from __future__ import annotations

from maglev_sym.embedded.fw_sanitize import run_fw_sanitize
from maglev_sym.plants import plants
from maglev_sym.spec.status import Status


def test_the_firmware_step_survives_random_inputs_under_the_sanitizers():
    """Every plant and precision, every controller, 4,000 random steps each.  Kills: a step
    that writes u or the context before a check fails, an out-of-bounds index into a
    context array, a u beyond the voltage limit, a NaN that passes as OK; and a driver
    that never reaches a refusal (each class must be hit)."""
    results = run_fw_sanitize(steps=4000)
    assert {(r.plant, r.precision) for r in results} == {
        (p.name, prec) for p in plants().values() for prec in ("double", "float")}
    for r in results:
        assert r.passed, (r.plant, r.precision, r.stdout[-1500:], r.stderr[-1500:])
        for s in (Status.OK, Status.ERR_NONFINITE, Status.ERR_RANGE, Status.ERR_SINGULAR,
                  Status.ERR_LOW_GAIN):
            assert r.counts.get(int(s), 0) > 0, (r.plant, r.precision, s.name, r.counts)
