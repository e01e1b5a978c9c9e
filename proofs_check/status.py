"""What ``certify`` rests on: the status of each claim its verdict depends on (issue #13, item 3).

``certify`` runs no sympy: it reads :data:`KNOWN`, the effective status of every claim as the last
``bearcert proofs`` run computed it (a test recomputes every entry and fails when one is stale).
For an erratum the effective status is its correction's (``analysis/`` uses the corrected form).

Wiring for ``certify`` (the lead's side)::

    from bearcert.proofs_check.status import rests_on, DEPENDS_ON_FOR_CERTIFY
    rests = rests_on(DEPENDS_ON_FOR_CERTIFY)            # list of {id, status, evidence, detail}
    rests = rests_on(DEPENDS_ON_FOR_CERTIFY + DEPENDS_ON_FOR_VALIDATED)   # with the validated route
    # drop "cascade.hypothesis_H" / "thm2.cascade_step" where the validated route replaces the cascade

Every entry that is not ``proven`` is listed (``proven-by-argument``, ``undecided``, ``numeric``):
an empty list only when every claim is fully machine-checked.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from .labels import PROVEN, REFUTED  # not .core: certify reads KNOWN without sympy (issue #27)

if TYPE_CHECKING:
    from .core import Outcome

# claims the Theorem 3 / cascade verdict of ``certify`` depends on (the corrected form where refuted)
DEPENDS_ON_FOR_CERTIFY: list[str] = [
    "proj.identities",
    "remark.similarity_bearings",
    "closedloop.cascade_B",
    "lyapunov.identity",
    "gains.psd",
    "gains.equivalence",
    "lemma1.two_directions",
    "lemma1.pe_direction",
    "pe.rotation_window",
    "pe.rotation_average",
    "lemma2.gamma2",
    "lemma2.alpha_bound",
    "lemmaA1.identity",
    "lemmaA1.factorisation",
    "lemmaA1.lambda_M",
    "lemmaA1.gamma",
    "lemmaA1.multi_neighbor",
    "lemmaA2.factorisations",
    "lemmaA2.hypothesis",
    "lemmaA2.tight_c",
    "thm3.young",
    "thm3.sigma",
    "thm3.rate",
    "thm3.tightened",
    "thm3.conclusion",
    "lemma2.exponential",
    "prop.cascade",
    "prop.cascade_tight",
    "cascade.tie_factor",
    "thm2.cascade_step",
    "cascade.hypothesis_H",
]

# claims the validated route (issue #12) depends on, in addition to the above
DEPENDS_ON_FOR_VALIDATED: list[str] = [
    "rotating.error_equations",
    "rotating.linear_form",
    "rotating.cap_norm",
    "rotating.cap_angle",
    "compositional.comparison",
    "compositional.peak",
    "compositional.invariance",
    "compositional.cap_young",
    "compositional.coupling",
    "validated.scale_equivariance",
]

# claims the validated route depends on in addition where a follower entered by the peak-gain
# test (analysis/model/validated/peakgain.py)
DEPENDS_ON_FOR_PEAK_GAIN: list[str] = [
    "compositional.q_coordinates",
    "compositional.peak_gain_entry",
]

# claims the validated route depends on in addition when the scale varies (issue #25 item 1)
DEPENDS_ON_FOR_VARYING_SCALE: list[str] = [
    "breathing.error_equations",
    "breathing.scale_caps",
]

# the part of DEPENDS_ON_FOR_CERTIFY that the validated route replaces where it succeeds
REPLACED_BY_VALIDATED: list[str] = ["thm2.cascade_step", "cascade.hypothesis_H"]


@dataclass(frozen=True)
class ClaimStatus:
    """Effective status of one claim: ``status`` (closed set of proofs_check.core.STATUSES),
    ``evidence`` (the evidence labels of its steps), ``detail`` (its summary)."""

    id: str
    status: str
    evidence: str
    detail: str

    def __iter__(self):  # (status, evidence, detail) unpacking
        yield self.status
        yield self.evidence
        yield self.detail

    def as_dict(self) -> dict[str, str]:
        return {
            "id": self.id,
            "status": self.status,
            "evidence": self.evidence,
            "detail": self.detail,
        }


def effective(outcome: Outcome) -> tuple[str, str, str]:
    """(status, evidence, detail) of an outcome, taking an erratum's correction."""
    from .core import combine, summary_of

    if outcome.status == REFUTED and outcome.correction:
        steps = [s for s in outcome.steps if s.role == "correction"]
        st = combine(steps)[0]
        det = "corrected form (erratum): " + summary_of(st, steps)
    else:
        steps = [s for s in outcome.steps if s.role == "claim"]
        st = outcome.status
        det = outcome.summary
        if st not in (PROVEN,) and st != "proven-by-argument":
            det = f"{outcome.summary}: {outcome.detail}"
    ev = ", ".join(sorted({s.evidence for s in steps}))
    return st, ev, det


