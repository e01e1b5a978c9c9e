"""bearcert tune (#14 item 2): admissible gains that maximise the exact local rate.

The reference rate is computed here from the paper's definitions, independently of the code under
test: for a rotation about z at w = 0.4 rad/s, follower 2 of the paper-pyramid measures the leader
at p_1*(0) - p_2*(0) = (0, -1, 0), so S = pi(g) = I - g g^T, and in the rotating frame the
linearised error obeys z' = [[wK, I], [-kp S, wK - kd m I]] z (K = [e_z]x, m = 1)."""

from __future__ import annotations

import argparse
from fractions import Fraction

import bearcert
import numpy as np
import pytest
from bearcert.certificate.tune import tune
from bearcert.errors import SpecError
from bearcert.output.design import tune_json, tune_text, tuned_toml
from bearcert.spec import parse_spec

from .helpers import assert_close


def reference_rate(kp: float, kd: float, g=(0.0, -1.0, 0.0), w=0.4, m=1) -> float:
    g = np.array(g) / np.linalg.norm(g)
    S = np.eye(3) - np.outer(g, g)
    K = w * np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    M = np.block([[K, np.eye(3)], [-kp * S, K - kd * m * np.eye(3)]])
    return float(-np.max(np.linalg.eigvals(M).real))


def inside(kp: Fraction, kd: Fraction, m: int) -> bool:
    """Section 4's inequalities, written out here in exact arithmetic."""
    return kd > Fraction(1, m) and 0 < kp < Fraction(4, m) - Fraction(4) / (kd * kd * m**3)


@pytest.fixture(scope="module")
def pyramid():
    return bearcert.examples.load("paper-pyramid")


@pytest.fixture(scope="module")
def tuned(pyramid):
    """The optimiser alone (no validated check): what the optimiser tests look at."""
    return tune(pyramid, budget=0)


def test_reference_rate_is_the_papers():
    assert_close(reference_rate(3.0, 10.0), 0.1548, rtol=1e-3, what="agent 2 at kp=3, kd=10")


def test_done_when_agent2_rate_doubles_inside_the_region(tuned):
    f = tuned.follower(2)
    assert inside(f.kp, f.kd, 1)
    r = reference_rate(float(f.kp), float(f.kd))
    assert r >= 2 * 0.1548, r
    assert_close(f.rate, r, rtol=1e-9, what="reported vs independent rate")
    assert_close(f.rate_before, reference_rate(3.0, 10.0), rtol=1e-9, what="rate before")


def test_every_follower_inside_with_margin_and_not_slower(tuned):
    for f in tuned.followers:
        assert inside(f.kp, f.kd, f.m)
        assert f.kd >= Fraction(105, 100) / f.m
        assert f.kp <= Fraction(95, 100) * (Fraction(4, f.m) - Fraction(4) / (f.kd**2 * f.m**3))
        assert f.rate >= f.rate_before
    assert tuned.rate_after >= tuned.rate_before


def test_margin_is_respected_on_both_sides(pyramid):
    res = tune(pyramid, margin=0.3, agents=[2], grid=15, budget=0)
    f = res.follower(2)
    assert f.kd >= Fraction(13, 10)
    assert f.kp <= Fraction(7, 10) * (4 - Fraction(4) / f.kd**2)
    assert res.tuned.agent(3).kp == pyramid.agent(3).kp  # untouched follower


@pytest.mark.slow
def test_done_when_tuned_spec_is_certified(pyramid):
    """#14's done-criterion end to end (~40 s of tune, ~45 s of certify): agent 2's exact local
    rate at least twice the paper's and the tuned spec CERTIFIED by the whole certificate."""
    res = tune(pyramid)
    assert res.certified, res.check
    f = res.tuned.agent(2)
    assert inside(f.kp, f.kd, 1)
    assert reference_rate(float(f.kp), float(f.kd)) >= 2 * reference_rate(3.0, 10.0)
    cert = bearcert.certify(res.tuned)
    assert cert.verdict.value == "CERTIFIED", cert.reasons
    assert cert.exit_code == 0


def test_tuned_toml_round_trips(pyramid, tuned):
    text = tuned_toml(bearcert.examples.text("paper-pyramid"), tuned)
    again = parse_spec(text)
    for f in tuned.followers:
        assert (again.agent(f.agent).kp, again.agent(f.agent).kd) == (f.kp, f.kd)
    assert again.motion == pyramid.motion
    assert [a.position for a in again.agents] == [a.position for a in pyramid.agents]
    assert "# p_1*(0)" in text  # comments kept


def test_effort_weight_lowers_the_effort(pyramid):
    res = tune(pyramid, objective="effort", weight=1.0, agents=[2], grid=11, budget=0)
    f = res.follower(2)
    # the sup over t is at least the t = 0 value ||[kp S, kd m I]||_2 = sqrt(kp^2 + kd^2) (m = 1,
    # S a projector of rank 2)
    assert f.penalty_before >= np.hypot(3.0, 10.0) - 1e-9
    assert f.penalty < f.penalty_before
    assert inside(f.kp, f.kd, 1)


