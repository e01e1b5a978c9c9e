"""Hostile expression motions (issue #16): lying periods (late singularity, late growth, frozen
rotation), a pole, a lie beyond the searched span, aliasing.  Each spec is built here (variants
of the issue's cases, not its expressions); the expected facts are derived in the comments."""

from __future__ import annotations

import math
import subprocess
import sys
import time

import flint  # noqa: F401  (a hard dependency: a missing flint must fail, not skip)
import pytest
import sympy
from bearcert.cli import main
from bearcert.expr import parse_expression
from bearcert.model.budget import WorkBudget
from bearcert.model.exprproof import prove_bounds, prove_pe_level, prove_period
from bearcert.status import Status
from bearcert.tolerances import EXPR_PE_UNITS


def spec_text(a2, a3=("cos(t) + 0.75*sin(t)", "sin(t) + 0.75*cos(t)", "1"), period='"2*pi"'):
    q = lambda xs: "[" + ", ".join(f'"{x}"' for x in xs) + "]"  # noqa: E731
    return f"""name = "hostile"
[motion]
kind = "expression"
period = {period}

[[agent]]
id = 1
trajectory = ["0", "0", "0"]

[[agent]]
id = 2
neighbors = [1]
kp = 3.0
kd = 10.0
trajectory = {q(a2)}
position = [1.3, 0.2, 0.5]
velocity = [0, 1, 0]

[[agent]]
id = 3
neighbors = [2]
kp = 3.0
kd = 10.0
trajectory = {q(a3)}
position = [1.0, 0.8, 1.2]
velocity = [0, 0, 0]
"""


# p_2* = tanh(t - 37)^2 (cos t, sin t, 0.3): on [0, 2 pi] the factor is 1 - O(e^-60) (periodic on
# any samples), but it vanishes at t = 37, where g_21* is undefined
LATE_SINGULARITY = ("cos(t)*tanh(t - 37)^2", "sin(t)*tanh(t - 37)^2", "0.3*tanh(t - 37)^2")
# p_3* grows like exp(t - 50): e^-50 on the first period, unbounded later (v*, u* unbounded)
LATE_GROWTH = ("cos(t) + 0.75*sin(t) + exp(t - 50)", "sin(t) + 0.75*cos(t)", "1")
# angle t - log(1 + e^(t - 30)) = t - O(e^-24) on [0, 2 pi], then stops growing near 30: the
# bearing freezes (not PE)
FROZEN = ("cos(t - log(1 + exp(t - 30)))", "sin(t - log(1 + exp(t - 30)))", "0.3")
# tan(t) has a pole at pi/2 inside one period pi
POLE = ("cos(2*t)", "sin(2*t)", "0.3 + 0.1*tan(t)")
POLE3 = ("cos(2*t) + 0.75*sin(2*t)", "sin(2*t) + 0.75*cos(2*t)", "1")


def comps(*rows):
    return [[parse_expression(c, "test") for c in row] for row in rows]


LEADER = ("0", "0", "0")
ORBIT3 = ("cos(t) + 0.75*sin(t)", "sin(t) + 0.75*cos(t)", "1")


@pytest.mark.parametrize(
    "rows,agent,late",
    [
        ((LEADER, LATE_SINGULARITY, ORBIT3), 2, (25.0, 45.0)),
        ((LEADER, ("cos(t)", "sin(t)", "0.3"), LATE_GROWTH), 3, (30.0, 400.0)),
        ((LEADER, FROZEN, ORBIT3), 2, (15.0, 60.0)),
    ],
    ids=["late-singularity", "late-growth", "frozen-rotation"],
)
@pytest.mark.parametrize("declared", [6.283185307179586, 2 * sympy.pi], ids=["float", "exact"])
def test_lying_period_is_refuted_late(rows, agent, late, declared):
    r = prove_period(comps(*rows), declared, budget=WorkBudget(EXPR_PE_UNITS, 80.0, "test"))
    assert r.status is Status.FAILS and r.agent == agent
    assert late[0] <= r.t <= late[1]  # the lie shows only after the first periods
    assert r.mismatch > 1e-3


def test_pole_fails_assumption1_with_time():
    c = comps(LEADER, POLE, POLE3)
    per = prove_period(c, sympy.pi, budget=WorkBudget(EXPR_PE_UNITS, 80.0, "test"))
    assert per.status is Status.HOLDS
    res = prove_bounds(
        c, [(2, 1), (3, 2)], per.period, budget=WorkBudget(EXPR_PE_UNITS, 80.0, "test")
    )
    assert res.bounded.status is Status.FAILS
    assert abs(res.bounded.t - math.pi / 2) < 1e-9