def claim_status(cid: str, *, recompute: bool = False) -> ClaimStatus:
    """The effective status of claim ``cid`` (from :data:`KNOWN`, or recomputed with sympy)."""
    if recompute:
        from .runner import run_checks

        (res,) = run_checks([cid])
        if res.outcome is None:
            return ClaimStatus(cid, "error", "", res.error or "")
        return ClaimStatus(cid, *effective(res.outcome))
    if cid not in KNOWN:
        raise KeyError(f"unknown claim id {cid!r}")
    return ClaimStatus(cid, *KNOWN[cid])


def rests_on(ids: list[str] | None = None) -> list[dict[str, str]]:
    """{id, status, evidence, detail} for every claim in ``ids`` that is not ``proven``."""
    out = []
    for cid in ids if ids is not None else DEPENDS_ON_FOR_CERTIFY:
        cs = claim_status(cid)
        if cs.status != PROVEN:
            out.append(cs.as_dict())
    return out


def known_table(results) -> str:
    """The source of :data:`KNOWN` for a fresh run of every claim (``results``: runner.Result list)."""
    rows = []
    for r in results:
        if r.outcome is None:
            raise ValueError(f"claim {r.check.id} crashed: {r.error}")
        rows.append(f"    {r.check.id!r}: {effective(r.outcome)!r},")
    return "KNOWN: dict[str, tuple[str, str, str]] = {\n" + "\n".join(rows) + "\n}\n"


def regenerate(path: str | None = None) -> None:
    """Rewrite :data:`KNOWN` in this file from a fresh run (``python -m bearcert.proofs_check.status``)."""
    from pathlib import Path

    from .runner import run_checks

    target = Path(path or __file__)
    text = target.read_text(encoding="utf-8")
    head = text.index("\nKNOWN: dict[str, tuple[str, str, str]] = {") + 1  # the assignment, not this text
    tail = text.index("\n}\n", head) + 3
    target.write_text(text[:head] + known_table(run_checks()) + text[tail:], encoding="utf-8")


