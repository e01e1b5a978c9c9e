"""Plain-text output of every command (what the CLI prints on stdout)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..certificate.convergence import Convergence, report_calls

if TYPE_CHECKING:
    from ..certificate.check import CheckResult
    from ..certificate.pecert import FollowerPE
    from ..certificate.ratecert import FollowerRates
    from ..certificate.simcert import SimulationReport
    from ..certificate.times import ConvergenceTimes
    from ..spec import Spec


def check_text(res: CheckResult) -> str:
    s = res.structure
    lines = [f"bearcert check: {res.spec.name}", ""]
    kind = "leader-follower" if s.leader_follower else "NOT leader-follower"
    extra = [w for w, f in (("minimal", s.minimal), ("leader-first-follower", s.lff)) if f]
    lines.append(f"structure   {kind}" + (f" ({', '.join(extra)})" if extra else ""))
    if s.order:
        lines.append(
            f"order       {' '.join(map(str, s.order))}  (leader first; N_i among earlier agents)"
        )
    for p in s.problems:
        lines.append(f"  problem   {p}")
    lines.append("")
    lines.append(
        f"{'agent':>5}  {'N_i':<12} {'m':>2}  {'kd > 1/m':<22} {'kp < 4/m - 4/(kd^2 m^3)':<30}"
    )
    for g in res.gains:
        nb = ",".join(map(str, res.spec.agent(g.agent).neighbors))
        kd_c, kp_c = g.kd_condition, g.kp_condition
        kd_s = f"{'ok ' if kd_c.holds else 'NO '}margin {float(kd_c.margin):.4g}"
        kp_s = f"{'ok ' if kp_c.holds else 'NO '}{float(kp_c.lhs):.4g} < {float(kp_c.rhs):.6g}"
        lines.append(f"{g.agent:>5}  {nb:<12} {g.m:>2}  {kd_s:<22} {kp_s:<30}")
    lines.append("")
    if res.rigidity is not None:
        r = res.rigidity
        word = "infinitesimally bearing rigid" if r.rigid else "not bearing rigid"
        lines.append(
            f"rigidity    {word} at t = 0 (rank {r.rank}, rigid needs 3n-4 = {r.required})"
        )
        if not r.rigid:
            lines.append(
                "            (not needed: bearing PE of the desired motion replaces rigidity)"
            )
    lines.append("")
    lines.append(
        "result      " + ("all structure and gain conditions hold" if res.ok else "FAILED")
    )
    for f in res.failures():
        lines.append(f"  - {f}")
    return "\n".join(lines)


def pe_text(spec: Spec, T: float, rows: list[FollowerPE]) -> str:
    lines = [f"bearcert pe: {spec.name}   window T = {T:.6g} s", ""]
    lines.append(
        f"{'agent':>5} {'m':>2} {'mu':>12} {'method':<12} {'SDP mu':>12} {'gamma paper':>12} {'gamma tight':>12} {'c lemma':>10} {'c tight':>10}"
    )
    for r in rows:
        sdp = f"{r.sdp.value:.6g}" if r.sdp and r.sdp.value is not None else "-"
        lines.append(
            f"{r.agent:>5} {r.m:>2} {r.level.lower:>12.8g} {r.level.method:<12} {sdp:>12} {r.gamma.paper:>12.4g} "
            f"{r.gamma.tight:>12.4g} {r.c.lemma:>10.4g} {r.c.tight:>10.4g}"
        )
    lines.append("")
    for r in rows:
        # "NOT PE" only when no window reaches a positive level (upper <= 0); a positive level
        # that the lower bound cannot separate from 0 is undecided, not a refutation
        verdict = "PE" if r.level.pe else ("NOT PE" if r.level.upper <= 0 else "PE undecided")
        lines.append(
            f"agent {r.agent}: {verdict}; Lemma 1: {r.lemma1.describe()}; {r.level.coverage}"
        )
    return "\n".join(lines)


def rates_text(
    spec: Spec, T: float, rows: list[FollowerRates], times: ConvergenceTimes | None = None
) -> str:
    lines = [
        f"bearcert rates: {spec.name}   (as printed at T = {T:.6g} s; rates of ||x~|| in 1/s)",
        "",
    ]
    lines.append(
        f"{'agent':>5} {'printed':>10} {'overshoot':>10} {'tightened':>10} {'T*':>7} {'overshoot':>10} "
        f"{'cascade p':>10} {'cascade t':>10} {'exact loc':>10} {'tight/exact':>11}"
    )

    def f(x):
        return f"{x:.4g}" if x is not None else "-"

    for r in rows:
        p, t = r.printed, r.tightened
        ratio = t.rate / r.local.rate if t and r.local.rate > 0 else None
        lines.append(
            f"{r.agent:>5} {f(p.rate if p else None):>10} {f(p.overshoot if p else None):>10} {f(t.rate if t else None):>10} "
            f"{f(t.window if t else None):>7} {f(t.overshoot if t else None):>10} {f(r.cascade_printed):>10} "
            f"{f(r.cascade_tightened):>10} {f(r.local.rate):>10} {f(ratio):>11}"
        )
    lines.append("")
    lines.append("exact local rate: " + ", ".join(sorted({r.local.method for r in rows})))
    for r in rows:
        if r.printed is None:
            why = (
                f"the desired bearings are not PE (mu = {_g(max(r.pe.level.upper, 0.0))} over windows of "
                f"T = {r.pe.level.window:.4g} s)"
                if r.pe.level.lower <= 0
                else f"gamma = {_g(r.pe.gamma.paper)} is not positive"
            )
            lines.append(f"agent {r.agent}: no Theorem 3 rate: {why}")
    if times is not None:
        lines += [""] + times_text(times)
    return "\n".join(lines)


def _t(x: float | None, missing: str) -> str:
    return missing if x is None else f"{x:.4g}"


def times_text(t: ConvergenceTimes) -> list[str]:
    """The time-to-converge table of ``rates`` / ``simulate`` (slowest follower first)."""
    sim = t.formation_simulated is not None
    not_reached = "not reached by tf" if t.tf is None else f"not reached by {t.tf:g} s"
    head = f"{'agent':>9} {'certified 1%':>13} {'certified 0.1%':>15}"
    if sim:
        head += f" {'simulated 1%':>20} {'simulated 0.1%':>20}"
    lines = [
        "time to converge (s): every edge error of the follower below 1% / 0.1% of E_i from then "
        "on (E_i: the largest initial edge error of the follower and its ancestors; 0 s when E_i = 0, "
        "the follower starts on the desired motion); slowest follower first",
        head,
    ]
    rows = [(str(f.agent), f.certified, f.simulated) for f in t.followers]
    rows.append(("formation", t.formation_certified, t.formation_simulated))
    for name, c, s in rows:
        line = f"{name:>9} {_t(c.get('0.01'), '-'):>13} {_t(c.get('0.001'), '-'):>15}"
        if sim and s is not None:
            line += f" {_t(s.get('0.01'), not_reached):>20} {_t(s.get('0.001'), not_reached):>20}"
        lines.append(line)
    lines.append(f"certified: {t.certified_from} ('-': none)")
    if sim:
        lines.append("simulated: the closed-loop run (simulation evidence)")
    return lines


def simulation_text(rep: SimulationReport, times: ConvergenceTimes | None = None) -> str:
    def f(x):
        return f"{x:.4g}" if x is not None else "-"

    lines = [f"bearcert simulate: {rep.spec.name}   tf = {rep.tf:.4g} s", ""]
    lines.append(
        f"{'agent':>5} {'envelope':>9} {'max/env':>8} {'meas unf':>9} {'meas cl':>9} {'exact loc':>9} "
        f"{'rel diff':>8} {'certified':>10} {'cert/meas':>10} {'est. err':>9}"
    )
    for r, c in zip(rep.rates, rep.checks):
        cert = r.tightened.rate if r.tightened else None
        ratio = cert / c.measured_unforced if cert and c.measured_unforced else None
        lines.append(
            f"{c.agent:>5} {'holds' if c.envelope_ok else 'VIOLATED':>9} {f(c.worst_ratio):>8} {f(c.measured_unforced):>9} "
            f"{f(c.measured_closed):>9} {f(c.exact_local):>9} {f(c.local_agreement):>8} {f(cert):>10} {f(ratio):>10} "
            f"{f(rep.estimator_final.get(c.agent)):>9}"
        )
    lines.append("")
    lines.append(
        "envelope: the tightened and as-printed Theorem 3 envelopes checked at every sample of the unforced run"
    )
    lines.append(
        "meas unf / meas cl: tail-fitted rates of the unforced run and of the real cascade"
    )
    closest = getattr(rep.closed, "closest", None)
    if closest is not None:  # every pair of agents, not only the sensing edges (issue #22.1)
        lines.append(f"{closest.describe()} (closed loop, simulation evidence)")
    calls = report_calls(rep)
    if calls:
        lines.append("")
        for c in calls.values():
            tag = "NOT CONVERGING" if c.call is Convergence.NOT_CONVERGING else "not converged yet"
            lines.append(f"{tag}: {c.describe(rep.tf)}")
        lines.append("('holds' above refers only to the certified envelopes of the unforced run)")
    if times is not None:
        lines += [""] + times_text(times)
    return "\n".join(lines)


def not_decaying(rep) -> dict[int, tuple[float, float | None]]:
    """Followers whose closed-loop error does not converge on evidence that supports it (issue #29
    item 3; :mod:`bearcert.certificate.convergence`): agent -> (tail/initial error, fitted rate)."""
    return {
        a: (c.ratio, c.fitted_rate)
        for a, c in report_calls(rep).items()
        if c.call is Convergence.NOT_CONVERGING
    }


def _g(x) -> str:
    if x is None:
        return "-"
    if x == 0:
        return "0"  # never print -0
    return f"{x:.4g}"


def _short(text: str, n: int = 100) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."


def certificate_text(cert) -> str:
    """What ``bearcert certify`` prints: the verdict line, reasons, what it rests on, a table."""
    from ..certificate.results import RestsOnKind, RestsOnStatus

    lines = [f"{cert.verdict.value}: {cert.spec.name}"]
    for r in cert.reasons:
        lines.append(f"  - {r}")
    shown = [
        r
        for r in cert.rests_on
        if r.status is not RestsOnStatus.PROVEN_BY_ARGUMENT and r.kind is RestsOnKind.CLAIM
    ]
    prose = [r for r in cert.rests_on if r.status is RestsOnStatus.PROVEN_BY_ARGUMENT]
    if shown:
        lines.append("  rests on claims that are not proven:")
        lines += [
            f"    - {r.id}: {r.status.value} ({_short(r.detail)})" for r in shown
        ]
    if prose:
        lines.append(
            f"  {len(prose)} claims it uses are proven with a step argued in prose "
            "(listed in --json 'rests_on' and in the report)"
        )
    for n in cert.notes:
        lines.append(f"  note: {n}")
    for n in cert.next_steps:
        lines.append(f"  next: {n}")
    if cert.agents:
        lines.append("")
        lines.append(
            f"{'agent':>5} {'mu':>10} {'Thm3 paper':>11} {'Thm3 tight':>11} {'cascade':>10} "
            f"{'validated':>10} {'exact local':>11} {'simulated':>10}"
        )
        for a in cert.agents:
            rt = a.rate
            lines.append(
                f"{a.id:>5} {_g(a.mu):>10} {_g(rt.as_printed):>11} {_g(rt.tightened):>11} "
                f"{_g(rt.cascade):>10} {_g(rt.validated):>10} {_g(rt.exact_local):>11} "
                f"{_g(rt.measured):>10}"
            )
        lines.append(
            "rates of ||x~|| in 1/s: Theorem 3 as printed / tightened, cascade (Proposition), "
            "validated (rigorous, real closed loop), exact local (linearisation), simulated"
        )
    return "\n".join(lines)
