"""Distances along a simulated run between solver steps: the closest approach of every pair of
agents (issue #22.1, Assumption 3) and the first meeting of a sensing edge
(:func:`hermite_min_distance`).

The paper's Assumption 3 is "no inter-agent collisions and occlusions occur": it concerns every
pair of agents, not only the sensing edges.  :class:`ClosestTracker` keeps, during the run, the
smallest distance ||p_a(t) - p_b(t)|| over all pairs a < b and all t, with the pair and the time.

No O(n^2) work per step at scale.  Between two accepted solver steps every agent's position is the
cubic Hermite interpolant P_a(s), s in [0, 1], of (p, h v) at the steps, and from
P_a'(s) = 6 s (1 - s) (p1 - p0) + (3s^2 - 4s + 1) h v0 + (3s^2 - 2s) h v1,
||P_a'(s)|| <= L_a = 1.5 ||p1 - p0|| + h ||v0|| + h ||v1||.  So a pair whose
distance dips below the current minimum ``best`` somewhere in the step is closer than
``best + L_a + L_b <= best + 2 max_a L_a`` at the step's end: only those pairs are candidates
(all pairs below :data:`BRUTE_FORCE_AGENTS` agents; above, a scipy ``cKDTree`` ball query kept
across steps with a proven drift margin, the agents' motion measured in the frame of the desired
rotation: ``_motion_bound``, ``_candidates``), and each candidate's minimum over the step is found exactly on its interpolant (the real
roots of d/ds ||D(s)||^2, degree 5) where it may beat the current minimum by more than
:data:`REL_TOL` of it.  The recorded minimum is within REL_TOL (relative) of the minimum of the
interpolant, the integrator's own approximation of the run: simulation evidence, not proof.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

#: below this many agents every pair is a candidate (n(n-1)/2 distances per step, vectorised)
BRUTE_FORCE_AGENTS = 48
#: a candidate pair is refined exactly only when it may beat the current minimum by more than
#: this relative amount: the recorded minimum is within REL_TOL of the interpolant's minimum
REL_TOL = 1e-3
_GRID = 16
_S = np.linspace(0.0, 1.0, _GRID + 1)
_EMPTY = np.zeros(0, dtype=np.intp)


@dataclass(frozen=True)
class ClosestApproach:
    """The smallest distance between any two agents along a run (simulation evidence)."""

    i: int  # spec ids, i < j in spec order
    j: int
    t: float
    distance: float
    edge: bool  # True when (i, j) or (j, i) is a sensing edge

    def describe(self) -> str:
        kind = "a sensing edge" if self.edge else "not a sensing edge"
        return (
            f"closest approach of any two agents: {self.i} and {self.j} ({kind}), "
            f"distance {self.distance:.4g} at t = {self.t:.4g} s"
        )

    def as_dict(self) -> dict:
        return {
            "agents": [self.i, self.j],
            "t": self.t,
            "distance": self.distance,
            "sensing_edge": self.edge,
        }


def _norms(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ij,ij->i", x, x))


def _cubic_min(
    c0: np.ndarray, c1: np.ndarray, c2: np.ndarray, c3: np.ndarray
) -> tuple[float, float]:
    """min over s in [0, 1] of ||c0 + c1 s + c2 s^2 + c3 s^3|| (3-vectors), as (distance, s)."""
    cs = (c0, c1, c2, c3)
    coef = np.zeros(7)
    for a in range(4):
        for b in range(4):
            coef[a + b] += float(cs[a] @ cs[b])
    poly = np.polynomial.Polynomial(coef)
    pts = [0.0, 1.0]
    for r in map(complex, poly.deriv().roots()):
        if abs(r.imag) < 1e-7 and 0.0 <= r.real <= 1.0:
            pts.append(float(r.real))
    vals = [poly(x) for x in pts]
    k = int(np.argmin(vals))
    return float(np.sqrt(max(vals[k], 0.0))), pts[k]


class ClosestTracker:
    """Running minimum of the distance between every pair of agents (see the module docstring).

    ``ids``: spec ids in state order; ``edges``: the sensing edges as (i, j) spec ids."""

    def __init__(
        self,
        ids: list[int],
        edges: list[tuple[int, int]],
        rotation: tuple[np.ndarray, float] | None = None,
    ) -> None:
        """``rotation``: (unit axis a, rate w) of the desired motion R(t) = exp(w t [a]x), used
        only to measure the agents' motion in the desired frame above BRUTE_FORCE_AGENTS."""
        self.ids = ids
        self.n = len(ids)
        self._edges = {frozenset(e) for e in edges}
        self.best = np.inf
        self.pair: tuple[int, int] = (0, 1)
        self.t = 0.0
        self.candidates_checked = 0  # work units: candidate pairs screened on the grid
        self.refined = 0  # candidate pairs whose exact minimum was computed
        if self.n <= BRUTE_FORCE_AGENTS:
            self._iu, self._ju = np.triu_indices(self.n, 1)
        self.refreshes = 0  # k-d tree queries after the first sample (work units)
        self._pairs: tuple[np.ndarray, np.ndarray] | None = None  # k-d tree candidates
        self._drift = np.zeros(self.n)
        self._radius = 0.0
        axis = np.zeros(3) if rotation is None else np.asarray(rotation[0], dtype=float)
        self._w = 0.0 if rotation is None else float(rotation[1])
        self._k = np.array(
            [[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]]
        )  # [a]x

    def start(self, t: float, p: np.ndarray) -> None:
        """The closest pair at the first sample (one nearest-neighbour query)."""
        if self.n < 2:
            return
        if self.n <= BRUTE_FORCE_AGENTS:
            d = _norms(p[self._ju] - p[self._iu])
            k = int(np.argmin(d))
            self._set(float(d[k]), int(self._iu[k]), int(self._ju[k]), t)
            return
        from scipy.spatial import cKDTree

        dist, nb = cKDTree(p).query(p, k=2)
        a = int(np.argmin(dist[:, 1]))
        self._set(float(dist[a, 1]), a, int(nb[a, 1]), t)

    def _set(self, d: float, a: int, b: int, t: float) -> None:
        if d < self.best:
            a, b = min(a, b), max(a, b)
            self.best, self.pair, self.t = float(d), (a, b), float(t)

    def step(
        self, t0: float, t1: float, p0: np.ndarray, v0: np.ndarray, p1: np.ndarray, v1: np.ndarray
    ) -> None:
        """Account for the step [t0, t1] with positions/velocities (n, 3) at both ends."""
        if self.n < 2:
            return
        h = t1 - t0
        dp = p1 - p0
        c1, hv1 = h * v0, h * v1
        if self.n <= BRUTE_FORCE_AGENTS:
            # quick screen: P_a'(s) = 6 s (1 - s) dp_a + (3s^2 - 4s + 1) h v0_a + (3s^2 - 2s) h v1_a,
            # so ||P_a'|| <= lmax = sqrt(3) (1.5 max|dp| + h max|v0| + h max|v1|) for every agent:
            # no pair beats ``best`` in this step unless closer than best + 2 lmax at its end
            lmax = math.sqrt(3.0) * (
                1.5 * float(np.abs(dp).max()) + float(np.abs(c1).max()) + float(np.abs(hv1).max())
            )
            iu, ju = self._iu, self._ju
            d1 = _norms(p1[ju] - p1[iu])
            if float(d1.min()) - 2.0 * lmax >= self.best:
                return
            lip = 1.5 * _norms(dp) + _norms(c1) + _norms(hv1)  # per agent, in units of s
            keep = d1 - lip[iu] - lip[ju] < self.best
            a, b = iu[keep], ju[keep]
        c2 = 3.0 * dp - 2.0 * c1 - hv1
        c3 = -2.0 * dp + c1 + hv1
        if self.n > BRUTE_FORCE_AGENTS:
            m = self._motion_bound(h, p0, c1, c2, c3)
            a, b = self._candidates(p1, m)
            if not a.size:
                return
            keep = _norms(p1[b] - p1[a]) - m[a] - m[b] < self.best
            a, b = a[keep], b[keep]
        if not a.size:
            return
        self._refine(t0, h, a, b, p0[b] - p0[a], c1[b] - c1[a], c2[b] - c2[a], c3[b] - c3[a])

    def _motion_bound(
        self, h: float, p0: np.ndarray, c1: np.ndarray, c2: np.ndarray, c3: np.ndarray
    ) -> np.ndarray:
        """Per agent, M_a (units of s) bounding the path length over the step of
        Q_a(t) = exp(w t [a]x) (P_a(t) - Pbar(t)), the agent's position relative to the centroid in
        the frame of the desired rotation (Pbar: the mean of the interpolants).

        Distances do not change under a rigid motion applied to both agents, so
        d_ab(t) = ||Q_b(t) - Q_a(t)||.  With E = P_a - Pbar (a cubic in s) and theta = w h,
        ||dQ_a/ds|| = ||E'(s) + theta a x E(s)||, a cubic whose monomial coefficients f_k bound it
        by M_a = sum_k ||f_k||: a formation rotating rigidly, as the desired one does, has M ~ 0
        where the inertial bound L_a is ~ w h |p_a|."""
        e = [c - c.mean(axis=0) for c in (p0, c1, c2, c3)]
        f = [e[1], 2.0 * e[2], 3.0 * e[3]]
        th = self._w * h
        if th != 0.0:
            kt = self._k.T * th  # x @ kt = theta a x x
            f = [f[0] + e[0] @ kt, f[1] + e[1] @ kt, f[2] + e[2] @ kt, e[3] @ kt]
        return np.sum([_norms(x) for x in f], axis=0)

    def _candidates(self, p1: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pairs that may come closer than ``best`` in this step, kept across steps.

        At a refresh (the step's end t_r, drifts reset to 0) the set is every pair closer than
        best + 2R, R = max(best / 2, 2 max_a M_a), from one k-d tree ball query.  In a later step
        ending at t, d_ab >= d_ab(t_r) - drift_a - drift_b over the step, drift_a = the sum of M_a
        since t_r (this step included), so a pair outside the set stays at least ``best`` apart
        while max drift <= R (``best`` only decreases); beyond that the set is rebuilt."""
        if self._pairs is not None and float((self._drift + m).max()) <= self._radius:
            self._drift += m
            return self._pairs
        from scipy.spatial import cKDTree

        self._radius = max(0.5 * self.best, 2.0 * float(m.max()))
        self._drift = np.zeros(self.n)
        found = cKDTree(p1).query_pairs(self.best + 2.0 * self._radius, output_type="ndarray")
        self.refreshes += 1
        self._pairs = (found[:, 0], found[:, 1]) if found.size else (_EMPTY, _EMPTY)
        return self._pairs

    def _refine(
        self,
        t0: float,
        h: float,
        a: np.ndarray,
        b: np.ndarray,
        d0: np.ndarray,
        d1: np.ndarray,
        d2: np.ndarray,
        d3: np.ndarray,
    ) -> None:
        """Candidates (a, b): the pair's cubic on a grid of ``_GRID`` + 1 points (vectorised); the
        exact minimum (polynomial roots) only where the grid's Lipschitz lower bound is below the
        current minimum by more than REL_TOL of it."""
        s = _S[None, :, None]
        pts = d0[:, None, :] + s * (d1[:, None, :] + s * (d2[:, None, :] + s * d3[:, None, :]))
        dist = np.sqrt(np.einsum("kgq,kgq->kg", pts, pts))  # (K, grid + 1)
        # the pair's D'(s) bound from its Hermite data: D(1) - D(0) = d1 + d2 + d3, D'(0) = d1,
        # D'(1) = d1 + 2 d2 + 3 d3
        lip = 1.5 * _norms(d1 + d2 + d3) + _norms(d1) + _norms(d1 + 2.0 * d2 + 3.0 * d3)
        low = dist.min(axis=1) - lip / (2.0 * _GRID)
        self.candidates_checked += int(a.size)
        for k in np.nonzero(low < self.best * (1.0 - REL_TOL))[0]:
            self.refined += 1
            d, sk = _cubic_min(d0[k], d1[k], d2[k], d3[k])
            self._set(d, int(a[k]), int(b[k]), t0 + sk * h)

    def result(self) -> ClosestApproach | None:
        if self.n < 2 or not np.isfinite(self.best):
            return None
        i, j = self.ids[self.pair[0]], self.ids[self.pair[1]]
        return ClosestApproach(i, j, self.t, self.best, frozenset((i, j)) in self._edges)


# ----------------------------------------------------------------------------- sensing edges
def hermite_min_distance(
    D0: np.ndarray,
    V0: np.ndarray,
    D1: np.ndarray,
    V1: np.ndarray,
    h: float,
    threshold: float,
    grid: int = 4,
) -> tuple[float, float, int] | None:
    """First s in [0, 1] where the cubic Hermite interpolant D(s) of relative positions
    (D(0) = D0, D(1) = D1, D'(0) = h V0, D'(1) = h V1; one row per edge) is shorter than
    ``threshold``, as (distance, s, edge); None when no edge gets that close.

    Cannot miss a dip between samples: on [0, 1], ||D'(s)|| <= L = ||c1|| + 2||c2|| + 3||c3|| (the
    monomial coefficients), so min ||D|| >= min over a grid of spacing 1/grid minus L/(2 grid).
    Only edges whose bound is below the threshold are refined, exactly: the real roots in [0, 1]
    of d/ds ||D(s)||^2 (degree 5) and of ||D(s)||^2 - threshold^2 (degree 6)."""
    nrm = lambda x: np.sqrt(np.einsum("ij,ij->i", x, x))  # noqa: E731
    # quick screen (the common case, issue #27): D'(s) = 6 s (1 - s) (D1 - D0) + (3s^2 - 4s + 1) h V0
    # + (3s^2 - 2s) h V1, so ||D'|| <= L = sqrt(3) (1.5 max|D1 - D0| + h max|V0| + h max|V1|) (max
    # over components) on [0, 1], and ||D(s)|| >= max(||D0|| - L s, ||D1|| - L (1 - s)) >=
    # (||D0|| + ||D1|| - L) / 2: when every edge passes, no edge can get that close
    lmax = math.sqrt(3.0) * (
        1.5 * float(np.abs(D1 - D0).max()) + h * (float(np.abs(V0).max()) + float(np.abs(V1).max()))
    )
    if float(np.min(nrm(D0) + nrm(D1))) - lmax >= 2.0 * threshold:
        return None
    c0, c1 = D0, V0 * h
    c2 = 3.0 * (D1 - D0) - 2.0 * c1 - V1 * h
    c3 = 2.0 * (D0 - D1) + c1 + V1 * h
    lip = nrm(c1) + 2.0 * nrm(c2) + 3.0 * nrm(c3)
    ss = np.linspace(0.0, 1.0, grid + 1)
    dmin = np.full(len(D0), np.inf)
    for sv in ss:
        dmin = np.minimum(dmin, nrm(c0 + sv * (c1 + sv * (c2 + sv * c3))))
    cand = np.nonzero(dmin - lip / (2.0 * grid) < threshold)[0]
    best: tuple[float, float, int] | None = None
    for k in cand:
        # ||D(s)||^2 = sum_q (c0 + c1 s + c2 s^2 + c3 s^3)_q^2 as a polynomial in s (low order first)
        coef = np.zeros(7)
        cs = (c0[k], c1[k], c2[k], c3[k])
        for a in range(4):
            for b in range(4):
                coef[a + b] += float(cs[a] @ cs[b])
        poly = np.polynomial.Polynomial(coef)
        pts = list(np.linspace(0.0, 1.0, 65))  # a fine grid besides the stationary points
        for r in map(complex, poly.deriv().roots()):
            if abs(r.imag) < 1e-7 and -1e-12 <= r.real <= 1.0 + 1e-12:
                pts.append(min(max(float(r.real), 0.0), 1.0))
        thr2 = threshold * threshold
        if min(poly(x) for x in pts) >= thr2:
            continue
        if poly(0.0) < thr2:
            s_first = 0.0
        else:  # the first crossing: the smallest root of ||D||^2 = threshold^2 in [0, 1]
            crossings = [
                float(r.real)
                for r in map(complex, (poly - thr2).roots())
                if abs(r.imag) < 1e-9 and -1e-12 <= r.real <= 1.0 + 1e-12
            ]
            s_first = (
                min(max(min(crossings), 0.0), 1.0)
                if crossings
                else min(x for x in pts if poly(x) < thr2)
            )
        if poly(s_first) > 4.0 * thr2:  # a wrong root (distance > 2x threshold): the first closer grid point
            s_first = min(x for x in pts if poly(x) < thr2)
        if best is None or s_first < best[1]:
            best = (float(np.sqrt(max(poly(s_first), 0.0))), s_first, int(k))
    return best
