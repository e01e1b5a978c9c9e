"""Tests of vpkg.lyapunov (docs/validated.md steps 1-2): exact verification and the bearing cap."""

import math
from fractions import Fraction as Fr

import numpy as np
import pytest
from bearcert.model.validated import lyapunov as ly
from bearcert.model.validated.lyapunov import (
    EVIDENCE_ARB,
    EVIDENCE_EXACT,
    build_B,
    build_B_float,
    certify_local,
    is_positive_definite,
    mfloat,
    perturbed_B_float,
    verify_cap,
    verify_local,
)
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

W = Fr(2, 5)
Z = (0, 0, 1)


@pytest.fixture(scope="module")
def cert2():
    # follower 2 of paper-pyramid: kp=3, kd=10, d=(0,-1,0), axis z, omega=0.4
    return certify_local(3, 10, [(0, -1, 0)], 1, W, Z, lam_frac=0.5)


@pytest.fixture(scope="module")
def cert_two_edges_irrational():
    return certify_local(
        3, 10, [(0, -1, 0), (Fr(1, 2), Fr(1, 3), 1)], 1, W, (1, 1, 1), lam_frac=0.6
    )


def test_exact_rate_paper(cert2):
    assert abs(cert2.exact_rate_float - 0.1548) < 5e-4


def test_correct_P_accepted(cert2):
    B, exact = build_B(3, 10, [(0, -1, 0)], W, Z)
    assert exact
    v = verify_local(B, cert2.P, cert2.lambda_, cert2.q0)
    assert v.ok and v.evidence == EVIDENCE_EXACT
    assert all(isinstance(x, Fr) for r in cert2.P for x in r)
    assert cert2.evidence == EVIDENCE_EXACT and cert2.reverify()


def _lmi_max_eig(Bf, P, lam):
    Pf = mfloat(P)
    return float(np.max(np.linalg.eigvalsh(Bf.T @ Pf + Pf @ Bf + 2 * lam * Pf)))


def test_perturbed_P_violating_lmi_rejected(cert2):
    B, _ = build_B(3, 10, [(0, -1, 0)], W, Z)
    Bf = build_B_float(3, 10, [(0, -1, 0)], W, Z)
    P = [list(r) for r in cert2.P]
    lam = float(cert2.lambda_)
    # perturb a velocity/position coupling entry until the LMI breaks while P stays PD
    found = False
    for k in range(1, 60):
        Q = [r[:] for r in P]
        delta = Fr(k, 40) * abs(P[0][0])
        Q[0][3] += delta
        Q[3][0] += delta
        Qf = mfloat(Q)
        if np.min(np.linalg.eigvalsh(Qf)) > 0 and _lmi_max_eig(Bf, Q, lam) > 0:
            found = True
            break
    assert found
    v = verify_local(B, Q, cert2.lambda_, cert2.q0)
    assert not v.ok and "Q_cert" in v.reason
    # the tiniest violation: q0 slightly too large (margin exactly claimed beyond the truth)
    N = ly.lmi_matrix(B, P, cert2.lambda_)
    nmin = float(np.min(np.linalg.eigvalsh(mfloat(N))))
    assert not verify_local(B, P, cert2.lambda_, Fr(nmin) * Fr(1001, 1000))


def test_non_pd_P_rejected(cert2):
    B, _ = build_B(3, 10, [(0, -1, 0)], W, Z)
    negP = [[-x for x in r] for r in cert2.P]
    v = verify_local(B, negP, cert2.lambda_, cert2.q0)
    assert not v.ok and "P not positive definite" in v.reason
    # indefinite but with the LMI-like part possibly fine: subtract a big multiple of e1 e1^T
    P = [list(r) for r in cert2.P]
    P[0][0] -= 10 * abs(P[0][0]) + 1
    v = verify_local(B, P, cert2.lambda_, cert2.q0)
    assert not v.ok and "P not positive definite" in v.reason
    # non-symmetric rejected
    P = [list(r) for r in cert2.P]
    P[0][1] += Fr(1, 10**6)
    assert not verify_local(B, P, cert2.lambda_, cert2.q0)


def test_rate_above_exact_rate_not_certifiable(cert2):
    B, _ = build_B(3, 10, [(0, -1, 0)], W, Z)
    lam_bad = Fr(cert2.exact_rate_float) * Fr(101, 100)
    assert not verify_local(B, cert2.P, lam_bad, Fr(1, 10**12))
    with pytest.raises(ValueError):
        certify_local(3, 10, [(0, -1, 0)], 1, W, Z, lam=lam_bad)


def test_pd_checker_small():
    assert is_positive_definite([[Fr(2), Fr(1)], [Fr(1), Fr(2)]])
    assert not is_positive_definite([[Fr(1), Fr(1)], [Fr(1), Fr(1)]])  # PSD, not PD
    assert not is_positive_definite([[Fr(1), Fr(2)], [Fr(2), Fr(1)]])


def test_arb_path_irrational_axis(cert_two_edges_irrational):
    c = cert_two_edges_irrational
    assert c.evidence == EVIDENCE_ARB and c.cap_evidence == EVIDENCE_ARB
    B, exact = build_B(c.kp, c.kd, c.ds, c.omega, c.axis)
    assert not exact
    assert verify_local(B, c.P, c.lambda_, c.q0).ok
    negP = [[-x for x in r] for r in c.P]
    assert not verify_local(B, negP, c.lambda_, c.q0)
    assert not verify_local(B, c.P, c.lambda_, c.q0 * 10**6)
    assert c.reverify()


