"""The CMake package of generated/: `cmake --install`, find_package(maglev), pkg-config, Cortex-M4F.

Host: generated/ is configured, built and installed to a temporary prefix; a consumer
project that knows nothing but ``find_package(maglev <version> EXACT CONFIG REQUIRED)``
links ``maglev::maglev``, ``maglev::maglev_f32`` and ``maglev::ball`` (no libm, no
include path of its own), calls the controllers with the ``MAGLEV_DEFAULT_*`` /
``BALL_DEFAULT_*`` initializers and prints the results, the initializers and the
version macros; the same program built with ``pkg-config --cflags --libs`` prints the
same.  The results are compared with the Python API (the ctypes build of
:mod:`maglev_sym.runtime.bindings`, inputs from :mod:`maglev_sym.runtime.parameters`, and the SymPy
twin), the initializers with the paper's printed values (:data:`maglev_sym.paper.printed.SECTION4`),
the versions with ``maglev_sym.__version__``.

Cortex-M4F: generated/ is cross-built with ``generated/toolchain-cortex-m4f.cmake`` and
installed; a firmware project configured with the same toolchain file finds it with
``find_package(maglev)``, links ``maglev::maglev_f32`` (``sinf``/``cosf`` from libm
through the exported ``m``) with the existing QEMU startup, linker script and semihosting
of ``maglev_sym/embedded/``; the ELF must use the hard-float ABI and, run on
``qemu-system-arm -M mps2-an386``, print the results of the Python API within the
documented float bound.  The same for the Cortex-M3 (``toolchain-cortex-m3.cmake``,
soft-float, ``mps2-an385``), and ``add_subdirectory(generated)`` keeps working.

Flash of one control step: the package cross-built at -O2 (``RelWithDebInfo``) and
installed; through ``find_package`` a firmware per plant, controller and tick-count
reference (tick reference, checked controller entry point, Euler update of the
controller's states) is linked with ``-Wl,--gc-sections``; what it adds to an empty
firmware (``arm-none-eabi-size`` .text + .data) must stay within
:data:`STEP_FLASH_BOUND`, and a package built without ``-ffunction-sections`` must not.

Mutants killed (each checked by hand on this branch, see the report): ``find_library(m)``
instead of ``m`` (the Cortex-M4F link fails: soft-float libm, "uses VFP register
arguments"; also :func:`test_find_library_libm_breaks_the_hard_float_firmware`); no
``install(EXPORT)`` / no config file (find_package fails); a wrong ``project(VERSION)``
(``EXACT`` fails) or version macro (compared); a wrong include interface (compile fails);
no libm in the export (host link fails: ``sin``); wrong or permuted initializers.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from tolerances import PARITY_RTOL, rounding_scale

import maglev_sym
from maglev_sym.codegen.cmake import version_parts
from maglev_sym.controllers import default_gains
from maglev_sym.embedded import compile_cache
from maglev_sym.embedded.toolchain import EMBEDDED_DIR, have, newlib_installed
from maglev_sym.runtime.build import default_generated_dir, find_compiler

GEN = default_generated_dir()
TOOLCHAIN = GEN / "toolchain-cortex-m4f.cmake"
TOOLCHAIN_M3 = GEN / "toolchain-cortex-m3.cmake"
VERSION = maglev_sym.__version__

need_cmake = pytest.mark.skipif(not have("cmake"), reason="cmake not installed")
need_pkg_config = pytest.mark.skipif(not have("pkg-config"),
                                     reason="pkg-config not installed (apt-get install -y "
                                            "pkg-config)")
need_m4f = pytest.mark.skipif(
    not (have("cmake") and newlib_installed() and have("qemu-system-arm")
         and have("arm-none-eabi-readelf")),
    reason="cmake, arm-none-eabi-gcc with newlib or qemu-system-arm not installed "
           "(make embedded-tools)")

#: (x, ref) points of the beam balance (admissible: current > 0, beam off the magnet)
BEAM_POINTS = [((0.35, 0.05, 5.2), (0.4, 0.1, -0.01, 0.0)),
               ((-0.1, 0.0, 1.4563), (-0.1, 0.0, 0.0, 0.0)),
               ((0.4, -0.2, 6.0), (0.38, 0.05, 0.02, -0.01))]
#: (x, ref) points of the levitated ball
BALL_POINTS = [((0.006, 0.0, 0.8576), (0.006, 0.0, 0.0, 0.0)),
               ((0.007, 0.001, 0.9), (0.0065, 0.0, 0.1, 0.0))]


#: every CMake build compiles through the compile cache (maglev_sym.embedded.compile_cache
#: as CMake's compiler launcher): the package's four libraries are compiled once per
#: toolchain and build type per test run, however many projects build them
LAUNCHER = f"-DCMAKE_C_COMPILER_LAUNCHER={sys.executable};{compile_cache.__file__}"


def _run(cmd, cwd=None, check=True, env=None):
    """Run a command (no wall-clock timeout: builds on a loaded machine are slow, not
    wrong)."""
    p = subprocess.run([str(c) for c in cmd], cwd=cwd, capture_output=True, text=True,
                       env=env)
    if check and p.returncode != 0:
        raise AssertionError(f"{' '.join(map(str, cmd))} failed ({p.returncode}):\n"
                             f"{p.stdout[-3000:]}\n{p.stderr[-3000:]}")
    return p


def install_package(work: Path, source: Path = GEN, toolchain: Path | None = None,
                    build_type: str = "Release") -> Path:
    """Configure, build and ``cmake --install`` ``source`` into ``work/prefix``."""
    tc = [f"-DCMAKE_TOOLCHAIN_FILE={toolchain}"] if toolchain else []
    _run(["cmake", "-S", source, "-B", work / "build", f"-DCMAKE_BUILD_TYPE={build_type}",
          LAUNCHER, *tc])
    _run(["cmake", "--build", work / "build", "-j", "2"])
    _run(["cmake", "--install", work / "build", "--prefix", work / "prefix"])
    return work / "prefix"


def _configure_consumer(src: Path, build: Path, prefix: Path, toolchain: Path | None = None,
                        check=True, build_type: str = "Release"):
    tc = [f"-DCMAKE_TOOLCHAIN_FILE={toolchain}"] if toolchain else []
    return _run(["cmake", "-S", src, "-B", build, f"-DCMAKE_PREFIX_PATH={prefix}",
                 f"-DCMAKE_BUILD_TYPE={build_type}", LAUNCHER, *tc], check=check)


# ---------------------------------------------------------------- host consumer

HOST_MAIN = r"""
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
/* each header's version macros, captured before the next header (the double and the
 * float header both define them; a later definition would hide a wrong earlier one) */
