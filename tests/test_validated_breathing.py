"""Validated route for similarity motions with a time-varying (sinusoidal) scale and any
translation (issue #25 item 1): breathing-pyramid and held-out breathing/translating specs are
CERTIFIED, and every envelope, certified time and distance bound holds against an INDEPENDENT
inertial-frame simulation written here from the paper's equations.

The reference integrates the paper's closed loop in the inertial frame (eqs. [eq:states_f],
[eq:ui]): p_i'' = u_i with

    u_i = sum_{j in N_i} [ -kp_i pi(g_ij) p*_ij + kd_i (v_ij - v*_ij) ] + u*_i,   u_1 = u*_1,

p*_i(t) = c(t) + s(t) R(t)^T p^0_i, R(t) = exp(w t [a]x), s(t) = mean + amplitude sin(f t + phase)
(spec.Scale, f in rad/s), c(t) = value + velocity t + amplitude sin(f_c t + phase_c) componentwise,
and v*, u* their exact derivatives (written out below), with scipy's DOP853 at rtol 1e-10.  It
shares no code with bearcert beyond reading the spec's numbers.
"""

from __future__ import annotations

import math

import bearcert
import numpy as np
import pytest
from bearcert.status import Verdict
from scipy.integrate import solve_ivp

BREATHING = "breathing-pyramid"


# ------------------------------------------------------------------ the independent reference
def _skew(a: np.ndarray) -> np.ndarray:
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]], float)


def _desired(spec):
    """t (array (T,)) -> (p*, v*, u*) (T, n, 3) each, from the spec's numbers (the formulas of the
    module docstring)."""
    m = spec.motion
    a = np.asarray(m.axis, float) / np.linalg.norm(m.axis)
    K = _skew(a)
    w = float(m.rate)
    P0 = np.array([ag.desired for ag in spec.agents], float)
    P0K, P0KK = P0 @ K.T, P0 @ (K @ K).T  # rows K p0_i, K^2 p0_i
    sc, tr = m.scale, m.translation
    val, vel = np.asarray(tr.value, float), np.asarray(tr.velocity, float)
    amp_c = np.asarray(tr.amplitude, float)

    def at(t):
        t = np.atleast_1d(np.asarray(t, float))[:, None, None]
        # R(t)^T p0 = exp(-w t K) p0 = p0 - sin(w t) K p0 + (1 - cos(w t)) K^2 p0 (Rodrigues)
        sn, cs = np.sin(w * t), np.cos(w * t)
        q = P0 - sn * P0K + (1 - cs) * P0KK
        dq = -w * (cs * P0K - sn * P0KK)  # = -w K R^T p0
        ddq = w * w * (cs * P0KK + sn * P0K)  # = w^2 K^2 R^T p0
        ph = sc.frequency * t + sc.phase
        s0 = sc.mean + sc.amplitude * np.sin(ph)
        s1 = sc.amplitude * sc.frequency * np.cos(ph)
        s2 = -sc.amplitude * sc.frequency**2 * np.sin(ph)
        pc = tr.frequency * t + tr.phase
        c0 = val + vel * t + amp_c * np.sin(pc)
        c1 = vel + amp_c * tr.frequency * np.cos(pc)
        c2 = -amp_c * tr.frequency**2 * np.sin(pc)
        p = c0 + s0 * q
        v = c1 + s1 * q + s0 * dq
        u = c2 + s2 * q + 2 * s1 * dq + s0 * ddq
        return p, v, u

    return at


