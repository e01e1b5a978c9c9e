"""Issue #23: one "could not prove" error, typed identities, deterministic budgets.

Each test here forces a path and checks its verdict and its named reason; none compares with
values produced by the code under test."""

from __future__ import annotations

import json

import pytest
from bearcert.cli import main
from bearcert.errors import NumericResolutionError
from bearcert.spec import parse_spec

# A valid spec that ended in exit 4 (issue #23): a short-horizon expression motion whose default
# window grid (0.002..2 times twice a tenth of the horizon) reaches windows the quadrature cannot
# resolve over the horizon.
SHORT_HORIZON = """
name = "short-horizon"
[motion]
kind = "expression"
horizon = 20

[[agent]]
id = 1
trajectory = ["0", "0", "0"]

[[agent]]
id = 2
neighbors = [1]
kp = 1e-6
kd = 1.05
trajectory = ["cos(t)", "sin(t)", "0.3"]
position = [1.3, 0.2, 0.5]
velocity = [0, 1, 0]
"""


def test_quadrature_resolution_error_is_fully_built() -> None:
    """pe_quadrature at a window too short for the span raises the typed error with its step,
    detail and agent (it raised a TypeError from a missing argument)."""
    from bearcert.model.formation import Formation
    from bearcert.model.pe import pe_quadrature

    traj = Formation(parse_spec(SHORT_HORIZON)).traj
    # 20 s horizon, T = 0.008 s: 2000 samples per window of h = 4e-6 s -> 5e6 samples > 2e6
    with pytest.raises(NumericResolutionError) as info:
        pe_quadrature(traj, 2, 0.008)
    assert info.value.agent == 2
    assert "Definition 1" in info.value.step
    assert "samples" in info.value.detail


def test_short_horizon_expression_spec_gets_a_verdict(tmp_path, capsys) -> None:
    path = tmp_path / "short.toml"
    path.write_text(SHORT_HORIZON)
    code = main(["certify", str(path), "--json", "--tf", "5"])
    out = json.loads(capsys.readouterr().out)
    assert code != 4
    # a finite horizon: at most SUPPORTED, with the finite-horizon steps named as reasons
    assert out["verdict"] == "SUPPORTED" and code == 5
    assert any("finite horizon" in r for r in out["reasons"])


# ----------------------------------------------------------------------------- typed identities
# Decisions read enums, never display text (issue #23).  Each pattern is a way a decision used to
# read text: a hypothesis selected by its name, a margin's sign from its text, a prefixed id, a
# status string's prefix, a substring of a prose field.
DISPLAY_TEXT_DECISIONS = [
    r"\.name\.startswith\(",
    r"in self\.text\b",
    r"\.startswith\(\"failed",
    r"\.id\.startswith\(",
    r"\.removeprefix\(\"?'?(claim|hypothesis)",
    r"\"[^\"]*\" in [a-z_.]+\.(coverage|detail|how|summary|text|reason|name)\b",
]
# display-text decisions still allowed (none: the validated enclosure's outcome is typed,
# EncOutcome, since #23); an entry here must still be present (the test below fails otherwise)
PENDING: set[tuple[str, str]] = set()


def test_no_decision_reads_display_text() -> None:
    import re
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "analysis"
    found = set()
    lines = []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        for k, line in enumerate(path.read_text().splitlines(), 1):
            for pat in DISPLAY_TEXT_DECISIONS:
                if re.search(pat, line):
                    found.add((rel, pat))
                    if (rel, pat) not in PENDING:
                        lines.append(f"{rel}:{k}: {line.strip()}")
    assert not lines, "decisions on display text:\n" + "\n".join(lines)
    assert found >= PENDING, f"no longer present, remove from PENDING: {PENDING - found}"


def test_the_grep_patterns_catch_the_old_code() -> None:
    """The patterns above match the lines they replaced (so the test above can fail)."""
    import re

    old = [
        'if h.name.startswith("Assumption 3") and h.rigorous',
        'return self.rhs - self.lhs if "<" in self.text else self.lhs - self.rhs',
        'r.id.startswith("claim:") and r.status == "undecided"',
        'bound = "proven" if "derivative bound" in lvl.coverage else "sampled"',
        'return not self.status.startswith("failed")',
    ]
    for line in old:
        assert any(re.search(p, line) for p in DISPLAY_TEXT_DECISIONS), line


def test_collision_hypotheses_are_selected_by_kind() -> None:
    """Rewording a hypothesis's name changes no decision: the kind is its identity."""
    from bearcert.certificate.results import Hypothesis, HypothesisKind
    from bearcert.status import Evidence, Status

    h = Hypothesis(
        "no two agents meet (reworded)", 2, Status.HOLDS, Evidence.CLOSED_FORM, "how", "d",
        kind=HypothesisKind.COLLISION,
    )  # fmt: skip
    assert h.kind is HypothesisKind.COLLISION and h.rigorous