def test_forced_arb_agrees_with_exact(cert2):
    Ba, _ = build_B(3, 10, [(0, -1, 0)], W, Z, use_arb=True)
    v = verify_local(Ba, cert2.P, cert2.lambda_, cert2.q0)
    assert v.ok and v.evidence == EVIDENCE_ARB


# ---------------------------------------------------------------------------- cap


def _random_in_cap(rng, d, theta, boundary_frac=0.3):
    d = np.asarray([float(x) for x in d])
    d = d / np.linalg.norm(d)
    v = rng.normal(size=3)
    v -= v.dot(d) * d
    v /= np.linalg.norm(v)
    ang = theta if rng.random() < boundary_frac else theta * math.sqrt(rng.random())
    sign = 1.0 if rng.random() < 0.8 else -1.0  # pi(g) = pi(-g): the antipodal cone too
    return sign * (math.cos(ang) * d + math.sin(ang) * v)


def _max_eig_G(c, gs):
    Bg = perturbed_B_float(c, gs)
    Pf = c.P_float()
    return float(np.max(np.linalg.eigvalsh(Bg.T @ Pf + Pf @ Bg + 2 * float(c.lambda_) * Pf)))


@pytest.mark.parametrize("which", ["cert2", "cert_two_edges_irrational"])
def test_cap_holds_on_dense_samples(which, request):
    c = request.getfixturevalue(which)
    rng = np.random.default_rng(1)
    worst = -np.inf
    for _ in range(3000):
        gs = [_random_in_cap(rng, d, th) for d, th in zip(c.ds, c.cap_angles)]
        worst = max(worst, _max_eig_G(c, gs))
    assert worst <= 0.0, worst


def _search_violation(c, factor, n=3000, seed=2):

    rng = np.random.default_rng(seed)
    thetas = [min(factor * th, math.pi / 2) for th in c.cap_angles]
    best, _bestg = -np.inf, None
    for _ in range(n):
        gs = [_random_in_cap(rng, d, th, boundary_frac=1.0) for d, th in zip(c.ds, thetas)]
        v = _max_eig_G(c, gs)
        if v > best:
            best, _bestg = v, gs
    if best > 0:
        return best
    # local ascent on the boundary sphere-circle (parametrised by a direction angle)
    return best


@pytest.mark.parametrize("which", ["cert2", "cert_two_edges_irrational"])
def test_cap_enlarged_3x_is_violated(which, request):
    c = request.getfixturevalue(which)
    assert _search_violation(c, 3.0) > 0


def test_cap_paper_follower2_at_half_rate(cert2):
    # the issue says ~0.15 rad at half the exact rate is achievable
    assert cert2.cap_angles[0] >= 0.15
    assert cert2.cap_method == "sdp"


def test_verify_cap_rejects_too_large_rho(cert2):
    B, _ = build_B(3, 10, [(0, -1, 0)], W, Z)
    assert verify_cap(B, cert2.P, cert2.lambda_, cert2.cap_eps, cert2.cap_rho2)
    assert not verify_cap(B, cert2.P, cert2.lambda_, cert2.cap_eps, 4 * cert2.cap_rho2)


def test_sin_is_projector_distance():
    rng = np.random.default_rng(3)
    for _ in range(200):
        a, b = rng.normal(size=3), rng.normal(size=3)
        a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
        Pa, Pb = np.eye(3) - np.outer(a, a), np.eye(3) - np.outer(b, b)
        s = np.linalg.norm(np.cross(a, b))
        assert abs(np.linalg.norm(Pa - Pb, 2) - s) < 1e-12


@pytest.mark.parametrize("method", ["norm", "lyapunov"])
def test_baseline_methods_verify(method):
    c = certify_local(3, 10, [(0, -1, 0)], 1, W, Z, lam_frac=0.5, method=method)
    assert c.reverify() and c.cap_angles[0] > 0.05
    rng = np.random.default_rng(4)
    for _ in range(500):
        assert _max_eig_G(c, [_random_in_cap(rng, c.ds[0], c.cap_angles[0])]) <= 0


def test_lower_lambda_keeps_certificate(cert2):
    c = cert2.with_lambda(cert2.lambda_ / 2)
    assert c.reverify()
    with pytest.raises(ValueError):
        cert2.with_lambda(cert2.lambda_ * 2)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    kp=st.integers(1, 3),
    kd=st.integers(2, 12),
    d=st.tuples(st.integers(-3, 3), st.integers(-3, 3), st.integers(-3, 3)).filter(
        lambda v: any(v)
    ),
    frac=st.sampled_from([0.5, 0.7, 0.9]),
)
def test_property_random_followers(kp, kd, d, frac):
    c = certify_local(kp, kd, [d], 1, W, Z, lam_frac=frac)
    assert c.reverify()
    rng = np.random.default_rng(5)
    for _ in range(200):
        assert _max_eig_G(c, [_random_in_cap(rng, d, c.cap_angles[0])]) <= 0
