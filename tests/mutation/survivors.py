"""Why each surviving mutant of ``make mutation`` survives (ident -> reason).

Filled in by hand after a run: a survivor is either equivalent (no observable behaviour
changes, with the argument) or a test hole (then a test is added and the entry removed).
"""

from __future__ import annotations

WHY: dict[str, str] = {
}
