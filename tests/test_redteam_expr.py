"""Red-team regression tests for the rigorous steps of expression motions (issue #16).

Each test is a confirmed finding: a false claim of proof, a crash (exit 4) instead of a clear
input error or verdict, or a misleading message.  Reference values are closed forms derived in
the test or mpmath quadratures, never numbers from the code under test.  A test marked
``xfail(strict=True)`` fails today; the fix removes the marker."""

from __future__ import annotations

import math
import time

import flint  # noqa: F401  (a hard dependency: a missing flint must fail, not skip)
import mpmath
import pytest
import sympy
from bearcert.cli import main
from bearcert.expr import parse_expression
from bearcert.model.exprproof import prove_bounds, prove_pe_level, prove_period
from bearcert.status import Status


def P(text):
    return parse_expression(text, "test")


def soon(seconds=20.0):
    """A work budget large enough for these proofs; ``seconds`` (x4) only as the safety net."""
    from bearcert.model.budget import WorkBudget

    return WorkBudget(10**6, 4 * seconds, "test")


def _spec(tmp_path, follower_z: str, name: str = "rt") -> str:
    """Leader at the origin, one follower on a circle with the given z component (period 2*pi)."""
    text = f"""name = "{name}"

[motion]
kind = "expression"
period = "2*pi"

[[agent]]
id = 1
trajectory = ["0", "0", "0"]

[[agent]]
id = 2
neighbors = [1]
kp = 3.0
kd = 10.0
trajectory = ["cos(t)", "sin(t)", "{follower_z}"]
position = [1.3, 0.2, 0.5]
velocity = [0, 0, 0]
"""
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return str(path)


# ----------------------------------------------------------------------------- false proof
def test_discontinuous_trajectory_is_not_proven_bounded():
    # p_1*(t) = atan(tan(t)) = t - pi*round(t/pi) is a sawtooth: p_1*(pi/2 - e) -> pi/2,
    # p_1*(pi/2 + e) -> -pi/2 (closed form), so p_1* is not differentiable and Assumption 1
    # (bounded desired velocity of a C^2 trajectory) fails.  Both agents carry the same jump,
    # so p_21* = (cos 2t, sin 2t, 1) is smooth and the bearings are fine.
    f = P("atan(tan(t))")
    assert abs(float(f.subs(sympy.Symbol("t", real=True), sympy.pi / 2 - sympy.Rational(1, 10**6)))
               - math.pi / 2) < 1e-5  # fmt: skip
    assert abs(float(f.subs(sympy.Symbol("t", real=True), sympy.pi / 2 + sympy.Rational(1, 10**6)))
               + math.pi / 2) < 1e-5  # fmt: skip
    comps = [
        [P("atan(tan(t))"), P("0"), P("0")],
        [P("atan(tan(t)) + cos(2*t)"), P("sin(2*t)"), P("1")],
    ]
    res = prove_bounds(comps, [(2, 1)], sympy.pi, budget=soon(10), agents=[1, 2])
    assert res.bounded.status is not Status.HOLDS, res.bounded.detail


# ----------------------------------------------------------------------------- crashes
def test_pe_proof_window_longer_than_period():
    # p_21* = p_1* - p_2* = -(cos t, sin t, 0.3); reference: the window average at s = 0 by
    # mpmath quadrature (an upper bound of the infimum over s)
    T = 7.0
    c = mpmath.mpf("0.3")

    def entry(a, b):
        def f(t):
            p = [-mpmath.cos(t), -mpmath.sin(t), -c]
            r2 = sum(x * x for x in p)
            return (1 if a == b else 0) - p[a] * p[b] / r2

        return mpmath.quad(f, [0, 2, 4, 6, T]) / T

    A = mpmath.matrix(3, 3)
    for a in range(3):
        for b in range(3):
            A[a, b] = entry(a, b)
    ref = min(float(x) for x in mpmath.eigsy(A)[0])
    edge = [tuple(-P(x) for x in ("cos(t)", "sin(t)", "0.3"))]
    res = prove_pe_level(edge, 2 * sympy.pi, T, budget=soon(20))
    assert res.status in (Status.HOLDS, Status.UNDECIDED)
    if res.status is Status.HOLDS:
        assert 0 < res.value <= ref


