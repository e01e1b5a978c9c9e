"""Tests of vpkg.system and vpkg.enclosure.

The reference solutions are computed independently: an inertial-frame RHS
(p_i'' = u_i with docs/validated.md's control law and the rotating desired trajectory)
integrated by scipy at rtol 1e-13 and rotated into the frame, or expm(tB) Z0 for
a linear (invariant-line) case.
"""

import time
from fractions import Fraction as Fr

import numpy as np
import pytest
from bearcert.model.validated.enclosure import enclose, lyapunov_weight
from bearcert.model.validated.interval import Interval
from bearcert.model.validated.system import FormationSystem
from scipy.integrate import solve_ivp
from scipy.linalg import expm

# ----------------------------------------------------------------- examples
PYR_BASE = [
    ["0", "0", "0"],
    ["0", "1", "0"],
    ["0.8660254037844386", "0.5", "0"],
    ["0.5", "0.8660254037844386", "1"],
]
PYR_P0 = [[0, 0, 0], [-1, 2, 1], [-2, -1, -1], [-0.5, -0.5, 1]]
PYR_V0 = [[0, 0, 0], [0, 1, 0], [1, 0, 0], [1, 0, -1]]


def make_system(base, parents, kp, kd, s, omega, axis):
    b = [[Fr(x) for x in p] for p in base]
    d = [
        [[b[j][c] - b[i + 1][c] for c in range(3)] for j in parents[i]] for i in range(len(parents))
    ]
    return FormationSystem(parents, kp, kd, d, s, omega, axis), b


def pyramid():
    return make_system(PYR_BASE, [[0], [1], [2]], [3, 3, 3], [10, 10, 10], 1, Fr("0.4"), [0, 0, 1])


# -------------------------------------------------- independent inertial RHS
def rodrigues(theta, a):
    a = np.asarray(a, float) / np.linalg.norm(a)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(theta) * K + (1 - np.cos(theta)) * K @ K, K


def inertial_reference(parents, kp, kd, base, s, w, axis, p0, v0, t_eval, rtol=1e-13):
    """Integrate p_i'' = u_i (docs/validated.md eq. ui) in the inertial frame; return Z(t) in the rotating frame."""
    base = np.array([[float(x) for x in p] for p in base])
    F = len(parents)
    _, K = rodrigues(0.0, axis)

    def Rt(t):
        return rodrigues(w * t, axis)[0]

    def desired(t):
        RT = Rt(t).T
        ps = s * base @ RT.T  # rows: s R^T b_i
        vs = -w * s * (K @ (RT @ base.T)).T  # s (R^T)' b_i
        us = w * w * s * (K @ K @ (RT @ base.T)).T
        return ps, vs, us

    import math

    bl = [list(map(float, row)) for row in base]
    ax = np.asarray(axis, float) / np.linalg.norm(axis)
    ax = [float(v) for v in ax]

    def cross(a, b):
        return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]

    def rotT(t, v):  # R(t)^T v = rotation of v by angle -w t about ax (Rodrigues, plain floats)
        th = -w * t
        c, sn = math.cos(th), math.sin(th)
        kv = cross(ax, v)
        kd_ = ax[0] * v[0] + ax[1] * v[1] + ax[2] * v[2]
        return [v[m] * c + kv[m] * sn + ax[m] * kd_ * (1 - c) for m in range(3)]

    def rhs(t, X):
        ps, vs, us = [], [], []
        for bi in bl:
            r = rotT(t, bi)
            ps.append([s * r[m] for m in range(3)])
            kr = cross(ax, r)
            vs.append([-w * s * kr[m] for m in range(3)])
            kkr = cross(ax, kr)
            us.append([w * w * s * kkr[m] for m in range(3)])
        P = [ps[0]] + [list(X[3 * k : 3 * k + 3]) for k in range(F)]
        V = [vs[0]] + [list(X[3 * F + 3 * k : 3 * F + 3 * k + 3]) for k in range(F)]
        out = [0.0] * (6 * F)
        for k in range(F):
            i = k + 1
            u = list(us[i])
            for j in parents[k]:
                pij = [P[j][m] - P[i][m] for m in range(3)]
                nrm = math.sqrt(pij[0] ** 2 + pij[1] ** 2 + pij[2] ** 2)
                g = [x / nrm for x in pij]
                pst = [ps[j][m] - ps[i][m] for m in range(3)]
                gp = g[0] * pst[0] + g[1] * pst[1] + g[2] * pst[2]
                for m in range(3):
                    u[m] += -kp[k] * (pst[m] - g[m] * gp) + kd[k] * (
                        (V[j][m] - V[i][m]) - (vs[j][m] - vs[i][m])
                    )
            out[3 * k : 3 * k + 3] = V[i]
            out[3 * F + 3 * k : 3 * F + 3 * k + 3] = u
        return np.array(out)

    X0 = np.concatenate([np.array(p0[1:], float).ravel(), np.array(v0[1:], float).ravel()])
    sol = solve_ivp(
        rhs,
        [0, t_eval[-1]],
        X0,
        method="DOP853",
        rtol=rtol,
        atol=1e-14,
        t_eval=t_eval,
        dense_output=False,
    )
    assert sol.success
    out = np.zeros((len(t_eval), 6 * F))
    for m, t in enumerate(sol.t):
        R = Rt(t)
        ps, vs, _ = desired(t)
        P = sol.y[: 3 * F, m].reshape(F, 3)
        V = sol.y[3 * F :, m].reshape(F, 3)
        for k in range(F):
            out[m, 6 * k : 6 * k + 3] = R @ (P[k] - ps[k + 1])
            out[m, 6 * k + 3 : 6 * k + 6] = R @ (V[k] - vs[k + 1])
    return out


