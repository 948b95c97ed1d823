"""``make mutation``: apply each mutant alone to a copy of the repository, run the tests
that should notice it, and write the kill score to docs/MUTATION.md.

Usage (from the repository root)::

    python tests/mutation/run.py [--seed S] [--jobs N] [--sample GROUP=K ...] [--list]
                                 [--only SUBSTRING] [--report docs/MUTATION.md]

For each mutant: ``maglev_sym``, ``tests``, ``generated`` and ``pyproject.toml`` are
copied to a temporary folder, the edit is applied there; a Python mutant is followed by
the code generation of the beam balance's files into the copy (the whole pipeline then
carries the mutation, as a real bug would; the levitated ball's files, which no test of
the subsets uses, keep their committed text); the copy's tests of the mutant's group
(``TESTS``, cheapest likely killer first) run with ``pytest -x`` and a time limit, with
``MAGLEV_SYM_GENERATED`` pointing at the copy's C.  Outcomes:

* killed: a test failed (or codegen / compilation failed: "killed (build)");
* survived: every test passed;
* timeout: counted as killed, listed;
* equivalent: a code-generator mutant whose regenerated C is byte-identical to the
  original (no behaviour of the toolkit can change), not counted.

A derivation or controller mutant whose regenerated C is byte-identical runs only the
tests of the Python derivation (``SAME_C_TESTS``): the C and the twin cannot tell it
apart.  A survivor argued equivalent in ``tests/mutation/survivors.py`` is left out of
the second score only if its CHECK holds (byte-identical C in this run, or the named
premise test passes on the repository).

The mutants run in a seeded order, round robin over the groups (``--budget``: no mutant
is started after that many minutes; the report covers those run).  Each outcome is
journalled (``--journal``), so an interrupted run can be continued (``--resume``).
Nothing of the repository is modified except the report and the journal, written
atomically.
"""

from __future__ import annotations

import argparse
import filecmp
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT))

from mutants import Mutant, c_mutants, python_mutants, select  # noqa: E402
from survivors import SAME_C, WHY  # noqa: E402
from sweep_mutants import sweep_mutants  # noqa: E402

from maglev_sym.files.atomic_io import atomic_write_text  # noqa: E402

#: Tests of each group, cheapest likely killer first (``pytest -x`` stops at the first
#: failure, so the order sets the cost of a killed mutant; a survivor runs them all).  The
#: order comes from the kills of earlier runs (docs/MUTATION.md, 'detail') and the
#: measured durations (``pytest --durations``): the mismatched-parameter closed loops
#: against the Python twin and scipy (~4 s) kill most simulator and controller mutants.
#: Entries are pytest node ids (a file, or ``file::test`` for all its parametrisations).
_CLOSED_LOOP = ["tests/test_mismatched_params.py", "tests/test_mismatched_baselines.py",
                "tests/test_sliding_reaching_law.py",
                "tests/test_limits_and_references.py", "tests/test_low_gain_boundary.py",
                "tests/test_simulation.py", "tests/test_crossing_dt.py"]
_PYTHON = ["tests/test_derive_refusals.py", "tests/test_flat_dynamics.py",
           "tests/test_derivation.py"]
_PARITY = ["tests/test_parity.py::test_parity_c_vs_sympy",
           "tests/test_parity.py::test_c_rejects_exactly_the_points_python_rules_reject"]
