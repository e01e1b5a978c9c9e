"""Numeric robustness at the extremes (issue #18, issue #15 item 1).

Each regression test names the defect it pins; each fails on the code of commit de79322 (the
reason is given in the test's docstring).  Reference values come from closed forms evaluated in
this file in exact rationals or mpmath, never from the code under test.
"""

from __future__ import annotations

import json
import math
from decimal import ROUND_DOWN, Decimal, getcontext
from fractions import Fraction
from types import SimpleNamespace

import mpmath
import numpy as np
import pytest
from bearcert.certificate.crosscheck import cross_check
from bearcert.cli import main
from bearcert.errors import CrossCheckError, EnvelopeViolationError, NumericResolutionError
from bearcert.model import sdp as sdp_mod
from bearcert.model.bounds import c_bound, gamma_bound, lambda_pair
from bearcert.model.gains import p_eigenvalues
from bearcert.model.rates import (
    cascade_envelopes,
    rate_order,
    theorem3_printed,
    theorem3_tightened,
)
from bearcert.model.simulate import SimResult
from hypothesis import given, settings
from hypothesis import strategies as st

from .helpers import assert_close, two_agent_spec

mpmath.mp.dps = 60


def kp_bound(kd: Fraction, m: int) -> Fraction:  # Section 4, after eq. [eq:ui]
    return Fraction(4, m) - Fraction(4) / (kd * kd * m**3)


def dec(x: Fraction) -> str:
    """Decimal text of a positive Fraction: exact for a power-of-ten denominator with <= 50
    digits, else truncated (rounded toward 0) to 50 significant digits (the spec allows 60)."""
    getcontext().prec = 50
    getcontext().rounding = ROUND_DOWN
    return str(Decimal(x.numerator) / Decimal(x.denominator))


def pencil(kp: Fraction, kd: Fraction, m: int, s: Fraction):
    """Q_s, W_s of Lemma A2 written out independently (eq. [eq:Qi_Sigmai], A_i^T A_i)."""
    c1, c2, c3 = kd - 1 / (kd * m * m), kp / 2, kp / (kd * m)
    Q = ((c3 * s, c2 * s), (c2 * s, m * c1))
    W = ((kp * kp * s * s, kp * kd * m * s), (kp * kd * m * s, 1 + (kd * m) ** 2))
    return Q, W


def psd2(c: Fraction, Q, W) -> bool:
    a, b, d = c * Q[0][0] - W[0][0], c * Q[0][1] - W[0][1], c * Q[1][1] - W[1][1]
    return a >= 0 and d >= 0 and a * d >= b * b


def rates_json(tmp_path, text: str, name: str = "s.toml") -> tuple[int, dict | None]:
    p = tmp_path / name
    p.write_text(text)
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["rates", str(p), "--json"])
    return code, (json.loads(out.getvalue()) if code == 0 else None)


# ----------------------------------------------------------------------------- item 1: kp margin
@pytest.mark.parametrize("e", [15, 20, 25, 30, 35])
@pytest.mark.parametrize("m", [1, 2, 3])
def test_c_bound_tiny_kp_margin(e: int, m: int) -> None:
    """de79322: np.linalg.cholesky(Q_m) raised LinAlgError (Q_m singular in float) for e >= 20,
    and l_Q from float eigvalsh was 0 or negative."""
    kd = Fraction(10)
    kp = kp_bound(kd, m) - Fraction(1, 10**e)
    cb = c_bound(2, kp, kd, m)
    assert cb.exact_check and math.isfinite(cb.tight) and math.isfinite(cb.lemma)
    # independent exact check: c_tight passes c Q - W >= 0 at s = m and s = 0 ...
    Qm, Wm = pencil(kp, kd, m, Fraction(m))
    Q0, W0 = pencil(kp, kd, m, Fraction(0))
    ct = Fraction(cb.tight)
    assert psd2(ct, Qm, Wm) and psd2(ct, Q0, W0)
    # ... and is tight: 0.999 c_tight fails (the root of det(cQ - W) scales like 1/margin)
    assert not (psd2(ct * Fraction(999, 1000), Qm, Wm) and psd2(ct * Fraction(999, 1000), Q0, W0))
    assert cb.tight <= cb.lemma * (1 + 1e-12)


