"""Apply one mutation to a temporary copy of the package and run the kernel tests on it.

The copy is ``<tmp>/bearcert`` (``analysis/`` with ``proofs_check/`` inside, as installed), put
first on PYTHONPATH of a fresh interpreter; the real files are never edited.  A snippet that is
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


def _env(tmp: Path) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(tmp) + (os.pathsep + env["PYTHONPATH"] if env.get("PYTHONPATH") else "")
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env["PYTEST_DISABLE_PLUGIN_AUTOLOAD"] = "1"  # half the start-up time; no plugin is needed
    env.pop("PYTEST_ADDOPTS", None)
    return env


def run_tests(tmp: Path, nodes: list[str], timeout: float = TIMEOUT) -> RunResult:
    """Run pytest on ``nodes`` (paths relative to the repository) against the copy in ``tmp``."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "--no-header", "-p", "no:cacheprovider"]
    cmd += ["-W", "ignore::pytest.PytestUnraisableExceptionWarning", *nodes]
    try:
        p = subprocess.run(
            cmd, cwd=ROOT, env=_env(tmp), capture_output=True, text=True, timeout=timeout
        )
    except subprocess.TimeoutExpired as exc:
        out = (exc.stdout or b"") if isinstance(exc.stdout, bytes) else (exc.stdout or "")
        return RunResult(-1, str(out)[-2000:], timed_out=True)
    return RunResult(p.returncode, (p.stdout + p.stderr)[-4000:])


def imported_from(tmp: Path) -> str:
    """Where the subprocess imports bearcert from (must be the copy)."""
    code = "import bearcert, bearcert.model.validated.route as r; print(r.__file__)"
    p = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, env=_env(tmp), capture_output=True, text=True,
        timeout=120,
    )  # fmt: skip
    return p.stdout.strip() or p.stderr.strip()


def run_mutant(m: Mutant, test_files: dict[str, str]) -> RunResult:
    """Copy, mutate, run the mutant's killers; ``test_files`` maps a test name to its file."""
    with tempfile.TemporaryDirectory(prefix=f"bearcert-mut-{m.name}-") as d:
        tmp = Path(d)
        apply(copy_package(tmp), m)
        nodes = [f"{test_files[k]}::{k}" for k in m.killers]
        return run_tests(tmp, nodes)


def run_baseline(files: list[str]) -> tuple[RunResult, str]:
    with tempfile.TemporaryDirectory(prefix="bearcert-mut-baseline-") as d:
        tmp = Path(d)
        copy_package(tmp)
        return run_tests(tmp, files), imported_from(tmp)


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
    from concurrent.futures import ThreadPoolExecutor

    from .mutants import KNOWN_SURVIVORS, MUTANTS
    from .test_mutation_kernel import _test_files, _workers

    todo = MUTANTS + ([m for m, _ in KNOWN_SURVIVORS] if "--all" in sys.argv else [])
    files = _test_files()
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=_workers()) as pool:
        results = list(pool.map(lambda m: (m, run_mutant(m, files)), todo))
    survived = 0
    for m, r in results:
        caught = r.returncode == 1 and not r.timed_out
        survived += not caught
        verdict = first_failure(r.output) if caught else f"SURVIVED (exit {r.returncode})"
        print(f"{m.name:45s} {verdict}")
        if "-v" in sys.argv:
            errs = [ln for ln in r.output.splitlines() if ln.startswith("E ")][:2]
            print("    " + "\n    ".join(e[:150] for e in errs))
    print(
        f"{len(results) - survived} caught, {survived} survived, {time.perf_counter() - t0:.0f} s"
    )
    return 1 if survived else 0


if __name__ == "__main__":
    raise SystemExit(main())
