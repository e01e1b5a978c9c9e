"""Typos of the paper: misprints that change no result and no verdict (issue #28).

An erratum is a claim of the paper that a registered check refutes (``bearcert proofs``: status
``refuted``, with a counterexample and a checked correction; ``analysis/`` uses the correction).  A
typo is a misprint whose intended reading is the one every check already uses: it is recorded here,
with its exact place in the paper source, and it changes no claim's status.  The report
(``bearcert proofs --report``) lists them after the errata; tests/test_proofs_appendix.py checks
that each printed text stands at its line of the paper source when the source is at hand.
"""

from __future__ import annotations

from dataclasses import dataclass

PAPER_SOURCE = "tang-cunha-hamel-silvestre-bearing-leader-follower.tex"


@dataclass(frozen=True)
class Typo:
    id: str
    paper_ref: str  # theorem / lemma and equation label
    line: int  # 1-based line of PAPER_SOURCE
    printed: str  # the misprint, verbatim from the source
    reads: str  # what it should read
    why: str
    checked_by: str  # the registered claim that uses the intended reading


TYPOS: tuple[Typo, ...] = (
    Typo(
        "typo.thm2_induction_range",
        "Theorem 2 [thm:fullstate], proof, the induction hypothesis (before eq. [eq:states_i_re])",
        309,
        r"$\forall 4\le k \le i-1$",
        r"$\forall 2\le k \le i-1$",
        "the base cases are i = 2 and i = 3 (Lemmas 2 and 3), and eq. [eq:states_i_re] sums over 2 <= k <= i-1; "
        "with 4 <= k the hypothesis would omit agents 2 and 3",
        "thm2.cascade_step",
    ),
    Typo(
        "typo.lemmaA1_stray_alpha_i",
        "Lemma A1 [lem:Matirx PE], proof, the (1,2) block of Gamma'",
        367,
        r"-\alpha_i c_2 [y_1^*]_\times[y_1]_\times",
        r"-\alpha c_2 [y_1^*]_\times[y_1]_\times",
        "the Lemma has one alpha = ||x1*||/||x1|| (no agent index); the (2,1) block on the next line reads "
        "-alpha c_2 [y_1]_x [y_1^*]_x, and Gamma' is symmetric only with the same alpha in both",
        "lemmaA1.identity",
    ),
    Typo(
        "typo.lemmaA1_missing_transposes",
        "Lemma A1 [lem:Matirx PE], proof, first sentence",
        364,
        r"$\tilde{x}\Gamma\tilde{x}=\tilde{x}\Gamma^{'}\tilde{x}$",
        r"$\tilde{x}^\top\Gamma\tilde{x}=\tilde{x}^\top\Gamma^{'}\tilde{x}$",
        "quadratic forms of the 6-vector x~ (as in the Lemma's statement and the proof's last sentence); without the "
        "transposes the products are undefined",
        "lemmaA1.identity",
    ),
)


def typos_markdown() -> list[str]:
    """The report's section on typos (Markdown lines)."""
    out = [
        "",
        "## Typos (no result and no verdict changes)",
        "",
        f"Misprints in `{PAPER_SOURCE}` whose intended reading is the one the checks use.",
        "",
        "| typo | where | line | printed | reads | why | checked by |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for t in TYPOS:
        cells = (
            t.id,
            t.paper_ref,
            str(t.line),
            f"`{t.printed}`",
            f"`{t.reads}`",
            t.why,
            f"`{t.checked_by}`",
        )
        out.append("| " + " | ".join(c.replace("|", "\\|") for c in cells) + " |")
    return out


def typos_text() -> list[str]:
    """The text output's lines on typos."""
    return [
        f"TYPO {t.id} ({PAPER_SOURCE}:{t.line}): {t.printed} should read {t.reads}" for t in TYPOS
    ]