def test_rests_on_is_typed() -> None:
    from bearcert.certificate.results import RestsOn, RestsOnKind, RestsOnStatus
    from bearcert.certificate.verdict import with_open_claims
    from bearcert.status import Verdict

    claim = RestsOn("claim", "cascade.hypothesis_H", "undecided", "argument", "H")
    hyp = RestsOn("hypothesis", "Assumption 3 along the run", "undecided", "simulation", "", 2)
    assert claim.kind is RestsOnKind.CLAIM and claim.status is RestsOnStatus.UNDECIDED
    assert claim.label == "claim: cascade.hypothesis_H"
    assert hyp.label == "hypothesis: Assumption 3 along the run (agent 2)"
    with pytest.raises(ValueError):
        RestsOn("claim", "x", "undecidable", "", "")
    # an undecided claim caps CERTIFIED at SUPPORTED; an undecided hypothesis entry does not
    # (the hypotheses' own statuses decide the verdict)
    v, reasons = with_open_claims(Verdict.CERTIFIED, [], [claim, hyp])
    assert v is Verdict.SUPPORTED and reasons == [
        "rests on the undecided claim cascade.hypothesis_H (see rests_on)"
    ]
    assert with_open_claims(Verdict.CERTIFIED, [], [hyp]) == (Verdict.CERTIFIED, [])


def test_inequality_carries_its_sense() -> None:
    from fractions import Fraction

    from bearcert.model.gains import Inequality, Sense

    # the display text says ">" but the sense is LESS: the margin follows the sense, not the text
    ineq = Inequality("x", "display text with > in it", Fraction(1), Fraction(3), Sense.LESS)
    assert ineq.margin == 2 and ineq.holds
    ineq = Inequality("x", "display < text", Fraction(1), Fraction(3), Sense.GREATER)
    assert ineq.margin == -2 and not ineq.holds


def test_unknown_route_is_an_error_in_the_library() -> None:
    import bearcert
    from bearcert.errors import SpecError

    spec = bearcert.examples.load("paper-pyramid")
    with pytest.raises(SpecError) as info:
        bearcert.certify(spec, routes=["validatd"])
    assert info.value.field == "routes" and "validatd" in str(info.value)
    with pytest.raises(SpecError):
        bearcert.certify(spec, routes="validated")  # a string is not a sequence of routes


def test_sweep_and_tune_enums() -> None:
    from bearcert.certificate.sweep import SweepVerdict
    from bearcert.certificate.tune import OBJECTIVES, Objective
    from bearcert.status import CollisionPolicy, Verdict

    assert {v.value for v in SweepVerdict} == {v.value for v in Verdict} | {"INVALID"}
    assert OBJECTIVES == ("rate", "overshoot", "effort") and Objective("effort")
    with pytest.raises(ValueError):
        CollisionPolicy("ignore")


# ----------------------------------------------------------------------------- deterministic budgets
CIRCLE = """
name = "circle-expr"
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
trajectory = ["cos(t)", "sin(t)", "0.3"]
position = [1.3, 0.2, 0.5]
velocity = [0, 1, 0]
"""


def _expression_proofs(clock=None):
    """Period, bounds and the PE level at T = pi of the circle motion, built under ``clock``."""
    import contextlib
    import math

    from bearcert.model.budget import use_clock
    from bearcert.model.formation import Formation
    from bearcert.model.pe import proven_level

    with use_clock(clock) if clock is not None else contextlib.nullcontext():
        traj = Formation(parse_spec(CIRCLE)).traj
        b = traj.motion.bounds_proof()
        lvl = proven_level(traj, 2, math.pi)
    return traj.motion.period_proof, b, lvl, traj.motion.proofs.budget.used


class SlowClock:
    """A machine ``factor`` times slower: every reading of the clock has advanced ``factor``
    times as much as the real one (what a loaded machine looks like to a wall-clock budget)."""

    def __init__(self, factor: float) -> None:
        import time

        self.factor, self.t0 = factor, time.monotonic()

    def __call__(self) -> float:
        import time

        return self.t0 + self.factor * (time.monotonic() - self.t0)


def test_a_slowed_clock_changes_no_number() -> None:
    """The same proofs on a 'quiet' and on a 4x slower clock: same statuses, same proven bounds,
    same PE level, same work used (issue #23: budgets count work, not seconds)."""
    quiet = _expression_proofs()
    slow = _expression_proofs(SlowClock(4.0))
    (p1, b1, l1, u1), (p2, b2, l2, u2) = quiet, slow
    assert p1.status is p2.status and p1.detail == p2.detail
    assert (b1.vmax, b1.umax, b1.dmin, b1.cells) == (b2.vmax, b2.umax, b2.dmin, b2.cells)
    assert l1 == l2 and l1.validated  # the PE level is proven in both, to the same number
    assert u1 == u2 > 0


