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
ERRATA = {
    "lemma2.gamma2",
    "lemmaA1.gamma",
    "lemmaA1.as_printed",
    "lemmaA2.factorisations",
    "lemmaA2.hypothesis",
}
# claims that are prose from end to end (no formula to perturb): they must say so
PROSE_ONLY = {"compositional.invariance", "compositional.peak_gain_entry"}
# claims whose own steps are citations of other claims and sign inference (mutants below)
CITING_ONLY = {"corollary.relaxed_rigid"}
ORDINARY = sorted(set(REGISTRY) - NEVER_PROVEN - NO_IDENTITY - ERRATA - PROSE_ONLY - CITING_ONLY)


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


# ---- #28 leftovers: a mutant per new machine check (a wrong formula is refuted or not proven)
def _caught(steps) -> bool:
    return any(st.status in (REFUTED, UNDECIDED) for st in steps) and all(
        st.status != REFUTED or st.counterexample for st in steps
    )


def test_comparison_mutant_wrong_sign_of_the_slack() -> None:
    from bearcert.proofs_check.claims.compositional import comparison_steps

    assert all(st.status == PROVEN for st in comparison_steps())
    bad = comparison_steps(slack_sign=-1)  # D+ beta >= ... instead of <=: no comparison
    assert _caught(bad)
    names = {st.name: st.status for st in bad}
    assert names["scalar comparison lemma: beta <= w on [0, T)"] == UNDECIDED  # the rule sees it
    assert names["D+ v = -e^{lambda tau} s <= 0"] == UNDECIDED


@pytest.mark.parametrize("scale", [2, Fraction(1, 2)])
def test_peak_mutant_wrong_maximiser(scale) -> None:
    import sympy as sp
    from bearcert.proofs_check.claims.compositional import peak_steps

    assert all(st.status == PROVEN for st in peak_steps())
    bad = peak_steps(xstar_scale=sp.Rational(scale))
    assert _caught(bad)
    rule_step = [st for st in bad if st.name.startswith("the maximum over")][0]
    assert rule_step.status == UNDECIDED  # the monotonicity rule no longer has its premises
    sides = {st.name.split(":")[0]: st.status for st in bad if st.name.startswith("f' ")}
    # x* too large: f' >= 0 on (0, x*] fails; too small: f' <= 0 on [x*, oo) fails
    assert UNDECIDED in sides.values()


def test_cap_young_mutant_wrong_cross_term() -> None:
    from bearcert.proofs_check.claims.compositional import cap_young_steps

    assert all(st.status == PROVEN for st in cap_young_steps())
    bad = cap_young_steps(cross=3)
    assert bad[0].status == REFUTED and bad[0].counterexample


def test_coupling_mutant_wrong_weight() -> None:
    import sympy as sp
    from bearcert.proofs_check.claims.compositional import coupling_steps

    kp, kd, a = sp.symbols("kp kd a", positive=True)
    assert all(st.status == PROVEN for st in coupling_steps())
    bad = coupling_steps(weight=kp**2 / a + kd**2 / 2)  # too small a constant
    assert bad[0].status == REFUTED and "value" in bad[0].counterexample


def test_composed_glue_mutants() -> None:
    import sympy as sp
    from bearcert.proofs_check.claims._symbols import kd, kp
    from bearcert.proofs_check.claims.composed import (
        conclusion_steps,
        corollary_steps,
        lemma2_steps,
    )
    from bearcert.proofs_check.claims.thm3 import rho

    assert all(st.status == PROVEN for st in conclusion_steps())
    assert conclusion_steps(one_minus=rho / (1 + rho))[0].status == REFUTED
    assert all(st.status == PROVEN for st in lemma2_steps())
    # the printed (uncorrected) gamma_2 factor of Lemma 2 in place of lambda_M: refuted
    printed = kp * (kd - kp * kd**2 / 4 - 1) / (kd * (kp + kd - 1))
    bad = lemma2_steps(lam_m=printed)
    assert bad[0].status == REFUTED and bad[1].status == UNDECIDED  # and its sign is not > 0
    assert lemma2_steps(ratio=(kd + 1) / kd)[2].status == REFUTED
    assert all(st.status == PROVEN for st in corollary_steps())
    assert corollary_steps(scale_positive=False)[1].status == UNDECIDED
    _ = sp