TESTS = {
    "derivation": _PYTHON + _CLOSED_LOOP + ["tests/test_lyapunov_c.py"],
    # the Lyapunov certificates do not enter the closed loop: only test_lyapunov_c sees them
    "controllers": _CLOSED_LOOP[:1] + ["tests/test_lyapunov_c.py"] + _CLOSED_LOOP[1:]
    + ["tests/test_derivation.py"],
    "codegen": _CLOSED_LOOP + _PARITY + ["tests/test_lyapunov_c.py"],
    "simulator C": _CLOSED_LOOP + ["tests/test_lyapunov_c.py"],
    # the *_limited entry points are controller C too: their own bitwise/boundary tests last
    "controller C": _PARITY + _CLOSED_LOOP + ["tests/test_lyapunov_c.py", "tests/test_limited.py",
                                              "tests/test_limited_current.py",
                                              "tests/test_sign_at_zero.py"],
    # the block builder and the sampler: every axis against simulate() first (~15 s)
    "sweeps": ["tests/test_sweep_axes.py", "tests/test_sweep.py", "tests/test_sweep_inputs.py"],
}
#: A Python mutant whose regenerated C (hence also the Python twin, lambdified from the
#: same spec expressions) is byte-identical to the committed one cannot fail a test that
#: compares the C with the twin or with an independent reference: only the tests of the
#: Python derivation itself are run for it (a codegen mutant is then 'equivalent').
SAME_C_TESTS = _PYTHON + ["tests/test_simulation.py"]
#: the unmutated copy must pass every group's tests before any mutant is run
TESTS["baseline"] = list(dict.fromkeys(t for ts in TESTS.values() for t in ts))
#: default sample size per group (the full catalogue is printed by --list); the run order
#: is round robin, so ``--budget`` cuts every group's sample alike (docs/MUTATION.md gives
#: the measured wall time)
SAMPLE = {"derivation": 25, "controllers": 25, "codegen": 25, "simulator C": 25,
          "controller C": 25, "sweeps": 25}
SEED = 15
#: per-mutant time limit: TIMEOUT_FACTOR x the baseline's test time (the baseline runs the
#: union of all groups' tests, alone), at least TIMEOUT_MIN s; --timeout overrides it
TIMEOUT_FACTOR = 3.0
TIMEOUT_MIN = 120.0
COPY = ("maglev_sym", "tests", "generated", "pyproject.toml")


@dataclass
class Outcome:
    mutant: Mutant
    status: str  # killed, killed (build), survived, timeout, equivalent
    detail: str
    seconds: float


def _copy_repo(dest: Path) -> None:
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", ".pytest_cache")
    for name in COPY:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, ignore=ignore)
        else:
            shutil.copy2(src, dest / name)


#: regenerate the default plant's files only (the tests of the subsets use no other
#: plant; the levitated ball's files keep their committed text), into sys.argv[1]
_REGENERATE = ("import sys; from maglev_sym.codegen import render_plant, write_files; "
               "from maglev_sym.plants import default_plant; "
               "write_files(render_plant(default_plant()), sys.argv[1])")


def _same_files(new: Path, old: Path) -> bool:
    """True if every file of ``new`` has a byte-identical twin in ``old``."""
    names = [f.name for f in new.iterdir()]
    _, mismatch, errors = filecmp.cmpfiles(new, old, names, shallow=False)
    return not mismatch and not errors


def _first_failure(output: str) -> str:
    for line in output.splitlines():
        if line.startswith(("FAILED ", "ERROR ")):
            return line.split(" - ")[0][:160]
    tail = [ln for ln in output.splitlines() if ln.strip()]
    return (tail[-1] if tail else "")[:160]


#: child processes still running (killed if the driver is interrupted)
_LIVE: set = set()
_LOCK = threading.Lock()
#: set on Ctrl-C: no new child is started
_STOP = threading.Event()


