"""Independent re-check of ``bearcert proofs --export DIR`` (issue #28 item 7).

Shares no code with the deciders: it reads the JSON files and re-verifies every certificate with
sympy polynomial arithmetic and python-flint balls only.

* ideal membership: N == sum_i q_i G_i exactly, and every G_i reduces to 0 modulo a Groebner basis
  of the relations that this module computes itself (so G generates no more than the relations);
* LDL^T: P M P^T == L D L^T exactly, L unit lower triangular, every D_k >= 0;
* PSD witness: x^T M x < 0 exactly;
* counterexamples: every value is exact text (a rational, or an Arb ball "[m +/- r]" whose
  interval excludes 0 when it is the claimed nonzero value), never a float.

Usage: ``python -m bearcert.proofs_check.recheck DIR`` (exit 0 when everything re-checks).
"""

from __future__ import annotations

import json
import sys
from fractions import Fraction
from pathlib import Path
from typing import Any

import sympy as sp


class RecheckError(Exception):
    """A certificate that does not re-verify (file, step and reason in the message)."""


def _poly(terms: list, gens: list[sp.Symbol]) -> sp.Poly:
    rep = {tuple(int(e) for e in m): sp.Rational(c) for c, m in terms}
    if not rep:
        return sp.Poly(0, *gens, domain="QQ")
    return sp.Poly.from_dict(rep, *gens, domain="QQ")


def check_ideal_membership(c: dict[str, Any]) -> None:
    gens = [sp.Symbol(f"g{k}") for k in range(len(c["gens"]))]  # names are irrelevant
    N = _poly(c["numerator"], gens)
    G = [_poly(g, gens) for g in c["basis"]]
    Q = [_poly(q, gens) for q in c["cofactors"]]
    R = [_poly(r, gens) for r in c["relations"]]
    if len(G) != len(Q):
        raise RecheckError("cofactor count differs from basis size")
    total = sp.Poly(0, *gens, domain="QQ")
    for q, g in zip(Q, G):
        total += q * g
    if (N - total).as_expr() != 0:
        raise RecheckError("numerator != sum of cofactors times basis")
    if G:
        if not R:
            raise RecheckError("a basis without relations")
        own = sp.groebner([r.as_expr() for r in R], *gens, order="grevlex", domain="QQ")
        for g in G:
            if not own.contains(g.as_expr()):
                raise RecheckError("a basis element is not in the ideal of the relations")


def check_ldl(c: dict[str, Any]) -> None:
    M = sp.Matrix([[sp.Rational(v) for v in row] for row in c["matrix"]])
    L = sp.Matrix([[sp.Rational(v) for v in row] for row in c["L"]])
    D = [sp.Rational(v) for v in c["D"]]
    order = [int(k) for k in c["order"]]
    n = M.rows
    if M != M.T or sorted(order) != list(range(n)):
        raise RecheckError("matrix not symmetric or order not a permutation")
    for i in range(n):
        if L[i, i] != 1 or any(L[i, j] != 0 for j in range(i + 1, n)):
            raise RecheckError("L is not unit lower triangular")
    if any(d < 0 for d in D):
        raise RecheckError("a negative pivot")
    if M.extract(order, order) != L * sp.diag(*D) * L.T:
        raise RecheckError("P M P^T != L D L^T")


def check_witness(c: dict[str, Any]) -> None:
    M = sp.Matrix([[sp.Rational(v) for v in row] for row in c["matrix"]])
    x = sp.Matrix([sp.Rational(v) for v in c["x"]])
    if not (x.T * M * x)[0] < 0:
        raise RecheckError("x^T M x is not negative")


def check_counterexample(cex: dict[str, Any]) -> None:
    from flint import arb

    for k, v in cex.items():
        if not isinstance(v, str):
            raise RecheckError(f"counterexample entry {k} is not exact text: {v!r}")
        if v.startswith("["):  # an Arb ball "[m +/- r]": a proven enclosure
            ball = arb(v)
            if k == "value" and ball.contains(0):
                raise RecheckError(f"the ball {v} does not exclude 0")
            continue
        if k == "shape_mismatch":
            continue
        if any(ch in v for ch in ".eE"):
            raise RecheckError(f"counterexample entry {k} = {v} is a decimal, not exact")
        try:
            Fraction(v)
        except ValueError:
            raise RecheckError(f"counterexample entry {k} = {v} is not a rational") from None


CHECKS = {
    "ideal-membership": check_ideal_membership,
    "ldl": check_ldl,
    "psd-witness": check_witness,
}


def check_certificate(c: dict[str, Any]) -> int:
    if c["kind"] == "identities":
        for e in c["entries"]:
            check_ideal_membership(e)
        return len(c["entries"])
    if c["kind"] not in CHECKS:
        raise RecheckError(f"unknown certificate kind {c['kind']!r}")
    CHECKS[c["kind"]](c)
    return 1


def recheck_dir(directory: str | Path) -> dict[str, int]:
    """Re-verify every exported file; raises :class:`RecheckError` at the first failure."""
    d = Path(directory)
    index = json.loads((d / "index.json").read_text())
    counts = {"claims": 0, "certificates": 0, "entries": 0, "counterexamples": 0}
    for item in index["claims"]:
        rec = json.loads((d / item["file"]).read_text())
        counts["claims"] += 1
        for st in rec["steps"]:
            where = f"{rec['id']} / {st['name']}"
            try:
                if "certificate" in st:
                    counts["entries"] += check_certificate(st["certificate"])
                    counts["certificates"] += 1
                if "counterexample" in st:
                    check_counterexample(st["counterexample"])
                    counts["counterexamples"] += 1
            except RecheckError as exc:
                raise RecheckError(f"{where}: {exc}") from None
    return counts


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m bearcert.proofs_check.recheck DIR", file=sys.stderr)
        return 2
    try:
        counts = recheck_dir(args[0])
    except (RecheckError, OSError, KeyError, ValueError) as exc:
        print(f"recheck FAILED: {exc}", file=sys.stderr)
        return 1
    print("recheck ok: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
