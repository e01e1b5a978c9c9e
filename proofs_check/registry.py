"""The registry of named checks: one per claim of the paper."""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable
from dataclasses import dataclass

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
        out = {
            "id": c.id,
            "paper_ref": c.paper_ref,
            "statement": c.statement,
            "formula": c.formula,
            "method": c.method,
            "assumptions": c.assumptions,
            "status": o.status if o else "error",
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


def run_checks(
    only: list[str] | None = None, progress: Callable[[str], None] | None = None
) -> list[Result]:
    from . import claims  # noqa: F401  (registers the checks)

    ids = list(REGISTRY)
    if only:
        unknown = [i for i in only if i not in REGISTRY]
        if unknown:
            from analysis.errors import SpecError

            raise SpecError(
                "--only", f"unknown check id(s) {', '.join(unknown)}; known: {', '.join(ids)}"
            )
        ids = [i for i in ids if i in only]
    results = []
    for cid in ids:
        check = REGISTRY[cid]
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
    return results
