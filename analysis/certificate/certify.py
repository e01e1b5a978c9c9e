"""``bearcert certify``: one verdict for a formation/gain choice (Theorem 2 [thm:fullstate] with
Theorem 3 [thm:ES] as used in Lemmas 2 and 3).

A certificate is only as strong as its weakest step: every hypothesis carries its
:class:`~bearcert.status.Evidence`.  Verdicts (:class:`~bearcert.status.Verdict`):

* CERTIFIED -- every hypothesis holds by a rigorous method (exact, closed form with a proven
  bound, validated numerics);
* SUPPORTED -- no hypothesis fails, but some hold only on sampled, finite-horizon or simulated
  evidence (they are listed in ``rests_on``);
* NOT_CERTIFIED -- a hypothesis fails (agent, hypothesis and margin named);
* INCONCLUSIVE -- a step could not be decided.

The simulation cross-check of the certified envelopes is a check of the tool, not a hypothesis:
it never raises a verdict, and a violation makes it INCONCLUSIVE.

One builder per hypothesis group; :func:`certify` only strings them together.
"""

from __future__ import annotations

import dataclasses

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from ..model.formation import Formation, as_formation
from ..spec import Spec
from ..status import Evidence, Status, Verdict
from ..tolerances import SDP_AGREEMENT_RTOL
from .check import CheckResult, run_check

CERTIFIED, SUPPORTED, NOT_CERTIFIED, INCONCLUSIVE = (
    Verdict.CERTIFIED,
    Verdict.SUPPORTED,
    Verdict.NOT_CERTIFIED,
    Verdict.INCONCLUSIVE,
)

REPLACED = [
    (
        "lemma2.gamma2",
        "Lemma 2: gamma_2 = kp(kd - kp kd^2/4 - 1)/(kd(kp + kd - 1)) min alpha^2",
        "gamma = lambda_M min(1, min alpha^2), lambda_M = (c1 c3 - c2^2)/(c1 + c3)",
        "the printed closed form is negative at the paper's own gains",
    ),
    (
        "lemmaA1.gamma",
        "Lemma A1: gamma = lambda_M min alpha^2",
        "gamma = lambda_M min(1, min alpha^2)",
        "fails when alpha > 1",
    ),
    (
        "lemmaA2.hypothesis",
        "Lemma A2: c exists if c3 c5 > c4^2; c >= (l_A/l_Q) m",
        "hypothesis c1 c3 > c2^2 (the gain condition); c = m l_A/l_Q, or the tight c",
        "the stated hypothesis is not the one the proof needs",
    ),
    (
        "lemmaA2.factorisations",
        "Lemma A2: A^T A = H D H",
        "A^T A = K D K, K = blkdiag(sum pi, I) (same bound)",
        "false for m >= 2",
    ),
]


# ----------------------------------------------------------------------------- result types
@dataclass(frozen=True)
class Hypothesis:
    """One hypothesis of the theorems, checked for one spec.

    Parameters
    ----------
    name : str
        The hypothesis in the paper's words, with its label (e.g. "Assumption 3").
    agent : int or None
        The follower it concerns (None: the whole formation).
    status : Status
        holds / fails / undecided (a string is converted; an unknown one raises ValueError).
    evidence : Evidence
        How it was established; only exact, closed form and validated numerics are rigorous.
    how : str
        The method in words (e.g. "exact (rational arithmetic)").
    detail : str
        Numbers behind the status (short; long details go to the JSON and the report).
    margin : float or None
        Distance to the threshold where there is one.
    tool_check : bool
        True for a check of the tool (the simulation cross-check), which is not a hypothesis of the
        theorems and never lowers the verdict to SUPPORTED.
    """

    name: str
    agent: int | None
    status: Status
    evidence: Evidence
    how: str
    detail: str
    margin: float | None = None
    tool_check: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "status", Status(self.status))
        object.__setattr__(self, "evidence", Evidence(self.evidence))

    @property
    def rigorous(self) -> bool:
        return self.evidence.rigorous


@dataclass(frozen=True)
class RestsOn:
    """A claim or check the verdict depends on that is not proven (``rests_on`` in the JSON)."""

    id: str
    status: str
    evidence: str
    detail: str


@dataclass(frozen=True)
class RateRow:
    """Rates of ||x~_ij|| (1/s) of one follower by every route."""

    as_printed: float | None
    tightened: float | None
    cascade: float | None
    cascade_as_printed: float | None
    exact_local: float | None
    measured: float | None
    measured_fit_window: tuple[float, float] | None
    validated: float | None = None


