"""Studies of the paper's case: the experiments of Section 4 (:mod:`.experiments`) and every
reading of its ambiguous data (:mod:`.readings`), run on the generated C."""
