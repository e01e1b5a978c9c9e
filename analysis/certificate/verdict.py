"""Verdict logic of ``bearcert certify`` (Theorem 2 [thm:fullstate] with Theorem 3 [thm:ES]).

A certificate is only as strong as its weakest step (DESIGN.md, "Verdicts"): a failed hypothesis
gives NOT_CERTIFIED, an undecided one INCONCLUSIVE, one that holds on non-rigorous evidence (or an
undecided claim of proofs_check the verdict uses) SUPPORTED, else CERTIFIED.  Reads statuses,
evidence kinds and :class:`~bearcert.certificate.results.RestsOnKind`, never display text.
"""

from __future__ import annotations

from collections.abc import Sequence

from ..status import Status, Verdict
from .results import Hypothesis, RestsOn, RestsOnKind, RestsOnStatus


def weak_hypotheses(hyps: Sequence[Hypothesis]) -> list[Hypothesis]:
    """Hypotheses that hold only on non-rigorous evidence (they cap the verdict at SUPPORTED)."""
    return [h for h in hyps if h.status is Status.HOLDS and not h.rigorous and not h.tool_check]


def decide(hyps: Sequence[Hypothesis]) -> tuple[Verdict, list[str]]:
    """The verdict of the hypotheses alone and its reasons (one short line each)."""
    fails = [h for h in hyps if h.status is Status.FAILS]
    undecided = [h for h in hyps if h.status is Status.UNDECIDED]
    if fails:
        return Verdict.NOT_CERTIFIED, [_reason(h) for h in fails]
    if undecided:
        return Verdict.INCONCLUSIVE, [_reason(h) for h in undecided]
    weak = weak_hypotheses(hyps)
    if weak:
        return Verdict.SUPPORTED, [
            f"{'agent ' + str(h.agent) + ': ' if h.agent is not None else ''}{h.name} holds on "
            f"{h.evidence.value} evidence only ({h.how})"
            for h in weak
        ]
    return Verdict.CERTIFIED, []


def with_open_claims(
    verdict: Verdict, reasons: list[str], rests: Sequence[RestsOn]
) -> tuple[Verdict, list[str]]:
    """A CERTIFIED or SUPPORTED verdict that rests on an undecided claim of proofs_check (e.g.
    hypothesis H, the paper's cascade step) is SUPPORTED, the claims named."""
    open_claims = [
        r for r in rests if r.kind is RestsOnKind.CLAIM and r.status is RestsOnStatus.UNDECIDED
    ]
    if verdict not in (Verdict.CERTIFIED, Verdict.SUPPORTED) or not open_claims:
        return verdict, reasons
    reasons = ([] if verdict is Verdict.CERTIFIED else reasons) + [
        f"rests on the undecided claim {r.id} (see rests_on)" for r in open_claims
    ]
    return Verdict.SUPPORTED, reasons


def _reason(h: Hypothesis) -> str:
    who = f"agent {h.agent}: " if h.agent is not None else ""
    margin = f" (margin {h.margin:.6g})" if h.margin is not None else ""
    detail = h.detail if len(h.detail) <= 240 else h.detail[:237] + "..."
    return f"{who}{h.name} {h.status.value}: {detail}{margin}"