@dataclass(frozen=True)
class CascadeEnvelopeRow:
    rate: float
    constant: float
    status: str
    max_simulated_ratio: float | None


@dataclass(frozen=True)
class FollowerRow:
    """One follower's numbers in a certificate (PE level, bounds, rates, envelopes)."""

    id: int
    neighbors: tuple[int, ...]
    m: int
    mu: float
    window: float
    gamma_paper: float
    gamma_tight: float
    c_lemma: float
    c_tight: float
    rate: RateRow
    overshoot_as_printed: float | None
    overshoot_tightened: float | None
    tightened_window: float | None
    cascade_envelope: CascadeEnvelopeRow | None
    validated: object | None = None  # ValidatedFollower when the validated route succeeded


@dataclass(frozen=True, repr=False)  # a short repr: bearcert.output.notebook (issue #29 item 9)
class Certificate:
    """The result of :func:`certify`: verdict, reasons, every hypothesis and the numbers.

    Attributes
    ----------
    verdict : Verdict
        CERTIFIED / SUPPORTED / NOT_CERTIFIED / INCONCLUSIVE; ``exit_code`` is the CLI's status.
    reasons : tuple of str
        Why the verdict is not CERTIFIED (one short line each).
    hypotheses : tuple of Hypothesis
        Every hypothesis checked, with status and evidence.
    rests_on : tuple of RestsOn
        Every claim or check the verdict depends on that is not proven (empty only when all are).
    agents : tuple of FollowerRow
        Per-follower numbers, in topological order.
    """

    spec: Spec
    verdict: Verdict
    reasons: tuple[str, ...]
    hypotheses: tuple[Hypothesis, ...]
    agents: tuple[FollowerRow, ...]
    check: CheckResult
    rests_on: tuple[RestsOn, ...] = ()
    window: float | None = None
    sim: object | None = None
    rates: tuple = ()
    validated: object | None = None  # ValidatedCertificate or None
    notes: tuple[str, ...] = field(default_factory=tuple)
    command: str = "bearcert certify"

    @property
    def exit_code(self) -> int:
        return self.verdict.exit_code

    @property
    def assumptions(self) -> list[dict]:
        return [
            {
                "name": h.name,
                "agent": h.agent,
                "status": h.status.value,
                "evidence": h.evidence.value,
                "checked_by": h.how,
                "detail": h.detail,
            }
            for h in self.hypotheses
        ]

    @property
    def next_steps(self) -> tuple[str, ...]:
        """What to do next, in words (issue #29 item 10; :func:`.advice.next_steps`)."""
        from .advice import next_steps

        return next_steps(self)

    def reproduction(self, command: str | None = None) -> str:
        """The command line and version that reproduce this certificate (for reports)."""
        return (
            f"`{command or self.command}` with bearcert {__version__}, "
            f"spec sha256 {self.spec.source_sha256[:16]}"
        )


# ----------------------------------------------------------------------------- verdict
def weak_hypotheses(hyps: Sequence[Hypothesis]) -> list[Hypothesis]:
    """Hypotheses that hold only on non-rigorous evidence (they cap the verdict at SUPPORTED)."""
    return [h for h in hyps if h.status is Status.HOLDS and not h.rigorous and not h.tool_check]


def decide(hyps: Sequence[Hypothesis]) -> tuple[Verdict, list[str]]:
    fails = [h for h in hyps if h.status is Status.FAILS]
    undecided = [h for h in hyps if h.status is Status.UNDECIDED]
    if fails:
        return NOT_CERTIFIED, [_reason(h) for h in fails]
    if undecided:
        return INCONCLUSIVE, [_reason(h) for h in undecided]
    weak = weak_hypotheses(hyps)
    if weak:
        return SUPPORTED, [
            f"{'agent ' + str(h.agent) + ': ' if h.agent is not None else ''}{h.name} holds on "
            f"{h.evidence.value} evidence only ({h.how})"
            for h in weak
        ]
    return CERTIFIED, []


def _reason(h: Hypothesis) -> str:
    who = f"agent {h.agent}: " if h.agent is not None else ""
    margin = f" (margin {h.margin:.6g})" if h.margin is not None else ""
    detail = h.detail if len(h.detail) <= 240 else h.detail[:237] + "..."
    return f"{who}{h.name} {h.status.value}: {detail}{margin}"