@pytest.mark.parametrize("e", [15, 20, 25, 30, 35])
def test_lambda_pair_tiny_kp_margin_matches_closed_form(e: int) -> None:
    """det M = kp/4 (4/m - 4/(kd^2 m^3) - kp); de79322 formed c1 c3 - c2^2 and
    (c1 + c3) - sqrt(...) in float: 0 or negative (math domain error downstream) at e >= 15."""
    m, kd = 2, Fraction(10)
    kp = kp_bound(kd, m) - Fraction(1, 10**e)
    c1, c3 = kd - 1 / (kd * m * m), kp / (kd * m)
    det = kp / 4 * Fraction(1, 10**e)
    tr = c1 + c3
    lam_M_ref = (
        mpmath.mpf(det.numerator) / det.denominator / (mpmath.mpf(tr.numerator) / tr.denominator)
    )
    M = mpmath.matrix([[float(c3), float(kp / 2)], [float(kp / 2), float(c1)]])
    lam_max = max(mpmath.eig(M)[0]).real  # the large eigenvalue is well conditioned
    lam_min_ref = mpmath.mpf(det.numerator) / det.denominator / lam_max
    lam_M, lam_min = lambda_pair(kp, kd, m)
    assert_close(lam_M, float(lam_M_ref), rtol=1e-12, atol=0, what="lambda_M")
    assert_close(lam_min, float(lam_min_ref), rtol=1e-9, atol=0, what="lambda_min(M)")
    assert lam_min <= float(lam_min_ref)  # rounded down: a lower bound
    g = gamma_bound(2, kp, kd, m, 0.5, [(1.0, 1.0)])
    assert 0 < g.paper <= g.tight


@pytest.mark.parametrize("e", [15, 20, 25, 30, 35])
def test_rates_cli_tiny_kp_margin_no_internal_error(tmp_path, e: int) -> None:
    """de79322: exit 4 (math domain error at e = 15, LinAlgError at e >= 20)."""
    kd = Fraction(10)
    kp = kp_bound(kd, 1) - Fraction(1, 10**e)
    code, doc = rates_json(tmp_path, two_agent_spec(kp=dec(kp)))
    assert code == 0
    f = doc["followers"][0]
    assert f["as_printed"]["rate"] > 0 and f["tightened"]["rate"] >= f["as_printed"]["rate"]


# ----------------------------------------------------------------------------- item 1/2: kd ~ 1/m
@pytest.mark.parametrize("e", [9, 12, 20, 30])
def test_p_eigenvalues_keep_relative_precision_near_kd_boundary(e: int) -> None:
    """lambda_1 = (kd m - 1)/(2 kd m); de79322 computed 0.5 (1 - 1/(kd m)) in float: relative
    error 1e-4 at kd - 1 = 1e-12, and exactly 0 at 1e-20 (division by zero downstream)."""
    kd = 1 + Fraction(1, 10**e)
    lam1, lam2 = p_eigenvalues(kd, 1)
    ref = (kd - 1) / (2 * kd)
    assert_close(lam1, float(ref), rtol=1e-14, atol=0, what="lambda_1(P)")
    assert_close(lam2, float((kd + 1) / (2 * kd)), rtol=1e-15, atol=0, what="lambda_2(P)")


def test_p_eigenvalues_float_kd_not_above_boundary_is_named() -> None:
    with pytest.raises(NumericResolutionError, match=r"lambda_1\(P_i\)"):
        p_eigenvalues(1.0, 1)


@pytest.mark.parametrize("kd", ["1.000000000001", "1.000000001"])
def test_rates_cli_kd_near_one_over_m_tightened_not_zero(tmp_path, kd: str) -> None:
    """de79322: the tightened and cascade rates were exactly 0.0 (log(1/(1 - sigma)) = 0) while
    the as-printed one was 5e-40: the documented order as printed <= tightened broke."""
    kdF = Fraction(kd)
    code, doc = rates_json(tmp_path, two_agent_spec(kp=dec(kp_bound(kdF, 1) / 2), kd=kd))
    assert code == 0
    f = doc["followers"][0]
    assert 0 < f["as_printed"]["rate"] <= f["tightened"]["rate"]
    assert f["cascade"]["tightened"] > 0


# ----------------------------------------------------------------------------- item 2: Theorem 3
def _t3_reference(lam1, lam2, lam_s, mu, T, gamma, c, variant):
    """Theorem 3 [thm:ES] in 60-digit mpmath: (sigma, rate)."""
    mp = mpmath.mpf
    lam1, lam2, lam_s, mu, T, gamma, c = map(mp, (lam1, lam2, lam_s, mu, T, gamma, c))
    if variant == "as_printed":
        rho = lam2 / (mu * T * gamma)
        sigma = 1 / ((1 + rho) * (1 + rho * c * T * T * gamma * lam_s))
        return sigma, sigma / (2 * T)
    beta = c * T * T * gamma * lam_s / 2
    sigma = mu * T * gamma / lam2 / (1 + mpmath.sqrt(beta)) ** 2
    return sigma, -mpmath.log1p(-sigma) / T / 2