def test_the_wall_clock_safety_net_is_a_named_reason() -> None:
    """Past the safety net (a clock that jumps an hour per reading) no step is silently
    weakened: each is undecided and says that its budget was reached."""
    from bearcert.status import Status

    class Jumping:
        def __init__(self) -> None:
            self.t = 0.0

        def __call__(self) -> float:
            self.t += 3600.0
            return self.t

    period, bounds, lvl, _ = _expression_proofs(Jumping())
    # the period of cos(t), sin(t) is proven by sympy's automatic reduction, with no work spent
    assert period.status is Status.HOLDS
    assert bounds.bounded.status is Status.UNDECIDED and "safety net" in bounds.bounded.detail
    assert not lvl.validated and lvl.method == "quadrature"


def test_work_budget_counts_units_and_children_charge_parents() -> None:
    from bearcert.errors import CannotProveError
    from bearcert.model.budget import WorkBudget

    t = [0.0]
    parent = WorkBudget(10, 5.0, "parent", lambda: t[0])
    child = parent.child(4, "child")
    assert [child.tick() for _ in range(4)] == [False, False, False, True]
    assert parent.used == 4 and parent.remaining() == 6
    other = parent.child(100, "other", 100.0)  # capped by what the parent has left
    assert other.remaining() == 6
    t[0] = 6.0
    with pytest.raises(CannotProveError) as info:
        other.tick()
    assert info.value.budget_reached and info.value.step == "parent"


def test_sympy_calls_are_bounded_off_the_main_thread() -> None:
    """A symbolic call in a worker thread (Dask) is bounded too: a call that would run for a long
    time returns control after the limit (raised as 'budget reached')."""
    import threading
    import time

    from bearcert.model import exprproof

    out = {}

    def worker() -> None:
        t0 = time.monotonic()
        try:
            exprproof._bounded_call(time.sleep, 0.2, 30.0)
        except exprproof._Timeout:
            out["timeout"] = time.monotonic() - t0

    th = threading.Thread(target=worker)
    th.start()
    th.join(10.0)
    assert "timeout" in out and out["timeout"] < 5.0


# ----------------------------------------------------------------------------- could not prove
def _two_agents():
    from .helpers import two_agent_spec

    return parse_spec(two_agent_spec())


def test_a_route_that_cannot_prove_is_a_named_note_not_exit_4(monkeypatch) -> None:
    """CannotProveError from the validated route (the one "could not prove" error) is mapped to a
    named reason: the route is not applied, the other routes stand."""
    import bearcert.certificate.validated as validated
    from bearcert.certificate.certify import certify
    from bearcert.errors import CannotProveError
    from bearcert.status import Verdict

    def cannot(model, rows, budget=None):
        raise CannotProveError("local certificate", "no Lyapunov certificate found", 2)

    monkeypatch.setattr(validated, "validated_group", cannot)
    cert = certify(_two_agents(), tf=5.0)
    assert cert.validated is None
    assert any(
        n == "validated route: could not prove agent 2: local certificate: no Lyapunov "
        "certificate found"
        for n in cert.notes
    )
    # without the route, the cascade rests on hypothesis H: at most SUPPORTED, never CERTIFIED
    assert cert.verdict is Verdict.SUPPORTED


def test_a_bug_in_a_route_propagates(monkeypatch) -> None:
    """Any other exception is a bug: it propagates (the CLI's exit 4), never a status string."""
    import bearcert.certificate.validated as validated
    from bearcert.certificate.certify import certify

    def bug(model, rows, budget=None):
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr(validated, "validated_group", bug)
    with pytest.raises(ZeroDivisionError):
        certify(_two_agents(), tf=5.0)


def test_a_step_that_cannot_prove_is_inconclusive_and_named(monkeypatch) -> None:
    import bearcert.certificate.ratecert as ratecert
    from bearcert.certificate.certify import certify
    from bearcert.certificate.results import HypothesisKind
    from bearcert.errors import CannotProveError
    from bearcert.status import Status, Verdict

    def cannot(*args, **kwargs):
        raise CannotProveError("PE level", "work budget spent", 2, budget_reached=True)

    monkeypatch.setattr(ratecert, "analyse_rates", cannot)
    cert = certify(_two_agents(), tf=5.0)
    assert cert.verdict is Verdict.INCONCLUSIVE
    (step,) = [h for h in cert.hypotheses if h.kind is HypothesisKind.NUMERIC_STEP]
    assert step.status is Status.UNDECIDED and step.agent == 2
    assert "PE level: work budget spent (work budget reached)" in step.detail
