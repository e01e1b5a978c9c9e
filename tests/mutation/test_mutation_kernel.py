"""Issue #22 item 3: every listed weakening of the validated kernel makes a kernel test fail.

Each mutant (tests/mutation/mutants.py) is applied to its own temporary copy of the package and
its ``killers`` are run on that copy (``pytest -x``, with a timeout) in a forked child of one
pre-loaded interpreter (forkrun.py).  A mutant counts as caught only if pytest exits 1 (a test
failed or errored; not a usage or collection error) and every bearcert module the run imported
came from its copy.  The unmutated copy must pass every kernel test in the same way (a mutant
"caught" by a broken copy proves nothing).  Two runs at a time (the machine's two cores;
BEARCERT_MUTATION_WORKERS=1 for one), each once per session.  ``python -m
tests.mutation.harness [-v] [--all]`` prints the test that catches each mutant.
"""

from __future__ import annotations

import os
import re

import pytest

from . import harness
from .mutants import KNOWN_SURVIVORS, MUTANTS, REDTEAM

KERNEL_TESTS = [
    "tests/test_validated_kernel.py",
    "tests/test_validated_kernel_region.py",
    "tests/test_validated_kernel_compose.py",
    "tests/test_validated_block_kernel.py",
    "tests/test_validated_kernel_peakgain.py",
]


def _test_files() -> dict[str, str]:
    out: dict[str, str] = {}
    for f in KERNEL_TESTS:
        text = (harness.ROOT / f).read_text()
        for name in re.findall(r"^def (test_\w+)\(", text, flags=re.M):
            out[name] = f
    return out


def _workers() -> int:
    return max(1, min(2, os.cpu_count() or 1, int(os.environ.get("BEARCERT_MUTATION_WORKERS", 2))))


@pytest.fixture(scope="session")
def runs(request) -> dict[str, harness.RunResult]:
    """The unmutated copy and every mutant selected in this session, each run once, two at a
    time, in forked children of one pre-loaded interpreter."""
    wanted = {
        item.callspec.params["mutant"].name
        for item in request.session.items
        if hasattr(item, "callspec") and "mutant" in item.callspec.params
    }
    todo = [m for m in MUTANTS if m.name in wanted]
    return harness.run_all(todo, _test_files(), KERNEL_TESTS, _workers())


def test_the_list_is_well_formed() -> None:
    names = [m.name for m in MUTANTS]
    assert len(set(names)) == len(names), "duplicate mutant names"
    assert set(REDTEAM) <= set(names), set(REDTEAM) - set(names)
    files = _test_files()
    for m in MUTANTS:
        assert m.killers, m.name
        missing = [k for k in m.killers if k not in files]
        assert not missing, f"mutant {m.name}: no kernel test named {missing}"
        assert m.old != m.new


def test_every_snippet_is_found_exactly_once() -> None:
    for m in MUTANTS + [m for m, _why in KNOWN_SURVIVORS]:
        src = (harness.PACKAGE / m.file).read_text()
        n = src.count(m.old)
        if n != 1:
            raise harness.SnippetError(
                f"mutant {m.name!r}: snippet found {n} times in analysis/{m.file}"
            )


def test_unmutated_copy_passes_the_kernel_tests(runs) -> None:
    result = runs[harness.BASELINE]
    assert harness.from_copy(result), f"not imported from the copy: {result.where}"
    assert not result.timed_out, "the unmutated kernel tests timed out"
    assert result.returncode == 0, result.output


@pytest.mark.parametrize("mutant", MUTANTS, ids=lambda m: m.name)
def test_mutant_is_caught(mutant: harness.Mutant, runs) -> None:
    assert runs[harness.BASELINE].returncode == 0, "the unmutated copy fails: no verdict"
    r = runs[mutant.name]
    if r.returncode == -2:
        raise harness.SnippetError(r.output)
    assert not r.timed_out, f"{mutant.name}: the kernel tests timed out (inconclusive)"
    assert harness.from_copy(r), f"{mutant.name}: not imported from its copy: {r.where}"
    assert r.returncode == 1, (
        f"mutant {mutant.name} ({mutant.what}) survived {', '.join(mutant.killers)} "
        f"(pytest exit {r.returncode}):\n{r.output}"
    )
