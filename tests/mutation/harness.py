"""Apply one mutation to a temporary copy of the package and run the kernel tests on it.

The copy is ``<tmp>/<name>/bearcert`` (``analysis/`` with ``proofs_check/`` inside, as installed),
put first on ``sys.path`` of a forked child of one pre-loaded interpreter (forkrun.py); the real
files are never edited, and each run records the files of the bearcert modules it imported (all
must lie in its copy).  A snippet that is
not found exactly once raises :class:`SnippetError` (a refactor must not silently disable a
mutant).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGE = ROOT / "analysis"
SUBPACKAGE = ROOT / "proofs_check"
TIMEOUT = 240.0  # s per mutant run; a run that takes longer fails the harness (never a "kill")


class SnippetError(AssertionError):
    """A mutation's source snippet is missing or ambiguous in the current source."""


@dataclass(frozen=True)
class Mutant:
    """One weakening of the trusted code: in ``file`` (relative to analysis/), the exact text
    ``old`` (found exactly once) is replaced by ``new``; ``killers`` are test node names of the
    kernel tests expected to fail on it."""

    name: str
    file: str
    old: str
    new: str
    killers: tuple[str, ...]
    what: str


@dataclass(frozen=True)
class RunResult:
    returncode: int
    output: str
    timed_out: bool = False
    where: tuple[str, ...] = ()  # files of the bearcert modules the run imported
    copy: str = ""  # the directory of the copy it was meant to import


def copy_package(dest: Path) -> Path:
    pkg = dest / "bearcert"
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    shutil.copytree(PACKAGE, pkg, ignore=ignore)
    shutil.copytree(SUBPACKAGE, pkg / "proofs_check", ignore=ignore)
    return pkg


def apply(pkg: Path, m: Mutant) -> None:
    path = pkg / m.file
    src = path.read_text()
    n = src.count(m.old)
    if n != 1:
        raise SnippetError(
            f"mutant {m.name!r}: snippet found {n} times in analysis/{m.file} (expected once); "
            "update tests/mutation/mutants.py to the refactored source"
        )
    path.write_text(src.replace(m.old, m.new))


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env["PYTEST_DISABLE_PLUGIN_AUTOLOAD"] = "1"  # half the start-up time; no plugin is needed
    env.pop("PYTEST_ADDOPTS", None)
    return env


BASELINE = "__baseline__"
FORKRUN = Path(__file__).with_name("forkrun.py")


def prepare(root: Path, m: Mutant | None) -> Path:
    """A fresh copy of the package under ``root/<name>``, with ``m`` applied (None: unmutated)."""
    d = root / (m.name if m is not None else BASELINE)
    d.mkdir()
    pkg = copy_package(d)
    if m is not None:
        apply(pkg, m)
    return d


def run_jobs(
    jobs: list[tuple[str, Path, list[str]]], workers: int, timeout: float = TIMEOUT
) -> dict[str, RunResult]:
    """Run (name, copy dir, pytest nodes) jobs, ``workers`` at a time, in forked children of one
    pre-loaded interpreter (forkrun.py)."""
    import json

    if not jobs:
        return {}
    root = jobs[0][1].parent
    # a mutant's run only has to fail: one line per failure (the tracebacks with source, --tb=auto,
    # were about 0.6 s of a ~1.7 s mutant run); the unmutated copy keeps them, for its diagnosis
    spec = [
        {"name": n, "dir": str(d), "nodes": nodes, "tb": "auto" if n == BASELINE else "line"}
        for n, d, nodes in jobs
    ]
    (root / "jobs.json").write_text(json.dumps(spec))
    env = _env()  # each child puts its own copy first on sys.path
    cmd = [sys.executable, str(FORKRUN), str(root / "jobs.json"), str(root / "out.json")]
    cmd += [str(workers), str(timeout)]
    total = timeout * (len(jobs) / workers + 1)
    p = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=total)
    if p.returncode != 0:
        raise RuntimeError(f"forkrun failed (exit {p.returncode}): {p.stderr[-3000:]}")
    raw = json.loads((root / "out.json").read_text())
    dirs = {n: str(d) for n, d, _ in jobs}
    return {
        n: RunResult(v["rc"], v["output"], v["timed_out"], tuple(v["where"]), dirs[n])
        for n, v in raw.items()
    }


def run_all(
    mutants: list[Mutant], test_files: dict[str, str], baseline_files: list[str], workers: int
) -> dict[str, RunResult]:
    """Baseline (unmutated copy, every kernel test) and every mutant's killers."""
    with tempfile.TemporaryDirectory(prefix="bearcert-mut-") as d:
        root = Path(d)
        base = prepare(root, None)
        jobs = [(BASELINE, base, list(baseline_files))]
        stale: dict[str, RunResult] = {}
        for m in mutants:
            nodes = [f"{test_files[k]}::{k}" for k in m.killers]
            try:
                jobs.append((m.name, prepare(root, m), nodes))
            except SnippetError as exc:  # reported by that mutant's test alone
                stale[m.name] = RunResult(-2, str(exc))
        return {**run_jobs(jobs, workers), **stale}


def from_copy(r: RunResult) -> bool:
    """Every bearcert module the run imported came from its own copy (and it imported some)."""
    return bool(r.where) and all(w.startswith(r.copy + os.sep) for w in r.where)


def all_from_copy(runs: dict[str, RunResult]) -> bool:
    return all(from_copy(r) for r in runs.values() if not r.timed_out)


def first_failure(output: str) -> str:
    """The first 'FAILED node - message' / 'ERROR node' line of a pytest run, shortened."""
    for line in output.splitlines():
        if line.startswith(("FAILED ", "ERROR ")):
            kind, rest = line.split(" ", 1)
            return f"{kind} {rest.split('::', 1)[-1]}"[:160]
    return "(no failure line)"


def main() -> int:
    """``python -m tests.mutation.harness``: run every mutant and print which test caught it."""
    import time

    from .mutants import KNOWN_SURVIVORS, MUTANTS
    from .test_mutation_kernel import KERNEL_TESTS, _test_files, _workers

    todo = MUTANTS + ([m for m, _ in KNOWN_SURVIVORS] if "--all" in sys.argv else [])
    t0 = time.perf_counter()
    runs = run_all(todo, _test_files(), KERNEL_TESTS, _workers())
    print(f"baseline: exit {runs[BASELINE].returncode}; copies imported: {all_from_copy(runs)}")
    survived = 0
    for m in todo:
        r = runs[m.name]
        caught = r.returncode == 1 and not r.timed_out
        survived += not caught
        verdict = first_failure(r.output) if caught else f"SURVIVED (exit {r.returncode})"
        print(f"{m.name:45s} {verdict}")
        if "-v" in sys.argv:
            errs = [ln for ln in r.output.splitlines() if ln.startswith("E ")][:2]
            print("    " + "\n    ".join(e[:150] for e in errs))
    print(f"{len(todo) - survived} caught, {survived} survived, {time.perf_counter() - t0:.0f} s")
    return 1 if survived else 0


if __name__ == "__main__":
    raise SystemExit(main())