#include "maglev.h"
static const int v_maglev[3] = {MAGLEV_VERSION_MAJOR, MAGLEV_VERSION_MINOR,
                                MAGLEV_VERSION_PATCH};
static const char *const s_maglev[2] = {MAGLEV_VERSION_STRING, MAGLEV_DERIVATION_HASH};
#include "maglev_f32.h"
static const int v_maglev_f32[3] = {MAGLEV_VERSION_MAJOR, MAGLEV_VERSION_MINOR,
                                    MAGLEV_VERSION_PATCH};
static const char *const s_maglev_f32[2] = {MAGLEV_VERSION_STRING, MAGLEV_DERIVATION_HASH};
#include "ball.h"

static void version(const char *name, const int *v, const char *const *s)
{
  printf("%s %d %d %d %s %s\n", name, v[0], v[1], v[2], s[0], s[1]);
}

static void vec(const char *name, const double *v, int n)
{
  int i;
  printf("%s", name);
  for (i = 0; i < n; ++i) {
    printf(" %.17g", v[i]);
  }
  printf("\n");
}

int main(int argc, char **argv)
{
  const double plant[MAGLEV_NPLANT] = MAGLEV_DEFAULT_plant;
  const double nested[MAGLEV_NNESTED] = MAGLEV_DEFAULT_nested;
  const double sliding[MAGLEV_NSLIDING] = MAGLEV_DEFAULT_sliding;
  const float plantf[MAGLEV_NPLANT] = MAGLEVF_DEFAULT_plant;
  const float nestedf[MAGLEV_NNESTED] = MAGLEVF_DEFAULT_nested;
  const double bplant[BALL_NPLANT] = BALL_DEFAULT_plant;
  const double bnested[BALL_NNESTED] = BALL_DEFAULT_nested;
  int k, i;
  static const int v_ball[3] = {BALL_VERSION_MAJOR, BALL_VERSION_MINOR, BALL_VERSION_PATCH};
  static const char *const s_ball[2] = {BALL_VERSION_STRING, BALL_DERIVATION_HASH};
  version("version", v_maglev, s_maglev);
  version("version_f32", v_maglev_f32, s_maglev_f32);
  version("ball_version", v_ball, s_ball);
  vec("plant", plant, MAGLEV_NPLANT);
  vec("nested", nested, MAGLEV_NNESTED);
  vec("sliding", sliding, MAGLEV_NSLIDING);
  vec("ball_plant", bplant, BALL_NPLANT);
  vec("ball_nested", bnested, BALL_NNESTED);
  /* points: argv = (maglev|ball x1 x2 x3 r0 r1 r2 r3)... */
  for (k = 1; k + 7 < argc; k += 8) {
    double x[3], ref[4], u = 0.0;
    float xf[3], reff[4], uf = 0.0f;
    int st, stf = 0;
    for (i = 0; i < 3; ++i) {
      x[i] = strtod(argv[k + 1 + i], NULL);
      xf[i] = (float)x[i];
    }
    for (i = 0; i < 4; ++i) {
      ref[i] = strtod(argv[k + 4 + i], NULL);
      reff[i] = (float)ref[i];
    }
    if (strcmp(argv[k], "maglev") == 0) {
      st = maglev_nested(x, ref, plant, nested, &u);
      stf = maglevf_nested(xf, reff, plantf, nestedf, &uf);
    } else {
      st = ball_nested(x, ref, bplant, bnested, &u);
    }
    printf("u %s %d %.17g %d %.9g\n", argv[k], st, u, stf, (double)uf);
  }
  return 0;
}
"""

HOST_CMAKE = """cmake_minimum_required(VERSION 3.13)
project(consumer C)
find_package(maglev {version} EXACT CONFIG REQUIRED COMPONENTS maglev maglev_f32 ball)
add_executable(consumer main.c)
set_target_properties(consumer PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
target_compile_options(consumer PRIVATE -Wall -Wextra -Werror)
target_link_libraries(consumer PRIVATE maglev::maglev maglev::maglev_f32 maglev::ball)
"""


def _point_args():
    args = []
    for name, pts in (("maglev", BEAM_POINTS), ("ball", BALL_POINTS)):
        for x, ref in pts:
            args += [name, *(repr(float(v)) for v in (*x, *ref))]
    return args


def _parse(text: str) -> dict:
    """``{first word: [the other words]}``; the ``u`` lines as a list of word lists."""
    out: dict = {"u": []}
    for line in text.splitlines():
        w = line.split()
        if not w:
            continue
        if w[0] == "u":
            out["u"].append(w[1:])
        else:
            out[w[0]] = w[1:]
    return out


@pytest.fixture(scope="module")
def host_prefix(tmp_path_factory):
    if not have("cmake"):
        pytest.skip("cmake not installed")
    t0 = time.monotonic()
    prefix = install_package(tmp_path_factory.mktemp("host"))
    print(f"host configure+build+install: {time.monotonic() - t0:.1f} s")
    return prefix


@pytest.fixture(scope="module")
def python_api(specs):
    """What the Python API says at the points: the ctypes build and the SymPy twin."""
    from maglev_sym.plants import get_plant
    from maglev_sym.runtime.bindings import load_library
    from maglev_sym.runtime.parameters import PAPER_NESTED, PAPER_PLANT

    lib = load_library()
    beam = []
    plant, gains = PAPER_PLANT.as_array(), PAPER_NESTED.as_array()
    spec = specs["nested"]
    for x, ref in BEAM_POINTS:
        st, out = lib.call_status("nested", np.array(x), np.array(ref), plant, gains)
        env = {}
        for k, vals in zip(spec.arg_kinds(), (x, ref, plant, gains)):
            env.update({s: np.array([float(v)]) for s, v in zip(k.symbols, vals)})
        s, m = rounding_scale(spec.all_exprs()[0], env)
        beam.append((st, float(out[0]), float(s[0]), float(m[0])))
    ball = get_plant("levitated_ball")
    blib = load_library(plant=ball)
    bplant = np.array([f.default for f in ball.params.fields])
    bgains = default_gains("nested", ball).as_array()
    balls = [blib.call_status("nested", np.array(x), np.array(r), bplant, bgains)
             for x, r in BALL_POINTS]
    return {"beam": beam, "beam_f32": list(_float_expected()[0]),
            "ball": [(st, float(o[0])) for st, o in balls],
            "ball_plant": bplant, "ball_nested": bgains}


def _check_host_output(out: dict, api: dict):
    """Everything the consumer printed against the Python side (see the module docstring)."""
    from maglev_sym.paper.printed import SECTION4

    major, minor, patch = (int(v) for v in VERSION.split(".")[:3])
    man = {p: _manifest_hash(n) for p, n in (("maglev", "manifest.json"),
                                              ("ball", "manifest_levitated_ball.json"))}
    assert out["version"] == [str(major), str(minor), str(patch), VERSION, man["maglev"]]
    assert out["version_f32"] == out["version"]
    assert out["ball_version"] == [str(major), str(minor), str(patch), VERSION, man["ball"]]
    printed = [float(v) for v in out["plant"]]
    assert printed == [SECTION4[n] for n in ("Ce", "J", "l", "m", "g", "r", "L", "R")]
    assert [float(v) for v in out["nested"]] == [SECTION4["K"], SECTION4["alpha"],
                                                  SECTION4["beta"], 1.0]
    assert [float(v) for v in out["sliding"]] == [SECTION4["W"], SECTION4["lambda1"],
                                                   SECTION4["lambda2"]]
    assert [float(v) for v in out["ball_plant"]] == list(api["ball_plant"])
    assert [float(v) for v in out["ball_nested"]] == list(api["ball_nested"])
    rows = out["u"]
    assert [r[0] for r in rows] == ["maglev"] * len(BEAM_POINTS) + ["ball"] * len(BALL_POINTS)
    for r, (st, u, s, m), uf in zip(rows, api["beam"], api["beam_f32"]):
        assert int(r[1]) == st == 0
        assert float(r[2]) == u  # the same C, built by CMake and by maglev_sym.runtime.build
        assert abs(float(r[2]) - s) <= PARITY_RTOL * max(abs(s), m)  # the derivation
        assert int(r[3]) == 0 and float(np.float32(r[4])) == uf  # the float library
    for r, (st, u) in zip(rows[len(BEAM_POINTS):], api["ball"]):
        assert int(r[1]) == st == 0 and float(r[2]) == u


def _manifest_hash(name: str) -> str:
    import json

    return json.loads((GEN / name).read_text())["derivation_sha256"]


@need_cmake
@pytest.mark.slow
def test_find_package_consumer_on_the_host(host_prefix, python_api, tmp_path):
    """An installed maglev found by find_package(maglev <version> EXACT) builds and links a
    consumer that prints the Python API's values.  Kills: no install(EXPORT) or config file,
    a wrong project(VERSION), a wrong version or hash macro, a wrong include interface,
    no libm in the export, wrong or permuted initializers, a missing library target."""
    t0 = time.monotonic()
    lib_cmake = host_prefix / "lib" / "cmake" / "maglev"
    assert (lib_cmake / "maglevConfig.cmake").is_file()
    assert (lib_cmake / "maglevConfigVersion.cmake").is_file()
    src = tmp_path / "consumer"
    src.mkdir()
    (src / "main.c").write_text(HOST_MAIN)
    (src / "CMakeLists.txt").write_text(HOST_CMAKE.format(version=VERSION))
    _configure_consumer(src, tmp_path / "b", host_prefix)
    _run(["cmake", "--build", tmp_path / "b"])
    cache = (tmp_path / "b" / "CMakeCache.txt").read_text()
    assert f"maglev_DIR:PATH={lib_cmake}" in cache  # found the installed package, not another
    p = _run([tmp_path / "b" / "consumer", *_point_args()])
    _check_host_output(_parse(p.stdout), python_api)
    print(f"consumer: {time.monotonic() - t0:.1f} s")


@need_cmake
@pytest.mark.slow
def test_find_package_rejects_another_version(host_prefix, tmp_path):
    """find_package(maglev <other minor> EXACT) does not accept the installed package.
    Kills: a version file that accepts any version (no write_basic_package_version_file)."""
    major, minor, patch = version_parts()
    src = tmp_path / "consumer"
    src.mkdir()
    (src / "main.c").write_text("int main(void) { return 0; }\n")
    (src / "CMakeLists.txt").write_text(
        HOST_CMAKE.format(version=f"{major}.{minor + 1}.{patch}").replace(
            "maglev::maglev maglev::maglev_f32 maglev::ball", "maglev::maglev"))
    p = _configure_consumer(src, tmp_path / "b", host_prefix, check=False)
    assert p.returncode != 0
    assert f"maglevConfig.cmake, version: {VERSION}\n" in p.stderr  # seen, and refused


@need_cmake
@need_pkg_config
@pytest.mark.slow
def test_pkg_config_consumer_on_the_host(host_prefix, python_api, tmp_path):
    """``cc main.c $(pkg-config --cflags --libs maglev maglev_f32 ball)`` builds and runs the same
    consumer.  Kills: a .pc file with a wrong prefix or include dir (compile fails), without
    -lm (link fails), a wrong Version (compared), no .pc file installed."""
    env = dict(os.environ, PKG_CONFIG_PATH=str(host_prefix / "lib" / "pkgconfig"))
    mods = ["maglev", "maglev_f32", "ball"]
    ver = _run(["pkg-config", "--modversion", *mods], env=env).stdout.split()
    assert ver == [VERSION] * 3
    flags = _run(["pkg-config", "--cflags", "--libs", *mods], env=env).stdout.split()
    (tmp_path / "main.c").write_text(HOST_MAIN)
    exe = tmp_path / "consumer"
    _run([find_compiler(), "-std=c99", "-Wall", "-Wextra", "-Werror", tmp_path / "main.c",
          *flags, "-o", exe])
    _check_host_output(_parse(_run([exe, *_point_args()]).stdout), python_api)


SUBDIR_CMAKE = """cmake_minimum_required(VERSION 3.13)
project(app C)
add_subdirectory("{gen}" maglev_build)
add_executable(consumer main.c)
target_link_libraries(consumer PRIVATE maglev maglev::maglev_f32 maglev::ball)
install(TARGETS consumer DESTINATION bin)
"""


@need_cmake
@pytest.mark.slow
def test_add_subdirectory_use_is_kept(python_api, tmp_path):
    """add_subdirectory(generated) still works, with the plain names and the maglev:: aliases,
    and installs nothing of maglev into the parent project.  Kills: a missing alias, install
    rules that leak into the firmware's own install (MAGLEV_INSTALL defaulting ON)."""
    src = tmp_path / "app"
    src.mkdir()
    (src / "main.c").write_text(HOST_MAIN)
    (src / "CMakeLists.txt").write_text(SUBDIR_CMAKE.format(gen=GEN.as_posix()))
    _run(["cmake", "-S", src, "-B", tmp_path / "b", "-DCMAKE_BUILD_TYPE=Release", LAUNCHER])
    _run(["cmake", "--build", tmp_path / "b", "-j", "2"])
    _run(["cmake", "--install", tmp_path / "b", "--prefix", tmp_path / "p"])
    installed = sorted(p.relative_to(tmp_path / "p").as_posix()
                       for p in (tmp_path / "p").rglob("*") if p.is_file())
    assert installed == ["bin/consumer"]
    _check_host_output(_parse(_run([tmp_path / "b" / "consumer", *_point_args()]).stdout),
                       python_api)


# ---------------------------------------------------------------- Cortex-M4F firmware

FW_CMAKE = """cmake_minimum_required(VERSION 3.13)
project(firmware C)
find_package(maglev {version} EXACT CONFIG REQUIRED)
set(EMB "{emb}")
add_executable(fw.elf main.c ${{EMB}}/startup.c ${{EMB}}/semihost.c)
set_target_properties(fw.elf PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
target_compile_options(fw.elf PRIVATE -Wall -Wextra -Werror)
target_include_directories(fw.elf PRIVATE ${{EMB}})
target_link_libraries(fw.elf PRIVATE maglev::maglev_f32)
target_link_options(fw.elf PRIVATE -nostartfiles -T${{EMB}}/mps2.ld -Wl,--gc-sections)
"""


def _flit(v: float) -> str:
    return float(np.float32(v)).hex() + "f"


def _fw_main() -> str:
    xs = ",\n  ".join("{" + ", ".join(_flit(v) for v in x) + "}" for x, _ in BEAM_POINTS)
    rs = ",\n  ".join("{" + ", ".join(_flit(v) for v in r) + "}" for _, r in BEAM_POINTS)
    return f"""#include <stdint.h>
#include <string.h>
#include "maglev_f32.h"
#include "semihost.h"

static const float xs[][MAGLEV_NX] = {{
  {xs}}};
static const float refs[][MAGLEV_NREF] = {{
  {rs}}};

static uint32_t bits(float f)
{{
  uint32_t b;
  memcpy(&b, &f, sizeof b);
  return b;
}}

int main(void)
{{
  const float plant[MAGLEV_NPLANT] = MAGLEVF_DEFAULT_plant;
  const float gains[MAGLEV_NNESTED] = MAGLEVF_DEFAULT_nested;
  unsigned int i;
  sh_text("version");
  sh_dec(MAGLEV_VERSION_MAJOR);
  sh_dec(MAGLEV_VERSION_MINOR);
  sh_dec(MAGLEV_VERSION_PATCH);
  sh_text(" " MAGLEV_VERSION_STRING " " MAGLEV_DERIVATION_HASH);
  sh_flush();
  sh_text("plant");
  for (i = 0; i < MAGLEV_NPLANT; ++i) {{
    sh_hex32(bits(plant[i]));
  }}
  sh_flush();
  for (i = 0; i < sizeof xs / sizeof xs[0]; ++i) {{
    float u = 0.0f;
    const int st = maglevf_nested(xs[i], refs[i], plant, gains, &u);
    sh_text("u");
    sh_dec(st);
    sh_hex32(bits(u));
    sh_flush();
  }}
  return 0;
}}
"""


def _f32_bits(word: str) -> float:
    return float(np.array([int(word, 16)], dtype=np.uint32).view(np.float32)[0])


@pytest.fixture(scope="module")
def m4f_prefix(tmp_path_factory):
    if not (have("cmake") and newlib_installed()):
        pytest.skip("cmake or arm-none-eabi-gcc with newlib not installed")
    t0 = time.monotonic()
    prefix = install_package(tmp_path_factory.mktemp("m4f"), toolchain=TOOLCHAIN)
    print(f"Cortex-M4F configure+build+install: {time.monotonic() - t0:.1f} s")
    return prefix


@pytest.fixture(scope="module")
def m3_prefix(tmp_path_factory):
    if not (have("cmake") and newlib_installed()):
        pytest.skip("cmake or arm-none-eabi-gcc with newlib not installed")
    t0 = time.monotonic()
    prefix = install_package(tmp_path_factory.mktemp("m3"), toolchain=TOOLCHAIN_M3)
    print(f"Cortex-M3 configure+build+install: {time.monotonic() - t0:.1f} s")
    return prefix


def _build_firmware(tmp_path: Path, prefix: Path, check=True, toolchain: Path = TOOLCHAIN):
    src = tmp_path / "fw"
    src.mkdir(exist_ok=True)
    (src / "main.c").write_text(_fw_main())
    (src / "CMakeLists.txt").write_text(FW_CMAKE.format(version=VERSION, emb=EMBEDDED_DIR))
    _configure_consumer(src, tmp_path / "fwb", prefix, toolchain=toolchain)
    return _run(["cmake", "--build", tmp_path / "fwb"], check=check), tmp_path / "fwb" / "fw.elf"


def _float_expected():
    """u of the float API on the host (ctypes) and the double model with its running error
    scale m, at the float-rounded points (maglev_sym.embedded.precision)."""
    from maglev_sym.embedded.precision import kernels, running_error
    from maglev_sym.runtime.bindings import load_library
    from maglev_sym.runtime.parameters import PAPER_NESTED, PAPER_PLANT

    inputs = [np.array([x for x, _ in BEAM_POINTS]), np.array([r for _, r in BEAM_POINTS]),
              np.tile(PAPER_PLANT.as_array(), (len(BEAM_POINTS), 1)),
              np.tile(PAPER_NESTED.as_array(), (len(BEAM_POINTS), 1))]
    xf = [a.astype(np.float32) for a in inputs]
    uf, stf = load_library(precision="float").batch("nested", *xf, check=False)
    ud, std = load_library().batch("nested", *[a.astype(np.float64) for a in xf], check=False)
    _, m, amb = running_error(kernels()["nested"], [a.astype(np.float64) for a in xf])
    assert not amb.any() and (stf == 0).all() and (std == 0).all()
    return uf[:, 0].astype(np.float64), ud[:, 0], m[:, 0]


@need_m4f
@pytest.mark.slow
def test_hard_float_cortex_m4f_firmware_through_find_package(m4f_prefix, tmp_path):
    """A Cortex-M4F firmware configured with generated/toolchain-cortex-m4f.cmake finds the
    cross-built package with find_package(maglev), links maglev::maglev_f32 and libm with the
    hard-float ABI, and on QEMU mps2-an386 prints the paper's plant vector and the float API's
    results.  Kills: find_library(m) (soft-float libm: 'uses VFP register arguments'), no
    libm in the export (undefined sinf), no export, a wrong version macro, wrong float
    initializers, a toolchain file with the wrong float ABI (Tag_ABI_VFP_args)."""
    t0 = time.monotonic()
    _, elf = _build_firmware(tmp_path, m4f_prefix)
    t_build = time.monotonic() - t0
    attrs = _run(["arm-none-eabi-readelf", "-A", elf]).stdout
    assert re.search(r"Tag_ABI_VFP_args: VFP registers", attrs), attrs
    secs = _check_firmware(elf, "mps2-an386")
    print(f"firmware build {t_build:.1f} s, QEMU {secs:.1f} s")


@need_m4f
@pytest.mark.slow
def test_soft_float_cortex_m3_firmware_through_find_package(m3_prefix, tmp_path):
    """The same firmware with generated/toolchain-cortex-m3.cmake (no FPU, soft-float ABI) on
    QEMU mps2-an385.  Kills: a Cortex-M3 toolchain file with FPU flags (the ELF would carry
    VFP attributes and fault on the M3), no libm in the cross-built export."""
    t0 = time.monotonic()
    _, elf = _build_firmware(tmp_path, m3_prefix, toolchain=TOOLCHAIN_M3)
    t_build = time.monotonic() - t0
    attrs = _run(["arm-none-eabi-readelf", "-A", elf]).stdout
    assert "Tag_CPU_arch: v7" in attrs and "Tag_ABI_VFP_args" not in attrs, attrs
    assert "Tag_FP_arch" not in attrs, attrs
    secs = _check_firmware(elf, "mps2-an385")
    print(f"firmware build {t_build:.1f} s, QEMU {secs:.1f} s")


def _check_firmware(elf: Path, machine: str) -> float:
    """Run the firmware on QEMU; check what it prints (module docstring); return seconds."""
    from maglev_sym.embedded.pil import run_qemu
    from maglev_sym.paper.printed import SECTION4

    syms = _run(["arm-none-eabi-nm", elf]).stdout
    assert re.search(r"\bT sinf\b", syms) and re.search(r"\bT maglevf_nested\b", syms)
    code, text, secs, _ = run_qemu(elf, machine)
    assert code == 0, text
    out = _parse(text)
    major, minor, patch = version_parts()
    assert out["version"] == [str(major), str(minor), str(patch), VERSION,
                              _manifest_hash("manifest.json")]
    plant = [_f32_bits(w) for w in out["plant"]]
    assert plant == [float(np.float32(SECTION4[n])) for n in ("Ce", "J", "l", "m", "g", "r",
                                                              "L", "R")]
    uf_host, ud, m = _float_expected()
    assert len(out["u"]) == len(BEAM_POINTS)
    for row, fh, d, mi in zip(out["u"], uf_host, ud, m):
        assert row[0] == "0"
        ft = _f32_bits(row[1])
        # the documented float bound (docs/EMBEDDED.md): |f - f_double| <= 2^-24 m, and
        # target vs host of the same variant within 2 u m (their libm may differ)
        assert abs(ft - d) <= 2.0**-24 * mi, (ft, d, mi)
        assert abs(ft - fh) <= 2 * 2.0**-24 * mi, (ft, fh, mi)
    return secs


@need_m4f
@pytest.mark.slow
def test_cross_consumer_rejects_a_host_build(host_prefix, tmp_path):
    """With the Cortex-M4F toolchain, find_package(maglev) does not take a host (64-bit)
    install (the toolchain file searches packages on CMAKE_PREFIX_PATH too).  Kills: a version
    file written ARCH_INDEPENDENT, or a package search that silently links x86 objects."""
    src = tmp_path / "fw"
    src.mkdir()
    (src / "main.c").write_text("int main(void) { return 0; }\n")
    (src / "CMakeLists.txt").write_text(FW_CMAKE.format(version=VERSION, emb=EMBEDDED_DIR))
    p = _configure_consumer(src, tmp_path / "b", host_prefix, toolchain=TOOLCHAIN, check=False)
    assert p.returncode != 0
    assert f"maglevConfig.cmake, version: {VERSION} (64bit)" in p.stderr  # seen, and refused


@need_m4f
@pytest.mark.slow
def test_find_library_libm_breaks_the_hard_float_firmware(tmp_path):
    """The mutant the issue describes: generated/CMakeLists.txt linking the path of
    find_library(MATH_LIBRARY m) instead of m.  The same firmware build then fails to link
    (newlib's default multilib is soft-float) -- so the firmware test above can fail."""
    gen = tmp_path / "generated"
    shutil.copytree(GEN, gen)
    cm = gen / "CMakeLists.txt"
    good = "    target_link_libraries(${lib} PUBLIC m)\n"
    text = cm.read_text()
    assert text.count(good) == 1
    cm.write_text(text.replace(good, "    find_library(MATH_LIBRARY m)\n"
                                     "    target_link_libraries(${lib} PUBLIC ${MATH_LIBRARY})\n"))
    prefix = install_package(tmp_path / "pkg", source=gen, toolchain=gen / TOOLCHAIN.name)
    p, elf = _build_firmware(tmp_path, prefix, check=False)
    assert p.returncode != 0 and not elf.exists()
    assert "uses VFP register arguments" in p.stdout + p.stderr


# ---------------------------------------------------------------- flash of one control step

#: the build type of the size measurement: -O2 (-g adds no byte to .text or .data)
SIZE_BUILD = "RelWithDebInfo"
#: flash (.text + .data) one full control step may add to a firmware, bytes.  Measured on
#: this package (arm-none-eabi-gcc 12.2.1, newlib-nano, Cortex-M4F, -O2, --gc-sections), the
#: step's firmware minus the same firmware without the step: the largest of the 28 steps
#: (plant x controller x tick reference) is 7,072 B (the beam's nested_integral with the
#: Bezier reference); nested_integral with the sine, the issue's step, is 6,868 B, of which
#: libm 4,260 B and libmaglev_f32 2,360 B (a link map).  The bound is the issue's target,
#: 8 KiB: 1,120 B (15.8 %) above the largest.  Built without -ffunction-sections the steps
#: are 37,444 to 40,824 B (the whole object of the plant's float library).
STEP_FLASH_BOUND = 8192

SIZE_CMAKE = """cmake_minimum_required(VERSION 3.13)
project(step_size C)
find_package(maglev {version} EXACT CONFIG REQUIRED)
set(EMB "{emb}")
function(strict obj)
  set_target_properties(${{obj}} PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON)
  target_compile_options(${{obj}} PRIVATE -Wall -Wextra -Werror)
endfunction()
add_library(board OBJECT ${{EMB}}/startup.c ${{EMB}}/semihost.c)
strict(board)
# firmware(<name> <library> <source>): main.c with the board's startup code, linked with
# and without --gc-sections (the firmware's own link option; the package provides the
# sections)
function(firmware name lib src)
  add_library(${{name}}_obj OBJECT ${{src}})
  strict(${{name}}_obj)
  target_link_libraries(${{name}}_obj PRIVATE maglev::${{lib}})
  foreach(gc gc nogc)
    add_executable(${{name}}_${{gc}}.elf $<TARGET_OBJECTS:${{name}}_obj> $<TARGET_OBJECTS:board>)
    target_link_libraries(${{name}}_${{gc}}.elf PRIVATE maglev::${{lib}})
    target_link_options(${{name}}_${{gc}}.elf PRIVATE -nostartfiles -T${{EMB}}/mps2.ld)
  endforeach()
  target_link_options(${{name}}_gc.elf PRIVATE -Wl,--gc-sections)
endfunction()
{firmwares}
"""


@dataclass(frozen=True)
class Step:
    """One full control step of a firmware: a plant's tick reference, controller, state
    update (the float API of ``<stem>_f32``, names from the plant's manifest)."""

    stem: str
    man: dict
    controller: str
    tick: dict  # the manifest's entry of the tick-count reference

    @property
    def name(self) -> str:
        return f"{self.stem}_{self.controller}_{self.tick['kind']}"

    def fn(self, name: str) -> str:
        """The float entry point of ``name`` (the manifest's double name, or a bare name)."""
        pre = self.man["prefix"]
        return self.man["float_prefix"] + name.removeprefix(pre)

    def source(self) -> str:
        """main.c: read the sensors, the reference at the tick count, the controller, the
        controller's own states integrated over one tick (forward Euler), write u."""
        m, fp = self.man, self.man["float_prefix"].upper()
        P = m["prefix"].upper()
        f = next(g for g in m["functions"] if g["name"] == m["prefix"] + self.controller)
        kinds = f["args"]
        xi = next(i for i, k in enumerate(kinds) if k == "x" or k.startswith("xa_"))
        syms = f["inputs"][xi]["symbols"]
        nx = m["vectors"]["x"]["length"]
        args, decl = [], []
        for i, k in enumerate(kinds):
            if i == xi:
                args.append("state")
            elif k == "ref":
                args.append("ref")
            else:
                decl.append(f"  static const float a{i}[] = {fp}DEFAULT_{k};")
                args.append(f"a{i}")
        upd = [f"      state[{syms.index(o.removesuffix('dot'))}] += tick[0] * out[{j}];"
               for j, o in enumerate(f["outputs"]) if o != "u"]
        ok = f"{P}OK"
        return "\n".join([
            "#include <stdint.h>",
            f'#include "{self.stem}_f32.h"',
            "",
            "/* the firmware's sensors (the plant state) and its actuator */",
            f"static volatile float meas[{nx}] = {fp}DEFAULT_x;",
            "static volatile float u_out;",
            "static volatile uint32_t n_steps = 3u;",
            "",
            "int main(void)",
            "{",
            f"  static const float tick[] = {fp}DEFAULT_tick;",
            f"  static const float refp[] = {fp}DEFAULT_{self.tick['kind']};",
            *decl,
            f"  static float state[{len(syms)}];",
            "  uint32_t k;",
            f"  int st = {ok};",
            f"  for (k = 0u; k < n_steps && st == {ok}; ++k) {{",
            f"    float ref[{P}NREF], out[{len(f['outputs'])}];",
            "    unsigned int i;",
            f"    for (i = 0u; i < {nx}u; ++i) {{",
            "      state[i] = meas[i];",
            "    }",
            f"    st = {self.fn(self.tick['name'])}(&k, tick, refp, ref);",
            f"    if (st == {ok}) {{",
            f"      st = {self.fn(self.controller)}({', '.join(args)}, out);",
            "    }",
            f"    if (st == {ok}) {{",
            *upd,
            f"      u_out = out[{f['outputs'].index('u')}];",
            "    }",
            "  }",
            "  return st;",
            "}",
            ""])


def _steps() -> list[Step]:
    """Every plant's every controller with every tick-count reference (the registries, as
    the manifests record them)."""
    from maglev_sym.plants import plants
    from maglev_sym.runtime.bindings import manifest_path

    out = []
    for p in plants().values():
        man = json.loads(manifest_path(GEN, p).read_text())
        out += [Step(p.file_stem, man, c["name"], t)
                for c in man["controllers"] for t in man["tick_functions"]]
    return out


def _sizes(elf: Path) -> int:
    """.text + .data (flash) of an ELF, from arm-none-eabi-size (Berkeley format)."""
    text, data = _run(["arm-none-eabi-size", elf]).stdout.splitlines()[1].split()[:2]
    return int(text) + int(data)


def _build_steps(tmp_path: Path, prefix: Path, steps=None) -> tuple[dict, Path]:
    """Build every step's firmware (or those of ``steps``; and an empty firmware per plant,
    ``base_<stem>``), with and without --gc-sections, through find_package; ``({name:
    {gc: flash}}, build dir)``."""
    steps = _steps() if steps is None else steps
    src = tmp_path / "steps"
    src.mkdir()
    lines = []
    for stem in sorted({s.stem for s in steps}):
        (src / f"base_{stem}.c").write_text("int main(void)\n{\n  return 0;\n}\n")
        lines.append(f"firmware(base_{stem} {stem}_f32 base_{stem}.c)")
    for s in steps:
        (src / f"{s.name}.c").write_text(s.source())
        lines.append(f"firmware({s.name} {s.stem}_f32 {s.name}.c)")
    (src / "CMakeLists.txt").write_text(SIZE_CMAKE.format(
        version=VERSION, emb=EMBEDDED_DIR, firmwares="\n".join(lines)))
    build = tmp_path / "stepsb"
    _configure_consumer(src, build, prefix, toolchain=TOOLCHAIN, build_type=SIZE_BUILD)
    _run(["cmake", "--build", build, "-j", "2"])
    names = [f"base_{stem}" for stem in sorted({s.stem for s in steps})]
    names += [s.name for s in steps]
    return {n: {gc: _sizes(build / f"{n}_{gc}.elf") for gc in ("gc", "nogc")}
            for n in names}, build


def _step_costs(sizes: dict, gc: str = "gc") -> dict[str, int]:
    """Flash a step adds: its firmware minus the plant's empty firmware (startup code)."""
    return {s.name: sizes[s.name][gc] - sizes[f"base_{s.stem}"][gc] for s in _steps()
            if s.name in sizes}


@pytest.fixture(scope="module")
def m4f_o2_prefix(tmp_path_factory):
    if not (have("cmake") and newlib_installed() and have("arm-none-eabi-size")):
        pytest.skip("cmake, arm-none-eabi-gcc with newlib or arm-none-eabi-size not installed")
    return install_package(tmp_path_factory.mktemp("m4f_o2"), toolchain=TOOLCHAIN,
                           build_type=SIZE_BUILD)


@need_m4f
@pytest.mark.slow
def test_one_control_step_links_lean_through_find_package(m4f_o2_prefix, tmp_path):
    """The flash (.text + .data, arm-none-eabi-size) one full control step adds to a
    Cortex-M4F firmware (-O2, newlib-nano, -Wl,--gc-sections) that links the installed
    package with find_package: the tick-count reference, the checked controller entry point,
    the Euler update of the controller's own states and u, for every registered plant,
    controller and tick reference.  Bound: :data:`STEP_FLASH_BOUND` (8,192 B; measured: at
    most 7,072 B, 15.8 % below it; nested_integral + sine on the beam 6,868 B).  Also: no other controller
    is in the image, and the export imposes neither the section flags nor --gc-sections on
    the consumer.  Kills: a package without -ffunction-sections (every step then pulls the
    whole object: 37,444 to 40,824 B, see the next test), the sections made INTERFACE
    or PUBLIC (the consumer's compile flags change: checked in the export), --gc-sections
    exported to consumers, a step the compiler removed (its symbols are checked)."""
    sizes, build = _build_steps(tmp_path, m4f_o2_prefix)
    cost, cost_nogc = _step_costs(sizes), _step_costs(sizes, "nogc")
    for s in _steps():
        print(f"{s.name}: {cost[s.name]} B with --gc-sections, {cost_nogc[s.name]} B without"
              f" (firmware {sizes[s.name]['gc']} / {sizes[s.name]['nogc']} B)")
    print("empty firmwares:", {n: v for n, v in sizes.items() if n.startswith("base_")})
    steps = _steps()
    for s in steps:
        syms = set(re.findall(r" T (\w+)$", _run(["arm-none-eabi-nm", build /
                                                   f"{s.name}_gc.elf"]).stdout, flags=re.M))
        assert {s.fn(s.controller), s.fn(s.tick["name"])} <= syms, s.name
        others = {s.fn(o.controller) for o in steps if o.stem == s.stem} - {s.fn(s.controller)}
        assert not others & syms, (s.name, others & syms)
    assert max(cost.values()) <= STEP_FLASH_BOUND, cost
    exported = (m4f_o2_prefix / "lib" / "cmake" / "maglev").glob("maglevTargets*.cmake")
    text = "".join(p.read_text() for p in exported)
    assert "sections" not in text and "INTERFACE_LINK_OPTIONS" not in text, text


@need_m4f
@pytest.mark.slow
def test_a_package_without_function_sections_breaks_the_step_bound(tmp_path):
    """The mutant the issue measured on main: generated/CMakeLists.txt without
    -ffunction-sections -fdata-sections.  The same firmwares then carry the whole object of
    the plant's float library (measured: 40,820 B for the beam's nested_integral + sine, at
    least 37,444 B) and every step exceeds :data:`STEP_FLASH_BOUND` -- so the test above
    can fail (checked here on each plant's first step)."""
    gen = tmp_path / "generated"
    shutil.copytree(GEN, gen)
    cm = gen / "CMakeLists.txt"
    text = cm.read_text()
    flags = " -ffunction-sections\n                           -fdata-sections"
    assert text.count(flags) == 1
    cm.write_text(text.replace(flags, ""))
    prefix = install_package(tmp_path / "pkg", source=gen, toolchain=gen / TOOLCHAIN.name,
                             build_type=SIZE_BUILD)
    # each plant's first step (a mutant is killed by one step over the bound; building all
    # 28 again would only repeat it)
    firsts = list({s.stem: s for s in reversed(_steps())}.values())
    cost = _step_costs(_build_steps(tmp_path, prefix, firsts)[0])
    print("without -ffunction-sections:", cost)
    assert len(cost) == len(firsts) >= 2
    assert min(cost.values()) > STEP_FLASH_BOUND, cost


# ---------------------------------------------------------------- fast checks

def test_version_parts_reads_three_numbers():
    """Kills: a parser that drops digits, accepts two parts or four, or ignores a suffix."""
    assert version_parts("1.22.333") == (1, 22, 333)
    assert version_parts("0.2.0rc1") == (0, 2, 0)
    assert version_parts("4.5.6+local.7") == (4, 5, 6)
    for bad in ("0.1", "1.2.3.4", "v1.2.3", "1.2.x"):
        with pytest.raises(ValueError):
            version_parts(bad)


def test_headers_carry_the_package_version_and_the_manifest_hash():
    """Every API header defines <P>VERSION_* = maglev_sym.__version__ and <P>DERIVATION_HASH =
    its manifest's hash (no build).  Kills: a retyped or stale version, swapped MINOR/PATCH,
    the hash of another plant."""
    major, minor, patch = (int(v) for v in re.match(r"(\d+)\.(\d+)\.(\d+)", VERSION).groups())
    for stem, man in (("maglev", "manifest.json"), ("ball", "manifest_levitated_ball.json")):
        for name in (f"{stem}.h", f"{stem}_f32.h"):
            text = (GEN / name).read_text()
            macros = dict(re.findall(r"^#define (\w+) (.+)$", text, flags=re.M))
            P = stem.upper() + "_"
            assert (macros[f"{P}VERSION_MAJOR"], macros[f"{P}VERSION_MINOR"],
                    macros[f"{P}VERSION_PATCH"]) == (str(major), str(minor), str(patch)), name
            assert macros[f"{P}VERSION_STRING"] == f'"{VERSION}"', name
            assert macros[f"{P}DERIVATION_HASH"] == f'"{_manifest_hash(man)}"', name
    assert f"project(maglev VERSION {major}.{minor}.{patch} " in (
        GEN / "CMakeLists.txt").read_text()


DOC = GEN.parent / "docs" / "FIRMWARE.md"


def test_firmware_doc_c_example_compiles(tmp_path):
    """The C example of docs/FIRMWARE.md compiles with the strict flags against generated/.
    Kills: a documented macro or function name that does not exist (or was renamed)."""
    blocks = re.findall(r"```c\n(.*?)```", DOC.read_text(), flags=re.S)
    examples = [b for b in blocks if "#include" in b]
    assert examples, "no C example with #include in docs/FIRMWARE.md"
    for i, code in enumerate(examples):
        src = tmp_path / f"example{i}.c"
        src.write_text(code)
        _run([find_compiler(), "-std=c99", "-pedantic", "-Wall", "-Wextra", "-Werror",
              f"-I{GEN}", "-c", src, "-o", tmp_path / f"example{i}.o"])


def test_firmware_doc_initializer_table_matches_the_header():
    """Each `MAGLEV_DEFAULT_*` value printed in docs/FIRMWARE.md's table is the header's.
    Kills: a stale table after a default changes (users copy it)."""
    macros = dict(re.findall(r"^#define (MAGLEV_DEFAULT_\w+) (.+)$",
                             (GEN / "maglev.h").read_text(), flags=re.M))
    rows = re.findall(r"^\| `(MAGLEV_DEFAULT_\w+)` \| `(\{[^`]*\})` \|", DOC.read_text(),
                      flags=re.M)
    assert len(rows) >= 3
    for name, value in rows:
        assert macros[name] == value, name
