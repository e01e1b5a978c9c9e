"""Tests of region.py (coupling constants, ExpPoly, combine) and of the compositional entry test
(compose.py) at t0 = 0, against an independent float simulation of the full nonlinear
rotating-frame system (RHS written here from docs/validated.md, not taken from bearcert)."""

import math
from fractions import Fraction as Fr

import numpy as np
import pytest
from bearcert.model.validated import compose as cp
from bearcert.model.validated import region as rg
from bearcert.model.validated.lyapunov import sqrt_up
from bearcert.model.validated.region import (
    ExpPoly,
    Formation,
    certify_formation,
    combine,
    single_exponential,
)
from scipy.integrate import solve_ivp

R3 = 0.8660254037844386
W = Fr(2, 5)


# ------------------------------------------------------------------ independent simulator


def Kmat(axis):
    a = np.asarray([float(x) for x in axis])
    a = a / np.linalg.norm(a)
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


def make_rhs(form):
    fol = list(form.followers)
    idx = {i: k for k, i in enumerate(fol)}
    K = Kmat(form.axis)
    w, s = float(form.omega), float(form.s)

    def get(Zv, j):
        if j == 0:
            return np.zeros(3), np.zeros(3)
        k = idx[j]
        return Zv[6 * k : 6 * k + 3], Zv[6 * k + 3 : 6 * k + 6]

    def rhs(t, Zv):
        out = np.empty_like(Zv)
        for i in fol:
            yi, ui = get(Zv, i)
            acc = w * K @ ui
            for j in form.parents[i]:
                yj, uj = get(Zv, j)
                q = s * np.array([float(x) for x in form.d[(i, j)]]) + yj - yi
                Pq = np.eye(3) - np.outer(q, q) / q.dot(q)
                acc = acc + float(form.kp[i]) * Pq @ (yj - yi) + float(form.kd[i]) * (uj - ui)
            k = idx[i]
            out[6 * k : 6 * k + 3] = w * K @ yi + ui
            out[6 * k + 3 : 6 * k + 6] = acc
        return out

    return rhs, get


def simulate(form, Z0, T=200.0, n=4001):
    rhs, get = make_rhs(form)
    ts = np.linspace(0, T, n)
    scale = max(np.max(np.abs(Z0)), 1e-300)
    sol = solve_ivp(rhs, (0, T), Z0, t_eval=ts, rtol=1e-11, atol=1e-13 * scale, method="DOP853")
    assert sol.success
    errs = {}
    for i, j in form.edges():
        vals = []
        for k in range(len(ts)):
            yi, ui = get(sol.y[:, k], i)
            yj, uj = get(sol.y[:, k], j)
            vals.append(math.sqrt(np.sum((yj - yi) ** 2) + np.sum((uj - ui) ** 2)))
        errs[(i, j)] = np.array(vals)
    return ts, errs, sol


def paper_form():
    des = {0: (0, 0, 0), 2: (0, 1, 0), 3: (R3, 0.5, 0), 4: (0.5, R3, 1)}
    return Formation.from_positions(
        des, {2: (0,), 3: (2,), 4: (3,)}, 3, 10, 1, W, (0, 0, 1), followers=(2, 3, 4)
    ), des


def paper_z0(form, des):
    """z_i(0) from the paper's initial conditions (docs/validated.md), leader at rest at p*_1."""
    p0 = {2: (-1, 2, 1), 3: (-2, -1, -1), 4: (-0.5, -0.5, 1)}
    v0 = {2: (0, 1, 0), 3: (1, 0, 0), 4: (1, 0, -1)}
    K = Kmat(form.axis)
    Z = []
    for i in form.followers:
        e = np.array(p0[i], float) - np.array(des[i], float)
        u = np.array(v0[i], float) + float(form.omega) * float(form.s) * K @ np.array(des[i], float)
        Z += list(e) + list(u)
    return np.array(Z)


def beta_upper(P, z) -> Fr:
    """Upper bound of sqrt(z^T P z), exact rationals (written here)."""
    z = [Fr(float(x)) for x in z]
    return sqrt_up(sum(z[a] * Fr(P[a][b]) * z[b] for a in range(6) for b in range(6)))


