"""Closest approach of every pair of agents along a simulated run (issue #22.1, Assumption 3).

The paper's Assumption 3 is "no inter-agent collisions and occlusions occur": it concerns every
pair of agents, not only the sensing edges.  :class:`ClosestTracker` keeps, during the run, the
smallest distance ||p_a(t) - p_b(t)|| over all pairs a < b and all t, with the pair and the time.

No O(n^2) work per step at scale.  Between two accepted solver steps every agent's position is the
cubic Hermite interpolant P_a(s), s in [0, 1], of (p, h v) at the steps, and from
P_a'(s) = 6 s (1 - s) (p1 - p0) + (3s^2 - 4s + 1) h v0 + (3s^2 - 2s) h v1,
||P_a'(s)|| <= L_a = 1.5 ||p1 - p0|| + h ||v0|| + h ||v1||.  So a pair whose
distance dips below the current minimum ``best`` somewhere in the step is closer than
``best + L_a + L_b <= best + 2 max_a L_a`` at the step's end: only those pairs are candidates
(a scipy ``cKDTree.query_pairs`` ball query above :data:`BRUTE_FORCE_AGENTS` agents, all pairs
below), and each candidate's minimum over the step is found exactly on its interpolant (the real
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

    def __init__(self, ids: list[int], edges: list[tuple[int, int]]) -> None:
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
            self.best, self.pair, self.t = d, (a, b), t

    def step(
        self, t0: float, t1: float, p0: np.ndarray, v0: np.ndarray, p1: np.ndarray, v1: np.ndarray
    ) -> None:
        """Account for the step [t0, t1] with positions/velocities (n, 3) at both ends."""
        if self.n < 2:
            return
        h = t1 - t0
        dp = p1 - p0
        # quick screen: P_a'(s) = 6 s (1 - s) dp_a + (3s^2 - 4s + 1) h v0_a + (3s^2 - 2s) h v1_a, so
        # ||P_a'|| <= lmax = sqrt(3) (1.5 max|dp| + h max|v0| + h max|v1|) for every agent, and no
        # pair can beat ``best`` in this step unless it is closer than best + 2 lmax at its end
        lmax = math.sqrt(3.0) * (
            1.5 * float(np.abs(dp).max()) + h * (float(np.abs(v0).max()) + float(np.abs(v1).max()))
        )
        if self.n <= BRUTE_FORCE_AGENTS:
            iu, ju = self._iu, self._ju
            d1 = _norms(p1[ju] - p1[iu])
            if float(d1.min()) - 2.0 * lmax >= self.best:
                return
        c1, hv1 = h * v0, h * v1
        c2 = 3.0 * dp - 2.0 * c1 - hv1
        c3 = -2.0 * dp + c1 + hv1
        lip = 1.5 * _norms(dp) + _norms(c1) + _norms(hv1)  # per agent, in units of s
        if self.n <= BRUTE_FORCE_AGENTS:
            keep = d1 - lip[iu] - lip[ju] < self.best
            a, b = iu[keep], ju[keep]
        else:
            from scipy.spatial import cKDTree

            radius = self.best + 2.0 * min(float(lip.max()), lmax)
            found = cKDTree(p1).query_pairs(radius, output_type="ndarray")
            if not found.size:
                return
            a, b = found[:, 0], found[:, 1]
            keep = _norms(p1[b] - p1[a]) - lip[a] - lip[b] < self.best
            a, b = a[keep], b[keep]
        if not a.size:
            return
        self._refine(t0, h, a, b, p0[b] - p0[a], c1[b] - c1[a], c2[b] - c2[a], c3[b] - c3[a])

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
