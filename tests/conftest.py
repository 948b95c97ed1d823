"""Shared fixtures: the compiled library, the code-generation specs, seeded RNGs."""

from __future__ import annotations

import numpy as np
import pytest

from maglev_sym.codegen.functions import function_specs
from maglev_sym.runtime.bindings import load_library

SEED = 20261213


@pytest.fixture(scope="session")
def lib():
    """The generated C library, compiled (cached by content hash) and loaded once."""
    return load_library()


@pytest.fixture(scope="session")
def specs():
    """``{name: FunctionSpec}`` of every generated function (derivation run once)."""
    return {s.name: s for s in function_specs()}


@pytest.fixture
def rng():
    """A fresh NumPy generator with a fixed seed (every test sees the same stream)."""
    return np.random.default_rng(SEED)


@pytest.fixture(scope="session")
def rng_factory():
    """``rng_factory(k)``: a new fixed-seed generator for sub-stream ``k`` (stateless, so it
    can be shared by fixtures of any scope)."""
    return lambda k=0: np.random.default_rng([SEED, k])