class Region:
    """The compositional entry test with every follower entering at t0 = 0 (compose.py)."""

    def __init__(self, form, certs):
        self.form, self.certs = form, certs
        self.loc = cp.prepare(form, certs)
        self.L = {(i, j): v for i, li in self.loc.items() for j, v in li.L.items()}

    def enter(self, beta0):
        """{i: Entered} or the first failure reason (str)."""
        ent = {}
        for i in self.form.followers:
            e = cp.try_enter(i, 0, Fr(0), Fr(beta0[i]), self.form, self.loc, ent)
            if isinstance(e, str):
                return e
            ent[i] = e
        return ent

    def post(self, ent):
        return {(i, j): cp.edge_post(ent[i], j, self.loc, ent) for i, j in self.form.edges()}

    def max_scale(self, shape):
        """Largest alpha (bisection here) with enter(alpha * shape) a success."""
        lo, hi = 0.0, 1.0
        while not isinstance(self.enter({k: Fr(hi) * v for k, v in shape.items()}), str):
            hi *= 2
        for _ in range(30):
            mid = (lo + hi) / 2
            ok = not isinstance(self.enter({k: Fr(mid) * v for k, v in shape.items()}), str)
            lo, hi = (mid, hi) if ok else (lo, mid)
        return Fr(lo)


def betas(reg, Z):
    out = {}
    for k, i in enumerate(reg.form.followers):
        out[i] = beta_upper(reg.certs[i].P, Z[6 * k : 6 * k + 6])
    return out


@pytest.fixture(scope="module")
def paper():
    form, des = paper_form()
    certs = certify_formation(form, {2: 0.5, 3: 0.5, 4: 0.5})
    reg = Region(form, certs)
    return form, des, certs, reg


# ------------------------------------------------------------------ ExpPoly machinery


def test_sup_and_first_time_rigorous():
    lam2, lam4 = Fr(77387, 10**6), Fr(22805, 10**6)
    f = ExpPoly(
        {(0, lam4): Fr(864732, 10**6), (0, lam2): -Fr(864696, 10**6), (1, lam2): -Fr(46753, 10**6)}
    )
    ts = np.linspace(0, 2000, 200001)
    vals = np.array([f.value_float(t) for t in ts])
    S = f.sup_upper(0)
    assert vals.max() <= float(S) <= vals.max() * 1.001
    target = Fr(1, 1000)
    T = f.first_time_below(target, 0, Fr(1, 100))
    assert np.all(vals[ts >= float(T)] <= float(target))
    assert np.any(vals[(ts >= float(T) - 0.5) & (ts < float(T))] > float(target))  # earliest-ish
    C, r = single_exponential(f)
    assert np.all(vals <= float(C) * np.exp(-float(r) * ts) * (1 + 1e-12))


# ------------------------------------------------------------------ region constants


def test_constants_and_evidence(paper):
    form, des, certs, reg = paper
    for i in form.followers:
        assert reg.certs[i].evidence == "exact rational"
    assert set(reg.L) == {(3, 2), (4, 3)}
    assert all(v > 0 for v in reg.L.values())


def test_coupling_constant_is_an_upper_bound(paper):
    form, des, certs, reg = paper
    rng = np.random.default_rng(0)
    for (i, j), L in reg.L.items():
        Pi, Pj = certs[i].P_float(), certs[j].P_float()
        kp, kd = float(form.kp[i]), float(form.kd[i])
        worst = 0.0
        for _ in range(4000):
            z = rng.normal(size=6)
            g = rng.normal(size=3)
            g /= np.linalg.norm(g)
            w = kp * (np.eye(3) - np.outer(g, g)) @ z[:3] + kd * z[3:]
            c = np.concatenate([np.zeros(3), w])
            worst = max(worst, math.sqrt(c @ Pi @ c) / math.sqrt(z @ Pj @ z))
        assert worst <= float(L)
        assert worst >= 0.3 * float(L)  # and not absurdly loose


def test_outside_is_rejected(paper):
    form, des, certs, reg = paper
    v = reg.enter({2: Fr(1), 3: Fr(1), 4: Fr(1)})
    assert isinstance(v, str) and "edge" in v


# ------------------------------------------------------------------ against simulation