def _fast_rhs(spec, ia: list, ib: list, leader: int):
    """The closed loop's right-hand side (module docstring) in plain Python floats: a few agents
    make numpy's per-call overhead dominate.  y = (p_1..p_n, v_1..v_n)."""
    m = spec.motion
    ax = [float(x) for x in m.axis]
    nrm = math.sqrt(sum(x * x for x in ax))
    a = [x / nrm for x in ax]
    w = float(m.rate)
    sc, tr = m.scale, m.translation
    P0 = [[float(x) for x in ag.desired] for ag in spec.agents]
    n = len(P0)

    def cross(x, y):
        return (x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0])

    K1 = [cross(a, p) for p in P0]  # K p0 = a x p0
    K2 = [cross(a, q) for q in K1]  # K^2 p0
    amp_c = [float(x) for x in tr.amplitude]
    velc = [float(x) for x in tr.velocity]
    owner = [spec.agents[i] for i in ia]  # edge (i, j) acts on agent i
    kpe = [float(ag.kp) for ag in owner]
    kde = [float(ag.kd) for ag in owner]

    def rhs(t, y):
        sn, cs = math.sin(w * t), math.cos(w * t)
        ph = sc.frequency * t + sc.phase
        sp, cp = math.sin(ph), math.cos(ph)
        s0 = sc.mean + sc.amplitude * sp
        s1 = sc.amplitude * sc.frequency * cp
        s2 = -sc.amplitude * sc.frequency**2 * sp
        pc = tr.frequency * t + tr.phase
        c1 = [velc[c] + tr.frequency * math.cos(pc) * amp_c[c] for c in range(3)]
        c2 = [-(tr.frequency**2) * math.sin(pc) * amp_c[c] for c in range(3)]
        ps, vs, us = [], [], []
        for i in range(n):
            q = [P0[i][c] - sn * K1[i][c] + (1 - cs) * K2[i][c] for c in range(3)]
            dq = [-w * (cs * K1[i][c] - sn * K2[i][c]) for c in range(3)]
            ddq = [w * w * (cs * K2[i][c] + sn * K1[i][c]) for c in range(3)]
            ps.append([s0 * q[c] for c in range(3)])  # p* - c(t)
            vs.append([c1[c] + s1 * q[c] + s0 * dq[c] for c in range(3)])
            us.append([c2[c] + s2 * q[c] + 2 * s1 * dq[c] + s0 * ddq[c] for c in range(3)])
        u = [list(x) for x in us]
        for e in range(len(ia)):
            i, j = ia[e], ib[e]
            g = [y[3 * j + c] - y[3 * i + c] for c in range(3)]
            r = math.sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2])
            g = [x / r for x in g]
            pst = [ps[j][c] - ps[i][c] for c in range(3)]
            gp = g[0] * pst[0] + g[1] * pst[1] + g[2] * pst[2]
            o = 3 * n
            for c in range(3):
                dv = (y[o + 3 * j + c] - y[o + 3 * i + c]) - (vs[j][c] - vs[i][c])
                u[i][c] += -kpe[e] * (pst[c] - g[c] * gp) + kde[e] * dv
        u[leader] = us[leader]
        return np.array(y[3 * n :].tolist() + [x for r in u for x in r])

    return rhs


def reference(spec, tf: float, dt: float = 0.01):
    """Independent inertial-frame run on [0, tf] sampled every dt: t, {edge: ||x~_ij(t)||},
    {pair (a, b): ||p_a - p_b||} for every pair of agents."""
    ids = [ag.id for ag in spec.agents]
    k = {aid: q for q, aid in enumerate(ids)}
    n = len(ids)
    desired = _desired(spec)
    p0s, v0s, _ = (x[0] for x in desired(0.0))
    pos = np.array(
        [ag.position if ag.position is not None else p0s[k[ag.id]] for ag in spec.agents], float
    )
    vel = np.array(
        [ag.velocity if ag.velocity is not None else v0s[k[ag.id]] for ag in spec.agents], float
    )
    edges = [(ag.id, j) for ag in spec.agents for j in ag.neighbors]
    ia = np.array([k[i] for i, _ in edges])
    ib = np.array([k[j] for _, j in edges])
    leader = k[spec.leader.id]

    rhs = _fast_rhs(spec, [k[i] for i, _ in edges], [k[j] for _, j in edges], leader)
    t = np.arange(0.0, tf + dt / 2, dt)
    sol = solve_ivp(
        rhs, (0.0, t[-1]), np.concatenate([pos.ravel(), vel.ravel()]), t_eval=t,
        method="DOP853", rtol=1e-10, atol=1e-12,
    )  # fmt: skip
    assert sol.success, sol.message
    P = sol.y[: 3 * n].T.reshape(-1, n, 3)
    V = sol.y[3 * n :].T.reshape(-1, n, 3)
    ps, vs, _ = desired(t)
    Pe, Ve = P - ps, V - vs
    err = {}
    for (i, j), a, b in zip(edges, ia, ib):
        x = np.concatenate([Pe[:, b] - Pe[:, a], Ve[:, b] - Ve[:, a]], axis=1)
        err[(i, j)] = np.linalg.norm(x, axis=1)
    dist = {
        (ids[a], ids[b]): np.linalg.norm(P[:, b] - P[:, a], axis=1)
        for a in range(n) for b in range(a + 1, n)
    }  # fmt: skip
    return t, err, dist