# generated from a run of every claim by ``python -m bearcert.proofs_check.status`` (regenerate);
# tests/test_proofs.py checks it against a fresh run.
KNOWN: dict[str, tuple[str, str, str]] = {
    'proj.identities': ('proven', 'symbolic identity', 'proven'),
    'lemma1.two_directions': ('proven', 'kernel rule, symbolic identity', 'proven'),
    'lemma1.pe_direction': ('proven', 'kernel rule, symbolic identity', 'proven'),
    'remark.similarity_bearings': ('proven', 'symbolic identity', 'proven'),
    'thm1.estimator_error': ('proven', 'kernel rule, symbolic identity', 'proven'),
    'thm1.convergence': ('proven', 'hypothesis, kernel rule, registered claim, sign inference, symbolic identity', 'proven'),
    'thm1.cascade': ('proven', 'derivative sign, hypothesis, kernel rule, registered claim, sign inference, symbolic identity', 'proven'),
    'closedloop.cascade_B': ('proven', 'kernel rule, symbolic identity', 'proven'),
    'lyapunov.identity': ('proven', 'symbolic identity', 'proven'),
    'gains.psd': ('proven', 'derivative sign, exact arithmetic, kernel rule, symbolic identity', 'proven'),
    'gains.equivalence': ('proven', 'symbolic identity', 'proven'),
    'lemma2.gamma2': ('proven', 'sign inference, symbolic identity', 'corrected form (erratum): proven'),
    'lemma2.alpha_bound': ('proven', 'derivative sign, kernel rule, sign inference, symbolic identity', 'proven'),
    'lemmaA1.identity': ('proven', 'symbolic identity', 'proven'),
    'lemmaA1.factorisation': ('proven', 'symbolic identity', 'proven'),
    'lemmaA1.lambda_M': ('proven', 'principal minors, sign inference, symbolic identity', 'proven'),
    'lemmaA1.gamma': ('proven', 'symbolic identity', 'corrected form (erratum): proven'),
    'lemmaA1.multi_neighbor': ('proven', 'exact LDL^T, kernel rule, sign inference, symbolic identity', 'proven'),
    'lemmaA1.statement': ('proven', 'sign inference, symbolic identity', 'proven'),
    'lemmaA2.factorisations': ('proven', 'principal minors, symbolic identity', 'corrected form (erratum): proven'),
    'lemmaA2.hypothesis': ('proven', 'Bernstein coefficients, kernel rule, principal minors, symbolic identity', 'corrected form (erratum): proven'),
    'lemmaA2.tight_c': ('proven', 'derivative sign, kernel rule, principal minors, symbolic identity', 'proven'),
    'lemmaA1.as_printed': ('proven', 'hypothesis, registered claim, sign inference, symbolic identity', 'corrected form (erratum): proven'),
    'lemmaA2.statement': ('proven', 'exact LDL^T, exact arithmetic, kernel rule, registered claim, sign inference, symbolic identity', 'proven'),
    'thm3.young': ('proven', 'symbolic identity', 'proven'),
    'thm3.sigma': ('proven', 'hypothesis, kernel rule, sign inference, symbolic identity', 'proven'),
    'thm3.rate': ('proven', 'derivative sign, hypothesis, kernel rule, symbolic identity', 'proven'),
    'thm3.tightened': ('proven', 'hypothesis, kernel rule, sign inference, symbolic identity', 'proven'),
    'thm3.numeric_sanity': ('numeric', 'numeric', 'numeric (supremum over all initial states and all t, in floating point): sup_(x(0), t) L(t+T)/L(t) = 0.11836 < 1 for the linearised system (rotating frame, exact formula evaluated in floating point)'),
    'thm3.lambda_sigma': ('proven', 'kernel rule, symbolic identity', 'proven'),
    'pe.rotation_window': ('proven', 'kernel rule, symbolic identity', 'proven'),
    'pe.rotation_average': ('proven', 'kernel rule, symbolic identity', 'proven'),
    'remark.static_not_pe': ('proven', 'symbolic identity', 'proven'),
    'prop.cascade': ('proven', 'exact arithmetic, symbolic identity', 'proven'),
    'prop.cascade_tight': ('proven', 'derivative sign, hypothesis, kernel rule, symbolic identity', 'proven'),
    'cascade.tie_factor': ('proven', 'sign inference, symbolic identity', 'proven'),
    'cascade.hypothesis_H': ('undecided', 'open', "undecided (hypothesis H): undecided: H: for every follower i, the transition matrix Phi_i(t, s) of the unforced error system x' = -A_i(g_i(t)) x along the ACTUAL bearings g_i(t) obeys ||Phi_i(t, s)|| <= K_i exp(-b_i (t - s)) for all t >= s >= 0, uniformly in s. Theorem 3 gives such a bound from s = 0 with constants that depend on the initial error through gamma (alpha), and g_i(t) depends on the upstream errors, so neither the uniformity in s nor K_i is established in general; the paper's Lemma 3 / Theorem 2 (via Khalil Thm 4.9) take this step without proof"),
    'thm2.cascade_step': ('undecided', 'derivative sign, kernel rule, open, symbolic identity', 'undecided (uniform envelope of the unforced system (hypothesis H)): every step but hypothesis H is machine-checked; the claim rests on H (undecided)'),
    'section5.gains': ('proven', 'exact arithmetic', 'proven'),
    'section5.not_bearing_rigid': ('proven', 'interval arithmetic', 'proven'),
    'section5.rate_order': ('numeric', 'exact arithmetic, numeric', "numeric (local rates of the followers' rotating-frame blocks (floating point)): the ordering holds weakly for the exponential rates (min over nested sets) and strictly for the bounds; b_2 = b_3 = 0.154775 (bearings in the rotation plane), b_4 = 0.0456114"),
    'section5.relaxed_rigid': ('proven', 'exact LDL^T, exact arithmetic, interval arithmetic', 'proven'),
    'rotating.error_equations': ('proven', 'symbolic identity', 'proven'),
    'rotating.linear_form': ('proven', 'symbolic identity', 'proven'),
    'rotating.cap_norm': ('proven', 'kernel rule, symbolic identity', 'proven'),
    'rotating.cap_angle': ('proven', 'derivative sign, sign inference, symbolic identity', 'proven'),
    'validated.integral_bound': ('proven', 'kernel rule, symbolic identity', 'proven'),
    'validated.resonant_bound': ('proven', 'sign inference, symbolic identity', 'proven'),
    'validated.first_exit': ('proven-by-argument', 'argument, kernel rule, symbolic identity', 'proven, 1 step by argument: first-exit-time argument'),
    'validated.scale_equivariance': ('proven', 'symbolic identity', 'proven'),
    'compositional.comparison': ('proven', 'kernel rule, sign inference, symbolic identity', 'proven'),
    'compositional.peak': ('proven', 'kernel rule, sign inference, symbolic identity', 'proven'),
    'compositional.invariance': ('proven-by-argument', 'argument', 'proven, 2 steps by argument: first-exit-time argument, one follower; induction along the topological order and global existence'),
    'compositional.cap_young': ('proven', 'sign inference, symbolic identity', 'proven'),
    'compositional.coupling': ('proven', 'sign inference, symbolic identity', 'proven'),
    'compositional.q_coordinates': ('proven', 'symbolic identity', 'proven'),
    'compositional.peak_gain_entry': ('proven-by-argument', 'argument', 'proven, 2 steps by argument: variation of constants and the weighted convolution bound; first exit time'),
    'breathing.error_equations': ('proven', 'symbolic identity', 'proven'),
    'breathing.scale_caps': ('proven', 'sign inference, symbolic identity', 'proven'),
    'thm3.conclusion': ('proven', 'registered claim, sign inference, symbolic identity', 'proven'),
    'lemma2.exponential': ('proven', 'registered claim, sign inference, symbolic identity', 'proven'),
    'corollary.relaxed_rigid': ('proven', 'registered claim, sign inference', 'proven'),
}


if __name__ == "__main__":
    regenerate()
