"""A mutant per claim (#28 item 8): perturb the claim's target formula, the claim must not be proven.

The kernel's test hook ``core.mutation(k)`` adds s/7 (s a free symbol of the formula) to the first
expression of the k-th identity a claim decides.  For every claim the mutant must come out refuted,
or undecided with a reason, never proven; for an erratum the mutant of its correction must make the
correction unproven.  Claims that are numeric or open by design are never proven, so they have
nothing a mutant could turn into a false proof (listed, and checked to stay unproven)."""

from __future__ import annotations

from fractions import Fraction

import pytest
from bearcert.proofs_check.core import ARGUED, PROVEN, REFUTED, UNDECIDED, mutation
from bearcert.proofs_check.runner import load_claims

REGISTRY = load_claims()
NEVER_PROVEN = {"cascade.hypothesis_H", "thm3.numeric_sanity", "section5.rate_order"}
NO_IDENTITY = {"section5.gains", "section5.relaxed_rigid"}  # exact arithmetic: mutants below
ERRATA = {"lemma2.gamma2", "lemmaA1.gamma", "lemmaA2.factorisations", "lemmaA2.hypothesis"}
# claims that are prose from end to end (no formula to perturb): they must say so
PROSE_ONLY = {"compositional.invariance"}
ORDINARY = sorted(set(REGISTRY) - NEVER_PROVEN - NO_IDENTITY - ERRATA - PROSE_ONLY)


@pytest.mark.parametrize("cid", sorted(PROSE_ONLY))
def test_a_prose_only_claim_is_labelled_argued(cid: str) -> None:
    out = REGISTRY[cid].run()
    assert out.status == ARGUED
    assert out.steps and all("textbook fact" in s.detail for s in out.steps)


@pytest.mark.parametrize("cid", ORDINARY)
def test_mutant_of_the_target_formula_is_caught(cid: str) -> None:
    with mutation(0) as m:
        out = REGISTRY[cid].run()
    assert m.hit, f"{cid}: no identity was decided, the mutant changed nothing"
    assert out.status not in (PROVEN, ARGUED), (cid, m.hit, out.summary)
    assert out.status in (REFUTED, UNDECIDED)
    bad = [s for s in out.steps if s.status in (REFUTED, UNDECIDED)]
    assert bad and all(s.detail for s in bad)  # refuted with its point, or undecided with a reason
    if out.status == REFUTED:
        assert out.counterexample and all(isinstance(v, str) for v in out.counterexample.values())


@pytest.mark.parametrize("cid", sorted(ERRATA))
def test_mutant_of_an_erratum_correction_is_caught(cid: str) -> None:
    base = REGISTRY[cid].run()
    assert base.status == REFUTED and base.correction_status in (PROVEN, ARGUED)
    for k in range(12):
        with mutation(k) as m:
            out = REGISTRY[cid].run()
        assert out.status == REFUTED, (cid, k)  # a mutant never turns an erratum into a proof
        if m.hit and out.correction_status not in (PROVEN, ARGUED):
            return
    pytest.fail(f"{cid}: no mutant of the correction was caught")


def test_section5_gains_mutant() -> None:
    from bearcert.proofs_check.claims.section5 import gains_outcome

    assert gains_outcome(Fraction(3), Fraction(10), 1).status == PROVEN
    # kp = 4 > 4 - 4/kd^2 = 3.96: the paper's gain condition fails, the claim must be refuted
    out = gains_outcome(Fraction(4), Fraction(10), 1)
    assert out.status == REFUTED and out.counterexample["kp"] == "4"
    assert gains_outcome(Fraction(3), Fraction(1, 2), 1).status == REFUTED  # kd < 1/m


@pytest.mark.parametrize("cid", sorted(NEVER_PROVEN))
def test_by_design_unproven_claims_stay_unproven_under_mutation(cid: str) -> None:
    with mutation(0):
        out = REGISTRY[cid].run()
    assert out.status not in (PROVEN, ARGUED), cid


def test_section5_relaxed_rigid_mutant() -> None:
    import sympy as sp
    from bearcert.proofs_check.claims.section5 import relaxed_rigid_outcome

    assert relaxed_rigid_outcome().status == PROVEN
    assert relaxed_rigid_outcome(sp.Rational(3, 5)).status == REFUTED  # above the level 1/2
    assert relaxed_rigid_outcome(sp.Rational(2, 5)).status == UNDECIDED  # valid, but not exact
