"""The registry of named checks: one per claim of the paper.

This module imports none of the claims: each claim module (``proofs_check/claims/*.py``)
registers its checks with :func:`claim` when it is imported, and :mod:`.runner` imports them
explicitly.  Importing the registry alone registers nothing.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .core import Outcome


@dataclass(frozen=True)
class Check:
    """One claim: where it is in the paper, what it says, how it is checked."""

    id: str
    paper_ref: str
    statement: str
    formula: str
    method: str  # "symbolic identity" | "symbolic inequality" | "numeric" | "exact arithmetic"
    assumptions: str
    run: Callable[[], Outcome]


@dataclass(frozen=True)
class Result:
    check: Check
    outcome: Outcome | None
    error: str | None
    seconds: float

    def as_dict(self) -> dict:
        c, o = self.check, self.outcome
        out: dict[str, Any] = {
            "id": c.id,
            "paper_ref": c.paper_ref,
            "statement": c.statement,
            "formula": c.formula,
            "method": c.method,
            "assumptions": c.assumptions,
            "status": o.status if o else "error",
            "summary": o.summary if o else "error",
            "detail": o.detail if o else self.error,
            "seconds": round(self.seconds, 3),
        }
        if o is not None and o.counterexample is not None:
            out["counterexample"] = o.counterexample
        if o is not None and o.correction is not None:
            out["correction"] = o.correction
            out["correction_status"] = o.correction_status
        if o is not None and o.data:
            out["data"] = o.data
        if o is not None:
            out["steps"] = [st.as_dict() for st in o.steps]
        return out


REGISTRY: dict[str, Check] = {}


def claim(
    id: str, paper_ref: str, statement: str, formula: str, method: str, assumptions: str = ""
):
    """Decorator that registers a check function under ``id``."""

    def wrap(fn: Callable[[], Outcome]) -> Callable[[], Outcome]:
        if id in REGISTRY:
            raise ValueError(f"duplicate check id {id}")
        REGISTRY[id] = Check(id, paper_ref, statement, formula, method, assumptions, fn)
        return fn

    return wrap


# outcomes computed in this process, shared between the runner and the claims that cite other
# claims (steps.cites): each claim runs once per process.  Never filled while a test mutation
# (core.mutation) is active: a cited claim is then run with the mutation suspended.
_OUTCOMES: dict[str, Outcome] = {}
# the ids whose memo entry was read from the user cache (proofs_check/cache.py): good for a
# citing claim's status, but it carries no certificate objects, so a run that needs them
# (``proofs --export``, any run without the cache) checks the claim again
_FROM_CACHE: set[str] = set()


def remember(cid: str, outcome: Outcome, *, from_cache: bool = False) -> None:
    """Record the outcome of claim ``cid`` computed (or, ``from_cache``, read from the cache) by
    the runner."""
    _OUTCOMES[cid] = outcome
    if from_cache:
        _FROM_CACHE.add(cid)
    else:
        _FROM_CACHE.discard(cid)


def fresh_outcome(cid: str) -> Outcome | None:
    """The memo entry of ``cid`` when it was computed in this process (not read from the cache)."""
    return None if cid in _FROM_CACHE else _OUTCOMES.get(cid)


def outcome_of(cid: str) -> Outcome:
    """The outcome of registered claim ``cid``: from this process's memo, else run it (unmutated)."""
    from .core import _Mutation

    if cid in _OUTCOMES:
        return _OUTCOMES[cid]
    if cid not in REGISTRY:
        raise KeyError(f"unknown claim id {cid!r}")
    saved = _Mutation.target
    _Mutation.target = None
    try:
        out = REGISTRY[cid].run()
    finally:
        _Mutation.target = saved
    _OUTCOMES[cid] = out
    return out


def run_checks(
    only: list[str] | None = None,
    progress: Callable[[str], None] | None = None,
    *,
    cache: bool = False,
) -> list[Result]:
    """Run the registered checks (all claim modules are loaded by :mod:`.runner`).

    Kept here for callers of ``registry.run_checks``; the implementation is
    :func:`.runner.run_checks`."""
    from .runner import run_checks as _run

    return _run(only, progress, cache=cache)
