"""Theorem 3 rates, cascade bounds and the exact local rate (issue #5)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from bearcert import examples
from bearcert.certificate.ratecert import analyse_rates
from bearcert.cli import main
from bearcert.model.rates import cascade, local_rate
from bearcert.model.trajectory import DesiredTrajectory
from scipy.integrate import solve_ivp

from .helpers import assert_close


def test_paper_pyramid_agent2_printed_rate_by_hand() -> None:
    w = 0.4
    T, rows = analyse_rates(examples.load("paper-pyramid"), math.pi / w)
    r2 = next(r for r in rows if r.agent == 2)
    kp, kd, m = 3.0, 10.0, 1
    # constants by hand: P's eigenvalues, lambda_Sigma, mu (Sigma level), gamma (paper route), c (Lemma A2)
    lam1, lam2 = (1 - 1 / (kd * m)) / 2, (1 + 1 / (kd * m)) / 2
    lam_sigma = 1.0  # ||blkdiag(pi, I)|| = 1
    mu = 0.5  # half a turn of a bearing in the rotation plane: avg pi = diag(1/2, 1/2, 1)
    c1, c2, c3 = kd - 1 / kd, kp / 2, kp / kd
    lam_M = (c1 * c3 - c2**2) / (c1 + c3)
    d = 1.0  # ||p21*|| = 1 for all t
    x0 = r2.pe.x0_norm  # the initial error, checked next by hand
    p_err = np.array([1.0, -2.0, -1.0]) - np.array([0.0, -1.0, 0.0])  # p21(0) - p21*(0)
    v_err = np.array([0.0, -1.0, 0.0]) - np.array(
        [-0.4, 0.0, 0.0]
    )  # v21(0) - v21*(0) (v2*(0) = w e_x)
    assert_close(x0, math.sqrt(p_err @ p_err + v_err @ v_err), what="||x~21(0)||")
    r = math.sqrt(lam2 / lam1) * x0
    gamma = lam_M * min(1.0, d * d / (r + d) ** 2)
    c_A2 = (
        m
        * max(np.linalg.eigvalsh([[kp**2, kd * kp], [kd * kp, kd**2 + 1]]))
        / min(np.linalg.eigvalsh([[c3, c2], [c2, c1]]))
    )
    rho = lam2 / (mu * T * gamma)
    sigma = 1 / ((1 + rho) * (1 + rho * c_A2 * T**2 * gamma * lam_sigma))
    assert_close(r2.printed.rate, sigma / (2 * T), rtol=1e-9, what="as-printed rate of agent 2")
    assert_close(
        r2.printed.overshoot, math.sqrt(lam2 / (lam1 * (1 - sigma))), rtol=1e-12, what="overshoot"
    )


@pytest.mark.parametrize("name", ["paper-pyramid", "lff-5", "breathing-pyramid", "orbit-expr"])
def test_tightened_dominates_printed_and_nothing_beats_reality(name: str) -> None:
    _, rows = analyse_rates(examples.load(name))
    for r in rows:
        assert r.tightened.rate >= r.printed.rate
        assert 0 < r.printed.rate <= r.local.rate
        assert 0 < r.tightened.rate <= r.local.rate
        assert r.cascade_printed <= r.printed.rate and r.cascade_tightened <= r.tightened.rate


def test_cascade_non_increasing_along_the_path() -> None:
    _, rows = analyse_rates(examples.load("paper-pyramid"))
    cp = [r.cascade_printed for r in sorted(rows, key=lambda r: r.agent)]
    ct = [r.cascade_tightened for r in sorted(rows, key=lambda r: r.agent)]
    assert cp[0] >= cp[1] >= cp[2] and ct[0] >= ct[1] >= ct[2]
    # equal own rates b: the printed rule gives b / 2^(i-2) (Proposition)
    rates = cascade(
        [1, 2, 3, 4, 5],
        {1: (), 2: (1,), 3: (2,), 4: (3,), 5: (4,)},
        1,
        dict.fromkeys(range(2, 6), 1.0),
        False,
    )
    assert [rates[i] for i in range(2, 6)] == [1.0, 0.5, 0.25, 0.125]


def test_exact_local_rate_matches_monodromy() -> None:
    tr = DesiredTrajectory(examples.load("paper-pyramid"))
    for agent in (2, 4):
        exact = local_rate(tr, agent, 3.0, 10.0)
        edges = [e for e in tr.edges if e.i == agent]
        P = tr.period

        def rhs(t, y):
            g = tr.bearings(np.array([t]), edges)[0, 0]
            pi = np.eye(3) - np.outer(g, g)
            Y = y.reshape(6, 6)
            return np.vstack([Y[3:], -3.0 * pi @ Y[:3] - 10.0 * Y[3:]]).ravel()

        sol = solve_ivp(rhs, (0, P), np.eye(6).ravel(), rtol=1e-11, atol=1e-13, method="DOP853")
        mono = -math.log(max(abs(np.linalg.eigvals(sol.y[:, -1].reshape(6, 6))))) / P
        assert_close(exact.rate, mono, rtol=1e-5, what=f"local rate agent {agent}")
    # the paper's Section 5: agent 2 converges fastest, agent 4 slowest
    assert local_rate(tr, 2, 3.0, 10.0).rate > local_rate(tr, 4, 3.0, 10.0).rate


def test_rates_cli_json(capsys) -> None:
    assert main(["rates", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [f["id"] for f in out["followers"]] == [2, 3, 4]
    assert all(0 < f["ratio_certified_over_exact"] <= 1 for f in out["followers"])


def test_static_pyramid_has_no_certified_rate(capsys) -> None:
    assert main(["rates", "--example", "static-pyramid"]) == 1


@pytest.mark.parametrize("name", ["paper-pyramid", "lff-5"])
def test_cascade_envelopes_match_cascade_rates_and_hold_in_simulation(name: str) -> None:
    from bearcert.model.simulate import simulate

    spec = examples.load(name)
    _, rows = analyse_rates(spec)
    sim = simulate(spec, 40.0, samples=801)
    for r in rows:
        assert r.envelopes and all(e.edge[0] == r.agent for e in r.envelopes)
        assert min(e.rate for e in r.envelopes) == pytest.approx(r.cascade_tightened, rel=0.011)
        for e in r.envelopes:
            err = sim.edge_error(*e.edge)
            assert e(np.zeros(1))[0] >= err[0]  # the envelope starts above the initial error
            assert np.all(err <= e(sim.t))  # evidence for hypothesis H on this formation


def _cascade_by_ancestor_sets(order, neighbors, leader, own, tightened):
    """The Proposition's recursion written out with explicit ancestor sets (the reference)."""
    from bearcert.tolerances import RATE_TIE_FACTOR, RATE_TIE_RTOL

    anc, rates = {leader: set()}, {}
    for i in order:
        if i == leader:
            continue
        a = set()
        for j in neighbors[i]:
            if j != leader:
                a |= {j} | anc[j]
        anc[i] = a
        if not a:
            rates[i] = own[i]
            continue
        up = min(rates[k] for k in a)
        if tightened:
            r = min(own[i], up)
            rates[i] = r if abs(own[i] - up) > RATE_TIE_RTOL * r else RATE_TIE_FACTOR * r
        else:
            rates[i] = 0.5 * min(own[i], up)
    return rates


