"""Embedded-grade checks of the generated C (docs/EMBEDDED.md).

``python -m maglev_sym.embedded {report,pil,static-analysis,sanitize,fuzz,cross}``:

* :mod:`.precision` -- float-versus-double error against the running error scale of
  the generated algorithm (the documented bound), on the point sets of
  :mod:`.precision_sets`;
* :mod:`.single`, :mod:`.cross` -- single precision proof, Cortex-M cross-compilation,
  sizes and stack;
* :mod:`.pil` -- processor-in-the-loop firmware on QEMU (mps2-an386 / an385; data in
  :mod:`.pil_data`, comparison in :mod:`.pil_compare`);
* :mod:`.static_analysis` -- cppcheck + MISRA, gcc -fanalyzer, clang-tidy, with the
  findings accepted by rule and generator construct (:mod:`.static_deviations`, the
  table ``static_deviations.json``);
* :mod:`.sanitize`, :mod:`.fuzz` -- ASan/UBSan test driver and libFuzzer harness;
* :mod:`.report` -- runs everything and writes docs/EMBEDDED.md (:mod:`.report_collect`
  takes the measurements, :mod:`.report_numerics` and :mod:`.report_checks` render the
  sections, :mod:`.markdown` formats numbers and tables);
* :mod:`.compile_cache` -- every harness build and analyser run, content-addressed:
  each translation unit compiled once per flag set (per test run in the tests).

The C sources (firmware startup, semihosting, linker script, drivers, harnesses)
live next to these modules and are test code, not part of the generated library.
"""
