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

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import BearcertError, CollisionError, SimulationBudgetError
from ..spec import Spec
from ..status import CollisionPolicy, SimMode
from ..tolerances import DENSE_EDGE_LIMIT, MAX_RHS_EVALUATIONS, SIM_ATOL, SIM_RTOL
from .closest import ClosestApproach, ClosestTracker, hermite_min_distance
from .fastrhs import SmallLoop
from .trajectory import DesiredTrajectory, initial_states


@dataclass(frozen=True)
class Meeting:
    """Two agents joined by an edge closer than the collision distance (the first such time)."""

    run: str  # "closed loop" | "unforced"
    i: int
    j: int
    t: float
    distance: float
    threshold: float

    def describe(self) -> str:
        if self.run == "unforced":
            what = (
                f"in the unforced run (agent {self.i} against agent {self.j}'s desired position; "
                "not the real loop, so not Assumption 3)"
            )
        else:
            what = "in the closed loop"
        return (
            f"agents {self.i} and {self.j} meet at t = {self.t:.4g} s {what}: the first meeting, "
            f"distance {self.distance:.2g} < {self.threshold:.2g} (1% of the shortest desired "
            "edge), checked between every pair of solver steps"
        )


@dataclass(frozen=True)
class SimResult:
    t: np.ndarray  # (K,)
    p: np.ndarray | None  # (K, n, 3); None when the run was made with store_states=False
    v: np.ndarray | None  # (K, n, 3)
    p_hat: np.ndarray | None  # (K, n, 3) estimates (Theorem 1)
    edge_errors: np.ndarray  # (K, E) ||x~_ij(t)||
    edges: list[tuple[int, int]]
    ids: list[int]
    mode: str
    nfev: int
    diverged: bool = False  # stopped because the state grew beyond 1e6 x its initial size
    meeting: Meeting | None = None  # set when the run stopped at a meeting (on_collision="stop")
    steps: int = 0
    agent_scale: np.ndarray | None = None  # (K, n): max(|p_i|_inf, |v_i|_inf), kept without states
    rtol: float = SIM_RTOL
    atol: float = SIM_ATOL
    estimator_error: np.ndarray | None = None  # (K, n): ||p^_i - p_i|| when the estimator runs
    closest: ClosestApproach | None = None  # every pair of agents, closed loop only (closest.py)

    def index_of(self, agent: int) -> int:
        """Position of ``agent`` in ``ids`` (a dict lookup, built once)."""
        k = self.__dict__.get("_agent_index")
        if k is None:
            k = {a: n for n, a in enumerate(self.ids)}
            object.__setattr__(self, "_agent_index", k)
        return k[agent]

    def edge_error(self, i: int, j: int) -> np.ndarray:
        k = self.__dict__.get("_edge_index")
        if k is None:
            k = {e: n for n, e in enumerate(self.edges)}
            object.__setattr__(self, "_edge_index", k)
        return self.edge_errors[:, k[(i, j)]]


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
        self.kp = np.array([float(by_id[e.i].gains[0]) for e in self.traj.edges])
        self.kd = np.array([float(by_id[e.i].gains[1]) for e in self.traj.edges])
        self.leader = idx[spec.leader.id]
        from scipy.sparse import csr_matrix

        # incidence (agent i <- edge k): sums the per-edge terms into u_i with one sparse product
        ne = len(self.ei)
        self.gather = csr_matrix((np.ones(ne), (self.ei, np.arange(ne))), shape=(self.n, ne))
        self.sel_i = self.gather.T.tocsr()  # (E, n): row k picks agent i of edge k
        self.sel_j = csr_matrix((np.ones(ne), (np.arange(ne), self.ej)), shape=(ne, self.n))
        self.diff = (self.sel_j - self.sel_i).tocsr()  # p_j - p_i per edge
        # the operators the right-hand side applies: dense below DENSE_EDGE_LIMIT edges (a scipy
        # sparse product costs ~15 us of dispatch, a tiny dense one ~4 us), sparse above (issue
        # #17: at E = 40,000 a sparse product is 9x faster than fancy indexing)
        if ne <= DENSE_EDGE_LIMIT:
            self._D, self._Si, self._Sj, self._G = (
                m.toarray() for m in (self.diff, self.sel_i, self.sel_j, self.gather)
            )
        else:
            self._D, self._Si, self._Sj, self._G = self.diff, self.sel_i, self.sel_j, self.gather
        self.calls = 0
        # few edges: one dense block product per call and the desired states in closed form
        # (fastrhs.py; issue #27: the per-call overhead dominates at n = 4)
        self._small = SmallLoop(self) if ne <= DENSE_EDGE_LIMIT else None
        self._rhs_impl = self._small.rhs if self._small is not None else self.rhs_generic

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
                assert best is not None  # a follower has a neighbour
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

    def _gather(self, term: np.ndarray) -> np.ndarray:
        """sum over the edges (i, j) of agent i of the per-edge rows (one incidence product)."""
        return self._G @ term

    def rhs(self, t: float, y: np.ndarray) -> np.ndarray:
        """y' at (t, y), counted against MAX_RHS_EVALUATIONS (the small-formation fast path of
        fastrhs.py up to DENSE_EDGE_LIMIT edges, else :meth:`rhs_generic`)."""
        self.calls += 1
        if self.calls > MAX_RHS_EVALUATIONS:
            raise SimulationBudgetError(
                f"the simulation needed more than {MAX_RHS_EVALUATIONS} right-hand-side evaluations (stopped at t = {t:.4g} s)"
            )
        return self._rhs_impl(t, y)

    def edge_terms(
        self, t: float, y: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(p_rel, p*_ij, v~, v*_ij) per edge, each (E, 3): the relative position the bearing is
        measured from (against the neighbour's desired state when unforced), its desired value,
        the velocity error v~_ij and the desired relative velocity."""
        if self._small is not None:
            et = self._small.edge_terms(t, y)
            return et[0], et[1], et[2], et[3]
        p, v, _ = self.split(y)
        if self.mode == "unforced":
            ps, vs, _ = self.traj.states_at(t)
            return self._Sj @ ps - self._Si @ p, self._D @ ps, self._Si @ (vs - v), self._D @ vs
        pstar, dvs, _ = self.traj.edge_states_at(t, self.diff)
        return self._D @ p, pstar, self._D @ v - dvs, dvs

    def rhs_generic(self, t: float, y: np.ndarray) -> np.ndarray:
        """eq. [eq:ui] vectorised over edges (sparse or dense operators), any formation size."""
        p, v, ph = self.split(y)
        # per-edge differences by sparse products (selection matrices), not fancy indexing: the
        # gathers dominate at large n (issue #17: 6.9 ms vs 0.75 ms at E = 40,000)
        if self.mode == "unforced":
            ps, vs, us = self.traj.states_at(t)
            pstar = self._D @ ps
            prel = self._Sj @ ps - self._Si @ p
            vtil = self._Si @ (vs - v)
        else:
            pstar, dvs, us = self.traj.edge_states_at(t, self.diff)
            prel = self._D @ p
            vtil = self._D @ v - dvs
        dist = np.sqrt(np.einsum("ij,ij->i", prel, prel))
        g = prel / dist[:, None]
        term = (
            -self.kp[:, None] * (pstar - g * np.einsum("ij,ij->i", g, pstar)[:, None])
            + self.kd[:, None] * vtil
        )
        u = us + self.sign * self._gather(term)
        out = [v.ravel(), u.ravel()]
        if self.estimator:
            # eq. [eq:observer]: p^_i' = v_i - K sum_j pi_ij (p^_i - p^_j), p^_1 = p_1 (exact)
            diff = self._Si @ ph - self._Sj @ (ph if self.mode != "unforced" else p)
            corr = self._gather(diff - g * np.einsum("ij,ij->i", g, diff)[:, None])
            dph = v - self.k_obs * corr
            dph[self.leader] = v[self.leader]
            out.append(dph.ravel())
        return np.concatenate(out)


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
    atol: float | None = None,
    on_collision: str = "raise",
    store_states: bool = True,
) -> SimResult:
    """Integrate the closed loop (or the unforced error systems) with DOP853, step by step.

    Between every two accepted steps the relative position of every edge is the cubic Hermite
    interpolant of (p, v) at the steps, and its distance is bounded from below rigorously
    (:func:`hermite_min_distance`): a meeting between samples cannot be missed, and the first one
    is the one reported.  ``on_collision="raise"`` raises :class:`CollisionError` naming the run
    and the first time; ``"stop"`` returns the run up to the meeting with ``meeting`` set.

    Memory: only the samples are stored (a uniform grid of ``samples`` points, or the solver's
    steps when ``samples`` is None), never the solver's own history; ``store_states=False`` keeps
    only the per-edge error norms (K, E), not the (K, n, 3) states.

    BLAS runs single-threaded inside: the stepper's products are (3n x 12) matrix-vector products,
    memory-bound, and OpenBLAS's threads only contend for the cores (4x slower at n = 20,000 on
    this 2-core machine; issue #17)."""
    from threadpoolctl import threadpool_limits

    if atol is None:
        # the absolute tolerance in the formation's own length unit (the power of two nearest its
        # median desired edge, as the validated route uses): a fixed 1e-10 was larger than every
        # state of a formation drawn at 1e-11 (a false simulated collision) and cut the measured
        # rates of one at 1e-5 (the red team of the unit change)
        from .validated.units import unit_of_spec

        atol = math.ldexp(SIM_ATOL, unit_of_spec(spec))
    with threadpool_limits(limits=1, user_api="blas"):
        return _simulate(
            spec, tf, samples=samples, mode=mode, estimator=estimator,
            control_sign=control_sign, collision_distance=collision_distance, traj=traj,
            rtol=rtol, atol=atol, on_collision=on_collision, store_states=store_states,
        )  # fmt: skip


def _simulate(
    spec: Spec,
    tf: float,
    *,
    samples: int | None,
    mode: str,
    estimator: bool,
    control_sign: float,
    collision_distance: float | None,
    traj: DesiredTrajectory | None,
    rtol: float,
    atol: float,
    on_collision: str | CollisionPolicy,
    store_states: bool,
) -> SimResult:
    from scipy.integrate import DOP853

    try:
        policy = CollisionPolicy(on_collision)
    except ValueError:
        raise ValueError("on_collision must be 'raise' or 'stop'") from None
    sys_ = ClosedLoop(spec, traj, mode=mode, estimator=estimator, control_sign=control_sign)
    y0 = sys_.initial_state()
    if collision_distance is None:  # 1% of the shortest desired edge length
        collision_distance = 0.01 * min(sys_.traj.distance_range(e)[0] for e in sys_.traj.edges)
    if samples is not None:
        samples = max(samples, int(10 * tf) + 1)  # <= 0.1 s between samples
    limit = 1e6 * (1.0 + float(np.max(np.abs(y0))))
    n3 = 3 * sys_.n
    unforced = mode == "unforced"
    traj_ = sys_.traj

    def rel(t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Relative position and velocity of every edge (against the desired neighbour when unforced)."""
        prel, _, vtil, vstar = sys_.edge_terms(t, y)
        return prel, vtil + vstar

    def edge_err(ts: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """||x~_ij|| per sample and edge (K, E): x~_ij = (p_rel - p*_ij, v~_ij) at (ts[k], ys[k])."""
        if sys_._small is not None:
            et = sys_._small.edge_terms_many(ts, ys)  # (K, 4 or 5, E, 3)
        else:
            et = np.stack([np.stack(sys_.edge_terms(float(t), y)) for t, y in zip(ts, ys)])
        dp, vtil = et[:, 0] - et[:, 1], et[:, 2]
        return np.sqrt(np.einsum("kij,kij->ki", dp, dp) + np.einsum("kij,kij->ki", vtil, vtil))

    keep = 3 * n3 if estimator else 2 * n3
    n_edges = len(traj_.edges)
    # a uniform grid has a known size: preallocate (no list of rows stacked at the end, which
    # would hold every sample twice); the solver's steps as samples grow by doubling
    cap = samples if samples is not None else 256
    buf: dict[str, Any] = {
        "t": np.empty(cap),
        "err": np.empty((cap, n_edges)),
        "scale": np.empty((cap, sys_.n)),
        "y": np.empty((cap, keep)) if store_states else None,
        "est": np.empty((cap, sys_.n)) if estimator else None,
    }
    count = [0]

    def record(ts: np.ndarray, ys: np.ndarray) -> None:
        """Store the samples (ts[k], ys[k]), ys: (K, state) (every grid point of one solver step
        at once: one dense-output call, one stacked product for the edge errors; issue #27)."""
        k, m = count[0], len(ts)
        while k + m > buf["t"].shape[0]:  # only when the steps are the samples
            for key, arr in buf.items():
                if arr is not None:
                    buf[key] = np.concatenate([arr, np.empty_like(arr)])
        sl = slice(k, k + m)
        buf["t"][sl] = ts
        buf["err"][sl] = edge_err(ts, ys)
        buf["scale"][sl] = np.maximum(
            np.abs(ys[:, :n3]).reshape(m, sys_.n, 3).max(axis=2),
            np.abs(ys[:, n3 : 2 * n3]).reshape(m, sys_.n, 3).max(axis=2),
        )
        if store_states:
            buf["y"][sl] = ys[:, :keep]
        if estimator:  # ||p^_i - p_i|| per agent: what certify reports, without the states
            d = (ys[:, 2 * n3 : 3 * n3] - ys[:, :n3]).reshape(m, sys_.n, 3)
            buf["est"][sl] = np.sqrt(np.einsum("kij,kij->ki", d, d))
        count[0] = k + m

    grid = np.linspace(0.0, tf, samples) if samples is not None else None
    gk = 0
    record(np.zeros(1), y0[None, :])
    if grid is not None:
        gk = 1
    solver = DOP853(sys_.rhs, 0.0, y0, tf, rtol=rtol, atol=atol)
    meeting: Meeting | None = None
    diverged = False
    d_old, w_old = rel(0.0, y0)
    # the closest approach of every pair of agents (Assumption 3 concerns all pairs, not only the
    # sensing edges; closest.py): tracked in the real loop only
    rot = traj_.rotation
    pairs = (
        None
        if unforced
        else ClosestTracker(
            traj_.ids,
            [(e.i, e.j) for e in traj_.edges],
            None if rot is None else (rot.axis, rot.rate),
        )
    )
    if pairs is not None:
        pairs.start(0.0, y0[:n3].reshape(sys_.n, 3))
    y_old = y0
    steps = 0
    from .progress import time_bar

    tbar = time_bar(f"simulating ({mode})", tf, sys_.n)
    while solver.status == "running":
        msg = solver.step()
        if solver.status == "failed":
            raise BearcertError(f"integration failed: {msg}")
        steps += 1
        tbar.advance_to(solver.t)
        t0, t1, y1 = solver.t_old, solver.t, solver.y
        d_new, w_new = rel(t1, y1)
        hit = hermite_min_distance(d_old, w_old, d_new, w_new, t1 - t0, collision_distance)
        if pairs is not None:
            nn = sys_.n
            pairs.step(
                t0, t1, y_old[:n3].reshape(nn, 3), y_old[n3 : 2 * n3].reshape(nn, 3),
                y1[:n3].reshape(nn, 3), y1[n3 : 2 * n3].reshape(nn, 3),
            )  # fmt: skip
        if hit is not None:
            d, s_, k = hit
            e = traj_.edges[k]
            meeting = Meeting(
                "unforced" if unforced else "closed loop",
                e.i,
                e.j,
                t0 + s_ * (t1 - t0),
                d,
                collision_distance,
            )
            if policy is CollisionPolicy.RAISE:
                tbar.close()
                exc = CollisionError(e.i, e.j, meeting.t, d)
                exc.args = (
                    f"Assumption 3 violated: {meeting.describe()}"
                    if not unforced
                    else f"meeting {meeting.describe()}",
                )
                exc.run = meeting.run  # type: ignore[attr-defined]
                raise exc
            t1 = meeting.t  # keep the samples before the meeting, then stop
        if grid is not None:
            g1 = int(np.searchsorted(grid, t1, side="right"))  # the grid points up to t1
            if g1 > gk:
                record(grid[gk:g1], solver.dense_output()(grid[gk:g1]).T)
                gk = g1
        else:
            y_rec = y1 if meeting is None else solver.dense_output()(t1)
            record(np.array([t1]), y_rec[None, :])
        if meeting is not None:
            break
        if float(np.max(np.abs(y1))) > limit:
            diverged = True
            break
        d_old, w_old = d_new, w_new
        y_old = y1
    tbar.close()
    K = count[0]
    t_arr = buf["t"][:K]
    E = buf["err"][:K]
    p = v = ph = None
    if store_states:
        Y = buf["y"][:K]
        p = Y[:, :n3].reshape(-1, sys_.n, 3)
        v = Y[:, n3 : 2 * n3].reshape(-1, sys_.n, 3)
        ph = Y[:, 2 * n3 :].reshape(-1, sys_.n, 3) if estimator else None
    edges = [(e.i, e.j) for e in traj_.edges]
    return SimResult(
        t_arr,
        p,
        v,
        ph,
        E,
        edges,
        traj_.ids,
        mode,
        int(solver.nfev),
        diverged,
        meeting,
        steps,
        buf["scale"][:K],
        rtol,
        atol,
        buf["est"][:K] if estimator else None,
        pairs.result() if pairs is not None else None,
    )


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
