"""Hand-typed formulas of the declared plants (one module per plant, named after it)."""