# ----------------------------------------------------------------------------- builders
def structure_and_gains(chk: CheckResult) -> list[Hypothesis]:
    """Definition 2 / Assumption 2 (graph) and the gain inequalities of Section 4 (exact)."""
    s = chk.structure
    hyps = [
        Hypothesis(
            "leader-follower structure (Definition 2, Assumption 2)",
            None,
            Status.HOLDS if s.leader_follower else Status.FAILS,
            Evidence.EXACT,
            "exact (graph)",
            "acyclic, spanning tree rooted at the leader"
            if s.leader_follower
            else "; ".join(s.problems),
        )
    ]
    for g in chk.gains:
        for cond in (g.kd_condition, g.kp_condition):
            hyps.append(
                Hypothesis(
                    f"gain condition {cond.name} (Section 4)",
                    g.agent,
                    Status.HOLDS if cond.holds else Status.FAILS,
                    Evidence.EXACT,
                    "exact (rational arithmetic)",
                    cond.text,
                    float(cond.margin),
                )
            )
    return hyps


def assumption1_motion(model: Formation) -> list[Hypothesis]:
    """Assumption 1: bounded desired velocity/acceleration and well-defined desired bearings.

    Expression motions (issue #16): the declared period is proven symbolically (so "for all t"
    is one period), then sup ||v*||, sup ||u*|| and min ||p_ij*|| are proven by ball arithmetic
    on a cover of that period (exprproof); a pole or a vanishing p_ij* fails with its time.  A
    step that cannot be proven falls back to the samples (numeric evidence, named)."""
    traj = model.traj
    motion = traj.motion
    ts = np.linspace(0.0, traj.sample_span(), 2049)
    _, v, u = traj.states(ts)
    vmax = float(np.max(np.linalg.norm(v, axis=-1)))
    umax = float(np.max(np.linalg.norm(u, axis=-1)))
    ev = motion.bound_evidence(vmax, umax)
    finite = np.isfinite(vmax) and np.isfinite(umax)
    bounded = Hypothesis(
        "bounded desired velocity and acceleration (Assumption 1)",
        None,
        Status.HOLDS if finite else Status.FAILS,
        ev.bounded,
        ev.bounded_how,
        f"sup ||v*|| = {ev.vmax:.4g}, sup ||u*|| = {ev.umax:.4g} on the sampled span",
    )
    bearings = Hypothesis(
        "desired bearings well-defined (Assumption 1)",
        None,
        Status.HOLDS,
        ev.bearings,
        ev.bearings_how,
        "no two neighboring agents share a desired position",
    )
    hyps = []
    period = getattr(motion, "period_proof", None)
    if period is not None:
        hyps.append(_periodicity_hypothesis(period))
    proof = getattr(motion, "bounds_proof", None)
    res = proof() if proof is not None else None
    if res is None:
        if period is not None:  # an unproven period: the samples of one period cover nothing
            note = "; periodicity not proven"
            bounded = dataclasses.replace(bounded, how=bounded.how + note)
            bearings = dataclasses.replace(bearings, how=bearings.how + note)
        return hyps + [bounded, bearings]
    on_horizon = traj.horizon is not None
    return hyps + [
        _proof_hypothesis(bounded, res.bounded, on_horizon),
        _proof_hypothesis(bearings, res.bearings, on_horizon),
    ]


def _periodicity_hypothesis(res) -> Hypothesis:
    """The declared period of an expression motion (what reduces "for all t" to one period)."""
    name = "desired motion periodic with the declared period (Assumption 1: for all t)"
    if res.status is Status.HOLDS:
        return Hypothesis(name, None, Status.HOLDS, Evidence.EXACT, "exact (sympy)", res.detail)
    # a refutation is invalid input before certify runs; here: not decided, samples passed
    return Hypothesis(
        name, None, Status.HOLDS, Evidence.NUMERIC,
        "numeric (97 samples of one period); not proven", res.detail,
    )  # fmt: skip


def _proof_hypothesis(sampled: Hypothesis, step, on_horizon: bool) -> Hypothesis:
    """A proof step of exprproof as a hypothesis; an undecided step keeps the sampled one,
    unless the proof located a suspect time (a pole or a zero it could neither refute nor exclude):
    then samples that missed it prove nothing and the hypothesis is undecided (red team, #16)."""
    if step.status is Status.UNDECIDED and step.t is not None:
        return Hypothesis(
            sampled.name, None, Status.UNDECIDED, Evidence.NUMERIC,
            "not proven (suspect time located)", step.detail,
        )  # fmt: skip
    if step.status is Status.UNDECIDED:
        return dataclasses.replace(
            sampled, how=f"{sampled.how}; not proven: {step.detail}"[:300]
        )
    ev = Evidence.FINITE_HORIZON if on_horizon and step.status is Status.HOLDS else step.evidence
    how = {
        Evidence.EXACT: "exact (sympy)",
        Evidence.VALIDATED: "validated (ball arithmetic on a cover of one proven period)",
        Evidence.FINITE_HORIZON: "validated on the finite horizon only (ball arithmetic)",
    }.get(ev, ev.value)
    return Hypothesis(sampled.name, None, step.status, ev, how, step.detail)


