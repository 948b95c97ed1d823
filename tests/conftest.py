"""Shared fixtures: the compiled library, the code-generation specs, seeded RNGs, the C
harnesses' compile cache."""

from __future__ import annotations

import os

import numpy as np
import pytest

from maglev_sym.codegen.functions import function_specs
from maglev_sym.embedded.compile_cache import ENV as C_CACHE_ENV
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


@pytest.fixture(scope="session", autouse=True)
def c_build_cache(tmp_path_factory):
    """The content-addressed compile cache of the C harnesses
    (:mod:`maglev_sym.embedded.compile_cache`), one per test run: a folder of the run's base
    temporary folder, shared by its pytest-xdist workers (their base folders are its
    children), so each generated source is compiled once per flag set per run and nothing
    survives into the next run."""
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "c_cache"
    root.mkdir(parents=True, exist_ok=True)
    mp = pytest.MonkeyPatch()
    mp.setenv(C_CACHE_ENV, str(root))
    yield root
    mp.undo()


def pytest_collection_modifyitems(config, items):
    """Files with a slow test run first (a stable sort): under xdist's ``--dist loadfile``
    the long files then start at once, instead of at the tail, where one worker would wait
    for the other (the order of the tests within a file is unchanged)."""
    slow_files = {item.path for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.path not in slow_files)
