"""Issue #22 item 3: every listed weakening of the validated kernel makes a kernel test fail.

Each mutant (tests/mutation/mutants.py) is applied to a temporary copy of the package; its
``killers`` are run on the copy in a fresh interpreter (``-x``, with a timeout), and the mutant
counts as caught only if pytest exits 1 (a test failed; not a collection or usage error).  The
unmutated copy must pass every kernel test first (a mutant "caught" by a broken copy proves
nothing).  The mutants run two at a time (the machine's two cores), each once per session.
"""

from __future__ import annotations

import os
import re
from concurrent.futures import ThreadPoolExecutor

import pytest

from . import harness
from .mutants import KNOWN_SURVIVORS, MUTANTS, REDTEAM

KERNEL_TESTS = ["tests/test_validated_kernel.py", "tests/test_validated_kernel_region.py"]


def _test_files() -> dict[str, str]:
    out: dict[str, str] = {}
    for f in KERNEL_TESTS:
        path = harness.ROOT / f
        if path.exists():
            for name in re.findall(r"^def (test_\w+)\(", path.read_text(), flags=re.M):
                out[name] = f
    return out


def _workers() -> int:
    return max(1, min(2, os.cpu_count() or 1, int(os.environ.get("BEARCERT_MUTATION_WORKERS", 2))))


@pytest.fixture(scope="session")
def baseline():
    files = [f for f in KERNEL_TESTS if (harness.ROOT / f).exists()]
    return harness.run_baseline(files)


@pytest.fixture(scope="session")
def mutant_results(request, baseline) -> dict[str, harness.RunResult]:
    """Run every mutant selected in this session, in parallel, once."""
    wanted = {
        item.callspec.params["mutant"].name
        for item in request.session.items
        if hasattr(item, "callspec") and "mutant" in item.callspec.params
    }
    files = _test_files()
    todo = [m for m in MUTANTS if m.name in wanted]
    with ThreadPoolExecutor(max_workers=_workers()) as pool:
        futures = {m.name: pool.submit(harness.run_mutant, m, files) for m in todo}
        return {name: f.result() for name, f in futures.items()}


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


def test_unmutated_copy_passes_the_kernel_tests(baseline) -> None:
    result, where = baseline
    assert "bearcert-mut-baseline-" in where, f"the subprocess did not import the copy: {where}"
    assert not result.timed_out, "the unmutated kernel tests timed out"
    assert result.returncode == 0, result.output


@pytest.mark.parametrize("mutant", MUTANTS, ids=lambda m: m.name)
def test_mutant_is_caught(mutant: harness.Mutant, mutant_results, baseline) -> None:
    assert baseline[0].returncode == 0, "the unmutated copy fails: no mutant result is meaningful"
    r = mutant_results[mutant.name]
    assert not r.timed_out, f"{mutant.name}: the kernel tests timed out (inconclusive)"
    assert r.returncode == 1, (
        f"mutant {mutant.name} ({mutant.what}) survived {', '.join(mutant.killers)} "
        f"(pytest exit {r.returncode}):\n{r.output}"
    )
