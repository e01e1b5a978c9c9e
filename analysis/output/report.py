"""Markdown reports for ``bearcert certify --report`` and ``bearcert report --all``.

Deterministic: the same spec gives the same bytes (no wall-clock time; numbers to 4 significant
digits; figures written beside the report with fixed names and no PNG timestamps).  Every piece
of text that comes from data is escaped (:func:`md`), so ``g_i1*, g_i2*`` or ``||v*||`` render as
written instead of turning into italics.  One function per report section.
"""

from __future__ import annotations

import re
from pathlib import Path

from ..certificate.certify import CERTIFIED, REPLACED, SUPPORTED, Certificate
from ..model.trajectory import MOTIONS
from .io import write_atomic

_MD_SPECIAL = re.compile(r"([\\`*_{}\[\]<>#|!~])")

MERMAID_MAX_AGENTS = 40  # beyond this the graph is a figure only (Mermaid becomes unreadable)
TABLE_MAX_ROWS = 30  # per-follower tables beyond this list the slowest followers first


def md(text: object) -> str:
    """Escape Markdown's special characters in text that comes from data."""
    return _MD_SPECIAL.sub(r"\\\1", str(text))


def _f(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        if x == 0:
            return "0"
        return f"{x:.4g}"
    return str(x)


def _table(head: list[str], rows: list[list]) -> list[str]:
    out = [
        "| " + " | ".join(md(h) for h in head) + " |",
        "| " + " | ".join("---" for _ in head) + " |",
    ]
    out += ["| " + " | ".join(md(_f(c)) for c in r) + " |" for r in rows]
    return out


def _limited(rows: list, key) -> tuple[list, int]:
    """The rows to show (slowest first when there are many) and how many were left out."""
    if len(rows) <= TABLE_MAX_ROWS:
        return rows, 0
    return sorted(rows, key=key)[:TABLE_MAX_ROWS], len(rows) - TABLE_MAX_ROWS


def mermaid(cert: Certificate) -> list[str]:
    lines = ["```mermaid", "graph LR"]
    leader = cert.spec.leader.id
    for a in cert.spec.agents:
        label = f"{a.id} (leader)" if a.id == leader else f"{a.id}"
        lines.append(f'  a{a.id}["{label}"]')
    for a in cert.spec.agents:
        for j in a.neighbors:
            lines.append(f"  a{a.id} -->|senses| a{j}")
    lines.append("```")
    return lines


# ----------------------------------------------------------------------------- sections
def section_verdict(cert: Certificate) -> list[str]:
    badge = cert.verdict.value.replace("_", " ")
    out = [f"# bearcert certificate: {md(cert.spec.name)}", "", f"## Verdict: **{badge}**", ""]
    if cert.reasons:
        out += [f"- {md(r)}" for r in cert.reasons] + [""]
    if cert.verdict == CERTIFIED:
        out += [
            "Every hypothesis of Theorem 2 and of Theorem 3 (as used in Lemmas 2 and 3) holds for "
            "this spec, each by a rigorous method (exact, closed form, validated numerics).",
            "",
        ]
    elif cert.verdict == SUPPORTED:
        out += [
            "No hypothesis fails, but the ones listed above hold only on sampled, finite-horizon "
            "or simulated evidence: the verdict is SUPPORTED, not CERTIFIED.",
            "",
        ]
    claims = [r for r in cert.rests_on if not r.id.startswith("hypothesis:")]
    if claims:
        out += ["Claims of the paper the verdict rests on that are not proven:", ""]
        out += [f"- `{r.id}`: {md(r.status)}, {md(r.evidence)} ({md(r.detail)})" for r in claims]
        out.append("")
    out += [f"- note: {md(n)}" for n in cert.notes]
    if cert.notes:
        out.append("")
    return out


def section_formation(cert: Certificate, figures: list[str]) -> list[str]:
    spec = cert.spec
    out = ["## Formation", "", md(spec.description or "(no description)"), ""]
    s = cert.check.structure
    kind = ", ".join(w for w, f in (("minimal", s.minimal), ("leader-first-follower", s.lff)) if f)
    motion = MOTIONS[spec.motion.kind].describe(spec.motion)
    out += [
        f"- agents: {len(spec.agents)}, leader {spec.leader.id}; structure: "
        f"{'leader-follower' if s.leader_follower else 'NOT leader-follower'}"
        + (f" ({kind})" if kind else ""),
        f"- desired motion: {md(motion)}",
    ]
    if getattr(cert.check, "rigidity_note", None):
        out.append(f"- classical bearing rigidity at t = 0: {md(cert.check.rigidity_note)}")
    if cert.check.rigidity is not None:
        r = cert.check.rigidity
        out.append(
            f"- classical bearing rigidity at t = 0: {'rigid' if r.rigid else 'not bearing rigid'} "
            f"(rank {r.rank}, needs {r.required}); not required, bearing PE replaces it"
        )
    out.append("")
    if len(spec.agents) <= MERMAID_MAX_AGENTS:
        out += mermaid(cert) + [""]
    graph = [f for f in figures if f.endswith("-graph.png")]
    out += [f"![sensing graph]({g})" for g in graph] + ([""] if graph else [])
    return out


def section_hypotheses(cert: Certificate) -> list[str]:
    out = ["## Hypotheses and how each was checked", ""]
    out += _table(
        ["agent", "hypothesis", "status", "evidence", "checked by", "detail", "margin"],
        [
            [
                h.agent if h.agent is not None else "all",
                h.name,
                h.status.value,
                h.evidence.value + (" (check of the tool)" if h.tool_check else ""),
                h.how,
                h.detail,
                h.margin,
            ]
            for h in cert.hypotheses
        ],
    )
    return out + [""]


def section_pe(cert: Certificate) -> list[str]:
    if not cert.rates:
        return []
    rows, left = _limited(list(cert.rates), key=lambda r: r.pe.level.lower)
    out = ["## PE levels and bounds", ""]
    out += _table(
        ["agent", "N_i", "m", "mu", "window T [s]", "method", "Lemma 1", "gamma paper",
         "gamma tight", "c lemma", "c tight", "lambda_Sigma"],
        [
            [
                r.agent, ",".join(map(str, r.pe.neighbors)), r.pe.m, r.pe.level.lower,
                r.pe.level.window, r.pe.level.method, r.pe.lemma1.describe(), r.pe.gamma.paper,
                r.pe.gamma.tight, r.pe.c.lemma, r.pe.c.tight, r.pe.lambda_sigma,
            ]
            for r in rows
        ],
    )  # fmt: skip
    if left:
        out += ["", f"({left} more followers with larger mu in the JSON output)"]
    return out + [""]


def section_rates(cert: Certificate) -> list[str]:
    if not cert.agents:
        return []
    agents, left = _limited(list(cert.agents), key=lambda a: a.rate.exact_local or 0)
    out = ["## Rates of the error norm (1/s)", ""]
    rows = []
    for a in agents:
        rt = a.rate
        best = rt.validated if rt.validated is not None else rt.tightened
        ratio = best / rt.exact_local if best and rt.exact_local and rt.exact_local > 0 else None
        rows.append(
            [a.id, rt.as_printed, a.overshoot_as_printed, rt.tightened, a.tightened_window,
             a.overshoot_tightened, rt.cascade_as_printed, rt.cascade, rt.validated,
             rt.exact_local, rt.measured, ratio]
        )  # fmt: skip
    out += _table(
        ["agent", "Thm 3 as printed", "its overshoot", "Thm 3 tightened", "best window T* [s]",
         "tightened overshoot", "cascade as printed", "cascade tightened", "validated (real loop)",
         "exact local", "simulated (closed loop)", "best certified / exact"],
        rows,
    )  # fmt: skip
    if left:
        out += ["", f"({left} faster followers in the JSON output)"]
    env_rows = [
        [a.id, a.cascade_envelope.constant, a.cascade_envelope.rate,
         a.cascade_envelope.max_simulated_ratio]
        for a in agents
        if a.cascade_envelope
    ]  # fmt: skip
    if env_rows:
        out += [
            "",
            "Cascade envelopes of the coupled loop, `||x~_ij(t)|| <= constant * exp(-rate * t)`, "
            "are conditional: they assume (hypothesis H) that each follower's unforced "
            "transition matrix obeys its Theorem 3 envelope from any initial time, the step the "
            "paper's cascade argument takes without proof. The validated column needs no such "
            "step. The last column below is the largest simulated error over the envelope "
            "(evidence, not proof).",
            "",
        ]
        out += _table(["agent", "constant", "rate", "max simulated / envelope"], env_rows)
    slowest = min(cert.agents, key=lambda a: a.rate.exact_local or 0)
    out += [
        "",
        f"Slowest follower (smallest exact local rate): agent {slowest.id}. The Theorem 3 "
        "envelope of follower i is `||x~_ij(t)|| <= overshoot * ||x~_i(0)|| * exp(-rate * t)` for "
        "the unforced error system; the cascade and validated columns are rates of the real, "
        "coupled loop.",
        "",
    ]
    return out


def section_validated(cert: Certificate) -> list[str]:
    v = cert.validated
    out = ["## Validated convergence certificate", ""]
    if v is None:
        return out + ["Not run (`--routes` without `validated`).", ""]
    if not v.ok:
        return out + [f"Fell back to the Theorem 3 routes: {md(v.summary)}.", ""]
    out += [
        f"The real closed loop, from this spec's initial condition, has every follower inside "
        f"caps proven invariant by t = {v.t_entry:.4g} s (validated enclosure up to each "
        f"follower's entry, the compositional comparison after it); every edge length stays "
        f">= {v.min_distance:.4g} for all t >= 0 (Assumption 3 for all t). Envelopes "
        "`||x~_ij(t)|| <= constant * exp(-rate * t)` hold for all t >= 0:",
        "",
    ]
    rows = []
    for f in sorted(v.followers.values(), key=lambda f: f.rate):
        for e in f.envelopes:
            rows.append([f.id, f"({e.edge[0]},{e.edge[1]})", e.rate, e.constant, e.x0, e.method])
    out += _table(["agent", "edge", "rate [1/s]", "constant", "||x~(0)||", "method"], rows)
    out.append("")
    from ..certificate.validated import STEPS

    out += ["Steps and their evidence:", ""]
    out += [f"- {md(s)}: {md(e)}" for s, e in STEPS]
    return out + [""]


def section_time_to_converge(cert: Certificate, simulated: dict) -> list[str]:
    v = cert.validated
    if not cert.agents:
        return []
    out = [
        "## Time to converge",
        "",
        "Time after which every edge error of the follower stays below 1% / 0.1% of its initial "
        "value: certified (validated route) and simulated (closed loop, the cross-check run). "
        "Slowest follower first.",
        "",
    ]
    rows = []
    for a in cert.agents:
        cert_t = v.followers[a.id].time_to_converge if v is not None and v.ok else {}
        sim_t = simulated.get(a.id, {})
        rows.append(
            [a.id, cert_t.get("0.01"), sim_t.get("0.01"), cert_t.get("0.001"), sim_t.get("0.001")]
        )
    rows.sort(key=lambda r: -(r[3] or r[4] or 0))
    out += _table(
        ["agent", "certified 1% [s]", "simulated 1% [s]", "certified 0.1% [s]",
         "simulated 0.1% [s]"],
        rows,
    )  # fmt: skip
    out += ["", "(- : not certified by the validated route, or not reached within the run)", ""]
    return out


def section_figures(figures: list[str]) -> list[str]:
    shown = [f for f in figures if not f.endswith("-graph.png")]
    if not shown:
        return []
    out = ["## Figures", ""]
    for f in shown:
        out += [f"![{md(f)}]({f})", ""]
    return out


def section_errata() -> list[str]:
    out = ["## Paper formulas replaced by corrected ones", ""]
    out += _table(["proofs check", "paper", "used instead", "why"], [list(x) for x in REPLACED])
    return out + [
        "",
        "See `reports/proofs.md` (`bearcert proofs`) for the proofs and counterexamples.",
        "",
    ]


def simulated_times(cert: Certificate) -> dict[int, dict[str, float | None]]:
    """Per follower, the simulated times to 1% / 0.1% from the closed-loop cross-check run."""
    from ..certificate.times import simulated_times as _simulated_times

    sim = getattr(cert.sim, "closed", None)
    return {} if sim is None else _simulated_times(sim, cert.agents)


def certificate_markdown(cert: Certificate, command: str, figures: list[str]) -> str:
    out = section_verdict(cert)
    out += section_formation(cert, figures)
    out += section_hypotheses(cert)
    out += section_validated(cert)
    out += section_time_to_converge(cert, simulated_times(cert))
    out += section_pe(cert)
    out += section_rates(cert)
    out += section_figures(figures)
    out += section_errata()
    out += ["---", "Reproduce: " + cert.reproduction(command), ""]
    return "\n".join(out)


def write_certificate_report(cert: Certificate, path: str | Path, command: str) -> list[Path]:
    """Write the report and its figures beside it; returns every path written."""
    from .figures import graph_figure, validated_figures, write_figures

    path = Path(path)
    written: list[Path] = [graph_figure(cert.spec, path.parent, path.stem)]
    if cert.sim is not None:
        written += write_figures(cert.sim, path.parent, path.stem)
        written += validated_figures(cert, path.parent, path.stem)
    figures = [p.name for p in written]
    write_atomic(path, certificate_markdown(cert, command, figures))
    return written + [path]


def markdown_to_html(text: str, title: str, folder: Path | None = None) -> str:
    """A self-contained HTML page of a Markdown report (python-markdown, tables extension);
    figures found in ``folder`` are inlined as data URIs."""
    if folder is not None:
        import base64

        def inline(m: re.Match) -> str:
            p = Path(folder) / m.group(2)
            if not p.is_file():
                return m.group(0)
            data = base64.b64encode(p.read_bytes()).decode("ascii")
            return f"![{m.group(1)}](data:image/png;base64,{data})"

        text = re.sub(r"!\[([^\]]*)\]\(([^)]+\.png)\)", inline, text)
    import html

    import markdown

    body = markdown.markdown(text, extensions=["tables", "fenced_code"])
    return (
        "<!DOCTYPE html>\n<html><head><meta charset='utf-8'>"
        f"<title>{html.escape(title)}</title>"
        "<style>body{font-family:sans-serif;max-width:70em;margin:2em auto}"
        "table{border-collapse:collapse}td,th{border:1px solid #ccc;padding:2px 6px}</style>"
        f"</head><body>\n{body}\n</body></html>\n"
    )