def _run(cmd, cwd: Path, env: dict, timeout: float) -> subprocess.CompletedProcess:
    """``subprocess.run`` that registers the child, so that an interrupted run kills it."""
    with _LOCK:
        if _STOP.is_set():
            raise KeyboardInterrupt
        proc = subprocess.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE,
                                stderr=subprocess.PIPE, text=True, start_new_session=True)
        _LIVE.add(proc)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        _kill(proc)
        proc.communicate()
        raise
    finally:
        with _LOCK:
            _LIVE.discard(proc)
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def _kill(proc) -> None:
    """Kill a child and its process group (pytest's compiler, codegen workers)."""
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def run_one(m: Mutant, build_dir: Path, python: str, timeout: float) -> Outcome:
    """Apply ``m`` to a fresh copy, regenerate if needed, run its group's tests."""
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix="maglev-mutant-") as tmp:
        work = Path(tmp)
        _copy_repo(work)
        target = work / m.path
        original = target.read_text()
        target.write_text(m.apply(original))
        env = dict(os.environ, PYTHONPATH=str(work), MAGLEV_SYM_GENERATED=str(work / "generated"),
                   MAGLEV_SYM_BUILD_DIR=str(build_dir), PYTHONDONTWRITEBYTECODE="1",
                   MPLBACKEND="Agg")

        def elapsed() -> float:
            return time.monotonic() - t0

        if m.regenerate:
            out = work / "regenerated"
            try:
                p = _run([python, "-c", _REGENERATE, str(out)], work, env, timeout)
            except subprocess.TimeoutExpired:
                return Outcome(m, "timeout", "codegen timed out", elapsed())
            if p.returncode != 0:
                last = (p.stderr.strip().splitlines() or ["?"])[-1]
                return Outcome(m, "killed (build)", f"codegen failed: {last[:140]}", elapsed())
            same_c = _same_files(out, ROOT / "generated")
            if same_c and m.group == "codegen":
                return Outcome(m, "equivalent", "regenerated C byte-identical", elapsed())
            for f in out.iterdir():
                os.replace(f, work / "generated" / f.name)
        else:
            same_c = False
        tests = SAME_C_TESTS if same_c else TESTS[m.group]
        note = " (regenerated C byte-identical: Python tests only)" if same_c else ""
        cmd = [python, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider", "-o", "addopts=",
               *tests]
        try:
            p = _run(cmd, work, env, timeout)
        except subprocess.TimeoutExpired:
            return Outcome(m, "timeout", f"tests > {timeout:.0f} s", elapsed())
        text = p.stdout + p.stderr
        if p.returncode == 0:
            return Outcome(m, "survived", "all tests passed" + note, elapsed())
        if "compilation failed" in text:
            return Outcome(m, "killed (build)", "C compilation failed", elapsed())
        return Outcome(m, "killed", _first_failure(text) + note, elapsed())


#: node ids of the survivors' checks that failed on the unmutated repository
_FAILED_CHECKS: set = set()


def _argued(o: Outcome) -> bool:
    """A survivor argued equivalent in tests/mutation/survivors.py whose CHECK holds."""
    a = WHY.get(o.mutant.ident)
    if o.status != "survived" or a is None or not a.equivalent:
        return False
    if a.check == SAME_C:
        return "regenerated C byte-identical" in o.detail
    return a.check not in _FAILED_CHECKS


def verify_checks(outcomes: list[Outcome], python: str) -> dict[str, bool]:
    """Run the tests named as CHECKs of the survivors' arguments on the repository itself
    (``make test`` runs them too); node id -> passed."""
    nodes = sorted({WHY[o.mutant.ident].check for o in outcomes if o.status == "survived"
                    and o.mutant.ident in WHY and WHY[o.mutant.ident].check not in ("", SAME_C)})
    result = {}
    for node in nodes:
        p = subprocess.run([python, "-m", "pytest", "-q", "-p", "no:cacheprovider", "-o",
                            "addopts=", node], cwd=ROOT, capture_output=True, text=True,
                           env=dict(os.environ, PYTHONPATH=str(ROOT)))
        result[node] = p.returncode == 0
        if not result[node]:
            _FAILED_CHECKS.add(node)
    return result


def _pct(num: int, denom: int) -> str:
    return f"{100.0 * num / denom:.0f} %" if denom else "-"


def _table(outcomes: list[Outcome]) -> list[str]:
    rows = ["| group | mutants | killed | of which build | timeout | survived | of which "
            "argued equivalent | equivalent (same C) | kill score | kill score, argued "
            "equivalents excluded |", "|---|---|---|---|---|---|---|---|---|---|"]
    groups = sorted({o.mutant.group for o in outcomes}) + ["all"]
    for g in groups:
        os_ = [o for o in outcomes if g == "all" or o.mutant.group == g]
        n = len(os_)
        k = sum(o.status.startswith("killed") for o in os_)
        b = sum(o.status == "killed (build)" for o in os_)
        to = sum(o.status == "timeout" for o in os_)
        s = sum(o.status == "survived" for o in os_)
        a = sum(_argued(o) for o in os_)
        e = sum(o.status == "equivalent" for o in os_)

        rows.append(f"| {g} | {n} | {k} | {b} | {to} | {s} | {a} | {e} | "
                    f"{_pct(k + to, n - e)} | {_pct(k + to, n - e - a)} |")
    return rows


