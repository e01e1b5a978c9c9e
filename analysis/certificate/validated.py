"""The validated convergence certificate (route ``validated``): a rigorous envelope of the real,
nonlinear, coupled closed loop from the spec's own initial condition, and Assumption 3 for all t.

For a similarity motion with constant scale the desired bearings are g*_ij(t) = R(t)^T g*_ij(0),
and in coordinates rotating with R(t) the whole formation's error system is autonomous,
Z' = F(Z) = M(G) Z with the current projectors (claims ``rotating.*`` in proofs_check).  The
route chains the steps of the docs/validated note (numbered as there; :data:`STEPS` gives each
step's evidence):

1. the rotating-frame error equations;
2. a local certificate per follower (rational P > 0 with B^T P + P B + 2 lambda P < 0, verified
   exactly, or in arb balls when the axis is irrational) and caps of bearings on which that
   inequality still holds;
3. coupling constants and output gains (exact);
4. the compositional comparison: one envelope C_i exp(-r_i t) per follower along the topological
   order (model/validated/compose.py);
5. invariance of each follower's caps after its entry time (first exit time, induction along the
   topological order, prose: claim ``compositional.invariance``);
6. a validated enclosure (interval arithmetic with outward rounding) of the true solution from
   Z(0) until every follower has entered, bounding every edge length away from 0 on the way;
7. per-edge envelopes ||x~_ij(t)|| <= C exp(-r t) for all t >= 0 and certified times.

Where a step cannot be completed (time-varying scale, expression motion, no positive local rate,
the enclosure does not reach the region within its budget) the route says so in one line and
the other routes stand.  Nothing here rests on hypothesis H.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from ..model.formation import Formation
from ..model.validated.route import EdgeResult as EdgeEnvelope
from ..status import Evidence, Status
from ..tolerances import VALIDATED_TIME_BUDGET

FRACTIONS = ("0.01", "0.001")

STEPS = (
    ("1 rotating-frame error equations and F(Z) = M(G) Z exactly", "exact (symbolic, proofs_check)"),
    ("2a local certificate: P > 0, B^T P + P B + 2 lambda P < 0", "exact rational / arb"),
    ("2b cap: the same inequality for every bearing in the cap", "exact rational / arb"),
    ("3 coupling constants L_ij and output gains", "exact rational"),
    ("4 compositional comparison: one exponential envelope per follower", "exact rational / arb"),
    ("5 invariance of each follower's caps after its entry (first exit time)", "argument in prose"),
    ("6 enclosure of the true solution until each follower's entry", "validated numerics"),
    ("7 per-edge envelopes for all t >= 0 and certified times", "exact rational / arb"),
)


@dataclass(frozen=True)
class ValidatedFollower:
    id: int
    rate: float  # slowest certified edge rate of this follower (1/s)
    envelopes: tuple[EdgeEnvelope, ...]
    time_to_converge: dict[str, float | None]  # slowest over its edges


@dataclass(frozen=True)
class ValidatedCertificate:
    """Result of the validated route; ``ok`` is False (with a one-line ``summary``) when it fell
    back."""

    ok: bool
    summary: str
    followers: dict[int, ValidatedFollower] = field(default_factory=dict)
    t_entry: float | None = None
    min_distance: float | None = None  # rigorous lower bound of every edge length, all t >= 0
    seconds: float = 0.0
    pieces_t: tuple[float, ...] = ()  # enclosure pieces (for the figures)
    pieces_bound: dict[tuple[int, int], tuple[float, ...]] = field(default_factory=dict)

    def to_json(self) -> dict:
        return {
            "ok": self.ok,
            "summary": self.summary,
            "t_entry": self.t_entry,
            "min_distance": self.min_distance,
            "steps": [{"step": s, "evidence": e} for s, e in STEPS],
        }

    def envelope(self, edge: tuple[int, int], t: np.ndarray) -> np.ndarray:
        """The certified bound of ||x~_ij(t)|| at times t: the enclosure's piecewise bound on
        [0, t_entry], then the exponential envelope."""
        env = next(e for f in self.followers.values() for e in f.envelopes if e.edge == edge)
        out = env.constant * np.exp(-env.rate * np.asarray(t, dtype=float))
        if self.pieces_t and edge in self.pieces_bound:
            # the enclosure's bound of piece k holds on [t_k, t_{k+1}] only, and this edge's pieces
            # end where its follower entered its region (later pieces bound nothing for it)
            b = np.asarray(self.pieces_bound[edge])
            tp = np.asarray(self.pieces_t)[: len(b) + 1]
            tt = np.asarray(t, dtype=float)
            k = np.clip(np.searchsorted(tp, tt, side="right") - 1, 0, len(b) - 1)
            inside = tt <= tp[-1]
            out = np.where(inside, np.minimum(out, b[k]), out)
        return out


def _fallback(why: str, t0: float) -> tuple[list, ValidatedCertificate]:
    return [], ValidatedCertificate(False, why, seconds=time.perf_counter() - t0)


def applicable(model: Formation) -> str | None:
    """Why the route does not apply to this spec (None when it does)."""
    m = model.spec.motion
    if model.traj.rotation is None:
        return "not a similarity motion: the error system is not autonomous in a rotating frame"
    if m.scale.amplitude != 0.0:
        return "time-varying scale: the rotating-frame system is not autonomous"
    if not model.structure.leader_follower:
        return "not a leader-follower structure"
    return None


def validated_group(model: Formation, rows, *, budget: float | None = None):
    """Run the validated route; returns (hypotheses, ValidatedCertificate)."""
    t0 = time.perf_counter()
    why = applicable(model)
    if why is not None:
        return _fallback(f"does not apply: {why}", t0)
    if any(r.local.rate <= 0 for r in rows):
        return _fallback("does not apply: a follower has no positive exact local rate", t0)
    try:
        from ..model.validated import route
    except ImportError as exc:  # pragma: no cover - shipped with the package
        return _fallback(f"unavailable ({exc})", t0)
    result = route.run(model, budget=budget or VALIDATED_TIME_BUDGET)
    if not result.ok:
        return _fallback(result.summary, t0)
    cert = _certificate(result, t0)
    return _hypotheses(cert), cert


def _hypotheses(result: ValidatedCertificate) -> list:
    from .certify import Hypothesis

    hyps = [
        Hypothesis(
            "Assumption 3 for all t >= 0 (no collision; every bearing defined) on the real closed loop",
            None,
            Status.HOLDS,
            Evidence.VALIDATED,
            "validated enclosure until each follower's entry, its caps proven invariant afterwards",
            f"every edge length >= {result.min_distance:.4g} for all t >= 0 "
            f"(every follower entered by t = {result.t_entry:.4g} s)",
            result.min_distance,
        )
    ]
    for fid, f in result.followers.items():
        hyps.append(
            Hypothesis(
                "exponential convergence of the real coupled loop (Theorem 2, without hypothesis H)",
                fid,
                Status.HOLDS,
                Evidence.VALIDATED,
                "validated route (enclosure + exact Lyapunov certificate + compositional comparison)",
                f"||x~_ij(t)|| <= C exp(-{f.rate:.4g} t) for all t >= 0",
                f.rate,
            )
        )
    return hyps


def _certificate(result, t0: float) -> ValidatedCertificate:
    followers = {}
    for fid, f in result.followers.items():
        envs = tuple(f.envelopes)
        ttc = {}
        for k in FRACTIONS:
            vals = [e.time_to[k] for e in envs]
            ttc[k] = None if any(v is None for v in vals) else max(vals)
        followers[fid] = ValidatedFollower(fid, min(e.rate for e in envs), envs, ttc)
    return ValidatedCertificate(
        True,
        f"every follower entered its certified caps by t = {result.t_entry:.4g} s",
        followers,
        result.t_entry,
        result.min_distance,
        time.perf_counter() - t0,
        tuple(result.pieces_t),
        {k: tuple(v) for k, v in result.pieces_bound.items()},
    )


def fraction_time(t: np.ndarray, err: np.ndarray, frac: float) -> float | None:
    """First sampled time after which err stays below frac * err[0] (None if never)."""
    if err[0] <= 0:
        return 0.0
    above = np.nonzero(err > frac * err[0])[0]
    if above.size == 0:
        return 0.0
    k = int(above[-1])
    return None if k + 1 >= len(t) else float(t[k + 1])
