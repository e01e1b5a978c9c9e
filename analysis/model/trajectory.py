"""Desired trajectories p_i*(t), v_i*(t), u_i*(t) and desired bearings g_ij*(t), vectorised in t.

One interface, :class:`Motion`, with one implementation per spec ``motion.kind`` (the only
place the kind string is read is :data:`MOTIONS`):

* :class:`SimilarityMotion` -- p_i*(t) = c(t) + s(t) R(t)^T p_i*(0) with R(t) = exp(w t [a]x),
  exact derivatives in closed form.  By the Remark after Theorem 1, g_ij*(t) = R(t)^T g_ij*(0):
  the bearings rotate rigidly (period 2 pi/|w| whatever s(t) and c(t); constant if w = 0), which
  is the capability :class:`RigidRotation` the closed forms (PE level, rotating-frame rates,
  validated route) rely on.
* :class:`ExpressionMotion` -- per-agent component strings in t, parsed by :mod:`bearcert.expr`
  (never eval'd), differentiated exactly by sympy and compiled to numpy.  The motion declares a
  period or a finite horizon; it has no rigid rotation (``rotation is None``).

:class:`DesiredTrajectory` holds the sensing edges and delegates the motion to its ``motion``.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import BearingUndefinedError, CannotProveError, SpecError
from ..spec import Spec
from ..status import Evidence
from ..tolerances import COINCIDENCE_RTOL
from .geometry import bearing, rotation, skew

if TYPE_CHECKING:
    from .budget import WorkBudget
    from .exprproof import BoundsResult, PEProof, PeriodResult


@dataclass(frozen=True)
class Edge:
    """Edge (i, j) of the sensing graph: agent i measures agent j."""

    i: int
    j: int


@dataclass(frozen=True)
class RigidRotation:
    """The desired bearings rotate rigidly: g_ij*(t) = R(t)^T g_ij*(0), R(t) = exp(w t [a]x)
    (Remark after Theorem 1).  ``rate`` is w in rad/s (0: constant bearings), ``axis`` a unit
    vector.  Every closed form of bearcert (PE level, rotating-frame local rate, the validated
    route) assumes exactly this."""

    axis: np.ndarray
    rate: float

    @property
    def period(self) -> float | None:
        return 2.0 * math.pi / abs(self.rate) if self.rate != 0.0 else None

    def skew_rate(self) -> np.ndarray:
        """w [a]x, the rotating frame's angular-velocity matrix."""
        return self.rate * skew(self.axis)


@dataclass(frozen=True)
class BoundEvidence:
    """How Assumption 1's two motion hypotheses were established for a motion."""

    vmax: float  # sup ||v_i*(t)|| (a bound or a sampled value, per ``bounded``)
    umax: float
    bounded: Evidence
    bounded_how: str
    bearings: Evidence
    bearings_how: str


