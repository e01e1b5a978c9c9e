"""A :class:`~bearcert.certificate.certify.Certificate` in a notebook (issue #29 item 9): its
one-line summary, its per-follower table (flat rows, one per follower), an HTML view (verdict,
reasons, what it rests on, the table) and a plot of the simulated errors under the certified
envelopes.

Every column says what its number is: ``rate_validated`` (rigorous, the real closed loop),
``rate_tightened`` / ``rate_as_printed`` (Theorem 3 [thm:ES] for the unforced system),
``rate_cascade`` (Proposition, conditional on hypothesis H), ``rate_exact_local`` (the
linearisation), ``rate_simulated`` (tail fit of the cross-check run: simulation evidence); the
``time_*_certified`` columns come from ``time_to_converge.certified_from``.
"""

from __future__ import annotations

import html
from typing import Any

from .htmltable import finite, html_table


def certificate_summary(cert) -> str:
    """``name: VERDICT (exit N), k followers, ...`` -- what ``repr`` shows."""
    parts = [f"{cert.spec.name}: {cert.verdict.value} (exit {cert.exit_code})"]
    parts.append(f"{len(cert.agents)} follower{'s' if len(cert.agents) != 1 else ''}")
    rates = [a.rate.validated for a in cert.agents if a.rate.validated is not None]
    if cert.agents and len(rates) == len(cert.agents):
        parts.append(f"slowest validated rate {min(rates):.4g} 1/s")
    if cert.reasons:
        parts.append(f"{len(cert.reasons)} reason{'s' if len(cert.reasons) != 1 else ''}")
    return ", ".join(parts)


def follower_table(cert) -> list[dict[str, Any]]:
    """One flat row per follower (topological order): ids, PE level, bounds, rates by every
    route, certified and simulated times to 1% / 0.1%."""
    from ..certificate.certtimes import certificate_times

    times = certificate_times(cert)
    by_id = {f.agent: f for f in times.followers} if times is not None else {}
    rows = []
    for a in cert.agents:
        rt = a.rate
        t = by_id.get(a.id)
        cert_t = t.certified if t is not None else {}
        sim_t = (t.simulated or {}) if t is not None else {}
        rows.append(
            {
                "id": a.id,
                "neighbors": ", ".join(map(str, a.neighbors)),
                "m": a.m,
                "mu": finite(a.mu),
                "gamma_tight": finite(a.gamma_tight),
                "c_tight": finite(a.c_tight),
                "rate_validated": rt.validated,
                "rate_tightened": rt.tightened,
                "rate_as_printed": rt.as_printed,
                "rate_cascade": rt.cascade,
                "rate_exact_local": rt.exact_local,
                "rate_simulated": rt.measured,
                "time_1%_certified": cert_t.get("0.01"),
                "time_0.1%_certified": cert_t.get("0.001"),
                "time_1%_simulated": sim_t.get("0.01"),
                "time_0.1%_simulated": sim_t.get("0.001"),
            }
        )
    return rows


def certificate_html(cert) -> str:
    """The verdict, its reasons, the weak steps it rests on, next steps and the table."""
    e = html.escape
    colour = {
        "CERTIFIED": "#1a7f37",
        "SUPPORTED": "#9a6700",
        "NOT_CERTIFIED": "#cf222e",
        "INCONCLUSIVE": "#6e7781",
    }.get(cert.verdict.value, "#000")
    out = [
        f'<div><p><b style="color:{colour}">{e(cert.verdict.value)}</b>: '
        f"{e(cert.spec.name)} (exit {cert.exit_code})</p>"
    ]

    def items(title: str, lines) -> None:
        lines = list(lines)
        if lines:
            out.append(f"<p>{e(title)}</p><ul>" + "".join(f"<li>{e(x)}</li>" for x in lines) + "</ul>")

    items("reasons", cert.reasons)
    weak = [r for r in cert.rests_on if r.status != "proven-by-argument"]
    items("rests on", (f"{r.id}: {r.status} ({r.evidence})" for r in weak))
    items("notes", cert.notes)
    items("next steps", cert.next_steps)
    out.append(html_table(follower_table(cert)))
    out.append("</div>")
    return "".join(out)


def plot_certificate(cert, ax=None):
    """Per follower, the simulated closed-loop error max_j ||x~_ij(t)|| of the cross-check run
    (solid; simulation evidence) and the validated envelope max_j C exp(-r t) (dashed; rigorous,
    drawn only where the validated route succeeded), log scale.  Returns the matplotlib Axes."""
    import matplotlib.pyplot as plt
    import numpy as np

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    closed = getattr(cert.sim, "closed", None)
    if closed is None:
        ax.set_title(f"{cert.spec.name}: no simulation ({cert.verdict.value})")
        return ax
    t = np.asarray(closed.t)
    colours = plt.get_cmap("tab10")
    for k, a in enumerate(cert.agents):
        c = colours(k % 10)
        err = np.max([closed.edge_error(a.id, j) for j in a.neighbors], axis=0)
        ax.semilogy(t, np.maximum(err, 1e-300), color=c, label=f"agent {a.id} simulated")
        v = a.validated
        if v is not None:
            env = np.max([e.constant * np.exp(-e.rate * t) for e in v.envelopes], axis=0)
            ax.semilogy(t, env, "--", color=c, label=f"agent {a.id} validated envelope")
    ax.set_xlabel("t (s)")
    ax.set_ylabel("max_j ||x~_ij(t)|| (m)")
    ax.set_title(f"{cert.spec.name}: {cert.verdict.value}")
    ax.legend(fontsize="small")
    return ax
