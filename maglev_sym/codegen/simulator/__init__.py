"""Render the closed-loop RK4 simulator of a plant into ``generated/`` (as acados does).

The loop -- continuous-time control (controller at every RK4 stage) or a zero-order
hold, voltage limit, logging, metrics, stop reasons -- is emitted from the registries:
one loop body per shape, instantiated per controller and model, the status codes of the
status table, the zero-current monitor from the plant's declared gap and current.
No heap, no global state, no stdio.

Continuous-time control runs on unchecked ``static inline`` kernels printed from
the fused ``stage_<controller>`` and ``ref_<reference>`` FunctionSpecs, split by
CasADi's ``extract_parametric`` into a part that depends on the parameters only
(evaluated once per run) and the per-stage part.  The controller's model parameters
and the simulated plant's are separate symbols; when they are equal (checked once per
run) a *nominal* kernel, built with one set of symbols, lets CSE merge the terms the
controller and the plant share, and when only the inductances are (the usual model
error: a mass or a force constant off) an *exact_l* kernel has the controller's L the
plant's, without the crossing's mismatch term and its flag (:mod:`.stages`).  The
parameter-only factors of each product (and terms of each sum) are grouped first, so
that they are hoisted too (a division by a parameter becomes a multiplication by its
reciprocal); the Bezier reference is printed in Horner form and the sine reference
advanced by angle addition.  The kernels compute the same expressions as the checked
API's in another order: results agree to rounding, not to the bit (docs/BENCHMARKS.md
measures by how much).  The checks of the checked API are made where they can fail:
parameters once per run (the status they give is reported at the first evaluation, as
the checked API would), the state, the reference and the kernel outputs at every stage.
The sampled-data (zero-order hold) mode calls the checked API.

The C text that does not depend on the plant's derivation is kept in template files
(``maglev_sym/codegen/templates/sim*.in``, :mod:`.template`): the continuous-time loop
body (one always-inline function of the controller's stage kernel, its checks and its
number of states, instantiated once per controller and model, the reference chosen at
run time), the zero-order-hold loop, the entry points and the header.

Modules: :mod:`.render` assembles the files (:func:`~.render.render_simulator`); :mod:`.stages` derives
the regular-form stages, :mod:`.split` splits kernels into their parameter-only and
per-call parts, :mod:`.refs` prints the references, :mod:`.kernels` the stages and the
parameter checks, :mod:`.checks` the per-stage checks, :mod:`.loop` the continuous-time
loop and its instantiations, :mod:`.entry` the entry points and the sampled-data loop.
"""
