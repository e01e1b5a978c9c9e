"""Issue #29 items 6, 12, 13, 14, 15: the HTML page, the report's organisation, the display of
exact zeros, and the text output at scale.  Expected words come from the paper (equation
numbers), from the spec, or from fakes built here; none is produced by the code under test."""

from __future__ import annotations

import html as html_mod
import re
from types import SimpleNamespace

import pytest
from bearcert.cli import main
from bearcert.output import text, wording

# a backslash escape of Markdown's specials left in the rendered page
_ESCAPE = re.compile(r"\\[\\`*_{}\[\]<>#|!~]")


def _visible(page: str) -> str:
    """The page's text as a browser shows it (tags and inlined image data removed)."""
    page = re.sub(r"<script.*?</script>", "", page, flags=re.S)
    page = re.sub(r'src="data:image/png;base64,[^"]*"', 'src=""', page)
    return html_mod.unescape(re.sub(r"<[^>]+>", "", page))


@pytest.fixture(scope="module")
def no_validated(tmp_path_factory):
    """The paper's example with the validated route left out: cascade times only."""
    d = tmp_path_factory.mktemp("nv")
    argv = ["certify", "--example", "paper-pyramid", "--routes", "tightened,cascade", "--quiet",
            "--tf", "20", "--report", str(d / "r.md"), "--html", str(d / "r.html")]  # fmt: skip
    code = main(argv)
    return SimpleNamespace(code=code, md=(d / "r.md").read_text(), page=(d / "r.html").read_text())


def test_html_has_no_markdown_escapes_no_mermaid_source_no_latex_labels(no_validated) -> None:
    page, shown = no_validated.page, _visible(no_validated.page)
    assert "\\" in no_validated.md  # the Markdown does escape (kd \> 1/m, \|\|v\*\|\|)
    assert not _ESCAPE.search(shown), _ESCAPE.search(shown).group(0)
    assert "kd = 10 > 1/m = 1" in shown and "sup ||v*|| = 0.4" in shown
    assert "graph LR" not in page and "-->|senses|" not in page and "mermaid" not in page
    assert '<img alt="sensing graph" src="data:image/png;base64,' in page
    assert "[eq:" not in shown and "eq:intL" not in shown
    # (#28: Theorem 3's window estimate is machine-checked, so no argued step cites [eq:intL] any more)
    from bearcert.output.wording import paper_refs

    assert "in the proof of Theorem 3 (appendix)" in paper_refs("the integral estimate (eq. [eq:intL])")


def test_html_without_report_and_with_mermaid(tmp_path) -> None:
    out = tmp_path / "s.html"
    argv = ["certify", "--example", "static-pyramid", "--quiet", "--html", str(out), "--mermaid"]
    assert main(argv) == 1  # NOT_CERTIFIED: the page is still written
    page = out.read_text()
    assert '<pre class="mermaid">' in page and "mermaid.min.js" in page
    assert "a2 --&gt;|senses| a1" in page  # the graph's source, escaped for HTML, for mermaid.js
    assert "```" not in page and not _ESCAPE.search(_visible(page))
    assert list(tmp_path.iterdir()) == [out]  # the report behind it went to a temporary folder


def test_report_order_and_claims_not_proven(no_validated) -> None:
    md = no_validated.md
    heads = [line for line in md.splitlines() if line.startswith("## ")]
    assert heads[0].startswith("## Verdict") and heads[1] == "## Formation"
    section = md.split("## Claims the verdict rests on that are not proven", 1)[1].split("\n## ")[0]
    items = [line for line in section.splitlines() if line.startswith("- ")]
    # the two undecided claims of the cascade route, nothing that is proven
    assert len(items) == 2 and all("undecided" in i for i in items)
    assert not [i for i in items if "proven" in i.split(" - ")[0]]
    assert "undecided (undecided" not in md
    assert "reports/proofs.md" not in md and "bearcert proofs" in md
    # #28: thm3.sigma, thm3.tightened and prop.cascade_tight are machine-checked, so without the
    # validated route no claim the verdict uses is argued in prose
    assert "## Claims proven with a step argued in prose" not in md


