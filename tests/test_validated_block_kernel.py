"""The block-triangular enclosure's trusted kernel (blockenc.py, issue #24 item 3), against an
INDEPENDENT reference: the rotating-frame error equations of the docs/validated note, section 1,
written here with numpy (y' = w a x y + u, u' = w a x u + sum_j [kp pi(q)(y_j - y_i) +
kd (u_j - u_i)], q = s d + y_j - y_i), solved by scipy DOP853 at rtol 1e-12; no bearcert code is
used for the reference.  These tests are the killers of the blockenc mutants
(tests/mutation/mutants.py)."""

from __future__ import annotations

import itertools

import numpy as np
from bearcert.model.validated import blockenc as be
from bearcert.model.validated.interval import Interval
from bearcert.model.validated.system import FormationSystem
from scipy.integrate import solve_ivp

W_RATE, AXIS = 0.4, np.array([0.0, 0.0, 1.0])
# a chain: follower k senses k - 1 (1 senses the leader); blocks of two followers ({1, 2},
# {3, 4}): the edges inside a block and the coupling edge (3, 2) between the blocks
PARENTS = [[0], [1], [2], [3]]
KP, KD = [3.0] * 4, [10.0] * 4
D = [[(1.0, 0.0, 0.0)], [(0.0, 1.0, 0.0)], [(-1.0, 0.0, 0.5)], [(0.0, -1.0, 0.0)]]
GROUP = 2


def _system() -> FormationSystem:
    return FormationSystem(PARENTS, KP, KD, D, 1, W_RATE, AXIS)


def _rhs(_t, Z):
    """The error equations, written from the note (not from system.py)."""
    Z = Z.reshape(-1, 2, 3)
    out = np.zeros_like(Z)
    om = W_RATE * AXIS
    for i, (plist, dl) in enumerate(zip(PARENTS, D)):
        y, u = Z[i]
        acc = np.cross(om, u)
        for j, d in zip(plist, dl):
            yj, uj = (np.zeros(3), np.zeros(3)) if j == 0 else Z[j - 1]
            q = np.asarray(d) + yj - y
            P = np.eye(3) - np.outer(q, q) / (q @ q)
            acc = acc + KP[i] * P @ (yj - y) + KD[i] * (uj - u)
        out[i, 0] = np.cross(om, y) + u
        out[i, 1] = acc
    return out.ravel()


def _ref(z0, t_eval):
    sol = solve_ivp(_rhs, (0.0, float(t_eval[-1])), z0, t_eval=t_eval, method="DOP853",
                    rtol=1e-12, atol=1e-14)  # fmt: skip
    assert sol.success
    return sol.y.T


def _inside(enc, t, Z, cols, tol=1e-9) -> np.ndarray:
    """For each sample time, whether the reference state's ``cols`` lie in the piece box."""
    k = np.clip(np.searchsorted(enc.t, t, side="right") - 1, 0, len(enc.t) - 2)
    lo, hi = enc.piece_lo[k][:, cols], enc.piece_hi[k][:, cols]
    return np.all((Z[:, cols] >= lo - tol) & (Z[:, cols] <= hi + tol), axis=1)


Z1 = np.array([0.05, -0.03, 0.02, 0.01, 0.04, -0.02])  # follower 1's initial error (centre)
Z2 = np.array([-0.02, 0.03, 0.01, 0.0, -0.01, 0.02, 0.01, 0.0, -0.02, 0.01, 0.0, 0.01,
               0.0, -0.01, 0.02, -0.01, 0.01, 0.0])  # fmt: skip  # followers 2-4 (a point)


def test_block_enclosure_of_a_box_contains_every_corner_solution() -> None:
    """Follower 1 starts in a box of radius 1e-6, followers 2-4 at a point: the spread of the
    second block (followers 3, 4) comes only through the coupling edge (3, 2), so its enclosure
    must carry the first block's error as an input."""
    S = _system()
    rad = 1e-6
    lo = np.concatenate([Z1 - rad, Z2])
    hi = np.concatenate([Z1 + rad, Z2])
    enc = be.block_enclose(S, Interval(lo, hi), 3.0, group=GROUP, max_work=4000)
    assert enc.status == "reached t_end", enc.status
    t = np.linspace(0.0, 3.0, 301)
    for signs in itertools.product((-1, 1), repeat=2):
        z1 = Z1.copy()
        z1[[0, 4]] += rad * np.array(signs)
        Z = _ref(np.concatenate([z1, Z2]), t)
        assert np.all(_inside(enc, t, Z, slice(0, 24))), signs
        # and at every node (the node radius carries the input integrated over each piece)
        Zn = _ref(np.concatenate([z1, Z2]), enc.t)
        assert np.all((Zn >= enc.node_lo - 1e-12) & (Zn <= enc.node_hi + 1e-12)), signs
    # not vacuous: the second block's boxes stay narrow
    assert float(np.max(enc.piece_hi[:, 12:] - enc.piece_lo[:, 12:])) < 0.05