def report(outcomes: list[Outcome], args, catalogue: dict[str, int], wall: float) -> str:
    """docs/MUTATION.md: the score, per group, every mutant and its outcome."""
    ran = {g: sum(o.mutant.group == g for o in outcomes) for g in catalogue}
    first = getattr(args, "first_pass", "") or (
        f"Seed {args.seed}; sample per group " + ", ".join(
            f"{g} {ran[g]} of {catalogue.get(g, 0)}"
            for g in sorted(catalogue)) + f"; {args.jobs} job(s); wall time {wall / 60:.1f} min"
        + (f" (baseline, all groups' tests on the unmutated copy: {args.baseline:.0f} s; "
           f"time limit per mutant step {args.timeout:.0f} s)" if getattr(args, "baseline", 0)
           else "")
        + (f"; time budget {args.budget:g} min: {args.not_started} mutants of the seeded "
           "order not started" if getattr(args, "not_started", 0) else "") + ".")
    lines = [
        "# Mutation testing", "",
        "Written by `make mutation` (`tests/mutation/run.py`); do not edit by hand.", "",
        first, "",
        *([args.second_pass, ""] if getattr(args, "second_pass", "") else []),
        "Each mutant is one edit applied alone to a copy of the repository; Python mutants "
        "are followed by the code generation of the beam balance's files into the copy, so "
        "the generated C, the Python twin and the derivation all carry the mutation. A "
        "derivation or controller mutant whose regenerated C is byte-identical runs only "
        "the tests of the Python derivation (the C and the twin cannot tell it apart). "
        "Kill score = (killed + timeout) / (mutants - equivalent), where equivalent (same "
        "C) is a code-generator mutant whose regenerated C is byte-identical to the "
        "committed one; the last column also leaves out the survivors argued equivalent "
        "below (`tests/mutation/survivors.py`), each with a CHECK verified by this run "
        "(the regenerated C byte-identical, or a premise test that passes). 'of which "
        "build': the code generator or the C compiler rejected the mutant; timeout: the "
        "tests ran longer than the limit (counted as killed). Groups: derivation "
        "(`maglev_sym/symbolic/flatness.py`), controllers (`maglev_sym/controllers/`), "
        "codegen (`maglev_sym/codegen/function_spec.py`, `functions.py`, "
        "`simulator/kernels.py`, `references/__init__.py`), "
        "simulator C (`generated/maglev_sim.c`: the closed-loop simulator), controller C "
        "(`generated/maglev.c`: the checked API's kernels), sweeps (`maglev_sym/sweeps/"
        "blocks.py` and `expand.py`: the block builder, the expansion and the Monte Carlo "
        "sampler; every axis made to take another's value or stream, and AST edits; no "
        "code generation). The tests of each group, in "
        "run order, are listed in `tests/mutation/run.py` (`TESTS`).", "",
        *_table(outcomes), "",
        "## Survivors", "",
    ]
    surv = [o for o in outcomes if o.status == "survived"]
    if not surv:
        lines.append("None.")
    for o in surv:
        a = args.why.get(o.mutant.ident)
        if a is None:
            lines.append(f"* `{o.mutant.ident}`: not analysed yet")
            continue
        if a.check == SAME_C:
            check = ("check: regenerated C byte-identical (this run)" if _argued(o)
                     else "check FAILED: the regenerated C differs")
        elif a.check:
            check = (f"check FAILED: `{a.check}`" if a.check in _FAILED_CHECKS
                     else f"check: `{a.check}` passes")
        else:
            check = "a test hole"
        lines.append(f"* `{o.mutant.ident}`: {a.reason} ({check})")
    lines += ["", "## Every mutant", "", "| outcome | group | mutant | detail | s |",
              "|---|---|---|---|---|"]
    for o in outcomes:
        ident = o.mutant.ident.replace("|", "\\|")
        detail = o.detail.replace("|", "\\|")
        lines.append(f"| {o.status} | {o.mutant.group} | `{ident}` | {detail} | "
                     f"{o.seconds:.0f} |")
    return "\n".join(lines) + "\n"


