"""``bearcert certify``: one verdict for a formation/gain choice (Theorem 2 [thm:fullstate] with
Theorem 3 [thm:ES] as used in Lemmas 2 and 3).

A certificate is only as strong as its weakest step: every hypothesis carries how it was
checked (``exact``, ``closed form``, ``numeric``, ``finite horizon``, ``simulation``).
Verdicts: CERTIFIED (every hypothesis verified, every numeric step re-checked), NOT_CERTIFIED
(a hypothesis fails: agent, hypothesis and margin named), INCONCLUSIVE (a step could not be
decided: margin inside the guard band, an SDP re-check that disagrees, a cross-check alarm).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from .. import __version__
from ..spec import Spec
from ..tolerances import SDP_AGREEMENT_RTOL
from .check import CheckResult, run_check

CERTIFIED, NOT_CERTIFIED, INCONCLUSIVE = "CERTIFIED", "NOT_CERTIFIED", "INCONCLUSIVE"
EXIT = {CERTIFIED: 0, NOT_CERTIFIED: 1, INCONCLUSIVE: 3}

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


@dataclass(frozen=True)
class Hypothesis:
    name: str
    agent: int | None
    status: str  # "holds" | "fails" | "undecided"
    how: str  # how it was checked
    detail: str
    margin: float | None = None


@dataclass
class Certificate:
    spec: Spec
    verdict: str
    reasons: list[str]
    hypotheses: list[Hypothesis]
    agents: list[dict]
    assumptions: list[dict]
    check: CheckResult
    window: float | None = None
    sim: object | None = None
    rates: list | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def exit_code(self) -> int:
        return EXIT[self.verdict]

    def reproduction(self, command: str) -> str:
        return (
            f"`{command}` with bearcert {__version__}, spec sha256 {self.spec.source_sha256[:16]}"
        )


def _verdict(hyps: list[Hypothesis]) -> tuple[str, list[str]]:
    fails = [h for h in hyps if h.status == "fails"]
    undecided = [h for h in hyps if h.status == "undecided"]
    if fails:
        return NOT_CERTIFIED, [_reason(h) for h in fails]
    if undecided:
        return INCONCLUSIVE, [_reason(h) for h in undecided]
    return CERTIFIED, []


def _reason(h: Hypothesis) -> str:
    who = f"agent {h.agent}: " if h.agent is not None else ""
    margin = f" (margin {h.margin:.6g})" if h.margin is not None else ""
    return f"{who}{h.name} {'fails' if h.status == 'fails' else 'undecided'}: {h.detail}{margin}"


def certify(
    spec: Spec,
    window: float | None = None,
    tf: float = 30.0,
    progress: Callable[[str], None] | None = None,
) -> Certificate:
    say = progress or (lambda _m: None)
    hyps: list[Hypothesis] = []
    chk = run_check(spec)
    s = chk.structure
    hyps.append(
        Hypothesis(
            "leader-follower structure (Definition [def:relaxedLFF], Assumption 2)",
            None,
            "holds" if s.leader_follower else "fails",
            "exact (graph)",
            "acyclic, spanning tree rooted at the leader"
            if s.leader_follower
            else "; ".join(s.problems),
        )
    )
    for g in chk.gains:
        for cond in (g.kd_condition, g.kp_condition):
            hyps.append(
                Hypothesis(
                    f"gain condition {cond.name} (Section 4)",
                    g.agent,
                    "holds" if cond.holds else "fails",
                    "exact (rational arithmetic)",
                    cond.text,
                    float(cond.margin),
                )
            )
    if not chk.ok:
        verdict, reasons = _verdict(hyps)
        return Certificate(spec, verdict, reasons, hyps, [], _assumptions(hyps), chk)

    from ..model.trajectory import DesiredTrajectory
    from .ratecert import analyse_rates

    traj = DesiredTrajectory(spec)
    say("PE levels, gamma, c and Theorem 3 rates")
    T, rows = analyse_rates(spec, window, with_sdp=True)
    horizon = traj.horizon is not None
    # Assumption 1: bounded desired velocity / acceleration, well-defined bearings, bearing PE
    span = traj.sample_span()
    ts = np.linspace(0.0, span, 2049)
    vmax = float(np.max(np.linalg.norm(traj.velocities(ts), axis=-1)))
    umax = float(np.max(np.linalg.norm(traj.accelerations(ts), axis=-1)))
    exact_motion = traj.kind == "similarity"
    bounded_how = (
        "exact (similarity family: bounded by construction)"
        if exact_motion
        else ("numeric (2049 samples of one period)" if not horizon else "finite horizon (samples)")
    )
    finite = np.isfinite(vmax) and np.isfinite(umax)
    hyps.append(
        Hypothesis(
            "bounded desired velocity and acceleration (Assumption 1)",
            None,
            "holds" if finite else "fails",
            bounded_how,
            f"sup ||v*|| = {vmax:.4g}, sup ||u*|| = {umax:.4g} on the sampled span",
        )
    )
    hyps.append(
        Hypothesis(
            "desired bearings well-defined (Assumption 1)",
            None,
            "holds",
            "exact (||p_ij*(t)|| = s(t) ||p_ij*(0)||)"
            if exact_motion
            else "numeric (4097 samples)",
            "no two neighboring agents share a desired position",
        )
    )
    agents = []
    for r in rows:
        lvl = r.pe.level
        how = (
            "closed form (all t), float eigenvalue minus guard band"
            if lvl.method == "closed-form"
            else (
                "numeric (quadrature; derivative bound sampled)"
                + (", finite horizon" if horizon else "")
            )
        )
        if lvl.lower > 0:
            st = "holds"
        elif lvl.upper <= 0:
            st = "fails"
        else:
            st = "undecided"
        sdp = r.pe.sdp
        if st == "holds" and (
            sdp is None
            or not sdp.certified
            or abs(sdp.value - lvl.upper) > SDP_AGREEMENT_RTOL * max(1, lvl.upper)
        ):
            st, how = (
                "undecided",
                how + "; SDP re-check failed: " + (sdp.detail if sdp else "not run"),
            )
        detail = (
            f"mu = {lvl.lower:.6g} over windows of T = {lvl.window:.4g} s; Lemma 1: {r.pe.lemma1.describe()}"
            if st != "fails"
            else f"mu = {lvl.upper:.3g}: {r.pe.lemma1.describe()} (bearings not PE)"
        )
        hyps.append(
            Hypothesis(
                "bearing PE of the desired formation (Assumption 1, Definition 1)",
                r.agent,
                st,
                how + "; SDP cross-check",
                detail,
                lvl.lower,
            )
        )
        hyps.append(
            Hypothesis(
                "gamma > 0 (Lemma A1, corrected)",
                r.agent,
                "holds" if r.pe.gamma.paper > 0 else "fails",
                "closed form from the initial condition",
                f"gamma = {r.pe.gamma.paper:.4g} (tight {r.pe.gamma.tight:.4g})",
                r.pe.gamma.paper,
            )
        )
        hyps.append(
            Hypothesis(
                "condition 2 of Theorem 3: c Q - A^T A >= 0 (Lemma A2, corrected)",
                r.agent,
                "holds" if r.pe.c.exact_check else "undecided",
                "exact (rational arithmetic at s = 0 and s = m)",
                f"c = {r.pe.c.lemma:.4g} (tight {r.pe.c.tight:.4g})",
            )
        )
        agents.append(r)
    # Assumption 3: sufficient no-collision condition for followers whose neighbors are all the leader
    from ..model.gains import p_eigenvalues

    leader = spec.leader.id
    for r in rows:
        a = spec.agent(r.agent)
        lam1, lam2 = p_eigenvalues(float(a.kd), a.m)
        reach = np.sqrt(lam2 / lam1) * r.pe.x0_norm
        dmin = min(traj.distance_range(e)[0] for e in traj.edges if e.i == r.agent)
        if set(a.neighbors) == {leader} and reach < dmin:
            hyps.append(
                Hypothesis(
                    "Assumption 3 on its edges (no collision)",
                    r.agent,
                    "holds",
                    "exact (Lyapunov bound: ||p~|| <= sqrt(lambda_2/lambda_1) ||x~(0)|| < min ||p*||)",
                    f"{reach:.4g} < {dmin:.4g}",
                    dmin - reach,
                )
            )
    say(f"simulating {tf:g} s (closed loop and unforced) for the cross-check")
    from ..errors import CollisionError, CrossCheckError, SimulationBudgetError
    from .simcert import run_simulation

    sim = None
    try:
        sim = run_simulation(spec, tf, window, rows=rows, samples=1501, estimator=False)
        hyps.append(
            Hypothesis(
                "Assumption 3 (no collision or occlusion) along the simulated run",
                None,
                "holds",
                f"simulation only ({tf:g} s, edges checked between samples)",
                "no edge shorter than 1% of its desired length",
            )
        )
        for c in sim.checks:
            hyps.append(
                Hypothesis(
                    "simulated unforced error under the certified envelope",
                    c.agent,
                    "holds" if c.envelope_ok else "undecided",
                    "simulation cross-check",
                    f"max ||x~||/envelope = {c.worst_ratio:.4g}",
                )
            )
    except CollisionError as exc:
        hyps.append(
            Hypothesis(
                "Assumption 3 (no collision or occlusion)", None, "fails", "simulation", str(exc)
            )
        )
    except SimulationBudgetError as exc:
        hyps.append(Hypothesis("simulation cross-check", None, "undecided", "simulation", str(exc)))
    except CrossCheckError as exc:
        hyps.append(
            Hypothesis(
                "simulated error under the certified envelope",
                None,
                "undecided",
                "simulation cross-check",
                f"CROSS-CHECK FAILED, a bug or an erratum: {exc}",
            )
        )
    verdict, reasons = _verdict(hyps)
    cert = Certificate(
        spec, verdict, reasons, hyps, _agent_table(rows, sim), _assumptions(hyps), chk, T, sim, rows
    )
    if traj.horizon is not None:
        cert.notes.append(
            f"the desired motion is given on a finite horizon of {traj.horizon:g} s: 'for all t' means on that horizon"
        )
    return cert


def _agent_table(rows, sim) -> list[dict]:
    checks = {c.agent: c for c in sim.checks} if sim is not None else {}
    out = []
    for r in rows:
        c = checks.get(r.agent)
        out.append(
            {
                "id": r.agent,
                "neighbors": list(r.pe.neighbors),
                "m": r.pe.m,
                "mu": r.pe.level.lower,
                "window": r.pe.level.window,
                "gamma": {"paper": r.pe.gamma.paper, "tight": r.pe.gamma.tight},
                "c": {"lemma": r.pe.c.lemma, "tight": r.pe.c.tight},
                "rate": {
                    "as_printed": r.printed.rate if r.printed else None,
                    "tightened": r.tightened.rate if r.tightened else None,
                    "cascade": r.cascade_tightened,
                    "cascade_as_printed": r.cascade_printed,
                    "exact_local": r.local.rate,
                    "measured": c.measured_closed if c else None,
                    "measured_fit_window": list(c.fit_window) if c and c.fit_window else None,
                },
                "overshoot": {
                    "as_printed": r.printed.overshoot if r.printed else None,
                    "tightened": r.tightened.overshoot if r.tightened else None,
                },
                "tightened_window": r.tightened.window if r.tightened else None,
                "cascade_envelope": {
                    "rate": min(e.rate for e in r.envelopes),
                    "constant": max(e.constant for e in r.envelopes),
                    "status": "conditional on hypothesis H (the paper's cascade step)",
                    "max_simulated_ratio": c.cascade_envelope_ratio if c else None,
                }
                if r.envelopes
                else None,
            }
        )
    return out


def _assumptions(hyps: list[Hypothesis]) -> list[dict]:
    return [
        {
            "name": h.name,
            "agent": h.agent,
            "status": h.status,
            "checked_by": h.how,
            "detail": h.detail,
        }
        for h in hyps
    ]


def certificate_json(cert: Certificate, command: str) -> dict:
    return {
        "verdict": cert.verdict,
        "reasons": cert.reasons,
        "spec": cert.spec.name,
        "spec_sha256": cert.spec.source_sha256,
        "bearcert_version": __version__,
        "window": cert.window,
        "agents": cert.agents,
        "assumptions": cert.assumptions,
        "replaced_formulas": [
            {"check": c, "paper": p, "used": u, "why": w} for c, p, u, w in REPLACED
        ],
        "notes": cert.notes,
        "reproduction": command,
    }


def certificate_text(cert: Certificate) -> str:
    lines = [f"{cert.verdict}: {cert.spec.name}"]
    for r in cert.reasons:
        lines.append(f"  - {r}")
    weak = sorted(
        {
            h.how
            for h in cert.hypotheses
            if h.status == "holds"
            and not h.how.startswith("exact")
            and not h.how.startswith("closed form")
        }
    )
    if cert.verdict == CERTIFIED and weak:
        lines.append("  checked numerically or by simulation only: " + "; ".join(weak))
    for n in cert.notes:
        lines.append(f"  note: {n}")
    if cert.agents:
        lines.append("")
        lines.append(
            f"{'agent':>5} {'mu':>10} {'printed':>10} {'tightened':>10} {'cascade':>10} {'exact loc':>10} {'measured':>10}"
        )
        for a in cert.agents:
            rt = a["rate"]

            def f(x):
                return f"{x:.4g}" if x is not None else "-"

            lines.append(
                f"{a['id']:>5} {a['mu']:>10.4g} {f(rt['as_printed']):>10} {f(rt['tightened']):>10} "
                f"{f(rt['cascade']):>10} {f(rt['exact_local']):>10} {f(rt['measured']):>10}"
            )
        lines.append(
            "rates of ||x~|| in 1/s; certified = as printed / tightened (Theorem 3), cascade (Proposition)"
        )
    return "\n".join(lines)
