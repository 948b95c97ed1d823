"""Special regions of a controller family's parity sample, one module per controller
(named after it, defining ``refine(ctx)``, ``ctx`` a :class:`parity.Context`).  A
controller without a module here gets the generic sample."""