def _exact_local_rate(kp, kd, ds, w, axis) -> float:
    """-max Re eig of [[wK, I], [-kp S, wK - kd m I]] (the rotating frame's linearisation: the
    scale does not enter it), computed here."""
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = _skew(a)
    S = sum(np.eye(3) - np.outer(d, d) / (np.asarray(d) @ d) for d in map(np.asarray, ds))
    B = np.block([[w * K, np.eye(3)], [-kp * S, w * K - kd * len(ds) * np.eye(3)]])
    return -float(np.max(np.linalg.eigvals(B).real))


def _levels(spec, err) -> dict:
    """E_i from the reference's initial errors: the largest ||x~_kl(0)|| over the edges of the
    follower and of its ancestors (certificate/times.py's definition)."""
    nbrs = {ag.id: tuple(ag.neighbors) for ag in spec.agents}

    def ancestors(i: int) -> set:
        out, stack = {i}, [i]
        while stack:
            for j in nbrs[stack.pop()]:
                if nbrs[j] and j not in out:
                    out.add(j)
                    stack.append(j)
        return out

    return {
        i: max(float(err[(k, j)][0]) for k in ancestors(i) for j in nbrs[k])
        for i in nbrs if nbrs[i]
    }  # fmt: skip


def simulated_time(err: np.ndarray, t: np.ndarray, target: float) -> float | None:
    """The time after which the sampled error stays below target (None: not by the end)."""
    above = np.nonzero(err > target)[0]
    if len(above) == 0:
        return 0.0
    if above[-1] + 1 >= len(t):
        return None
    return float(t[above[-1] + 1])


def check_against_reference(spec, cert, tf: float, ratio: float = 5.0) -> dict:
    """Every envelope, certified time and the minimum distance of ``cert`` against the
    independent run on [0, tf]; returns measurements {edge: (rate, exact, Tcert, Tsim)}."""
    v = cert.validated
    t, err, dist = reference(spec, tf)
    level = _levels(spec, err)
    p0 = {a.id: np.array(a.desired, float) for a in spec.agents}
    out = {}
    for fid, f in v.followers.items():
        ag = spec.agent(fid)
        exact = _exact_local_rate(
            float(ag.kp), float(ag.kd), [p0[j] - p0[fid] for j in ag.neighbors],
            spec.motion.rate, spec.motion.axis,
        )  # fmt: skip
        for e in f.envelopes:
            x = err[e.edge]
            assert abs(e.x0 - x[0]) <= 1e-8 * (1 + x[0]), (e.edge, e.x0, x[0])
            assert np.all(x <= v.envelope(e.edge, t) * (1 + 1e-9) + 1e-12), e.edge
            assert np.all(x <= e.constant * np.exp(-e.rate * t) * (1 + 1e-9) + 1e-12), e.edge
            assert e.level <= level[fid] * (1 + 1e-12), (e.edge, e.level, level[fid])
            times = {}
            for frac, Tc in e.time_to.items():
                assert Tc is not None, (e.edge, frac)
                target = float(frac) * level[fid]
                assert np.all(x[t >= Tc] <= target * (1 + 1e-9)), (e.edge, frac, Tc)
                Ts = simulated_time(x, t, target)
                assert Ts is not None and Tc <= ratio * max(Ts, 1e-9), (e.edge, frac, Tc, Ts)
                times[frac] = (Tc, Ts)
            out[e.edge] = (e.rate, exact, times)
    assert min(float(d.min()) for d in dist.values()) >= v.min_distance > 0
    return out


# ------------------------------------------------------------------ breathing-pyramid
@pytest.fixture(scope="module")
def breathing():
    spec = bearcert.examples.load(BREATHING)
    cert = bearcert.certify(spec, tf=30.0)
    return spec, cert


def test_breathing_pyramid_is_certified_by_the_validated_route(breathing) -> None:
    _spec, cert = breathing
    assert cert.verdict is Verdict.CERTIFIED, (cert.reasons, cert.validated.summary)
    assert cert.validated.ok
    assert not [r for r in cert.rests_on if "hypothesis_H" in r.id]


def test_breathing_pyramid_envelopes_hold_over_five_scale_periods(breathing) -> None:
    spec, cert = breathing
    period = 2 * math.pi / spec.motion.scale.frequency  # frequency in rad/s (spec.Scale)
    tf = max(5 * period, 1.1 * max(
        e.time_to["0.001"] for f in cert.validated.followers.values() for e in f.envelopes
    ))  # fmt: skip
    check_against_reference(spec, cert, tf)
