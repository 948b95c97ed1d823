"""The firmware API: one ``init`` / ``step`` / ``reset`` per controller, with a context.

One job per module: :mod:`.names` (the C names and the named structs of the interface),
:mod:`.observer_c` (the derived observer, printed), :mod:`.step` (init / step / reset of
each controller, on the split kernel of its law), :mod:`.oscillator` (the cheap sine
reference of a fixed-rate loop), :mod:`.plant_c` (the plant's RK4 advance, for the
simulator and the closed-loop PIL), :mod:`.render` (the header and the source of a
plant in one precision).  The contract is docs/FIRMWARE_STEP.md.
"""

from .render import render_firmware

__all__ = ["render_firmware"]
