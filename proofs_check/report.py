"""``bearcert proofs``: text, JSON and the Markdown report (errata first, then every claim's steps)."""

from __future__ import annotations

from .registry import Result
from .typos import typos_markdown, typos_text

SCHEMA_VERSION = 2  # 2: an object with the claims and, per claim, its steps and summary (issue #13)
ORDER = {
    "refuted": 0,
    "error": 1,
    "undecided": 2,
    "numeric": 3,
    "proven-by-argument": 4,
    "proven": 5,
}


def _version() -> str:
    from .. import __version__

    return __version__


def proofs_json(results: list[Result]) -> dict:
    """{"schema_version", "bearcert_version", "kind", "counts", "claims": [...]}; every claim with
    its steps (schema: ``bearcert schema --output proofs``)."""
    claims = []
    for r in results:
        d = r.as_dict()
        d.pop("seconds")  # keep JSON deterministic; timings belong to bench/
        claims.append(d)
    return {
        "schema_version": SCHEMA_VERSION,
        "bearcert_version": _version(),
        "kind": "proofs",
        "counts": _counts(results),
        "claims": claims,
    }


def _counts(results: list[Result]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for r in results:
        st = r.as_dict()["status"]
        counts[st] = counts.get(st, 0) + 1
    return dict(sorted(counts.items(), key=lambda kv: ORDER[kv[0]]))


def proofs_text(results: list[Result]) -> str:
    lines = [f"{'check':<28} {'status':<19} paper"]
    for r in results:
        d = r.as_dict()
        lines.append(f"{d['id']:<28} {d['status']:<19} {d['paper_ref']}")
        if d["status"] != "proven":
            lines.append(f"{'':<28} {d['summary']}")
    lines.append("")
    lines.append(", ".join(f"{n} {k}" for k, n in _counts(results).items()))
    for r in results:
        d = r.as_dict()
        if d["status"] == "refuted":
            lines.append(f"\nERRATUM {d['id']}: {d['detail']}")
            if d.get("correction"):
                lines.append(f"  corrected ({d.get('correction_status')}): {d['correction']}")
    if not only_some(results):
        lines += ["", *typos_text()]
    return "\n".join(lines)


def only_some(results: list[Result]) -> bool:
    """True when ``results`` is a selection (``--only``): the typos are listed with the full run."""
    from .registry import REGISTRY

    return {r.check.id for r in results} != set(REGISTRY)


def _md(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def proofs_markdown(results: list[Result], version: str) -> str:
    rows = sorted(results, key=lambda r: (ORDER[r.as_dict()["status"]], r.check.id))
    out = [
        "# bearcert proofs: every claim of the paper, machine-checked",
        "",
        "Tang, Cunha, Hamel, Silvestre, *Formation control of a leader-follower structure in three "
        "dimensional space using bearing measurements*.",
        "",
        "Outcomes: " + ", ".join(f"**{n} {k}**" for k, n in _counts(results).items()) + ".",
        "",
        "Every claim lists its steps, each with its own status and evidence. `proven`: every step machine-checked "
        "(identities reduced modulo y^T y = 1 with a Groebner basis, PSD by exact LDL^T or principal minors, "
        "positivity by exact real-root isolation or Bernstein coefficients, monotonicity by the sign of an exact "
        "derivative); `proven-by-argument`: every machine-checkable step is proven and the named steps are written "
        "arguments; `refuted`: an erratum with a counterexample evaluated in the run and, where derived, the "
        "corrected statement, itself checked; `undecided`: not decided (e.g. hypothesis H); `numeric`: floating-point "
        "evidence only.",
        "",
        "| check | status | paper |",
        "| --- | --- | --- |",
    ]
    for r in rows:
        d = r.as_dict()
        out.append(
            f"| [`{d['id']}`](#{d['id'].replace('.', '')}) | {_md(d['summary'])} | {_md(d['paper_ref'])} |"
        )
    errata = [r for r in rows if r.as_dict()["status"] == "refuted"]
    if errata:
        out += ["", "## Errata (paper formulas replaced in `analysis/`)", ""]
        for r in errata:
            d = r.as_dict()
            out.append(
                f"- **{d['id']}** ({d['paper_ref']}): {d['statement']}. Replaced by: "
                f"{d.get('correction') or 'no correction derived'} (correction {d.get('correction_status')})"
            )
    out += typos_markdown()
    for r in rows:
        d = r.as_dict()
        out += [
            "",
            f"## {d['id']}",
            "",
            f"- **paper**: {d['paper_ref']}",
            f"- **claim**: {d['statement']}",
            f"- **formula**: `{d['formula']}`",
            f"- **method**: {d['method']}",
            f"- **assumptions**: {d['assumptions'] or 'none'}",
            f"- **status**: **{d['summary']}**",
            f"- **detail**: {d['detail']}",
        ]
        if "counterexample" in d:
            cex = ", ".join(
                f"{k} = {v:.6g}" if isinstance(v, float) else f"{k} = {v}"
                for k, v in d["counterexample"].items()
            )
            out.append(f"- **counterexample**: {cex}")
        if d.get("correction"):
            out.append(f"- **correction** ({d.get('correction_status')}): {d['correction']}")
        if d.get("steps"):
            out += [
                "",
                "| step | role | status | evidence | detail |",
                "| --- | --- | --- | --- | --- |",
            ]
            for st in d["steps"]:
                out.append(
                    f"| {_md(st['name'])} | {st.get('role', 'claim')} | {st['status']} | {st['evidence']} | "
                    f"{_md(st['detail'])} |"
                )
    out += [
        "",
        "---",
        f"Generated by `bearcert proofs --report reports/proofs.md` (bearcert {version}).",
        "",
    ]
    return "\n".join(out)
