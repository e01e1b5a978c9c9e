"""Issue #12: the validated route on real specs, checked against an independent simulator.

The reference is written here from the paper, in the ORIGINAL (inertial) frame: double
integrators p_i'' = u_i with the control law [eq:ui]
    u_i = sum_j [-kp_i pi(g_ij) p*_ij(t) + kd_i (v_ij - v*_ij)] + u*_i,
the desired motion p*_i(t) = R(t)^T p*_i(0), R(t) = exp(w t [a]x) (Rodrigues), and the leader on
its desired trajectory; solve_ivp DOP853 at rtol 1e-11.  It shares no code with bearcert's
simulator or with the rotating-frame system of the validated route.
"""

from __future__ import annotations

import bearcert
import numpy as np
import pytest
from bearcert import examples
from bearcert.status import Evidence, Status, Verdict
from hypothesis import HealthCheck, given, settings
from scipy.integrate import solve_ivp

from .strategies import formations


def _rot_T(axis, w, t):
    """R(t)^T for R(t) = exp(w t [a]x)."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    th = w * t
    R = np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * (K @ K)
    return R.T, K


def reference(spec, tf: float, n: int = 4001, *, pairs: bool = False):
    """Independent closed-loop simulation; returns t, {edge: ||x~_ij(t)||} and the distances
    {(i, j): ||p_j(t) - p_i(t)||} of every edge (``pairs``: of every pair of agents, and
    {(i, j, k): distance of agent k to the segment p_i p_j} for every edge (i, j) and k != i, j).  The
    constant translation c is subtracted exactly (Fractions) before integrating: the dynamics
    are invariant under it, and a translation of 1e6 would otherwise cost 1e-10 of resolution."""
    from fractions import Fraction

    m = spec.motion
    assert m.kind == "similarity" and m.scale.amplitude == 0 and m.translation.kind == "constant"
    s0 = m.scale.mean
    ids = [a.id for a in spec.agents]
    k = {aid: q for q, aid in enumerate(ids)}
    P0 = np.array([a.desired for a in spec.agents], float) * s0  # relative to c
    c = [Fraction(x) for x in m.translation.value]
    pos = np.array(
        [
            [float(Fraction(x) - c[q]) for q, x in enumerate(a.position)]
            if a.position is not None
            else P0[k[a.id]]
            for a in spec.agents
        ],
        float,
    )
    _, K = _rot_T(m.axis, m.rate, 0.0)
    w = m.rate
    I3, KK = np.eye(3), K @ K

    def desired(t):
        RT = (I3 + np.sin(w * t) * K + (1 - np.cos(w * t)) * KK).T  # _rot_T(m.axis, w, t)
        p = P0 @ RT.T
        v = -w * (p @ K.T)  # d/dt R^T p0 = -w K R^T p0
        a = -w * (v @ K.T)
        return p, v, a

    _, v0s, _ = desired(0.0)
    vel = np.array(
        [a.velocity if a.velocity is not None else v0s[k[a.id]] for a in spec.agents], float
    )
    edges = [(a.id, j) for a in spec.agents for j in a.neighbors]
    leader = k[spec.leader.id]
    # per edge (i, j): the rows of i and j and the gains of i, as arrays (one vectorised rhs)
    ea = np.array([k[i] for i, _ in edges], int)
    eb = np.array([k[j] for _, j in edges], int)
    kp = np.array([float(spec.agent(i).kp) for i, _ in edges])[:, None]
    kd = np.array([float(spec.agent(i).kd) for i, _ in edges])[:, None]

    def rhs(t, y):
        p = y[: 3 * len(ids)].reshape(-1, 3)
        v = y[3 * len(ids) :].reshape(-1, 3)
        ps, vs, us = desired(t)
        q = p[eb] - p[ea]
        g = q / np.linalg.norm(q, axis=1)[:, None]
        pstar = ps[eb] - ps[ea]
        gp = np.sum(g * pstar, axis=1)[:, None]  # g^T p*_ij
        u = us.copy()
        np.add.at(u, ea, -kp * (pstar - g * gp) + kd * ((v[eb] - v[ea]) - (vs[eb] - vs[ea])))
        u[leader] = us[leader]
        return np.concatenate([v.ravel(), u.ravel()])

    t = np.linspace(0.0, tf, n)
    sol = solve_ivp(
        rhs, (0, tf), np.concatenate([pos.ravel(), vel.ravel()]), t_eval=t, method="DOP853",
        rtol=1e-11, atol=1e-13,
    )  # fmt: skip
    assert sol.status == 0
    p = sol.y[: 3 * len(ids)].T.reshape(len(t), -1, 3)
    v = sol.y[3 * len(ids) :].T.reshape(len(t), -1, 3)
    out = {}
    ps = np.stack([desired(x)[0] for x in t])
    vs = np.stack([desired(x)[1] for x in t])
    for i, j in edges:
        dp = (p[:, k[j]] - p[:, k[i]]) - (ps[:, k[j]] - ps[:, k[i]])
        dv = (v[:, k[j]] - v[:, k[i]]) - (vs[:, k[j]] - vs[:, k[i]])
        out[(i, j)] = np.sqrt(np.sum(dp**2 + dv**2, axis=1))
    which = [(a, b) for q, a in enumerate(ids) for b in ids[q + 1 :]] if pairs else edges
    dist = {(i, j): np.linalg.norm(p[:, k[j]] - p[:, k[i]], axis=1) for i, j in which}
    if pairs:
        for i, j in edges:
            d = p[:, k[j]] - p[:, k[i]]
            for c in ids:
                if c in (i, j):
                    continue
                w = p[:, k[c]] - p[:, k[i]]
                lam = np.clip(np.sum(w * d, axis=1) / np.sum(d * d, axis=1), 0.0, 1.0)
                dist[(i, j, c)] = np.linalg.norm(w - lam[:, None] * d, axis=1)
    return t, out, dist


@pytest.fixture(scope="module")
def pyramid(paper_pyramid_tf30):
    spec = examples.load("paper-pyramid")
    cert = paper_pyramid_tf30  # certify(spec, tf=30.0), once per session (tests/conftest.py)
    assert cert.spec == spec
    return spec, cert, reference(spec, 500.0)


def _exact_local_rate(kp, kd, ds, w, axis):
    """-max Re eig of [[wK, I], [-kp S, wK - kd m I]] (MATH of the rotating frame), computed here."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    S = sum(np.eye(3) - np.outer(d, d) / (np.asarray(d) @ d) for d in map(np.asarray, ds))
    B = np.block([[w * K, np.eye(3)], [-kp * S, w * K - kd * len(ds) * np.eye(3)]])
    return -float(np.max(np.linalg.eigvals(B).real))


