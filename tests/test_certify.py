"""bearcert certify: verdicts, JSON, the Markdown report and the committed reports (issue #7)."""

from __future__ import annotations

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest
from bearcert import examples
from bearcert.cli import main

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def default_json():
    r = subprocess.run(
        [sys.executable, "-m", "bearcert.cli", "certify", "--json", "--quiet", "--tf", "30"],
        capture_output=True,
        text=True,
    )
    return r.returncode, json.loads(r.stdout), r.stderr


def test_default_is_certified(default_json) -> None:
    rc, out, err = default_json
    assert rc == 0 and out["verdict"] == "CERTIFIED" and out["reasons"] == [] and err == ""
    assert out["spec"] == "paper-pyramid"


def test_json_schema(default_json) -> None:
    _, out, _ = default_json
    for key in (
        "verdict",
        "reasons",
        "followers",
        "assumptions",
        "replaced_formulas",
        "reproduction",
        "spec_sha256",
    ):
        assert key in out
    a2 = out["followers"][0]
    assert a2["id"] == 2 and a2["neighbors"] == [1] and a2["m"] == 1
    assert abs(a2["mu"] - 0.5) < 1e-9
    assert set(a2["rate"]) >= {"as_printed", "tightened", "cascade", "exact_local", "measured"}
    assert 0 < a2["rate"]["as_printed"] <= a2["rate"]["tightened"] <= a2["rate"]["exact_local"]
    assert all(
        "checked_by" in x and x["status"] in ("holds", "fails", "undecided")
        for x in out["assumptions"]
    )
    assert any(
        "simulation" in x["checked_by"] for x in out["assumptions"] if "Assumption 3" in x["name"]
    )


def test_static_pyramid_not_certified_names_pe(capsys) -> None:
    assert main(["certify", "--example", "static-pyramid", "--quiet"]) == 1
    out = capsys.readouterr().out
    assert out.startswith("NOT_CERTIFIED")
    for agent in (2, 3, 4):
        assert f"agent {agent}: bearing PE of the desired formation" in out


def test_bad_gains_not_certified_names_agent_and_inequality(tmp_path, capsys) -> None:
    p = tmp_path / "g.toml"
    p.write_text(
        examples.text("paper-pyramid").replace(
            "kp = 3.0\nkd = 10.0\ndesired = [0.8660254037844386",
            "kp = 3.99\nkd = 10.0\ndesired = [0.8660254037844386",
        )
    )
    assert main(["certify", str(p), "--json", "--quiet"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["verdict"] == "NOT_CERTIFIED"
    assert any(
        r.startswith("agent 3: gain condition kp < 4/m - 4/(kd^2 m^3)") and "fails" in r
        for r in out["reasons"]
    )
    assert len(out["reasons"]) == 1


def test_malformed_spec_exit_2(tmp_path, capsys) -> None:
    p = tmp_path / "m.toml"
    p.write_text('name = "x"\n[[agent]]\nid = 1\n')
    assert main(["certify", str(p)]) == 2
    assert "invalid input" in capsys.readouterr().err


def test_report_renders_with_figures_and_is_deterministic(tmp_path, paper_pyramid_tf30) -> None:
    import markdown
    from bearcert.output.report import certificate_markdown

    path = tmp_path / "r.md"
    assert main(["certify", "--quiet", "--tf", "30", "--report", str(path)]) == 0
    first = path.read_bytes()
    text = first.decode()
    assert text.splitlines()[2] == "## Verdict: **CERTIFIED**"  # the verdict first
    assert "```mermaid" in text and "a2 -->|senses| a1" in text
    assert "Slowest follower (smallest exact local rate): agent 4" in text
    assert "lemma2.gamma2" in text and "Reproduce: `bearcert certify --tf 30`" in text
    html = markdown.markdown(text, extensions=["tables", "fenced_code"])
    imgs = re.findall(r'<img alt="[^"]*" src="([^"]+)"', html)
    assert imgs == [
        "r-graph.png",
        "r-errors.png",
        "r-unforced.png",
        "r-trajectories.png",
        "r-follower-2.png",
        "r-follower-3.png",
        "r-follower-4.png",
    ]
    # issue #15 item 7: text with Markdown's special characters survives rendering
    import html as html_mod

    plain = html_mod.unescape(re.sub(r"<[^>]+>", "", html))
    assert "sup ||v*|| = 0.4, sup ||u*|| = 0.16" in plain
    assert "PE direction g_i1* (condition 1)" in plain
    assert "<em>" not in html
    for name in imgs:
        assert (tmp_path / name).read_bytes()[:4] == b"\x89PNG"
    assert html.count("<table>") >= 4
    # same spec, same bytes: the report of a second, independent certify of the same spec (the
    # library's certify(paper-pyramid, tf=30.0) of this session, tests/conftest.py), with the
    # same figures (their own determinism: test_figures)
    again = certificate_markdown(paper_pyramid_tf30, "bearcert certify --tf 30", imgs, None)
    assert again.encode() == first


_NUM = re.compile(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?")


def _same_up_to_numbers(a: str, b: str, rtol: float = 2e-2) -> list[str]:
    """Differences between two reports: text must match exactly, numbers to rtol (floating point
    and library versions may move the last printed digits of simulated figures)."""
    problems = []
    la, lb = a.splitlines(), b.splitlines()
    if len(la) != len(lb):
        return [f"line count {len(la)} != {len(lb)}"]
    for k, (x, y) in enumerate(zip(la, lb)):
        if _NUM.sub("#", x) != _NUM.sub("#", y):
            problems.append(f"line {k + 1}: {x!r} != {y!r}")
            continue
        for u, v in zip(_NUM.findall(x), _NUM.findall(y)):
            fu, fv = float(u), float(v)
            if abs(fu - fv) > rtol * max(abs(fu), abs(fv), 1e-6):
                problems.append(f"line {k + 1}: {u} vs {v}")
    return problems


@pytest.mark.slow
def test_committed_reports_are_fresh_full(tmp_path) -> None:
    assert main(["report", "--all", str(tmp_path), "--quiet"]) == 0
    for name in [*examples.names(), "proofs"]:
        committed = (ROOT / "reports" / f"{name}.md").read_text()
        problems = _same_up_to_numbers(committed, (tmp_path / f"{name}.md").read_text())
        assert not problems, (
            f"reports/{name}.md is stale; run `bearcert report --all reports/`: {problems[:3]}"
        )


@pytest.mark.parametrize("name", ["paper-pyramid", "static-pyramid"])
def test_committed_reports_are_fresh(tmp_path, name: str) -> None:
    from bearcert.certificate.certify import certify
    from bearcert.output.report import write_certificate_report

    write_certificate_report(
        certify(examples.load(name)), tmp_path / f"{name}.md", f"bearcert certify --example {name}"
    )
    committed = (ROOT / "reports" / f"{name}.md").read_text()
    problems = _same_up_to_numbers(committed, (tmp_path / f"{name}.md").read_text())
    assert not problems, (
        f"reports/{name}.md is stale; run `bearcert report --all reports/`: {problems[:3]}"
    )
    for png in ("errors", "unforced", "trajectories"):
        assert (ROOT / "reports" / f"{name}-{png}.png").exists()


def test_committed_proofs_report_is_fresh(proofs_results) -> None:
    from bearcert import __version__
    from bearcert.proofs_check.report import proofs_markdown

    fresh = proofs_markdown(list(proofs_results), __version__)  # run_checks(), once per session
    assert not _same_up_to_numbers((ROOT / "reports" / "proofs.md").read_text(), fresh)
