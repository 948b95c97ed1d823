"""Admissible point sets keep only references a controller can be evaluated at.

The LQR baseline takes the flat inverse at the reference, x*(t) = F^-1(y*, y*', y*'').
Where y*'' asks for a negative squared current (beam balance: y*'' + alpha2 cos y* < 0,
5.7 % of the unconstrained draws of the reference in :mod:`.precision`) the square root
is NaN in both variants, both wrappers return the overflow status, and the point is
never compared: the float-versus-double sets then cover only ~94 % of their points.  No
controller can track such a reference (no real current produces it), so the sets redraw
it.  Whether a point is real is decided by the CasADi algorithm evaluated in double
(:func:`.precision.running_error`), not by the generated C under test.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

__all__ = ["redraw"]


def redraw(evaluate: Callable[[], np.ndarray], refs: np.ndarray,
           draw: Callable[[int], np.ndarray], rounds: int = 20) -> int:
    """Redraw, in place, the rows of ``refs`` at which ``evaluate()`` has a NaN.

    Parameters
    ----------
    evaluate : callable
        ``evaluate()`` -> (n, k) values of the algorithm at the current ``refs``.
    refs : (n, len) ndarray
        The references, modified in place.
    draw : callable
        ``draw(m)`` -> (m, len) new references.
    rounds : int
        At most this many redraws; it stops early when no row is NaN or when the
        number of NaN rows has not fallen for three rounds (NaN for another reason:
        those rows are kept).

    Returns
    -------
    int
        The number of rows still NaN.
    """
    best, stalled = len(refs) + 1, 0
    for _ in range(rounds):
        bad = np.isnan(evaluate()).any(axis=1)
        if not bad.any():
            return 0
        # a few rows redrawn can all land on unrealisable references again: stop only
        # after three rounds without progress (rows NaN for another reason never improve)
        stalled = stalled + 1 if bad.sum() >= best else 0
        if stalled >= 3:
            return int(bad.sum())
        best = min(best, int(bad.sum()))
        refs[bad] = draw(int(bad.sum()))
    return int(np.isnan(evaluate()).any(axis=1).sum())