def pe_and_theorem3(rows, model: Formation) -> list[Hypothesis]:
    """Per follower: bearing PE (Definition 1), gamma > 0 (Lemma A1) and condition 2 of Theorem 3."""
    hyps = []
    horizon = model.traj.horizon is not None
    for r in rows:
        hyps.append(_pe_hypothesis(r, horizon, _exact_mu(model, r), model))
        hyps.append(
            Hypothesis(
                "gamma > 0 (Lemma A1, corrected)",
                r.agent,
                Status.HOLDS if r.pe.gamma.paper > 0 else Status.FAILS,
                Evidence.CLOSED_FORM,
                "closed form from the initial condition",
                f"gamma = {r.pe.gamma.paper:.4g} (tight {r.pe.gamma.tight:.4g})",
                r.pe.gamma.paper,
            )
        )
        hyps.append(
            Hypothesis(
                "condition 2 of Theorem 3: c Q - A^T A >= 0 (Lemma A2, corrected)",
                r.agent,
                Status.HOLDS if r.pe.c.exact_check else Status.UNDECIDED,
                Evidence.EXACT,
                "exact (rational arithmetic at s = 0 and s = m)",
                f"c = {r.pe.c.lemma:.4g} (tight {r.pe.c.tight:.4g})",
            )
        )
    return hyps


def _exact_mu(model: Formation, r):
    """mu for a rotation proven in exact arithmetic (proofs_check.exact_pe): A(0) - mu_q I >= 0 by
    exact LDL^T, the transcendental window averages enclosed in rational intervals."""
    if r.pe.level.method != "closed-form" or r.pe.level.lower <= 0:
        return None
    import math
    from fractions import Fraction

    from ..proofs_check.exact_pe import certify_mu_rotation

    rate = model.traj.rotation.rate  # a closed-form level: the bearings rotate rigidly
    f = model.follower(r.agent)
    kw = {}
    if rate != 0.0:
        T = r.pe.level.window
        if abs(T * abs(rate) - math.pi) <= 1e-12 * math.pi:
            kw["angle_over_pi"] = 1  # the default window pi/|w|: half a rotation
        else:
            kw["angle"] = Fraction(rate) * Fraction(T)
    cert = certify_mu_rotation(
        [list(d) for d in f.desired_relative], list(model.spec.motion.axis), **kw
    )
    return cert if cert.proven and cert.mu_q > 0 else None


def sanity(rows) -> list[Hypothesis]:
    """Computed quantities that cannot be what they are (issue #16 item 4): a window average of
    projectors has its level in [0, m]; gamma and c are positive when defined; all finite.  Such a
    value is a bug or an invalid (e.g. unbounded) desired motion, never 'undecided'."""
    import math

    out = []
    for r in rows:
        lvl = r.pe.level
        m = r.pe.m
        bad = []
        if not (math.isfinite(lvl.upper) and -1e-6 <= lvl.upper <= m + 1e-6):
            bad.append(f"mu = {lvl.upper:.4g} outside [0, m = {m}]")
        for name, v in (("gamma", r.pe.gamma.paper), ("c", r.pe.c.lemma)):
            if v is not None and (isinstance(v, float) and math.isnan(v) or v < 0):
                bad.append(f"{name} = {v:.4g} < 0")
        if bad:
            out.append(
                Hypothesis(
                    "bounded desired trajectory (Assumption 1)",
                    r.agent,
                    Status.FAILS,
                    Evidence.NUMERIC,
                    "sanity of computed quantities",
                    "; ".join(bad)
                    + ": impossible for a bounded desired motion (a pole or unbounded growth)",
                )
            )
    return out


