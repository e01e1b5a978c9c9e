"""Property-based tests (issue #8): invariants over random formations, gains and motions.

The high-count runs are marked ``slow`` (deselected by default; ``python -m pytest -m slow``).
"""

from __future__ import annotations

import math
import random
from fractions import Fraction

import numpy as np
import pytest
from bearcert.certificate.certify import CERTIFIED, SUPPORTED, certify
from bearcert.certificate.pecert import window_averages_by_quadrature
from bearcert.certificate.ratecert import analyse_rates
from bearcert.model.gains import a_matrix, check_gains, p_matrix, q_matrix
from bearcert.model.pe import pe_closed_form, pe_quadrature
from bearcert.model.sdp import pe_sdp
from bearcert.model.simulate import simulate
from bearcert.model.trajectory import DesiredTrajectory
from bearcert.spec import parse_spec
from hypothesis import event, given, settings
from hypothesis import strategies as st

from .strategies import formations, gains, relabel

# the Theorem 3 routes only: the validated route has its own soundness property
# (tests/test_validated_route.py), and running it on 200 formations would dominate the suite
THEOREM3_ROUTES = ("as_printed", "tightened", "cascade")

unit = st.tuples(st.floats(0, math.pi), st.floats(0, 2 * math.pi)).map(
    lambda a: np.array(
        [math.sin(a[0]) * math.cos(a[1]), math.sin(a[0]) * math.sin(a[1]), math.cos(a[0])]
    )
)


@st.composite
def gain_case(draw):
    m = draw(st.integers(1, 4))
    kp, kd = draw(gains(m))
    bearings = draw(st.lists(unit, min_size=m, max_size=m))
    return m, kp, kd, bearings


@settings(max_examples=150)
@given(gain_case())
def test_lyapunov_identity_and_psd_exactly_when_gains_hold(case) -> None:
    m, kp, kd, bearings = case
    kpf, kdf = float(kp), float(kd)
    S = sum(np.eye(3) - np.outer(g, g) for g in bearings)
    A, P, Q = a_matrix(kpf, kdf, S), p_matrix(kdf, m), q_matrix(kpf, kdf, S, m)
    np.testing.assert_allclose(
        A.T @ P + P @ A, Q, atol=1e-9 * (1 + kdf * m)
    )  # the identity, always
    ok = check_gains(2, m, kp, kd).ok
    assert ok == (kd * m > 1 and kp < Fraction(4, m) - Fraction(4) / (kd * kd * m**3))
    # the worst configuration: coplanar bearings (S has the eigenvalue m on the plane's normal)
    angles = np.linspace(0, np.pi, m, endpoint=False) + 0.3
    Sw = sum(
        np.eye(3) - np.outer(v, v)
        for v in np.stack([np.cos(angles), np.sin(angles), 0 * angles], axis=1)
    )
    qmin_worst = np.linalg.eigvalsh(q_matrix(kpf, kdf, Sw, m)).min()
    if ok:
        assert np.linalg.eigvalsh(P).min() > 0
        assert np.linalg.eigvalsh(Q).min() >= -1e-9 * kdf * m
        assert qmin_worst >= -1e-9 * kdf * m
    else:
        assert qmin_worst < 0  # Q(g) >= 0 fails for some bearing configuration


@settings(max_examples=20)
@given(formations(max_agents=4, allow_static=False), st.floats(0.1, 1.5))
def test_mu_closed_form_sdp_eigenvalue_agree_and_quadrature_is_below(f, frac: float) -> None:
    tr = DesiredTrajectory(parse_spec(f.text))
    T = frac * tr.period
    agent = f.ids[-1]
    exact = pe_closed_form(tr, agent, T)
    starts = np.linspace(0.0, tr.period, 6, endpoint=False)
    avgs = window_averages_by_quadrature(tr, agent, T, starts, n=4001)
    eig = float(np.linalg.eigvalsh(avgs).min())
    assert abs(eig - exact.upper) <= 1e-6
    sdp = pe_sdp(avgs)
    if sdp.certified:
        assert abs(sdp.value - eig) <= 1e-6
    assert pe_quadrature(tr, agent, T, per_window=300).lower <= exact.upper + 1e-12


@settings(max_examples=25)
@given(formations(max_agents=5, allow_static=False))
def test_certified_rates_never_beat_reality_and_tightening_helps(f) -> None:
    _, rows = analyse_rates(parse_spec(f.text))
    for r in rows:
        if r.printed is None:
            continue
        assert r.printed.rate <= r.tightened.rate <= r.local.rate
        assert r.cascade_printed <= r.printed.rate and r.cascade_tightened <= r.tightened.rate