_COMPLEX_OR_UNDEFINED = [
    "1 + (-1)^0.5*sin(t)",  # sympy: 1 + I*sin(t), complex
    "1 + sqrt(-1)",  # I
    "1 + log(-2)",  # log(2) + I*pi
    "1 + 1/0",  # zoo
    "1 + log(0)",  # zoo
    "1 + tan(pi/2)",  # zoo
    "1 + 0^(-1)",  # zoo
    "1 + atan(1/0)",  # AccumBounds
]


@pytest.mark.parametrize("z", _COMPLEX_OR_UNDEFINED)
def test_complex_or_undefined_constant_is_input_error(tmp_path, z, capsys):
    rc = main(["check", _spec(tmp_path, z)])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "agent[2].trajectory[2]" in err


@pytest.mark.parametrize("z", ["1 + sqrt(sin(t)^2)", "1 + (sin(t)^4)^0.25"])
def test_abs_from_even_root_is_not_a_crash(tmp_path, z, capsys):
    # |sin t| is a real, bounded, 2*pi-periodic (kinked) function: either supported or a
    # clear input error, never an internal error
    rc = main(["check", _spec(tmp_path, z)])
    err = capsys.readouterr().err
    assert rc in (0, 2), err
    assert "internal error" not in err


# ----------------------------------------------------------------------------- frequency limit
def test_nested_fast_oscillation_is_input_error(tmp_path, capsys):
    # d/dt sin(1e6 sin t) = 1e6 cos(t) cos(1e6 sin t): instantaneous frequency 1e6 |cos t| rad/s
    rc = main(["check", _spec(tmp_path, "1 + 0.01*sin(1e6*sin(t))")])
    err = capsys.readouterr().err
    assert rc == 2, err
    assert "agent[2].trajectory[2]" in err


# ----------------------------------------------------------------------------- messages
def test_noise_message_for_exact_period():
    # an exact declared period ('2*pi') with a tiny drift (1e-12*t) was reported as 'period 2*pi
    # is a float ... write the exact period', which it already is: now a rigorous refutation
    comps = [[P("1e-12*t"), P("0"), P("0")], [P("cos(t)"), P("sin(t)"), P("1")]]
    res = prove_period(comps, P("2*pi"), budget=soon(12))
    # f(t + 2 pi) - f(t) = 2 pi 1e-12 != 0 for the leader's x: not periodic, never proven
    assert res.status is Status.FAILS and res.agent == 1 and res.component == 0, res.detail
    assert "is a float" not in res.detail
    assert 0.5 * 2 * math.pi * 1e-12 <= res.mismatch <= 2 * math.pi * 1e-12 * (1 + 1e-9)  # a lower bound of 2 pi 1e-12


# ----------------------------------------------------------------------------- wrong refutations
def _circle(tmp_path, motion: str, name: str) -> str:
    path = tmp_path / f"{name}.toml"
    path.write_text(
        f'name = "{name}"\n\n[motion]\nkind = "expression"\n{motion}\n\n'
        '[[agent]]\nid = 1\ntrajectory = ["0", "0", "0"]\n\n'
        "[[agent]]\nid = 2\nneighbors = [1]\nkp = 3.0\nkd = 10.0\n"
        'trajectory = ["cos(t)", "sin(t)", "0.3"]\nposition = [1.3, 0.2, 0.5]\n'
        "velocity = [0, 1, 0]\n"
    )
    return str(path)


def _circle_mu(T: float) -> float:
    """mu(T) of g = -(cos t, sin t, 0.3)/|.|: the motion is a rigid rotation about z, so every
    window start has the spectrum of the start s = 0 (A(s) = R(s) A(0) R(s)^T); mpmath."""
    with mpmath.workdps(40):

        def entry(a, b):
            def f(t):
                p = [-mpmath.cos(t), -mpmath.sin(t), -mpmath.mpf("0.3")]
                return (1 if a == b else 0) - p[a] * p[b] / sum(x * x for x in p)

            return mpmath.quad(f, [0, T]) / T

        A = mpmath.matrix([[entry(a, b) for b in range(3)] for a in range(3)])
        return float(min(mpmath.eigsy(A)[0]))