def _pe_hypothesis(r, horizon: bool, exact=None, model: Formation | None = None) -> Hypothesis:
    lvl = r.pe.level
    proven = _pe_validated(model, r) if model is not None else None
    if proven is not None and proven.status is Status.HOLDS:
        return Hypothesis(
            "bearing PE of the desired formation (Assumption 1, Definition 1)",
            r.agent,
            Status.HOLDS,
            Evidence.VALIDATED,
            "validated (interval Riemann sums on a cover of one proven period, exact LDL^T)",
            f"{proven.detail}; Lemma 1: {r.pe.lemma1.describe()}",
            proven.value,
        )
    if lvl.method == "closed-form":
        if exact is None:
            ev = Evidence.NUMERIC
        else:  # transcendental window averages enclosed by interval arithmetic: validated
            ev = Evidence.EXACT if exact.evidence == "exact" else Evidence.VALIDATED
        how = (
            f"closed form (all t), mu >= {float(exact.mu_q):.6g} proven ({exact.evidence}: "
            "exact LDL^T of A(0) - mu I)"
            if exact is not None
            else "closed form (all t), float eigenvalue minus guard band"
        )
    else:
        ev = Evidence.FINITE_HORIZON if horizon else Evidence.NUMERIC
        bound = "proven" if "derivative bound" in lvl.coverage and "proven" in lvl.coverage else "sampled"
        how = f"numeric (quadrature; derivative bound {bound})" + (
            ", finite horizon" if horizon else ""
        )
        if proven is not None:
            how += f"; validated cover undecided: {proven.detail}"
    if lvl.lower > 0:
        st = Status.HOLDS
    elif lvl.upper <= 0:
        st = Status.FAILS
    else:
        st = Status.UNDECIDED
    sdp = r.pe.sdp
    # like with like: the SDP is certified only when its own eigenvalue re-check over the SAME
    # window starts agrees; for rotations every window has the same spectrum, so it must also
    # match the closed form (for quadrature the SDP's 12 windows and the all-window minimum differ)
    closed_mismatch = (
        lvl.method == "closed-form"
        and sdp is not None
        and sdp.value is not None
        and abs(sdp.value - lvl.upper) > SDP_AGREEMENT_RTOL * max(1, lvl.upper)
    )
    if st is Status.HOLDS and (sdp is None or not sdp.certified or closed_mismatch):
        st, how = (
            Status.UNDECIDED,
            how + "; SDP re-check failed: " + (sdp.reason if sdp else "not run"),
        )
    detail = (
        f"mu = {lvl.lower:.6g} over windows of T = {lvl.window:.4g} s; Lemma 1: {r.pe.lemma1.describe()}"
        if st is not Status.FAILS
        else f"mu = {lvl.upper:.3g}: {r.pe.lemma1.describe()} (bearings not PE)"
    )
    return Hypothesis(
        "bearing PE of the desired formation (Assumption 1, Definition 1)",
        r.agent,
        st,
        ev,
        how + "; SDP cross-check",
        detail,
        lvl.lower,
    )


def _pe_validated(model: Formation, r):
    """The rigorous PE level of an expression motion with a proven period (model.pe.pe_validated)
    at the certificate's window, or None for the other motions."""
    from ..model.pe import pe_validated

    return pe_validated(model.traj, r.agent, r.pe.level.window)


def collision_lyapunov(model: Formation, rows) -> list[Hypothesis]:
    """Assumption 3 from the Lyapunov bound, for followers that sense only the leader."""
    from ..model.gains import p_eigenvalues

    spec, traj = model.spec, model.traj
    leader = spec.leader.id
    hyps = []
    for r in rows:
        a = model.by_id[r.agent]
        lam1, lam2 = p_eigenvalues(a.kd, a.m)
        reach = np.sqrt(lam2 / lam1) * r.pe.x0_norm
        dmin = min(traj.distance_range(e)[0] for e in traj.edges if e.i == r.agent)
        if set(a.neighbors) == {leader} and reach < dmin:
            hyps.append(
                Hypothesis(
                    "Assumption 3 on its edges (no collision)",
                    r.agent,
                    Status.HOLDS,
                    Evidence.CLOSED_FORM,
                    "closed form (Lyapunov bound: ||p~|| <= sqrt(lambda_2/lambda_1) ||x~(0)|| < min ||p*||)",
                    f"{reach:.4g} < {dmin:.4g}",
                    dmin - reach,
                )
            )
    return hyps


