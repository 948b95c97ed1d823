"""The measured part of docs/NESTED_INTEGRAL.md: the bias cap and the +-5 % set.

The proof in docs/NESTED_INTEGRAL.md is written by hand; its numbers are not: the block
between :data:`BEGIN` and :data:`END` is :func:`measured_markdown`, written into the doc by
``python -m maglev_sym.reports.nested_integral [DOC]`` (:func:`update`), and
tests/test_model_error.py checks that the doc holds what the code writes.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

from ..analysis.compare import SAMPLE_PERIODS, TARGET, X0, Row
from ..analysis.model_error import (
    bias_cap,
    bias_runs,
    error_at_cap,
    jerk_cap,
    model_error_set,
    rest_bias,
)
from ..controllers import default_gains
from ..files.atomic_io import atomic_write_text
from ..plants import get_plant
from ..runtime.parameters import plant_params_class
from .model_error import set_table, ts_name

__all__ = ["BEGIN", "END", "COMMAND", "measured_markdown", "cap_markdown", "update", "main"]

BEGIN = "<!-- measured: begin (python -m maglev_sym.reports.nested_integral) -->"
END = "<!-- measured: end -->"
COMMAND = "python -m maglev_sym.reports.nested_integral"
#: the ball's runs of the cap: mass errors of the controller's model
BALL_MASS_ERRORS = (0.005, 0.01, 0.02, 0.03)
#: the ball's operating gap (its sine's centre), m, and the sine's period, s
_BALL_SINE = get_plant("levitated_ball").reference_defaults["sine"]
BALL_GAP, BALL_PERIOD = float(_BALL_SINE[0]), 2 * math.pi / float(_BALL_SINE[2])
#: the bandwidths of the closing sentence (one-at-a-time errors only)
OTHER_OMEGAS = (3.0, 8.0)


def cap_markdown() -> str:
    """The bias cap gamma omega^2 / 3 and its values for each plant's default gains."""
    beam, ball = get_plant("beam_balance"), get_plant("levitated_ball")
    gb, gl = default_gains("nested_integral", beam), default_gains("nested_integral", ball)
    cb, cl = bias_cap(gb), bias_cap(gl)
    b_ce = abs(rest_bias(beam, X0[0], "Ce", 0.05))
    b_m = abs(rest_bias(beam, X0[0], "m", 0.05))
    g = plant_params_class(ball)().g
    m_cap = error_at_cap(ball, BALL_GAP, "m", cl)
    runs = bias_runs(ball, BALL_GAP, "m", BALL_MASS_ERRORS, 4 * BALL_PERIOD, BALL_PERIOD)
    cells = []
    for rel, (status, t_stop, rms) in runs.items():
        got = f"tail RMS {rms:.2e} m" if not math.isnan(rms) else f"{status} at {t_stop:.3f} s"
        cells.append(f"m {100 * rel:+g} %: {got}")
    return "\n".join([
        "## The bias the integral can cancel: gamma omega^2 / 3", "",
        "A constant bias b of the acceleration channel (the plant's x1'' = F3 differs from the "
        "controller's model by b: e2' = e3 + b, as from an error of Ce or m) is cancelled only "
        "if the integral can hold it. At the steady state e1 = e2 = 0, e3 = -b, so zeta = "
        "(omega z, 0, 0, c) with c = -b / omega^2 and y = (omega z + c, c, c, c); v = 0 needs "
        "s3 = -c, i.e. s2 = -2 c, s1 = sat_gamma(y1) = -3 c (the outer two levels are not "
        "reached there, beta > 2 gamma, alpha K > 2 beta). So", "",
        "    abs(b) <= gamma omega^2 / 3,", "",
        "and a larger bias has no equilibrium: the inner saturation holds s1 at +-gamma and "
        "the error grows. A constant bias d of the jerk channel (e3' = v + d) needs v = "
        "-omega^3 s1 = -d: abs(d) <= gamma omega^3. `maglev_sym.analysis.model_error."
        "bias_cap`, `jerk_cap`; tests/test_model_error.py checks both on the declared law.", "",
        f"* Beam balance (gamma = {gb.gamma:g}, omega = {gb.omega:g}): gamma omega^2 / 3 = "
        f"{cb:.3g} rad/s^2 (gamma omega^3 = {jerk_cap(gb):.3g} rad/s^3). A +5 % error of the "
        f"model's Ce gives abs(b) = {b_ce:.3g} rad/s^2, of its m {b_m:.3g} rad/s^2, at rest at {X0[0]:g} rad "
        f"(`analysis.model_error.rest_bias`): {cb / max(b_ce, b_m):.0f} times below the cap.",
        f"* Levitated ball (gamma = {1e3 * gl.gamma:g} mm, omega = {gl.omega:g}): gamma "
        f"omega^2 / 3 = {cl:.3g} m/s^2, {100 * cl / g:.2f} % of g (gamma omega^3 = "
        f"{jerk_cap(gl):.3g} m/s^3). At the {1e3 * BALL_GAP:g} mm gap a mass error of "
        f"{100 * m_cap:+.2f} % of the controller's model reaches it. Runs of the ball's sine "
        f"from that gap, {4 * BALL_PERIOD:g} s, tail RMS over the last {BALL_PERIOD:g} s, "
        f"continuous time (`analysis.model_error.bias_runs`): {'; '.join(cells)}.",
        ""])