def test_pe_command_small_window_is_not_refuted(tmp_path, capsys):
    # g(t) is not constant on any interval, so mu(T) > 0 for every T > 0 (mu(T) = 0 would need
    # a unit x with (g . x)^2 = 1 on the whole window); here mu(0.05) ~ 1.9e-4
    ref = _circle_mu(0.05)
    assert 1.5e-4 < ref < 2.5e-4
    rc = main(["pe", _circle(tmp_path, 'period = "2*pi"', "small-window"), "--window", "0.05"])
    out = capsys.readouterr().out
    assert rc != 1 and "NOT PE" not in out, out


def test_pe_command_tiny_horizon_is_not_refuted(tmp_path, capsys):
    # a tiny finite horizon (1e-12 s, default window 1e-13 s) was reported NOT PE (exit 1) from a
    # trapezoid minimum of -2.3e-15, impossible for a window average of projectors (issue #16
    # item 4), while mu(T) > 0 for every T > 0: only a closed form refutes PE (PELevel.refuted)
    rc = main(["pe", _circle(tmp_path, "horizon = 1e-12", "tiny-horizon")])
    out = capsys.readouterr().out
    assert rc != 1 and "NOT PE" not in out and "PE undecided" in out, out


def test_a_single_constant_bearing_is_still_refuted(tmp_path, capsys):
    # the refutation that stays: a static leader-follower pair (one constant bearing, closed
    # form, mu = 0 exactly: remark.static_not_pe) is NOT PE with exit 1
    path = tmp_path / "static.toml"
    path.write_text(
        'name = "static"\n[motion]\nrotation = { axis = [0, 0, 1], rate = 0.0 }\n'
        "[[agent]]\nid = 1\ndesired = [0, 0, 0]\n"
        "[[agent]]\nid = 2\nneighbors = [1]\nkp = 3.0\nkd = 10.0\ndesired = [1, 0, 0]\n"
    )
    rc = main(["pe", str(path)])
    out = capsys.readouterr().out
    assert rc == 1 and "agent 2: NOT PE" in out, out


def test_bearing_vanishing_at_irrational_time_fails():
    # p_21* = -(cos t - 0.3, sin t - sqrt(0.91), 0) = 0 exactly at t0 = acos(0.3) (cos t0 = 0.3,
    # sin t0 = sqrt(1 - 0.09)); exactly decidable: sympy gives sin(acos(3/10)) = sqrt(91)/10
    t0 = math.acos(0.3)
    comps = [[P("0"), P("0"), P("0")], [P("cos(t) - 0.3"), P("sin(t) - sqrt(0.91)"), P("0")]]
    res = prove_bounds(comps, [(2, 1)], 2 * sympy.pi, budget=soon(10), agents=[1, 2])
    assert res.bearings.status is Status.FAILS, res.bearings.detail
    assert res.bearings.t is not None and abs(res.bearings.t - t0) < 1e-6


# ----------------------------------------------------------------------------- hangs
def test_bounds_proof_respects_deadline_on_multinomial_power():
    import signal

    big = P("0.01*(cos(t) + sin(t) + cos(2*t) + sin(2*t) + cos(3*t) + sin(3*t) + cos(4*t) "
            "+ sin(4*t))^16")  # fmt: skip
    comps = [[P("0"), P("0"), P("0")], [P("cos(t)"), P("sin(t)"), 1 + big]]

    def alarm(signum, frame):
        raise TimeoutError("prove_bounds ignored its 3 s deadline")

    old = signal.signal(signal.SIGALRM, alarm)
    signal.setitimer(signal.ITIMER_REAL, 6.0)
    start = time.monotonic()
    from bearcert.errors import CannotProveError
    from bearcert.model.budget import WorkBudget

    # the work budget of the motion's bounds (issue #23), with a 1.5 s safety net
    from bearcert.tolerances import EXPR_BOUNDS_UNITS

    try:
        res = prove_bounds(
            comps, [(2, 1)], 2 * sympy.pi, budget=WorkBudget(EXPR_BOUNDS_UNITS, 1.5, "bounds"),
            agents=[1, 2],
        )  # fmt: skip
        status = res.bounded.status
    except CannotProveError as exc:  # the safety net: named, budget reached (never a hang)
        assert exc.budget_reached
        status = Status.UNDECIDED
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert time.monotonic() - start < 10
    assert status in (Status.HOLDS, Status.UNDECIDED)