def simulation_group(model: Formation, rows, tf: float, window, collision_proven: set[int]):
    """The cross-check simulation: Assumption 3 along the run (evidence) and the envelope check."""
    from ..errors import CollisionError, CrossCheckError, SimulationBudgetError
    from .simcert import run_simulation

    hyps: list[Hypothesis] = []
    sim = None
    try:
        sim = run_simulation(
            model.spec, tf, window, rows=rows, samples=1501, estimator=False, model=model
        )
        closed = sim.closed
        if getattr(closed, "diverged", False) or float(closed.t[-1]) < tf * (1 - 1e-9):
            t_end = float(closed.t[-1])
            grew = bool(getattr(closed, "diverged", False))
            hyps.append(
                Hypothesis(
                    "convergence of the closed loop along the simulated run",
                    None,
                    Status.FAILS if grew else Status.UNDECIDED,
                    Evidence.SIMULATION,
                    "simulation",
                    (
                        f"the closed-loop error diverges: the run stopped at t = {t_end:.4g} s"
                        if grew
                        else f"the run stopped at t = {t_end:.4g} s before its horizon {tf:g} s"
                    )
                    + "; a truncated run supports no 'no collision' claim",
                )
            )
            return hyps, sim
        hyps.append(_assumption3_simulated(model, tf, collision_proven))
        for c in sim.checks:
            hyps.append(
                Hypothesis(
                    "simulated unforced error under the certified envelope",
                    c.agent,
                    Status.HOLDS if c.envelope_ok else Status.UNDECIDED,
                    Evidence.SIMULATION,
                    "simulation cross-check",
                    f"max ||x~||/envelope = {c.worst_ratio:.4g}",
                    tool_check=True,
                )
            )
    except CollisionError as exc:
        hyps.append(
            Hypothesis(
                "Assumption 3 (no collision or occlusion)",
                None,
                Status.FAILS,
                Evidence.SIMULATION,
                "simulation",
                str(exc),
            )
        )
    except SimulationBudgetError as exc:
        hyps.append(
            Hypothesis(
                "simulation cross-check",
                None,
                Status.UNDECIDED,
                Evidence.SIMULATION,
                "simulation",
                str(exc),
                tool_check=True,
            )
        )
    except CrossCheckError as exc:
        hyps.append(
            Hypothesis(
                "simulated error under the certified envelope",
                None,
                Status.UNDECIDED,
                Evidence.SIMULATION,
                "simulation cross-check",
                f"CROSS-CHECK FAILED, a bug or an erratum: {exc}",
                tool_check=True,
            )
        )
    return hyps, sim


def _assumption3_simulated(model: Formation, tf: float, proven: set[int]) -> Hypothesis:
    """Assumption 3 along the simulated run (issue #29 item 11): it is a hypothesis, and so in
    ``rests_on``, for every follower whose Assumption 3 is not proven for all t (by the validated
    route, agent 0 = the whole formation, or by the Lyapunov bound); a check of the tool only when
    every follower's is proven."""
    followers = [a.id for a in model.spec.followers]
    unproven = [] if 0 in proven else [i for i in followers if i not in proven]
    whom = (
        "every follower's is proven for all t"
        if not unproven
        else "the only evidence for agent(s) " + ", ".join(map(str, unproven))
    )
    return Hypothesis(
        "Assumption 3 (no collision or occlusion) along the simulated run",
        None,
        Status.HOLDS,
        Evidence.SIMULATION,
        f"simulation only ({tf:g} s, edges checked between samples)",
        f"no edge shorter than 1% of its desired length; {whom}",
        tool_check=not unproven,
    )


def _follower_rows(rows, sim, validated) -> tuple[FollowerRow, ...]:
    checks = {c.agent: c for c in sim.checks} if sim is not None else {}
    vals = validated.followers if validated is not None and validated.ok else {}
    out = []
    for r in rows:
        c = checks.get(r.agent)
        v = vals.get(r.agent)
        out.append(
            FollowerRow(
                id=r.agent,
                neighbors=tuple(r.pe.neighbors),
                m=r.pe.m,
                mu=r.pe.level.lower,
                window=r.pe.level.window,
                gamma_paper=r.pe.gamma.paper,
                gamma_tight=r.pe.gamma.tight,
                c_lemma=r.pe.c.lemma,
                c_tight=r.pe.c.tight,
                rate=RateRow(
                    as_printed=r.printed.rate if r.printed else None,
                    tightened=r.tightened.rate if r.tightened else None,
                    cascade=r.cascade_tightened,
                    cascade_as_printed=r.cascade_printed,
                    exact_local=r.local.rate,
                    measured=c.measured_closed if c else None,
                    measured_fit_window=tuple(c.fit_window) if c and c.fit_window else None,
                    validated=v.rate if v is not None else None,
                ),
                overshoot_as_printed=r.printed.overshoot if r.printed else None,
                overshoot_tightened=r.tightened.overshoot if r.tightened else None,
                tightened_window=r.tightened.window if r.tightened else None,
                cascade_envelope=CascadeEnvelopeRow(
                    rate=min(e.rate for e in r.envelopes),
                    constant=max(e.constant for e in r.envelopes),
                    status="conditional on hypothesis H (the paper's cascade step)",
                    max_simulated_ratio=c.cascade_envelope_ratio if c else None,
                )
                if r.envelopes
                else None,
                validated=v,
            )
        )
    return tuple(out)