def test_text_and_json(tuned):
    text = tune_text(tuned)
    assert "0.1548" in text and "agent" in text
    js = tune_json(tuned)
    assert js["followers"][0]["after"]["kp"] == str(float(tuned.followers[0].kp))


@pytest.mark.parametrize(
    "kw,field",
    [({"objective": "fast"}, "objective"), ({"margin": 0.7}, "margin"),
     ({"weight": -1}, "weight"), ({"agents": [1]}, "agents"), ({"grid": 2}, "grid"),
     ({"budget": -1}, "budget")],
)  # fmt: skip
def test_bad_options_name_the_field(pyramid, kw, field):
    """The library names its own parameters (issue #23); the CLI maps them to flags."""
    from bearcert.cli import LIBRARY_FLAGS

    with pytest.raises(SpecError) as exc:
        tune(pyramid, **{"budget": 0, **kw})
    assert exc.value.field == field and LIBRARY_FLAGS[field].startswith("--")


def test_cli_writes_the_tuned_file(tmp_path, capsys, monkeypatch):
    import bearcert.certificate.tune as tune_mod
    from bearcert.cli import _add_spec_args
    from bearcert.output.design_cli import add_tune_args, cmd_tune

    p = argparse.ArgumentParser()
    _add_spec_args(p)
    add_tune_args(p)
    monkeypatch.setattr(tune_mod, "DEFAULT_BUDGET", 0.0)  # the optimiser only (checks: below)
    out = tmp_path / "tuned.toml"
    # --no-compare: the before/after certificates (two validated certifies of the paper example,
    # ~30 s) are run on a one-follower spec by test_cli_compares_before_and_after below
    args = p.parse_args(["--example", "paper-pyramid", "-o", str(out), "--agent", "2",
                         "--grid", "21", "--plot", str(tmp_path), "--no-compare"])  # fmt: skip
    assert cmd_tune(args) == 0
    spec = bearcert.load_spec(out)
    assert reference_rate(float(spec.agent(2).kp), float(spec.agent(2).kd)) >= 2 * 0.1548
    assert (tmp_path / "tune-agent2.png").stat().st_size > 1000
    assert "kp*" in capsys.readouterr().out


# ----------------------------------------------------------------------------- certified back-off
TWO = """
name = "two"
[motion]
rotation = { axis = [0, 0, 1], rate = 0.4 }
scale = { kind = "constant", value = 1.0 }
translation = { kind = "constant", value = [0, 0, 0] }
[[agent]]
id = 1
desired = [0, 0, 0]
[[agent]]
id = 2
neighbors = [1]
kp = 3
kd = 10
desired = [0, 1, 0]
position = [-0.2, 1.3, 0.1]
velocity = [0, 0.1, 0]
"""


def test_tuned_two_agent_spec_is_certified_by_certify():
    """A cheap real case (one follower, validated route ~1.5 s): the optimum is certified and the
    whole certificate agrees."""
    res = tune(parse_spec(TWO), grid=15)
    assert res.certified and res.chosen == 0, res.check
    assert res.candidates[0].certified and res.candidates[0].time_to_converge > 0
    f = res.tuned.agent(2)
    assert reference_rate(float(f.kp), float(f.kd)) > 2 * reference_rate(3.0, 10.0)
    cert = bearcert.certify(res.tuned)
    assert cert.verdict.value == "CERTIFIED", cert.reasons


def test_cli_compares_before_and_after(tmp_path, capsys, monkeypatch):
    """The CLI's before/after certificates (two certify runs with the validated route) on TWO:
    the paper example's follower 2 alone (same gains, bearing and rotation, so the same
    reference rate); a six-follower comparison is test_newcomer_api's slow-tier CLI test."""
    import json

    import bearcert.certificate.tune as tune_mod
    from bearcert.cli import main

    monkeypatch.setattr(tune_mod, "DEFAULT_BUDGET", 0.0)  # the optimiser only
    src, out = tmp_path / "two.toml", tmp_path / "tuned.toml"
    src.write_text(TWO)
    assert main(["tune", str(src), "-o", str(out), "--grid", "21", "--json", "--quiet"]) == 0
    doc = json.loads(capsys.readouterr().out)
    spec = bearcert.load_spec(out)
    assert reference_rate(float(spec.agent(2).kp), float(spec.agent(2).kd)) >= 2 * 0.1548
    cmp = doc["comparison"]
    assert cmp["verdict"] == {"before": "CERTIFIED", "after": "CERTIFIED"}
    assert [r["agent"] for r in cmp["rows"]] == [2, "formation"]
    v = cmp["rows"][0]["rate_validated"]
    # a certified rate of the real closed loop cannot beat the exact local rate of its
    # linearisation (computed here, module docstring), before and after
    assert 0 < v["before"] <= reference_rate(3.0, 10.0)
    assert 0 < v["after"] <= reference_rate(float(spec.agent(2).kp), float(spec.agent(2).kd))
    assert v["after"] > v["before"] and cmp["worse"] == []


