"""Markdown reports for ``bearcert certify --report`` and ``bearcert report --all``.

Deterministic: the same spec gives the same bytes (no wall-clock time; numbers to 4 significant
digits; figures written beside the report with fixed names and no PNG timestamps).
"""

from __future__ import annotations

from pathlib import Path

from ..certificate.certify import CERTIFIED, REPLACED, SUPPORTED, Certificate
from .io import write_atomic


def _f(x) -> str:
    if x is None:
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.4g}"
    return str(x)


def _table(head: list[str], rows: list[list]) -> list[str]:
    out = ["| " + " | ".join(head) + " |", "| " + " | ".join("---" for _ in head) + " |"]
    out += ["| " + " | ".join(_f(c).replace("|", "\\|") for c in r) + " |" for r in rows]
    return out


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


def certificate_markdown(cert: Certificate, command: str, figures: list[str]) -> str:
    spec = cert.spec
    badge = cert.verdict.value.replace("_", " ")
    out = [f"# bearcert certificate: {spec.name}", "", f"## Verdict: **{badge}**", ""]
    if cert.reasons:
        out += [f"- {r}" for r in cert.reasons] + [""]
    if cert.verdict == CERTIFIED:
        out.append(
            "Every hypothesis of Theorem 2 and of Theorem 3 (as used in Lemmas 2 and 3) holds for "
            "this spec, each by a rigorous method (exact, closed form, validated numerics)."
        )
        out.append("")
    elif cert.verdict == SUPPORTED:
        out.append(
            "No hypothesis fails, but the ones listed above hold only on sampled, finite-horizon "
            "or simulated evidence: the verdict is SUPPORTED, not CERTIFIED."
        )
        out.append("")
    if cert.rests_on:
        out += ["What the verdict rests on that is not proven:", ""]
        out += [f"- `{r.id}`: {r.status}, {r.evidence} ({r.detail})" for r in cert.rests_on]
        out.append("")
    out += [f"- note: {n}" for n in cert.notes]
    out += ["## Formation", "", spec.description or "(no description)", ""]
    s = cert.check.structure
    kind = ", ".join(w for w, f in (("minimal", s.minimal), ("leader-first-follower", s.lff)) if f)
    m = spec.motion
    motion = (
        f"similarity: rotation about {list(round(x, 4) for x in m.axis)} at {m.rate:g} rad/s, scale {m.scale.kind}, "
        f"translation {m.translation.kind}"
        if m.kind == "similarity"
        else f"expression trajectories, {'period ' + _f(m.period) if m.period else 'horizon ' + _f(m.horizon)} s"
    )
    out += [
        f"- agents: {len(spec.agents)}, leader {spec.leader.id}; structure: "
        f"{'leader-follower' if s.leader_follower else 'NOT leader-follower'}"
        + (f" ({kind})" if kind else ""),
        f"- desired motion: {motion}",
    ]
    if cert.check.rigidity is not None:
        r = cert.check.rigidity
        out.append(
            f"- classical bearing rigidity at t = 0: {'rigid' if r.rigid else 'not bearing rigid'} "
            f"(rank {r.rank}, needs {r.required}); not required, bearing PE replaces it"
        )
    out += [""] + mermaid(cert) + [""]
    out += ["## Hypotheses", ""]
    out += _table(
        ["agent", "hypothesis", "status", "evidence", "checked by", "detail", "margin"],
        [
            [
                h.agent if h.agent is not None else "all",
                h.name,
                h.status.value,
                h.evidence.value,
                h.how,
                h.detail,
                h.margin,
            ]
            for h in cert.hypotheses
        ],
    )
    if cert.rates:
        out += ["", "## PE levels and bounds", ""]
        out += _table(
            [
                "agent",
                "N_i",
                "m",
                "mu",
                "window T [s]",
                "method",
                "Lemma 1",
                "gamma paper",
                "gamma tight",
                "c lemma",
                "c tight",
                "lambda_Sigma",
            ],
            [
                [
                    r.agent,
                    ",".join(map(str, r.pe.neighbors)),
                    r.pe.m,
                    r.pe.level.lower,
                    r.pe.level.window,
                    r.pe.level.method,
                    r.pe.lemma1.describe(),
                    r.pe.gamma.paper,
                    r.pe.gamma.tight,
                    r.pe.c.lemma,
                    r.pe.c.tight,
                    r.pe.lambda_sigma,
                ]
                for r in cert.rates
            ],
        )
        out += ["", "## Rates (of the error norm, 1/s)", ""]
        rows = []
        for a in cert.agents:
            rt = a.rate
            ratio = (
                rt.tightened / rt.exact_local
                if rt.tightened and rt.exact_local and rt.exact_local > 0
                else None
            )
            rows.append(
                [
                    a.id,
                    rt.as_printed,
                    a.overshoot_as_printed,
                    rt.tightened,
                    a.tightened_window,
                    a.overshoot_tightened,
                    rt.cascade_as_printed,
                    rt.cascade,
                    rt.exact_local,
                    rt.measured,
                    ratio,
                ]
            )
        out += _table(
            [
                "agent",
                "Thm 3 as printed",
                "overshoot",
                "Thm 3 tightened",
                "T* [s]",
                "overshoot",
                "cascade as printed",
                "cascade tightened",
                "exact local",
                "measured (closed loop)",
                "tightened / exact",
            ],
            rows,
        )
        env_rows = [
            [
                a.id,
                a.cascade_envelope.constant,
                a.cascade_envelope.rate,
                a.cascade_envelope.max_simulated_ratio,
            ]
            for a in cert.agents
            if a.cascade_envelope
        ]
        if env_rows:
            out += [
                "",
                "Cascade envelopes of the coupled loop, ||x~_ij(t)|| <= constant * exp(-rate * t), are "
                "*conditional*: they assume (hypothesis H) that each follower's unforced transition matrix obeys its "
                "Theorem 3 envelope from any initial time, the step the paper's cascade argument takes without proof. "
                "The last column is the largest simulated error over the envelope (evidence, not proof).",
                "",
            ]
            out += _table(["agent", "constant", "rate", "max simulated / envelope"], env_rows)
        slowest = min(cert.agents, key=lambda a: a.rate.exact_local or 0)
        out += [
            "",
            f"Slowest follower (smallest exact local rate): agent {slowest.id}. The certified envelope of follower i is "
            "||x~_ij(t)|| <= overshoot * ||x~_i(0)|| * exp(-rate * t) for the unforced error system; the cascade "
            "column is the rate of the real, coupled loop (Proposition).",
        ]
    if figures:
        out += ["", "## Figures", ""]
        for f in figures:
            out += [f"![{f}]({f})", ""]
    out += ["", "## Paper formulas replaced by corrected ones", ""]
    out += _table(["proofs check", "paper", "used instead", "why"], [list(x) for x in REPLACED])
    out += [
        "",
        "See `reports/proofs.md` (`bearcert proofs`) for the proofs and counterexamples.",
        "",
        "---",
        "Reproduce: " + cert.reproduction(command),
        "",
    ]
    return "\n".join(out)


def write_certificate_report(cert: Certificate, path: str | Path, command: str) -> list[Path]:
    path = Path(path)
    figures: list[str] = []
    written: list[Path] = []
    if cert.sim is not None:
        from .figures import write_figures

        written = write_figures(cert.sim, path.parent, path.stem)
        figures = [p.name for p in written]
    write_atomic(path, certificate_markdown(cert, command, figures))
    return written + [path]