def rests_on(hyps: Sequence[Hypothesis], validated) -> tuple[RestsOn, ...]:
    """Every claim or check the verdict depends on that is not proven."""
    out = [
        RestsOn(
            f"hypothesis: {h.name}" + (f" (agent {h.agent})" if h.agent is not None else ""),
            h.status.value,
            h.evidence.value,
            h.how,
        )
        for h in hyps
        if not h.tool_check and (h.status is not Status.HOLDS or not h.rigorous)
    ]
    out += _undecided_claims(validated)
    return tuple(out)


def rests_for(verdict: Verdict, rests: Sequence[RestsOn]) -> tuple[RestsOn, ...]:
    """What a verdict rests on (issue #29 item 10): a NOT_CERTIFIED verdict rests only on the
    failing hypotheses themselves (those that fail on non-rigorous evidence, e.g. a simulated
    collision), not on what a certificate would have rested on."""
    if verdict is NOT_CERTIFIED:
        return tuple(
            r for r in rests
            if r.id.startswith("hypothesis:") and r.status == "fails"
            and not Evidence(r.evidence).rigorous
        )  # fmt: skip
    return tuple(rests)


def _undecided_claims(validated) -> list[RestsOn]:
    """Claims of proofs_check the verdict uses that are not fully machine-checked: steps argued
    in prose, numeric checks, and undecided claims such as hypothesis H (the paper's cascade
    step), which the validated route replaces where it succeeds."""
    from ..proofs_check.status import (
        DEPENDS_ON_FOR_CERTIFY,
        DEPENDS_ON_FOR_VALIDATED,
        REPLACED_BY_VALIDATED,
    )
    from ..proofs_check.status import rests_on as claim_rests_on

    ids = list(DEPENDS_ON_FOR_CERTIFY)
    if validated is not None and validated.ok:
        ids = [c for c in ids if c not in REPLACED_BY_VALIDATED] + list(DEPENDS_ON_FOR_VALIDATED)
    return [
        RestsOn(f"claim: {r['id']}", r["status"], r["evidence"], r["detail"])
        for r in claim_rests_on(ids)
    ]


AUTO_TF_MAX = 300.0  # s: the longest default cross-check run (about 20 s of simulation)


def _not_converged(sim, tf: float, rows) -> list[str]:
    """Followers whose closed-loop error is still above 1% of its initial value at the end of the
    cross-check run (issue #15), with advice that matches the evidence (issue #29 item 3): a
    longer --tf only where the run is too short to tell (:mod:`.convergence`)."""
    from .convergence import Convergence, classify_row, suggested_tf

    closed = getattr(sim, "closed", None)
    if closed is None:
        return []
    worst: dict[int, float] = {}
    for i, j in closed.edges:
        err = closed.edge_error(i, j)
        if err[0] > 0 and err[-1] > 0.01 * err[0]:
            worst[i] = max(float(err[-1] / err[0]), worst.get(i, 0.0))
    if not worst:
        return []
    fitted = {c.agent: c.measured_closed for c in sim.checks}
    calls = {r.agent: classify_row(r, worst[r.agent], tf, fitted.get(r.agent))
             for r in rows if r.agent in worst}  # fmt: skip
    stuck = {a: c for a, c in calls.items() if c.call is Convergence.NOT_CONVERGING}
    slow = {a: r for a, r in worst.items() if a not in stuck}
    out = [
        f"agent {a} does not converge (error at t = {tf:g} s {100 * worst[a]:.3g}% of the "
        f"initial one): {'; '.join(c.evidence)}; a longer --tf will not change this"
        for a, c in sorted(stuck.items())
    ]
    if slow:
        who = ", ".join(f"agent {i} at {100 * r:.3g}%" for i, r in sorted(slow.items()))
        local = [r.local.rate for r in rows if r.agent in slow]
        tf_next = suggested_tf(min(local)) if local else None
        tf_next = tf_next if tf_next is not None and tf_next > tf else min(1e5, 4 * tf)
        out.append(
            f"not converged by t = {tf:g} s (end of the cross-check run): {who} of the initial "
            f"error; run with a longer --tf (e.g. --tf {tf_next:g}) to tell whether it decays"
        )
    return out


def _default_tf(validated) -> float:
    times = [
        f.time_to_converge.get("0.001")
        for f in (validated.followers.values() if validated is not None and validated.ok else ())
    ]
    longest = max((t for t in times if t is not None), default=0.0)
    return float(min(AUTO_TF_MAX, max(30.0, 1.2 * longest)))