def test_cascade_running_minimum_equals_ancestor_sets() -> None:
    """The linear-cost cascade (running minimum) gives the ancestor-set recursion's rates on
    random leader-follower graphs, ties included."""
    import random

    from bearcert.model.rates import cascade

    rng = random.Random(7)
    for trial in range(200):
        n = rng.randint(2, 25)
        order = list(range(1, n + 1))
        neighbors = {1: ()}
        for i in order[1:]:
            k = rng.randint(1, min(3, i - 1))
            neighbors[i] = tuple(rng.sample(range(1, i), k))
        choices = [0.05, 0.1, 0.2, 0.3]
        own = {i: rng.choice(choices) * (1 + rng.random() * (trial % 2)) for i in order[1:]}
        for tight in (True, False):
            assert cascade(order, neighbors, 1, own, tight) == _cascade_by_ancestor_sets(
                order, neighbors, 1, own, tight
            )


def test_best_tightened_is_the_scalar_loop_choice() -> None:
    """The vectorised window choice equals the per-window loop (first strictly best candidate)
    on random constants, including non-PE windows, ties and near-underflow rates."""
    import random

    from bearcert.model.rates import best_tightened, theorem3_tightened

    rng = random.Random(5)
    for trial in range(300):
        lam1, lam2 = rng.uniform(0.1, 2), rng.uniform(2, 50)
        lam_sigma = rng.uniform(1, 3)
        gamma, c = 10 ** rng.uniform(-6, 0), 10 ** rng.uniform(-2, 3)
        windows = sorted(rng.uniform(0.01, 30) for _ in range(rng.randint(1, 40)))
        mus = [rng.choice([0.0, -1e-9, rng.uniform(1e-6, 1)]) for _ in windows]
        if trial % 7 == 0 and len(windows) > 1:
            windows[1], mus[1] = windows[0], mus[0]  # a tie
        if trial % 11 == 0:
            gamma = 1e-200  # rates near or below float resolution
        want = None
        for T, mu in zip(windows, mus):
            if mu <= 0:
                continue
            cand = theorem3_tightened(lam1, lam2, lam_sigma, mu, T, gamma, c)
            if want is None or cand.rate > want.rate:
                want = cand
        assert best_tightened(lam1, lam2, lam_sigma, mus, windows, gamma, c) == want
