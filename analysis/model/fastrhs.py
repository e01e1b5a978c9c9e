"""Small-formation fast path of the closed-loop right-hand side (issue #27).

At n = 4 the per-call overhead of the vectorised right-hand side (sparse/dense dispatch, the
desired trajectory re-evaluated with fresh arrays, ~25 numpy calls) dominates the arithmetic.
Here every edge quantity comes out of ONE dense product per call,

    [p_rel; p*_ij; v~; v*_ij; (estimator diff)] = OP @ [p; v; (p^); p*; v*]     (rows: edges)

with ``OP`` a constant block matrix built once (closed loop: p_rel = D p, v~ = D v - D v*;
unforced: p_rel = S_j p* - S_i p, v~ = S_i (v* - v), Lemma 2's decoupled systems), and the desired
states of a similarity motion (p_i*(t) = c(t) + s(t) R(t)^T p_i*(0)) in closed form: with
R(t)^T = I - sin(wt) [a]x + (1 - cos(wt)) [a]x^2, p*, v*, u* are combinations of the three fixed
arrays p*(0), [a]x p*(0), [a]x^2 p*(0) with scalar coefficients, written with one (3 x 3) @ (3 x 3n)
product into a preallocated buffer.  The arithmetic is eq. [eq:ui] term by term as in
:meth:`bearcert.model.simulate.ClosedLoop.rhs_generic`, so the two agree to rounding (tested).

y' itself comes out of three products: every part of eq. [eq:ui] and [eq:observer] that is linear
in the stacked state (v, u* + sign G (k_d v~ - k_p p*_ij), v - K G diff) is a row block of the same
operator, the per-edge dot products p_rel . (p_rel, k_p p*_ij, diff) are the diagonals of one small
product, and the sums over each agent's edges of the projections are one more (the estimator's
observer term at n = 4 took half of a 17 us call as separate numpy calls).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .geometry import skew


class SimilarityStates:
    """(p*, v*, u*) of every agent at one time, in closed form, written into a (3, 3n) array."""

    def __init__(self, spec) -> None:  # noqa: ANN001 (a bearcert.spec.Spec)
        m = spec.motion
        axis = np.asarray(m.axis, dtype=float)
        axis = axis / np.linalg.norm(axis)
        k = skew(axis)
        p0 = np.array([a.desired for a in spec.agents], dtype=float)
        # the basis (3, 3n): rows p*(0), [a]x p*(0), [a]x^2 p*(0), flattened agent-major
        self.basis = np.stack([p0.ravel(), (p0 @ k.T).ravel(), (p0 @ (k @ k).T).ravel()])
        self.w = float(m.rate)
        sc, tr = m.scale, m.translation
        self.sc = (float(sc.mean), float(sc.amplitude), float(sc.frequency), float(sc.phase))
        self.tr_val = np.asarray(tr.value, dtype=float)
        self.tr_vel = np.asarray(tr.velocity, dtype=float)
        self.tr_amp = np.asarray(tr.amplitude, dtype=float)
        self.tr_f, self.tr_ph = float(tr.frequency), float(tr.phase)
        self.translates = bool(np.any(self.tr_val) or np.any(self.tr_vel) or np.any(self.tr_amp))
        self.n = p0.shape[0]
        self._coef = np.empty((3, 3))

    def into(self, t: float, out: np.ndarray) -> None:
        """Write p*(t), v*(t), u*(t) as the rows of ``out`` (3, 3n), agent-major."""
        w = self.w
        th = w * t
        c, s = math.cos(th), math.sin(th)
        mean, amp, f, ph = self.sc
        a = f * t + ph
        sa, ca = math.sin(a), math.cos(a)
        s0, s1, s2 = mean + amp * sa, amp * f * ca, -amp * f * f * sa
        w2 = w * w
        C = self._coef
        # q = p0 - s K p0 + (1 - c) K^2 p0, dq = -w c K p0 + w s K^2 p0, ddq = w^2 (s K p0 + c K^2 p0)
        C[0, 0], C[0, 1], C[0, 2] = s0, -s0 * s, s0 * (1.0 - c)
        C[1, 0], C[1, 1], C[1, 2] = s1, -s1 * s - s0 * w * c, s1 * (1.0 - c) + s0 * w * s
        C[2, 0] = s2
        C[2, 1] = -s2 * s - 2.0 * s1 * w * c + s0 * w2 * s
        C[2, 2] = s2 * (1.0 - c) + 2.0 * s1 * w * s + s0 * w2 * c
        np.dot(C, self.basis, out=out)
        if self.translates:
            b = self.tr_f * t + self.tr_ph
            sb, cb = math.sin(b), math.cos(b)
            rows = out.reshape(3, self.n, 3)
            rows[0] += self.tr_val + self.tr_vel * t + self.tr_amp * sb
            rows[1] += self.tr_vel + self.tr_amp * (self.tr_f * cb)
            rows[2] += self.tr_amp * (-self.tr_f * self.tr_f * sb)


class SmallLoop:
    """Edge terms and the right-hand side of a :class:`~bearcert.model.simulate.ClosedLoop` with
    few edges, from one dense block product per call (see the module docstring)."""

    def __init__(self, cl) -> None:  # noqa: ANN001 (a ClosedLoop, whose attributes are read)
        n, ne = cl.n, len(cl.ei)
        self.n, self.ne = n, ne
        self.unforced = cl.mode == "unforced"
        self.estimator = cl.estimator
        D, Si, Sj = (np.asarray(m.toarray()) for m in (cl.diff, cl.sel_i, cl.sel_j))
        G = np.asarray(cl.gather.toarray())
        self.G = G
        k = 3 if self.estimator else 2  # state blocks: p, v, (p^)
        nb = k + 3  # ... then p*, v*, u*
        Z = np.zeros((ne, n))
        blocks = [[Z] * nb for _ in range(5 if self.estimator else 4)]
        ps_, vs_ = k, k + 1
        if self.unforced:
            blocks[0][0], blocks[0][ps_] = -Si, Sj  # p_rel = S_j p* - S_i p
            blocks[2][1], blocks[2][vs_] = -Si, Si  # v~ = S_i (v* - v)
        else:
            blocks[0][0] = D  # p_rel = D p
            blocks[2][1], blocks[2][vs_] = D, -D  # v~ = D v - D v*
        blocks[1][ps_] = D  # p*_ij
        blocks[3][vs_] = D  # v*_ij
        if self.estimator and self.unforced:  # eq. [eq:observer]: S_i p^ - S_j p
            blocks[4][2], blocks[4][0] = Si, -Sj
        elif self.estimator:  # eq. [eq:observer]: S_i p^ - S_j p^
            blocks[4][2] = Si - Sj
        op: np.ndarray = np.block(blocks)
        self.op = op
        # the right-hand side's rows (issue #27: every linear part of eq. [eq:ui] and
        # [eq:observer] folded into one operator): p_rel, k_p p*_ij, (the estimator difference
        # S_i p^ - S_j p^), then y' itself up to its nonlinear part, stacked agent-major as y is:
        #   v,
        #   u* + sign G (k_d v~ - k_p p*_ij)           (u: + sign G p_rel (p_rel . k_p p*_ij) / ||p_rel||^2)
        #   (v - K G diff                                (p^': + K G p_rel (p_rel . diff) / ||p_rel||^2))
        rows = lambda b: op[b * ne : (b + 1) * ne]  # noqa: E731
        kp, kd = cl.kp[:, None], cl.kd[:, None]
        sign = float(cl.sign)
        width = nb * n
        v_sel = np.zeros((n, width))
        v_sel[:, n : 2 * n] = np.eye(n)
        u_lin = sign * G @ (kd * rows(2) - kp * rows(1))
        u_lin[:, (k + 2) * n :] += np.eye(n)  # + u*
        k_obs = float(cl.k_obs)
        leader = int(cl.leader)
        G_obs = k_obs * G
        G_obs[leader] = 0.0  # p^_1 = p_1 exactly: p^_1' = v_1 (the leader senses no one anyway)
        heads = [rows(0), kp * rows(1)] + ([rows(4)] if self.estimator else [])
        ys = [v_sel, u_lin] + ([v_sel - G_obs @ rows(4)] if self.estimator else [])
        self.op_rhs = np.vstack(heads + ys)
        self.m = len(heads)  # rows p_rel, k_p p*_ij, (diff): m E rows, then k n rows of y'
        # the diagonals p_rel_k . (row b of edge k), b = 0..m-1, of the (m E, E) product below
        self._diag = np.array([[(b * ne + e) * ne + e for e in range(ne)] for b in range(self.m)])
        # the nonlinear part of (u, (p^')) from the per-edge rows p_rel r_b, one block per head
        nl = np.zeros(((k - 1) * n, (self.m - 1) * ne))
        nl[:n, :ne] = sign * G
        if self.estimator:
            nl[n:, ne:] = G_obs
        self.G_nl = nl
        self.G = G
        self.k_obs = k_obs
        self.leader = leader
        self.k = k
        self._z = np.zeros((nb * n, 3))  # [p; v; (p^); p*; v*; u*]
        self._des = self._z[k * n :].reshape(3, 3 * n)  # a view: p*, v*, u* (agent-major rows)
        traj = cl.traj
        motion = getattr(traj, "motion", None)
        if type(motion).__name__ == "SimilarityMotion":
            self._states = SimilarityStates(cl.spec)
            self._fill: Callable[[float], None] = self._fill_similarity
        else:
            self._traj = traj
            self._fill = self._fill_generic

    def _fill_similarity(self, t: float) -> None:
        self._states.into(t, self._des)

    def _fill_generic(self, t: float) -> None:
        ps, vs, us = self._traj.states_at(t)
        d = self._des.reshape(3, self.n, 3)
        d[0], d[1], d[2] = ps, vs, us

    def _load(self, t: float, y: np.ndarray) -> np.ndarray:
        """The stacked state [p; v; (p^); p*; v*; u*] at (t, y) (a preallocated buffer)."""
        kn = self.k * self.n
        self._fill(t)
        z = self._z
        z[:kn] = y[: 3 * kn].reshape(kn, 3)
        return z

    def edge_terms(self, t: float, y: np.ndarray) -> np.ndarray:
        """(4 or 5, E, 3): p_rel, p*_ij, v~, v*_ij (and the estimator difference) at (t, y)."""
        return (self.op @ self._load(t, y)).reshape(-1, self.ne, 3)

    def edge_terms_many(self, ts: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """(K, 4 or 5, E, 3): :meth:`edge_terms` at every (ts[k], ys[k]) (ys: (K, state)), from one
        stacked product (the samples a solver step covers, recorded together; issue #27)."""
        kn = self.k * self.n
        z = np.empty((len(ts),) + self._z.shape)
        z[:, :kn] = ys[:, : 3 * kn].reshape(len(ts), kn, 3)
        for k, t in enumerate(ts):
            self._fill(float(t))
            z[k, kn:] = self._z[kn:]
        return np.matmul(self.op, z).reshape(len(ts), -1, self.ne, 3)

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """eq. [eq:ui] (and [eq:observer]); the leader's row of G is zero, so u_1 = u_1*.

        -k_p pi_g p* + k_d v~ = k_d v~ - k_p p* + p_rel (p_rel . k_p p*) / ||p_rel||^2, and
        -K pi_g diff = -K diff + K p_rel (p_rel . diff) / ||p_rel||^2: one product for every
        linear part, one for the dot products, one for the sums over the edges of each agent."""
        ne, m = self.ne, self.m
        # np.dot, not @: at these sizes matmul's dispatch costs twice as much (issue #27)
        R = np.dot(self.op_rhs, self._load(t, y))
        prel = R[:ne]
        dots = np.dot(R[: m * ne], prel.T).ravel()[self._diag]  # ||p_rel||^2, p_rel . row b
        w = prel * (dots[1:] / dots[0])[:, :, None]  # (m - 1, E, 3)
        out = R[m * ne :]  # (k n, 3): v, u, (p^') up to the nonlinear part, as y is laid out
        out[self.n :] += np.dot(self.G_nl, w.reshape(-1, 3))
        return out.reshape(-1)
