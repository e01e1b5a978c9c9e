"""The proof kernel (issue #28): exact refutations only, ball-evaluated signs, exact enclosures."""

from __future__ import annotations

import json
from fractions import Fraction

import pytest
import sympy as sp
from bearcert.cli import main
from bearcert.proofs_check.arbeval import exact_sign
from bearcert.proofs_check.core import PROVEN, REFUTED, UNDECIDED, Domain, Step, decide_zero

t = sp.Symbol("t", real=True)


def _is_exact(text: str) -> bool:
    """An exact rational, or an arb ball '[m +/- r]' (a proven enclosure), never a bare float."""
    try:
        Fraction(text)
        return "." not in text and "e" not in text.lower()
    except ValueError:
        return text.startswith("[") and "+/-" in text


def test_pythagoras_times_exp50_is_proven_not_refuted() -> None:
    # a true identity whose float evaluation is ~1e21 * rounding error (the old 1e-7 test refuted it)
    st, cex, det = decide_zero((sp.sin(t) ** 2 + sp.cos(t) ** 2 - 1) * sp.exp(50))
    assert st == PROVEN and cex is None, det


def test_tiny_but_nonzero_is_refuted_with_a_ball_excluding_zero() -> None:
    # differs from the identity by exp(-60) ~ 8.8e-27: below any float tolerance, yet nonzero
    e = (sp.sin(t) ** 2 + sp.cos(t) ** 2 - 1) * sp.exp(50) + sp.exp(-60)
    st, cex, _ = decide_zero(e)
    assert st == REFUTED
    assert all(_is_exact(v) for v in cex.values())
    val = sp.Rational(cex["t"])
    assert abs(float(e.subs(t, val).evalf(60)) - 8.75651076269652e-27) < 1e-40


def test_multiple_angle_identities_are_proven() -> None:
    assert decide_zero(sp.sin(2 * t) - 2 * sp.sin(t) * sp.cos(t))[0] == PROVEN
    assert decide_zero(sp.cos(3 * t) - 4 * sp.cos(t) ** 3 + 3 * sp.cos(t))[0] == PROVEN
    assert decide_zero(sp.sqrt(3) ** 2 * t - 3 * t)[0] == PROVEN


def test_false_transcendental_identity_is_refuted_exactly() -> None:
    st, cex, _ = decide_zero(sp.sin(t) - t)
    assert st == REFUTED and _is_exact(cex["t"]) and _is_exact(cex["value"])
    x = sp.Rational(cex["t"])
    assert x != 0 and sp.sin(x) != x


def test_unit_vector_samples_are_exactly_on_the_sphere() -> None:
    import random

    y = sp.symbols("y1:4", real=True)
    d = Domain(unit_vectors=[y])
    rng = random.Random(3)
    for _ in range(20):
        p = d.sample(rng)
        assert sum(p[s] ** 2 for s in y) == 1 and all(p[s].is_Rational for s in y)


def test_exact_sign_refuses_to_guess() -> None:
    assert exact_sign(sp.Rational(-3, 7)) == (-1, "-3/7")
    assert exact_sign(sp.pi - sp.Rational(355, 113))[0] == -1
    assert exact_sign(sp.exp(50) - sp.exp(50))[0] in (0, None)  # sympy folds it to 0
    s, _ = exact_sign(sp.sin(1) ** 2 + sp.cos(1) ** 2 - 1)
    assert s is None  # a ball around 0 at every precision: not decided, never 'nonzero'


def test_step_refuses_float_counterexamples() -> None:
    with pytest.raises(TypeError):
        Step("x", REFUTED, "counterexample", "d", {"kp": 3.0})
    st = Step("x", REFUTED, "counterexample", "d", {"kp": Fraction(3, 2)})
    assert st.counterexample == {"kp": "3/2"}