def test_time_to_converge_uses_cascade_times_without_validated_route(no_validated) -> None:
    md = no_validated.md
    section = md.split("## Time to converge", 1)[1].split("\n## ")[0]
    assert "cascade envelopes" in section and "hypothesis H" in section
    assert "validated route was not run" in section
    rows = [line for line in section.splitlines() if re.match(r"\| [0-9f]", line)]
    assert [r.split(" | ")[0] for r in rows] == ["| 4", "| 3", "| 2", "| formation"]
    for r in rows:  # every follower has a certified (cascade) time to 1% and to 0.1%
        cells = [c.strip() for c in r.strip("|").split("|")]
        assert cells[1] != "-" and cells[3] != "-"


def test_certify_text_prints_time_to_converge(capsys) -> None:
    main(["certify", "--example", "static-pyramid", "--quiet"])
    out = capsys.readouterr().out
    assert "time to converge (s)" in out and "formation" in out
    assert "undecided (undecided" not in out
    # rests_on lines end at a word (never cut mid-word), at most 100 characters after the dash
    for line in out.splitlines():
        if line.startswith("    - "):
            assert len(line) <= 106 and (line.endswith(" ...") or not line.endswith("..."))


# ----------------------------------------------------------------------------- exact zeros
def test_exact_zero_pe_level_and_rates_are_shown_as_zero(capsys) -> None:
    main(["pe", "--example", "static-pyramid"])
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if re.match(r"\s+[234] ", line)]
    assert len(rows) == 3  # the table (the verdict lines start with "agent")
    for r in rows:
        assert "0 exact" in r and "-1e-10" not in r and "~0 (" in r
    level = SimpleNamespace(method="closed-form", upper=0.0, lower=-1e-10)
    assert wording.mu_text(level) == "0 (exact)"
    assert wording.rate_text(-1.064e-16) == "0" and wording.rate_text(-0.0) == "0"
    assert wording.rate_text(0.1548) == "0.1548"
    note = "its exact local rate is -1.11e-16 1/s: the linearised loop; rate 2.5e-05 1/s"
    assert wording.reason_text(note) == (
        "its exact local rate is 0 1/s: the linearised loop; rate 2.5e-05 1/s"
    )


def test_simulate_without_envelope_says_none(capsys) -> None:
    main(["simulate", "--example", "static-pyramid", "--tf", "3"])
    out = capsys.readouterr().out
    table = out.split("columns (rates in 1/s)")[0]
    rows = [line for line in table.splitlines() if re.match(r"\s+[234] ", line)]
    assert len(rows) == 3 and all(r.split()[1:3] == ["none", "-"] for r in rows)
    assert "holds        0" not in out
    for col in ("meas unf", "meas cl", "cert/meas", "exact loc", "rel diff", "est. err"):
        assert re.search(rf"^\s+{re.escape(col.split('/')[0])}", out, re.M), col


# ----------------------------------------------------------------------------- paper labels
@pytest.mark.parametrize(
    ("raw", "want"),
    [
        ("the integral estimate (eq. [eq:intL])",
         "the integral estimate (in the proof of Theorem 3 (appendix))"),
        ("the gain conditions after [eq:ui]; P_i > 0 in [eq:Ai_Pi]",
         "the gain conditions after eq. (10); P_i > 0 in eq. (11)"),
        ("Theorem 1 [thm:shape], eqs. [eq:observer], [eq:dot_p2]", "Theorem 1, eqs. (4), (5)"),
    ],
)  # fmt: skip
def test_paper_labels_become_what_the_paper_prints(raw: str, want: str) -> None:
    assert wording.paper_refs(raw) == want


# ----------------------------------------------------------------------------- at scale
def _rests(status: str, detail: str) -> SimpleNamespace:
    return SimpleNamespace(id="x.y", status=status, detail=detail)


