"""#28 leftovers: the error equations and sums for general N_i and m_i (a generic neighbour index and
the kernel rule finite-sum), each with a mutant of its own formula that must not be proven."""

from __future__ import annotations

import sympy as sp
from bearcert.proofs_check.core import PROVEN, REFUTED, UNDECIDED


def _status(steps, prefix: str) -> str:
    (st,) = [s for s in steps if s.name.startswith(prefix)]
    return st.status


def test_cascade_b_for_symbolic_m_and_its_mutant() -> None:
    from bearcert.proofs_check.claims._symbols import kd
    from bearcert.proofs_check.claims.closedloop import cascade_b_steps

    good = cascade_b_steps()
    assert all(s.status == PROVEN for s in good)
    assert any(s.name.startswith("sum over N_i") and "finite-sum" in s.detail for s in good)
    # kd in place of kd m_i (the paper's A_i has kd m_i I): refuted at an exact point with m != 1
    bad = cascade_b_steps(m_coeff=kd)
    assert _status(bad, "x~_ij' = -A_i") == REFUTED
    cex = [s for s in bad if s.status == REFUTED][0].counterexample
    assert cex["m"] != "1" and "value" in cex


def test_estimator_error_for_any_neighbour_set() -> None:
    from bearcert.proofs_check.claims.theorem1 import estimator_error_steps

    steps = estimator_error_steps()
    assert [s.status for s in steps] == [PROVEN] * 3
    assert steps[1].evidence == "kernel rule" and "finite-sum" in steps[1].detail


def test_lagrange_by_induction_and_its_mutant() -> None:
    from bearcert.proofs_check.claims.theorem1 import lagrange_steps

    assert all(s.status == PROVEN for s in lagrange_steps())
    m = sp.Symbol("m", positive=True)
    bad = lagrange_steps(
        step_coeff=m + 1
    )  # the new agent's sum with (m + 1) |u|^2: no induction step
    assert _status(bad, "F(m+1) - F(m)") == REFUTED
    assert _status(bad, "Lagrange:") == UNDECIDED  # the rule no longer has its premises


def test_independent_lagrange_instance() -> None:
    """Lagrange's identity checked here at m = 5 with random integer vectors (independent of the claim)."""
    import random

    rng = random.Random(5)
    vs = [[rng.randint(-9, 9) for _ in range(3)] for _ in range(5)]
    tot = [sum(v[k] for v in vs) for k in range(3)]
    lhs = 5 * sum(x * x for v in vs for x in v) - sum(x * x for x in tot)
    rhs = sum(
        sum((a - b) ** 2 for a, b in zip(vs[j], vs[l])) for j in range(5) for l in range(j + 1, 5)
    )
    assert lhs == rhs
