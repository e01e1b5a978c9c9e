"""Display wording shared by the text, Markdown and HTML outputs (issue #29 items 6, 14, 15):
the paper's LaTeX labels as the reader finds them in the paper, exact zeros shown as exact, and
the ``rests_on`` lines (status once, shortened at a word boundary)."""

from __future__ import annotations

import re
import textwrap

from ..model.pe import PEMethod

# The paper's numbered equations (main text, numbered in order: equation environments without
# \nonumber; the align environments are unnumbered), and its theorem-like environments, by label.
_EQUATIONS = {
    "eq:pe": "(1)", "eq:eij": "(2)", "eq:gij": "(3)", "eq:observer": "(4)", "eq:dot_p2": "(5)",
    "eq:dot_p3": "(6)", "eq:dot_pi": "(7)", "eq:double integrator": "(8)",
    "eq:states_f": "(9)", "eq:ui": "(10)", "eq:Ai_Pi": "(11)", "eq:Qi_Sigmai": "(12)",
    "eq:dotx_1": "(13)", "eq:dotL1": "(15)", "eq:dotL1le": "(16)", "eq:3states_12": "(17)",
    "eq:3states_12_unforce": "(18)", "eq:states_i_re": "(19)",
}  # fmt: skip
# equations of the appendix: their printed number depends on the journal's appendix style, so
# they are named by where they stand
_APPENDIX = {
    "dot x": "Theorem 3 (appendix)",
    "eq:intL21": "the proof of Theorem 3 (appendix)",
    "int_x21": "the proof of Theorem 3 (appendix)",
    "eq:intL": "the proof of Theorem 3 (appendix)",
}
_NAMED = {
    "thm:shape": "Theorem 1", "thm:fullstate": "Theorem 2", "thm:ES": "Theorem 3",
    "lem:2agent": "Lemma 2", "lem:3agent": "Lemma 3", "prop:rate": "the Proposition (appendix)",
    "lem:Matirx PE": "Lemma A1", "lem:c": "Lemma A2", "def:pe": "Definition 1",
}  # fmt: skip
_LABEL = re.compile(r"\\?\[((?:eq|thm|lem|prop|def|sec|ass|fig):[^\]\\]+|dot x|int_x21)\\?\]")
_EQ_BEFORE = re.compile(r"eqs?\. $")


def paper_refs(text: str) -> str:
    """Replace the paper's LaTeX labels (``[eq:ui]``, ``(eq. [eq:intL])``, ``Theorem 1
    [thm:shape]``) by what a reader of the paper finds: ``eq. (10)``, ``(in the proof of Theorem 3
    (appendix))``, ``Theorem 1``."""
    out: list[str] = []
    pos = 0
    in_list = False  # inside "eqs. [a], [b]": later labels are bare numbers too
    for m in _LABEL.finditer(text):
        before, label = text[pos : m.start()], m.group(1)
        eq_ctx = bool(_EQ_BEFORE.search(before)) or (in_list and before in (", ", " and "))
        in_list = False
        if label in _EQUATIONS:
            rep = _EQUATIONS[label] if eq_ctx else f"eq. {_EQUATIONS[label]}"
            in_list = True
        elif label in _APPENDIX:
            if eq_ctx:
                before = _EQ_BEFORE.sub("", before)
            rep = ("in " if before.endswith("(") else "an equation of ") + _APPENDIX[label]
        elif label in _NAMED:
            rep = _NAMED[label]
            if before.rstrip().endswith(rep):  # "Theorem 1 [thm:shape]": the name is there
                before, rep = before.rstrip(), ""
        else:
            rep = "a displayed equation of the paper"
        out += [before, rep]
        pos = m.end()
    out.append(text[pos:])
    return "".join(out)


# a float whose magnitude is below this is shown as 0 where the quantity is exactly 0 up to the
# float rounding of its computation (an eigenvalue real part of a singular matrix: ~1e-16)
ROUNDING_ZERO = 1e-12


_GUARD_MARGIN = re.compile(r"(mu = 0: .*)\(margin -1e-10\)")


# a rate in a sentence whose magnitude is float rounding of an exact 0 (|x| < 1e-12: exponent
# -13 or below), e.g. "its exact local rate is -1.11e-16 1/s"
_ROUNDED_RATE = re.compile(r"-?\d(?:\.\d+)?e-(?:1[3-9]|[2-9]\d|\d{3}) 1/s")


def reason_text(text: str) -> str:
    """A reason or note for display: paper labels resolved, the margin of a PE level that is
    exactly 0 said as such (the certificate stores the guard band below it, -1e-10), and a rate
    that is 0 up to float rounding written 0 (as :func:`rate_text` does in the tables)."""
    text = _GUARD_MARGIN.sub(r"\1(margin 0, exact)", paper_refs(text))
    return _ROUNDED_RATE.sub("0 1/s", text)


def rate_text(x: float | None, digits: int = 4) -> str:
    """A rate (1/s): '-' for none, '0' for exactly zero up to float rounding (never -1.1e-16
    under a column called exact), else ``digits`` significant digits."""
    if x is None:
        return "-"
    if abs(x) < ROUNDING_ZERO:
        return "0"
    return f"{x:.{digits}g}"


def mu_text(level) -> str:
    """The PE level of a :class:`bearcert.model.pe.PELevel`: ``0 (exact)`` when the closed form
    shows it is exactly 0 (a constant bearing: no window reaches a positive level, the reported
    lower bound is only the guard band below it), else the lower bound."""
    if level is None:
        return "-"
    if level.method == PEMethod.CLOSED_FORM and level.upper <= 0.0:
        return "0 (exact)"
    return f"{level.lower:.6g}"


def sdp_text(value: float | None, exact_zero: bool) -> str:
    """The SDP's level next to an exact one: a solver value within the solver tolerance of an exact
    0 is shown as that (the raw value in parentheses)."""
    if value is None:
        return "-"
    if exact_zero and abs(value) < 1e-6:
        return f"~0 ({value:.2g})"
    return f"{value:.6g}"


def claim_line(r, width: int = 100) -> str:
    """One ``rests_on`` entry: ``id: status - detail``, the status said once (details often start
    with it: "undecided (hypothesis H): ..."), shortened at a word boundary to ``width``."""
    detail = paper_refs(r.detail).strip()
    status = getattr(r.status, "value", r.status)  # a RestsOnStatus (StrEnum) or a string
    for prefix in (f"{status} ", f"{status}: ", f"{status}, "):
        if detail.startswith(prefix):
            detail = detail[len(prefix) :].lstrip(" :,")
    if detail.startswith("(") and ")" in detail:  # "(hypothesis H): text" -> "hypothesis H: text"
        close = detail.index(")")
        detail = detail[1:close] + detail[close + 1 :]
    head = f"{r.id}: {status}"
    line = f"{head} - {detail}" if detail else head
    return textwrap.shorten(line, width=width, placeholder=" ...")


def shorten(text: str, width: int) -> str:
    """``text`` cut at a word boundary to at most ``width`` characters (never mid-word)."""
    return textwrap.shorten(text, width=width, placeholder=" ...")