def test_pyramid_is_certified_with_assumption3_for_all_t(pyramid) -> None:
    _spec, cert, _ref = pyramid
    assert cert.verdict is Verdict.CERTIFIED, cert.reasons
    a3 = [h for h in cert.hypotheses if h.name.startswith("Assumption 3 for all t")]
    # one row for collisions (every pair) and one for occlusions (line of sight), #22.1
    assert [h.name.split(",")[1].split()[0] for h in a3] == ["collisions", "occlusions"]
    assert all(h.status is Status.HOLDS and h.evidence is Evidence.VALIDATED for h in a3)
    assert not [r for r in cert.rests_on if "hypothesis_H" in r.id]  # replaced by the route


def test_pyramid_validated_rate_at_least_half_the_exact_local_rate(pyramid) -> None:
    spec, cert, _ref = pyramid
    p0 = {a.id: np.array(a.desired) for a in spec.agents}
    for a in cert.agents:
        ag = spec.agent(a.id)
        exact = _exact_local_rate(
            float(ag.kp), float(ag.kd), [p0[j] - p0[a.id] for j in ag.neighbors],
            spec.motion.rate, spec.motion.axis,
        )  # fmt: skip
        assert a.rate.validated is not None and a.rate.validated >= 0.5 * exact, (a.id, exact)


def test_pyramid_envelopes_hold_against_an_independent_simulation(pyramid) -> None:
    _spec, cert, (t, ref, dist) = pyramid
    v = cert.validated
    for f in v.followers.values():
        for e in f.envelopes:
            err = ref[e.edge]
            bound = v.envelope(e.edge, t)
            assert np.all(err <= bound * (1 + 1e-9) + 1e-12), e.edge
            single = e.constant * np.exp(-e.rate * t)
            assert np.all(err <= single * (1 + 1e-9) + 1e-12), e.edge
            assert abs(e.x0 - err[0]) <= 1e-9 * (1 + err[0])
    assert min(float(d.min()) for d in dist.values()) >= v.min_distance


