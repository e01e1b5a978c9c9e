"""``bearcert tune`` output of what the tuning changes in the certificate (issue #29 item 7): the
before/after table of :mod:`bearcert.certificate.tunecompare` (certified and simulated numbers, the
verdicts) and the plain warning when the tuned gains are unchecked."""

from __future__ import annotations

from ..certificate.tunecompare import LABELS, TuneComparison


def unchecked_warning(res) -> str | None:
    """The warning for tuned gains that the validated route did not certify (None when it did)."""
    if res.certified:
        return None
    return (
        "UNCHECKED: the tuned gains are not certified (validated check: "
        f"{res.check}); the rates marked * are exact local rates of the linearisation, not "
        "certified rates; certify the tuned spec before using it (bearcert certify TUNED.toml)"
    )


def _g(x) -> str:
    return "-" if x is None else f"{x:.4g}"


def comparison_text(cmp: TuneComparison) -> list[str]:
    """The before -> after table: certified (validated, tightened Theorem 3, time to 0.1%) and
    simulated (time to 1%) per follower and for the formation, the verdicts, what got worse."""
    lines = [
        f"certificate before -> after: {cmp.before.verdict} -> {cmp.after.verdict} "
        f"(cross-check run {_g(cmp.before.tf)} s / {_g(cmp.after.tf)} s)",
        f"{'agent':>9} {'validated rate':>23} {'Thm3 tight rate':>23} {'cert. time 0.1%':>23} "
        f"{'sim. time 1%':>23}",
    ]
    for row in cmp.rows():
        cells = [f"{_g(b)} -> {_g(a)}" for b, a in (row[k] for k in LABELS)]
        lines.append(f"{row['agent']!s:>9} " + " ".join(f"{c:>23}" for c in cells))
    lines.append(
        "certified: validated rate (rigorous, real closed loop), tightened Theorem 3 rate, time to "
        f"0.1% ({cmp.after.certified_from}); simulated: time to 1% of the cross-check run "
        "('-': not certified / not reached)"
    )
    worse = cmp.worse
    if worse:
        lines.append(f"WORSE after tuning ({len(worse)}): " + "; ".join(worse))
    else:
        lines.append("no certified or simulated number got worse")
    return lines


def comparison_json(cmp: TuneComparison) -> dict:
    return {
        "verdict": {"before": cmp.before.verdict, "after": cmp.after.verdict},
        "certified_from": {"before": cmp.before.certified_from,
                           "after": cmp.after.certified_from},  # fmt: skip
        "tf": {"before": cmp.before.tf, "after": cmp.after.tf},
        "rows": [
            {"agent": r["agent"], **{k: {"before": r[k][0], "after": r[k][1]} for k in LABELS}}
            for r in cmp.rows()
        ],
        "worse": cmp.worse,
    }
