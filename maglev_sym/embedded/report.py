"""``python -m maglev_sym.embedded report``: run every embedded check and write
``docs/EMBEDDED.md``.  Every number in that file comes from this run.

The measurements are taken by :mod:`.report_collect`; the sections are rendered by
:mod:`.report_numerics` (1-4) and :mod:`.report_checks` (5-8).
"""

from __future__ import annotations

import platform
import time
from pathlib import Path

from ..files.atomic_io import atomic_write_text
from .markdown import table
from .pil_step_report import section_pil_step
from .report_checks import (
    GENERATOR_CHANGE_TEXT,
    section_changes,
    section_fuzz,
    section_sanitize,
    section_static,
)
from .report_collect import collect
from .report_numerics import section_cross, section_pil, section_precision, section_single
from .toolchain import REPO

__all__ = ["GENERATOR_CHANGE_TEXT", "write_report", "collect"]


def write_report(path: Path | None = None, base: Path | None = None,
                 fuzz_seconds: float = 20.0) -> tuple[Path, dict]:
    """Run everything, write the Markdown report, return (path, verdicts)."""
    path = Path(path or REPO / "docs" / "EMBEDDED.md")
    t0 = time.monotonic()
    r = collect(base, fuzz_seconds)
    verdict: dict = {}
    L = ["# Embedded-grade generated C\n",
         "Written by `python -m maglev_sym.embedded report` (`make embedded`); every number "
         "below is from that run. Host: "
         f"{platform.system()} {platform.machine()}, {' '.join(platform.libc_ver())}, Python "
         f"{platform.python_version()}.\n",
         "Commands: `make embedded` (this report), `make pil` (`pil`, then `pil-step`, which "
         "rewrites section 4b and its summary row), `make static-analysis`, "
         "`make sanitize` (each `python -m maglev_sym.embedded <command>`; the tools come from "
         "`make embedded-tools`), plus `python -m maglev_sym.embedded fuzz --seconds N`. "
         "`make test` runs `tests/test_embedded*.py` (error bound, host compilers, sanitizers; "
         "the ARM/QEMU tests skip with a reason when a tool is missing).\n"]
    body: list[str] = []
    section_single(r, body, verdict)
    section_precision(r, body, verdict)
    section_cross(r, body, verdict)
    section_pil(r, body, verdict)
    section_pil_step(r, body, verdict)
    section_static(r, body, verdict)
    section_sanitize(r, body, verdict)
    section_fuzz(r, body, verdict)
    section_changes(r, body)
    for name in r["errors"]:
        verdict[name] = False
    L.append("## Summary\n")
    L.append(table(["check", "result"], [[k, "PASS" if v else "**FAIL**"]
                                         for k, v in verdict.items()]))
    if r["errors"]:
        L.append("Checks that could not run:\n")
        L += [f"* {k}: {v.splitlines()[0]}" for k, v in r["errors"].items()]
        L.append("")
    L += body
    L.append(f"_Report generated in {time.monotonic() - t0:.0f} s._\n")
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, "\n".join(L))
    return path, verdict
