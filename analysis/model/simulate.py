"""Closed-loop simulator (eqs. [eq:double integrator], [eq:ui]) with the estimator of Theorem 1.

State: positions p and velocities v of all n agents (the leader follows u_1 = u_1*(t)) and, with
``estimator=True``, the estimates p^_i of [eq:observer] (p^_1 = p_1).  The right-hand side is
vectorised over edges (one sparse incidence product), no per-agent Python loop.

``mode="closed-loop"`` is the real cascade; ``mode="unforced"`` makes every follower measure
its neighbors' *desired* states, which decouples the followers and realises, in one run, the
unforced error systems x~_ij' = -A_i(g_i(t)) x~_ij of Lemma 2, Lemma 3 and Theorem 2 to which
Theorem 3 is applied (every neighbor on its desired trajectory, so x~_il = x~_ij).

Tolerances: rtol = 1e-8 and an absolute tolerance of 1e-10 per component, so that no agent's
error is hidden by solve_ivp's RMS norm; a bearing that becomes undefined (two agents joined by
an edge closer than ``collision_distance``) stops the run with the agents and the time
(Assumption 3 violated).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import BearcertError, CollisionError, SimulationBudgetError
from ..spec import Spec
from ..status import SimMode
from ..tolerances import MAX_RHS_EVALUATIONS, SIM_ATOL, SIM_RTOL
from .trajectory import DesiredTrajectory, initial_states


@dataclass(frozen=True)
class SimResult:
    t: np.ndarray  # (K,)
    p: np.ndarray  # (K, n, 3)
    v: np.ndarray  # (K, n, 3)
    p_hat: np.ndarray | None  # (K, n, 3) estimates (Theorem 1)
    edge_errors: np.ndarray  # (K, E) ||x~_ij(t)||
    edges: list[tuple[int, int]]
    ids: list[int]
    mode: str
    nfev: int
    diverged: bool = False  # stopped because the state grew beyond 1e6 x its initial size

    def edge_error(self, i: int, j: int) -> np.ndarray:
        return self.edge_errors[:, self.edges.index((i, j))]


class ClosedLoop:
    """The vectorised right-hand side for a spec."""

    def __init__(
        self,
        spec: Spec,
        traj: DesiredTrajectory | None = None,
        *,
        mode: str = "closed-loop",
        estimator: bool = False,
        observer_gain: float = 1.0,
        control_sign: float = 1.0,
    ) -> None:
        self.spec = spec
        self.traj = traj or DesiredTrajectory(spec)
        mode = SimMode(mode).value  # a typo ("unforcd") is an error, not a closed-loop run
        self.n = len(spec.agents)
        self.mode = mode
        self.estimator = estimator
        self.k_obs = observer_gain
        self.sign = control_sign  # -1 breaks the law on purpose (tests of the cross-check)
        idx = self.traj.index
        self.ei = np.array([idx[e.i] for e in self.traj.edges], dtype=int)
        self.ej = np.array([idx[e.j] for e in self.traj.edges], dtype=int)
        by_id = {a.id: a for a in spec.agents}
        self.kp = np.array([float(by_id[e.i].kp) for e in self.traj.edges])
        self.kd = np.array([float(by_id[e.i].kd) for e in self.traj.edges])
        self.leader = idx[spec.leader.id]
        from scipy.sparse import csr_matrix

        # incidence (agent i <- edge k): sums the per-edge terms into u_i with one sparse product
        ne = len(self.ei)
        self.gather = csr_matrix((np.ones(ne), (self.ei, np.arange(ne))), shape=(self.n, ne))
        self.sel_i = self.gather.T.tocsr()  # (E, n): row k picks agent i of edge k
        self.sel_j = csr_matrix((np.ones(ne), (np.arange(ne), self.ej)), shape=(ne, self.n))
        self.diff = (self.sel_j - self.sel_i).tocsr()  # p_j - p_i per edge

    def initial_state(self) -> np.ndarray:
        t0 = np.zeros(1)
        ps, vs = self.traj.positions(t0)[0], self.traj.velocities(t0)[0]
        p, v = initial_states(self.spec, self.traj)
        if self.mode == "unforced":
            # follower i starts with the error of its worst edge, its neighbors on their desired states
            p_act, v_act = p, v
            p, v = ps.copy(), vs.copy()
            for a in self.spec.followers:
                i = self.traj.index[a.id]
                best, best_n = None, -1.0
                for j_id in a.neighbors:
                    j = self.traj.index[j_id]
                    dp = (p_act[j] - p_act[i]) - (ps[j] - ps[i])
                    dv = (v_act[j] - v_act[i]) - (vs[j] - vs[i])
                    nrm = float(np.sqrt(dp @ dp + dv @ dv))
                    if nrm > best_n:
                        best, best_n = (dp, dv), nrm
                p[i], v[i] = ps[i] - best[0], vs[i] - best[1]  # x~_ij = -(d_i) when j is exact
        parts = [p.ravel(), v.ravel()]
        if self.estimator:
            p_hat = np.zeros_like(p)
            p_hat[self.leader] = p[self.leader]
            parts.append(p_hat.ravel())
        return np.concatenate(parts)

    def split(self, y: np.ndarray):
        n3 = 3 * self.n
        p = y[..., :n3].reshape(y.shape[:-1] + (self.n, 3))
        v = y[..., n3 : 2 * n3].reshape(y.shape[:-1] + (self.n, 3))
        ph = y[..., 2 * n3 :].reshape(y.shape[:-1] + (self.n, 3)) if self.estimator else None
        return p, v, ph

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        self.calls = getattr(self, "calls", 0) + 1
        if self.calls > MAX_RHS_EVALUATIONS:
            raise SimulationBudgetError(
                f"the simulation needed more than {MAX_RHS_EVALUATIONS} right-hand-side evaluations (stopped at t = {t:.4g} s)"
            )
        p, v, ph = self.split(y)
        if self.mode == "unforced":
            ps, vs, us = self.traj.states_at(t)
            pstar = self.diff @ ps
            prel = self.sel_j @ ps - self.sel_i @ p
            vtil = self.sel_i @ (vs - v)
        else:
            pstar, dvs, us = self.traj.edge_states_at(t, self.diff)
            prel = self.diff @ p
            vtil = self.diff @ v - dvs
        dist = np.sqrt(np.einsum("ij,ij->i", prel, prel))
        g = prel / dist[:, None]
        term = (
            -self.kp[:, None] * (pstar - g * np.einsum("ij,ij->i", g, pstar)[:, None])
            + self.kd[:, None] * vtil
        )
        u = us + self.sign * (self.gather @ term)
        out = [v.ravel(), u.ravel()]
        if self.estimator:
            # eq. [eq:observer]: p^_i' = v_i - K sum_j pi_ij (p^_i - p^_j), p^_1 = p_1 (exact)
            diff = self.sel_i @ ph - (self.sel_j @ (ph if self.mode != "unforced" else p))
            corr = self.gather @ (diff - g * np.sum(g * diff, axis=1)[:, None])
            dph = v - self.k_obs * corr
            dph[self.leader] = v[self.leader]
            out.append(dph.ravel())
        return np.concatenate(out)

    def min_edge_distance(self, t: float, y: np.ndarray) -> tuple[float, int]:
        p, _, _ = self.split(y)
        if self.mode == "unforced":
            dd = self.sel_j @ self.traj.states_at(t)[0] - self.sel_i @ p
        else:
            dd = self.diff @ p
        d = np.sqrt(np.einsum("ij,ij->i", dd, dd))
        k = int(np.argmin(d))
        return float(d[k]), k


def _hermite_min_distance(t, p, v, ei, ej, pieces: int = 4) -> tuple[float, float, int]:
    """Smallest edge length between samples, from the cubic Hermite interpolant of p (p' = v)."""
    h = np.diff(t)[:, None, None]
    D0 = p[:-1, ej] - p[:-1, ei]
    D1 = p[1:, ej] - p[1:, ei]
    V0 = (v[:-1, ej] - v[:-1, ei]) * h
    V1 = (v[1:, ej] - v[1:, ei]) * h
    best = (np.inf, 0.0, 0)
    for s in np.linspace(0.0, 1.0, pieces + 1)[1:-1]:
        h00, h10, h01, h11 = (
            2 * s**3 - 3 * s**2 + 1,
            s**3 - 2 * s**2 + s,
            -2 * s**3 + 3 * s**2,
            s**3 - s**2,
        )
        D = h00 * D0 + h10 * V0 + h01 * D1 + h11 * V1
        d = np.sqrt(np.sum(D * D, axis=-1))
        k = np.unravel_index(int(np.argmin(d)), d.shape)
        if d[k] < best[0]:
            best = (float(d[k]), float(t[k[0]] + s * (t[k[0] + 1] - t[k[0]])), int(k[1]))
    # a relative position that turns by more than 90 degrees within one sample interval means the
    # agents passed (near) each other unresolved: take the distance of the chord to the origin
    dots = np.sum(D0 * D1, axis=-1)
    flip = np.argwhere(dots < 0)
    if flip.size:
        d0, d1 = D0[flip[:, 0], flip[:, 1]], D1[flip[:, 0], flip[:, 1]]
        w = d1 - d0
        s_ = np.clip(
            -np.sum(d0 * w, axis=-1) / np.maximum(np.sum(w * w, axis=-1), 1e-300), 0.0, 1.0
        )
        chord = np.linalg.norm(d0 + s_[:, None] * w, axis=-1)
        q = int(np.argmin(chord))
        k0, e = int(flip[q, 0]), int(flip[q, 1])
        if chord[q] < best[0]:
            best = (float(chord[q]), float(t[k0] + s_[q] * (t[k0 + 1] - t[k0])), e)
    return best


def simulate(
    spec: Spec,
    tf: float = 30.0,
    *,
    samples: int | None = None,
    mode: str = "closed-loop",
    estimator: bool = False,
    control_sign: float = 1.0,
    collision_distance: float | None = None,
    traj: DesiredTrajectory | None = None,
    rtol: float = SIM_RTOL,
    atol: float = SIM_ATOL,
) -> SimResult:
    from scipy.integrate import solve_ivp

    sys_ = ClosedLoop(spec, traj, mode=mode, estimator=estimator, control_sign=control_sign)
    y0 = sys_.initial_state()
    if collision_distance is None:  # 1% of the shortest desired edge length
        collision_distance = 0.01 * min(sys_.traj.distance_range(e)[0] for e in sys_.traj.edges)
    if samples is not None:
        samples = max(samples, int(10 * tf) + 1)  # <= 0.1 s between samples for the Hermite check

    def event(t, y):
        return sys_.min_edge_distance(t, y)[0] - collision_distance

    event.terminal = True  # type: ignore[attr-defined]
    limit = 1e6 * (1.0 + float(np.max(np.abs(y0))))

    def blowup(t, y):
        return limit - float(np.max(np.abs(y)))

    blowup.terminal = True  # type: ignore[attr-defined]
    # samples=None: the integrator's own steps are the samples (no dense-output stages, and the
    # envelope is then checked at every step); otherwise a uniform grid
    t_eval = np.linspace(0.0, tf, samples) if samples is not None else None
    sol = solve_ivp(
        sys_.rhs,
        (0.0, tf),
        y0,
        method="DOP853",
        t_eval=t_eval,
        events=[event, blowup],
        rtol=rtol,
        atol=atol,
    )
    if sol.status == 1 and sol.t_events[0].size:
        te = float(sol.t_events[0][0])
        d, k = sys_.min_edge_distance(te, sol.y_events[0][0])
        e = sys_.traj.edges[k]
        raise CollisionError(e.i, e.j, te, d)
    if sol.status < 0:
        raise BearcertError(f"integration failed: {sol.message}")
    Y = sol.y.T
    p, v, ph = sys_.split(Y)
    ps, vs = sys_.traj.positions(sol.t), sys_.traj.velocities(sol.t)
    if mode == "unforced":
        pj, vj = ps[:, sys_.ej], vs[:, sys_.ej]
    else:
        pj, vj = p[:, sys_.ej], v[:, sys_.ej]
    dp = (pj - p[:, sys_.ei]) - (ps[:, sys_.ej] - ps[:, sys_.ei])
    dv = (vj - v[:, sys_.ei]) - (vs[:, sys_.ej] - vs[:, sys_.ei])
    errs = np.sqrt(np.sum(dp**2, axis=-1) + np.sum(dv**2, axis=-1))
    edges = [(e.i, e.j) for e in sys_.traj.edges]
    # a pass-through between two solver steps escapes the event: check the Hermite interpolant too
    if mode == "unforced":
        P_ext = np.concatenate([p, ps], axis=1)
        V_ext = np.concatenate([v, vs], axis=1)
        dmin, tmin, kmin = _hermite_min_distance(sol.t, P_ext, V_ext, sys_.ei, sys_.ej + sys_.n)
    else:
        dmin, tmin, kmin = _hermite_min_distance(sol.t, p, v, sys_.ei, sys_.ej)
    if dmin < collision_distance:
        e = sys_.traj.edges[kmin]
        raise CollisionError(e.i, e.j, tmin, dmin)
    diverged = bool(sol.status == 1 and sol.t_events[1].size)
    return SimResult(sol.t, p, v, ph, errs, edges, sys_.traj.ids, mode, int(sol.nfev), diverged)


# ----------------------------------------------------------------------------- decay measurement
@dataclass(frozen=True)
class Decay:
    rate: float | None  # fitted exponential rate of the tail (1/s)
    window: tuple[float, float] | None
    overshoot: float  # max_t ||x(t)|| / ||x(0)||
    settling: float | None = None  # first t after which ||x|| stays below 1e-3 max ||x||


def measure_decay(
    t: np.ndarray, err: np.ndarray, *, floor: float = 1e-8, tail: float = 0.5
) -> Decay:
    """Rate of the upper envelope env(t) = max_{s >= t} ||x(s)|| (robust to the oscillation that the
    rotation causes), fitted by least squares on log env over the last ``tail`` fraction of the
    part of the run where env is above ``floor`` times its initial value."""
    x0 = float(err[0]) if err[0] > 0 else float(err.max())
    over = float(err.max() / x0) if x0 > 0 else 1.0
    env = np.maximum.accumulate(err[::-1])[::-1]
    below = np.nonzero(env < 1e-3 * err.max())[0]
    settling = float(t[below[0]]) if below.size else None
    ok = env > floor * max(x0, 1e-300)
    if ok.sum() < 20:
        return Decay(None, None, over, settling)
    last = int(np.nonzero(ok)[0][-1])
    first = int(last * (1.0 - tail))
    tt, ll = t[first : last + 1], np.log(env[first : last + 1])
    slope = float(np.polyfit(tt, ll, 1)[0])
    return Decay(-slope, (float(tt[0]), float(tt[-1])), over, settling)
