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
from ..certificate.results import RestsOnKind, RestsOnStatus
from ..model.trajectory import MOTIONS
from .html import markdown_to_html  # noqa: F401  (re-exported for the CLI)
from .io import write_atomic
from .summary import (
    certificate_times,
    formation_time_line,
    why_not_validated,
    write_followers_csv,
)
from .wording import claim_line, mu_text, paper_refs, rate_text, reason_text, shorten

_MD_SPECIAL = re.compile(r"([\\`*_{}\[\]<>#|!~])")

MERMAID_MAX_AGENTS = 40  # beyond this the graph is a figure only (Mermaid becomes unreadable)
TABLE_MAX_ROWS = 30  # per-follower tables beyond this list the slowest followers first
REASONS_MAX = 10  # reasons listed next to the verdict; the tables have every agent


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
    return paper_refs(str(x))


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
NOTE_MAX_CHARS = 400  # a longer note (a list of every follower) is cut; the CSV has the rest


def _note(n: str, csv_name: str | None) -> str:
    if len(n) <= NOTE_MAX_CHARS:
        return n
    where = f"`{csv_name}` beside this report" if csv_name else "the JSON output"
    return shorten(n, NOTE_MAX_CHARS) + f" (cut: {len(n)} characters; per follower in {where})"


def not_proven(cert: Certificate) -> list:
    """Claims the verdict rests on that are not proven: neither ``proven`` nor proven with a step
    argued in prose (those are listed apart, :func:`section_argued`)."""
    return [
        r for r in cert.rests_on
        if r.kind is RestsOnKind.CLAIM
        and r.status not in (RestsOnStatus.PROVEN, RestsOnStatus.PROVEN_BY_ARGUMENT)
    ]  # fmt: skip


def section_verdict(cert: Certificate, csv_name: str | None = None) -> list[str]:
    badge = cert.verdict.value.replace("_", " ")
    out = [f"# bearcert certificate: {md(cert.spec.name)}", "", f"## Verdict: **{badge}**", ""]
    if cert.reasons:
        shown = list(cert.reasons[:REASONS_MAX])
        out += [f"- {md(reason_text(_note(r, csv_name)))}" for r in shown]
        if len(cert.reasons) > len(shown):
            out.append(f"- ... and {len(cert.reasons) - len(shown)} more (see the tables below)")
        out.append("")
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
    times = certificate_times(cert)
    if times is not None and _any_time(times):
        out += [f"- time to converge: {md(formation_time_line(times))}", ""]
    out += [f"- note: {md(reason_text(_note(n, csv_name)))}" for n in cert.notes]
    if cert.notes:
        out.append("")
    return out


def section_not_proven(cert: Certificate) -> list[str]:
    """The claims of the paper the verdict rests on that are not proven (after the formation)."""
    claims = not_proven(cert)
    if not claims:
        return []
    out = ["## Claims the verdict rests on that are not proven", ""]
    out += [f"- {md(claim_line(r, 400))}" for r in claims]
    return out + [""]


def _any_time(times) -> bool:
    sim = times.formation_simulated or {}
    return any(v is not None for v in [*times.formation_certified.values(), *sim.values()])


def section_argued(cert: Certificate) -> list[str]:
    """The claims the verdict uses that are proven with one step argued in prose."""
    rows = [r for r in cert.rests_on if r.status is RestsOnStatus.PROVEN_BY_ARGUMENT]
    if not rows:
        return []
    out = [
        "## Claims proven with a step argued in prose",
        "",
        f"{len(rows)} claim{'s' * (len(rows) != 1)} of the paper that the verdict uses "
        f"{'are' if len(rows) != 1 else 'is'} machine-checked except for the steps argued in prose "
        "(`bearcert proofs` shows each proof):",
        "",
    ]
    out += _table(
        ["claim", "evidence", "the step argued in prose"],
        [[r.id, r.evidence, _argued_step(r.detail)] for r in rows],
    )
    return out + [""]