def _check_sim_below_envelope(form, reg, Z0, T=200.0):
    beta0 = betas(reg, Z0)
    ent = reg.enter(beta0)
    assert not isinstance(ent, str), ent
    post = reg.post(ent)
    ts, errs, sol = simulate(form, Z0, T)
    env = combine(
        [0], [], form.edges(), post, 0, {e: Fr(errs[e][0]) * Fr(999, 1000) for e in form.edges()}
    )
    worst = {}
    for e in form.edges():
        fb = np.array([post[e].value_float(t) for t in ts])
        se = float(env[e].C) * np.exp(-float(env[e].r) * ts)
        assert np.all(errs[e] <= fb * (1 + 1e-9) + 1e-300), e
        assert np.all(errs[e] <= se * (1 + 1e-9) + 1e-300), e
        worst[e] = float(np.max(errs[e] / np.maximum(fb, 1e-300)))
    # distance bound (Assumption 3 after t0): |q_ij| >= min_distance > 0
    _, get = make_rhs(form)
    dists = {(i, j): v for i in form.followers for j, v in cp.min_distance(ent[i], reg.loc).items()}
    for (i, j), dmin in dists.items():
        assert dmin > 0
        for k in range(0, len(ts), 50):
            yi, _ = get(sol.y[:, k], i)
            yj, _ = get(sol.y[:, k], j)
            q = float(form.s) * np.array([float(x) for x in form.d[(i, j)]]) + yj - yi
            assert np.linalg.norm(q) >= float(dmin)
    return worst, env


def test_paper_pyramid_inside_region_sim_below_envelope(paper):
    form, des, certs, reg = paper
    Zp = paper_z0(form, des)
    shape = betas(reg, Zp)
    alpha = reg.max_scale(shape)
    assert alpha > 0
    Z0 = Zp * float(alpha) * 0.999
    worst, env = _check_sim_below_envelope(form, reg, Z0)
    assert max(worst.values()) < 1.0


def strongly_coupled_form():
    # follower 1 senses the leader; follower 2 senses the leader AND follower 1 (so the edge
    # (2, 0) error is |z_2| and is driven only through the coupling from follower 1)
    des = {0: (0, 0, 0), 1: (0, 1, 0), 2: (1, 1, 0)}
    return Formation.from_positions(
        des, {1: (0,), 2: (0, 1)}, 3, 10, 1, W, (0, 0, 1), followers=(1, 2)
    )


def _coupled_case(monkeypatch=None):
    form = strongly_coupled_form()
    certs = certify_formation(form, {1: 0.5, 2: 0.5})
    reg = Region(form, certs)
    Z = np.zeros(12)
    Z[:6] = [0.3, -0.2, 0.1, 1.0, 0.5, -0.7]  # z_1(0) != 0, z_2(0) = 0
    shape = betas(reg, Z)
    shape[2] = Fr(0)
    alpha = reg.max_scale(shape)
    return form, reg, Z * float(alpha) * 0.999


def test_strongly_coupled_sim_below_envelope():
    form, reg, Z0 = _coupled_case()
    _check_sim_below_envelope(form, reg, Z0)


def test_mutation_drop_coupling_fails(monkeypatch):
    monkeypatch.setattr(rg, "coupling_constant", lambda ci, cj: Fr(0))
    form, reg, Z0 = _coupled_case()
    assert all(v == 0 for v in reg.L.values())
    assert not isinstance(reg.enter(betas(reg, Z0)), str)  # the entry test still passes ...
    with pytest.raises(AssertionError) as ei:
        _check_sim_below_envelope(form, reg, Z0)
    assert "(2, 0)" in str(ei.value)  # ... but the simulated |z_2| exceeds the envelope


# ------------------------------------------------------------------ combine


def test_combine_pieces_and_times(paper):
    form, des, certs, reg = paper
    Zp = paper_z0(form, des)
    shape = betas(reg, Zp)
    alpha = reg.max_scale(shape)
    b0 = {i: alpha * v for i, v in shape.items()}
    post = reg.post(reg.enter(b0))
    edges = form.edges()
    # synthetic transient pieces on [0, 5]: 10 pieces of constant (pretend-rigorous) bounds
    tp = [Fr(k, 2) for k in range(11)]
    pb = [[float(post[e].sup_upper(0)) * (3 - 0.2 * k) for e in edges] for k in range(10)]
    x0 = {e: Fr(pb[0][m]) for m, e in enumerate(edges)}
    env = combine(tp, pb, edges, post, Fr(5), x0)
    for m, e in enumerate(edges):
        E = env[e]
        for k in range(10):
            assert float(E.C) * math.exp(-float(E.r) * float(tp[k + 1])) >= pb[k][m]
        for tau in np.linspace(0, 500, 501):
            assert float(E.C) * math.exp(-float(E.r) * (5 + tau)) >= post[e].value_float(tau)
        for fr, T in E.T.items():
            target = float(fr) * float(x0[e])
            assert T >= 0
            for k in range(10):
                if float(tp[k]) >= float(T):
                    assert pb[k][m] <= target
            for tau in np.linspace(max(0, float(T) - 5), 2000, 4001):
                assert post[e].value_float(tau) <= target * (1 + 1e-12)
        assert E.T[Fr(1, 1000)] >= E.T[Fr(1, 100)]