def _fake_route(certifies):
    """A stand-in for the validated route: certifies a proposal when ``certifies(gains)`` holds
    (gains: agent -> (kp, kd)); records the budgets it was given."""
    calls = []

    def check(spec, proposal, seconds):
        gains = {f.agent: (f.kp, f.kd) for f in proposal.followers}
        calls.append((gains, seconds))
        ok = certifies(gains)
        return ok, ("ok" if ok else f"rejected {sorted(gains)}"), (1.0 if ok else None)

    return check, calls


def _overshoot(kp: float, kd: float) -> float:
    """sup_t ||exp(M t)||_2 of agent 2's linearisation (module docstring), sampled here."""
    from scipy.linalg import expm

    g = np.array([0.0, -1.0, 0.0])
    S = np.eye(3) - np.outer(g, g)
    K = 0.4 * np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])
    M = np.block([[K, np.eye(3)], [-kp * S, K - kd * np.eye(3)]])
    return max(np.linalg.norm(expm(M * t), 2) for t in np.linspace(0.0, 40.0, 801))


def test_backoff_keeps_the_boundary_follower_and_smooths_the_transient(pyramid, monkeypatch):
    """The optimum has kd_4 = 1.05 = (1 + 0.05)/m_4, on the margin boundary: the back-off
    candidate weighs the overshoot and keeps follower 4 at the paper's gains."""
    import bearcert.certificate.tune as tune_mod

    check, calls = _fake_route(lambda g: g[4] == (Fraction(3), Fraction(10)))
    monkeypatch.setattr(tune_mod, "_validated_check", check)
    res = tune(pyramid, budget=1000)
    assert len(calls) == 2 and res.chosen == 1 and res.certified
    first, second = res.candidates
    assert not first.certified and first.reason == "rejected [2, 3, 4]"
    assert first.followers[2].kd == Fraction(105, 100)  # (1 + delta)/m with m = 1
    assert second.kept == (4,) and "[4]" in second.label and second.certified
    assert (res.tuned.agent(4).kp, res.tuned.agent(4).kd) == (3, 10)
    assert res.follower(4).rate == res.follower(4).rate_before
    f, o = res.tuned.agent(2), first.followers[0]
    assert inside(f.kp, f.kd, 1)
    assert reference_rate(float(f.kp), float(f.kd)) >= 2 * reference_rate(3.0, 10.0)
    assert _overshoot(float(f.kp), float(f.kd)) < _overshoot(float(o.kp), float(o.kd))


def test_backoff_reverts_deepest_first_and_writes_the_optimum_when_nothing_certifies(
    pyramid, monkeypatch
):
    import bearcert.certificate.tune as tune_mod

    check, calls = _fake_route(lambda g: False)
    monkeypatch.setattr(tune_mod, "_validated_check", check)
    res = tune(pyramid, budget=1000)
    # optimum; smooth with 4 kept; smooth with 4 and 3 kept (follower 2 always stays tuned)
    assert [c.kept for c in res.candidates] == [(), (4,), (4, 3)]
    assert not res.certified and res.chosen is None and "no candidate certified" in res.check
    assert res.tuned.agent(2).kd == res.candidates[0].followers[0].kd  # the optimum is written
    assert [sec for _g, sec in calls] == [tune_mod.CANDIDATE_BUDGET] * 3


def test_select_certified_budget_accounting():
    from bearcert.certificate.tune import CANDIDATE_BUDGET, select_certified

    now = [0.0]
    given = []

    def check(p, seconds):
        given.append(seconds)
        now[0] += 8.0  # each check takes 8 s of the fake clock
        return p == "c", f"reason {p}", None

    def proposals():
        for label in "abcd":
            yield type("P", (), {"label": label, "followers": (), "kept": ()})()

    out, chosen, safety = select_certified(
        proposals(), lambda p, s: check(p.label, s), 20.0, clock=lambda: now[0]
    )
    # every candidate gets the route's own budget, whatever time is left (issue #23)
    assert given == [CANDIDATE_BUDGET] * 3 and not safety
    assert chosen == 2 and [c.reason for c in out] == ["reason a", "reason b", "reason c"]
    assert [c.seconds for c in out] == [8.0, 8.0, 8.0]
    now[0], given[:] = 0.0, []
    out, chosen, safety = select_certified(
        proposals(), lambda p, s: check(p.label, s), 10.0, clock=lambda: now[0]
    )
    # 16 s used after two checks, past the 10 s safety net: the third is not started, and said
    assert chosen is None and len(out) == 2 and safety
    now[0], given[:] = 0.0, []
    out, chosen, safety = select_certified(
        proposals(), lambda p, s: check(p.label, s), 1e9, clock=lambda: now[0], max_checks=2
    )
    assert chosen is None and len(out) == 2 and not safety  # the count decides