class Motion(ABC):
    """A family of desired motions of all n agents (agents in spec order).

    ``period`` (of the bearings), ``horizon`` (finite-horizon motions), ``constant_bearings``
    and ``rotation`` (a :class:`RigidRotation` when the closed forms apply, else None)."""

    period: float | None = None
    horizon: float | None = None
    constant_bearings: bool = False
    rotation: RigidRotation | None = None

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.n = len(spec.agents)

    @abstractmethod
    def states(self, t: np.ndarray, levels: int = 3) -> list[np.ndarray]:
        """[p*, v*, u*][:levels] of every agent, each ``(len(t), n, 3)``."""

    def states_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p*, v*, u*) at one time, each (n, 3): the simulator's hot path."""
        p, v, u = self.states(np.array([t]))
        return p[0], v[0], u[0]

    def edge_states_at(self, t: float, diff) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(D p*, D v*, u*) at one time for an edge-difference matrix D (rows p_j - p_i)."""
        p, v, u = self.states_at(t)
        return diff @ p, diff @ v, u

    @abstractmethod
    def relative_states(
        self, t: np.ndarray, ii: list[int], jj: list[int], levels: int
    ) -> list[np.ndarray]:
        """[p_ij*, v_ij*, u_ij*][:levels] for the index pairs (ii[k], jj[k]), (T, E, 3) each."""

    @abstractmethod
    def check_times(self) -> tuple[np.ndarray, bool]:
        """Times at which edge-geometry facts are checked, and whether they are exact for all t
        (a rigid rotation with positive scale preserves lengths ratios and angles: t = 0 is all t)."""

    @abstractmethod
    def distance_range(self, i: int, j: int, samples: np.ndarray) -> tuple[float, float]:
        """(min_t, max_t) of ||p_ij*(t)|| for the agents at indices i, j, given the distances
        sampled at :meth:`check_times`."""

    @abstractmethod
    def default_window(self) -> float:
        """The PE window T used when the spec gives none."""

    @abstractmethod
    def bound_evidence(self, vmax: float, umax: float) -> BoundEvidence:
        """Assumption 1's boundedness and well-defined-bearing evidence for this family."""

    @staticmethod
    @abstractmethod
    def describe(m) -> str:
        """One line on the spec's motion table ``m`` of this family (for reports)."""

    @abstractmethod
    def window_grid_size(self) -> int:
        """How many candidate PE windows the tightened Theorem 3 tries (cheap closed forms: many)."""

    def sample_span(self) -> float:
        """The span of t that covers "for all t": one period of the bearings, else the horizon."""
        if self.period is not None:
            return self.period
        if self.horizon is not None:
            return self.horizon
        return 1.0  # constant bearings: any span is representative