# ------------------------------------------------------------ system tests
def test_pyramid_initial_state_and_rates():
    S, b = pyramid()
    Z0 = S.initial_state(PYR_P0, PYR_V0)
    # y_i = (p_i - p_0) - (b_i - b_0); u_i = v_i + w K b_i (K = [e_z]x)
    w = 0.4
    for k in range(3):
        bi = np.array([float(x) for x in b[k + 1]])
        assert np.allclose(Z0[6 * k : 6 * k + 3], np.array(PYR_P0[k + 1]) - bi, atol=1e-15)
        assert np.allclose(
            Z0[6 * k + 3 : 6 * k + 6],
            np.array(PYR_V0[k + 1]) + w * np.cross([0, 0, 1], bi),
            atol=1e-15,
        )
    box = S.initial_state(PYR_P0, PYR_V0, as_interval=True)
    assert np.all(box.contains(Z0)) and np.max(box.hi - box.lo) < 1e-15
    B = S.linearisation()
    rates = [
        -np.linalg.eigvals(B[6 * f : 6 * f + 6, 6 * f : 6 * f + 6]).real.max() for f in range(3)
    ]
    assert np.allclose(rates, [0.1548, 0.1548, 0.04561], atol=5e-5)


def multi_system(omega=Fr(3, 10)):
    base = [
        ["0", "0", "0"],
        ["1", "0", "0"],
        ["0", "1", "0.5"],
        ["1", "1", "1"],
        ["0.5", "-1", "0.2"],
    ]
    parents = [[0], [0, 1], [1, 2], [0, 2, 3]]
    return (
        make_system(base, parents, [2, 3, Fr(5, 2), 4], [5, 4, 6, 3], Fr(3, 2), omega, [1, 2, 2]),
        base,
        parents,
    )


def test_rhs_matches_inertial_frame_pointwise():
    """F(Z) at t=0 equals the rotating-frame derivative computed from the inertial RHS."""
    (S, b), base, parents = multi_system()
    rng = np.random.default_rng(0)
    p0 = [
        list(np.array([float(x) for x in p]) * 1.5 + (rng.normal(size=3) * 0.3 if i else 0))
        for i, p in enumerate(base)
    ]
    v0 = [[0, 0, 0]] + [list(rng.normal(size=3)) for _ in range(4)]
    # leader: position and velocity of its desired trajectory (b_0 = 0, so zero)
    Z0 = S.initial_state(p0, v0)
    tt = np.array([0.0, 1e-3])
    ref = inertial_reference(
        parents, [2, 3, 2.5, 4], [5, 4, 6, 3], base, 1.5, 0.3, [1, 2, 2], p0, v0, tt
    )
    assert np.allclose(ref[0], Z0, atol=1e-13)
    # derivative via a short Taylor step of our system vs the reference
    X = S.taylor_fast(Z0, 12)
    z_ours = sum(X[m] * tt[1] ** m for m in range(13))
    assert np.allclose(z_ours, ref[1], atol=1e-11)
    assert np.allclose(S.taylor(Z0, 12), X, rtol=1e-12, atol=1e-12)