def test_pyramid_certified_time_to_converge_sound_and_within_3x(pyramid) -> None:
    _spec, cert, (t, ref, _d) = pyramid
    for f in cert.validated.followers.values():
        for e in f.envelopes:
            err = ref[e.edge]
            # times relative to E_i, the largest initial edge error of i and its ancestors
            level = max(ref[x][0] for x in ref if x[0] <= e.edge[0])  # the path 4 -> 3 -> 2 -> 1
            assert e.level <= level * (1 + 1e-12) and e.level >= level * (1 - 1e-9)
            for frac, T in e.time_to.items():
                assert T is not None
                after = t >= T
                assert np.all(err[after] <= float(frac) * level * (1 + 1e-9)), (e.edge, frac)
                above = np.nonzero(err > float(frac) * level)[0]
                simulated = t[above[-1] + 1]
                assert 3 * simulated >= T, (e.edge, frac, T, simulated)


def test_json_fields_of_the_validated_route(capsys) -> None:
    import json

    from bearcert.cli import main

    assert main(["certify", "--json", "--quiet", "--tf", "30"]) == 0
    out = json.loads(capsys.readouterr().out)
    for a in out["followers"]:
        assert a["rate"]["validated"] > 0
        env = a["validated_envelope"]
        assert env and all(set(e) == {"edge", "rate", "constant", "method"} for e in env)
    for f in out["time_to_converge"]["followers"]:
        assert set(f["certified"]) == {"0.01", "0.001"}


def test_routes_option_skips_the_validated_route() -> None:
    cert = bearcert.certify(examples.load("paper-pyramid"), tf=10.0, routes=("tightened",))
    assert cert.validated is None and all(a.rate.validated is None for a in cert.agents)
    assert cert.verdict is Verdict.SUPPORTED  # Assumption 3 by simulation only, H undecided
    assert any("hypothesis_H" in r.id for r in cert.rests_on)


def test_time_varying_scale_applies_and_expressions_fall_back_in_one_line() -> None:
    """A sinusoidal scale is in the route since issue #25 item 1 (tests/test_validated_breathing.py
    certifies it against an independent simulation); an expression motion still falls back."""
    from bearcert.certificate.validated import applicable
    from bearcert.model.formation import Formation

    assert applicable(Formation(examples.load("breathing-pyramid"))) is None
    why = applicable(Formation(examples.load("orbit-expr")))
    assert why is not None and "not a similarity motion" in why and "\n" not in why


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(formations(max_agents=4, admissible=True))
def test_soundness_of_the_validated_envelope(f) -> None:
    """Whenever the validated route succeeds on a random formation, the independent simulation
    stays under its envelopes and never gets closer than its distance bound (3 formations here,
    30 in the slow tier: the default tier stays near 10 minutes)."""
    _validated_envelope_is_sound(f)


@pytest.mark.slow
@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(formations(max_agents=4, admissible=True))
def test_soundness_of_the_validated_envelope_many(f) -> None:
    _validated_envelope_is_sound(f)


def _validated_envelope_is_sound(f) -> None:
    spec = bearcert.parse_spec(f.text)
    m = spec.motion
    if m.scale.amplitude != 0 or m.translation.kind != "constant":
        spec = bearcert.Spec(
            spec.name,
            spec.description,
            bearcert.Motion("similarity", m.axis, m.rate),
            spec.agents,
            spec.source_sha256,
        )
    from bearcert.certificate.ratecert import analyse_rates
    from bearcert.certificate.validated import validated_group
    from bearcert.model.formation import Formation

    model = Formation(spec)
    if not model.structure.leader_follower:
        return
    _, rows = analyse_rates(spec, model=model)
    _hyps, v = validated_group(model, rows, budget=2000)  # work units (paper-pyramid: 1272)
    if not v.ok:
        return
    tf = min(
        200.0,
        max(40.0, max(e.time_to["0.01"] or 0 for f_ in v.followers.values() for e in f_.envelopes)),
    )
    t, ref, dist = reference(spec, tf, n=1501, pairs=True)
    for fol in v.followers.values():
        for e in fol.envelopes:
            assert np.all(ref[e.edge] <= v.envelope(e.edge, t) * (1 + 1e-9) + 1e-12), e.edge
    # every pair of agents (#22.1), and every third agent off every sensing segment
    assert min(float(d.min()) for key, d in dist.items() if len(key) == 2) >= v.min_distance
    sight = [float(d.min()) for key, d in dist.items() if len(key) == 3]
    if sight and v.sight_radius is not None:
        assert min(sight) >= v.sight_radius
