"""Desired trajectories p_i*(t), v_i*(t), u_i*(t) and desired bearings g_ij*(t), vectorised in t.

Two families (spec ``motion.kind``):

* ``similarity`` -- p_i*(t) = c(t) + s(t) R(t)^T p_i*(0) with R(t) = exp(w t [a]x), exact
  derivatives in closed form.  By the Remark after Theorem 1, g_ij*(t) = R(t)^T g_ij*(0):
  the bearings are periodic with period 2 pi/|w| whatever s(t) and c(t) (constant if w = 0).
* ``expression`` -- per-agent component strings in t, parsed by :mod:`bearcert.expr` (never
  eval'd), differentiated exactly by sympy and compiled to numpy.  The motion declares a
  period (checked on samples) or a finite horizon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import BearingUndefinedError, SpecError
from ..spec import Spec
from ..tolerances import COINCIDENCE_RTOL
from .geometry import bearing, rotation, skew


@dataclass(frozen=True)
class Edge:
    """Edge (i, j) of the sensing graph: agent i measures agent j."""

    i: int
    j: int


class DesiredTrajectory:
    """The desired motion of every agent of a spec (agents in spec order)."""

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.ids = [a.id for a in spec.agents]
        self.index = {aid: k for k, aid in enumerate(self.ids)}
        self.edges = [Edge(a.id, j) for a in spec.agents for j in a.neighbors]
        self._edges_of: dict[int, list[Edge]] = {}
        for e in self.edges:
            self._edges_of.setdefault(e.i, []).append(e)
        self._dist0: dict[Edge, float] | None = None
        m = spec.motion
        self.kind = m.kind
        if m.kind == "similarity":
            self.axis = np.asarray(m.axis, dtype=float)
            self.rate = float(m.rate)
            self.p0 = np.array([a.desired for a in spec.agents], dtype=float)
            self.period = 2.0 * math.pi / abs(self.rate) if self.rate != 0.0 else None
            self.horizon = None
            self.constant_bearings = self.rate == 0.0
        else:
            self._compile_expressions()
            self.period = m.period
            self.horizon = m.horizon
            self.constant_bearings = False
        self.check_bearings_defined()

    # ------------------------------------------------------------------ expression motions
    def _compile_expressions(self) -> None:
        import sympy

        from ..expr import parse_expression

        t = sympy.Symbol("t", real=True)
        funcs = []
        for a in self.spec.agents:
            comps = [
                parse_expression(a.trajectory[q], f"agent[{a.id}].trajectory[{q}]")
                for q in range(3)
            ]
            derivs = [
                comps,
                [sympy.diff(c, t) for c in comps],
                [sympy.diff(c, t, 2) for c in comps],
            ]
            funcs.append(
                [[sympy.lambdify(t, c, modules="numpy") for c in level] for level in derivs]
            )
        self._funcs = funcs
        if self.spec.motion.period is not None:
            period = self.spec.motion.period
            ts = np.linspace(0.0, period, 97)
            gap = np.max(np.abs(self._eval_expr(ts + period, 0) - self._eval_expr(ts, 0)))
            if not np.isfinite(gap) or gap > 1e-8 * (1.0 + np.max(np.abs(self._eval_expr(ts, 0)))):
                raise SpecError(
                    "motion.period",
                    f"the trajectories are not periodic with period {period:g} (mismatch {gap:.3g} on samples)",
                )

    def _eval_expr(self, t: np.ndarray, level: int, agents: list[int] | None = None) -> np.ndarray:
        """Level-``level`` states of the agents at indices ``agents`` (default: all), (T, k, 3)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ks = range(len(self.ids)) if agents is None else agents
        out = np.empty((t.size, len(ks), 3))
        with np.errstate(all="ignore"):
            for c, k in enumerate(ks):
                f = self._funcs[k]
                for q in range(3):
                    out[:, c, q] = np.broadcast_to(f[level][q](t), t.shape)
        return out

    # ------------------------------------------------------------------ similarity motions
    def _scale(self, t: np.ndarray, level: int) -> np.ndarray:
        s = self.spec.motion.scale
        arg = s.frequency * t + s.phase
        if level == 0:
            return s.mean + s.amplitude * np.sin(arg)
        if level == 1:
            return s.amplitude * s.frequency * np.cos(arg)
        return -s.amplitude * s.frequency**2 * np.sin(arg)

    def _translation(self, t: np.ndarray, level: int) -> np.ndarray:
        c = self.spec.motion.translation
        arg = (c.frequency * t + c.phase)[:, None]
        amp, vel, val = (np.asarray(v, dtype=float) for v in (c.amplitude, c.velocity, c.value))
        if level == 0:
            return val + vel * t[:, None] + amp * np.sin(arg)
        if level == 1:
            return vel + amp * c.frequency * np.cos(arg)
        return -amp * c.frequency**2 * np.sin(arg)

    def _similarity_all(self, t: np.ndarray, levels: int) -> list[np.ndarray]:
        rt = np.swapaxes(rotation(self.axis, self.rate * t), -1, -2)  # R(t)^T
        q = rt @ self.p0.T  # (T, 3, n): R^T p_i*(0)
        q = np.swapaxes(q, -1, -2)
        k = skew(self.axis)
        dq = -self.rate * (q @ k.T)  # d/dt R^T p0 = -w [a]x R^T p0
        ddq = -self.rate * (dq @ k.T)
        s = [self._scale(t, lv)[:, None, None] for lv in range(3)]
        out = [self._translation(t, 0)[:, None, :] + s[0] * q]
        if levels > 1:
            out.append(self._translation(t, 1)[:, None, :] + s[1] * q + s[0] * dq)
        if levels > 2:
            out.append(
                self._translation(t, 2)[:, None, :] + s[2] * q + 2.0 * s[1] * dq + s[0] * ddq
            )
        return out

    def _similarity(self, t: np.ndarray, level: int) -> np.ndarray:
        return self._similarity_all(t, level + 1)[level]

    def states_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p*, v*, u*) at one time, each (n, 3): the simulator's hot path."""
        if self.kind != "similarity":
            p, v, u = self.states(np.array([t]))
            return p[0], v[0], u[0]
        if not hasattr(self, "_p0k"):
            k = skew(self.axis)
            self._p0k = self.p0 @ k.T  # rows: [a]x p_i*(0)
            self._p0k2 = self.p0 @ (k @ k).T
        th = self.rate * t
        c, s_ = math.cos(th), math.sin(th)
        w = self.rate
        # R(t)^T = I - sin [a]x + (1 - cos) [a]x^2 and [a]x^3 = -[a]x:
        q = self.p0 - s_ * self._p0k + (1.0 - c) * self._p0k2
        dq = -w * (c * self._p0k - s_ * self._p0k2)
        ddq = w * w * (c * self._p0k2 + s_ * self._p0k)
        sc, tr = self.spec.motion.scale, self.spec.motion.translation
        a = sc.frequency * t + sc.phase
        s0 = sc.mean + sc.amplitude * math.sin(a)
        s1 = sc.amplitude * sc.frequency * math.cos(a)
        s2 = -sc.amplitude * sc.frequency**2 * math.sin(a)
        b = tr.frequency * t + tr.phase
        amp = np.asarray(tr.amplitude)
        c0 = np.asarray(tr.value) + np.asarray(tr.velocity) * t + amp * math.sin(b)
        c1 = np.asarray(tr.velocity) + amp * tr.frequency * math.cos(b)
        c2 = -amp * tr.frequency**2 * math.sin(b)
        return c0 + s0 * q, c1 + s1 * q + s0 * dq, c2 + s2 * q + 2.0 * s1 * dq + s0 * ddq

    def edge_states_at(self, t: float, diff) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(D p*, D v*, u*) at one time for an edge-difference matrix D (rows p_j - p_i): the
        translation cancels in the differences, so they are formed in edge space directly."""
        if self.kind != "similarity":
            p, v, u = self.states_at(t)
            return diff @ p, diff @ v, u
        if getattr(self, "_diff_ref", None) is not diff:
            self.states_at(0.0)  # builds _p0k, _p0k2
            self._dp0, self._dp0k, self._dp0k2 = diff @ self.p0, diff @ self._p0k, diff @ self._p0k2
            self._diff_ref = diff
        th = self.rate * t
        c, s_ = math.cos(th), math.sin(th)
        w = self.rate
        sc, tr = self.spec.motion.scale, self.spec.motion.translation
        if sc.amplitude != 0.0 or tr.kind == "sinusoidal":
            _, _, u = self.states_at(t)
        else:  # constant scale, constant or linear translation: u* = s [a]x-terms only
            u = (sc.mean * w * w) * (c * self._p0k2 + s_ * self._p0k)
        a = sc.frequency * t + sc.phase
        s0 = sc.mean + sc.amplitude * math.sin(a)
        s1 = sc.amplitude * sc.frequency * math.cos(a)
        q = self._dp0 - s_ * self._dp0k + (1.0 - c) * self._dp0k2
        dq = -w * (c * self._dp0k - s_ * self._dp0k2)
        return s0 * q, s1 * q + s0 * dq, u

    def states(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p*, v*, u*) at once (one rotation evaluation for similarity motions)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.kind == "similarity":
            p, v, u = self._similarity_all(t, 3)
            return p, v, u
        return self._eval_expr(t, 0), self._eval_expr(t, 1), self._eval_expr(t, 2)

    # ------------------------------------------------------------------ public API
    def state(self, t: np.ndarray, level: int = 0) -> np.ndarray:
        """Stack ``(len(t), n, 3)``: p* (level 0), v* (level 1) or u* (level 2)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if self.kind == "similarity":
            return self._similarity(t, level)
        return self._eval_expr(t, level)

    def positions(self, t: np.ndarray) -> np.ndarray:
        return self.state(t, 0)

    def velocities(self, t: np.ndarray) -> np.ndarray:
        return self.state(t, 1)

    def accelerations(self, t: np.ndarray) -> np.ndarray:
        return self.state(t, 2)

    def edges_of(self, agent: int) -> list[Edge]:
        """The edges (agent, j), j in N_agent, in the spec's neighbor order (a dict lookup)."""
        return self._edges_of.get(agent, [])

    def relative_states(
        self, t: np.ndarray, edges: list[Edge] | None = None, levels: int = 1
    ) -> list[np.ndarray]:
        """[p_ij*(t), v_ij*(t), u_ij*(t)][:levels], each ``(len(t), len(edges), 3)``.

        Only the given edges are touched (cost O(len(t) len(edges)), not O(len(t) n)): for a
        similarity motion the translation c(t) cancels in the differences and
        p_ij*(t) = s(t) R(t)^T p_ij*(0), so only the edge vectors are rotated; for expression
        motions only the agents of these edges are evaluated."""
        edges = self.edges if edges is None else edges
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ii = [self.index[e.i] for e in edges]
        jj = [self.index[e.j] for e in edges]
        if self.kind != "similarity":
            used = sorted(set(ii) | set(jj))
            pos = {k: c for c, k in enumerate(used)}
            ci = [pos[k] for k in ii]
            cj = [pos[k] for k in jj]
            out = []
            for lv in range(levels):
                x = self._eval_expr(t, lv, used)
                out.append(x[:, cj, :] - x[:, ci, :])
            return out
        d0 = self.p0[jj] - self.p0[ii]  # (E, 3): p_ij*(0)
        r = rotation(self.axis, self.rate * t)  # (T, 3, 3)
        q = np.einsum("eq,tqr->ter", d0, r)  # rows (R(t)^T d0)^T = d0^T R(t)
        s = [self._scale(t, lv)[:, None, None] for lv in range(levels)]
        out = [s[0] * q]
        if levels > 1:
            k = skew(self.axis)
            dq = -self.rate * (q @ k.T)  # d/dt R^T d0 = -w [a]x R^T d0
            out.append(s[1] * q + s[0] * dq)
            if levels > 2:
                ddq = -self.rate * (dq @ k.T)
                out.append(s[2] * q + 2.0 * s[1] * dq + s[0] * ddq)
        return out

    def relative(self, t: np.ndarray, edges: list[Edge] | None = None) -> np.ndarray:
        """p_ij*(t) = p_j*(t) - p_i*(t), stack ``(len(t), len(edges), 3)`` (edges' own cost)."""
        return self.relative_states(t, edges, 1)[0]

    def bearings(self, t: np.ndarray, edges: list[Edge] | None = None) -> np.ndarray:
        """g_ij*(t), stack ``(len(t), len(edges), 3)``."""
        g, _ = bearing(self.relative(t, edges))
        return g

    def sample_span(self) -> float:
        """The span of t that covers "for all t": one period of the bearings, else the horizon."""
        if self.period is not None:
            return self.period
        if self.horizon is not None:
            return self.horizon
        return 1.0  # constant bearings: any span is representative

    def check_bearings_defined(self) -> None:
        """Every desired bearing is defined: exact for similarity motions
        (||p_ij*(t)|| = s(t) ||p_ij*(0)|| with s(t) > 0), on 4097 samples of the period/horizon
        for expression motions."""
        if not self.edges:
            return
        if self.kind == "similarity":
            ts = np.zeros(1)
        else:
            ts = np.linspace(0.0, self.sample_span(), 4097)
        dist = np.linalg.norm(self.relative(ts), axis=-1)
        # relative to the formation's own length scale, not to absolute positions (a large common
        # translation must not make a unit edge look degenerate)
        finite = dist[np.isfinite(dist)]
        scale = float(np.max(finite)) if finite.size else 0.0
        bad = ~np.isfinite(dist) | (dist <= COINCIDENCE_RTOL * scale)
        if bad.any():
            k_t, k_e = np.argwhere(bad)[0]
            e = self.edges[k_e]
            raise BearingUndefinedError(e.i, e.j, float(ts[k_t]))

    def distance_range(self, edge: Edge) -> tuple[float, float]:
        """(min_t ||p_ij*(t)||, max_t ||p_ij*(t)||): exact for similarity motions, sampled
        (4097 points of the period/horizon) for expression motions."""
        if self.kind == "similarity":
            s = self.spec.motion.scale
            if self._dist0 is None:  # ||p_ij*(0)|| of every edge, computed once
                d = np.linalg.norm(
                    self.p0[[self.index[e.j] for e in self.edges]]
                    - self.p0[[self.index[e.i] for e in self.edges]],
                    axis=-1,
                )
                self._dist0 = dict(zip(self.edges, (float(x) for x in d)))
            d0 = self._dist0[edge]
            return (s.mean - abs(s.amplitude)) * d0, (s.mean + abs(s.amplitude)) * d0
        ts = np.linspace(0.0, self.sample_span(), 4097)
        d = np.linalg.norm(self.relative(ts, [edge])[:, 0, :], axis=-1)
        return float(d.min()), float(d.max())


def initial_states(spec: Spec, traj: DesiredTrajectory) -> tuple[np.ndarray, np.ndarray]:
    """(p(0), v(0)) of every agent (spec order); a missing initial state is the desired one."""
    t0 = np.zeros(1)
    ps, vs = traj.positions(t0)[0], traj.velocities(t0)[0]
    p = np.array(
        [a.position if a.position is not None else ps[k] for k, a in enumerate(spec.agents)], float
    )
    v = np.array(
        [a.velocity if a.velocity is not None else vs[k] for k, a in enumerate(spec.agents)], float
    )
    return p, v