def test_jacobian_against_finite_differences_and_enclosure():
    (S, b), base, parents = multi_system()
    rng = np.random.default_rng(3)
    for _ in range(5):
        Z = rng.normal(size=S.n) * 0.3
        J = S.jac(Z)
        eps = 1e-6
        Jfd = np.array([(S.f(Z + eps * e) - S.f(Z - eps * e)) / (2 * eps) for e in np.eye(S.n)]).T
        assert np.max(np.abs(J - Jfd)) < 1e-7
        box = Interval(Z - 1e-3, Z + 1e-3)
        JI = S.jac_interval(box)
        for _ in range(5):
            Zp = Z + rng.uniform(-1e-3, 1e-3, S.n)
            assert np.all(JI.contains(S.jac(Zp)))
        FI = S.f_interval(box)
        assert np.all(FI.contains(S.f(Zp)))
    # linearisation from docs/validated.md's block formula equals the Jacobian at 0
    J0 = S.jac_interval(np.zeros(S.n))
    assert np.all(J0.lo - 1e-14 <= S.linearisation()) and np.all(S.linearisation() <= J0.hi + 1e-14)


def test_edge_list_and_q():
    (S, b), base, parents = multi_system()
    edges = S.edge_list()
    assert [(e.i, e.j) for e in edges] == [
        (1, 0),
        (2, 0),
        (2, 1),
        (3, 1),
        (3, 2),
        (4, 0),
        (4, 2),
        (4, 3),
    ]
    rng = np.random.default_rng(1)
    Z = rng.normal(size=S.n)
    q = S.q_edges(Z)
    xe = S.edge_errors(Z)
    for e in edges:
        yj = Z[e.yj] if e.yj is not None else np.zeros(3)
        uj = Z[e.uj] if e.uj is not None else np.zeros(3)
        assert np.allclose(q[e.index], 1.5 * np.array([float(x) for x in e.d]) + yj - Z[e.yi])
        assert np.allclose(xe[e.index], np.concatenate([yj - Z[e.yi], uj - Z[e.ui]]))


# ------------------------------------------------------------ enclosures
@pytest.fixture(scope="module")
def pyramid_run():
    S, b = pyramid()
    Z0 = S.initial_state(PYR_P0, PYR_V0)
    W = lyapunov_weight(S)
    t0 = time.perf_counter()
    enc = enclose(S, Z0, 60.0, W=W)
    elapsed = time.perf_counter() - t0
    return S, b, Z0, enc, elapsed


def _reference_pyramid(times):
    b = [[Fr(x) for x in p] for p in PYR_BASE]
    return inertial_reference(
        [[0], [1], [2]], [3, 3, 3], [10, 10, 10], b, 1.0, 0.4, [0, 0, 1], PYR_P0, PYR_V0, times
    )


def _piece_index(t_nodes, times):
    k = np.searchsorted(t_nodes, times, side="right") - 1
    return np.clip(k, 0, len(t_nodes) - 2)


def test_pyramid_reaches_60s_with_small_radius(pyramid_run):
    S, b, Z0, enc, elapsed = pyramid_run
    print(
        f"\npaper-pyramid: {enc.status}, pieces={len(enc.t) - 1}, time={elapsed:.2f}s, "
        f"final radius={enc.final_radius:.3e}, max radius={enc.radius.max():.3e}"
    )
    assert enc.status == "reached t_end"
    assert enc.t[-1] == 60.0
    assert enc.final_radius < 1e-6
    assert np.all(np.diff(enc.t) > 0)
    assert np.all(enc.piece_lo <= enc.piece_hi)