def _argued_step(detail: str) -> str:
    text = paper_refs(detail)
    key = "by argument: "
    return text[text.index(key) + len(key) :] if key in text else text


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
    head = ["agent", "hypothesis", "status", "evidence", "checked by", "detail", "margin"]

    def ev(h) -> str:
        return h.evidence.value + (" (check of the tool)" if h.tool_check else "")

    def margin(h):
        # a PE level that is exactly 0 (closed form): its margin is 0, not the guard band
        if h.margin is not None and h.detail.startswith("mu = 0:") and abs(h.margin) <= 1e-9:
            return "0 (exact)"
        return h.margin

    followers = {h.agent for h in cert.hypotheses if h.agent is not None}
    if len(followers) <= TABLE_MAX_ROWS:
        rows = [
            [h.agent if h.agent is not None else "all", h.name, h.status.value, ev(h), h.how,
             h.detail, margin(h)]
            for h in cert.hypotheses
        ]  # fmt: skip
        return out + _table(head, rows) + [""]
    # many followers: one row per (hypothesis, status, evidence), the smallest margin's detail
    groups: dict[tuple, list] = {}
    for h in cert.hypotheses:
        groups.setdefault((h.name, h.status.value, ev(h), h.agent is None), []).append(h)
    rows = []
    for (name, status, evidence, _all), hs in groups.items():
        worst = min(hs, key=lambda h: h.margin if h.margin is not None else float("inf"))
        who = "all" if _all else f"{len(hs)} agents"
        detail = (
            worst.detail
            if len(hs) == 1 or _all
            else f"smallest margin: agent {worst.agent}, {worst.detail}"
        )
        rows.append([who, name, status, evidence, worst.how, detail, margin(worst)])
    out += [
        f"{len(followers)} followers: one row per hypothesis and outcome, with the follower of "
        "the smallest margin; every follower's numbers are in the CSV beside this report and in "
        "the JSON output.",
        "",
    ]
    return out + _table(head, rows) + [""]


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
                r.agent, ",".join(map(str, r.pe.neighbors)), r.pe.m, mu_text(r.pe.level),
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
             rate_text(rt.exact_local), rt.measured, ratio]
        )  # fmt: skip
    out += _table(
        ["agent", "Thm 3 as printed", "its overshoot", "Thm 3 tightened", "best window T* [s]",
         "tightened overshoot", "cascade as printed", "cascade tightened", "validated (real loop)",
         "exact local", "simulated (closed loop)", "best certified / exact"],
        rows,
    )  # fmt: skip
    if left:
        out += ["", f"({left} faster followers in the CSV beside this report)"]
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
        f"follower's entry, the compositional comparison after it); no two agents collide: "
        f"the distance between every pair of agents stays >= {v.min_distance:.4g} for all t >= 0 "
        f"(closest: agents {md(str(v.closest_pair))}); occlusions (line of sight): "
        f"{md(v.occlusion())}. Envelopes "
        "`||x~_ij(t)|| <= constant * exp(-rate * t)` hold for all t >= 0:",
        "",
    ]
    rows = []
    for f in sorted(v.followers.values(), key=lambda f: f.rate):
        for e in f.envelopes:
            rows.append([f.id, f"({e.edge[0]},{e.edge[1]})", e.rate, e.constant, e.x0, e.method])
    out += _table(["agent", "edge", "rate [1/s]", "constant", "||x~(0)||", "method"], rows)
    out.append("")
    scale = v.scale_text()
    if scale is not None:
        out += [f"Scale: {md(scale)}.", ""]
    out += ["Steps and their evidence:", ""]
    out += [f"- {md(s)}: {md(e)}" for s, e in v.steps()]
    return out + [""]


def section_time_to_converge(cert: Certificate) -> list[str]:
    times = certificate_times(cert)
    if times is None:
        return []
    validated = bool(getattr(cert.validated, "ok", False))
    if validated:
        source = "by the validated route (unconditional)"
    elif times.certified_from.startswith("none"):
        source = times.certified_from
    else:
        source = (
            "by the cascade envelopes of Theorem 3 + the Proposition, conditional on hypothesis H "
            f"({why_not_validated(cert)})"
        )
    out = [
        "## Time to converge",
        "",
        "Time after which every edge error of the follower stays below 1% / 0.1% of E_i, the "
        "largest initial edge error of the follower and its ancestors (0 s when E_i = 0: the "
        "follower starts on the desired motion). "
        f"Certified: {source}. Simulated: the closed-loop cross-check run (evidence). "
        "Slowest follower first.",
        "",
    ]

    def slowest_first(f) -> tuple:
        # not reached / not certified counts as the slowest; ties broken by the other column
        def neg(x: float | None) -> float:
            return -float("inf") if x is None else -x

        return (neg((f.simulated or {}).get("0.001")), neg(f.certified.get("0.001")), f.agent)

    rows = [
        [f.agent, f.certified.get("0.01"), (f.simulated or {}).get("0.01"),
         f.certified.get("0.001"), (f.simulated or {}).get("0.001")]
        for f in sorted(times.followers, key=slowest_first)
    ]  # fmt: skip
    rows, left = rows[:TABLE_MAX_ROWS], len(rows) - TABLE_MAX_ROWS
    rows.append(
        ["formation", times.formation_certified.get("0.01"),
         (times.formation_simulated or {}).get("0.01"), times.formation_certified.get("0.001"),
         (times.formation_simulated or {}).get("0.001")]
    )  # fmt: skip
    out += _table(
        ["agent", "certified 1% [s]", "simulated 1% [s]", "certified 0.1% [s]",
         "simulated 0.1% [s]"],
        rows,
    )  # fmt: skip
    if left > 0:
        out += ["", f"({left} faster followers in the CSV beside this report)"]
    out += ["", "(- : not certified, or not reached within the run)", ""]
    return out


