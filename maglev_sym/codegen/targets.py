"""The cross-compilation targets the generated C is built for (the CMake toolchain files
of the package and the embedded checks read them here).

``TARGETS``: name -> (gcc flags, description).
"""

from __future__ import annotations

__all__ = ["TARGETS"]

TARGETS = {
    "cortex-m4f": (["-mcpu=cortex-m4", "-mthumb", "-mfloat-abi=hard", "-mfpu=fpv4-sp-d16"],
                   "Cortex-M4F, single-precision FPU (fpv4-sp-d16), hard-float ABI"),
    "cortex-m3": (["-mcpu=cortex-m3", "-mthumb", "-mfloat-abi=soft"],
                  "Cortex-M3, no FPU, soft-float ABI"),
}