def _initial_errors(spec) -> dict[int, float]:
    """max_j ||x~_ij(0)|| from the spec, with v*(0) by a central difference (not the code under test's derivative)."""
    tr = DesiredTrajectory(spec)
    h = 1e-6
    p0 = tr.positions(np.array([0.0]))[0]
    v0 = (tr.positions(np.array([h]))[0] - tr.positions(np.array([-h]))[0]) / (2 * h)
    idx = {a.id: k for k, a in enumerate(spec.agents)}
    out = {}
    for a in spec.followers:
        i = idx[a.id]
        pi, vi = (
            np.array(a.position if a.position is not None else p0[i]),
            np.array(a.velocity if a.velocity is not None else v0[i]),
        )
        best = 0.0
        for j_id in a.neighbors:
            j = idx[j_id]
            b = spec.agent(j_id)
            pj = np.array(b.position if b.position is not None else p0[j])
            vj = np.array(b.velocity if b.velocity is not None else v0[j])
            e = np.concatenate([(pj - pi) - (p0[j] - p0[i]), (vj - vi) - (v0[j] - v0[i])])
            best = max(best, float(np.linalg.norm(e)))
        out[a.id] = best
    return out


def _soundness(f) -> bool:
    """Returns True when the envelopes were checked (the verdict was CERTIFIED or SUPPORTED)."""
    spec = parse_spec(f.text)
    cert = certify(spec, None, 10.0, routes=THEOREM3_ROUTES)
    event(f"verdict {cert.verdict}")
    if not f.admissible:
        assert cert.verdict not in (CERTIFIED, SUPPORTED)  # a gain hypothesis fails
        return False
    if f.rate == 0.0 and any(len(n) == 1 for n in f.neighbors.values() if n):
        assert cert.verdict not in (CERTIFIED, SUPPORTED)  # a single constant bearing is never PE
    if cert.verdict not in (CERTIFIED, SUPPORTED):
        return False
    x0 = _initial_errors(spec)
    sim = simulate(spec, 15.0, mode="unforced", samples=1501, rtol=1e-10, atol=1e-12)
    for a in cert.agents:
        errs = np.max(np.stack([sim.edge_error(a.id, j) for j in a.neighbors], axis=1), axis=1)
        assert abs(errs[0] - x0[a.id]) <= 1e-6 * (1 + x0[a.id])
        for variant in ("as_printed", "tightened"):
            env = (
                getattr(a, f"overshoot_{variant}")
                * x0[a.id]
                * np.exp(-getattr(a.rate, variant) * sim.t)
            )
            assert np.all(errs <= env * (1 + 1e-7) + 1e-12), (a.id, variant)
    return True


def test_soundness_certified_means_under_the_envelope() -> None:
    """Soundness on 80 formations (1,000 in the slow tier), and the property is not vacuous: at least 12 of the
    drawn formations reach a verdict whose envelopes are then checked (issue #13, item 5).  The bound is a count
    with margin, not a share tuned to one draw: the derandomised draw differs between hypothesis versions
    (6.155.2, pinned: 35 of 80 checked; 6.177.1: 18 of 80)."""
    checked: list[bool] = []

    @settings(max_examples=80)  # 50 checked only 22% under CI's derandomised draw
    @given(formations(max_agents=5, admissible=None))
    def run(f) -> None:
        checked.append(_soundness(f))

    run()
    assert sum(checked) >= 12, (
        f"only {sum(checked)} of {len(checked)} formations had their envelopes checked"
    )


@pytest.mark.slow
@settings(max_examples=1000)
@given(formations(max_agents=12, admissible=None))
def test_soundness_many(f) -> None:
    _soundness(f)


@settings(max_examples=10)
@given(formations(max_agents=5, admissible=None), st.randoms(use_true_random=False))
def test_verdict_independent_of_order_and_labels(f, rnd: random.Random) -> None:
    base = certify(parse_spec(f.text), None, 5.0, routes=THEOREM3_ROUTES)
    blocks = f.text.split("[[agent]]")
    head, agents = blocks[0], blocks[1:]
    rnd.shuffle(agents)
    shuffled = head + "".join("[[agent]]" + b for b in agents)
    new_ids = rnd.sample(range(100, 1000), len(f.ids))
    relabelled = relabel(shuffled, dict(zip(f.ids, new_ids)))
    other = certify(parse_spec(relabelled), None, 5.0, routes=THEOREM3_ROUTES)
    assert other.verdict == base.verdict
    assert len(other.reasons) == len(base.reasons)
    rates = sorted(round(a.rate.tightened or 0, 12) for a in base.agents)
    assert rates == sorted(round(a.rate.tightened or 0, 12) for a in other.agents)
