"""Special regions of a reference's parity sample, one module per reference (named after
it, defining ``refine(ctx)``).  A reference without a module here gets the generic sample."""
