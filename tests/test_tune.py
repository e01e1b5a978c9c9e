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
    return tune(pyramid)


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
    res = tune(pyramid, margin=0.3, agents=[2], grid=15)
    f = res.follower(2)
    assert f.kd >= Fraction(13, 10)
    assert f.kp <= Fraction(7, 10) * (4 - Fraction(4) / f.kd**2)
    assert res.tuned.agent(3).kp == pyramid.agent(3).kp  # untouched follower


def test_tuned_spec_is_certified_or_supported(tuned):
    cert = bearcert.certify(tuned.tuned)
    assert cert.verdict.value in ("CERTIFIED", "SUPPORTED"), cert.reasons


def test_tuned_toml_round_trips(pyramid, tuned):
    text = tuned_toml(bearcert.examples.text("paper-pyramid"), tuned)
    again = parse_spec(text)
    for f in tuned.followers:
        assert (again.agent(f.agent).kp, again.agent(f.agent).kd) == (f.kp, f.kd)
    assert again.motion == pyramid.motion
    assert [a.position for a in again.agents] == [a.position for a in pyramid.agents]
    assert "# p_1*(0)" in text  # comments kept


def test_effort_weight_lowers_the_effort(pyramid):
    res = tune(pyramid, objective="effort", weight=1.0, agents=[2], grid=11)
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
    [({"objective": "fast"}, "--objective"), ({"margin": 0.7}, "--margin"),
     ({"weight": -1}, "--weight"), ({"agents": [1]}, "--agent"), ({"grid": 2}, "--grid")],
)  # fmt: skip
def test_bad_options_name_the_field(pyramid, kw, field):
    with pytest.raises(SpecError) as exc:
        tune(pyramid, **kw)
    assert exc.value.field == field


def test_cli_writes_the_tuned_file(tmp_path, capsys):
    from bearcert.cli import _add_spec_args
    from bearcert.output.design_cli import add_tune_args, cmd_tune

    p = argparse.ArgumentParser()
    _add_spec_args(p)
    add_tune_args(p)
    out = tmp_path / "tuned.toml"
    args = p.parse_args(["--example", "paper-pyramid", "-o", str(out), "--agent", "2",
                         "--grid", "21", "--plot", str(tmp_path)])  # fmt: skip
    assert cmd_tune(args) == 0
    spec = bearcert.load_spec(out)
    assert reference_rate(float(spec.agent(2).kp), float(spec.agent(2).kd)) >= 2 * 0.1548
    assert (tmp_path / "tune-agent2.png").stat().st_size > 1000
    assert "kp*" in capsys.readouterr().out