def section_figures(figures: list[str], cert: Certificate | None = None) -> list[str]:
    from .followerfig import shown_followers

    shown = [f for f in figures if not f.endswith("-graph.png")]
    if not shown:
        return []
    out = ["## Figures", ""]
    if cert is not None and any("-follower-" in f for f in shown):
        agents, words = shown_followers(cert)
        if words:
            ids = ", ".join(str(a.id) for a in agents)
            out += [
                f"Follower figures: agents {ids}, the {len(agents)} slowest of "
                f"{len(cert.agents)} followers by exact local rate (every follower's numbers "
                "are in the CSV beside this report).",
                "",
            ]
    for f in shown:
        out += [f"![{md(f)}]({f})", ""]
    return out


def section_errata() -> list[str]:
    out = ["## Paper formulas replaced by corrected ones", ""]
    out += _table(["proofs check", "paper", "used instead", "why"], [list(x) for x in REPLACED])
    return out + [
        "",
        "Run `bearcert proofs` (or `bearcert proofs --report proofs.md`) for the proofs and the "
        "counterexamples.",
        "",
    ]


def certificate_markdown(
    cert: Certificate, command: str, figures: list[str], csv_name: str | None = None
) -> str:
    """The report: the verdict, then the formation, then the evidence (see the module doc)."""
    out = section_verdict(cert, csv_name)
    out += section_formation(cert, figures)
    out += section_not_proven(cert)
    out += section_hypotheses(cert)
    out += section_validated(cert)
    out += section_time_to_converge(cert)
    out += section_pe(cert)
    out += section_rates(cert)
    out += section_figures(figures, cert)
    out += section_argued(cert)
    out += section_errata()
    out += ["---", "Reproduce: " + cert.reproduction(command), ""]
    return "\n".join(out)


def write_certificate_report(
    cert: Certificate, path: str | Path, command: str, region_line: str | None = None
) -> list[Path]:
    """Write the report and its figures beside it (and ``<stem>-followers.csv`` when the tables
    show only the slowest followers); returns every path written.  ``region_line``: the one-line
    region summary of ``certify --region`` (a section after the verdict)."""
    from .figures import write_figures
    from .followerfig import validated_figures
    from .graphfig import graph_figure

    path = Path(path)
    written: list[Path] = [graph_figure(cert.spec, path.parent, path.stem)]
    if cert.sim is not None:
        written += write_figures(cert.sim, path.parent, path.stem)
        written += validated_figures(cert, path.parent, path.stem)
    csv_name = None
    if len(cert.agents) > TABLE_MAX_ROWS:
        written.append(write_followers_csv(cert, path.parent / f"{path.stem}-followers.csv"))
        csv_name = written[-1].name
    figures = [p.name for p in written if p.suffix == ".png"]
    text = certificate_markdown(cert, command, figures, csv_name)
    if region_line:
        text = _insert_region(text, region_line)
    write_atomic(path, text)
    return written + [path]


def _insert_region(text: str, line: str) -> str:
    """The report with a "Region of initial conditions" section before its second section."""
    sec = f"## Region of initial conditions\n\n{md(line)}\n\n"
    k = text.find("\n## ", text.find("\n## ") + 1)
    return text + "\n" + sec if k < 0 else text[: k + 1] + sec + text[k + 1 :]