@pytest.mark.parametrize("gamma", [1e-3, 1e-20, 1e-40, 1e-120])
def test_theorem3_small_sigma_matches_high_precision(gamma: float) -> None:
    """de79322: b = log(1/(1 - sigma))/T = 0 once sigma < 1e-16, so the tightened rate was 0."""
    args = (0.45, 0.55, 1.0, 0.5, 6.0, gamma, 3.0 / gamma)
    for fn, variant in ((theorem3_printed, "as_printed"), (theorem3_tightened, "tightened")):
        r = fn(*args)
        sigma, rate = _t3_reference(*args, variant)
        assert_close(r.sigma, float(sigma), rtol=1e-12, atol=0, what=f"{variant} sigma")
        assert_close(r.rate, float(rate), rtol=1e-12, atol=0, what=f"{variant} rate")
        assert r.resolution is None
    assert rate_order(theorem3_printed(*args), theorem3_tightened(*args), 0.2) is None


def test_theorem3_rate_below_float_resolution_is_flagged() -> None:
    """A rate of ~1e-400 is not 0: de79322 returned 0.0 with no flag (and no ln rate)."""
    args = (0.45, 0.55, 1.0, 0.5, 6.0, 1e-200, 1e200)
    r = theorem3_printed(*args)
    _, rate = _t3_reference(*args, "as_printed")
    assert r.rate == 0.0 and r.resolution and "below floating-point resolution" in r.resolution
    assert abs(r.log_rate - float(mpmath.log(rate))) < 1e-9 * abs(r.log_rate)
    assert r.overshoot > 0 and math.isfinite(r.overshoot)


# ----------------------------------------------------------------------------- item 2: cascade
def _chain_envelopes(n: int):
    order = list(range(1, n + 1))
    nbrs = {1: ()} | {k: (k - 1,) for k in range(2, n + 1)}
    gains = {k: (3.0, 10.0) for k in range(2, n + 1)}
    own = {k: (1.1, 2e-4 * (1 + 0.01 * (k % 3))) for k in range(2, n + 1)}
    x0 = {(k, k - 1): 0.1 for k in range(2, n + 1)}
    return cascade_envelopes(order, nbrs, 1, gains, own, x0)


def test_cascade_constant_200_chain_not_silently_inf() -> None:
    """de79322: constant = inf (float overflow, ~1e87 at 20 agents) with nothing saying so."""
    env = _chain_envelopes(200)
    last = env[(200, 199)]
    assert math.isfinite(last.log10_constant) and last.log10_constant > 308
    assert last.overflow and last.constant == math.inf
    # the log form agrees with the float form where the float is finite
    for k in range(2, 200):
        e = env[(k, k - 1)]
        if not e.overflow:
            assert_close(math.log10(e.constant), e.log10_constant, rtol=1e-12, what=f"edge {k}")
    # constants grow along the chain (each level convolves the one above)
    logs = [env[(k, k - 1)].log10_constant for k in range(2, 201)]
    assert all(b >= a - 1e-9 for a, b in zip(logs, logs[1:]))


def test_cascade_envelope_20_chain_matches_direct_float_recursion() -> None:
    """Independent recursion for a chain with distinct rates (no ties): the envelope of edge
    (k, k-1) is K_k x0 e^{-r_k t} + K_k c int e^{-r_k(t-s)} env_{k-1}(s) ds over the terms."""
    env = _chain_envelopes(20)
    terms = {2: {2e-4 * 1.02: mpmath.mpf(1.1) * mpmath.mpf(0.1)}}
    for k in range(3, 21):
        K, r = 1.1, 2e-4 * (1 + 0.01 * (k % 3))
        ck = mpmath.sqrt(mpmath.mpf(3.0) ** 2 + mpmath.mpf(10.0) ** 2)
        new = {}
        for rho, C in terms[k - 1].items():
            if abs(r - rho) > 1e-9 * max(r, rho):
                key, val = min(r, rho), K * ck * C / abs(mpmath.mpf(r) - mpmath.mpf(rho))
            else:
                key, val = 0.99 * r, K * ck * C / (mpmath.e * 0.01 * r)
            new[key] = new.get(key, 0) + val
        new[r] = new.get(r, 0) + K * mpmath.mpf(0.1)
        terms[k] = new
    ref = float(mpmath.log10(sum(terms[20].values())))
    assert abs(env[(20, 19)].log10_constant - ref) < 1e-6


