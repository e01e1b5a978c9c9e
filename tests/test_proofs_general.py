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


def test_multi_neighbor_for_symbolic_m_and_its_mutant() -> None:
    from bearcert.proofs_check.claims.lemmaA1 import multi_neighbor_steps

    good = multi_neighbor_steps()
    assert all(s.status == PROVEN for s in good)
    m = sp.Symbol("m", positive=True)
    bad = multi_neighbor_steps(
        d_coeff=m
    )  # D = blkdiag(0, m I): the (2,2) block of Sigma_i forgotten
    assert _status(bad, "D = sum_j") == REFUTED
    assert _status(bad, "x^T Q_i x >= l x^T Sigma_i x") == UNDECIDED


def test_lemmaA2_factorisations_for_symbolic_m() -> None:
    from bearcert.proofs_check.claims.lemmaA2 import generic_congruence_steps, kdk_steps

    assert all(s.status == PROVEN for s in generic_congruence_steps() + kdk_steps())
    l = sp.Symbol("l", real=True)
    assert all(s.status == PROVEN for s in generic_congruence_steps(l, role="correction"))


def test_independent_lemmaA2_identities_at_m_4() -> None:
    """A^T A = K D K and A^T A != H D H at m = 4 random bearings, numpy only (independent of the claims)."""
    import numpy as np

    rng = np.random.default_rng(11)
    ys = [v / np.linalg.norm(v) for v in rng.normal(size=(4, 3))]
    S = sum(np.eye(3) - np.outer(y, y) for y in ys)
    c4, c5 = 1.3, 0.7
    Z, I = np.zeros((3, 3)), np.eye(3)
    A = np.block([[Z, -I], [c4 * S, c5 * I]])
    D = np.block([[c4**2 * I, c4 * c5 * I], [c4 * c5 * I, (c5**2 + 1) * I]])
    K, H = np.block([[S, Z], [Z, I]]), np.block([[S, Z], [Z, 4 * I]])
    assert np.allclose(A.T @ A, K @ D @ K)
    assert np.abs(A.T @ A - H @ D @ H).max() > 1


def test_numpy_expm_of_numeric_sanity_against_scipy() -> None:
    import numpy as np
    from bearcert.proofs_check.claims.thm3 import _expm
    from scipy.linalg import expm

    rng = np.random.default_rng(0)
    for scale in (0.1, 1.0, 8.0):
        A = rng.normal(size=(6, 6)) * scale
        ref = expm(A)
        assert np.abs(_expm(A) - ref).max() <= 1e-11 * np.abs(ref).max()


def test_runner_levels_of_citing_claims_agree_with_one_process() -> None:
    """The citing claims run by levels in forked pools: same outcomes as in one process."""
    from bearcert.proofs_check import registry
    from bearcert.proofs_check.runner import _cited_ids, load_claims, run_checks

    reg = load_claims()
    assert {"thm3.conclusion", "thm3.lambda_sigma"} <= _cited_ids(reg["thm1.convergence"].run)
    ids = ["thm3.young", "thm3.sigma", "thm3.rate", "thm3.lambda_sigma", "thm3.conclusion"]
    ids += [
        "thm1.convergence",
        "lemmaA1.statement",
        "lemmaA1.as_printed",
        "remark.similarity_bearings",
    ]
    saved = dict(registry._OUTCOMES)
    try:
        registry._OUTCOMES.clear()
        par = {r.check.id: r.outcome.status for r in run_checks(ids, jobs=2)}
        registry._OUTCOMES.clear()
        one = {r.check.id: r.outcome.status for r in run_checks(ids, jobs=1)}
    finally:
        registry._OUTCOMES.clear()
        registry._OUTCOMES.update(saved)
    assert par == one and one["thm1.convergence"] == PROVEN and one["lemmaA1.as_printed"] == REFUTED
