"""``bearcert proofs --export DIR``: per claim, the exact objects a checker needs (issue #28 item 7).

One JSON file per claim (``DIR/<claim id>.json``) and ``DIR/index.json``.  Per step: its status and
evidence and, where the kernel has one, a certificate made of exact numbers only (rationals as
``"p/q"`` text):

* ``identities``: per entry an ``ideal-membership`` record: the numerator N, the relations (unit
  vectors, sin^2 + cos^2 = 1, r^q = x), a Groebner basis G of them and cofactors q with
  N = sum_i q_i G_i; every polynomial as [[coefficient, exponents], ...] in ``gens``;
* ``ldl``: a rational symmetric matrix M, a symmetric pivot order, L unit lower triangular and D
  with P M P^T = L D L^T and D >= 0;
* ``psd-witness``: a rational matrix and x with x^T M x < 0 (a refutation);
* counterexamples as exact text (rationals, or Arb balls that exclude 0).

:mod:`.recheck` re-verifies these files with sympy / python-flint only.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from .registry import Result

EXPORT_VERSION = 1


def _cert(step: Any) -> dict[str, Any] | None:
    c = step.certificate
    return c() if callable(c) else c


def claim_record(r: Result) -> dict[str, Any]:
    o = r.outcome
    rec: dict[str, Any] = {"id": r.check.id, "status": o.status if o else "error", "steps": []}
    if o is None:
        return rec
    if o.counterexample:
        rec["counterexample"] = o.counterexample
    for st in o.steps:
        d: dict[str, Any] = {
            "name": st.name,
            "status": st.status,
            "evidence": st.evidence,
            "role": st.role,
        }
        cert = _cert(st)
        if cert is not None:
            d["certificate"] = cert
        if st.counterexample:
            d["counterexample"] = st.counterexample
        rec["steps"].append(d)
    return rec


def export_certificates(results: list[Result], directory: str | Path) -> dict[str, int]:
    """Write the certificates of ``results`` into ``directory``; returns counts for the index."""
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    counts = {"claims": 0, "steps": 0, "certificates": 0, "counterexamples": 0}
    index = []
    for r in results:
        rec = claim_record(r)
        counts["claims"] += 1
        counts["steps"] += len(rec["steps"])
        counts["certificates"] += sum("certificate" in s for s in rec["steps"])
        counts["counterexamples"] += sum("counterexample" in s for s in rec["steps"])
        name = f"{r.check.id}.json"
        (out / name).write_text(json.dumps(rec, indent=1, sort_keys=True) + "\n")
        index.append({"id": r.check.id, "file": name, "status": rec["status"]})
    doc = {"export_version": EXPORT_VERSION, "counts": counts, "claims": index}
    (out / "index.json").write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    return counts