def _previous(report_path: Path, catalogue: dict[str, Mutant]) -> tuple[list[Outcome], str]:
    """The outcomes of the report at ``report_path`` (its 'Every mutant' table) and its
    header line (seed, sample, wall time)."""
    outcomes, header = [], ""
    for line in report_path.read_text().splitlines():
        if line.startswith("Seed "):
            header = line
        if line.startswith("Second pass"):
            header += "\n\n" + line
        m = re.match(r"^\| ([a-z ()]+) \| ([\w ]+) \| `(.*)` \| (.*) \| (\d+) \|$", line)
        if m:
            ident = m.group(3).replace("\\|", "|")
            if ident not in catalogue:
                raise SystemExit(f"{report_path}: mutant no longer in the catalogue: {ident}")
            outcomes.append(Outcome(catalogue[ident], m.group(1),
                                    m.group(4).replace("\\|", "|"), float(m.group(5))))
    return outcomes, header


def _journal_read(path: Path, seed: int) -> dict[str, Outcome]:
    """Outcomes already recorded by an earlier (interrupted) run with the same seed."""
    if not path.exists():
        return {}
    data = json.loads(path.read_text())
    if data.get("seed") != seed:
        return {}
    by_ident = {m.ident: m for m in catalogue_of(ROOT)}
    return {r["ident"]: Outcome(by_ident[r["ident"]], r["status"], r["detail"], r["seconds"])
            for r in data["outcomes"] if r["ident"] in by_ident}


def _journal_write(path: Path, seed: int, outcomes: list[Outcome]) -> None:
    """Every outcome so far (rewritten atomically after each mutant), for --resume."""
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(path, json.dumps({"seed": seed, "outcomes": [
        {"ident": o.mutant.ident, "status": o.status, "detail": o.detail,
         "seconds": round(o.seconds, 1)} for o in outcomes]}, indent=1) + "\n")


def catalogue_of(root: Path) -> list[Mutant]:
    """Every mutant of every group, in source order."""
    return python_mutants(root) + c_mutants(root) + sweep_mutants(root)