def test_block_enclosure_uses_the_envelope_of_a_parent_that_has_left() -> None:
    """Followers 1 and 2 (the first block, initial errors ~1e-6) are declared inside from t = 0
    with a bound of their states (1.5 x the reference's sup, a true bound here); the second
    block's enclosure must contain its reference although the first block's polynomial is then
    0 (its state enters only through that bound)."""
    S = _system()
    z0 = np.concatenate([1e-5 * Z1, 1e-5 * Z2[:6], Z2[6:]])
    t = np.linspace(0.0, 3.0, 301)
    Z = _ref(z0, np.linspace(0.0, 3.0, 3001))
    ey = 1.5 * float(max(np.abs(Z[:, 0:3]).max(), np.abs(Z[:, 6:9]).max()))
    eu = 1.5 * float(max(np.abs(Z[:, 3:6]).max(), np.abs(Z[:, 9:12]).max()))
    enc = be.block_enclose(S, z0, 3.0, group=GROUP, inside=lambda: (1, 2),
                           bound=lambda i, _t: (ey, eu), max_work=4000)  # fmt: skip
    assert enc.status == "reached t_end", enc.status
    Zs = _ref(z0, t)
    assert np.all(_inside(enc, t, Zs, slice(12, 24)))
    assert np.all(enc.piece_hi[:, 6:9] == ey) and np.all(enc.piece_lo[:, 9:12] == -eu)
    assert float(np.max(enc.piece_hi[:, 12:] - enc.piece_lo[:, 12:])) < 1.0  # not vacuous


def _fd_jac(Z, h=1e-6):
    n = len(Z)
    J = np.zeros((n, n))
    for c in range(n):
        e = np.zeros(n)
        e[c] = h
        J[:, c] = (_rhs(0, Z + e) - _rhs(0, Z - e)) / (2 * h)
    return J


def test_tube_log_norms_and_couplings_cover_every_point_of_a_wide_tube() -> None:
    """mu_I >= lambda_max(sym(W_I J_II W_I^-1)) and G >= ||W_2 J_32 e_2|| (e_2 the follower-2 rows
    of W_1^-1 v, |v| = 1) at points of the tube (hull widened by the W_I-ball of radius rho),
    Jacobians by central differences of the reference field."""
    S = _system()
    groups = be.consecutive_groups(4, GROUP)
    bw = be.BlockWeights(be.block_weights(S, groups), groups)
    blk = be._Blocks(S, bw, np.ones(2, dtype=bool))
    centre = np.concatenate([Z1, Z2])
    subs = Interval(centre - 1e-3, centre + 1e-3).reshape(1, 1, 24)
    R = 0.2
    rho = np.array([[R, R]])
    mu, _lm, G = be._tube_bounds(blk, bw, subs, rho, np.zeros(24, bool), np.zeros((4, 6)), 1.0)
    assert G.shape == (1, 1)
    rng = np.random.default_rng(3)
    Winv = [np.linalg.inv(W) for W in bw.W]
    hull_only = be._tube_bounds(blk, bw, subs, 0 * rho, np.zeros(24, bool), np.zeros((4, 6)), 1.0)
    best, worst_g = [-np.inf, -np.inf], 0.0
    for _ in range(80):
        pt = centre.copy()
        for b in range(2):  # a point of the W_I-ball of radius R around the hull
            v = rng.normal(size=12)
            pt[12 * b : 12 * b + 12] += Winv[b] @ (v / np.linalg.norm(v)) * R * 0.999
        J = _fd_jac(pt)
        for b in range(2):
            c = slice(12 * b, 12 * b + 12)
            A = bw.W[b] @ J[c, c] @ Winv[b]
            val = float(np.linalg.eigvalsh(0.5 * (A + A.T)).max())
            assert val <= mu[0, 0, b] + 1e-6, (b, val, mu[0, 0, b])
            best[b] = max(best[b], val)
        v = rng.normal(size=12)
        e2 = (Winv[0] @ (v / np.linalg.norm(v)))[6:12]  # follower 2's rows of block 1's error
        g = float(np.linalg.norm(bw.W[1] @ J[12:24, 6:12] @ e2))
        assert g <= G[0, 0] + 1e-6, (g, G[0, 0])
        worst_g = max(worst_g, g / G[0, 0])
    # not vacuous: the tube matters (a sampled log norm exceeds the bound on the hull alone) and
    # the samples come within a factor 3 of the coupling bound
    assert any(best[b] > hull_only[0][0, 0, b] for b in range(2)), (best, hull_only[0])
    assert worst_g > 0.3


def test_block_weights_norm_is_an_upper_bound() -> None:
    S = _system()
    groups = be.consecutive_groups(4, GROUP)
    bw = be.BlockWeights(be.block_weights(S, groups), groups)
    M = np.abs(np.random.default_rng(1).normal(size=(5, 24)))
    nb = bw.norm_upper(M)
    for b in range(2):
        exact = np.linalg.norm(M[:, 12 * b : 12 * b + 12] @ bw.absW[b].T, axis=1)
        assert np.all(nb[:, b] >= exact) and np.all(nb[:, b] <= exact * (1 + 1e-12))


def test_sum_up_bounds_the_exact_sums() -> None:
    from fractions import Fraction

    rng = np.random.default_rng(2)
    vals = rng.uniform(0, 1, 50) * 10.0 ** rng.integers(-5, 5, 50)
    seg = rng.integers(0, 4, 50)
    out = be._sum_up(vals, seg, 4, 50)
    for g in range(4):
        exact = sum((Fraction(float(v)) for v, s in zip(vals, seg) if s == g), Fraction(0))
        assert Fraction(float(out[g])) >= exact
