"""The validated convergence certificate (route ``validated``): a rigorous envelope of the real,
nonlinear, coupled closed loop from the spec's own initial condition, and Assumption 3 for all t.

For a similarity motion the desired bearings are g*_ij(t) = R(t)^T g*_ij(0), and in coordinates
rotating with R(t) the whole formation's error system is autonomous, Z' = F(Z) = M(G) Z with the
current projectors (claims ``rotating.*`` in proofs_check); a sinusoidal scale s(t) enters only
q_ij = s(t) d_ij + y_j - y_i and is carried by two phase states (sin, cos) appended to Z, with
s_min = mean - |amplitude| in every cap, distance and pair bound (claims ``breathing.*``, the
docs/validated note section 1b).  The route chains the steps of the docs/validated note
(numbered as there; :data:`STEPS` gives each step's evidence):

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
7. per-edge envelopes ||x~_ij(t)|| <= C exp(-r t) for all t >= 0 and certified times;
8. Assumption 3 between EVERY pair of agents, not only along sensing edges (issue #22.1):
   ||p_a - p_b|| >= s||p^0_a - p^0_b|| - |y_a| - |y_b| from the per-agent bounds of steps 4-6
   (model/validated/pairs.py), and a line-of-sight bound per sensing edge (no third agent within
   a stated radius of the segment p_i p_j, for all t); when that bound is not positive, or the
   formation is too large for it (route.SIGHT_MAX_TRIPLES), every output says so.

Where a step cannot be completed (expression motion, a scale not bounded away from 0, no positive
local rate, the enclosure does not reach the region within its budget) the route says so in one
line and the other routes stand.  Nothing here rests on hypothesis H.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ..model.formation import Formation
from ..status import Evidence, Status

if TYPE_CHECKING:  # the route (flint, the enclosure) is imported when it runs (issue #27)
    from ..model.validated.route import EdgeResult as EdgeEnvelope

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
    ("8 no collision between any two agents (every pair, k-d tree screen)", "validated numerics"),
    ("9 line of sight of each sensing edge (time-global bound)", "validated numerics"),
)

# the claims the route adds for a sinusoidal scale (proofs_check.status.DEPENDS_ON_FOR_VARYING_SCALE)
VARYING_SCALE_CLAIMS = ("breathing.error_equations", "breathing.scale_caps")
SCALE_STEP = (
    "1b time-varying scale: the phase (sin, cos) as two states, s(t) >= s_min in every cap and "
    "distance (claims breathing.*)",
    "exact (symbolic, proofs_check)",
)

# the step the route adds where a follower entered by the peak-gain test (docs/validated note 5b)
PEAK_GAIN_STEP = (
    "5b peak-gain entry: L1 kernel gains of the nominal follower in (y, q) coordinates, quadratic "
    "small-gain test (claims compositional.q_coordinates, compositional.peak_gain_entry)",
    "validated numerics + argument in prose",
)

ASSUMPTION3 = (
    "Assumption 3 for all t >= 0, collisions (every pair of agents apart; every bearing defined) "
    "on the real closed loop"
)
SIGHT = (
    "Assumption 3 for all t >= 0, occlusions (line of sight of every sensing edge: no third agent "
    "within the stated radius of the segment p_i p_j) on the real closed loop"
)


@dataclass(frozen=True)
class ValidatedFollower:
    id: int
    rate: float  # slowest certified edge rate of this follower (1/s)
    envelopes: tuple[EdgeEnvelope, ...]
    time_to_converge: dict[str, float | None]  # slowest over its edges, relative to E_i (times.py)
    on_desired: bool = False  # E_i = 0: starts on the desired motion (times 0, error stays 0)


@dataclass(frozen=True)
class ValidatedCertificate:
    """Result of the validated route; ``ok`` is False (with a one-line ``summary``) when it fell
    back."""

    ok: bool
    summary: str
    followers: dict[int, ValidatedFollower] = field(default_factory=dict)
    t_entry: float | None = None
    # rigorous lower bound (rounded down) of the distance between EVERY pair of agents, all t >= 0
    min_distance: float | None = None
    seconds: float = 0.0
    pieces_t: tuple[float, ...] = ()  # enclosure pieces (for the figures)
    pieces_bound: dict[tuple[int, int], tuple[float, ...]] = field(default_factory=dict)
    closest_pair: tuple[int, int] | None = None  # spec ids of the pair attaining min_distance
    pairs_checked: int = 0  # pairs given a time-resolved check (the others are farther)
    work: int = 0  # enclosure pieces evaluated (the deterministic work budget's unit)
    sight_radius: float | None = None  # line of sight (route.RouteResult); <= 0: not certified
    sight_edge: tuple[int, int] | None = None
    sight_agent: int | None = None
    sight_checked: bool = True  # False: too large for the line-of-sight bound (not checked)
    # a sinusoidal scale s(t) (issue #25 item 1): (s_min, s_max) = (mean - |amplitude|,
    # mean + |amplitude|), None for a constant scale; the route then also rests on the breathing.*
    # claims (proofs_check.status.DEPENDS_ON_FOR_VARYING_SCALE)
    scale_range: tuple[float, float] | None = None
    # spec ids of the followers that entered by the peak-gain test (route.RouteResult.peak_gain):
    # the certificate then also rests on proofs_check.status.DEPENDS_ON_FOR_PEAK_GAIN
    peak_gain: tuple[int, ...] = ()

    @property
    def varying_scale(self) -> bool:
        return self.scale_range is not None

    def scale_text(self) -> str | None:
        """What the route did with a time-varying scale, in words (None: constant scale)."""
        if self.scale_range is None:
            return None
        lo, hi = self.scale_range
        return (
            f"time-varying scale s(t) in [{lo:.6g}, {hi:.6g}] (sinusoidal): its phase is two "
            f"states of the enclosure, and the caps, distances and every-pair bounds use "
            f"s_min = {lo:.6g} (claims {', '.join(VARYING_SCALE_CLAIMS)})"
        )

    def occlusion(self) -> str:
        """What is certified about occlusions, in words."""
        r = self.sight_radius
        if not self.ok:
            return "not certified"
        if r is None and self.sight_edge is None and not self.sight_checked:
            return "not checked (formation too large for the line-of-sight bound)"
        if r is None:
            return "no third agent: no occlusion possible"
        if r <= 0:
            return "not certified (the line-of-sight bound is not positive)"
        i, j = self.sight_edge or (None, None)
        return (
            f"certified: no third agent within {r:.6g} of the segment p_i p_j of any sensing edge "
            f"for all t >= 0 (closest: agent {self.sight_agent} to edge ({i},{j}))"
        )

    def to_json(self) -> dict:
        return {
            "ok": self.ok,
            "summary": self.summary,
            "t_entry": self.t_entry,
            "min_distance": self.min_distance,
            "min_distance_pair": list(self.closest_pair) if self.closest_pair else None,
            "assumption3": {
                "collisions": "certified for every pair of agents, all t >= 0"
                if self.ok
                else "not certified",
                "occlusion": self.occlusion(),
                "line_of_sight_radius": self.sight_radius,
                "line_of_sight_edge": list(self.sight_edge) if self.sight_edge else None,
                "line_of_sight_agent": self.sight_agent,
            },
            "pairs_checked": self.pairs_checked,
            "work": self.work,
            "peak_gain_followers": list(self.peak_gain),
            "scale": None
            if self.scale_range is None
            else {
                "kind": "sinusoidal",
                "s_min": self.scale_range[0],
                "s_max": self.scale_range[1],
                "detail": self.scale_text(),
            },
            "steps": [{"step": s, "evidence": e} for s, e in self.steps()],
        }

    def steps(self) -> tuple[tuple[str, str], ...]:
        """The route's steps and their evidence (:data:`STEPS`, with step 1b for a varying scale
        and step 5b where a follower entered by the peak-gain test)."""
        out = list(STEPS) if self.scale_range is None else [STEPS[0], SCALE_STEP, *STEPS[1:]]
        if self.peak_gain:
            k = next(n for n, s in enumerate(out) if s[0].startswith("5 "))
            ids = ", ".join(str(i) for i in self.peak_gain)
            out.insert(k + 1, (f"{PEAK_GAIN_STEP[0]} (followers {ids})", PEAK_GAIN_STEP[1]))
        return tuple(out)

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
    if m.scale.amplitude != 0.0 and not m.scale.mean - abs(m.scale.amplitude) > 0.0:
        # spec.py refuses such a spec; a programmatic model gets a named reason, not a crash
        return (
            f"sinusoidal scale with mean - |amplitude| = "
            f"{m.scale.mean - abs(m.scale.amplitude):g} <= 0: s(t) is not bounded away from 0"
        )
    if not model.structure.leader_follower:
        return "not a leader-follower structure"
    return None


def validated_group(
    model: Formation, rows, *, budget: int | None = None, wall: float | None = None
):
    """Run the validated route; returns (hypotheses, ValidatedCertificate).  ``budget``: the
    route's work budget in enclosure pieces (default ``tolerances.VALIDATED_MAX_PIECES``; the
    verdict rests on it); ``wall``: the wall-clock safety net in seconds (default
    ``tolerances.VALIDATED_WALL_SAFETY``; ``tune`` uses it to bound each candidate)."""
    t0 = time.perf_counter()
    same = coincident_desired_agents(model)
    if same is not None:
        return [_coincident_hypothesis(same)], ValidatedCertificate(
            False,
            f"agents {same[0]} and {same[1]} have the same desired point p^0",
            seconds=time.perf_counter() - t0,
        )
    why = applicable(model)
    if why is not None:
        return _fallback(f"does not apply: {why}", t0)
    if any(r.local.rate <= 0 for r in rows):
        return _fallback("does not apply: a follower has no positive exact local rate", t0)
    try:
        from ..model.validated import route
    except ImportError as exc:  # pragma: no cover - shipped with the package
        return _fallback(f"unavailable ({exc})", t0)
    result = route.run(model, budget=budget, wall=wall)
    if not result.ok:
        return _fallback(result.summary, t0)
    sc = model.spec.motion.scale
    amp = abs(sc.amplitude)
    span = None if amp == 0.0 else (sc.mean - amp, sc.mean + amp)  # for the text; exact in route
    cert = _certificate(result, t0, span)
    return _hypotheses(cert), cert


def _hypotheses(result: ValidatedCertificate) -> list:
    from .results import Hypothesis, HypothesisKind

    a, b = result.closest_pair or (None, None)
    hyps = [
        Hypothesis(
            ASSUMPTION3,
            None,
            Status.HOLDS,
            Evidence.VALIDATED,
            "validated enclosure until each follower's entry, its caps proven invariant afterwards; "
            "every pair of agents from the per-agent error bounds (k-d tree screen)",
            f"no collision between any two agents: min distance >= {result.min_distance:.6g} "
            f"for all t >= 0 (closest: agents {a} and {b}; region entered at "
            f"t = {result.t_entry:.4g} s); occlusion: {result.occlusion()}",
            result.min_distance,
            kind=HypothesisKind.COLLISION,
        )
    ]
    r = result.sight_radius
    if r is not None and r > 0:
        hyps.append(
            Hypothesis(
                SIGHT,
                None,
                Status.HOLDS,
                Evidence.VALIDATED,
                "per-agent error bounds of the route, time-global (pairs.line_of_sight)",
                result.occlusion(),
                r,
                kind=HypothesisKind.OCCLUSION,
            )
        )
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
                kind=HypothesisKind.CONVERGENCE,
            )
        )
    return hyps


def _certificate(result, t0: float, scale_range=None) -> ValidatedCertificate:
    followers = {}
    for fid, f in result.followers.items():
        envs = tuple(f.envelopes)
        ttc = {}
        for k in FRACTIONS:
            vals = [e.time_to[k] for e in envs]
            ttc[k] = None if any(v is None for v in vals) else max(vals)
        on = all(e.on_desired for e in envs)
        followers[fid] = ValidatedFollower(fid, min(e.rate for e in envs), envs, ttc, on)
    summary = f"every follower entered its certified caps by t = {result.t_entry:.4g} s"
    if scale_range is not None:
        summary += f" (time-varying scale s(t) in [{scale_range[0]:.6g}, {scale_range[1]:.6g}])"
    return ValidatedCertificate(
        True,
        summary,
        followers,
        result.t_entry,
        result.min_distance,
        time.perf_counter() - t0,
        tuple(result.pieces_t),
        {k: tuple(v) for k, v in result.pieces_bound.items()},
        result.closest_pair,
        result.pairs_checked,
        result.work,
        result.sight_radius,
        result.sight_edge,
        result.sight_agent,
        result.sight_checked,
        scale_range,
        tuple(result.peak_gain),
    )


def coincident_desired_agents(model: Formation) -> tuple[int, int] | None:
    """Two agents (spec ids) with the same desired point p^0 of a similarity motion, exactly:
    then p_a*(t) = p_b*(t) for every t and Assumption 3 fails in the limit t -> inf."""
    if model.traj.rotation is None:  # not a similarity motion (no p^0 to compare)
        return None
    from fractions import Fraction

    seen: dict[tuple, int] = {}
    for ag in model.spec.agents:
        if ag.desired is None:  # pragma: no cover - a similarity spec gives every p^0
            continue
        key = tuple(Fraction(float(x)) for x in ag.desired)
        if key in seen:
            return seen[key], ag.id
        seen[key] = ag.id
    return None


def _coincident_hypothesis(pair: tuple[int, int]):
    from .results import Hypothesis, HypothesisKind

    a, b = pair
    return Hypothesis(
        "Assumption 3 for the desired formation (no two agents share a desired point)",
        b,
        Status.FAILS,
        Evidence.EXACT,
        "exact comparison of the desired points p^0",
        f"agents {a} and {b} have the same desired point p^0 = p*(0)/s: p*_{a}(t) = p*_{b}(t) "
        f"for every t >= 0, so they meet as the errors converge",
        0.0,
        kind=HypothesisKind.COLLISION,
    )