def _parse_sample(items) -> dict[str, int]:
    out = dict(SAMPLE)
    for it in items or []:
        g, _, k = it.rpartition("=")
        out[g] = int(k)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    ap.add_argument("--seed", type=int, default=SEED, help="sample seed")
    ap.add_argument("--jobs", type=int, default=2, help="mutants run in parallel")
    ap.add_argument("--sample", action="append", metavar="GROUP=K",
                    help=f"mutants per group (default {SAMPLE})")
    ap.add_argument("--only", help="run only mutants whose ident contains this")
    ap.add_argument("--groups", nargs="+", metavar="GROUP", default=None,
                    help=f"run only these groups (of {sorted(SAMPLE)}); the baseline runs "
                         "their tests only")
    ap.add_argument("--held-out", action="store_true",
                    help="a purely random sample (without the issue's named mutants)")
    ap.add_argument("--list", action="store_true", help="print the catalogue and exit")
    ap.add_argument("--timeout", type=float, default=None,
                    help=f"per-mutant step, s (default: {TIMEOUT_FACTOR:g} x the baseline's "
                         f"time, at least {TIMEOUT_MIN:g} s)")
    ap.add_argument("--report", default=str(ROOT / "docs" / "MUTATION.md"))
    ap.add_argument("--budget", type=float, default=0.0,
                    help="minutes: no mutant is started after this (0: no limit); the "
                         "report covers the mutants run, the sample order being round robin")
    ap.add_argument("--journal", type=Path, default=ROOT / "build" / "mutation-journal.json",
                    help="outcomes so far, rewritten after each mutant")
    ap.add_argument("--resume", action="store_true",
                    help="reuse the outcomes of the journal (same seed) instead of re-running")
    ap.add_argument("--rerun-survivors", action="store_true",
                    help="re-run the survivors of the existing report with the current tests "
                         "(after adding tests that should kill them) and update the report")
    args = ap.parse_args(argv)
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # clean up as on Ctrl-C
    args.sample = _parse_sample(args.sample)
    args.why = WHY
    everything = catalogue_of(ROOT)
    if args.groups:
        unknown = set(args.groups) - set(SAMPLE)
        if unknown:
            raise SystemExit(f"unknown group(s) {sorted(unknown)}; known: {sorted(SAMPLE)}")
        everything = [m for m in everything if m.group in args.groups]
        TESTS["baseline"] = list(dict.fromkeys(t for g in args.groups for t in TESTS[g]))
    catalogue: dict[str, int] = {}
    for m in everything:
        catalogue[m.group] = catalogue.get(m.group, 0) + 1
    chosen = select(everything, args.sample, args.seed, always=not args.held_out)
    previous: list[Outcome] = []
    if args.rerun_survivors:
        previous, args.first_pass = _previous(Path(args.report), {m.ident: m for m in everything})
        # survivors already argued equivalent (tests/mutation/survivors.py) are not re-run
        chosen = [o.mutant for o in previous if o.status == "survived"
                  and not (o.mutant.ident in WHY and WHY[o.mutant.ident].equivalent)]
    if args.only:
        chosen = [m for m in everything if args.only in m.ident]
    if args.list:
        for m in chosen:
            print(f"{m.group:12s} {m.ident}")
        print(f"{len(chosen)} selected of {len(everything)}: {catalogue}")
        return 0
    build_dir = Path(tempfile.mkdtemp(prefix="maglev-mutation-build-"))
    t0 = time.monotonic()
    outcomes: list[Outcome] = []
    try:
        if not args.only and chosen:
            base = run_one(Mutant("baseline", "pyproject.toml", "no edit", 0, 0, "", "none",
                                  False), build_dir, sys.executable, args.timeout or 1800.0)
            print(f"baseline: {base.status} in {base.seconds:.0f} s ({base.detail})", flush=True)
            if base.status != "survived":
                print("the unmutated copy fails its tests: no score", file=sys.stderr)
                return 1
            if args.timeout is None:
                args.timeout = max(TIMEOUT_MIN, TIMEOUT_FACTOR * base.seconds)
            args.baseline = base.seconds
        args.timeout = args.timeout or TIMEOUT_MIN * 3
        done = _journal_read(args.journal, args.seed) if args.resume else {}
        deadline = t0 + 60.0 * args.budget if args.budget else float("inf")

        def job(m: Mutant):
            if m.ident in done:
                return done[m.ident]
            if time.monotonic() > deadline:
                return None  # the time budget is spent: not started
            return run_one(m, build_dir, sys.executable, args.timeout)

        ex = ThreadPoolExecutor(max_workers=max(1, args.jobs))
        try:
            futs = [ex.submit(job, m) for m in chosen]
            for k, f in enumerate(futs):
                o = f.result()
                if o is None:
                    continue
                outcomes.append(o)
                _journal_write(args.journal, args.seed, outcomes)
                print(f"[{k + 1}/{len(chosen)}] {o.status:15s} {o.seconds:5.0f} s  "
                      f"{o.mutant.ident}  ({o.detail})", flush=True)
        finally:
            # on Ctrl-C the queued mutants are dropped and the running ones killed (below)
            # at once, not after the pool's threads have finished them
            ex.shutdown(wait=False, cancel_futures=True)
        args.not_started = len(chosen) - len(outcomes)
    except KeyboardInterrupt:
        with _LOCK:
            _STOP.set()
            for proc in list(_LIVE):
                _kill(proc)
        raise
    finally:
        shutil.rmtree(build_dir, ignore_errors=True)
    wall = time.monotonic() - t0
    again = {o.mutant.ident: o for o in outcomes}
    if previous:  # second pass: the re-run survivors replace their rows
        outcomes = [again.get(o.mutant.ident, o) for o in previous]
    if previous and again:
        args.second_pass = (f"Second pass ({wall / 60:.1f} min): the {len(again)} survivors of "
                            "the first pass re-run with the tests added since: "
                            + ", ".join(f"{k} {o.status}" for k, o in again.items()) + ".")
    checks = verify_checks(outcomes, sys.executable)
    for node, ok in checks.items():
        print(f"check {node}: {'passed' if ok else 'FAILED'}")
    text = report(outcomes, args, catalogue, wall)
    if not args.only or args.rerun_survivors:
        atomic_write_text(args.report, text)
        print(f"wrote {args.report}")
    print("\n".join(_table(outcomes)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
