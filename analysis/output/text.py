"""Plain-text output of every command (what the CLI prints on stdout)."""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..certificate.convergence import Convergence, report_calls
from .wording import mu_text, rate_text, sdp_text

TEXT_MAX_ROWS = 20  # per-follower rows printed; past this the slowest (smallest margin) first
TEXT_MAX_REASONS = 10
TEXT_MAX_IDS = 20  # agent ids on one line
NOTE_MAX = 300  # characters of one note (a list of every follower is cut at a word)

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
        ids = [str(a) for a in s.order]
        if len(ids) > TEXT_MAX_IDS:
            ids = ids[: TEXT_MAX_IDS // 2] + ["..."] + ids[-3:]
            tail = f"  ({len(s.order)} agents, leader first; the whole order: --json)"
        else:
            tail = "  (leader first; N_i among earlier agents)"
        lines.append(f"order       {' '.join(ids)}{tail}")
    for p in s.problems:
        lines.append(f"  problem   {p}")
    lines.append("")
    lines.append(
        f"{'agent':>5}  {'N_i':<12} {'m':>2}  {'kd > 1/m':<22} {'kp < 4/m - 4/(kd^2 m^3)':<30}"
    )
    gains = list(res.gains)
    if len(gains) > TEXT_MAX_ROWS:
        gains = sorted(
            gains,
            key=lambda g: (
                min(float(g.kd_condition.margin), float(g.kp_condition.margin)),
                g.agent,
            ),
        )[:TEXT_MAX_ROWS]
        failing = sum(1 for g in res.gains if not (g.kd_condition.holds and g.kp_condition.holds))
        lines.insert(
            len(lines) - 1,
            f"{len(res.gains)} followers, {failing} failing a gain condition; the {TEXT_MAX_ROWS} "
            "with the smallest margin below (every follower: --json)",
        )
    for g in gains:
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
        zero = mu_text(r.level) == "0 (exact)"
        sdp = sdp_text(r.sdp.value if r.sdp else None, zero)
        mu = "0 exact" if zero else f"{r.level.lower:.8g}"
        lines.append(
            f"{r.agent:>5} {r.m:>2} {mu:>12} {r.level.method:<12} {sdp:>12} {r.gamma.paper:>12.4g} "
            f"{r.gamma.tight:>12.4g} {r.c.lemma:>10.4g} {r.c.tight:>10.4g}"
        )
    lines.append("")
    for r in rows:
        # "NOT PE" only when mu = 0 is shown (PELevel.refuted); a level that the lower bound
        # cannot separate from 0 is undecided, not a refutation
        verdict = "PE" if r.level.pe else ("NOT PE" if r.level.refuted else "PE undecided")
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

    all_rows = rows
    if len(rows) > TEXT_MAX_ROWS:
        rows = sorted(rows, key=lambda r: (r.local.rate, r.agent))[:TEXT_MAX_ROWS]
        with_rate = sum(1 for r in all_rows if r.tightened is not None)
        lines.insert(
            2,
            f"{len(all_rows)} followers, {with_rate} with a Theorem 3 rate; the {TEXT_MAX_ROWS} "
            "slowest by exact local rate below (every follower: --json)",
        )
    for r in rows:
        p, t = r.printed, r.tightened
        ratio = t.rate / r.local.rate if t and r.local.rate > 0 else None
        lines.append(
            f"{r.agent:>5} {f(p.rate if p else None):>10} {f(p.overshoot if p else None):>10} {f(t.rate if t else None):>10} "
            f"{f(t.window if t else None):>7} {f(t.overshoot if t else None):>10} {f(r.cascade_printed):>10} "
            f"{f(r.cascade_tightened):>10} {rate_text(r.local.rate):>10} {f(ratio):>11}"
        )
    lines += [
        "",
        "columns: printed / tightened = Theorem 3 rate as printed / tightened, each with its "
        "overshoot; T* = the window of the tightened rate [s]; cascade p / cascade t = the "
        "Proposition's cascade rate from the printed / tightened rates; exact loc = exact local "
        "rate; tight/exact = tightened / exact local",
        "exact local rate: " + ", ".join(sorted({r.local.method for r in all_rows})),
    ]
    missing = [r for r in all_rows if r.printed is None]
    if len(missing) > TEXT_MAX_ROWS:
        lines.append(
            f"{len(missing)} followers have no Theorem 3 rate, e.g. agent {missing[0].agent} "
            "(each one's reason: --json)"
        )
        missing = missing[:1]
    for r in missing:
        if r.printed is None:
            lvl = r.pe.level
            if lvl.refuted:
                why = f"the desired bearings are not PE (mu = 0 over windows of T = {lvl.window:.4g} s)"
            elif lvl.lower <= 0:
                why = (
                    f"the PE level of the desired bearings is not proven positive (lower bound "
                    f"{_g(lvl.lower)}, attained {_g(max(lvl.upper, 0.0))}, windows of T = {lvl.window:.4g} s)"
                )
            else:
                why = f"gamma = {_g(r.pe.gamma.paper)} is not positive"
            lines.append(f"agent {r.agent}: no Theorem 3 rate: {why}")
    if times is not None:
        lines += [""] + times_text(times, TEXT_MAX_ROWS)
    return "\n".join(lines)


def _t(x: float | None, missing: str) -> str:
    return missing if x is None else f"{x:.4g}"


def times_text(t: ConvergenceTimes, max_rows: int | None = None) -> list[str]:
    """The time-to-converge table of ``rates`` / ``simulate`` / ``certify`` (slowest follower
    first; past ``max_rows`` followers only the slowest, and how many were left out)."""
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
    followers = t.followers if max_rows is None else t.followers[:max_rows]
    rows = [(str(f.agent), f.certified, f.simulated) for f in followers]
    rows.append(("formation", t.formation_certified, t.formation_simulated))
    for name, c, s in rows:
        line = f"{name:>9} {_t(c.get('0.01'), '-'):>13} {_t(c.get('0.001'), '-'):>15}"
        if sim and s is not None:
            line += f" {_t(s.get('0.01'), not_reached):>20} {_t(s.get('0.001'), not_reached):>20}"
        lines.append(line)
    if len(followers) < len(t.followers):
        lines.append(f"({len(t.followers) - len(followers)} faster followers left out)")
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
        has_env = r.tightened is not None or r.printed is not None
        env = ("holds" if c.envelope_ok else "VIOLATED") if has_env else "none"
        worst = f(c.worst_ratio) if has_env else "-"
        lines.append(
            f"{c.agent:>5} {env:>9} {worst:>8} {f(c.measured_unforced):>9} "
            f"{f(c.measured_closed):>9} {rate_text(c.exact_local):>9} {f(c.local_agreement):>8} {f(cert):>10} {f(ratio):>10} "
            f"{f(rep.estimator_final.get(c.agent)):>9}"
        )
    lines.append("")
    lines += [
        "columns (rates in 1/s):",
        "  envelope   the tightened and as-printed Theorem 3 envelopes checked at every sample of "
        "the unforced run ('none': no Theorem 3 envelope for this follower)",
        "  max/env    largest simulated unforced error over the envelope (<= 1: holds)",
        "  meas unf   rate fitted to the tail of the unforced run (desired neighbours)",
        "  meas cl    rate fitted to the tail of the real closed loop (the cascade)",
        "  exact loc  exact local rate (linearisation at the desired formation)",
        "  rel diff   |meas unf - exact loc| / exact loc",
        "  certified  Theorem 3 tightened rate;  cert/meas = certified / meas unf",
        "  est. err   final error of the bearing-only position estimator (Theorem 1)",
    ]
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
        lines += [""] + times_text(times, TEXT_MAX_ROWS)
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


def certificate_text(cert) -> str:
    """What ``bearcert certify`` prints: the verdict line, reasons, what it rests on, the time to
    converge and a per-follower table (the slowest first when there are many)."""
    from ..certificate.results import RestsOnKind, RestsOnStatus
    from .summary import certificate_times
    from .wording import claim_line, reason_text, shorten

    lines = [f"{cert.verdict.value}: {cert.spec.name}"]
    for r in cert.reasons[:TEXT_MAX_REASONS]:
        lines.append(f"  - {shorten(reason_text(r), NOTE_MAX)}")
    if len(cert.reasons) > TEXT_MAX_REASONS:
        lines.append(f"  - ... and {len(cert.reasons) - TEXT_MAX_REASONS} more (--json: 'reasons')")
    shown = [
        r
        for r in cert.rests_on
        if r.status is not RestsOnStatus.PROVEN_BY_ARGUMENT and r.kind is RestsOnKind.CLAIM
    ]
    prose = [r for r in cert.rests_on if r.status is RestsOnStatus.PROVEN_BY_ARGUMENT]
    if shown:
        lines.append("  rests on claims that are not proven:")
        lines += [f"    - {claim_line(r, 100)}" for r in shown]
    if prose:
        lines.append(
            f"  {len(prose)} claims it uses are proven with a step argued in prose "
            "(listed in --json 'rests_on' and in the report)"
        )
    for n in cert.notes:
        lines.append(f"  note: {shorten(reason_text(n), NOTE_MAX)}")
    for n in cert.next_steps:
        lines.append(f"  next: {n}")
    if cert.agents:
        agents = list(cert.agents)
        left = 0
        if len(agents) > TEXT_MAX_ROWS:
            left = len(agents) - TEXT_MAX_ROWS
            agents = sorted(agents, key=lambda a: (a.rate.exact_local or 0.0, a.id))
            agents = agents[:TEXT_MAX_ROWS]
        lines.append("")
        if left:
            lines.append(
                f"the {TEXT_MAX_ROWS} slowest of {len(cert.agents)} followers (smallest exact "
                "local rate first); every follower in --json and in the report's CSV"
            )
        lines.append(
            f"{'agent':>5} {'mu':>10} {'Thm3 paper':>11} {'Thm3 tight':>11} {'cascade':>10} "
            f"{'validated':>10} {'exact local':>11} {'simulated':>10}"
        )
        levels = {r.agent: r.pe.level for r in cert.rates}
        for a in agents:
            rt = a.rate
            level = levels.get(a.id)
            mu = "0 exact" if level is not None and mu_text(level) == "0 (exact)" else _g(a.mu)
            lines.append(
                f"{a.id:>5} {mu:>10} {_g(rt.as_printed):>11} {_g(rt.tightened):>11} "
                f"{_g(rt.cascade):>10} {_g(rt.validated):>10} {rate_text(rt.exact_local):>11} "
                f"{_g(rt.measured):>10}"
            )
        lines.append(
            "rates of ||x~|| in 1/s: Theorem 3 as printed / tightened, cascade (Proposition), "
            "validated (rigorous, real closed loop), exact local (linearisation), simulated"
        )
        times = certificate_times(cert)
        if times is not None:
            lines += [""] + times_text(times, TEXT_MAX_ROWS)
    return "\n".join(lines)