@pytest.mark.slow
def test_200_agent_chain_spec_rates(tmp_path) -> None:
    code, doc = rates_json(tmp_path, chain_text(200))
    assert code == 0
    for f in doc["followers"]:
        assert f["as_printed"] is None or f["as_printed"]["rate"] > 0
        assert f["tightened"]["rate"] > 0 and f["cascade"]["tightened"] > 0


def test_60_agent_chain_spec_rates_no_internal_error(tmp_path) -> None:
    code, doc = rates_json(tmp_path, chain_text(60))
    assert code == 0
    for f in doc["followers"]:
        assert f["tightened"]["rate"] > 0 and f["cascade"]["tightened"] > 0


def chain_text(n: int, kp: str = "1.0", kd: str = "10.0") -> str:
    """An n-agent chain (k senses k-1) on a helix, rotating about z, every follower offset."""
    lines = ['name = "chain"', "[motion]", "rotation = { axis = [0, 0, 1], rate = 0.4 }"]
    for k in range(1, n + 1):
        p = [round(2 * math.cos(0.7 * k), 6), round(2 * math.sin(0.7 * k), 6), 0.5 * k]
        lines += ["[[agent]]", f"id = {k}", f"desired = [{p[0]!r}, {p[1]!r}, {p[2]!r}]"]
        if k > 1:
            lines += [f"neighbors = [{k - 1}]", f"kp = {kp}", f"kd = {kd}"]
            lines.append(f"position = [{p[0] + 0.1!r}, {p[1] - 0.1!r}, {p[2]!r}]")
    return "\n".join(lines) + "\n"


# ----------------------------------------------------------------------------- item 3: cross-check
def _fake_run(n: int, x0: float, err: float, scale: float):
    """An unforced SimResult of n followers (ids 2..n+1, each sensing 1), error profile
    x0 at t = 0 then ``err`` (integrator level), positions of magnitude ``scale``."""
    t = np.linspace(0.0, 10.0, 101)
    ids = list(range(1, n + 2))
    p = np.full((t.size, n + 1, 3), scale)
    v = np.full((t.size, n + 1, 3), 0.4 * scale)
    edges = [(i, 1) for i in ids[1:]]
    E = np.full((t.size, n), err)
    E[0] = x0
    return SimResult(t, p, v, None, E, edges, ids, "unforced", 1000)


def _row(agent: int, rate: float = 1e-4, overshoot: float = 1.1):
    cert = SimpleNamespace(variant="tightened", overshoot=overshoot, rate=rate)
    printed = SimpleNamespace(variant="as_printed", overshoot=overshoot, rate=rate / 10)
    return SimpleNamespace(
        agent=agent,
        pe=SimpleNamespace(neighbors=(1,)),
        printed=printed,
        tightened=cert,
        envelopes=(),
        local=SimpleNamespace(rate=0.15),
        cascade_tightened=rate,
    )


def test_crosscheck_integrator_level_error_is_not_a_violation() -> None:
    """#15 item 1: 300 followers starting on their desired state (||x~(0)|| = 3e-16 from
    rounding), simulated error 6e-10 at state scale 25.  de79322 raised CROSS-CHECK FAILED
    (it allowed only 1e-12 absolute)."""
    rows = [_row(a) for a in range(2, 302)]
    checks = cross_check(rows, _fake_run(300, 3e-16, 6e-10, 25.0), None)
    assert all(c.envelope_ok for c in checks)


def test_crosscheck_real_violation_one_line_with_details() -> None:
    """A violation far above the numerical slack is still caught; the message is one short line
    and every case is in ``violations`` (de79322: one line of ~50 characters per case, joined:
    36,778 characters for 300 agents, and no structured list)."""
    rows = [_row(a) for a in range(2, 302)]
    with pytest.raises(CrossCheckError, match="envelope violated") as info:
        cross_check(rows, _fake_run(300, 0.1, 0.5, 25.0), None)
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 300
    assert isinstance(info.value, EnvelopeViolationError)
    assert {v.agent for v in info.value.violations} == set(range(2, 302))
    assert {v.variant for v in info.value.violations} == {"as_printed", "tightened"}
    assert all(v.error > v.allowed > v.envelope for v in info.value.violations)


def test_crosscheck_slack_is_not_a_blanket_allowance() -> None:
    """The slack is the integrator's error bound (~1e-5 here), not a fraction of the envelope:
    an error 1e-3 above the envelope of a 1e-2 start is a violation."""
    rows = [_row(2)]
    with pytest.raises(EnvelopeViolationError):
        cross_check(rows, _fake_run(1, 1e-2, 1.1e-2 + 1e-3, 25.0), None)


