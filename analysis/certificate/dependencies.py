"""What a certificate rests on (``rests_on`` in the JSON): every hypothesis that is not proven and
every claim of proofs_check the verdict uses that is not fully machine-checked."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

from ..status import Evidence, Status, Verdict
from .results import Hypothesis, RestsOn, RestsOnKind, RestsOnStatus

if TYPE_CHECKING:
    from .validated import ValidatedCertificate


def rests_on(
    hyps: Sequence[Hypothesis], validated: ValidatedCertificate | None
) -> tuple[RestsOn, ...]:
    """Every claim or check the verdict depends on that is not proven."""
    out = [
        RestsOn(
            RestsOnKind.HYPOTHESIS,
            h.name,
            RestsOnStatus(h.status.value),
            h.evidence.value,
            h.how,
            h.agent,
        )
        for h in hyps
        if not h.tool_check and (h.status is not Status.HOLDS or not h.rigorous)
    ]
    out += _undecided_claims(validated)
    return tuple(out)


def _undecided_claims(validated: ValidatedCertificate | None) -> list[RestsOn]:
    """Claims of proofs_check the verdict uses that are not fully machine-checked: steps argued
    in prose, numeric checks, and undecided claims such as hypothesis H (the paper's cascade
    step), which the validated route replaces where it succeeds."""
    from ..proofs_check.status import (
        DEPENDS_ON_FOR_CERTIFY,
        DEPENDS_ON_FOR_PEAK_GAIN,
        DEPENDS_ON_FOR_VALIDATED,
        DEPENDS_ON_FOR_VARYING_SCALE,
        REPLACED_BY_VALIDATED,
    )
    from ..proofs_check.status import rests_on as claim_rests_on

    ids = list(DEPENDS_ON_FOR_CERTIFY)
    if validated is not None and validated.ok:
        ids = [c for c in ids if c not in REPLACED_BY_VALIDATED] + list(DEPENDS_ON_FOR_VALIDATED)
        if validated.varying_scale:
            ids += DEPENDS_ON_FOR_VARYING_SCALE
        if validated.peak_gain:
            ids += DEPENDS_ON_FOR_PEAK_GAIN
    return [
        RestsOn(RestsOnKind.CLAIM, r["id"], RestsOnStatus(r["status"]), r["evidence"], r["detail"])
        for r in claim_rests_on(ids)
    ]


def rests_for(verdict: Verdict, rests: Sequence[RestsOn]) -> tuple[RestsOn, ...]:
    """What a verdict rests on (issue #29 item 10): a NOT_CERTIFIED verdict rests only on the
    failing hypotheses themselves (those that fail on non-rigorous evidence, e.g. a simulated
    collision), not on what a certificate would have rested on."""
    if verdict is Verdict.NOT_CERTIFIED:
        return tuple(
            r for r in rests
            if r.kind is RestsOnKind.HYPOTHESIS and r.status is RestsOnStatus.FAILS
            and not Evidence(r.evidence).rigorous
        )  # fmt: skip
    return tuple(rests)