def test_claim_line_says_the_status_once_and_cuts_at_a_word() -> None:
    r = _rests("undecided", "undecided (hypothesis H): " + "word " * 60)
    line = wording.claim_line(r, 100)
    assert line.startswith("x.y: undecided - hypothesis H: word")
    assert line.count("undecided") == 1 and len(line) <= 100 and line.endswith("word ...")


def test_check_text_does_not_print_300_ids_on_one_line() -> None:
    from bearcert.certificate.check import run_check
    from bearcert.spec import parse_spec

    lines = ['name = "chain300"', "[motion]", "rotation = { axis = [0, 0, 1], rate = 0.4 }"]
    for k in range(1, 301):
        lines += ["[[agent]]", f"id = {k}", f"desired = [{k}, {k % 7}, {k % 3}]"]
        if k > 1:
            lines += [f"neighbors = [{k - 1}]", "kp = 3.0", "kd = 10.0"]
    out = text.check_text(run_check(parse_spec("\n".join(lines) + "\n")))
    order = next(line for line in out.splitlines() if line.startswith("order"))
    assert len(order) < 140 and "300 agents" in order and order.split()[1:4] == ["1", "2", "3"]
    assert len(out.splitlines()) < 40 and "299 followers, 0 failing" in out


# ----------------------------------------------------------------------------- small ones
BAD_SPEC = """name = "bad"
[[agent]]
id = 1
desired = [0, 0, 0]
[[agent]]
id = 2
neighbours = [1]
kp = 3.0
kd = 10.0
desired = [0, 1, 0]
[[agent]]
id = 3
neighbors = [2]
kp = -3.0
kd = 10.0
desired = [1, 1, 0]
[[agent]]
id = 4
neighbors = [7]
kp = 3.0
kd = 10.0
desired = [1, 1, 1]
"""


def test_several_spec_mistakes_at_once_with_did_you_mean(tmp_path, capsys) -> None:
    p = tmp_path / "bad.toml"
    p.write_text(BAD_SPEC)
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert "agent[2].neighbours: unknown key; did you mean 'neighbors'?" in err
    assert "agent[3].kp: must be > 0, got -3" in err
    assert "agent[4].neighbors[0]: unknown agent id 7" in err
    assert "2 more mistakes" in err


def test_time_bar_shows_for_a_small_formation() -> None:
    from bearcert.model import progress

    try:
        progress.configure(force=True)
        b = progress.time_bar("simulating", 30.0, 4)
        assert type(b).__name__ == "_TimeBar"
        b.close()
        progress.configure(quiet=True)
        assert type(progress.time_bar("simulating", 30.0, 4)).__name__ == "_NoBar"
    finally:
        progress.configure(quiet=False, force=False)


def test_simulate_plot_says_which_files_it_wrote(tmp_path, capsys) -> None:
    argv = ["simulate", "--example", "static-pyramid", "--tf", "2", "--plot", str(tmp_path)]
    main(argv)
    err = capsys.readouterr().err
    written = sorted(p.name for p in tmp_path.iterdir())
    assert len(written) == 3
    for name in written:
        assert f"bearcert: wrote {tmp_path / name}" in err


def test_static_leader_is_visible_in_the_3d_figure() -> None:
    import numpy as np
    from bearcert.output import figures

    t = np.linspace(0, 5, 20)
    p = np.zeros((len(t), 3, 3))
    p[:, 1, 0] = 1 + np.exp(-t)  # followers move, the leader (agent 1) stays at the origin
    p[:, 2, 1] = 1 + np.exp(-t)
    sim = SimpleNamespace(t=t, edges=[(2, 1), (3, 2)], ids=[1, 2, 3], p=p)
    fig = figures.build_trajectory_figure(sim, p, "static")
    ax = fig.axes[0]
    stars = [ln for ln in ax.lines if ln.get_marker() == "*"]
    assert len(stars) == 1
    xs, ys, zs = stars[0].get_data_3d()
    assert np.allclose(xs, 0) and np.allclose(ys, 0) and np.allclose(zs, 0)
    assert all("[" in label for label in (ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()))
    legend = fig.legends[0]
    leader = [h for h, t in zip(legend.legend_handles, legend.get_texts())
              if t.get_text() == "agent 1 (leader)"]  # fmt: skip
    assert leader and leader[0].get_marker() == "*"