def test_undeclared_symbols_are_ranged_and_said_so() -> None:
    x = sp.Symbol("x", positive=True)
    st, cex, det = decide_zero(x**2 - x)
    assert st == REFUTED and "undeclared" in det and Fraction(cex["x"]) > 0
    assert decide_zero(x**2 - x, Domain(positive=[x], ranges={x: (1, 1)}))[0] in (
        UNDECIDED,
        REFUTED,
    )


def test_no_refutation_in_proofs_json_carries_float_evidence(capsys) -> None:
    ids = ["lemma2.gamma2", "lemmaA1.gamma", "lemmaA2.factorisations", "lemmaA2.hypothesis"]
    assert main(["proofs", "--json", "--quiet", "--only", *ids]) == 0
    doc = json.loads(capsys.readouterr().out)
    seen = 0
    for c in doc["claims"]:
        for cex in [c.get("counterexample")] + [s.get("counterexample") for s in c["steps"]]:
            if cex:
                seen += 1
                bad = {k: v for k, v in cex.items() if not (isinstance(v, str) and _is_exact(v))}
                assert not bad, (c["id"], bad)
    assert seen >= 8  # every erratum, at claim and step level


# ---- exact_pe: Arb enclosures, no zero for an infinite endpoint, the sign of the rate
def test_constant_bearing_angle_zero_is_rejected() -> None:
    from bearcert.proofs_check.exact_pe import certify_mu_rotation

    with pytest.raises(ValueError, match="angle"):
        certify_mu_rotation([[1, 0, 0]], [0, 0, 1], angle=Fraction(0))
    with pytest.raises(ValueError, match="angle"):
        certify_mu_rotation([[1, 0, 0]], [0, 0, 1], angle_over_pi=0)
    # the constant-bearing case itself: A(0) = M0 = pi_e1, level 0, nothing certified above 0
    cert = certify_mu_rotation([[1, 0, 0]], [0, 0, 1])
    assert cert.mu_q == 0


def _lambda_min_quadrature(d_list, axis, w_sign: int) -> float:
    """lambda_min of (1/pi) int_0^pi R(s)^T M0 R(s) ds, R(s) = exp(w_sign s [a]x), by mpmath
    quadrature at 40 digits (independent of the closed form)."""
    import mpmath

    with mpmath.workdps(40):
        a = mpmath.matrix(axis) / mpmath.norm(mpmath.matrix(axis))
        K = mpmath.matrix([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
        M0 = mpmath.zeros(3, 3)
        for d in d_list:
            d = mpmath.matrix(d)
            M0 += mpmath.eye(3) - d * d.T / (d.T * d)[0]

        def entry(i: int, j: int):
            def f(s):
                th = w_sign * s
                R = mpmath.eye(3) + mpmath.sin(th) * K + (1 - mpmath.cos(th)) * K * K
                return (R.T * M0 * R)[i, j]

            return mpmath.quad(f, [0, mpmath.pi]) / mpmath.pi

        A = mpmath.matrix(3, 3)
        for i in range(3):
            for j in range(3):
                A[i, j] = entry(i, j)
        return float(min(mpmath.eigsy(A)[0]))


def test_both_signs_of_the_rate_are_certified_against_quadrature() -> None:
    from bearcert.proofs_check.exact_pe import certify_mu_rotation

    d_list, axis = [[1, 0, 1], [0, 1, 2]], [1, 2, 2]  # off-axis: the odd harmonics S1, S2 != 0
    for sign in (1, -1):
        cert = certify_mu_rotation(d_list, axis, angle_over_pi=sign)
        lam = _lambda_min_quadrature(d_list, axis, sign)
        assert cert.proven and "Arb" in cert.detail
        assert float(cert.mu_q) <= lam and lam - float(cert.mu_q) < 1e-8, (sign, cert.mu_q, lam)
    # the averages differ with the sign (f2, f4 are odd) but the spectra agree (time reversal)
    pos = certify_mu_rotation(d_list, axis, angle=Fraction(1, 2))
    neg = certify_mu_rotation(d_list, axis, angle=Fraction(-1, 2))
    assert abs(float(pos.mu_q) - float(neg.mu_q)) < 1e-9 and pos.proven and neg.proven
