"""generated/CMakeLists.txt builds both variants as static libraries for a firmware project."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from maglev_sym.runtime.build import default_generated_dir


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake not installed")
def test_generated_cmake_project_builds(tmp_path):
    g = default_generated_dir()
    subprocess.run(["cmake", "-S", str(g), "-B", str(tmp_path / "b")], check=True,
                   capture_output=True)
    subprocess.run(["cmake", "--build", str(tmp_path / "b")], check=True, capture_output=True)
    assert (tmp_path / "b" / "libmaglev.a").exists()
    assert (tmp_path / "b" / "libmaglev_f32.a").exists()