# ----------------------------------------------------------------------------- certify
def certify(
    spec: Spec | Formation,
    window: float | None = None,
    tf: float | None = None,
    progress: Callable[[str], None] | None = None,
    *,
    routes: Sequence[str] | None = None,
    command: str = "bearcert certify",
) -> Certificate:
    """Check every hypothesis of Theorems 2 and 3 for a spec and return a :class:`Certificate`.

    Parameters
    ----------
    spec : Spec or Formation
        The formation (a :class:`~bearcert.model.formation.Formation` built from it is reused).
    window : float, optional
        The PE window T of Definition 1 (default: half a rotation period, see the README).
    tf : float, optional
        Length of the cross-check simulation in seconds (default: 30 s, or longer when the
        validated route certifies a time to 0.1% beyond that: 1.2 times it, at most 300 s, so
        that certified and simulated times to converge can be compared).
    progress : callable, optional
        Receives one line per stage (the CLI prints them on stderr).
    routes : sequence of str, optional
        Certificate routes to run; ``"validated"`` (the validated convergence certificate) is on
        by default, pass a sequence without it to skip it.
    command : str
        The command line recorded for reproduction.

    Returns
    -------
    Certificate
        The verdict, the reasons, every hypothesis with its evidence, and per-follower numbers.
    """
    model = as_formation(spec)
    spec = model.spec
    say = progress or (lambda _m: None)
    routes = tuple(routes) if routes is not None else ("validated",)
    chk = run_check(spec, model)
    hyps = structure_and_gains(chk)
    if not chk.ok:
        verdict, reasons = decide(hyps)
        return Certificate(
            spec, verdict, tuple(reasons), tuple(hyps), (), chk, rests_for(verdict, rests_on(hyps, None)),
            command=command,
        )  # fmt: skip
    from ..errors import NumericResolutionError
    from .ratecert import analyse_rates

    say("PE levels, gamma, c and Theorem 3 rates")
    try:
        T, rows = analyse_rates(spec, window, with_sdp=True, model=model)
    except NumericResolutionError as exc:  # a float cannot hold a value next to an exact decision
        hyps.append(
            Hypothesis(
                "numeric step of Theorem 3",
                getattr(exc, "agent", None),
                Status.UNDECIDED,
                Evidence.NUMERIC,
                "floating point",
                str(exc),
            )
        )
        verdict, reasons = decide(hyps)
        return Certificate(
            spec, verdict, tuple(reasons), tuple(hyps), (), chk, rests_for(verdict, rests_on(hyps, None)),
            command=command,
        )  # fmt: skip
    hyps += assumption1_motion(model)
    insane = sanity(rows)
    hyps += insane or pe_and_theorem3(rows, model)
    hyps += collision_lyapunov(model, rows)
    validated = None
    if "validated" in routes:
        from .validated import validated_group

        say("validated convergence certificate (enclosure of the real closed loop)")
        vh, validated = validated_group(model, rows)
        hyps += vh
    proven_collision = {
        h.agent or 0
        for h in hyps
        if h.name.startswith("Assumption 3") and h.rigorous and h.status is Status.HOLDS
    }
    if tf is None:
        tf = _default_tf(validated)
    say(f"simulating {tf:g} s (closed loop and unforced) for the cross-check")
    sh, sim = simulation_group(model, rows, tf, window, proven_collision)
    hyps += sh
    verdict, reasons = decide(hyps)
    rests = rests_on(hyps, validated)
    open_claims = [r for r in rests if r.id.startswith("claim:") and r.status == "undecided"]
    if verdict in (CERTIFIED, SUPPORTED) and open_claims:
        reasons = ([] if verdict is CERTIFIED else reasons) + [
            f"rests on the undecided claim {r.id.removeprefix('claim: ')} (see rests_on)"
            for r in open_claims
        ]
        verdict = SUPPORTED
    rests = rests_for(verdict, rests)
    notes = []
    if model.traj.horizon is not None:
        notes.append(
            f"the desired motion is given on a finite horizon of {model.traj.horizon:g} s: "
            "'for all t' means on that horizon"
        )
    if validated is not None and not validated.ok:
        notes.append(f"validated route: {validated.summary}")
    notes += _not_converged(sim, tf, rows)
    return Certificate(
        spec,
        verdict,
        tuple(reasons),
        tuple(hyps),
        _follower_rows(rows, sim, validated),
        chk,
        rests,
        T,
        sim,
        tuple(rows),
        validated,
        tuple(notes),
        command,
    )
