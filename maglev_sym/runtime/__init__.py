"""Runtime: the compiled library (found, built, cached, loaded), its ctypes bindings, the
parameter dataclasses, ``simulate()`` with its argument checks, the Python twin of the C
simulator, and interoperability (pandas, python-control, CasADi)."""
