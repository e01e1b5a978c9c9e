"""proofs_check: registry without side effects, steps, mutations of the fixed claims, exact deciders."""

from __future__ import annotations

import subprocess
import sys
from fractions import Fraction

import sympy as sp
from bearcert.proofs_check.core import ARGUED, PROVEN, REFUTED, UNDECIDED, Step
from bearcert.proofs_check.steps import (
    ldl_psd,
    monotone,
    nonneg_bernstein,
    positive_on_interval,
    psd_rational,
)


def test_registry_import_registers_nothing_and_runner_finds_all() -> None:
    code = (
        "import bearcert.proofs_check.registry as r; n0 = len(r.REGISTRY);"
        "import bearcert.proofs_check.claims; n1 = len(r.REGISTRY);"
        "from bearcert.proofs_check.runner import load_claims, CLAIM_MODULES; n2 = len(load_claims());"
        "print(n0, n1, n2, len(CLAIM_MODULES))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    n0, n1, n2, nmod = map(int, out.stdout.split())
    assert n0 == 0 and n1 == 0 and n2 >= 40 and nmod >= 10


# ---- exact deciders
def test_ldl_psd_exact_both_sides() -> None:
    M = [[2, 1], [1, 2]]
    assert ldl_psd(M)[0]
    ok, _, x = ldl_psd([[1, 2], [2, 1]])
    X = sp.Matrix(x)
    assert not ok and (X.T * sp.Matrix([[1, 2], [2, 1]]) * X)[0] < 0
    # semidefinite with a zero pivot, and a zero diagonal with a nonzero off-diagonal
    assert ldl_psd([[1, 1], [1, 1]])[0]
    assert not ldl_psd([[0, 1], [1, 0]])[0]
    assert psd_rational("s", sp.diag(1, 0, 3)).status == PROVEN
    assert psd_rational("s", sp.diag(1, sp.Rational(-1, 10**9), 3)).status == REFUTED


def test_positive_on_interval_and_monotone() -> None:
    x = sp.Symbol("x")
    assert positive_on_interval("p", x**2 - 2 * x + 2, x, 0, 3).status == PROVEN
    st = positive_on_interval("p", x**2 - 2, x, 0, 3)
    assert st.status == REFUTED and Fraction(st.counterexample["p"]) < 0
    assert positive_on_interval("p", x * (1 - x), x, 0, 1, closed=False).status == PROVEN
    s = sp.Symbol("s", positive=True)
    assert monotone("m", -sp.log(1 - s) - s, s, interval=(0, 1)).status == PROVEN
    assert monotone("m", s**2 - s, s, interval=(0, 1)).status != PROVEN


def test_bernstein() -> None:
    u = sp.Symbol("u")
    a = sp.Symbol("a", positive=True)
    assert nonneg_bernstein("b", a * u * (1 - u), u).status == PROVEN
    assert (
        nonneg_bernstein("b", (u - sp.Rational(1, 2)) ** 2 - sp.Rational(1, 100), u).status
        == UNDECIDED
    )


def test_step_invariants() -> None:
    import pytest

    with pytest.raises(ValueError):
        Step("x", REFUTED, "symbolic identity", "no point")  # a refutation needs its point
    with pytest.raises(ValueError):
        Step("x", UNDECIDED, "argument", "prose is not undecided")


# ---- mutations of the fixed claims
def test_lemmaA2_hypothesis_correction_and_its_mutation() -> None:
    from bearcert.proofs_check.claims import lemmaA2
    from bearcert.proofs_check.claims._symbols import finish

    ok = finish(lemmaA2.hypothesis_steps(), "", correction="c")
    assert ok.status == REFUTED and ok.correction_status in (PROVEN, ARGUED)
    # flip the sign of l_Q in the Q >= l_Q H step: the correction is no longer proven
    bad = finish(lemmaA2.hypothesis_steps(lq_sign=-1), "", correction="c")
    assert bad.correction_status not in (PROVEN, ARGUED)
    failing = [s.name for s in bad.steps if s.role == "correction" and s.status != PROVEN]
    assert any("l_Q" in n for n in failing)


def test_lemmaA2_factorisations_undecided_is_not_refuted(monkeypatch) -> None:
    from bearcert.proofs_check.claims import lemmaA2

    real = lemmaA2.subcheck

    def forced(what, mm, *, role="claim"):
        st = real(what, mm, role=role)
        if what == "AtA" and mm == 2:
            return Step(
                st.name, UNDECIDED, st.evidence, "forced undecided by the test", None, st.role
            )
        return st

    monkeypatch.setattr(lemmaA2, "subcheck", forced)
    out = lemmaA2._a2_fact()
    assert out.status == UNDECIDED and out.counterexample is None


def test_lemmaA2_factorisations_refutation_is_evaluated() -> None:
    from bearcert.proofs_check.claims import lemmaA2

    assert lemmaA2._round_cex_residual() != 0
    out = lemmaA2._a2_fact()
    assert out.status == REFUTED and out.counterexample["m"] == "2"


def test_tight_c_mutation() -> None:
    from bearcert.proofs_check.claims import lemmaA2
    from bearcert.proofs_check.claims._symbols import finish

    assert finish(lemmaA2.tight_c_steps(), "").status == PROVEN
    assert finish(lemmaA2.tight_c_steps(slope_sign=-1), "").status != PROVEN


def test_cap_angle_mutation() -> None:
    from bearcert.proofs_check.claims import rotating
    from bearcert.proofs_check.claims._symbols import finish

    assert finish(rotating.cap_angle_steps(), "").status == PROVEN  # no prose step left (#28)
    assert finish(rotating.cap_angle_steps(sq_sign=-1), "").status not in (PROVEN, ARGUED)


def test_numeric_sanity_is_the_exact_supremum() -> None:
    import numpy as np
    from bearcert.proofs_check.claims.thm3 import rotating_frame_supremum
    from scipy.integrate import solve_ivp

    q, Tw = rotating_frame_supremum()
    assert abs(q - 0.11836) < 1e-4
    # no sampled trajectory of the inertial linearised system exceeds the supremum
    kp, kd, w = 3.0, 10.0, 0.4

    def rhs(t, x):
        g = np.array([np.cos(w * t), -np.sin(w * t), 0.0])
        pi = np.eye(3) - np.outer(g, g)
        return np.concatenate([x[3:], -kp * pi @ x[:3] - kd * x[3:]])

    P = 0.5 * np.block([[np.eye(3), np.eye(3) / kd], [np.eye(3) / kd, np.eye(3)]])
    rng = np.random.default_rng(1)
    for _ in range(3):
        x0 = rng.normal(size=6)
        sol = solve_ivp(rhs, (0, Tw), x0, rtol=1e-11, atol=1e-13)
        ratio = (sol.y[:, -1] @ P @ sol.y[:, -1]) / (x0 @ P @ x0)
        assert ratio <= q * (1 + 1e-6)
