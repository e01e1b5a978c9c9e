"""Collect the claim modules (explicitly, by paper section) and run their checks."""

from __future__ import annotations

import importlib
import time
import traceback
from collections.abc import Callable

from .registry import REGISTRY, Result

# one module per part of the paper, in the paper's order
CLAIM_MODULES = (
    "preliminaries",  # Section 2: projections, Lemma 1, the Remark on similarity motions
    "theorem1",  # Theorem 1: the estimator
    "closedloop",  # Section 4: error equations, Lyapunov identity
    "gains",  # the gain conditions
    "lemma2",
    "lemmaA1",
    "lemmaA2",
    "thm3",
    "pe",
    "cascade",  # Theorem 2 / Lemma 3 / Proposition: the cascade step
    "section5",
    "rotating",  # rotating-frame equations used by the validated route (issue #12)
    "validated",
    "compositional",  # the compositional validated route (issue #24)
    "breathing",  # time-varying scale in the validated route (issue #25 item 1)
)


def load_claims() -> dict:
    """Import every claim module (each registers its checks); returns the registry."""
    for name in CLAIM_MODULES:
        importlib.import_module(f"{__package__}.claims.{name}")
    return REGISTRY


def run_checks(
    only: list[str] | None = None,
    progress: Callable[[str], None] | None = None,
    *,
    cache: bool = False,
) -> list[Result]:
    """Run every registered check (or those in ``only``), in registration order.

    ``cache``: read and store results in the user cache (:mod:`.cache`; never when the environment
    sets BEARCERT_NO_CACHE); a result read from it is a :class:`.cache.CachedResult`."""
    load_claims()
    store = None
    if cache:
        from .cache import ProofCache, disabled_by_env

        store = None if disabled_by_env() else ProofCache()
    ids = list(REGISTRY)
    if only:
        unknown = [i for i in only if i not in REGISTRY]
        if unknown:
            from ..errors import SpecError

            raise SpecError(
                "--only", f"unknown check id(s) {', '.join(unknown)}; known: {', '.join(ids)}"
            )
        ids = [i for i in ids if i in only]
    results: list[Result] = []
    for cid in ids:
        check = REGISTRY[cid]
        hit = store.get(check) if store is not None else None
        if hit is not None:
            results.append(hit)
            continue
        if progress:
            progress(cid)
        t0 = time.perf_counter()
        try:
            outcome, error = check.run(), None
        except Exception as exc:  # a check that crashes is reported, never hidden
            outcome, error = (
                None,
                f"{type(exc).__name__}: {exc} ({traceback.format_exc(limit=1).splitlines()[-1]})",
            )
        results.append(Result(check, outcome, error, time.perf_counter() - t0))
        if store is not None and outcome is not None:
            store.put(check, outcome, results[-1].seconds)
    return results
