"""Collect the claim modules (explicitly, by paper section) and run their checks."""

from __future__ import annotations

import importlib
import multiprocessing
import os
import re
import time
import traceback
from collections.abc import Callable

from .core import Outcome
from .registry import REGISTRY, Result, fresh_outcome, remember

# one module per part of the paper, in the paper's order
CLAIM_MODULES = (
    "preliminaries",  # Section 2: projections, Lemma 1, the Remark on similarity motions
    "theorem1",  # Theorem 1: the estimator
    "closedloop",  # Section 4: error equations, Lyapunov identity
    "gains",  # the gain conditions
    "lemma2",
    "lemmaA1",
    "lemmaA2",
    "appendix",  # Lemmas A1, A2 as printed, once their proofs are corrected (issue #28)
    "thm3",
    "pe",
    "cascade",  # Theorem 2 / Lemma 3 / Proposition: the cascade step
    "section5",
    "rotating",  # rotating-frame equations used by the validated route (issue #12)
    "validated",
    "compositional",  # the compositional validated route (issue #24)
    "breathing",  # time-varying scale in the validated route (issue #25 item 1)
    "composed",  # composed conclusions: Theorem 3, Lemma 2's per-edge bound, the Corollary (issue #28)
)


def load_claims() -> dict:
    """Import every claim module (each registers its checks); returns the registry."""
    for name in CLAIM_MODULES:
        importlib.import_module(f"{__package__}.claims.{name}")
    return REGISTRY


# claims that cite other claims (steps.cites): run in the parent process, after the others, so
# that they read the cited outcomes from the in-process memo (a worker would recompute every cited
# claim).  Found from the source: the claim's module must mention cites(, and the claim's function
# (or a function it calls, followed through the claim modules) must; a claim that is missed only
# runs in a worker and computes its cited claims there (slower, same outcome)
def _cites_others(module: str) -> bool:
    import sys

    path = getattr(sys.modules.get(module), "__file__", None)
    if not path:
        return False
    with open(path, encoding="utf-8") as fh:
        return "cites(" in fh.read()


def _claim_cites(fn, seen: set | None = None) -> bool:
    import inspect
    import types

    seen = set() if seen is None else seen
    if fn in seen:
        return False
    seen.add(fn)
    try:
        if "cites(" in inspect.getsource(fn):
            return True
    except (OSError, TypeError):
        return True  # no source: assume it cites (the parent is always correct)
    for name in fn.__code__.co_names:
        g = fn.__globals__.get(name)
        if (
            isinstance(g, types.FunctionType)
            and g.__module__.startswith(__package__ + ".claims")
            and _claim_cites(g, seen)
        ):
            return True
    return False


_CITES = re.compile(r'cites\(\s*(?:"[^"]*"|\w+)\s*,\s*"([\w.]+)"')


def _cited_ids(fn, seen: set | None = None) -> set[str]:
    """The claim ids that ``fn`` (or a function it calls, through the claim modules) cites."""
    import inspect
    import types

    seen = set() if seen is None else seen
    if fn in seen:
        return set()
    seen.add(fn)
    try:
        out = set(_CITES.findall(inspect.getsource(fn)))
    except (OSError, TypeError):
        return set()
    for name in fn.__code__.co_names:
        g = fn.__globals__.get(name)
        if isinstance(g, types.FunctionType) and g.__module__.startswith(__package__ + ".claims"):
            out |= _cited_ids(g, seen)
    return out


# the slowest claims of a cold run (scheduling only: they are started first)
_SLOWEST = (
    "breathing.error_equations",
    "thm3.numeric_sanity",
    "pe.rotation_average",
    "lemmaA2.hypothesis",
    "rotating.error_equations",
    "rotating.linear_form",
    "section5.relaxed_rigid",
)


def _jobs(n_todo: int) -> int:
    """Worker processes for ``n_todo`` claims: BEARCERT_PROOFS_JOBS if set, else 2 when there are
    two or more CPUs and enough claims to pay for the fork (issue #27); 1 means in-process."""
    env = os.environ.get("BEARCERT_PROOFS_JOBS", "").strip()
    if env.isdigit() and int(env) >= 1:
        return int(env)
    if n_todo < 8 or "fork" not in multiprocessing.get_all_start_methods():
        return 1
    return 2 if (os.cpu_count() or 1) >= 2 else 1


def _run_one(cid: str) -> tuple[str, Outcome | None, str | None, float]:
    check = REGISTRY[cid]
    t0 = time.perf_counter()
    try:
        outcome, error = fresh_outcome(cid) or check.run(), None
    except Exception as exc:  # a check that crashes is reported, never hidden
        outcome, error = (
            None,
            f"{type(exc).__name__}: {exc} ({traceback.format_exc(limit=1).splitlines()[-1]})",
        )
    return cid, outcome, error, time.perf_counter() - t0


def run_checks(
    only: list[str] | None = None,
    progress: Callable[[str], None] | None = None,
    *,
    cache: bool = False,
    jobs: int | None = None,
) -> list[Result]:
    """Run every registered check (or those in ``only``), in registration order.

    ``cache``: read and store results in the user cache (:mod:`.cache`; never when the environment
    sets BEARCERT_NO_CACHE); a result read from it is a :class:`.cache.CachedResult`.
    ``jobs``: worker processes for the claims not in the cache (default :func:`_jobs`); claims
    that cite other claims run last, in this process.  Results come back in registration order."""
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
    done: dict[str, Result] = {}
    todo: list[str] = []
    for cid in ids:
        hit = store.get(REGISTRY[cid]) if store is not None else None
        if hit is not None:
            done[cid] = hit
            if hit.outcome is not None:
                remember(cid, hit.outcome, from_cache=True)
        else:
            todo.append(cid)
    citing_mods = {m: _cites_others(m) for m in {REGISTRY[c].run.__module__ for c in todo}}
    citing = [
        c for c in todo if citing_mods[REGISTRY[c].run.__module__] and _claim_cites(REGISTRY[c].run)
    ]
    plain = [c for c in todo if c not in citing]
    n = _jobs(len(plain)) if jobs is None else max(1, jobs)

    def record(item: tuple[str, Outcome | None, str | None, float]) -> None:
        cid, outcome, error, seconds = item
        done[cid] = Result(REGISTRY[cid], outcome, error, seconds)
        if outcome is not None:
            remember(cid, outcome)
            if store is not None:
                store.put(REGISTRY[cid], outcome, seconds)

    def batch(cids: list[str]) -> None:
        """Run ``cids`` (independent of each other): in a pool forked now when n > 1 (the workers
        inherit the registry and every outcome recorded so far), else here; results recorded."""
        if n > 1 and len(cids) > 1:
            ctx = multiprocessing.get_context("fork")
            with ctx.Pool(min(n, len(cids))) as pool:
                for item in pool.imap_unordered(_run_one, cids):
                    if progress:
                        progress(item[0])
                    record(item)
            return
        for cid in cids:
            if progress:
                progress(cid)
            record(_run_one(cid))

    first = [c for c in _SLOWEST if c in plain]  # the long ones first: no idle tail
    batch(first + [c for c in plain if c not in first])
    # the citing claims by levels: a level cites only claims already recorded
    deps = {c: _cited_ids(REGISTRY[c].run) & set(citing) for c in citing}
    remaining = list(citing)
    while remaining:
        ready = [c for c in remaining if not deps[c] & set(remaining)] or remaining[:1]
        batch(ready)
        remaining = [c for c in remaining if c not in ready]
    return [done[cid] for cid in ids]