class SimilarityMotion(Motion):
    """p_i*(t) = c(t) + s(t) R(t)^T p_i*(0) (spec ``motion.kind = "similarity"``)."""

    def __init__(self, spec: Spec) -> None:
        super().__init__(spec)
        m = spec.motion
        self.rotation = RigidRotation(np.asarray(m.axis, dtype=float), float(m.rate))
        self.axis, self.rate = self.rotation.axis, self.rotation.rate
        self.p0 = np.array([a.desired for a in spec.agents], dtype=float)
        self.period = self.rotation.period
        self.constant_bearings = self.rate == 0.0
        k = skew(self.axis)
        self._p0k = self.p0 @ k.T  # rows: [a]x p_i*(0)
        self._p0k2 = self.p0 @ (k @ k).T
        self._diff_ref = None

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

    def states(self, t: np.ndarray, levels: int = 3) -> list[np.ndarray]:
        t = np.atleast_1d(np.asarray(t, dtype=float))
        rt = np.swapaxes(rotation(self.axis, self.rate * t), -1, -2)  # R(t)^T
        q = np.swapaxes(rt @ self.p0.T, -1, -2)  # (T, n, 3): R^T p_i*(0)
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

    def _scalars(self, t: float):
        sc, tr = self.spec.motion.scale, self.spec.motion.translation
        a = sc.frequency * t + sc.phase
        s = (
            sc.mean + sc.amplitude * math.sin(a),
            sc.amplitude * sc.frequency * math.cos(a),
            -sc.amplitude * sc.frequency**2 * math.sin(a),
        )
        return s, tr

    def states_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        th = self.rate * t
        c, s_ = math.cos(th), math.sin(th)
        w = self.rate
        # R(t)^T = I - sin [a]x + (1 - cos) [a]x^2 and [a]x^3 = -[a]x:
        q = self.p0 - s_ * self._p0k + (1.0 - c) * self._p0k2
        dq = -w * (c * self._p0k - s_ * self._p0k2)
        ddq = w * w * (c * self._p0k2 + s_ * self._p0k)
        (s0, s1, s2), tr = self._scalars(t)
        b = tr.frequency * t + tr.phase
        amp = np.asarray(tr.amplitude)
        c0 = np.asarray(tr.value) + np.asarray(tr.velocity) * t + amp * math.sin(b)
        c1 = np.asarray(tr.velocity) + amp * tr.frequency * math.cos(b)
        c2 = -amp * tr.frequency**2 * math.sin(b)
        return c0 + s0 * q, c1 + s1 * q + s0 * dq, c2 + s2 * q + 2.0 * s1 * dq + s0 * ddq

    def edge_states_at(self, t: float, diff) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The translation cancels in the differences, so they are formed in edge space."""
        if self._diff_ref is not diff:
            self._dp0, self._dp0k, self._dp0k2 = diff @ self.p0, diff @ self._p0k, diff @ self._p0k2
            self._diff_ref = diff
        th = self.rate * t
        c, s_ = math.cos(th), math.sin(th)
        w = self.rate
        (s0, s1, _), tr = self._scalars(t)
        if self.spec.motion.scale.amplitude != 0.0 or tr.kind == "sinusoidal":
            _, _, u = self.states_at(t)
        else:  # constant scale, constant or linear translation: u* = s [a]x-terms only
            u = (s0 * w * w) * (c * self._p0k2 + s_ * self._p0k)
        # elementwise passes (a (3E, 3) @ (3, 2) product is 10x slower through BLAS here)
        q = self._dp0 - s_ * self._dp0k + (1.0 - c) * self._dp0k2
        dq = -w * (c * self._dp0k - s_ * self._dp0k2)
        return s0 * q, s1 * q + s0 * dq, u

    def relative_states(
        self, t: np.ndarray, ii: list[int], jj: list[int], levels: int
    ) -> list[np.ndarray]:
        """p_ij*(t) = s(t) R(t)^T p_ij*(0): only the edge vectors are rotated."""
        d0 = self.p0[jj] - self.p0[ii]  # (E, 3): p_ij*(0)
        if t.size == 1 and t[0] == 0.0:  # R(0) = I: the per-follower hot path at t = 0
            q = d0[None]
        else:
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

    def check_times(self) -> tuple[np.ndarray, bool]:
        # ||p_ij*(t)|| = s(t) ||p_ij*(0)|| with s(t) > 0, and angles are invariant
        return np.zeros(1), True

    def distance_range(self, i: int, j: int, samples: np.ndarray) -> tuple[float, float]:
        # ||p_ij*(t)|| = s(t) ||R(t)^T (p_j*(0) - p_i*(0))|| = s(t) d0, s in [mean -+ |amplitude|]
        s = self.spec.motion.scale
        d0 = float(np.linalg.norm(self.p0[j] - self.p0[i]))
        return (s.mean - abs(s.amplitude)) * d0, (s.mean + abs(s.amplitude)) * d0

    def default_window(self) -> float:
        return math.pi / abs(self.rate) if self.rate != 0.0 else 1.0

    def bound_evidence(self, vmax: float, umax: float) -> BoundEvidence:
        return BoundEvidence(
            vmax,
            umax,
            Evidence.CLOSED_FORM,
            "closed form (similarity family: bounded by construction)",
            Evidence.EXACT,
            "exact (||p_ij*(t)|| = s(t) ||p_ij*(0)||)",
        )

    def window_grid_size(self) -> int:
        return 60

    @staticmethod
    def describe(m) -> str:
        return (
            f"similarity: rotation about {[round(x, 4) for x in m.axis]} at {m.rate:g} rad/s, "
            f"scale {m.scale.kind}, translation {m.translation.kind}"
        )


@dataclass
class ExpressionProofs:
    """The proof results of one expression motion (issue #16), as explicit values (issue #23):
    the period, the Assumption-1 bounds and the PE levels proven so far (key: agent, neighbour
    ids, window), and the work budget they share.  Read through :meth:`ExpressionMotion.bounds_proof`
    and :meth:`ExpressionMotion.pe_proof`; nothing reads them behind the caller's back (the
    quadrature :func:`~bearcert.model.pe.pe_level` never does)."""

    period: PeriodResult | None = None
    bounds: BoundsResult | None = None
    bounds_done: bool = False
    pe: dict[tuple[int, tuple[int, ...], float], PEProof | None] = field(default_factory=dict)
    budget: WorkBudget | None = None


class ExpressionMotion(Motion):
    """Per-agent expression trajectories (spec ``motion.kind = "expression"``)."""

    def __init__(self, spec: Spec) -> None:
        super().__init__(spec)
        self.period = spec.motion.period
        self.horizon = spec.motion.horizon
        self._compile()

    def _compile(self) -> None:
        import sympy

        from ..expr import max_frequency, parse_expression
        from ..spec import MAX_RATE

        t = sympy.Symbol("t", real=True)
        # where a non-affine trig argument's rate is sampled (the first 100 s at most)
        check_ts = np.linspace(0.0, min(self.sample_span(), 100.0), 4097)
        self.exprs = []  # [agent][level][component]: the sympy trees (built by the parser)
        funcs = []
        for a in self.spec.agents:
            assert a.trajectory is not None  # an expression spec gives every agent one
            comps = [
                parse_expression(a.trajectory[q], f"agent[{a.id}].trajectory[{q}]")
                for q in range(3)
            ]
            for q, c in enumerate(comps):
                freq, term = max_frequency(c, check_ts)
                if freq > MAX_RATE:
                    raise SpecError(
                        f"agent[{a.id}].trajectory[{q}]",
                        f"the term {term} oscillates at {freq:g} rad/s; frequencies are limited to "
                        f"{MAX_RATE:g} rad/s, as for similarity motions (a faster term cannot be "
                        "simulated in reasonable time and can alias a sampling grid)",
                    )
            derivs = [
                comps,
                [sympy.diff(c, t) for c in comps],
                [sympy.diff(c, t, 2) for c in comps],
            ]
            self.exprs.append(derivs)
            funcs.append(
                [[sympy.lambdify(t, c, modules="numpy") for c in level] for level in derivs]
            )
        self._funcs = funcs
        self.period_proof: PeriodResult | None = None  # periodic motions
        self.exact_period: Any = None  # the proven exact period (a sympy constant), else None
        self.proofs = ExpressionProofs()
        if self.period is not None:
            self._check_period()

    # ------------------------------------------------------------------ proofs (issue #16)
    @property
    def components(self) -> list:
        """The parsed components p_i*(t) (sympy), per agent in spec order."""
        return [lv[0] for lv in self.exprs]

    def _budget(self) -> WorkBudget:
        """The work budget shared by all proofs of this motion (EXPR_PROOF_UNITS; wall time only
        as the safety net EXPR_PROOF_SAFETY_SECONDS), created with the first proof."""
        from ..tolerances import EXPR_PROOF_SAFETY_SECONDS, EXPR_PROOF_UNITS
        from .budget import WorkBudget, current_clock

        if self.proofs.budget is None:
            self.proofs.budget = WorkBudget(
                EXPR_PROOF_UNITS, EXPR_PROOF_SAFETY_SECONDS, "expression proofs", current_clock()
            )
        return self.proofs.budget

    def _check_period(self) -> None:
        """Periodicity with the declared period (the reduction of "for all t" to one period):
        proven symbolically, or refuted by ball arithmetic (invalid input naming agent, component
        and t), else checked on samples as before (numeric evidence)."""
        from ..expr import parse_expression
        from ..status import Status
        from ..tolerances import EXPR_PERIOD_UNITS, EXPR_SYMBOLIC_SECONDS
        from .budget import WorkBudget, current_clock
        from .exprproof import PeriodResult, prove_period

        m = self.spec.motion
        declared = (
            parse_expression(m.period_text, "motion.period")
            if getattr(m, "period_text", None)
            else m.period
        )
        ids = [a.id for a in self.spec.agents]
        # its own budget (the shared one starts with the first cover); wall time: safety net
        budget = WorkBudget(
            EXPR_PERIOD_UNITS, 16 * EXPR_SYMBOLIC_SECONDS, "periodicity", current_clock()
        )
        try:
            res = prove_period(self.components, declared, budget=budget, agents=ids)
        except CannotProveError as exc:  # the safety net: a named "budget reached"
            res = PeriodResult("periodicity", Status.UNDECIDED, Evidence.NUMERIC, str(exc))
        self.period_proof = res
        self.proofs.period = res
        if res.status is Status.HOLDS:
            self.exact_period = res.period
            self.period = float(res.period)
            return
        if res.status is Status.FAILS:
            raise SpecError(
                "motion.period",
                f"the trajectories are not periodic with period {m.period:g}: agent {res.agent} "
                f"trajectory[{res.component}] differs by {res.mismatch:.3g} between t = "
                f"{res.t:.6g} and t + {m.period:g} (ball arithmetic)",
            )
        period = self.period
        assert period is not None  # _check_period runs for a declared period only
        ts = np.linspace(0.0, period, 97)
        gap = np.max(np.abs(self._eval(ts + period, 0) - self._eval(ts, 0)))
        if not np.isfinite(gap) or gap > 1e-8 * (1.0 + np.max(np.abs(self._eval(ts, 0)))):
            raise SpecError(
                "motion.period",
                f"the trajectories are not periodic with period {period:g} (mismatch {gap:.3g} on samples)",
            )

    def _span_exact(self):
        """The exact span the covers use: the proven period, else a finite horizon (exact
        rational of the float), else None (an unproven period covers nothing for all t)."""
        import sympy

        if self.exact_period is not None:
            return self.exact_period
        if self.horizon is not None:
            return sympy.Rational(*float(self.horizon).as_integer_ratio())
        return None

    def bounds_proof(self) -> BoundsResult | None:
        """Assumption 1 over the proven period (or the horizon): exprproof.BoundsResult, once per
        motion (lazily, recorded in :attr:`proofs`), or None when there is no exact span."""
        if not self.proofs.bounds_done:
            from ..tolerances import EXPR_BOUNDS_SECONDS, EXPR_BOUNDS_UNITS
            from .exprproof import prove_bounds, undecided_bounds

            span = self._span_exact()
            edges = [(a.id, j) for a in self.spec.agents for j in a.neighbors]
            res = None
            if span is not None:
                budget = self._budget().child(
                    EXPR_BOUNDS_UNITS, "Assumption 1 bounds", 3 * EXPR_BOUNDS_SECONDS
                )
                try:
                    res = prove_bounds(
                        self.components, edges, span, budget=budget,
                        agents=[a.id for a in self.spec.agents],
                    )  # fmt: skip
                except CannotProveError as exc:  # the safety net: a named "budget reached"
                    res = undecided_bounds(f"undecided: {exc}", edges)
            self.proofs.bounds = res
            self.proofs.bounds_done = True
        return self.proofs.bounds

    def pe_proof(self, agent: int, neighbors: tuple[int, ...], window: float) -> PEProof | None:
        """Rigorous PE level (exprproof.PEProof) of ``agent`` over its edges to ``neighbors``,
        once per (agent, neighbours, window), recorded in :attr:`proofs`; None without a proven
        period."""
        from ..status import Evidence, Status
        from ..tolerances import EXPR_PE_SECONDS, EXPR_PE_UNITS

        key = (agent, tuple(neighbors), float(window))
        if key not in self.proofs.pe:
            from .exprproof import PEProof, prove_pe_level

            b = self.bounds_proof() if self.exact_period is not None else None
            res: PEProof | None = None
            if b is not None and Status.FAILS not in (b.bounded.status, b.bearings.status):
                idx = {a.id: k for k, a in enumerate(self.spec.agents)}
                comps = self.components
                edge_exprs = [
                    tuple(comps[idx[j]][q] - comps[idx[agent]][q] for q in range(3))
                    for j in neighbors
                ]
                budget = self._budget().child(
                    EXPR_PE_UNITS, f"PE level of agent {agent}", 3 * EXPR_PE_SECONDS
                )
                try:
                    res = prove_pe_level(edge_exprs, self.exact_period, window, budget=budget)
                except CannotProveError as exc:  # the safety net: a named "budget reached"
                    res = PEProof("PE level", Status.UNDECIDED, Evidence.VALIDATED, f"{exc}")
            self.proofs.pe[key] = res  # None: no period, or Assumption 1 already fails
        return self.proofs.pe[key]

    def _eval(self, t: np.ndarray, level: int, agents: list[int] | None = None) -> np.ndarray:
        """Level-``level`` states of the agents at indices ``agents`` (default: all), (T, k, 3)."""
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ks = range(self.n) if agents is None else agents
        out = np.empty((t.size, len(ks), 3))
        with np.errstate(all="ignore"):
            for c, k in enumerate(ks):
                f = self._funcs[k]
                for q in range(3):
                    out[:, c, q] = np.broadcast_to(f[level][q](t), t.shape)
        return out

    def states(self, t: np.ndarray, levels: int = 3) -> list[np.ndarray]:
        return [self._eval(t, lv) for lv in range(levels)]

    def relative_states(
        self, t: np.ndarray, ii: list[int], jj: list[int], levels: int
    ) -> list[np.ndarray]:
        """Only the agents of these edges are evaluated."""
        used = sorted(set(ii) | set(jj))
        pos = {k: c for c, k in enumerate(used)}
        ci = [pos[k] for k in ii]
        cj = [pos[k] for k in jj]
        out = []
        for lv in range(levels):
            x = self._eval(t, lv, used)
            out.append(x[:, cj, :] - x[:, ci, :])
        return out

    def check_times(self) -> tuple[np.ndarray, bool]:
        return np.linspace(0.0, self.sample_span(), 4097), False

    def distance_range(self, i: int, j: int, samples: np.ndarray) -> tuple[float, float]:
        return float(samples.min()), float(samples.max())

    def default_window(self) -> float:
        if self.period is not None:
            return self.period / 2
        return self.horizon / 10  # type: ignore[operator]

    def bound_evidence(self, vmax: float, umax: float) -> BoundEvidence:
        """Sampled evidence (the fallback of :meth:`bounds_proof`, see certify's Assumption 1)."""
        if self.horizon is not None:
            ev, how = Evidence.FINITE_HORIZON, "finite horizon (samples)"
        else:
            ev, how = Evidence.NUMERIC, "numeric (2049 samples of one period)"
        return BoundEvidence(vmax, umax, ev, how, Evidence.NUMERIC, "numeric (4097 samples)")

    def window_grid_size(self) -> int:
        return 8

    @staticmethod
    def describe(m) -> str:
        text = getattr(m, "period_text", None)
        if m.period:
            span = f"period {text} = {m.period:.4g}" if text else f"period {m.period:.4g}"
        else:
            span = f"horizon {m.horizon:.4g}"
        return f"expression trajectories, {span} s"


#: the one place a spec's ``motion.kind`` selects an implementation
MOTIONS: dict[str, type[Motion]] = {"similarity": SimilarityMotion, "expression": ExpressionMotion}


class DesiredTrajectory:
    """The desired motion of every agent of a spec (agents in spec order) on its sensing edges."""

    def __init__(self, spec: Spec) -> None:
        self.spec = spec
        self.ids = [a.id for a in spec.agents]
        self.index = {aid: k for k, aid in enumerate(self.ids)}
        self.edges = [Edge(a.id, j) for a in spec.agents for j in a.neighbors]
        self._edges_of: dict[int, list[Edge]] = {}
        for e in self.edges:
            self._edges_of.setdefault(e.i, []).append(e)
        self._dist: dict[Edge, tuple[float, float]] = {}
        self.motion: Motion = MOTIONS[spec.motion.kind](spec)
        self.check_bearings_defined()

    # the motion's facts, for the stages
    @property
    def period(self) -> float | None:
        return self.motion.period

    @property
    def horizon(self) -> float | None:
        return self.motion.horizon

    @property
    def constant_bearings(self) -> bool:
        return self.motion.constant_bearings

    @property
    def rotation(self) -> RigidRotation | None:
        """The rigid rotation of the bearings when the closed forms apply, else None."""
        return self.motion.rotation

    def sample_span(self) -> float:
        return self.motion.sample_span()

    # ------------------------------------------------------------------ states
    def states_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p*, v*, u*) at one time, each (n, 3): the simulator's hot path."""
        return self.motion.states_at(t)

    def edge_states_at(self, t: float, diff) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(D p*, D v*, u*) at one time for an edge-difference matrix D (rows p_j - p_i)."""
        return self.motion.edge_states_at(t, diff)

    def states(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(p*, v*, u*) at once (one rotation evaluation for similarity motions)."""
        p, v, u = self.motion.states(t, 3)
        return p, v, u

    def state(self, t: np.ndarray, level: int = 0) -> np.ndarray:
        """Stack ``(len(t), n, 3)``: p* (level 0), v* (level 1) or u* (level 2)."""
        return self.motion.states(t, level + 1)[level]

    def positions(self, t: np.ndarray) -> np.ndarray:
        return self.state(t, 0)

    def velocities(self, t: np.ndarray) -> np.ndarray:
        return self.state(t, 1)

    def accelerations(self, t: np.ndarray) -> np.ndarray:
        return self.state(t, 2)

    # ------------------------------------------------------------------ edges
    def edges_of(self, agent: int) -> list[Edge]:
        """The edges (agent, j), j in N_agent, in the spec's neighbor order (a dict lookup)."""
        return self._edges_of.get(agent, [])

    def relative_states(
        self, t: np.ndarray, edges: list[Edge] | None = None, levels: int = 1
    ) -> list[np.ndarray]:
        """[p_ij*(t), v_ij*(t), u_ij*(t)][:levels], each ``(len(t), len(edges), 3)``.

        Only the given edges are touched (cost O(len(t) len(edges)), not O(len(t) n))."""
        edges = self.edges if edges is None else edges
        t = np.atleast_1d(np.asarray(t, dtype=float))
        ii = [self.index[e.i] for e in edges]
        jj = [self.index[e.j] for e in edges]
        return self.motion.relative_states(t, ii, jj, levels)

    def relative(self, t: np.ndarray, edges: list[Edge] | None = None) -> np.ndarray:
        """p_ij*(t) = p_j*(t) - p_i*(t), stack ``(len(t), len(edges), 3)`` (edges' own cost)."""
        return self.relative_states(t, edges, 1)[0]

    def bearings(self, t: np.ndarray, edges: list[Edge] | None = None) -> np.ndarray:
        """g_ij*(t), stack ``(len(t), len(edges), 3)``."""
        g, _ = bearing(self.relative(t, edges))
        return g

    def check_bearings_defined(self) -> None:
        """Every desired bearing is defined: exact for similarity motions
        (||p_ij*(t)|| = s(t) ||p_ij*(0)|| with s(t) > 0), on 4097 samples of the period/horizon
        for expression motions."""
        if not self.edges:
            return
        ts, _ = self.motion.check_times()
        dist = np.linalg.norm(self.relative(ts), axis=-1)
        # relative to the formation's own length scale, not to absolute positions (a large common
        # translation must not make a unit edge look degenerate)
        # (per edge the median over the samples, then the largest edge: a pole of an expression
        # motion, a few huge samples, must not make every other distance look like a coincidence;
        # one sample per edge for similarity motions: the largest edge length, as before)
        with np.errstate(all="ignore"):
            med = np.nanmedian(np.where(np.isfinite(dist), dist, np.nan), axis=0)
        finite = med[np.isfinite(med)]
        scale = float(np.max(finite)) if finite.size else 0.0
        nonfinite = ~np.isfinite(dist)
        if nonfinite.any():  # not a coincidence: the expression is undefined there
            k_t, k_e = np.argwhere(nonfinite)[0]
            e = self.edges[k_e]
            raise SpecError(
                f"agent[{e.i}].trajectory",
                f"p_{e.i}{e.j}*(t) is not finite at t = {float(ts[k_t]):.6g} (a pole, or log/sqrt "
                "outside its domain): the desired trajectory must be defined for all t",
            )
        bad = dist <= COINCIDENCE_RTOL * scale
        if bad.any():
            k_t, k_e = np.argwhere(bad)[0]
            e = self.edges[k_e]
            raise BearingUndefinedError(e.i, e.j, float(ts[k_t]))
        # every edge's distance range, computed once from the same samples
        for k, e in enumerate(self.edges):
            i, j = self.index[e.i], self.index[e.j]
            self._dist[e] = self.motion.distance_range(i, j, dist[:, k])

    def distance_range(self, edge: Edge) -> tuple[float, float]:
        """(min_t ||p_ij*(t)||, max_t ||p_ij*(t)||): exact for similarity motions, sampled
        (4097 points of the period/horizon) for expression motions."""
        return self._dist[edge]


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