def test_pyramid_contains_independent_solution(pyramid_run):
    S, b, Z0, enc, elapsed = pyramid_run
    rng = np.random.default_rng(0)
    times = np.unique(np.concatenate([enc.t, rng.uniform(0, 60, 400)]))
    ref = _reference_pyramid(times)
    k = _piece_index(enc.t, times)
    # piece hulls (a piece contains both its endpoints)
    assert np.all(enc.piece_lo[k] <= ref) and np.all(ref <= enc.piece_hi[k])
    # node enclosures: reference error (~1e-11) is far below the radius, so compare with slack
    at_nodes = np.searchsorted(times, enc.t)
    refn = ref[at_nodes]
    slack = 1e-9
    assert np.all(enc.node_lo - slack <= refn) and np.all(refn <= enc.node_hi + slack)
    # sanity: node boxes are tight
    assert np.max(enc.node_hi - enc.node_lo) < 1e-5
    # derived edge bounds
    eb = enc.edge_error_bounds()
    md = enc.min_distance_bounds()
    xe = S.edge_errors(ref)
    qn = np.linalg.norm(S.q_edges(ref), axis=-1)
    assert np.all(np.linalg.norm(xe, axis=-1) <= eb[k] + 1e-12)
    assert np.all(md[k] <= qn + 1e-12)
    assert np.all(md > 0)


def linear_case(omega=0):
    """Collinear chain (all d along e_x), omega = 0: the line is invariant and F = B Z on it."""
    base = [["0", "0", "0"], ["1", "0", "0"], ["2", "0", "0"]]
    S, b = make_system(base, [[0], [1]], [2, 3], [Fr(3, 2), 2], 1, omega, [0, 0, 1])
    Z0 = np.zeros(S.n)
    Z0[0], Z0[3], Z0[6], Z0[9] = 0.3, -0.5, -0.2, 0.8
    return S, Z0


def _exact_linear(S, Z0, times):
    B = S.linearisation()
    return np.array([expm(t * B) @ Z0 for t in times])


def test_linear_case_contains_expm():
    S, Z0 = linear_case()
    # F(Z) = B Z on the invariant line
    assert np.allclose(S.f(Z0), S.linearisation() @ Z0, atol=1e-15)
    enc = enclose(S, Z0, 8.0, W=lyapunov_weight(S))
    assert enc.status == "reached t_end"
    ex = _exact_linear(S, Z0, enc.t)
    slack = 1e-12  # expm float error
    assert np.all(enc.node_lo - slack <= ex) and np.all(ex <= enc.node_hi + slack)
    times = np.linspace(0, 8, 97)
    k = _piece_index(enc.t, times)
    ex2 = _exact_linear(S, Z0, times)
    assert np.all(enc.piece_lo[k] <= ex2 + slack) and np.all(ex2 - slack <= enc.piece_hi[k])
    assert enc.final_radius < 1e-8
    # identity weight (default) must also contain the exact solution
    enc_i = enclose(S, Z0, 3.0)
    assert enc_i.ok and _nodes_contain(enc_i, _exact_linear(S, Z0, enc_i.t))


def _coarse(S, Z0, **kw):
    # deliberately poor approximation (low order, loose tolerance): big true defects
    return enclose(S, Z0, 6.0, order=4, tol=1e-6, h_max=0.2, **kw)


def _nodes_contain(enc, ex, slack=1e-12):
    return bool(np.all(enc.node_lo - slack <= ex) and np.all(ex <= enc.node_hi + slack))


def test_mutations_are_detected():
    """Breaking the defect bound or the log-norm bound makes the exact-solution check fail."""
    S, Z0 = linear_case()
    good = _coarse(S, Z0)
    assert good.status == "reached t_end"
    assert _nodes_contain(good, _exact_linear(S, Z0, good.t))
    # the approximation really is poor, so the check has teeth:
    err = np.abs(good.x_approx - _exact_linear(S, Z0, good.t)).max()
    assert err > 1e-9
    bad1 = _coarse(S, Z0, _defect_scale=0.0)
    assert not _nodes_contain(bad1, _exact_linear(S, Z0, bad1.t))
    bad2 = _coarse(S, Z0, _mu_override=-50.0)
    assert not _nodes_contain(bad2, _exact_linear(S, Z0, bad2.t))