# ----------------------------------------------------------------------------- item 4: SDP status
def test_sdp_reason_names_solver_status(monkeypatch) -> None:
    """#18: 'mu = 0.978587 undecided' hid Clarabel's optimal_inaccurate; de79322 had no one-line
    reason carrying the status."""
    monkeypatch.setattr(sdp_mod, "_solve", lambda prob: "optimal_inaccurate")
    res = sdp_mod.pe_sdp(np.stack([np.eye(3)] * 3))
    assert not res.certified
    assert "optimal_inaccurate" in res.reason and "AlmostSolved" in res.reason
    assert "\n" not in res.reason
    monkeypatch.undo()
    ok = sdp_mod.pe_sdp(np.stack([np.eye(3) * 0.5, np.diag([0.2, 0.7, 1.0])]))
    assert ok.certified and "status optimal" in ok.reason
    assert_close(ok.value, 0.2, rtol=1e-6, what="SDP mu")


# ----------------------------------------------------------------------------- item 5: properties
@st.composite
def boundary_gains(draw):
    """(kp, kd, m) with kd within 10^-e of 1/m and/or kp within 10^-e' of its bound (e, e' up
    to 35), or ordinary interior gains."""
    m = draw(st.integers(1, 3))
    if draw(st.booleans()):
        kd = Fraction(1, m) + Fraction(1, 10 ** draw(st.integers(6, 35)))
    else:
        kd = Fraction(draw(st.integers(int(1000 / m) + 1, 20000)), 1000)
    bound = kp_bound(kd, m)
    if draw(st.booleans()):
        kp = bound - min(bound / 2, Fraction(1, 10 ** draw(st.integers(12, 35))))
    else:
        kp = bound * Fraction(draw(st.integers(1, 999)), 1000)
    return kp, kd, m


@settings(max_examples=60, deadline=None)
@given(boundary_gains(), st.floats(1e-3, 1.0), st.floats(0.05, 20.0))
def test_property_bounds_and_rates_at_the_boundaries(g, x0, T) -> None:
    kp, kd, m = g
    cb = c_bound(2, kp, kd, m)
    assert cb.exact_check and 0 < cb.tight <= cb.lemma * (1 + 1e-12)
    Qm, Wm = pencil(kp, kd, m, Fraction(m))
    assert psd2(Fraction(cb.tight), Qm, Wm)
    lam_M, lam_min = lambda_pair(kp, kd, m)
    # lambda_M = det/tr <= det/lambda_max = lambda_min <= 2 det/tr
    assert 0 < lam_M <= lam_min * (1 + 1e-12) and lam_min <= 2 * lam_M * (1 + 1e-12)
    gam = gamma_bound(2, kp, kd, m, x0, [(1.0, 1.5)])
    lam1, lam2 = p_eigenvalues(kd, m)
    assert 0 < lam1 < 0.5 < lam2 <= 1
    pr = theorem3_printed(lam1, lam2, float(m), 0.3, T, gam.paper, cb.lemma)
    ti = theorem3_tightened(lam1, lam2, float(m), 0.3, T, gam.tight, cb.tight)
    for r in (pr, ti):
        assert math.isfinite(r.log_rate) and math.isfinite(r.overshoot)
        assert r.rate > 0 or (r.resolution and "below floating-point" in r.resolution)
    assert rate_order(pr, ti, None) is None


@settings(max_examples=8, deadline=None)
@given(
    st.integers(13, 35),
    st.integers(6, 11),
    st.sampled_from(["kp", "kd"]),
)
def test_property_cli_boundary_gains_never_internal_error(
    tmp_path_factory, ekp, ekd, which
) -> None:
    """Through the spec text (kp >= 1e-12 is the spec's own limit): exit 0 with positive,
    ordered rates, never exit 4."""
    if which == "kp":
        kd = Fraction(10)
        kp = kp_bound(kd, 1) - Fraction(1, 10**ekp)
    else:
        kd = 1 + Fraction(1, 10**ekd)
        kp = kp_bound(kd, 1) / 2
    code, doc = rates_json(tmp_path_factory.mktemp("b"), two_agent_spec(kp=dec(kp), kd=dec(kd)))
    assert code == 0
    f = doc["followers"][0]
    assert 0 < f["as_printed"]["rate"] <= f["tightened"]["rate"]


@settings(max_examples=4, deadline=None)
@given(st.integers(20, 45))
def test_property_long_chains_finite_logs(tmp_path_factory, n) -> None:
    code, doc = rates_json(tmp_path_factory.mktemp("c"), chain_text(n))
    assert code == 0
    assert all(f["tightened"]["rate"] > 0 for f in doc["followers"])
