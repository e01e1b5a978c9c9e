"""Hypothesis builders of ``bearcert certify``: one per group of hypotheses of Theorems 2 and 3
(Definition 2 / Assumption 2, the gain conditions of Section 4, Assumption 1, Definition 1,
Lemmas A1 and A2, Assumption 3 from the Lyapunov bound).  Each returns typed
:class:`~bearcert.certificate.results.Hypothesis` values with their kind and evidence."""

from __future__ import annotations

import dataclasses

import numpy as np

from ..model.formation import Formation
from ..status import Evidence, Status
from ..tolerances import SDP_AGREEMENT_RTOL
from .check import CheckResult
from .results import Hypothesis, HypothesisKind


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
            kind=HypothesisKind.STRUCTURE,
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
                    kind=HypothesisKind.GAIN_CONDITION,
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
        kind=HypothesisKind.BOUNDED_MOTION,
    )
    bearings = Hypothesis(
        "desired bearings well-defined (Assumption 1)",
        None,
        Status.HOLDS,
        ev.bearings,
        ev.bearings_how,
        "no two neighboring agents share a desired position",
        kind=HypothesisKind.BEARINGS_DEFINED,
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
        return Hypothesis(
            name,
            None,
            Status.HOLDS,
            Evidence.EXACT,
            "exact (sympy)",
            res.detail,
            kind=HypothesisKind.PERIODICITY,
        )
    # a refutation is invalid input before certify runs; here: not decided, samples passed
    return Hypothesis(
        name, None, Status.HOLDS, Evidence.NUMERIC,
        "numeric (97 samples of one period); not proven", res.detail,
        kind=HypothesisKind.PERIODICITY,
    )  # fmt: skip


def _proof_hypothesis(sampled: Hypothesis, step, on_horizon: bool) -> Hypothesis:
    """A proof step of exprproof as a hypothesis; an undecided step keeps the sampled one,
    unless the proof located a suspect time (a pole or a zero it could neither refute nor exclude):
    then samples that missed it prove nothing and the hypothesis is undecided (red team, #16)."""
    if step.status is Status.UNDECIDED and step.t is not None:
        return Hypothesis(
            sampled.name, None, Status.UNDECIDED, Evidence.NUMERIC,
            "not proven (suspect time located)", step.detail, kind=sampled.kind,
        )  # fmt: skip
    if step.status is Status.UNDECIDED:
        return dataclasses.replace(sampled, how=f"{sampled.how}; not proven: {step.detail}"[:300])
    ev = Evidence.FINITE_HORIZON if on_horizon and step.status is Status.HOLDS else step.evidence
    how = {
        Evidence.EXACT: "exact (sympy)",
        Evidence.VALIDATED: "validated (ball arithmetic on a cover of one proven period)",
        Evidence.FINITE_HORIZON: "validated on the finite horizon only (ball arithmetic)",
    }.get(ev, ev.value)
    return Hypothesis(sampled.name, None, step.status, ev, how, step.detail, kind=sampled.kind)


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
                kind=HypothesisKind.GAMMA,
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
                kind=HypothesisKind.THEOREM3_CONDITION2,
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

    rot = model.traj.rotation  # a closed-form level: the bearings rotate rigidly
    assert rot is not None
    rate = rot.rate
    f = model.follower(r.agent)
    angle: Fraction | None = None
    angle_over_pi: int | None = None
    if rate != 0.0:
        T = r.pe.level.window
        if abs(T * abs(rate) - math.pi) <= 1e-12 * math.pi:
            angle_over_pi = 1 if rate > 0 else -1  # window pi/|w|, signed like the rate
        else:
            angle = Fraction(rate) * Fraction(T)
    cert = certify_mu_rotation(
        [list(d) for d in f.desired_relative], list(model.spec.motion.axis),
        angle=angle, angle_over_pi=angle_over_pi,
    )  # fmt: skip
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
                    kind=HypothesisKind.SANITY,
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
            kind=HypothesisKind.PE,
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
        bound = "proven" if lvl.derivative_bound is Evidence.VALIDATED else "sampled"
        how = f"numeric (quadrature; derivative bound {bound})" + (
            ", finite horizon" if horizon else ""
        )
        if proven is not None:
            how += f"; validated cover undecided: {proven.detail}"
    if lvl.lower > 0:
        st = Status.HOLDS
    elif lvl.refuted:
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
        kind=HypothesisKind.PE,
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
        assert a.kd is not None  # a follower (rows are followers)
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
                    kind=HypothesisKind.COLLISION,
                )
            )
    return hyps
