"""The paper's formulas that certify replaces by corrected ones (the errata table of the report
and the JSON's ``replaced_formulas``): (claim id, as printed, as used, why)."""

from __future__ import annotations

REPLACED: list[tuple[str, str, str, str]] = [
    (
        "lemma2.gamma2",
        "Lemma 2: gamma_2 = kp(kd - kp kd^2/4 - 1)/(kd(kp + kd - 1)) min alpha^2",
        "gamma = lambda_M min(1, min alpha^2), lambda_M = (c1 c3 - c2^2)/(c1 + c3)",
        "the printed closed form is negative at the paper's own gains",
    ),
    (
        "lemmaA1.gamma",
        "Lemma A1: gamma = lambda_M min alpha^2",
        "gamma = lambda_M min(1, min alpha^2)",
        "fails when alpha > 1",
    ),
    (
        "lemmaA2.hypothesis",
        "Lemma A2: c exists if c3 c5 > c4^2; c >= (l_A/l_Q) m",
        "hypothesis c1 c3 > c2^2 (the gain condition); c = m l_A/l_Q, or the tight c",
        "the stated hypothesis is not the one the proof needs",
    ),
    (
        "lemmaA2.factorisations",
        "Lemma A2: A^T A = H D H",
        "A^T A = K D K, K = blkdiag(sum pi, I) (same bound)",
        "false for m >= 2",
    ),
]