def test_cites_inherits_the_cited_status(monkeypatch) -> None:
    from bearcert.proofs_check import registry
    from bearcert.proofs_check.core import EV_ARGUMENT, EV_CLAIM, Outcome, Step
    from bearcert.proofs_check.steps import cites

    assert cites("H", "cascade.hypothesis_H").status == UNDECIDED
    argued = cites("first exit", "validated.first_exit")
    assert (
        argued.evidence == EV_ARGUMENT and "intermediate value theorem" in argued.detail
    )  # prose inherited
    assert cites("Theorem 1", "thm1.convergence").evidence == EV_CLAIM  # machine-checked since #28
    assert cites("one window", "thm3.sigma").evidence == EV_CLAIM  # machine-checked: no prose
    # a cited claim that comes out refuted (no correction) refutes the citing claim, with its point
    fake = Outcome(
        REFUTED, "mutant", {"x": "1"}, steps=(Step("s", REFUTED, EV_CLAIM, "d", {"x": "1"}),)
    )
    monkeypatch.setitem(registry._OUTCOMES, "thm3.rate", fake)
    out = REGISTRY["thm3.conclusion"].run()
    assert out.status == REFUTED and out.counterexample == {"x": "1"}


@pytest.mark.parametrize("tight", [False, True])
def test_window_estimate_mutants(tight: bool) -> None:
    """Theorem 3's window estimate: a wrong weight breaks the exact linear certificate (refuted),
    the untightened Schwarz bound cannot give the T^2/2 factor, and the combination is exact."""
    import sympy as sp
    from bearcert.proofs_check.claims.thm3 import T, c_, gam, lamS, rho, window_steps

    good = window_steps(tight=tight)
    assert all(st.status == PROVEN for st in good)
    combo = [st for st in good if st.name.startswith("(1 + b) D - k X")][0]
    w6 = gam * rho * lamS * c_ * (1 if tight else T)
    bad = window_steps(tight=tight, weights={6: w6 / 2})
    bc = [st for st in bad if st.name.startswith("(1 + b) D - k X")][0]
    assert combo.status == PROVEN and bc.status == REFUTED and bc.counterexample
    neg = window_steps(tight=tight, weights={3: -gam * rho})  # a negative weight: no inequality
    assert [st for st in neg if st.name == "every weight w_i > 0"][0].status != PROVEN
    _ = sp


def test_a_rule_on_an_undecided_premise_is_undecided() -> None:
    from bearcert.proofs_check.core import EV_SIGN, Step
    from bearcert.proofs_check.steps import given, rule

    open_ = Step("p", UNDECIDED, EV_SIGN, "sign not inferred")
    assert rule("r", "cauchy-schwarz-integral", [open_], "x").status == UNDECIDED
    assert (
        rule("r", ("fundamental-theorem", "integral-monotone"), [given("h", "H")], "x").status
        == PROVEN
    )
    with pytest.raises(ValueError):
        rule("r", ("fundamental-theorem", "no-such-rule"), [given("h", "H")], "x")


def test_hypotheses_alone_prove_nothing() -> None:
    import sympy as sp
    from bearcert.proofs_check.core import combine
    from bearcert.proofs_check.steps import given

    assert combine([given("h", "H")])[0] == UNDECIDED
    # a textbook fact applied to the claim's own hypotheses, and nothing machine-checked: not a proof
    from bearcert.proofs_check.steps import identity, rule

    h = given("h", "H")
    r = rule("r", "fundamental-theorem", [h], "x")
    assert r.status == PROVEN and combine([h, r])[0] == UNDECIDED
    assert combine([h, r, identity("0 = 0", sp.Integer(0))])[0] == PROVEN


def test_theorem1_and_cascade_glue_mutants() -> None:
    """thm1.convergence's condition-2 certificate with too small a c, and prop.cascade_tight's envelope
    with too small a constant, are refuted (exact points), not proven."""
    import sympy as sp
    from bearcert.proofs_check.claims.cascade import cascade_tight_steps
    from bearcert.proofs_check.claims.theorem1 import bound_steps

    assert all(st.status == PROVEN for st in bound_steps())
    k = sp.Symbol("k_max", positive=True)
    bad = [
        st for st in bound_steps(c_value=k**2 / 2) if st.status != PROVEN
    ]  # m dropped from c = m k^2/2
    assert [st.status for st in bad] == [REFUTED] and bad[0].counterexample
    assert all(st.status == PROVEN for st in cascade_tight_steps())
    k_, X0 = sp.symbols("k X0", positive=True)
    bad = [
        st for st in cascade_tight_steps(constant=k_ * X0) if st.status != PROVEN
    ]  # the input term dropped
    assert [st.status for st in bad] == [REFUTED] and bad[0].counterexample


def test_theorem1_cascade_glue_mutant() -> None:
    """thm1.cascade's rate: claiming the full min(b_i, r) (or more) instead of 0.99 min(b_i, r) for the
    tie case is not proven."""
    import sympy as sp
    from bearcert.proofs_check.claims.theorem1 import cascade_steps

    assert all(st.status == PROVEN for st in cascade_steps())
    a = sp.Symbol("a", positive=True)
    assert cascade_steps(tie_rate=a)[-1].status == UNDECIDED
    assert cascade_steps(tie_rate=2 * a)[-1].status == UNDECIDED