def test_mutation_detected_on_pyramid():
    S, b = pyramid()
    Z0 = S.initial_state(PYR_P0, PYR_V0)
    kw = dict(order=5, tol=1e-7, h_max=0.1)
    good = enclose(S, Z0, 4.0, **kw)
    bad = enclose(S, Z0, 4.0, _defect_scale=0.0, **kw)
    ref_g = _reference_pyramid(good.t)
    ref_b = _reference_pyramid(bad.t)
    assert good.status == "reached t_end"
    assert _nodes_contain(good, ref_g, slack=1e-10)
    assert not _nodes_contain(bad, ref_b, slack=1e-10)


def test_box_initial_condition():
    S, Z0 = linear_case()
    box = Interval(Z0 - 1e-6, Z0 + 1e-6)
    enc = enclose(S, box, 2.0, W=lyapunov_weight(S))
    assert enc.ok
    rng = np.random.default_rng(2)
    for _ in range(5):
        z = Z0 + rng.uniform(-1e-6, 1e-6, S.n)
        z[[1, 2, 4, 5, 7, 8, 10, 11]] = 0.0  # stay on the invariant line, where expm is exact
        ex = _exact_linear(S, z, enc.t)
        assert _nodes_contain(enc, ex)
    assert enc.radius_nodes[0] > 0


def test_stop_predicate():
    S, b = pyramid()
    Z0 = S.initial_state(PYR_P0, PYR_V0)
    calls = []

    def stop(t, box):
        assert isinstance(box, Interval) and box.shape == (S.n,)
        calls.append(t)
        return t >= 1.5

    enc = enclose(S, Z0, 60.0, stop=stop)
    assert enc.status == "stopped"
    assert 1.5 <= enc.t_reached < 3.0
    assert calls[-1] == enc.t_reached
    assert all(c < 1.5 for c in calls[:-1])
    assert np.array_equal(enc.end_lo, enc.node_lo[-1])


def collision_system():
    base = [["0", "0", "0"], ["1", "0", "0"]]
    return make_system(base, [[0]], [1], [1], 1, 0, [0, 0, 1])[0]


def test_collision_head_on_fails_before_impact():
    S = collision_system()
    # y along d = (-1, 0, 0): motion stays on the line, q = s d - y; u' = -kd u.
    # y(t) = y0 + u0 (1 - e^{-t}); collision when y_x = -1, i.e. at t* = -ln(1 - 1/3) for u0 = -3.
    Z0 = np.zeros(6)
    Z0[3] = -3.0
    t_star = -np.log(1 - 1 / 3)
    enc = enclose(S, Z0, 5.0, time_budget=30.0)
    assert enc.status.startswith("failed")
    assert enc.t_reached < t_star
    md = enc.min_distance_bounds()
    assert np.all(md <= 1 - 3 * (1 - np.exp(-enc.t[1:, None])) + 1e-12)


def test_near_collision_distance_bound_is_never_optimistic():
    S = collision_system()
    Z0 = np.zeros(6)
    Z0[3] = -2.0
    Z0[4] = 0.02  # slight sideways velocity
    enc = enclose(S, Z0, 4.0, time_budget=30.0)
    md = enc.min_distance_bounds()
    # reference minimum distance (fine, accurate float simulation)
    times = np.linspace(0, enc.t_reached, 4001)
    sol = solve_ivp(
        lambda t, z: S.f(z),
        [0, enc.t_reached],
        Z0,
        method="DOP853",
        rtol=1e-13,
        atol=1e-15,
        t_eval=times,
    )
    qn = np.linalg.norm(S.q_edges(sol.y.T), axis=-1)[:, 0]
    k = _piece_index(enc.t, times)
    assert np.all(md[k, 0] <= qn + 1e-12)
    if enc.ok:
        assert md.min() <= qn.min() + 1e-12
    else:
        assert enc.t_reached < 4.0


def test_invalid_weight_or_box_raise_but_solver_does_not():
    S, Z0 = linear_case()
    with pytest.raises(ValueError):
        enclose(S, Z0[:3], 1.0)
    enc = enclose(S, Z0, 1.0, max_pieces=3)
    assert enc.status.startswith("failed") and len(enc.t) == 4
    enc = enclose(S, Z0, 50.0, time_budget=0.0)
    assert enc.status.startswith("failed: time budget")
