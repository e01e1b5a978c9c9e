"""#28: Lemmas A1 and A2 of the appendix as printed, once their proofs are corrected
(proofs_check/claims/appendix.py): the counterexample re-evaluated with numpy only, and a mutant of
each target formula that must not be proven."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pytest
from bearcert.proofs_check.core import PROVEN, REFUTED, UNDECIDED
from bearcert.proofs_check.runner import load_claims

REGISTRY = load_claims()
Z, I = np.zeros((3, 3)), np.eye(3)


def _pi(y: np.ndarray) -> np.ndarray:
    y = y / np.linalg.norm(y)
    return I - np.outer(y, y)


@pytest.fixture(scope="module")
def a1():
    return REGISTRY["lemmaA1.as_printed"].run()


def test_lemmaA1_as_printed_is_an_erratum_with_a_proven_correction(a1) -> None:
    assert a1.status == REFUTED and a1.correction_status == PROVEN
    assert "inf_t ||x1*(t)|| > 0" in a1.correction


def test_lemmaA1_as_printed_counterexample_numeric(a1) -> None:
    c = {k: float(Fraction(v)) for k, v in a1.counterexample.items()}
    assert c["c1"] * c["c3"] > c["c2"] ** 2 > 0  # the printed hypothesis holds

    def forms(t: float) -> tuple[float, float]:
        x1, x1s = np.array([1.0, 0, 0]), np.array([0, 1.0, 0]) / (1 + t)
        G = np.block([[c["c3"] * _pi(x1), c["c2"] * _pi(x1)], [c["c2"] * _pi(x1), c["c1"] * I]])
        S = np.block([[_pi(x1s), Z], [Z, I]])
        x = np.concatenate([x1 - x1s, np.zeros(3)])  # x2 = x2*
        return x @ G @ x, x @ S @ x

    assert c["x1_star_2"] == 1 / (1 + c["t"]) and c["x1_1"] == 1  # x1*(t) = e2/(1 + t), x1 = e1
    lhs, form = forms(c["t"])
    assert lhs < c["gamma"] * form
    assert (
        abs(lhs - c["lhs_xGammax"]) < 1e-12
        and abs(c["gamma"] * form - c["rhs_gamma_xSigmax"]) < 1e-12
    )
    for gamma in (1e-1, 1e-3, 1e-6):  # whatever gamma > 0 is proposed, a later t breaks it
        lhs, form = forms(10 / np.sqrt(gamma))
        assert lhs < gamma * form


def test_lemmaA1_as_printed_mutant_non_vanishing_x1_star() -> None:
    import sympy as sp
    from bearcert.proofs_check.claims.appendix import a1_printed_counterexample

    assert a1_printed_counterexample().status == REFUTED
    st = a1_printed_counterexample(decay=sp.Integer(1))  # x1* = e2 for all t: gamma = c3 works
    assert st.status == UNDECIDED and st.counterexample is None and "no counterexample" in st.detail


def test_lemmaA2_statement_is_proven_and_its_mutants_are_caught() -> None:
    from bearcert.proofs_check.claims.appendix import a2_necessity_steps, a2_not_needed_steps

    assert REGISTRY["lemmaA2.statement"].run().status == PROVEN
    bad = a2_necessity_steps(sign=-1)  # the claimed value with the wrong sign
    assert bad[0].status == REFUTED and bad[0].counterexample and bad[1].status == UNDECIDED
    bad = a2_not_needed_steps(
        c_value=1
    )  # c = 1 is too small at the paper's gains: W(1) is indefinite
    assert any(s.status == REFUTED and s.counterexample for s in bad)
    assert bad[-1].status == UNDECIDED  # the spectral rule no longer has its premises


def _a2(S: np.ndarray, m: int, c1, c2, c3, c4, c5):
    A = np.block([[Z, -I], [c4 * S, c5 * I]])
    Q = np.block([[c3 * S, c2 * S], [c2 * S, m * c1 * I]])
    return A, Q


def test_lemmaA2_necessity_numeric() -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        c2, c3, c4, c5 = rng.uniform(0.1, 3.0, 4)
        c1 = rng.uniform(0.0, 1.0) * c2**2 / c3  # c1 c3 <= c2^2
        m = int(rng.integers(1, 5))
        S = m * _pi(np.array([0, 0, 1.0]))  # m equal bearings
        A, Q = _a2(S, m, c1, c2, c3, c4, c5)
        for c in (1.0, 1e2, 1e4):
            assert np.linalg.eigvalsh(c * Q - A.T @ A).min() < 0


def test_lemmaA2_printed_hypothesis_not_needed_numeric() -> None:
    kp, kd, m = 3.0, 10.0, 1
    c1, c2, c3, c4, c5 = kd - 1 / (kd * m**2), kp / 2, kp / (kd * m), kp, kd * m
    assert c3 * c5 <= c4**2  # the printed hypothesis fails at the paper's gains
    rng = np.random.default_rng(3)
    for _ in range(20):
        A, Q = _a2(_pi(rng.normal(size=3)), m, c1, c2, c3, c4, c5)
        assert np.linalg.eigvalsh(1000 * Q - A.T @ A).min() > -1e-9


# ---- the typos (proofs_check/typos.py): recorded at their exact place, no verdict changes ----
def _paper_source():
    from pathlib import Path

    from bearcert.proofs_check.typos import PAPER_SOURCE

    root = Path(__file__).resolve().parents[1]
    for base in (root.parent / "shared", root.parent.parent / "shared", Path("/work/shared")):
        p = base / "paper" / PAPER_SOURCE
        if p.is_file():
            return p
    return None


def test_typos_stand_at_their_lines_of_the_paper_source() -> None:
    """Each typo's printed text stands at its line, checked against the paper source where it is
    beside this checkout and always against tests/data/paper_typo_lines.json (those lines copied
    from the source; where both are present they must agree)."""
    import json
    from pathlib import Path

    from bearcert.proofs_check.typos import PAPER_SOURCE, TYPOS

    data = json.loads((Path(__file__).parent / "data" / "paper_typo_lines.json").read_text("utf-8"))
    assert data["source"] == PAPER_SOURCE
    excerpt = {int(k): v for k, v in data["lines"].items()}
    src = _paper_source()
    if src is not None:
        lines = src.read_text(encoding="utf-8").splitlines()
        assert all(lines[n - 1] == text for n, text in excerpt.items())
    for t in TYPOS:
        assert t.line in excerpt, t.id
        assert t.printed in excerpt[t.line], (t.id, t.line)
        assert t.reads not in excerpt[t.line], t.id  # not already the intended reading


def test_typos_change_no_verdict() -> None:
    from bearcert.proofs_check.status import KNOWN
    from bearcert.proofs_check.typos import TYPOS

    ids = {t.id for t in TYPOS}
    assert len(ids) == len(TYPOS) and not ids & set(REGISTRY)  # typos are not claims
    for t in TYPOS:  # the claim that uses the intended reading keeps its recorded status
        assert t.checked_by in REGISTRY and KNOWN[t.checked_by][0] in (PROVEN, UNDECIDED)


def test_report_lists_the_typos() -> None:
    from bearcert.proofs_check.report import proofs_markdown
    from bearcert.proofs_check.typos import TYPOS

    md = proofs_markdown([], "test")
    assert "## Typos" in md and all(t.id in md and str(t.line) in md for t in TYPOS)