# ----------------------------------------------------------------------------- report at scale
@pytest.fixture(scope="module")
def static_cert():
    from bearcert import examples
    from bearcert.certificate.certify import certify

    return certify(examples.load("static-pyramid"), tf=5.0)


def test_report_at_scale_summarises_and_writes_the_csv(static_cert, tmp_path, monkeypatch) -> None:
    """With the table limit at 2 the 3 followers of static-pyramid count as 'many': one row per
    hypothesis and outcome, the CSV beside the report, figures of the 2 slowest only, a long note
    cut, and the cascade times not searched."""
    import csv
    import dataclasses

    from bearcert.output import followerfig, report, summary

    monkeypatch.setattr(report, "TABLE_MAX_ROWS", 2)
    monkeypatch.setattr(followerfig, "FIGURES_MAX", 2)
    monkeypatch.setattr(summary, "CASCADE_TIMES_MAX_FOLLOWERS", 2)
    long_note = "not converged: " + ", ".join(f"agent {k} at 12.5%" for k in range(2, 20000))
    cert = dataclasses.replace(static_cert, notes=(long_note,))
    written = report.write_certificate_report(cert, tmp_path / "r.md", "bearcert certify x")
    names = sorted(p.name for p in written)
    assert "r-followers.csv" in names
    assert len([n for n in names if "-follower-" in n]) == 2
    md = (tmp_path / "r.md").read_text()
    assert len(max(md.splitlines(), key=len)) < 2000 and "characters; per follower in" in md
    hyp = md.split("## Hypotheses and how each was checked", 1)[1].split("\n## ")[0]
    pe_rows = [line for line in hyp.splitlines() if "bearing PE" in line]
    assert len(pe_rows) == 1 and pe_rows[0].startswith("| 3 agents |")
    assert "0 (exact)" in pe_rows[0] and "-1e-10" not in pe_rows[0]
    assert "Follower figures: agents" in md and "the 2 slowest of 3 followers" in md
    rows = list(csv.reader((tmp_path / "r-followers.csv").read_text().splitlines()))
    assert rows[0][0] == "agent" and sorted(int(r[0]) for r in rows[1:]) == [2, 3, 4]
    assert "not computed here beyond 2 followers" in md


def test_not_converged_note_names_at_most_ten_followers() -> None:
    """Issue #29 item 12: the note listed every unconverged follower (~320,000 characters at
    20,000 agents).  A fake star of 1,999 followers of the leader, follower k at (2 + 1e-4 k)% of
    its initial error (every initial edge error 1, so E_i = 1)."""
    import numpy as np
    from bearcert.certificate.simgroup import not_converged

    edges = [(k, 1) for k in range(2, 2_001)]
    err = {e: np.array([1.0, 0.02 + 1e-6 * e[0]]) for e in edges}
    closed = SimpleNamespace(edges=edges, edge_error=lambda i, j: err[(i, j)])
    (note,) = not_converged(SimpleNamespace(closed=closed, checks=[]), 30.0)
    assert len(note) < 700 and len(re.findall(r"agent \d+ at", note)) == 10
    assert "agent 2000 at" in note and "agent 2 at" not in note  # the furthest first
    assert "10 furthest of the 1999 followers above 1%" in note


def test_reason_with_exact_zero_level_says_margin_zero(capsys) -> None:
    main(["certify", "--example", "static-pyramid", "--quiet", "--tf", "3"])
    out = capsys.readouterr().out
    reasons = [line for line in out.splitlines() if line.startswith("  - agent ")]
    assert len(reasons) == 3
    assert all("(margin 0, exact)" in r and "-1e-10" not in r for r in reasons)