def test_aliasing_term_neither_fakes_pe_nor_hangs():
    # 0.5 sin(2000 t)^3 vanishes with its first two derivatives on the trapezoid grid
    # h = pi/2000 of the default window pi; the ball enclosures do not care about grids
    edge = tuple(parse_expression(x, "t") for x in ("cos(t)", "sin(t)", "0.3 + 0.5*sin(2000*t)^3"))
    t0 = time.monotonic()
    res = prove_pe_level(
        [edge], 2 * sympy.pi, math.pi, budget=WorkBudget(EXPR_PE_UNITS, 80.0, "test")
    )
    assert time.monotonic() - t0 < 25
    if res.status is Status.HOLDS:  # a proof is a proof; it must then be below the true level
        assert res.value <= 0.5 + 1e-9  # one edge: lambda_min of an average of I - g g^T <= 1/2
    else:
        assert res.status is Status.UNDECIDED and "varies too fast" in res.detail


# ----------------------------------------------------------------------------- end to end
def run(tmp_path, capsys, text, *extra):
    p = tmp_path / "h.toml"
    p.write_text(text)
    code = main(["certify", str(p), "--routes", "tightened", *extra])
    out = capsys.readouterr()
    return code, out.out + out.err


@pytest.mark.parametrize(
    "a2,a3,agent",
    [
        (LATE_SINGULARITY, ORBIT3, 2),
        (("cos(t)", "sin(t)", "0.3"), LATE_GROWTH, 3),
        (FROZEN, ORBIT3, 2),
    ],
    ids=["late-singularity", "late-growth", "frozen-rotation"],
)
def test_lying_period_is_invalid_input_naming_period_agent_and_time(
    tmp_path, capsys, a2, a3, agent
):
    code, text = run(tmp_path, capsys, spec_text(a2, a3, period="6.283185307179586"))
    assert code == 2
    assert "motion.period" in text and f"agent {agent}" in text and "t = " in text
    assert "Traceback" not in text


def test_pole_is_not_certified_assumption1_fails(tmp_path, capsys):
    code, text = run(tmp_path, capsys, spec_text(POLE, POLE3, period='"pi"'))
    assert code == 1
    assert "NOT_CERTIFIED" in text and "Assumption 1 fails" in text and "pi/2" in text


@pytest.mark.slow
def test_lie_beyond_the_searched_span_is_at_most_supported(tmp_path, capsys):
    # tanh(t - 1000)^2: the lie shows only after ~1000 s, beyond the 64 periods searched; the
    # period is then neither proven nor refuted, and the verdict must say which step is numeric
    late = ("cos(t)*tanh(t - 1000)^2", "sin(t)*tanh(t - 1000)^2", "0.3*tanh(t - 1000)^2")
    code, text = run(tmp_path, capsys, spec_text(late))
    assert code in (3, 5)  # INCONCLUSIVE or SUPPORTED, never CERTIFIED
    assert "periodic with the declared period" in text


def test_aliasing_certify_finishes_within_60_s(tmp_path):
    """A 2000 rad/s term is beyond the 100 rad/s frequency limit (as for similarity motions):
    a clear input error naming the field and the term, at once (it used to run > 200 s)."""
    p = tmp_path / "alias.toml"
    p.write_text(spec_text(("cos(t)", "sin(t)", "0.3 + 0.5*sin(2000*t)^3")))
    t0 = time.monotonic()
    try:
        done = subprocess.run(
            [sys.executable, "-m", "bearcert", "certify", str(p)],
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
    except subprocess.TimeoutExpired:
        pytest.fail("certify of the aliasing case ran for more than 60 s")
    assert time.monotonic() - t0 < 60
    assert done.returncode == 2, done.stdout + done.stderr
    err = done.stderr + done.stdout
    assert "trajectory[2]" in err and "2000 rad/s" in err and "Traceback" not in err


def test_fast_term_within_the_limit_is_not_rejected_and_max_frequency_reads_the_argument():
    from bearcert.expr import max_frequency

    for text, want in (
        ("0.3 + 0.5*sin(2000*t)^3", 2000.0),
        ("cos(3*t/2 + 1)", 1.5),
        ("sin(t)*cos(-50*t)", 50.0),
        ("sin(t^2)", 0.0),  # not affine in t: left to the periodicity check
        ("exp(t)", 0.0),
    ):
        assert max_frequency(parse_expression(text, "t"))[0] == pytest.approx(want)
    p_ok = spec_text(("cos(t)", "sin(t)", "0.3 + 0.01*sin(99*t)"))
    from bearcert.model.trajectory import DesiredTrajectory
    from bearcert.spec import parse_spec

    DesiredTrajectory(parse_spec(p_ok))  # 99 rad/s: accepted


def test_expression_outside_its_domain_is_named_not_a_coincidence(tmp_path, capsys):
    # log(cos(t)) is undefined where cos(t) <= 0 (half of every period): not "agents coincide"
    code, text = run(tmp_path, capsys, spec_text(("cos(t)", "sin(t)", "0.3 + 0.1*log(cos(t))")))
    assert code == 2
    assert "not finite" in text and "coincide" not in text
