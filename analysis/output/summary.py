"""Summaries of a certificate for the text and Markdown outputs (issue #29 items 12, 13): its
times to converge (certified by the validated route when it applied, else by the cascade
envelopes, which rest on hypothesis H; simulated from the cross-check run), and the per-follower
CSV written beside a report whose tables show only the slowest followers."""

from __future__ import annotations

import csv
import io
from pathlib import Path

VALIDATED_FROM = "validated route (enclosure + exact Lyapunov certificate), unconditional"
CASCADE_TIMES_MAX_FOLLOWERS = 30
CASCADE_FROM = "cascade envelope (Theorem 3 + Proposition), conditional on hypothesis H"


def why_not_validated(cert) -> str:
    """Why the certified times are not the validated route's: not run, or its one-line reason."""
    v = cert.validated
    if v is None:
        return "the validated route was not run (--routes)"
    return f"the validated route did not apply: {v.summary.removeprefix('does not apply: ')}"


def certificate_times(cert):
    """A :class:`bearcert.certificate.times.ConvergenceTimes` for ``cert`` (None without
    followers): certified times from the validated route when it succeeded, else from the
    cascade envelopes of ``cert.rates``; simulated ones from the closed-loop cross-check run."""
    from ..certificate.times import cascade_times, convergence_times, simulated_times

    if not cert.agents:
        return None
    cached = cert.__dict__.get("_times_view")
    if cached is not None:
        return cached
    v = cert.validated
    if v is not None and v.ok:
        certified = {f: dict(vf.time_to_converge) for f, vf in v.followers.items()}
        source = VALIDATED_FROM
    elif len(cert.agents) > CASCADE_TIMES_MAX_FOLLOWERS:
        # the rigorous first-time search costs ~0.5 s per follower: not for a display
        certified = {}
        source = (
            f"none: {why_not_validated(cert)}, and the cascade times (conditional on hypothesis "
            f"H) are not computed here beyond {CASCADE_TIMES_MAX_FOLLOWERS} followers "
            "(`bearcert rates` gives them)"
        )
    else:
        certified = cascade_times(cert.spec, list(cert.rates)) if cert.rates else {}
        source = f"{CASCADE_FROM}; {why_not_validated(cert)}"
    closed = getattr(cert.sim, "closed", None)
    simulated = None if closed is None else simulated_times(closed, cert.agents)
    tf = None if closed is None else float(closed.t[-1])
    times = convergence_times(certified, simulated, [a.id for a in cert.agents], source, tf)
    object.__setattr__(cert, "_times_view", times)  # a frozen dataclass: cache beside it
    return times


def _s(x: float | None, missing: str) -> str:
    return missing if x is None else f"{x:.4g} s"


def formation_time_line(times) -> str:
    """One line: the formation's certified and simulated times to 1% / 0.1% and where from."""
    c = times.formation_certified
    line = f"certified 1%: {_s(c.get('0.01'), '-')}, 0.1%: {_s(c.get('0.001'), '-')}"
    if times.formation_simulated is not None:
        s = times.formation_simulated
        nr = "not reached" if times.tf is None else f"not reached by {times.tf:g} s"
        line += f"; simulated 1%: {_s(s.get('0.01'), nr)}, 0.1%: {_s(s.get('0.001'), nr)}"
    if times.certified_from.startswith("none"):
        return line + f" (certified: {times.certified_from})"
    return line + f" (certified by the {times.certified_from})"


CSV_COLUMNS = (
    "agent", "neighbors", "mu", "rate_thm3_as_printed", "rate_thm3_tightened", "rate_cascade",
    "rate_validated", "rate_exact_local", "rate_simulated", "certified_1pct_s",
    "simulated_1pct_s", "certified_0.1pct_s", "simulated_0.1pct_s",
)  # fmt: skip


def followers_csv(cert) -> str:
    """Every follower's row (rates in 1/s, times in s; empty: none), slowest exact local rate
    first, as CSV text."""
    times = certificate_times(cert)
    by_id = {f.agent: f for f in times.followers} if times is not None else {}
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)

    def g(x) -> str:
        return "" if x is None else f"{x:.6g}"

    for a in sorted(cert.agents, key=lambda a: (a.rate.exact_local or 0.0, a.id)):
        rt = a.rate
        f = by_id.get(a.id)
        c = f.certified if f else {}
        s = (f.simulated or {}) if f else {}
        w.writerow(
            [a.id, " ".join(map(str, a.neighbors)), g(a.mu), g(rt.as_printed), g(rt.tightened),
             g(rt.cascade), g(rt.validated), g(rt.exact_local), g(rt.measured), g(c.get("0.01")),
             g(s.get("0.01")), g(c.get("0.001")), g(s.get("0.001"))]
        )  # fmt: skip
    return buf.getvalue()


def write_followers_csv(cert, path: str | Path) -> Path:
    from .io import write_atomic

    path = Path(path)
    write_atomic(path, followers_csv(cert))
    return path