def measured_markdown() -> str:
    """The generated block of docs/NESTED_INTEGRAL.md (without its markers)."""
    row = Row("nested_integral", "nested_integral")
    s = model_error_set(row)
    others = {w: model_error_set(Row(f"omega = {w:g}", "nested_integral", (("omega", w),)), 0)
              for w in OTHER_OMEGAS}
    g = default_gains("nested_integral", get_plant("beam_balance"))
    bw = "; ".join(f"omega = {w:g}: worst one at a time {o.worst:.2e}"
                   + ("" if o.worst < TARGET else " (misses)") for w, o in others.items())
    return "\n".join([
        cap_markdown(),
        "## Measured: the issue's targets (beam balance, defaults)", "",
        f"Sine reference from the equilibrium current x0 = {X0}, 2 periods (16 s), dt = 1 ms, "
        "abs(u) <= 30 V, tail RMS of x1 - x1* over the last period [rad], the +-5 % set of "
        "`maglev_sym.analysis.compare` (`maglev_sym.analysis.model_error.model_error_set` on "
        f"`Row(\"nested_integral\", \"nested_integral\")`, gains K = {g.K:g}, alpha = "
        f"{g.alpha:g}, beta = {g.beta:g}, gamma = {g.gamma:g}, omega = {g.omega:g}); written "
        f"by `{COMMAND}`:", "",
        set_table(s), "",
        f"{s.n_runs:,} runs ({len(SAMPLE_PERIODS)} sample periods: "
        + ", ".join(ts_name(t) for t in SAMPLE_PERIODS) + f"), {s.n_runs - s.failed:,} "
        f"complete; peak abs(u) {s.peak_u:.1f} V. Target {TARGET:g} rad: met by {s.meets} of "
        f"the {s.n_errors} runs with a model error (worst {s.worst:.2e}). The bandwidth "
        f"matters: {bw}.", ""])


def update(path: str | Path = "docs/NESTED_INTEGRAL.md") -> Path:
    """Rewrite the block between :data:`BEGIN` and :data:`END` of ``path``.

    Raises
    ------
    ValueError
        If ``path`` does not hold the two markers, in that order.
    """
    path = Path(path)
    text = path.read_text(encoding="utf-8")
    i, j = text.find(BEGIN), text.find(END)
    if i < 0 or j < i:
        raise ValueError(f"{path} holds no block {BEGIN!r} ... {END!r}: nothing to update")
    atomic_write_text(path, text[:i + len(BEGIN)] + "\n" + measured_markdown() + text[j:])
    return path


def main(argv: list[str] | None = None) -> int:
    """``python -m maglev_sym.reports.nested_integral [DOC]``."""
    args = sys.argv[1:] if argv is None else argv
    print(f"wrote {update(*args[:1])}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
